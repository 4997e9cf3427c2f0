"""One explorer session (one browser tab): its settings, background re-simulation, playback clock.

* :class:`Settings` — what the controls choose, validated on the server side by
  :func:`validate` (a value outside a control's range is an :class:`InputError`, never simulated).
* :class:`Simulator` — runs :func:`engine.scenario.run_scenario` on a worker thread; requests
  that arrive while a run is in progress replace each other, and a run whose request has been
  superseded is discarded, so the last value always wins and no stale run is shown.
* :class:`Playback` — the playback clock (simulated seconds) with play/pause, rate and scrubbing.
"""

from __future__ import annotations

import dataclasses
import re
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from engine.bridge import Bridge
from engine.errors import InputError
from engine.march import CONTACT_MODELS
from engine.presets import load_bridge, load_vehicle, preset_names
from engine.scenario import KMH, RoadSpec, Scenario, ScenarioRun, run_scenario
from engine.validation import integer, speed_kmh, within

SPEED_KMH = (5.0, 150.0)           # km/h, speed slider range
ROADS = ("smooth", "A", "B", "C", "D", "E", "bump")
BUMP_HEIGHT_M = (0.01, 0.10)       # m, height of the (1 − cos) bump of the "bump" road
BUMP_LENGTH_M = 1.0                # m
BUMP_POSITION_M = 3.0              # m from the bridge's left end
SEED = (0, 99_999)
MAX_PROFILE = 9_999
SPAN_M = (5.0, 60.0)               # m, each span of a custom layout
MAX_SPANS = 5
LAYOUTS = {"simply supported 15 m": "simply-supported-15", "2×15 m": "continuous-2x15",
           "3×15 m": "continuous-3x15", "custom": None}
LECTURE_SPEED_KMH = 80.0           # km/h, the speed of the paper's cases in the Lecture preset list
NO_PRESET = "—"


def _lecture_presets() -> dict[str, dict]:
    """The Lecture preset list: name → the scenario fields it sets (the rest — modes, contact — stay the
    session's). The paper's cases: both bridges × both trucks × classes A and B, each at
    :data:`LECTURE_SPEED_KMH` and at its critical speed (the speed of the highest mean of its main factor
    over 100 profiles of the paper's grid, computed once and shipped: :mod:`explorer.lecture_speeds`),
    seed 1, profile 0; and two teaching cases on the simply supported span:
    the moving force on a smooth road and the sprung mass over the 5 cm bump, both at 80 km/h."""
    from .lecture_speeds import critical_speed

    bridges = {"simply supported 15 m": ("simply-supported-15", (15.0,)), "2×15 m": ("continuous-2x15", (15.0, 15.0))}
    out = {}
    for bridge, (preset, spans) in bridges.items():
        for vehicle in ("2-axle", "5-axle"):
            for road in ("A", "B"):
                case = dict(spans=spans, vehicle=vehicle, road=road)
                out[f"Paper: {bridge}, {vehicle}, class {road}, {LECTURE_SPEED_KMH:g} km/h"] = dict(
                    case, speed_kmh=LECTURE_SPEED_KMH)
                critical = critical_speed(preset, vehicle, road)
                out[f"Paper: {bridge}, {vehicle}, class {road}, critical {critical.speed_kmh:g} km/h"] = dict(
                    case, speed_kmh=critical.speed_kmh)
    out["Teaching: moving force, smooth road, 80 km/h"] = dict(spans=(15.0,), vehicle="moving-force",
                                                                 road="smooth", speed_kmh=80.0)
    out["Teaching: sprung mass over a 5 cm bump, 80 km/h"] = dict(spans=(15.0,), vehicle="sprung-mass",
                                                                    road="bump", bump_height=0.05, speed_kmh=80.0)
    return {name: {"seed": 1, "profile": 0, "bump_height": 0.05, **fields} for name, fields in out.items()}


LECTURE_PRESETS = _lecture_presets()


def is_preset(settings: Settings, preset: dict) -> bool:
    """True when ``settings`` are the case of ``preset`` (one of :data:`LECTURE_PRESETS`' values)."""
    return all(getattr(settings, name) == value for name, value in preset.items())

RATE = (0.1, 2.0)                  # playback rate range
APPROACH_M = 100.0


@dataclass(frozen=True)
class Settings:
    """A session's scenario choice.

    ``spans`` (m, left to right), ``vehicle`` preset name, ``speed_kmh`` (km/h), ``road``
    (``"smooth"``, ``"A"`` … ``"E"`` or ``"bump"``), ``bump_height`` (m), ``seed`` and
    ``profile`` (profile index of the seed); ``modes`` and ``contact`` as in
    :class:`engine.scenario.Scenario` (set for the whole server by ``vbi explore``).
    """

    spans: tuple[float, ...] = (15.0, 15.0)
    vehicle: str = "2-axle"
    speed_kmh: float = 80.0
    road: str = "B"
    bump_height: float = 0.05
    seed: int = 1
    profile: int = 0
    modes: str | int = "auto"
    contact: str = "bilateral"

    def replace(self, **changes) -> "Settings":
        return dataclasses.replace(self, **changes)


def parse_spans(text: str) -> tuple[float, ...]:
    """Spans (m) from a text like ``"15, 20"``: 1–5 spans, each 5–60 m and a whole number of metres (an even
    number of the 0.5 m elements, so that a node lies at every mid-span)."""
    parts = [p for p in re.split(r"[,;\s+x×]+", str(text).strip()) if p]
    try:
        spans = tuple(float(p) for p in parts)
    except ValueError:
        raise InputError(f"spans: expected numbers in m separated by commas, got {text!r}") from None
    return validate_spans(spans, text)


def validate_spans(spans, shown=None) -> tuple[float, ...]:
    shown = spans if shown is None else shown
    if not (1 <= len(spans) <= MAX_SPANS):
        raise InputError(f"spans: give 1 to {MAX_SPANS} spans, got {shown!r}")
    for s in spans:
        within("spans", s, *SPAN_M, "m")
        if abs(s - round(s)) > 1e-9:
            raise InputError(f"spans: every span must be a whole number of metres, got {shown!r}")
    return tuple(float(s) for s in spans)


INTERACTIVE_SECONDS = 10.0      # s: a run (model included) estimated within this ...
INTERACTIVE_MEMORY_GIB = 1.0    # GiB: ... and this is computed at once, on the session's worker thread
BACKGROUND_SECONDS = 180.0      # s: a longer run is computed in the background (progress bar, Cancel) up to this ...
BACKGROUND_MEMORY_GIB = 2.0     # GiB: ... and this; past either it is refused: a lecture hall shares one server
# s per time step and node: the explorer keeps every node's moment and deflection at every step, which the
# engine's crossing estimate does not count (measured on the README's machine: 2.9e-7 to 3.2e-7 for five
# 60 m spans at 5 and 10 km/h; rounded up for a busy machine)
HISTORY_SECONDS_PER_NODE_STEP = 4e-7


@dataclass(frozen=True)
class RunCost:
    """A session run's estimate: ``seconds`` (s, model included) and ``bytes`` of memory."""

    seconds: float
    bytes: float

    @property
    def background(self) -> bool:
        """True past the interactive budget (:data:`INTERACTIVE_SECONDS`, :data:`INTERACTIVE_MEMORY_GIB`)."""
        from engine.limits import GIB

        return self.seconds > INTERACTIVE_SECONDS or self.bytes > INTERACTIVE_MEMORY_GIB * GIB

    def describe(self) -> str:
        """``≈ 40 s and ≈ 1.8 GiB``."""
        from engine.limits import approx, format_duration

        return f"{format_duration(self.seconds)} and {approx(self.bytes)}"


def run_cost(settings: Settings) -> RunCost:
    """The estimate of a session's run of ``settings`` (s, bytes; :mod:`engine.limits`: the model and the
    crossing with histories, plus :data:`HISTORY_SECONDS_PER_NODE_STEP` for every node's histories)."""
    from engine import limits

    bridge, vehicle = bridge_for(settings.spans), load_vehicle(settings.vehicle)
    speed = settings.speed_kmh * KMH
    model = limits.model_estimate(bridge)
    run = limits.run_estimate(bridge, vehicle, speed, APPROACH_M, 0.002, 1, histories=True)
    steps = limits.crossing_steps(sum(bridge.spans), vehicle.length, speed, APPROACH_M, 0.002)
    nodes, _ = limits.model_dofs(bridge)
    seconds = model.seconds + run.seconds + HISTORY_SECONDS_PER_NODE_STEP * steps * nodes
    return RunCost(seconds, model.bytes + run.bytes)


def check_session_budget(settings: Settings) -> RunCost:
    """The estimate of a run of ``settings`` (:func:`run_cost`); :class:`InputError` past the background
    budget (:data:`BACKGROUND_SECONDS`, :data:`BACKGROUND_MEMORY_GIB`), saying what it would cost and what
    makes it smaller. A run past the interactive budget only is computed in the background."""
    from engine import limits

    cost = run_cost(settings)
    if cost.seconds > BACKGROUND_SECONDS or cost.bytes > BACKGROUND_MEMORY_GIB * limits.GIB:
        raise InputError(f"run: this run would take {cost.describe()}, more than a session may use "
                         f"({BACKGROUND_SECONDS / 60:g} min and {BACKGROUND_MEMORY_GIB:g} GiB, "
                         f"in the background); choose a higher speed or shorter spans")
    return cost


def validate(settings: Settings) -> Settings:
    """Check every field against the controls' ranges and the run against the session's budget;
    raises :class:`InputError` naming the field."""
    validate_spans(settings.spans)
    if settings.vehicle not in preset_names("vehicles"):
        raise InputError(f"vehicle: unknown {settings.vehicle!r} (choose from {', '.join(preset_names('vehicles'))})")
    within("speed", speed_kmh("speed", settings.speed_kmh), *SPEED_KMH, "km/h")   # the engine's rule first
    if settings.road not in ROADS:
        raise InputError(f"roughness: unknown {settings.road!r} (choose from {', '.join(ROADS)})")
    within("bump height", settings.bump_height, *BUMP_HEIGHT_M, "m")
    integer("seed", settings.seed, *SEED)
    integer("profile", settings.profile, 0, MAX_PROFILE)
    if settings.contact not in CONTACT_MODELS:
        raise InputError(f"tyre contact: unknown {settings.contact!r} (choose from {', '.join(CONTACT_MODELS)})")
    check_session_budget(settings)
    return settings


def bridge_for(spans: tuple[float, ...]) -> Bridge:
    """The bridge of a span layout: the shipped preset's section properties with these spans."""
    base = load_bridge("continuous-2x15")
    for preset in ("simply-supported-15", "continuous-2x15", "continuous-3x15"):
        bridge = load_bridge(preset)
        if bridge.spans == tuple(spans):
            return bridge
    name = "custom " + "+".join(f"{s:g}" for s in spans)
    return dataclasses.replace(base, spans=tuple(spans), name=name)


def road_spec(settings: Settings) -> RoadSpec:
    if settings.road == "bump":
        return RoadSpec(kind="bump", height=settings.bump_height, length=BUMP_LENGTH_M, position=BUMP_POSITION_M)
    return RoadSpec(roughness=settings.road, seed=settings.seed)


def scenario_for(settings: Settings) -> Scenario:
    """The engine :class:`Scenario` of validated settings (100 m approach, Wilson-θ, Δt = 0.002 s)."""
    return Scenario(bridge=bridge_for(settings.spans), vehicle=load_vehicle(settings.vehicle),
                    speed=settings.speed_kmh * KMH, road=road_spec(settings), approach=APPROACH_M,
                    modes=settings.modes, contact=settings.contact)


def simulate(settings: Settings) -> ScenarioRun:
    """One crossing with full histories for ``settings`` (profile ``settings.profile`` of the seed)."""
    return run_scenario(scenario_for(settings), n_profiles=1, histories=True, first_profile=settings.profile, reuse=True)


@dataclass
class Simulator:
    """Background re-simulation, latest request wins.

    ``on_ready(run, settings, generation)`` is called on the worker thread when a run for the
    most recent request is ready; ``on_error(message, generation)`` when it failed.

    A run within the interactive budget (:func:`run_cost`) is computed on the worker thread; one past
    it (but within the background budget, :func:`check_session_budget`) in a child process, an
    :class:`explorer.background.BackgroundRun` shown as :attr:`background` while it runs: a newer
    request kills it at once, and so does :meth:`cancel_background`. ``gate``: a
    :class:`threading.Event` every background child waits for before it starts (tests).
    """

    on_ready: Callable[[ScenarioRun, Settings, int], None]
    on_error: Callable[[str, int], None] = lambda message, generation: None
    runs_started: int = 0
    runs_discarded: int = 0
    runs_cancelled: int = 0              # background runs killed (cancelled, superseded or closed)
    background: object = None            # the BackgroundRun in progress, or None
    finished_background: list = field(default_factory=list)   # the last BackgroundRuns that ended, in order
    gate: object = None
    _pending: Settings | None = None
    _generation: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _wake: threading.Event = field(default_factory=threading.Event)
    _stop: bool = False
    _running: bool = False
    _thread: threading.Thread | None = None

    def request(self, settings: Settings) -> int:
        """Validate ``settings`` (raises :class:`InputError`, nothing queued) and queue a run; returns its generation."""
        validate(settings)
        with self._lock:
            self._generation += 1
            self._pending = settings
            generation = self._generation
            job = self.background
        if job is not None:          # superseded: the newer request wins at once
            job.cancel()
        self._wake.set()
        if self._thread is None:
            self._thread = threading.Thread(target=self._work, name="vbi-simulator", daemon=True)
            self._thread.start()
        return generation

    @property
    def generation(self) -> int:
        return self._generation

    @property
    def idle(self) -> bool:
        """True when no request is waiting and no run is in progress (its result, if any, was handed on)."""
        with self._lock:
            return self._pending is None and not self._running

    def cancel_background(self):
        """Kill the background run in progress; returns its settings, or ``None`` if there was none
        (or it had just finished)."""
        with self._lock:
            job = self.background
        return job.settings if job is not None and job.cancel() else None

    def stop(self) -> None:
        self._stop = True
        with self._lock:
            job = self.background
        if job is not None:
            job.cancel()
        self._wake.set()

    def _work(self) -> None:
        while not self._stop:
            self._wake.wait()
            self._wake.clear()
            with self._lock:
                settings, generation, self._pending = self._pending, self._generation, None
                self._running = settings is not None and not self._stop
            if not self._running:
                continue
            try:
                self._run(settings, generation)
            finally:
                with self._lock:
                    self._running = False

    def _run(self, settings: Settings, generation: int) -> None:
        self.runs_started += 1
        try:
            cost = run_cost(settings)
            run = self._background(settings, generation, cost) if cost.background else simulate(settings)
            if run is None:                  # cancelled or superseded
                return
        except (InputError, FloatingPointError) as exc:
            if generation == self._generation:
                self.on_error(str(exc), generation)
            return
        if generation != self._generation:   # superseded while running: never shown
            self.runs_discarded += 1
            return
        self.on_ready(run, settings, generation)

    def _background(self, settings: Settings, generation: int, cost: RunCost) -> ScenarioRun | None:
        """The run of ``settings`` in a child process (:class:`explorer.background.BackgroundRun`), or
        ``None`` when it was cancelled or superseded before it finished."""
        from .background import BackgroundRun

        job = BackgroundRun(settings, cost.seconds, self.gate)
        with self._lock:
            self.background = job
        try:
            while not job.wait(0.05):
                if generation != self._generation or self._stop:
                    job.cancel()
            if job.state == "cancelled":
                self.runs_cancelled += 1
                return None
            return job.result()
        finally:
            with self._lock:
                self.background = None
                self.finished_background = [*self.finished_background[-9:], job]   # the last ten
            job.close()


@dataclass
class Playback:
    """Playback clock: simulated time ``t`` (s) advancing at ``rate`` × wall time while playing.

    At the end of the crossing it holds for ``hold_s`` wall seconds and starts again at ``start``
    (s; the explorer's default is shortly before the front axle reaches the deck: the approach is
    simulated, not replayed every loop). Restart goes to ``start`` too; seeking may go anywhere.
    The streaming thread advances it while the controls seek, pause and restart it from viser's
    threads: every change holds its lock, so a seek is never overwritten by an advance computed from
    the time before it.
    """

    duration: float = 0.0
    t: float = 0.0
    start: float = 0.0
    rate: float = 1.0
    playing: bool = True
    hold_s: float = 1.0
    _held: float = 0.0
    _slow: tuple[float, float, float] | None = None     # (from, to) s played at a rate (×): slow motion
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def advance(self, wall_dt: float) -> float:
        """Advance by ``wall_dt`` wall seconds; returns the new ``t`` (s). Inside the slow-motion window
        (:meth:`slow_down`) time runs at its rate, after it at :attr:`rate` again (the window is then over)."""
        with self._lock:
            if self.playing and self.duration > 0:
                if self.t >= self.duration:
                    self._held += wall_dt
                    if self._held >= self.hold_s:
                        self.t, self._held, self._slow = self.start, 0.0, None
                else:
                    if self._slow is not None and self._slow[0] <= self.t < self._slow[1]:
                        end, slow = self._slow[1], self._slow[2]
                        t = self.t + wall_dt * slow
                        if t < end:
                            self.t = min(self.duration, t)
                            return self.t
                        wall_dt -= (end - self.t) / slow     # the rest of this step at the user's rate
                        self.t = end
                    if self._slow is not None and self.t >= self._slow[1]:
                        self._slow = None
                    self.t = min(self.duration, self.t + wall_dt * self.rate)
            return self.t

    def slow_down(self, t_from: float, t_to: float, rate: float) -> None:
        """Play ``t_from`` … ``t_to`` (s) at ``rate`` (×) the next time through, then :attr:`rate` again."""
        with self._lock:
            self._slow = (float(t_from), float(t_to), float(rate))

    @property
    def slow(self) -> tuple[float, float, float] | None:
        """The slow-motion window ``(from, to, rate)`` still ahead or being played, or ``None``."""
        with self._lock:
            return self._slow

    def reading(self) -> tuple[float, float]:
        """``(t, rate)`` read together: the time (s) and the rate (×) at which it runs there now."""
        with self._lock:
            return self.t, self._rate_now()

    def _rate_now(self) -> float:
        if self._slow is not None and self._slow[0] <= self.t < self._slow[1]:
            return self._slow[2]
        return self.rate

    @property
    def current_rate(self) -> float:
        """The rate (×) at which time runs now: the slow-motion rate inside its window, else :attr:`rate`."""
        with self._lock:
            return self._rate_now()

    def set_rate(self, rate: float) -> None:
        self.rate = within("playback rate", rate, *RATE, "×")

    def seek(self, t: float, pause: bool = False) -> None:
        """Go to ``t`` (s, within the crossing: :class:`InputError` otherwise), and pause with ``pause``."""
        value = within("time", t, 0.0, max(self.duration, 0.0), "s")
        with self._lock:
            self.t, self._held = value, 0.0
            if self._slow is not None and not self._slow[0] <= value <= self._slow[1]:
                self._slow = None          # gone elsewhere: no slow motion there
            if pause:
                self.playing = False

    def place(self, t: float) -> None:
        """Go to ``t`` (s) clamped to the crossing (a new run keeps the truck where it was)."""
        with self._lock:
            self.t, self._held = float(min(max(t, 0.0), max(self.duration, 0.0))), 0.0
            self._slow = None              # a new run: its own events

    def toggle(self) -> bool:
        """Play if paused, pause if playing; returns whether it now plays."""
        with self._lock:
            self.playing = not self.playing
            return self.playing

    def restart(self) -> None:
        with self._lock:
            self.t, self._held, self.playing, self._slow = self.start, 0.0, True, None


def step_index(time_s, t: float) -> int:
    """Index of the time step at ``t`` (s) in a uniform ``time_s`` array (clamped)."""
    if len(time_s) < 2:
        return 0
    dt = time_s[1] - time_s[0]
    return int(min(len(time_s) - 1, max(0, round((t - time_s[0]) / dt))))


class FrameCounter:
    """Frames per second over a sliding window (for the benchmark and the readout)."""

    def __init__(self) -> None:
        self.count = 0
        self._times: list[float] = []

    def tick(self) -> None:
        now = time.perf_counter()
        self.count += 1
        self._times.append(now)
        while self._times and now - self._times[0] > 2.0:
            self._times.pop(0)

    def fps(self) -> float:
        if len(self._times) < 2:
            return 0.0
        return (len(self._times) - 1) / (self._times[-1] - self._times[0])
