"""The engine's verification cases (``vbi verify``): each compares one computed number with an
independent reference (:mod:`engine.references`, a closed form or another solution path) and
passes when their relative difference ``|computed − reference| / |reference|`` is within its
tolerance. The tests assert the same comparisons (tests/test_verification.py).

A case is a :class:`Case`: a name (with the quantity's unit), the reference's source, a
tolerance and a function that returns ``(reference, computed)`` in SI units.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace
from functools import cache

import numpy as np

from . import references
from .bridge import BridgeModel, build_bridge_model
from .errors import check_finite_result
from .factors import amplification_factors, static_envelope
from .integrators import wilson
from .presets import load_bridge, load_vehicle
from .road import RoadProfile, iso8608_profiles, smooth_profile
from .simulation import (
    Envelope,
    lift_off_intervals,
    path_extent,
    simulate,
)
from .dense import simulate_dense
from .vehicle import GRAVITY, moving_force, sprung_mass

KMH = 1.0 / 3.6
FORCE = 280e3                                   # N, the moving force of the Frýba cases
SPRUNG = {"m": 20000.0, "k": 1.2632e7, "c": 50e3}  # kg, N/m, N·s/m: a 4 Hz oscillator, 20 t on a 422 t span


@dataclass(frozen=True)
class Case:
    """One verification: ``compute()`` → ``(reference, computed)``; passes if the relative difference ≤ ``tolerance``."""

    name: str
    source: str
    tolerance: float
    compute: Callable[[], tuple[float, float]]


@dataclass(frozen=True)
class Check:
    """The outcome of one :class:`Case` (the keys of ``vbi verify --json``)."""

    name: str
    reference: float
    source: str
    computed: float
    relative_difference: float
    tolerance: float
    passed: bool

    def as_dict(self) -> dict:
        return {"name": self.name, "reference": self.reference, "source": self.source, "computed": self.computed,
                "relative_difference": self.relative_difference, "tolerance": self.tolerance, "passed": self.passed}


def relative_difference(computed: float, reference: float) -> float:
    """``|computed − reference| / |reference|`` (the absolute difference when the reference is 0)."""
    scale = abs(reference)
    return abs(computed - reference) / scale if scale > 0 else abs(computed - reference)


def check(case: Case) -> Check:
    """Run ``case``; a non-finite number is an error (``FloatingPointError``), never a result."""
    reference, computed = (float(value) for value in case.compute())
    check_finite_result(case.name, np.array([reference, computed]))
    difference = relative_difference(computed, reference)
    return Check(case.name, reference, case.source, computed, difference, case.tolerance,
                 bool(difference <= case.tolerance))


def run_checks(cases: Iterable[Case] | None = None) -> list[Check]:
    """Every case of :data:`CASES` (or the given ones), in order."""
    return [check(case) for case in (CASES if cases is None else cases)]


# ---------------------------------------------------------------------------
# the bridges and crossings the cases share
# ---------------------------------------------------------------------------
@cache
def _model(name: str, undamped: bool = False) -> BridgeModel:
    bridge = load_bridge(name)
    return build_bridge_model(replace(bridge, damping_ratio=0.0) if undamped else bridge)


def _beam(model: BridgeModel) -> tuple[float, float, float]:
    """Span (m), EI (N·m²) and μ (kg/m) of a model's first span."""
    b = model.bridge
    return b.spans[0], b.E * b.I, b.mass_per_length


def _smooth_crossing(model, vehicle, speed):
    """A crossing from x = 0 (no approach) on a smooth road, Wilson-θ, Δt = 0.002 s; with the samples
    while the front axle is on the beam."""
    integrator = wilson()
    road = smooth_profile(*path_extent(model.length, vehicle, speed, 0.0, integrator.dt))
    run = simulate(model, vehicle, speed, road, approach=0.0, integrator=integrator)
    return run, run.front_position <= model.length


def _midspan(model: BridgeModel) -> int:
    return model.sections[0].node


@cache
def _fryba_run(speed: float):
    return _smooth_crossing(_model("simply-supported-15", undamped=True), moving_force(FORCE), speed)


def _fryba_deflection(speed: float) -> tuple[float, float]:
    model = _model("simply-supported-15", undamped=True)
    run, on = _fryba_run(speed)
    reference = references.moving_force_midspan_deflection(run.time[on], speed, FORCE, *_beam(model))
    return reference.min(), run.deflection[0, on, _midspan(model)].min()


def _fryba_moment(speed: float) -> tuple[float, float]:
    model = _model("simply-supported-15", undamped=True)
    run, on = _fryba_run(speed)
    reference = references.moving_force_midspan_moment(run.time[on], speed, FORCE, *_beam(model))
    return reference.max(), run.moments[0, on, _midspan(model)].max()


@cache
def _sprung_mass_case():
    model = _model("simply-supported-15", undamped=True)
    speed = 25.0
    run, on = _smooth_crossing(model, sprung_mass(**SPRUNG), speed)
    w, _, force = references.sprung_mass_crossing(run.time[on], speed, **SPRUNG, span=model.length,
                                                  EI=_beam(model)[1], mu=_beam(model)[2])
    return run, on, w, force


def _sprung_mass_deflection() -> tuple[float, float]:
    run, on, w, _ = _sprung_mass_case()
    return w.min(), run.deflection[0, on, _midspan(_model("simply-supported-15", undamped=True))].min()


def _sprung_mass_force() -> tuple[float, float]:
    """The largest dynamic increment of the tyre force, ``max F − m g`` (N): the static part would hide errors."""
    run, on, _, force = _sprung_mass_case()
    weight = SPRUNG["m"] * GRAVITY
    return force.max() - weight, run.contact_forces[0, on, 0].max() - weight


def _frequency(bridge: str, mode: int, closed_form: Callable[[float, float, float], float]) -> Callable:
    def compute():
        model = _model(bridge)
        return closed_form(*_beam(model)), model.frequencies_hz[mode - 1]
    return compute


def _static_sagging() -> tuple[float, float]:
    model, truck = _model("simply-supported-15"), load_vehicle("2-axle")
    span = model.length
    reference = references.largest_effect(lambda a: references.simply_supported_midspan_influence(a, span),
                                          truck.static_loads, truck.axle_offsets, span)
    return reference, static_envelope(model, truck).moment_max[_midspan(model)]


def _static_hogging() -> tuple[float, float]:
    model, truck = _model("continuous-2x15"), load_vehicle("5-axle")
    span = model.bridge.spans[0]
    support = next(s for s in model.sections if s.name == "B1").node
    reference = references.largest_effect(lambda a: -references.two_span_support_influence(a, span),
                                          truck.static_loads, truck.axle_offsets, model.length)
    return reference, -static_envelope(model, truck).moment_min[support]


def _factors(model, vehicle, run):
    return amplification_factors(model, Envelope.from_run(run), static_envelope(model, vehicle)).values


def _crawl(bridge: str, vehicle_name: str, factor: str) -> Callable:
    def compute():
        model = _model(bridge)
        vehicle = moving_force(100e3) if vehicle_name == "moving-force" else load_vehicle(vehicle_name)
        run, _ = _smooth_crossing(model, vehicle, 2.0 * KMH)
        return 1.0, _factors(model, vehicle, run)[factor][0]
    return compute


@cache
def _paper_crossing(modes: str):
    """continuous-2x15, 2-axle, 100 km/h, class B road (seed 3), 100 m approach, Δt = 0.002 s."""
    model, vehicle, speed = _model("continuous-2x15"), load_vehicle("2-axle"), 100 * KMH
    road = iso8608_profiles("B", *path_extent(model.length, vehicle, speed, 100.0, 0.002), n_profiles=1, seed=3)
    if modes == "dense":
        run = simulate_dense(model, vehicle, speed, road)
    else:
        run = simulate(model, vehicle, speed, road, modes=modes)
    return _factors(model, vehicle, run)


def _paths(reference: str, computed: str, factor: str) -> Callable:
    def compute():
        return _paper_crossing(reference)[factor][0], _paper_crossing(computed)[factor][0]
    return compute


def _ballistic_flight() -> tuple[float, float]:
    model, vehicle, speed, approach, height = _model("simply-supported-15"), load_vehicle("sprung-mass"), 10.0, \
        30.0, 0.2
    axle = vehicle.axles[0]
    x0, x1 = path_extent(model.length, vehicle, speed, approach, 0.002)
    x = np.linspace(x0, x1, round((x1 - x0) / 0.01) + 1)
    road = RoadProfile(x, np.where(x < -20.0, 0.0, -height), np.zeros(1), label="step")
    run = simulate(model, vehicle, speed, road, approach, contact="unilateral")
    fall = height - axle.unsprung_mass * GRAVITY / axle.tyre_stiffness
    return references.ballistic_flight_time(fall), lift_off_intervals(run)[0][0]["duration"]


def _clamped_frequency() -> tuple[float, float]:
    model = build_bridge_model(replace(load_bridge("simply-supported-15"), rotational_stiffness=1e16))
    return references.clamped_beam_frequency(*_beam(model)), model.frequencies_hz[0]


def _bar_on_springs(mode: int) -> Callable:
    """A 15 m span 100 times stiffer than the preset on two supports of 1 MN/m: its first two modes are
    the rigid bar's bounce and pitch (its own bending mode is 128 Hz, far above)."""
    def compute():
        base = load_bridge("simply-supported-15")
        model = build_bridge_model(replace(base, E=100 * base.E, support_stiffness=1e6))
        reference = references.rigid_bar_on_springs_frequencies(base.mass_per_length * model.length, 1e6)
        return reference[mode], model.frequencies_hz[mode]
    return compute


def _braking_transfer() -> tuple[float, float]:
    """The 2-axle truck, its body's centre of gravity 1.5 m high and its dampers ten times stronger (so that
    the pitch transient dies out), braking at 1 m/s² from 15 m/s on an 80 m smooth approach: the front
    axle's load change just before the bridge."""
    from .scenario import RoadSpec, Scenario, run_scenario

    truck = load_vehicle("2-axle")
    truck = replace(truck, bodies=(replace(truck.bodies[0], cg_height=1.5),),
                    axles=tuple(replace(a, suspension_damping=10 * a.suspension_damping,
                                        tyre_damping=10 * a.tyre_damping) for a in truck.axles))
    run = run_scenario(Scenario(bridge=load_bridge("simply-supported-15"), vehicle=truck, speed=15.0,
                                road=RoadSpec(roughness="smooth"), approach=80.0, acceleration=-1.0)).result
    last = np.flatnonzero(run.axle_positions[:, 0] < -1.0)[-1]
    change = run.contact_forces[0, last, 0] - truck.static_loads[0]
    return references.braking_load_transfer(truck.bodies[0].mass, 1.0, 1.5, truck.length), change


CASES: list[Case] = [
    Case("simply-supported-15: f1 (Hz)", "closed form n²π/(2L²)·√(EI/μ)", 1e-6,
         _frequency("simply-supported-15", 1, lambda L, EI, mu: references.simply_supported_frequency(1, L, EI, mu))),
    Case("simply-supported-15: f4 (Hz)", "closed form n²π/(2L²)·√(EI/μ)", 1e-4,
         _frequency("simply-supported-15", 4, lambda L, EI, mu: references.simply_supported_frequency(4, L, EI, mu))),
    Case("continuous-2x15: f1, antisymmetric (Hz)", "closed form, one simply supported span", 1e-6,
         _frequency("continuous-2x15", 1, lambda L, EI, mu: references.simply_supported_frequency(1, L, EI, mu))),
    Case("continuous-2x15: f2, symmetric (Hz)", "closed form, propped cantilever tan λL = tanh λL", 1e-4,
         _frequency("continuous-2x15", 2, references.two_span_symmetric_frequency)),
    Case("static max moment at C1, 2-axle on simply-supported-15 (N·m)",
         "exact influence line M = min(a, L−a)/2 (FE nodal moments: ≤ 0.2 % off for loads between nodes)",
         2e-3, _static_sagging),
    Case("static max hogging at B1, 5-axle on continuous-2x15 (N·m)", "three-moment equation influence line",
         1e-6, _static_hogging),
    Case("moving force 280 kN at 20 m/s: peak mid-span deflection (m)", "Frýba's modal series, 40 modes", 0.01,
         lambda: _fryba_deflection(20.0)),
    Case("moving force 280 kN at 40 m/s: peak mid-span deflection (m)", "Frýba's modal series, 40 modes", 0.01,
         lambda: _fryba_deflection(40.0)),
    Case("moving force 280 kN at 40 m/s: peak mid-span moment (N·m)", "Frýba's modal series, 400 modes", 0.025,
         lambda: _fryba_moment(40.0)),
    Case("sprung mass 20 t at 25 m/s: peak mid-span deflection (m)", "exact sine modes + DOP853 (9 modes)", 0.01,
         _sprung_mass_deflection),
    Case("sprung mass 20 t at 25 m/s: peak dynamic tyre force (N)", "exact sine modes + DOP853 (9 modes)", 0.05,
         _sprung_mass_force),
    Case("crawl 2 km/h, moving force on simply-supported-15: DAF", "static response: DAF = 1", 1e-3,
         _crawl("simply-supported-15", "moving-force", "DAF")),
    Case("crawl 2 km/h, sprung mass on continuous-2x15: SDAF1", "static response: DAF = 1", 1e-3,
         _crawl("continuous-2x15", "sprung-mass", "SDAF1")),
    Case("crawl 2 km/h, sprung mass on continuous-2x15: HDAF", "static response: DAF = 1", 1e-3,
         _crawl("continuous-2x15", "sprung-mass", "HDAF")),
    Case("2-axle, 100 km/h, class B on continuous-2x15: FSDAF1, all modes", "dense solver (full matrices)", 1e-9,
         _paths("dense", "all", "FSDAF1")),
    Case("2-axle, 100 km/h, class B on continuous-2x15: FHDAF, all modes", "dense solver (full matrices)", 1e-9,
         _paths("dense", "all", "FHDAF")),
    Case("2-axle, 100 km/h, class B on continuous-2x15: FSDAF1, default modes", "all 119 modes", 1e-3,
         _paths("all", "auto", "FSDAF1")),
    Case("sprung mass off a 0.2 m step at 10 m/s: flight time (s)", "free fall √(2h/g) (to one step, Δt)", 0.015,
         _ballistic_flight),
    Case("simply-supported-15 with clamped ends (stiff rotational springs): f1 (Hz)",
         "closed form (β₁L)²√(EI/μL⁴)/2π, cos βL cosh βL = 1", 1e-5, _clamped_frequency),
    Case("stiff 15 m beam on two 1 MN/m supports: bounce (Hz)", "rigid bar on springs √(2k/m)/2π", 1e-4,
         _bar_on_springs(0)),
    Case("stiff 15 m beam on two 1 MN/m supports: pitch (Hz)", "rigid bar on springs √(6k/m)/2π", 1e-4,
         _bar_on_springs(1)),
    Case("2-axle braking at 1 m/s², cg 1.5 m high: front axle load transfer (N)", "statics m·a·h/L", 1e-6,
         _braking_transfer),
]


def format_table(checks: list[Check]) -> str:
    """The checks as a text table, one row per case, and a summary line."""
    width = max(len(c.name) for c in checks)
    lines = [f"{'case':<{width}}  {'reference':>12}  {'computed':>12}  {'rel. diff':>9}  {'tolerance':>9}  result  source"]
    for c in checks:
        lines.append(f"{c.name:<{width}}  {c.reference:>12.6g}  {c.computed:>12.6g}  {c.relative_difference:>9.1e}"
                     f"  {c.tolerance:>9.2g}  {'pass' if c.passed else 'FAIL':<6}  {c.source}")
    failed = sum(not c.passed for c in checks)
    lines.append(f"{len(checks) - failed} of {len(checks)} cases pass" + (f"; {failed} FAIL" if failed else ""))
    return "\n".join(lines)


def all_passed(checks: list[Check]) -> bool:
    return all(c.passed for c in checks) and not math.isnan(sum(c.relative_difference for c in checks))
