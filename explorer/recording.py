"""Rerun recordings (.rrd) of single crossings (sweeps: :mod:`explorer.sweep_recording`).

Pure ``log_*`` functions write engine results to a :class:`rerun.RecordingStream`;
:func:`save_run_recording` (and :mod:`explorer.sweep_recording`'s savers) write complete files (temporary name in the same folder, renamed when complete) that
carry their default blueprint (:mod:`explorer.blueprints`), so they open laid out in
``rerun FILE.rrd``. Nothing is spawned, no network is used, and nothing is simulated here: the
runs come from the engine (:func:`engine.scenario.run_scenario`, :func:`engine.study.critical_runs`).

Entity paths and units of a single-run recording (timelines ``time``, a duration in s
from the start of the run, and ``step``, the integration step number):

* ``/moment/<section>/total`` and ``/moment/<section>/static`` — bending moment (N·m,
  sagging positive) at every reference section (``C1, B1, C2, …``), every step;
  ``/moment/<section>/max`` — one marker at the largest total magnitude;
* ``/contact/axle<i>/total`` — total tyre force ``P_i`` + dynamic (N, compression
  positive), every step; ``/contact/axle<i>/loss_of_contact`` — markers at the steps
  where it is ``<= 0``;
* ``/vehicle/displacement/<dof>`` (m, upward) and ``/vehicle/pitch/<dof>`` (rad, front up);
* ``/world/beam`` — the deflected beam (``LineStrips3D``, x along the bridge, z the
  deflection in m, upward) at about :data:`BEAM_FPS` frames per simulated second, under a
  static vertical exaggeration (``Transform3D`` scale, stored values are true metres);
  ``/world/beam/axles`` — axles on the deflected deck (``Points3D``, same frames);
  ``/world/beam/sections`` and ``/world/beam/supports`` — labelled static points;
* ``/world/road/profile`` — the road profile (static ``LineStrips3D``, heights in m, its
  own exaggeration) and ``/world/road/wheels`` — the contact points on it;
* ``/shear/<V0R, V1L, …>/total`` and ``.../static`` — shear force (N, ``V = dM/dx``) one element
  from every support, every step; ``/shear_factors`` (static ``AnyValues``);
* ``/summary`` (``TextDocument``, markdown), ``/factors`` (static ``AnyValues``: every
  factor, dimensionless) and ``/events`` (``TextLog``: loss and regain of contact, the
  instants of the largest moments).
"""

from __future__ import annotations

import errno
import math
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import rerun as rr

from engine.errors import InputError
from engine.factors import shear_sections
from engine.files import atomic_file
from engine.scenario import ScenarioRun

from . import blueprints

APP_ID = "vbi-explorer"
BEAM_FPS = 30.0            # frames per simulated second of the 3D beam and axles
SPEED_STEPS_PER_KMH = 100  # the ``speed`` sequence timeline counts 0.01 km/h
BEAM_VIEW_FRACTION = 0.05  # largest deflection drawn as this fraction of the bridge length
ROAD_VIEW_FRACTION = 0.03  # largest road height drawn as this fraction of the bridge length
MAX_ROAD_POINTS = 50_000   # the drawn road profile is thinned to at most about this many points
ROAD_OFFSET_Y = -4.0       # m: the road profile is drawn beside the beam, not on it
CURVE_ASPECT = 0.5         # 2D DAF curves: height of the factor range / width of the speed range

AXLE_COLORS = [(230, 85, 13), (49, 130, 189), (49, 163, 84), (117, 107, 177), (214, 39, 40),
               (140, 86, 75), (227, 119, 194), (127, 127, 127), (188, 189, 34), (23, 190, 207)]
CURVE_COLORS = AXLE_COLORS


# ---------------------------------------------------------------------------
# small helpers
# ---------------------------------------------------------------------------
def _safe(text: str) -> str:
    """``text`` reduced to characters that are safe in file names and entity path parts."""
    return re.sub(r"[^A-Za-z0-9.+-]+", "_", str(text)).strip("_") or "unnamed"


def _nice_scale(value: float) -> float:
    """The largest of 1, 2, 5 × 10^n not above ``value`` (>= 1); 1 for non-positive input."""
    if not math.isfinite(value) or value <= 1.0:
        return 1.0
    exponent = math.floor(math.log10(value))
    for mantissa in (5.0, 2.0, 1.0):
        if mantissa * 10**exponent <= value:
            return mantissa * 10**exponent
    return 10.0**exponent  # pragma: no cover


def _speed_label(speed_kmh: float) -> str:
    """``97.2`` for 97.2 km/h, ``100`` for 100 km/h (0.01 km/h resolution)."""
    return f"{speed_kmh:.2f}".rstrip("0").rstrip(".")


def speed_sequence(speeds_kmh) -> np.ndarray:
    """Speeds (km/h) as the integer ``speed`` timeline (units of 0.01 km/h)."""
    return np.round(np.asarray(speeds_kmh, dtype=float) * SPEED_STEPS_PER_KMH).astype(np.int64)


def beam_frames(n_t: int, dt: float, fps: float = BEAM_FPS) -> np.ndarray:
    """Step indices of the 3D frames: every ``round(1 / (fps·dt))``-th step and the last one."""
    stride = max(1, int(round(1.0 / (fps * dt))))
    frames = np.arange(0, n_t, stride)
    if frames[-1] != n_t - 1:
        frames = np.append(frames, n_t - 1)
    return frames


def vehicle_dof_names(vehicle) -> list[tuple[str, str]]:
    """``(group, name)`` of every vehicle DOF in the engine's order.

    ``group`` is ``"displacement"`` (m, upward: body bounce, axle vertical) or ``"pitch"``
    (rad, front up).
    """
    names: list[tuple[str, str] | None] = [None] * vehicle.n_dof
    for b in range(len(vehicle.bodies)):
        names[2 * b] = ("displacement", f"body{b + 1}_bounce")
        names[2 * b + 1] = ("pitch", f"body{b + 1}_pitch")
    for i, d in enumerate(vehicle.axle_dof):
        if d >= 0:
            names[d] = ("displacement", f"axle{i + 1}_vertical")
    return [n if n is not None else ("displacement", f"dof{k + 1}") for k, n in enumerate(names)]


def _check_profile(run: ScenarioRun, profile: int) -> None:
    if run.result is None:
        raise InputError("recording: the run has no time histories (run it with histories=True)")
    n_p = run.result.n_profiles
    if isinstance(profile, bool) or not isinstance(profile, (int, np.integer)) or not 0 <= profile < n_p:
        raise InputError(f"profile: must be an integer in 0..{n_p - 1}, got {profile!r}")


def _duration(seconds) -> np.ndarray:
    """Seconds as ``timedelta64[ns]``, rounded to the nearest ns (rerun would truncate floats)."""
    return np.round(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64).astype("timedelta64[ns]")


def _set_time(rec: rr.RecordingStream, seconds: float, step: int) -> None:
    rec.set_time("time", duration=_duration(seconds)[()])
    rec.set_time("step", sequence=int(step))


def _indexes(time: np.ndarray, steps: np.ndarray) -> list[rr.TimeColumn]:
    return [rr.TimeColumn("time", duration=_duration(time)), rr.TimeColumn("step", sequence=steps)]


def _scalars(rec: rr.RecordingStream, path: str, time: np.ndarray, steps: np.ndarray, values: np.ndarray) -> None:
    rec.send_columns(path, indexes=_indexes(time, steps), columns=rr.Scalars.columns(scalars=values))


# ---------------------------------------------------------------------------
# single runs
# ---------------------------------------------------------------------------
def view_scales(run: ScenarioRun, profile: int = 0) -> tuple[float, float]:
    """Vertical exaggerations ``(beam, road)`` of the 3D view (dimensionless, 1, 2, 5 × 10^n)."""
    r = run.result
    length = run.model.length
    w_max = float(np.max(np.abs(r.deflection[profile]))) if r.deflection.size else 0.0
    h_max = float(np.max(np.abs(run.road.heights[min(profile, run.road.heights.shape[0] - 1)])))
    beam = _nice_scale(BEAM_VIEW_FRACTION * length / w_max) if w_max > 0 else 1.0
    road = _nice_scale(ROAD_VIEW_FRACTION * length / h_max) if h_max > 0 else 1.0
    return beam, road


def log_shear(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0) -> None:
    """Total and static shear force (N, ``V = dM/dx``) one element from every support (``V0R``, ``V1L``, …,
    :func:`engine.factors.shear_sections`) at ``/shear/<name>``, and their amplification factors at
    ``/shear_factors``."""
    r = run.result
    steps = np.arange(len(r.time))
    for name, node in shear_sections(run.model).items():
        base = f"/shear/{name}"
        rec.log(f"{base}/total", rr.SeriesLines(names=f"{name} total", widths=2.0), static=True)
        rec.log(f"{base}/static", rr.SeriesLines(names=f"{name} static", colors=(150, 150, 150), widths=1.5),
                static=True)
        _scalars(rec, f"{base}/total", r.time, steps, r.shears[profile, :, node])
        _scalars(rec, f"{base}/static", r.time, steps, r.static_shears[:, node])
    if run.factors.shear:
        rec.log("/shear_factors", rr.AnyValues(**{name: float(v.factor[profile]) for name, v in
                                                 run.factors.shear.items()}), static=True)


def log_moments(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0) -> None:
    """Total and static bending moment (N·m, sagging positive) at every reference section."""
    r = run.result
    steps = np.arange(len(r.time))
    for s in run.model.sections:
        base = f"/moment/{s.name}"
        total = r.moments[profile, :, s.node]
        rec.log(f"{base}/total", rr.SeriesLines(names=f"{s.name} total", widths=2.0), static=True)
        rec.log(f"{base}/static", rr.SeriesLines(names=f"{s.name} static", colors=(150, 150, 150), widths=1.5),
                static=True)
        _scalars(rec, f"{base}/total", r.time, steps, total)
        _scalars(rec, f"{base}/static", r.time, steps, r.static_moments[:, s.node])
        k = int(np.argmax(total) if s.kind == "sagging" else np.argmin(total))
        rec.log(f"{base}/max", rr.SeriesPoints(names=f"{s.name} largest {s.kind}", markers="diamond",
                                               marker_sizes=6.0, colors=(214, 39, 40)), static=True)
        _scalars(rec, f"{base}/max", r.time[k:k + 1], steps[k:k + 1], total[k:k + 1])
        _set_time(rec, r.time[k], k)
        rec.log("/events", rr.TextLog(
            f"{s.name}: largest total {s.kind} moment {abs(total[k]) / 1e3:.1f} kN·m at t = {r.time[k]:.3f} s "
            f"(front axle at x = {r.front_position[k]:.2f} m)", level="INFO"))
    rec.reset_time()


def log_contact(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0) -> None:
    """Total contact force per axle (N, compression positive) and the loss-of-contact instants (force <= 0)."""
    r = run.result
    for i in range(r.contact_forces.shape[2]):
        _log_axle_contact(rec, r, profile, i, f"/contact/axle{i + 1}", f"axle {i + 1}", AXLE_COLORS[i % len(AXLE_COLORS)])
    rec.reset_time()


def _log_axle_contact(rec: rr.RecordingStream, r, profile: int, i: int, base: str, label: str, color) -> None:
    """Axle ``i``'s total contact force (N) at ``base/total``, its loss-of-contact markers at
    ``base/loss_of_contact`` and the losses and regains of contact in ``/events``, named ``label``."""
    steps = np.arange(len(r.time))
    force = r.contact_forces[profile, :, i]
    rec.log(f"{base}/total", rr.SeriesLines(names=label, colors=color, widths=1.5), static=True)
    _scalars(rec, f"{base}/total", r.time, steps, force)
    lost = force <= 0.0
    if not np.any(lost):
        return
    rec.log(f"{base}/loss_of_contact", rr.SeriesPoints(names=f"{label} loss of contact", markers="cross",
                                                       marker_sizes=5.0, colors=(214, 39, 40)), static=True)
    _scalars(rec, f"{base}/loss_of_contact", r.time[lost], steps[lost], force[lost])
    starts = np.nonzero(lost & ~np.concatenate([[False], lost[:-1]]))[0]
    ends = np.nonzero(~lost & np.concatenate([[False], lost[:-1]]))[0]
    for k, level, verb in [(k, "WARN", "loses") for k in starts] + [(k, "INFO", "regains") for k in ends]:
        _set_time(rec, r.time[k], k)
        rec.log("/events", rr.TextLog(
            f"{label} {verb} contact at t = {r.time[k]:.3f} s, x = {r.axle_positions[k, i]:.2f} m "
            f"(total force {force[k] / 1e3:.2f} kN)", level=level))


def log_vehicle(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0) -> None:
    """Vehicle DOFs: bounce and axle displacements (m, upward), pitch (rad, front up)."""
    r = run.result
    steps = np.arange(len(r.time))
    for d, (group, name) in enumerate(vehicle_dof_names(run.scenario.vehicle)):
        rec.log(f"/vehicle/{group}/{name}", rr.SeriesLines(names=name), static=True)
        _scalars(rec, f"/vehicle/{group}/{name}", r.time, steps, r.vehicle_displacements[profile, :, d])


def log_beam(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0, fps: float = BEAM_FPS,
             labels: list[str] | None = None) -> None:
    """The deflected beam, the axles on it and its supports and sections in the 3D view ``/world``.

    Positions in m (x along the bridge from its left end, y across, z upward). The beam
    entity carries a static ``Transform3D`` scale ``(1, 1, beam exaggeration)``. ``labels``: one per
    axle (default its number).
    """
    r, model = run.result, run.model
    beam_scale, _ = view_scales(run, profile)
    x = r.x_nodes
    frames = beam_frames(len(r.time), r.dt, fps)
    n_f, n_n = len(frames), len(x)
    rec.log("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rec.log("/world/beam", rr.Transform3D(scale=[1.0, 1.0, beam_scale]), static=True)
    rec.log("/world/beam", rr.LineStrips3D.from_fields(colors=(40, 40, 40),
                                                       radii=rr.components.Radius.ui_points(2.5)), static=True)
    strips = np.zeros((n_f, n_n, 3))
    strips[:, :, 0] = x
    strips[:, :, 2] = r.deflection[profile][frames]
    indexes = _indexes(r.time[frames], frames)
    rec.send_columns("/world/beam", indexes=indexes,
                     columns=rr.LineStrips3D.columns(strips=list(strips)).partition(np.ones(n_f, dtype=int)))
    rec.log("/world/beam/undeformed", rr.LineStrips3D([[[x[0], 0, 0], [x[-1], 0, 0]]], colors=(190, 190, 190),
                                                       radii=rr.components.Radius.ui_points(1.0)), static=True)
    xs = x[model.support_nodes]
    rec.log("/world/beam/supports", rr.Points3D(np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]),
                                                radii=rr.components.Radius.ui_points(6.0), colors=(90, 90, 90)),
            static=True)
    xc = np.array([s.x for s in model.sections])
    rec.log("/world/beam/sections", rr.Points3D(np.column_stack([xc, np.zeros_like(xc), np.zeros_like(xc)]),
                                                radii=rr.components.Radius.ui_points(4.0), colors=(214, 39, 40),
                                                labels=[s.name for s in model.sections], show_labels=True), static=True)
    # axles on the deflected deck (linear interpolation between nodes; 0 off the deck)
    axle_x = r.axle_positions[frames]                                        # (n_f, n_axles)
    n_axles = axle_x.shape[1]
    w = r.deflection[profile][frames]
    axle_z = np.stack([np.interp(axle_x[f], x, w[f], left=0.0, right=0.0) for f in range(n_f)])
    points = np.stack([axle_x, np.zeros_like(axle_x), axle_z], axis=-1).reshape(-1, 3)
    colors = [AXLE_COLORS[i % len(AXLE_COLORS)] for i in range(n_axles)]
    rec.log("/world/beam/axles", rr.Points3D.from_fields(radii=rr.components.Radius.ui_points(7.0), colors=colors,
                                                         labels=labels or [str(i + 1) for i in range(n_axles)]),
            static=True)
    rec.send_columns("/world/beam/axles", indexes=indexes,
                     columns=rr.Points3D.columns(positions=points).partition(np.full(n_f, n_axles)))


def log_road(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0, fps: float = BEAM_FPS) -> None:
    """The road profile (static strip, heights in m, upward; thinned to about :data:`MAX_ROAD_POINTS`
    samples) and the tyre contact points on it (m, the engine's road height under each axle)."""
    r = run.result
    _, road_scale = view_scales(run, profile)
    heights = run.road.heights[min(profile, run.road.heights.shape[0] - 1)]
    rec.log("/world/road", rr.Transform3D(translation=[0.0, ROAD_OFFSET_Y, 0.0], scale=[1.0, 1.0, road_scale]),
            static=True)
    keep = np.arange(0, len(run.road.x), max(1, math.ceil(len(run.road.x) / MAX_ROAD_POINTS)))
    keep = np.union1d(keep, [len(run.road.x) - 1])     # a long profile file is thinned for drawing only
    strip = np.column_stack([run.road.x[keep], np.zeros(len(keep)), heights[keep]])
    rec.log("/world/road/profile", rr.LineStrips3D([strip], colors=(120, 100, 60),
                                                   radii=rr.components.Radius.ui_points(1.5),
                                                   labels=["road"]),
            static=True)
    frames = beam_frames(len(r.time), r.dt, fps)
    axle_x = r.axle_positions[frames]
    n_f, n_axles = axle_x.shape
    z = r.road_heights[profile][frames]
    points = np.stack([axle_x, np.zeros_like(axle_x), z], axis=-1).reshape(-1, 3)
    rec.log("/world/road/wheels", rr.Points3D.from_fields(
        radii=rr.components.Radius.ui_points(5.0),
        colors=[AXLE_COLORS[i % len(AXLE_COLORS)] for i in range(n_axles)]), static=True)
    rec.send_columns("/world/road/wheels", indexes=_indexes(r.time[frames], frames),
                     columns=rr.Points3D.columns(positions=points).partition(np.full(n_f, n_axles)))


def run_summary_markdown(run: ScenarioRun, profile: int = 0, note: str | None = None) -> str:
    """Markdown text of the scenario, the factors, the sections and the contact minima of one profile."""
    sc, f, r = run.scenario, run.factors, run.result
    beam_scale, road_scale = view_scales(run, profile)
    lines = [
        f"# {sc.vehicle.name} on {sc.bridge.name} at {sc.speed_kmh:.2f} km/h",
        "",
        f"Road: {sc.road.describe()}" + (f" — {note}" if note else "") + ".  ",
        f"{r.n_steps} steps of {sc.dt:g} s ({sc.integrator}), approach {sc.approach:g} m.",
        "",
        "## Amplification factors",
        "",
        "| factor | value |",
        "|---|---|",
        *[f"| {name} | {float(v[profile]):.4f} |" for name, v in f.values.items()],
        "",
        "## Reference sections",
        "",
        "| section | kind | x (m) | static max (kN·m) | total max (kN·m) | max deflection (mm) |",
        "|---|---|---|---|---|---|",
        *[f"| {name} | {s.section.kind} | {s.section.x:.2f} | {s.static_max_moment / 1e3:.1f} | "
          f"{float(s.total_max_moment[profile]) / 1e3:.1f} | {float(s.max_deflection[profile]) * 1e3:.3f} |"
          for name, s in f.sections.items()],
        "",
        "## Contact",
        "",
        "| axle | static load (kN) | min total force (kN) |",
        "|---|---|---|",
        *[f"| {i + 1} | {p / 1e3:.1f} | {c / 1e3:.2f}{' **loss of contact**' if c <= 0 else ''} |"
          for i, (p, c) in enumerate(zip(sc.vehicle.static_loads, f.min_contact_force[profile]))],
        "",
        "## 3D view",
        "",
        f"Vertical exaggeration: beam ×{beam_scale:g}, road ×{road_scale:g} (road drawn {abs(ROAD_OFFSET_Y):g} m "
        "beside the beam). Stored values are true metres; moments in N·m (sagging positive), "
        "contact forces in N (compression positive, ≤ 0 = loss of contact).",
    ]
    return "\n".join(lines)


def log_factors(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0, note: str | None = None) -> None:
    """The factors as static ``AnyValues`` at ``/factors`` and the markdown summary at ``/summary``."""
    rec.log("/factors", rr.AnyValues(**{name: float(v[profile]) for name, v in run.factors.values.items()}),
            static=True)
    rec.log("/summary", rr.TextDocument(run_summary_markdown(run, profile, note), media_type=rr.MediaType.MARKDOWN),
            static=True)


def log_run(rec: rr.RecordingStream, run: ScenarioRun, profile: int = 0, note: str | None = None) -> None:
    """Log profile ``profile`` of ``run`` (a run with histories) to ``rec``; see the module docstring."""
    _check_profile(run, profile)
    log_factors(rec, run, profile, note)
    log_moments(rec, run, profile)
    log_shear(rec, run, profile)
    log_contact(rec, run, profile)
    log_vehicle(rec, run, profile)
    log_beam(rec, run, profile)
    log_road(rec, run, profile)


# ---------------------------------------------------------------------------
# files
# ---------------------------------------------------------------------------
def check_rrd_path(path_text, field: str = "rrd") -> Path:
    """``path_text`` as a :class:`Path` if it ends in ``.rrd`` and its folder exists, else :class:`InputError`."""
    from engine.errors import check_output_path

    return check_output_path(field, str(path_text), (".rrd",))


def write_recording(path, blueprint, log: Callable[[rr.RecordingStream], None], name: str | None = None) -> Path:
    """Write a recording to ``path`` atomically: log to a temporary file in the same folder, then rename.

    On any error (or interruption) the temporary file is removed and nothing is left at ``path``.
    """
    path = check_rrd_path(path)
    rec = rr.RecordingStream(APP_ID, send_properties=False)
    with atomic_file(path) as tmp:
        try:
            _file_io(lambda: rec.save(tmp, default_blueprint=blueprint), path)
            if name:
                rec.send_recording_name(name)
            log(rec)
            _file_io(rec.flush, path)
        finally:
            rec.disconnect()          # the file is closed before it is renamed or removed
    return path


def _file_io(call: Callable[[], object], path: Path) -> None:
    """``call()``; rerun reports a file it cannot write as a RuntimeError: make it the OSError it is."""
    try:
        call()
    except RuntimeError as exc:
        raise OSError(errno.EIO, str(exc).splitlines()[0] if str(exc) else "rerun could not write", str(path)) from None


def save_run_recording(run: ScenarioRun, path, profile: int = 0, note: str | None = None) -> Path:
    """Save one crossing as a rerun recording.

    Parameters
    ----------
    run : ScenarioRun
        A run with histories (``run_scenario(..., histories=True)``).
    path : str or Path
        Destination ``.rrd``; its folder must exist. Written to a temporary file in the same
        folder and renamed when complete; on any error nothing is left (an existing file is
        kept unchanged).
    profile : int
        Road profile (index into the run's batch) to record.
    note : str, optional
        Added to the summary text (e.g. which sweep profile this is).

    Returns
    -------
    Path
        ``path``. The file holds what :func:`log_run` logs (timelines ``time`` in s and
        ``step``; moments N·m sagging positive, forces N compression positive, displacements
        m upward) and the default blueprint :func:`explorer.blueprints.run_blueprint`.

    Raises
    ------
    InputError
        Bad path (not ``.rrd``, missing folder), no histories, or ``profile`` out of range.
    """
    _check_profile(run, profile)
    sc = run.scenario
    name = f"{sc.vehicle.name} on {sc.bridge.name} at {sc.speed_kmh:.2f} km/h"
    return write_recording(path, blueprints.run_blueprint(run), lambda rec: log_run(rec, run, profile, note), name)


# ---------------------------------------------------------------------------
# events of several vehicles (engine.traffic)
# ---------------------------------------------------------------------------
def event_vehicle_paths(run) -> list[str]:
    """The entity-path part naming each vehicle of an :class:`~engine.traffic.EventRun`:
    ``<k>_<name>`` (k from 1, the name made path-safe)."""
    return [f"{k + 1}_{_safe(v.name)}" for k, v in enumerate(run.event.vehicles)]


def log_event_contact(rec: rr.RecordingStream, run, profile: int = 0) -> None:
    """Every vehicle's axle forces (N, compression positive) at ``/contact/<vehicle>/axle<i>/total`` and
    ``.../loss_of_contact`` (:func:`event_vehicle_paths`), axles numbered within their vehicle."""
    r = run.result
    for k, (part, v, axles) in enumerate(zip(event_vehicle_paths(run), run.event.vehicles, run.convoy.axle_ranges)):
        for i in range(axles.start, axles.stop):
            j = i - axles.start
            _log_axle_contact(rec, r, profile, i, f"/contact/{part}/axle{j + 1}", f"{v.name} axle {j + 1}",
                              AXLE_COLORS[(k * 3 + j) % len(AXLE_COLORS)])
    rec.reset_time()


def log_event_vehicles(rec: rr.RecordingStream, run, profile: int = 0) -> None:
    """Every vehicle's DOFs at ``/vehicle/displacement/<vehicle>/<dof>`` (m, upward) and
    ``/vehicle/pitch/<vehicle>/<dof>`` (rad, its front up)."""
    r = run.result
    steps = np.arange(len(r.time))
    for part, v, dofs in zip(event_vehicle_paths(run), run.event.vehicles, run.convoy.dof_ranges):
        for d, (group, name) in enumerate(vehicle_dof_names(v.vehicle)):
            path = f"/vehicle/{group}/{part}/{name}"
            rec.log(path, rr.SeriesLines(names=f"{v.name} {name}"), static=True)
            _scalars(rec, path, r.time, steps, r.vehicle_displacements[profile, :, dofs.start + d])


def event_summary_markdown(run, profile: int = 0) -> str:
    """Markdown text of the event, its vehicles, the factors, the sections and every axle's contact minimum."""
    ev, f, r = run.event, run.factors, run.result
    beam_scale, road_scale = view_scales(run, profile)
    lines = [f"# {ev.name}: {len(ev.vehicles)} vehicles on {ev.bridge.name}", "",
             f"Road: {ev.road.describe()}.  ",
             f"{r.n_steps} steps of {ev.dt:g} s ({ev.integrator}), approach {ev.approach:g} m; static reference: "
             f"{'crawl' if ev.single else 'the static loads along the event'}.", "",
             "| vehicle | model | direction | speed (km/h) | acceleration (m/s²) | front at t = 0 (m) |",
             "|---|---|---|---|---|---|",
             *[f"| {v.name} | {v.vehicle.name} | {v.direction} | {v.speed_kmh:.2f} | {v.acceleration:g} | {m.x0:.2f} |"
               for v, m in zip(ev.vehicles, ev.motions)], "",
             "## Amplification factors", "", "| factor | value |", "|---|---|",
             *[f"| {name} | {float(v[profile]):.4f} |" for name, v in f.values.items()], "",
             "## Reference sections", "",
             "| section | kind | x (m) | static max (kN·m) | total max (kN·m) | max deflection (mm) |",
             "|---|---|---|---|---|---|",
             *[f"| {name} | {s.section.kind} | {s.section.x:.2f} | {s.static_max_moment / 1e3:.1f} | "
               f"{float(s.total_max_moment[profile]) / 1e3:.1f} | {float(s.max_deflection[profile]) * 1e3:.3f} |"
               for name, s in f.sections.items()], "",
             "## Contact", "", "| vehicle | axle | static load (kN) | min total force (kN) |", "|---|---|---|---|"]
    for v, axles in zip(ev.vehicles, run.convoy.axle_ranges):
        for j, i in enumerate(range(axles.start, axles.stop)):
            c = float(f.min_contact_force[profile][i])
            lines.append(f"| {v.name} | {j + 1} | {r.static_loads[i] / 1e3:.1f} | {c / 1e3:.2f}"
                         f"{' **loss of contact**' if c <= 0 else ''} |")
    lines += ["", "## 3D view", "",
              f"Vertical exaggeration: beam ×{beam_scale:g}, road ×{road_scale:g}. Axles labelled "
              "<vehicle>.<axle>; stored values are true metres, moments in N·m (sagging positive), forces in N."]
    return "\n".join(lines)


def log_event(rec: rr.RecordingStream, run, profile: int = 0) -> None:
    """Log profile ``profile`` of an :class:`~engine.traffic.EventRun` to ``rec``: the paths of :func:`log_run`
    with the contact forces and vehicle DOFs under paths that name the vehicle, every vehicle's axles on the
    beam and the road."""
    _check_profile(run, profile)
    rec.log("/factors", rr.AnyValues(**{name: float(v[profile]) for name, v in run.factors.values.items()}),
            static=True)
    rec.log("/summary", rr.TextDocument(event_summary_markdown(run, profile), media_type=rr.MediaType.MARKDOWN),
            static=True)
    log_moments(rec, run, profile)
    log_shear(rec, run, profile)
    log_event_contact(rec, run, profile)
    log_event_vehicles(rec, run, profile)
    labels = [f"{k + 1}.{j + 1}" for k, v in enumerate(run.event.vehicles) for j in range(v.vehicle.n_axles)]
    log_beam(rec, run, profile, labels=labels)
    log_road(rec, run, profile)


def save_event_recording(run, path, profile: int = 0) -> Path:
    """Save an event of several vehicles (:func:`engine.traffic.run_event`) as a rerun recording at ``path``
    (``.rrd``, written atomically as :func:`save_run_recording`), holding what :func:`log_event` logs and the
    single run's blueprint."""
    _check_profile(run, profile)
    return write_recording(path, blueprints.run_blueprint(run), lambda rec: log_event(rec, run, profile),
                           f"{run.event.name} on {run.event.bridge.name}")
