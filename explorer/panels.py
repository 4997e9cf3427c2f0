"""The GUI panel of one session: controls, uPlot histories, readouts and the speed-sweep panel.

This module creates the handles and turns engine results into plot data and readout text
(pure functions); :mod:`explorer.app` wires the callbacks.
"""

from __future__ import annotations

import numpy as np
import viser
import viser.uplot as up

from engine.codes import EN_1991_2, EN_1991_2_NOTE, allowance_table
from engine.presets import preset_names
from engine.scenario import ScenarioRun
from engine.simulation import lift_off_intervals
from engine.study import Critical, SweepResult

from . import compare as cmp
from .event_labels import axle_labels as event_axle_labels
from .event_labels import name_events, start_time
from . import scene as geo
from . import session as ss
from .scene_writes import set_plot_data

MAX_PLOT_POINTS = 400
SERIES_COLOURS = ("#d9480f", "#1c7ed6", "#2f9e44", "#ae3ec9", "#f08c00", "#0c8599", "#e8590c", "#5f3dc4")
DECK_EXAGGERATION = (1, 2000)
ROAD_EXAGGERATION = (1, 50)


APPROACH_SHOWN_S = 0.5   # s of the approach the history plots show before the front axle reaches the deck


def plot_indices(n: int, limit: int = MAX_PLOT_POINTS, start: int = 0) -> np.ndarray:
    """At most ``limit`` time-step indices spread over ``start .. n-1`` (first and last included)."""
    return np.unique(np.linspace(start, n - 1, min(n - start, limit)).round().astype(int))


def history_start(run: ScenarioRun, show_approach: bool) -> int:
    """First time index of the history plots: 0 with the approach, else :data:`APPROACH_SHOWN_S`
    before the front axle reaches the deck (x = 0), so that the plots show the crossing itself."""
    if hasattr(run, "event"):       # an event: from the playback's start (explorer.event_labels.start_time)
        return int(np.searchsorted(run.result.time, start_time(run) - 1e-9))
    if show_approach:
        return 0
    res = run.result
    enter = int(np.searchsorted(res.front_position, 0.0))
    return max(0, enter - int(round(APPROACH_SHOWN_S / res.dt)))


def contact_series(run: ScenarioRun, idx: np.ndarray) -> tuple[np.ndarray, ...]:
    """Contact plot data at steps ``idx`` (without the time and the marker): the force of every axle
    (kN), a zero line, and 1 where a wheel has lost contact — off the road, or a bilateral tyre's
    force ≤ 0 (as the wheel is drawn red) — drawn as a shaded band, else 0."""
    res = run.result
    forces = res.contact_forces[0][idx]
    lost = (~res.in_contact[0][idx]) | (forces <= 0.0)
    return (*(forces / 1e3).T, np.zeros(len(idx)), lost.any(axis=1).astype(float))


NO_EVENTS = "none in this run"
EVENTS_PROMPT = "choose one to go there"   # the list's first entry, shown again after each choice: any flight,
                                           # the same one too, can be chosen (again) at any time
MAX_EVENTS = 50          # events listed in the Loss of contact dropdown (the earliest)


def contact_events(run: ScenarioRun) -> list[dict]:
    """Every interval in which a wheel lost contact (off the road, or a bilateral tyre's force ≤ 0), in
    time order: ``{"axle" (1-based), "t_start", "t_end", "x_start", "x_end", "duration", "max_gap"}``
    (s, m; :func:`engine.simulation.lift_off_intervals`)."""
    res = run.result
    lost = (~res.in_contact[0]) | (res.contact_forces[0] <= 0.0)
    per_axle = lift_off_intervals(res, 0, lost)
    events = [{"axle": i + 1, **event} for i, intervals in enumerate(per_axle) for event in intervals]
    events = sorted(events, key=lambda e: (e["t_start"], e["axle"]))
    if hasattr(run, "event"):        # an event: the vehicle of every axle (explorer.event_labels.name_events)
        events = name_events(run, events)
    return events


def event_label(event: dict) -> str:
    """One line of the Loss of contact dropdown: axle, time (s), x (m), duration (ms), largest gap (mm)."""
    axle = (f"{event['vehicle_name']} axle {event['vehicle_axle']}" if "vehicle_name" in event
            else f"axle {event['axle']}")
    return (f"{axle}: t = {event['t_start']:.3f} s, x = {event['x_start']:.2f} m, "
            f"{event['duration'] * 1e3:.0f} ms, gap {event['max_gap'] * 1e3:.2f} mm")


def axle_labels(run) -> list[str]:
    """The contact plot's series names: ``axle i`` for a crossing; ``k.i`` (vehicle, axle) for an event."""
    if hasattr(run, "event"):
        return event_axle_labels(run)
    return [f"axle {i + 1}" for i in range(run.scenario.vehicle.n_axles)]


def marker(time_s: np.ndarray, t: float) -> np.ndarray:
    """The current-time marker series: 1 at the sample nearest ``t`` (s), 0 elsewhere (its own scale);
    all 0 — no cursor — while ``t`` lies before the plotted window (the truck still on the approach)."""
    out = np.zeros(len(time_s))
    if len(time_s) and t >= time_s[0] - 0.5 * (time_s[-1] - time_s[0]) / max(1, len(time_s) - 1):
        out[int(np.argmin(np.abs(time_s - t)))] = 1.0
    return out


X_AXES = {"time": "t [s]", "front-axle position": "front axle x [m]"}   # the history plots' x axis → its label
TALL_PLOTS = 2              # × every history plot's height with "Taller plots"

# -- the Plots panel's layout --------------------------------------------------------------------------------
# Every plot the Plots panel shows — the speed curve and each history plot of the layout — is given the same
# canvas height, the panel's height at FIT_WINDOW_PX shared among them: at 1400 × 900 (a lecture-hall
# laptop) they all fit without scrolling. viser reports no window height in CSS pixels (the camera's image
# size is the scene canvas in device pixels: the screen's pixel ratio times viser's adaptive resolution),
# so the heights are those of a window FIT_WINDOW_PX tall: a taller window leaves room under the plots, a
# shorter one scrolls. The lengths below are CSS pixels of the page, measured in chromium with PLOTS_STYLE.
FIT_WINDOW_PX = 900
PANEL_HEAD_PX = 71          # the panel's drag bar and "Plots" header, and the room above the first plot
PANEL_FOOT_PX = 8           # the room kept under the last plot
PLOT_FRAME_PX = 12.5        # a plot's title line, border and margins (its canvas and legend apart)
PLOT_GAP_PX = 6             # between two plots
LEGEND_LINE_PX = 11.5       # a line of a plot's legend
LEGEND_WIDTH_PX = 375       # the width a legend's entries and a title's words wrap in
TITLE_LINE_PX = 14.5        # a title's second line
TITLE_SCALE = 1.25          # a title's characters are wider than the legend's (0.875 em against 0.7 em)
X_AXIS_PX = 27              # the x axis's tick values and ticks, inside the canvas
Y_TICK_SPACE_PX = 18        # the least spacing of the y axis's ticks
MIN_PLOT_PX = 70            # the least canvas height: below it the panel scrolls (layouts of 4 or more spans)
MAX_PLOT_PX = 240           # the most (one span's three plots: 238 px)

# Legend entries are "label: value" (the live value under the cursor, "--" elsewhere) behind a colour key:
# their width estimated from the label's characters, on the wide side (a line too many wastes 11.5 px, one
# too few pushes the last plot below the fold)
_NARROW = set(" .,:;'|!()[]/-·ijlrtf")
_WIDE = set("ABCDEFGHKMNOPQRSUVWXYZmw×")
LEGEND_ENTRY_PX = 40        # the colour key, ": --" and the margin after an entry
LEGEND_CHAR_PX = (3.6, 6.0, 8.0)   # a narrow, an ordinary and a wide character of the legend's font


def legend_entry_px(label: str) -> float:
    """The estimated width (CSS px) of one legend entry of a Plots-panel plot whose series is ``label``."""
    narrow, normal, wide = LEGEND_CHAR_PX
    return LEGEND_ENTRY_PX + sum(narrow if c in _NARROW else wide if c in _WIDE else normal for c in label)


def _wrapped_lines(widths, line_px: float) -> int:
    """Lines taken by items of these ``widths`` wrapping like words in ``line_px``."""
    lines, used = 1, 0.0
    for w in widths:
        if used and used + w > line_px:
            lines, used = lines + 1, 0.0
        used += w
    return lines


def legend_lines(labels) -> int:
    """How many lines the legend of a Plots-panel plot with these series ``labels`` (the x series' first)
    takes: its entries wrap like words in :data:`LEGEND_WIDTH_PX`."""
    return _wrapped_lines([legend_entry_px(str(label)) for label in labels], LEGEND_WIDTH_PX)


def title_lines(title: str) -> int:
    """How many lines a Plots-panel plot's ``title`` takes (its font is :data:`TITLE_SCALE` × the legend's)."""
    return _wrapped_lines([TITLE_SCALE * (legend_entry_px(word) - LEGEND_ENTRY_PX + LEGEND_CHAR_PX[0])
                           for word in title.split(" ")], LEGEND_WIDTH_PX)


def fitted_height(plots, window_px: float = FIT_WINDOW_PX) -> int:
    """The canvas height (px) of each of ``plots`` — ``(title, series labels)`` of every plot the Plots panel
    shows, in its order — so that all of them, stacked in the panel, fit a window ``window_px`` tall;
    between :data:`MIN_PLOT_PX` and :data:`MAX_PLOT_PX`."""
    n = max(1, len(plots))
    frames = sum(PLOT_FRAME_PX + TITLE_LINE_PX * (title_lines(title) - 1) + LEGEND_LINE_PX * legend_lines(labels)
                 for title, labels in plots)
    free = window_px - PANEL_HEAD_PX - PANEL_FOOT_PX - frames - (n - 1) * PLOT_GAP_PX
    return int(min(MAX_PLOT_PX, max(MIN_PLOT_PX, free // n)))


# The Plots panel's compact frames (the panel docked at the left edge only: viser's expand window and the
# control panel's sweep plot keep theirs): the title on a tight line, the legend's lines close together,
# the plots a few pixels apart
PLOTS_STYLE = ("<style>[data-dock-edge='left'] .uplot .u-title { padding: 1px 0 0; line-height: 1.1; } "
               "[data-dock-edge='left'] .uplot .u-legend { margin: -0.3em 0 0 0; line-height: 1; } "
               "[data-dock-edge='left'] .uplot .u-legend tr, [data-dock-edge='left'] .uplot .u-legend th, "
               "[data-dock-edge='left'] .uplot .u-legend td { line-height: 1.05; padding-top: 0; padding-bottom: 0; } "
               "[data-dock-edge='left'] .uplot-container { margin-top: 2px; margin-bottom: 2px; }</style>")
SPEED_CURVE_ORDER = 1.0     # GUI order in the Plots panel: the speed curve on top, the history plots under it
HISTORY_ORDER = 2.0


def plot_x(run: ScenarioRun, idx: np.ndarray, position_axis: bool) -> np.ndarray:
    """The history plots' x values at steps ``idx``: the time (s), or with ``position_axis`` the front
    axle's position (m from the bridge's left end)."""
    return run.result.front_position[idx] if position_axis else run.result.time[idx]


def moment_series(run: ScenarioRun, section_node: int, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Time (s), total and static bending moment (kN·m, sagging positive) at a node, at steps ``idx``."""
    res = run.result
    return res.time[idx], res.moments[0, idx, section_node] / 1e3, res.static_moments[idx, section_node] / 1e3


def factors_markdown(run: ScenarioRun, profile: int | None = None, reference: cmp.Reference | None = None) -> str:
    """Readout of the run: factors, maxima and their locations, minimum contact forces; ``profile``:
    the index of the random profile shown (named in the readout); ``reference``: compare mode's run,
    whose factors follow the run's."""
    f = run.factors
    sc = run.scenario
    rows = " | ".join(f"**{name}** {float(v[0]):.3f}" for name, v in f.values.items())
    road = run.road.label + (f", profile {profile}" if profile is not None else "")
    contact = ", ".join(f"{v / 1e3:.0f}" for v in f.min_contact_force[0])
    lost = bool(np.any(f.min_contact_force[0] <= 0))
    lines = [
        f"**Run**: {sc.vehicle.name} on {sc.bridge.name} at {sc.speed_kmh:.0f} km/h, road {road}, {sc.contact} tyres"
        f" — {run.result.n_steps} steps, {run.elapsed_s * 1e3:.0f} ms",
        f"Factors: {rows}",
        *([cmp.readout_line(reference)] if reference is not None else []),
        f"Max sagging {float(f.max_total_sagging[0]) / 1e3:.1f} kN·m at the section x = "
        f"{float(f.max_total_sagging_x[0]):.2f} m",
    ]
    if sc.bridge.is_continuous:
        lines.append(f"Max hogging {float(f.max_total_hogging[0]) / 1e3:.1f} kN·m at the section "
                     f"x = {float(f.max_total_hogging_x[0]):.2f} m")
    lines.append(f"Min contact force per axle (kN): {contact}")
    lines.append("**LOSS OF CONTACT** (total tyre force ≤ 0, wheel shown red)" if lost else "Contact: kept on every axle")
    lines += codes_markdown(run)
    lines += shear_markdown(run)
    return "\n\n".join(lines)


EXCEEDS = "▲"    # marks a code's allowance that this run's factor exceeds


def codes_markdown(run: ScenarioRun) -> list[str]:
    """The readout's design-code table: one column per computed factor, this run's factors first, then
    one row per code of :func:`engine.codes.allowance_table` (1 + allowance), :data:`EXCEEDS` beside an
    allowance the run's factor exceeds, and EN 1991-2's note under it."""
    factors = {name: float(v[0]) for name, v in run.factors.values.items()}
    table = allowance_table(run.model, run.convoy if hasattr(run, "event") else run.scenario.vehicle)
    lines = ["| | " + " | ".join(factors) + " |", "|:--|" + "--:|" * len(factors),
             "| **this run** | " + " | ".join(f"**{v:.3f}**" for v in factors.values()) + " |"]
    for code, row in table.items():
        cells = (f"{row[n]:.3f}" + (f" {EXCEEDS}" if factors[n] > row[n] else "") for n in factors)
        lines.append(f"| {code} | " + " | ".join(cells) + " |")
    return ["**Design codes**, 1 + allowance (docs/model.md §5.1; "
            f"{EXCEEDS}: this run's factor exceeds it)", "\n".join(lines), f"{EN_1991_2}: {EN_1991_2_NOTE}"]


def shear_markdown(run: ScenarioRun) -> list[str]:
    """The readout's shear next to the supports (``run.factors.shear``): per section its x, the static and
    total largest shear magnitudes (kN) and their ratio; nothing when the run kept no shear."""
    shear = run.factors.shear
    if not shear:
        return []
    lines = ["| section | x [m] | static max [kN] | total max [kN] | factor |", "|:--|--:|--:|--:|--:|"]
    for name, s in shear.items():
        lines.append(f"| {name} | {s.x:.2f} | {s.static_max_shear / 1e3:.1f} | "
                     f"{float(s.total_max_shear[0]) / 1e3:.1f} | {float(s.factor[0]):.3f} |")
    return ["**Shear next to the supports**", "\n".join(lines)]


def _moment_plot(run: ScenarioRun, section, idx, t: float, position_axis: bool = False,
                 reference: cmp.Reference | None = None) -> tuple[np.ndarray, ...]:
    """A moment plot's data: x, total and static moment (kN·m), the reference's total moment at the
    section's x when compare mode is on and its deck reaches there, and the "now" marker."""
    time_s, total, static = moment_series(run, section.node, idx)
    ref = cmp.reference_moment(reference, section.x) if reference is not None else None
    extra = () if ref is None else (cmp.reference_on(reference, run, idx, position_axis, ref / 1e3),)
    return (plot_x(run, idx, position_axis), total, static, *extra, marker(time_s, t))


def _contact_plot(run: ScenarioRun, idx, t: float, position_axis: bool = False,
                  reference: cmp.Reference | None = None) -> tuple[np.ndarray, ...]:
    """The contact plot's data: x, every axle's force (kN), the zero line, the lift-off band, the
    reference's axle forces (kN) in compare mode, and the "now" marker."""
    ref = () if reference is None else tuple(
        cmp.reference_on(reference, run, idx, position_axis, f / 1e3) for f in reference.run.result.contact_forces[0].T)
    return (plot_x(run, idx, position_axis), *contact_series(run, idx), *ref, marker(run.result.time[idx], t))


def _reference_series(labels: list[str]) -> list:
    """The reference's series: dashed, in the lighter colours of the run's series."""
    return [up.Series(label=label, stroke=cmp.lighter(SERIES_COLOURS[i % len(SERIES_COLOURS)]), width=1.6,
                      dash=cmp.REFERENCE_DASH) for i, label in enumerate(labels)]


def _series(labels: list[str], extra: tuple = (), x_label: str = "t [s]", reference: tuple = ()) -> tuple:
    out = [up.Series(label=x_label)]
    for i, label in enumerate(labels):
        out.append(up.Series(label=label, stroke=SERIES_COLOURS[i % len(SERIES_COLOURS)], width=1.6))
    out.extend(extra)
    out.extend(_reference_series(list(reference)))
    out.append(up.Series(label="now", stroke="#e03131", width=1.5, scale="now"))
    return tuple(out)


# The "now" marker is 1 at the current sample and 0 elsewhere, on its own scale whose range starts a
# little above 0: its zeros fall below the plot (uPlot clips them) and only the near-vertical spike to 1
# at the current time is drawn — a cursor, not a line along the bottom.
_NOW_SCALE = {"now": up.Scale(range=(0.05, 1.0)), "x": up.Scale(time=False)}
# a compact x axis (its tick values under short ticks: uPlot's default takes 50 px of a plot's height) and a
# y axis wide enough for signed thousands ("−1,500"), whose minus sign a narrower one cuts off, with ticks
# as close as 18 px (two values or more on the lowest plot)
_X_AXIS = up.Axis(size=X_AXIS_PX, gap=2, ticks={"size": 4})
_AXES = (_X_AXIS, up.Axis(size=70, space=Y_TICK_SPACE_PX), up.Axis(scale="now", show=False))
# the contact plot's lift-off band: the same trick as the marker, filled down to the plot's bottom
_CONTACT_SCALES = {**_NOW_SCALE, "lift": up.Scale(range=(0.05, 1.0))}
_CONTACT_AXES = (*_AXES, up.Axis(scale="lift", show=False))
_SPEED_CURVE_AXES = (_X_AXIS, up.Axis(space=Y_TICK_SPACE_PX))
# the speed curve's x axis: the speed slider's range, fixed (a point added never moves the others; an
# automatic range of the runs' speeds — one speed, a zero span — was lost, null, when the plot's height and
# data changed in the same redraw: the plot went blank)
SPEED_CURVE_X = (0.0, ss.SPEED_KMH[1] + 10.0)


def _pinned_x(scales: dict, x: np.ndarray) -> dict:
    """``scales`` with the x scale's range pinned to the plotted ``x`` values' first and last: viser keeps a
    zoom over data updates and falls back to this range — an automatic x range was lost (null, then stuck at
    0..1: a blank plot) when a plot's height and data changed in the same redraw."""
    return {**scales, "x": up.Scale(time=False, range=(float(x[0]), float(x[-1])))}


def _fitting(plot) -> tuple[str, list[str]]:
    """``(title, series labels)`` of a plot: a uPlot handle or the arguments it is made with."""
    title, series = (plot["title"], plot["series"]) if isinstance(plot, dict) else (plot.title, plot.series)
    return title or "", [s.get("label", "") for s in series]


_ZERO = up.Series(label="0 kN", stroke="#868e96", width=1.0, dash=(4.0, 4.0))
_LIFT_OFF = up.Series(label="lift-off", scale="lift", stroke="rgba(224, 49, 49, 0.0)", width=0.0,
                      fill="rgba(224, 49, 49, 0.18)")


PANEL_WIDTH_PX = 384        # viser's control_width "large" (24 em of 16 px), set server-wide in explorer.app
PROJECTOR_WIDTH_PX = 600    # the panel's width in projector mode
PLOTS_WIDTH_PX = 400        # the Plots panel (docked at the left edge: the speed curve and the histories)
AFTER_PLOTS = 1e15          # GUI order of the history plots' options: after every plot (viser's counter is lower)
PROJECTOR_LINE_SCALE = 2.5  # × plot line widths in projector mode
# Projector mode's fonts: Mantine's size variables (every label, input, markdown text and plot legend of
# the panel uses them) raised inside the control panel only
PROJECTOR_STYLE = ("<style>[data-testid='floating-panel'] { --mantine-font-size-xs: 17px; "
                   "--mantine-font-size-sm: 20px; --mantine-font-size-md: 22px; --mantine-font-size-lg: 24px; "
                   "font-size: 20px; } [data-testid='floating-panel'] .u-legend { font-size: 18px; }</style>")


def _widen(series, factor: float) -> tuple:
    """uPlot ``series`` with every line width × ``factor`` (those without a width as they are), rounded
    to 1e-6 px so that on and off again gives the widths back exactly."""
    return tuple(up.Series(**{**s, "width": round(s["width"] * factor, 6)}) if "width" in s else s for s in series)


TYPED_HINT = ("a number, e.g. 87.5 or 0.5e2, read on the server when you click Set; "
              "out of range or not a number: refused with a message, the value in force stays")
SEED_HINT = (f"a whole number {ss.SEED[0]}-{ss.SEED[1]} (e.g. 42 or 0.5e2 = 50), read on the server when you click "
             "Set seed; anything else is refused with a message, the seed in force stays")
SWEEP_HINT = ("read on the server when you click Run sweep (a number, e.g. 60 or 0.6e2); out of range or not a "
              "number: refused with a message, the sweep fields show the sweep in force again")


def hide_number_boxes(*sliders) -> str:
    """A style sheet that hides the typed number box beside each of ``sliders`` (viser slider handles)."""
    rules = ", ".join(f"[id='{s._impl.uuid}'] + .mantine-NumberInput-root" for s in sliders)
    return f"<style>{rules} {{ display: none; }}</style>"


def scale_values(deck: float, road: float) -> str:
    """The View folder's line with the exaggerations in force (the sliders' number boxes are hidden)."""
    return f"Deflection ×{float(deck):g} · road ×{float(road):g}"


def rate_value(rate: float) -> str:
    """The Playback folder's line with the playback rate in force (the slider's number box is hidden)."""
    return f"Playback rate {float(rate):g}×"


class Panels:
    """Every GUI handle of one session (``gui`` is ``client.gui``)."""

    def __init__(self, gui, defaults: ss.Settings) -> None:
        self.gui = gui
        self.moment_plots: dict[str, object] = {}
        self.contact_plot = None
        self.sweep_plot = None
        self.reference: cmp.Reference | None = None    # compare mode's run, shown in every history plot
        self.preset = gui.add_dropdown("Lecture preset", (ss.NO_PRESET, *ss.LECTURE_PRESETS), initial_value=ss.NO_PRESET,
                                       hint="the paper's cases and two teaching cases: sets the controls and runs it")
        self.projector = gui.add_checkbox("Projector mode", False,
                                          hint="larger text, a wider panel and thicker plot lines, for a lecture hall")
        self.projector_style = gui.add_html("")       # the larger fonts' style sheet while projector mode is on
        self.line_scale = 1.0                         # × every plot line's width (PROJECTOR_LINE_SCALE when on)
        with gui.add_folder("Scenario"):
            self.speed = gui.add_slider("Speed [km/h]", min=ss.SPEED_KMH[0], max=ss.SPEED_KMH[1], step=1.0,
                                        initial_value=defaults.speed_kmh)
            self.speed.precision = 2      # km/h: a critical speed of the paper's grid (87.48) is shown as it is
            self.speed_typed = gui.add_text("Speed, typed (km/h)", f"{defaults.speed_kmh:g}", hint=TYPED_HINT)
            self.speed_set = gui.add_button("Set speed", hint="run at the speed typed above")
            self.road = gui.add_dropdown("Roughness", ss.ROADS, initial_value=defaults.road,
                                         hint="ISO 8608 class (random profile), smooth, or a (1-cos) bump at x = 3 m")
            self.bump = gui.add_slider("Bump height [cm]", min=ss.BUMP_HEIGHT_M[0] * 100,
                                       max=ss.BUMP_HEIGHT_M[1] * 100, step=0.5, initial_value=defaults.bump_height * 100)
            self.bump_typed = gui.add_text("Bump height, typed (cm)", f"{defaults.bump_height * 100:g}", hint=TYPED_HINT)
            self.bump_set = gui.add_button("Set bump height", hint="run with the bump height typed above")
            # every slider's own number box is hidden (set below, once they all exist): the browser strips
            # what it cannot parse ("1e9" -> 19)
            self.typed_style = gui.add_html("")
            self.layout = gui.add_dropdown("Span layout", tuple(ss.LAYOUTS), initial_value="2×15 m")
            self.spans = gui.add_text("Custom spans [m]", "15, 20",
                                      hint="1-5 spans of 5-60 m (whole metres), e.g. '15, 20'; choose 'custom'")
            self.vehicle = gui.add_dropdown("Vehicle", tuple(preset_names("vehicles")), initial_value=defaults.vehicle)
            self.contact = gui.add_dropdown("Tyre contact", ss.CONTACT_MODELS, initial_value=defaults.contact,
                                            hint="bilateral: the paper's linear tyre; unilateral: a wheel lifts off")
            self.seed = gui.add_text("Profile seed", str(defaults.seed), hint=SEED_HINT)
            self.seed_set = gui.add_button("Set seed", hint="run with the profile seed typed above")
            self.new_profile = gui.add_button("New profile", hint="next seed")
            self.status = gui.add_markdown("")
            # a run past the interactive budget, computed in the background (explorer.background)
            self.background_progress = gui.add_progress_bar(0.0, visible=False, animated=True)
            self.background_cancel = gui.add_button("Cancel run", visible=False, color="red", icon=viser.Icon.X,
                                                    hint="stop the run computed in the background; the run shown stays")
            self.event_note = gui.add_markdown("")    # vbi explore --scenario: the controls the file sets
        with gui.add_folder("Compare"):
            self.compare = gui.add_checkbox("Compare", False,
                                            hint="keep the run shown as a reference: a ghost beam in the scene and "
                                                 "a dashed series in every plot; then change the layout, speed …")
            self.compare_status = gui.add_markdown("")
        with gui.add_folder("View"):
            self.deck_scale = gui.add_slider("Deflection exaggeration ×", min=DECK_EXAGGERATION[0],
                                             max=DECK_EXAGGERATION[1], step=1, initial_value=1000)
            self.road_scale = gui.add_slider("Road exaggeration ×", min=ROAD_EXAGGERATION[0],
                                             max=ROAD_EXAGGERATION[1], step=1, initial_value=10,
                                             hint="road heights and suspension strokes; tyres are at true scale")
            self.scale_line = gui.add_markdown(scale_values(self.deck_scale.value, self.road_scale.value))
            self.road_warning = gui.add_markdown("")    # the road exaggeration digs the road into the deck
            self.follow = gui.add_checkbox("Follow truck", False)
            self.home = gui.add_button("Home view", icon=viser.Icon.HOME, hint="frame the whole bridge")
            self.arrow_note = gui.add_markdown(geo.ARROW_NOTE)
            self.view_status = gui.add_markdown("")
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.restart = gui.add_button("Restart", icon=viser.Icon.REFRESH)
            self.time = gui.add_slider("Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
            self.rate = gui.add_slider("Playback rate ×", min=ss.RATE[0], max=ss.RATE[1], step=0.1, initial_value=1.0)
            self.rate_line = gui.add_markdown(rate_value(self.rate.value))
            self.clock = gui.add_markdown("")
            self.playback_status = gui.add_markdown("")
        with gui.add_folder("Results"):
            self.readout = gui.add_markdown("Simulating …")
            self.events = gui.add_dropdown("Loss of contact", (NO_EVENTS,), initial_value=NO_EVENTS,
                                           hint="every interval a wheel lost contact: choose one to go there (paused)")
        # the plots in a panel of their own docked at the window's left edge, the controls docked at its
        # right edge: the speed curve and the history plots beside the scene and the controls (none below
        # the controls' fold), the scene between them and covered by neither (explorer.scene.home_view)
        self.plot_panel = gui.add_panel()
        # Its tab holds the plots themselves (no folders: their headers would take the room of a plot), the
        # speed curve (every run shown: its main factor at its speed) at the top, the history plots under it
        # (built with the first run, see build_plots), their options in a folder under them.
        self.plots_tab = self.plot_panel.add_tab("Plots", viser.Icon.CHART_LINE)
        with self.plots_tab:
            self.plots_style = gui.add_html(PLOTS_STYLE, order=0.0)
            self.plots = gui.add_folder("Plot options", order=AFTER_PLOTS)
        self.plot_panel.dock_left()
        self.plot_panel.set_width(PLOTS_WIDTH_PX)
        gui.main_panel.dock_right()
        self.speed_curve_plot = None
        self._speed_curve_labels: tuple = ()
        with self.plots:
            self.show_approach = gui.add_checkbox("Show approach", False, order=AFTER_PLOTS,
                                                  hint="plot the whole run, the approach included")
            self.x_axis = gui.add_dropdown("x axis", tuple(X_AXES), initial_value="time", order=AFTER_PLOTS + 1,
                                           hint="time, or the front axle's position (m from the bridge's left end)")
            self.tall_plots = gui.add_checkbox("Taller plots", False, order=AFTER_PLOTS + 2,
                                               hint="every history plot twice as tall, the panel scrolls (the corner "
                                                    "button of a plot opens it large)")
            self.plots_status = gui.add_markdown("", order=AFTER_PLOTS + 3)   # a rejected x axis or plot height
        with gui.add_folder("Speed sweep", expand_by_default=False):
            # text fields read when Run sweep is clicked (explorer.controls.typed_sweep), not number boxes
            self.sweep_from = gui.add_text("From [km/h]", "40", hint=SWEEP_HINT)
            self.sweep_to = gui.add_text("To [km/h]", "140", hint=SWEEP_HINT)
            self.sweep_step = gui.add_text("Step [km/h]", "5", hint=SWEEP_HINT)
            self.sweep_profiles = gui.add_text("Profiles", "5", hint=SWEEP_HINT)
            self.sweep_run = gui.add_button("Run sweep", icon=viser.Icon.CHART_LINE)
            self.sweep_progress = gui.add_progress_bar(0.0)
            self.sweep_status = gui.add_markdown("")
            self.sweep_holder = gui.add_folder("Factors vs speed")
            self.sweep_text = gui.add_markdown("")
            self.sweep_load = gui.add_button("Load critical-speed run", disabled=True)
        self.recording = gui.add_folder("Recording", expand_by_default=False)
        self.typed_style.content = hide_number_boxes(self.speed, self.bump, self.deck_scale, self.road_scale,
                                                     self.time, self.rate)

    # -- plots -------------------------------------------------------------------
    def build_plots(self, run: ScenarioRun) -> None:
        """(Re)create the history plots for ``run``'s sections and axles, every plot of the Plots panel
        :meth:`fit_plots` tall."""
        for handle in list(self.moment_plots.values()) + [self.contact_plot]:
            if handle is not None:
                handle.remove()
        self.moment_plots = {}
        idx = plot_indices(len(run.result.time), start=history_start(run, self.show_approach.value))
        position, ref = self.position_axis, self.reference
        x_label = X_AXES[self.x_axis.value]
        plots = {}                      # name → the add_uplot arguments
        for section in run.model.sections:
            kind = "sagging" if section.kind == "sagging" else "hogging"
            data = _moment_plot(run, section, idx, 0.0, position, ref)
            refs = (ref.label,) if len(data) == 5 else ()
            note = f" — {cmp.NO_REFERENCE_DECK}" if ref is not None and not refs else ""
            plots[section.name] = dict(
                data=data, series=_widen(_series(["total", "static"], x_label=x_label, reference=refs), self.line_scale),
                title=f"{section.name} ({kind}, x = {section.x:g} m): moment [kN·m]{note}",
                scales=_pinned_x(_NOW_SCALE, data[0]), axes=_AXES)
        labels = axle_labels(run)
        refs = () if ref is None else tuple(f"ref axle {i + 1}" for i in range(ref.run.scenario.vehicle.n_axles))
        data = _contact_plot(run, idx, 0.0, position, ref)
        contact = dict(
            data=data, series=_widen(_series(labels, (_ZERO, _LIFT_OFF), x_label, refs), self.line_scale),
            title=("Contact force per axle [kN] (vehicle.axle)" if hasattr(run, "event") else
                   "Contact force per axle [kN]") + (f" (dashed: {ref.label})" if ref is not None else ""),
            scales=_pinned_x(_CONTACT_SCALES, data[0]), axes=_CONTACT_AXES)
        speed = [] if self.speed_curve_plot is None else [_fitting(self.speed_curve_plot)]
        height = fitted_height([*speed, *(_fitting(kw) for kw in (*plots.values(), contact))])
        history = height * (TALL_PLOTS if self.tall_plots.value else 1)
        with self.plots_tab:
            for i, (name, kw) in enumerate(plots.items()):
                self.moment_plots[name] = self.gui.add_uplot(**kw, height=history, order=HISTORY_ORDER + i)
            self.contact_plot = self.gui.add_uplot(**contact, height=history, order=HISTORY_ORDER + len(plots))
        if self.speed_curve_plot is not None and self.speed_curve_plot.height != height:
            self.speed_curve_plot.height = height
        self._idx, self._run, self._x = idx, run, plot_x(run, idx, position)

    def panel_plots(self) -> list:
        """The plots the Plots panel shows, top to bottom: the speed curve, the moment plots, the contact plot."""
        return [h for h in (self.speed_curve_plot, *self.moment_plots.values(), self.contact_plot) if h is not None]

    def plot_height(self) -> int:
        """The canvas height (px) every plot of the Plots panel shares (:func:`fitted_height`); the history
        plots are :data:`TALL_PLOTS` times as tall with *Taller plots*."""
        return fitted_height([_fitting(h) for h in self.panel_plots()])

    def fit_plots(self) -> None:
        """Give every plot of the Plots panel its height (:meth:`plot_height`; the browser redraws those
        that change)."""
        height = self.plot_height()
        for handle in self.panel_plots():
            tall = TALL_PLOTS if self.tall_plots.value and handle is not self.speed_curve_plot else 1
            if handle.height != height * tall:
                handle.height = height * tall

    @property
    def position_axis(self) -> bool:
        """True when the history plots' x axis is the front axle's position (m), not the time (s)."""
        return self.x_axis.value == "front-axle position"

    def set_plot_height(self) -> None:
        """*Taller plots* changed: every plot's height again (:meth:`fit_plots`)."""
        self.fit_plots()

    def window_start(self, run: ScenarioRun) -> float:
        """Time (s) the history plots start at, and the playback loop: 0 with *Show approach*, else
        :data:`APPROACH_SHOWN_S` before the front axle reaches the deck."""
        return float(run.result.time[history_start(run, self.show_approach.value)])

    def update_plots(self, run: ScenarioRun, t: float = 0.0) -> None:
        """New data for the history plots of ``run`` (same sections and axles as the plots built), over
        the window of :func:`history_start`, the marker at ``t`` (s)."""
        idx = plot_indices(len(run.result.time), start=history_start(run, self.show_approach.value))
        position, ref = self.position_axis, self.reference
        x = plot_x(run, idx, position)
        rescale = (x[0], x[-1]) != (self._x[0], self._x[-1])      # the x range pinned anew (the plot redrawn)
        for section in run.model.sections:
            handle = self.moment_plots[section.name]
            if rescale:
                handle.scales = _pinned_x(_NOW_SCALE, x)
            handle.data = _moment_plot(run, section, idx, t, position, ref)
        if rescale:
            self.contact_plot.scales = _pinned_x(_CONTACT_SCALES, x)
        self.contact_plot.data = _contact_plot(run, idx, t, position, ref)
        self._idx, self._run, self._x = idx, run, x

    def update_markers(self, t: float) -> None:
        """Move the current-time marker of every history plot to ``t`` (s)."""
        time_s = self._run.result.time[self._idx]
        mark = marker(time_s, t)
        for handle in self.moment_plots.values():
            set_plot_data(handle, (*handle.data[:-1], mark))
        if self.contact_plot is not None:
            set_plot_data(self.contact_plot, (*self.contact_plot.data[:-1], mark))

    def show_events(self, run: ScenarioRun) -> dict[str, dict]:
        """List ``run``'s losses of contact in the dropdown (the first :data:`MAX_EVENTS`); returns label → event."""
        events = {event_label(e): e for e in contact_events(run)[:MAX_EVENTS]}
        labels = (EVENTS_PROMPT, *events) if events else (NO_EVENTS,)
        self.events.options = labels
        self.events.value = labels[0]
        return events

    def set_projector(self, on: bool) -> None:
        """Projector mode on or off: the panel :data:`PROJECTOR_WIDTH_PX` wide (else viser's "large",
        :data:`PANEL_WIDTH_PX`), the panel's fonts from :data:`PROJECTOR_STYLE` and every plot's lines
        :data:`PROJECTOR_LINE_SCALE` times as thick (plots built later too)."""
        scale = PROJECTOR_LINE_SCALE if on else 1.0
        self.gui.main_panel.set_width(PROJECTOR_WIDTH_PX if on else PANEL_WIDTH_PX)
        self.projector_style.content = PROJECTOR_STYLE if on else ""
        for handle in self.uplots():
            handle.series = _widen(handle.series, scale / self.line_scale)
        self.line_scale = scale

    def uplots(self) -> list:
        """Every uPlot handle of the panel now."""
        return [h for h in (*self.moment_plots.values(), self.contact_plot, self.speed_curve_plot, self.sweep_plot)
                if h is not None]

    def show_speed_curve(self, curves: dict[str, dict[float, float]], current: tuple[str, float]) -> None:
        """Plot every series of ``curves`` (label → speed km/h → factor) as points joined in speed order,
        the current run (``(label, speed)``) marked; the plot is rebuilt only when the series change."""
        data = speed_curve_data(curves, current)
        labels = tuple(curves)
        y_range = factor_range(data[1:-1])
        if self.speed_curve_plot is not None and (labels, y_range) == self._speed_curve_labels:
            self.speed_curve_plot.data = data
            return
        if self.speed_curve_plot is not None:
            self.speed_curve_plot.remove()
        series = [up.Series(label="v [km/h]")] + [
            up.Series(label=n, stroke=SERIES_COLOURS[i % len(SERIES_COLOURS)], width=1.6, spanGaps=True,
                      points={"show": True, "size": 7}) for i, n in enumerate(labels)]
        series.append(up.Series(label="this run", stroke="#e03131", width=0.0,
                                points={"show": True, "size": 14, "width": 3, "fill": "rgba(0,0,0,0)"}))
        title = "Factor vs speed (every run shown)"
        series = _widen(series, self.line_scale)
        history = [_fitting(h) for h in (*self.moment_plots.values(), self.contact_plot) if h is not None]
        height = fitted_height([(title, [s["label"] for s in series]), *history])
        with self.plots_tab:
            self.speed_curve_plot = self.gui.add_uplot(data=data, series=series, title=title, height=height,
                                                       scales={"x": up.Scale(time=False, range=SPEED_CURVE_X),
                                                               "y": up.Scale(range=y_range)},
                                                       axes=_SPEED_CURVE_AXES, order=SPEED_CURVE_ORDER)
        self._speed_curve_labels = (labels, y_range)
        self.fit_plots()        # a legend of more lines: every plot a little lower

    def show_sweep(self, result: SweepResult, critical: tuple[str, Critical]) -> None:
        """Plot the sweep's mean factors over speed, each with a band of ± one standard deviation over
        the profiles, and mark the ``critical`` ``(factor, Critical)``: the highest mean's speed."""
        if self.sweep_plot is not None:
            self.sweep_plot.remove()
        names = result.factor_names
        series, bands = [up.Series(label="v [km/h]")], []
        for i, n in enumerate(names):
            colour = SERIES_COLOURS[i % len(SERIES_COLOURS)]
            series += [up.Series(label=n, stroke=colour, width=1.6),
                       up.Series(label=f"{n} + σ", stroke=cmp.lighter(colour, 0.5), width=0.6),
                       up.Series(label=f"{n} − σ", stroke=cmp.lighter(colour, 0.5), width=0.6)]
            bands.append(up.Band(series=(3 * i + 2, 3 * i + 3), fill=cmp.lighter(colour, 0.15)))
        name, crit = critical
        series.append(up.Series(label=f"critical: {name} {crit.mean:.3f} at {crit.speed_kmh:g} km/h", stroke="#e03131",
                                width=0.0, points={"show": True, "size": 12, "width": 3, "fill": "rgba(0,0,0,0)"}))
        data = sweep_plot_data(result, critical)
        with self.sweep_holder:
            self.sweep_plot = self.gui.add_uplot(
                data=data, series=_widen(series, self.line_scale), bands=tuple(bands), aspect=1.3,
                title="Mean factor vs speed, ± 1 std over the profiles", scales={"x": up.Scale(time=False),
                                                             "y": up.Scale(range=factor_range(data[1:]))})


def sweep_plot_data(result: SweepResult, critical: tuple[str, Critical]) -> tuple[np.ndarray, ...]:
    """The sweep plot's data: the speeds (km/h); per factor its mean, mean + std and mean − std over the
    profiles (sample std, :meth:`engine.study.SweepResult.std`); the critical factor's mean at the
    critical speed (NaN at the other speeds)."""
    rows = []
    for n in result.factor_names:
        mean, std = result.mean(n), result.std(n)
        rows += [mean, mean + std, mean - std]
    name, crit = critical
    mark = np.full(len(result.speeds_kmh), np.nan)
    mark[crit.index] = result.mean(name)[crit.index]
    return (np.asarray(result.speeds_kmh, float), *[np.asarray(r, float) for r in rows], mark)


MAX_CURVES = len(SERIES_COLOURS)   # series of the Speed curve plot (the oldest is dropped beyond)


def main_factor(run: ScenarioRun) -> str:
    """The factor the Speed curve plots for ``run``'s layout: ``DAF`` (mid-span sagging) on one span,
    ``SDAF1`` (the first span's mid-span sagging) on a continuous bridge."""
    return "SDAF1" if run.model.bridge.is_continuous else "DAF"


def curve_label(run: ScenarioRun, settings: ss.Settings) -> str:
    """The Speed curve series of a run: bridge layout, vehicle, road class (a bump with its height, a
    unilateral tyre named) and the factor plotted; the seed and profile are not in it (a later profile
    replaces the point at its speed)."""
    road = f"bump {settings.bump_height * 100:g} cm" if settings.road == "bump" else settings.road
    contact = ", unilateral" if settings.contact != "bilateral" else ""
    spans = "+".join(f"{s:g}" for s in settings.spans)
    return f"{spans} m · {settings.vehicle} · {road}{contact}: {main_factor(run)}"


def factor_range(rows) -> tuple[float, float]:
    """The Speed curve's y range: the factors' extremes (NaN skipped) widened to whole hundredths with at
    least 0.02 of room each side (uPlot's own range would be NaN over a series' gaps)."""
    values = np.concatenate([np.asarray(r, float) for r in rows])
    values = values[np.isfinite(values)]
    lo, hi = (float(values.min()), float(values.max())) if len(values) else (1.0, 1.0)
    return float(np.floor(lo * 100 - 2) / 100), float(np.ceil(hi * 100 + 2) / 100)


def speed_curve_data(curves: dict[str, dict[float, float]], current: tuple[str, float]) -> tuple[np.ndarray, ...]:
    """The Speed curve plot's data: the speeds of every series (sorted, km/h), one row per series
    (NaN where it has no run at that speed) and the marker of the current run (NaN elsewhere)."""
    speeds = np.array(sorted({v for points in curves.values() for v in points}), float)
    rows = [np.array([points.get(v, np.nan) for v in speeds], float) for points in curves.values()]
    label, speed = current
    now = np.array([curves[label][v] if v == speed else np.nan for v in speeds], float)
    return (speeds, *rows, now)


def show_road_warning(session) -> None:
    """Warn in the panel while the road exaggeration in force draws the road into the deck
    (:func:`explorer.scene.road_warning`)."""
    text = geo.road_warning(session.view.road_heights, session.view.scale.road, ROAD_EXAGGERATION[1])
    if session.panels.road_warning.content != text:
        session.panels.road_warning.content = text
