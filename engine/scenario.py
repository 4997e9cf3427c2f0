"""A scenario — bridge, vehicle, road, speed and integrator settings — and the pipeline that runs it.

``scenario → model → run → factors``: :func:`run_scenario` builds the bridge
model, generates the road profiles over exactly the path the vehicle needs,
integrates the crossing and reduces it to amplification factors.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .bridge import Bridge, BridgeModel, start_bridge_model
from .errors import InputError
from .validation import non_negative, number, positive
from .factors import Factors, StaticEnvelope, amplification_factors, static_envelope
from .integrators import WILSON_THETA, Integrator, make_integrator
from .march import check_contact, crossing_steps
from .modal import check_modes
from .reuse import shared_model, shared_static_envelope
from .road import (
    RoadProfile,
    bump_profile,
    iso8608_profiles,
    load_profile_csv,
    ramp_profile,
    roughness_class,
)
from .simulation import Envelope, RunResult, path_extent, simulate, simulate_envelope
from .vehicle import Vehicle

KMH = 1 / 3.6
"""m/s per km/h: ``100 * KMH`` is 100 km/h in m/s (the engine's speeds are in m/s)."""


@dataclass(frozen=True)
class RoadSpec:
    """Where the road heights come from.

    ``kind``: ``"iso8608"`` (random, class ``roughness`` with ``seed``), ``"file"``
    (CSV at ``path``), ``"bump"`` or ``"ramp"`` (``height`` m, ``length`` m, starting at
    ``position`` m). ``roughness = "smooth"`` gives a flat road.
    """

    kind: str = "iso8608"
    roughness: str = "B"
    seed: int = 1
    path: str | None = None
    height: float = 0.0
    length: float = 1.0
    position: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in ("iso8608", "file", "bump", "ramp"):
            raise InputError(f"road: unknown kind {self.kind!r} (choose from iso8608, file, bump, ramp)")
        if self.kind == "iso8608":
            object.__setattr__(self, "roughness", roughness_class(self.roughness).name)
            if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
                raise InputError(f"seed: must be an integer >= 0, got {self.seed!r}")

    def describe(self) -> str:
        if self.kind == "iso8608":
            return "smooth" if self.roughness == "smooth" else f"ISO 8608 class {self.roughness}, seed {self.seed}"
        if self.kind == "file":
            return f"profile file {self.path}"
        return f"{self.kind} {self.height:g} m over {self.length:g} m at x = {self.position:g} m"


DEFAULT_MODES = "auto"          # every entry point's default: a sweep equals its runs one by one
DEFAULT_CONTACT = "bilateral"   # the paper's tyre model


@dataclass(frozen=True)
class Scenario:
    """One crossing: ``speed`` in m/s, ``approach`` in m, time step ``dt`` in s.

    ``modes``: bridge modes integrated (``"all"``, ``"auto"`` or a number; :mod:`engine.modal`);
    ``contact``: ``"bilateral"`` (the paper's linear tyre) or ``"unilateral"`` (wheels lift off).
    ``acceleration`` (m/s², default 0): a constant acceleration, negative for braking, from ``speed``
    at the start of the approach; the vehicle may not stop before its last axle has left the bridge.
    ``allow_coarse`` (a bool): accept a time step in which the vehicle moves more than one element
    (:func:`check_step_length`) or that does not resolve the vehicle's natural frequencies
    (:func:`check_vehicle_resolved`).
    """

    bridge: Bridge
    vehicle: Vehicle
    speed: float
    road: RoadSpec = field(default_factory=RoadSpec)
    approach: float = 100.0
    integrator: str = "wilson"
    dt: float = 0.002
    theta: float = WILSON_THETA
    modes: str | int = DEFAULT_MODES
    contact: str = DEFAULT_CONTACT
    allow_coarse: bool = False
    acceleration: float = 0.0

    def __post_init__(self) -> None:
        for field_name, kind, hint in (("bridge", Bridge, "load_bridge('continuous-2x15')"),
                                       ("vehicle", Vehicle, "load_vehicle('5-axle')"), ("road", RoadSpec, "RoadSpec()")):
            value = getattr(self, field_name)
            if not isinstance(value, kind):
                raise InputError(f"{field_name}: expected a {kind.__name__}, e.g. {hint}, got {value!r}")
        positive("speed", self.speed)
        non_negative("approach", self.approach)
        object.__setattr__(self, "acceleration", number("acceleration", self.acceleration))
        self.make_integrator()  # validates dt, theta and the method name
        object.__setattr__(self, "modes", check_modes(self.modes))
        check_contact(self.contact)
        if not isinstance(self.allow_coarse, (bool, np.bool_)):
            raise InputError(f"allow_coarse: must be True or False, got {self.allow_coarse!r}")
        crossing_steps(self.bridge.length, self.vehicle.length, self.speed, self.approach, self.dt,
                       self.acceleration)      # a vehicle that would stop on the way is refused here
        if not self.allow_coarse:
            check_step_length(self.top_speed, self.dt, self.bridge.element_length)
            check_vehicle_resolved(self.vehicle, self.dt)

    @property
    def top_speed(self) -> float:
        """The highest speed (m/s) of the crossing: at its start, or at its end when accelerating."""
        if self.acceleration <= 0.0:
            return self.speed
        distance = self.approach + self.bridge.length + self.vehicle.length
        return float(np.sqrt(self.speed**2 + 2.0 * self.acceleration * distance))

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH

    def make_integrator(self) -> Integrator:
        return make_integrator(self.integrator, self.dt, self.theta)


def check_step_length(speed: float, dt: float, element_length: float) -> None:
    """The vehicle may move at most one finite element (m) per time step (``speed`` m/s, ``dt`` s):
    beyond that the deck under a tyre is sampled too coarsely for the moments and the factors to
    mean anything. :class:`InputError` naming ``dt`` otherwise."""
    moved = speed * dt
    if not moved <= element_length:
        raise InputError(f"dt: at {speed / KMH:g} km/h the vehicle moves {moved:.3g} m in a step of {dt:g} s, more "
                         f"than one element ({element_length:g} m); use dt <= {element_length / speed:.4g} s "
                         f"(vbi run accepts it with --allow-coarse)")


def check_vehicle_resolved(vehicle: Vehicle, dt: float) -> None:
    """The vehicle's natural frequencies (Hz) must lie below the time step's Nyquist frequency
    ``1/(2 dt)`` (``dt`` in s): a stiffer suspension or tyre than that is not a vehicle this scheme can
    integrate meaningfully (its forces come out as numerical noise). :class:`InputError` naming
    ``vehicle`` otherwise."""
    if vehicle.n_dof == 0:
        return
    with np.errstate(all="ignore"):
        highest = float(np.max(vehicle.frequencies_hz)) if np.all(np.isfinite(vehicle.frequencies_hz)) else np.inf
    limit = 1.0 / (2.0 * dt)
    if not highest <= limit:
        raise InputError(f"vehicle: {vehicle.name!r} has a natural frequency of {highest:.3g} Hz, above the "
                         f"{limit:.3g} Hz that a time step of {dt:g} s resolves (use a smaller dt, or check its stiffnesses)")


def build_road(scenario: Scenario, model: BridgeModel | Bridge, n_profiles: int = 1, first_index: int = 0) -> RoadProfile:
    """Road profiles covering the vehicle's whole path (m, upward positive); of ``model`` (the bridge or its
    model) only the length is read."""
    x_start, x_end = path_extent(model.length, scenario.vehicle, scenario.top_speed, scenario.approach, scenario.dt)
    spec = scenario.road
    if spec.kind == "file":
        profile = load_profile_csv(spec.path)
        if profile.x[0] > x_start + 1e-9 or profile.x[-1] < x_end - 1e-9:
            raise InputError(
                f"profile: {spec.path} covers x = {profile.x[0]:g}..{profile.x[-1]:g} m but the vehicle "
                f"path needs x = {x_start:g}..{x_end:g} m (x = 0 at the bridge's left end)"
            )
        return profile
    return _generated_road(spec, (x_start, x_end), n_profiles, first_index)


def _generated_road(spec: RoadSpec, extent: tuple[float, float], n_profiles: int, first_index: int) -> RoadProfile:
    """Random or deterministic road ``spec`` over ``extent`` = (x_start, x_end) m."""
    if spec.kind == "iso8608":
        return iso8608_profiles(spec.roughness, *extent, n_profiles=n_profiles, seed=spec.seed,
                                first_index=first_index)
    shape = bump_profile if spec.kind == "bump" else ramp_profile
    return shape(spec.height, spec.length, *extent, position=spec.position)


@dataclass
class ScenarioRun:
    """Everything one run of a scenario produced: the scenario, its bridge model and road (m), the static
    envelope (N·m, N; :func:`engine.factors.static_envelope`), the factors (:class:`engine.factors.Factors`), the
    histories (:class:`engine.simulation.RunResult`, or None for a factors-only run) and the dynamic envelope
    (:class:`engine.simulation.Envelope`); SI units, upward positive, sagging positive. ``elapsed_s`` (s) covers
    the whole job."""

    scenario: Scenario
    model: BridgeModel
    road: RoadProfile
    static: StaticEnvelope
    factors: Factors
    result: RunResult | None
    envelope: Envelope
    elapsed_s: float


def run_scenario(scenario: Scenario, n_profiles: int = 1, histories: bool = True,
                 first_profile: int = 0, reuse: bool = False) -> ScenarioRun:
    """Build the model and road, integrate, and reduce to factors.

    Random roads use the profiles ``first_profile .. first_profile + n_profiles - 1`` of the
    seed (each depends only on the seed and its index). With ``histories=False`` only the
    :class:`Envelope` is kept (bounded memory; for batches). ``reuse``: take the bridge model (and
    its modal basis), the static envelope and the road from a small per-process cache when an
    earlier run built the same ones (the explorer does, so that a speed change only re-integrates);
    the numbers are identical.
    """
    start = time.perf_counter()
    if reuse:
        model = shared_model(scenario.bridge)
        road = _cached_road(scenario, n_profiles, first_profile)
    else:                   # the road is generated while the bridge's modes are solved in the background
        pending = start_bridge_model(scenario.bridge)
        road = build_road(scenario, scenario.bridge, n_profiles, first_index=first_profile)
        model = pending.result()
    integrator = scenario.make_integrator()
    if histories:
        result = simulate(model, scenario.vehicle, scenario.speed, road, scenario.approach, integrator,
                          scenario.modes, scenario.contact, scenario.acceleration)
        envelope = Envelope.from_run(result)
    else:
        result = None
        envelope = simulate_envelope(model, scenario.vehicle, scenario.speed, road, scenario.approach, integrator,
                                     scenario.modes, scenario.contact, acceleration=scenario.acceleration)
    static = shared_static_envelope(scenario.bridge, scenario.vehicle) if reuse else static_envelope(model, scenario.vehicle)
    factors = amplification_factors(model, envelope, static)
    return ScenarioRun(scenario, model, road, static, factors, result, envelope, time.perf_counter() - start)


def _cached_road(scenario: Scenario, n_profiles: int, first_profile: int) -> RoadProfile:
    """The road of :func:`build_road`; generated roads are kept (files are read each time)."""
    model = shared_model(scenario.bridge)
    if scenario.road.kind == "file":
        return build_road(scenario, model, n_profiles, first_index=first_profile)
    extent = path_extent(model.length, scenario.vehicle, scenario.top_speed, scenario.approach, scenario.dt)
    return _cached_generated_road(scenario.road, extent, n_profiles, first_profile)


_cached_generated_road = lru_cache(maxsize=32)(_generated_road)
