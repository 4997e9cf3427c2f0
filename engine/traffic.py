"""An event of several vehicles on one bridge: their motions, their combined coupled system, the run.

Each vehicle of an :class:`Event` (:class:`EventVehicle`) has its own model, speed, optional constant
acceleration (negative: braking), direction (``"left-to-right"``: towards +x, or ``"right-to-left"``)
and entry: the position of its front axle at t = 0 (``entry_position``, m; x = 0 at the bridge's left
end) or a ``time_offset`` (s) at which its front axle is at the start of its own approach —
``-approach`` for a vehicle driving left to right, ``L + approach`` for one driving right to left.

The coupled system (docs/model.md §4.4) puts the vehicles' DOFs side by side (:class:`Convoy`:
block-diagonal matrices, each vehicle's axles numbered after the previous vehicle's); every axle has
its own position ``x_i(t)`` and signed velocity ``u_i`` along x (``ṙ_i = u_i·dr/dx``: a right-to-left
axle has ``u_i = −|v|``), and all of them load the same deck through the kernel of
:mod:`engine.kernel`. All vehicles drive over one road surface: the heights at a given x are the same
whichever way a vehicle goes. The event runs from t = 0, every vehicle at rest in static equilibrium
(zero state), until every vehicle's last axle has left the bridge.

Static reference: the static axle loads of all vehicles along the event's own trajectory
(:func:`event_static_envelope`); an event of one vehicle driving left to right uses the crawl
envelope (:func:`engine.factors.static_envelope`), so it reproduces a single run exactly.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg

from .bridge import Bridge, BridgeModel, build_bridge_model
from .coupling import system_tables
from .errors import InputError
from .factors import STATIC_STEP, Factors, StaticEnvelope, amplification_factors, shear_sections, static_envelope
from .integrators import WILSON_THETA, Integrator, make_integrator
from .march import Crossing, check_contact, crossing_steps, first_coupled_step, march
from .modal import check_modes, modal_basis
from .reducers import Histories
from .road import RoadProfile
from .scenario import (DEFAULT_CONTACT, DEFAULT_MODES, KMH, RoadSpec, _generated_road, check_step_length,
                       check_vehicle_resolved)
from .simulation import Envelope, RunResult, StaticHistories, check_finite_run, static_moment_history
from .validation import non_negative, number, positive
from .vehicle import Vehicle

DIRECTIONS = ("left-to-right", "right-to-left")


def check_direction(value) -> str:
    """``value`` if it names a direction of :data:`DIRECTIONS`, else :class:`InputError` naming ``direction``."""
    if value not in DIRECTIONS:
        raise InputError(f"direction: unknown direction {value!r} (choose from {', '.join(DIRECTIONS)})")
    return value


@dataclass(frozen=True)
class EventVehicle:
    """One vehicle of an event.

    ``speed`` (m/s, > 0) is the speed at t = 0 with ``entry_position`` (m, the front axle's x at t = 0),
    or the speed when its front axle is at the start of its approach with ``time_offset`` (s, ≥ 0; the
    default is a time offset of 0). ``acceleration`` (m/s², negative: braking) is constant over the
    whole event, in the direction of travel. ``name`` defaults to the vehicle model's name.
    """

    vehicle: Vehicle
    speed: float
    direction: str = "left-to-right"
    entry_position: float | None = None
    time_offset: float | None = None
    acceleration: float = 0.0
    name: str | None = None

    def __post_init__(self) -> None:
        positive("speed", self.speed)
        check_direction(self.direction)
        object.__setattr__(self, "acceleration", number("acceleration", self.acceleration))
        if self.entry_position is not None and self.time_offset is not None:
            raise InputError("entry_position: give either entry_position or time_offset, not both")
        if self.entry_position is not None:
            object.__setattr__(self, "entry_position", number("entry_position", self.entry_position))
        if self.time_offset is not None:
            non_negative("time_offset", self.time_offset)
        if self.name is None:
            object.__setattr__(self, "name", self.vehicle.name)

    @property
    def sign(self) -> float:
        """+1.0 towards +x (left to right), −1.0 towards −x."""
        return 1.0 if self.direction == "left-to-right" else -1.0

    @property
    def speed_kmh(self) -> float:
        return self.speed / KMH


@dataclass(frozen=True)
class Motion:
    """The kinematics of one vehicle in an event: front axle at ``x0`` (m) at t = 0 with speed ``v0`` (m/s)
    and ``acceleration`` (m/s²) along ``sign`` (+1 towards +x); axles ``offsets`` (m) behind the front
    axle. A braking vehicle that comes to rest (only ever after its last axle has left the bridge)
    stays where it stopped, ``t_stop`` (s; inf if it never stops)."""

    sign: float
    x0: float
    v0: float
    acceleration: float
    offsets: np.ndarray
    steps: int

    @property
    def t_stop(self) -> float:
        return self.v0 / -self.acceleration if self.acceleration < 0.0 else math.inf

    def _clock(self, t: np.ndarray) -> np.ndarray:
        return np.minimum(t, self.t_stop) if self.acceleration < 0.0 else t

    def front(self, t: np.ndarray) -> np.ndarray:
        """The front axle's x (m) at times ``t`` (s)."""
        sv = self.sign * self.v0
        if self.acceleration == 0.0:
            return self.x0 + sv * t
        sa, tt = self.sign * self.acceleration, self._clock(t)
        return self.x0 + sv * tt + 0.5 * sa * tt * tt

    def positions(self, t: np.ndarray) -> np.ndarray:
        """(len(t), n_axles) every axle's x (m) at times ``t`` (s)."""
        return self.front(t)[:, None] - (self.sign * self.offsets)[None, :]

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """(len(t),) the signed velocity along x (m/s) at times ``t`` (s)."""
        sv = self.sign * self.v0
        if self.acceleration == 0.0:
            return np.full(len(t), sv)
        v = sv + self.sign * self.acceleration * self._clock(t)
        return np.where(t >= self.t_stop, 0.0, v)

    def top_speed(self, duration: float) -> float:
        """The highest speed (m/s) over ``0 .. duration`` s."""
        return float(max(self.v0, self.v0 + self.acceleration * duration))


def vehicle_motion(ev: EventVehicle, bridge_length: float, approach: float, dt: float) -> Motion:
    """The :class:`Motion` of ``ev`` on a bridge of ``bridge_length`` (m) with approaches of ``approach`` (m),
    and the number of steps of ``dt`` (s) until its last axle has left the bridge.

    :class:`InputError` (fields of ``ev``) for an entry on or past the bridge, a time offset at which
    an accelerating vehicle would not yet have been moving, or a vehicle that stops on the bridge.
    """
    sign, a, length = ev.sign, ev.acceleration, ev.vehicle.length
    start = -approach if sign > 0 else bridge_length + approach
    if ev.entry_position is not None:
        x0, v0 = float(ev.entry_position), float(ev.speed)
        if (sign > 0 and x0 > 0.0) or (sign < 0 and x0 < bridge_length):
            side = "x <= 0 for a vehicle driving left to right" if sign > 0 else \
                f"x >= {bridge_length:g} for a vehicle driving right to left"
            raise InputError(f"entry_position: the front axle must start off the bridge on its approach ({side}), "
                             f"got {x0:g} m")
    else:
        tau = float(ev.time_offset or 0.0)
        v0 = float(ev.speed) - a * tau
        if tau > 0.0 and not v0 > 0.0:
            raise InputError(f"time_offset: accelerating at {a:g} m/s² the vehicle would have had no speed "
                             f"{tau:g} s before reaching its approach; use entry_position or a smaller offset")
        x0 = start - sign * (ev.speed * tau - 0.5 * a * tau * tau) if tau > 0.0 else start
    to_bridge = -x0 if sign > 0 else x0 - bridge_length
    steps = crossing_steps(bridge_length, length, v0, to_bridge, dt, a)
    return Motion(sign, float(x0), float(v0), float(a), ev.vehicle.axle_offsets.astype(float), steps)


@dataclass(frozen=True, eq=False)
class Convoy:
    """The vehicles of an event as one linear system: their DOFs side by side (vehicle 1's, then vehicle 2's,
    …), block-diagonal matrices, their axles in the same order; the interface of :class:`Vehicle` that the
    coupling (:func:`engine.coupling.system_tables`), the reducers and the dense solver read. Every
    member is a multibody/sprung-mass vehicle, or every member a moving force."""

    members: tuple[Vehicle, ...]
    accelerations: tuple[float, ...]

    def __post_init__(self) -> None:
        forces = [v.model == "moving-force" for v in self.members]
        if any(forces) and not all(forces):
            raise InputError("vehicles: a moving force cannot share an event with vehicles that have dynamics "
                             "(use moving forces for every vehicle, or none)")

    @property
    def name(self) -> str:
        return " + ".join(v.name for v in self.members)

    @property
    def model(self) -> str:
        return self.members[0].model if self.members[0].model == "moving-force" else "multibody"

    @property
    def n_axles(self) -> int:
        return sum(v.n_axles for v in self.members)

    @property
    def n_dof(self) -> int:
        return sum(v.n_dof for v in self.members)

    @cached_property
    def axle_ranges(self) -> list[slice]:
        """Each member's axles in the combined axle order."""
        edges = np.cumsum([0] + [v.n_axles for v in self.members])
        return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]

    @cached_property
    def dof_ranges(self) -> list[slice]:
        """Each member's DOFs in the combined DOF order."""
        edges = np.cumsum([0] + [v.n_dof for v in self.members])
        return [slice(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]

    @cached_property
    def axle_dof(self) -> np.ndarray:
        """(n_axles,) combined DOF of every axle (``-1`` for a moving force)."""
        return np.concatenate([np.where(v.axle_dof >= 0, v.axle_dof + r.start, -1)
                               for v, r in zip(self.members, self.dof_ranges)])

    @cached_property
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Block-diagonal ``(M, C, K)`` of the members on a rigid road."""
        if self.n_dof == 0:
            return np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((0, 0))
        return tuple(scipy.linalg.block_diag(*(v.matrices[k] for v in self.members if v.n_dof))
                     for k in range(3))

    @property
    def static_loads(self) -> np.ndarray:
        return np.concatenate([v.static_loads for v in self.members])

    @property
    def tyre_stiffness(self) -> np.ndarray:
        return np.concatenate([v.tyre_stiffness for v in self.members])

    @property
    def tyre_damping(self) -> np.ndarray:
        return np.concatenate([v.tyre_damping for v in self.members])

    def inertial_loads(self) -> np.ndarray | None:
        """(n_dof,) the members' pitch moments of their accelerations (N·m,
        :meth:`engine.vehicle.Vehicle.inertial_loads`), or None if no member accelerates."""
        if all(a == 0.0 for a in self.accelerations):
            return None
        return np.concatenate([v.inertial_loads(a) for v, a in zip(self.members, self.accelerations)])


@dataclass(frozen=True)
class Event:
    """Several vehicles (:class:`EventVehicle`) on ``bridge`` over one road: the event's settings as those of
    :class:`engine.scenario.Scenario` (``approach`` m, ``dt`` s, integrator, modes, contact). ``name``
    labels reports. The event lasts until every vehicle's last axle has left the bridge, or ``duration``
    (s) if that is longer (the bridge's free vibration afterwards)."""

    bridge: Bridge
    vehicles: tuple[EventVehicle, ...]
    road: RoadSpec = field(default_factory=RoadSpec)
    approach: float = 100.0
    integrator: str = "wilson"
    dt: float = 0.002
    theta: float = WILSON_THETA
    modes: str | int = DEFAULT_MODES
    contact: str = DEFAULT_CONTACT
    allow_coarse: bool = False
    name: str = "event"
    duration: float | None = None

    def __post_init__(self) -> None:
        if not self.vehicles:
            raise InputError("vehicles: an event needs at least one vehicle")
        object.__setattr__(self, "vehicles", tuple(self.vehicles))
        non_negative("approach", self.approach)
        if self.duration is not None:
            non_negative("duration", self.duration)
        self.make_integrator()
        object.__setattr__(self, "modes", check_modes(self.modes))
        check_contact(self.contact)
        self.convoy                                     # mixing moving forces with dynamics is refused here
        motions = self.motions                          # a vehicle that stops on the bridge is refused here
        if not self.allow_coarse:
            for k, (ev, m) in enumerate(zip(self.vehicles, motions)):
                try:
                    check_step_length(m.top_speed(self.n_steps * self.dt), self.dt, self.bridge.element_length)
                    check_vehicle_resolved(ev.vehicle, self.dt)
                except InputError as exc:
                    raise InputError(f"vehicle {k + 1}: {exc}") from None

    def make_integrator(self) -> Integrator:
        return make_integrator(self.integrator, self.dt, self.theta)

    @cached_property
    def motions(self) -> list[Motion]:
        out = []
        for k, ev in enumerate(self.vehicles):
            try:
                out.append(vehicle_motion(ev, self.bridge.length, self.approach, self.dt))
            except InputError as exc:
                raise InputError(f"vehicle {k + 1}: {exc}") from None
        return out

    @cached_property
    def convoy(self) -> Convoy:
        return Convoy(tuple(ev.vehicle for ev in self.vehicles), tuple(ev.acceleration for ev in self.vehicles))

    @property
    def n_steps(self) -> int:
        """Steps until every vehicle's last axle has left the bridge (at least ``duration``)."""
        steps = max(m.steps for m in self.motions)
        if self.duration is not None:
            steps = max(steps, math.ceil(self.duration / self.dt - 1e-9))
        return steps

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.n_steps + 1) * self.dt

    @property
    def single(self) -> bool:
        """One vehicle driving left to right: the case of a single run (:class:`engine.scenario.Scenario`)."""
        return len(self.vehicles) == 1 and self.vehicles[0].direction == "left-to-right"

    def positions(self, t: np.ndarray) -> np.ndarray:
        """(len(t), n_axles) every axle's x (m) at times ``t`` (s), vehicles in order."""
        return np.ascontiguousarray(np.hstack([m.positions(t) for m in self.motions]))

    def velocities(self, t: np.ndarray) -> np.ndarray:
        """(len(t), n_axles) every axle's signed velocity along x (m/s) at times ``t`` (s)."""
        return np.ascontiguousarray(np.hstack([np.repeat(m.velocity(t)[:, None], len(m.offsets), axis=1)
                                               for m in self.motions]))

    def road_extent(self) -> tuple[float, float]:
        """The interval of x (m) the road must cover: every axle's whole path over the event, with the margin
        of :func:`engine.simulation.path_extent` past the bridge (the same interval for one vehicle)."""
        L, X, duration = self.bridge.length, self.positions(self.time), self.n_steps * self.dt
        lo, hi = math.inf, -math.inf
        for m, ev, k in zip(self.motions, self.vehicles, self.convoy.axle_ranges):
            margin = max(1.0, 2.0 * m.top_speed(duration) * self.dt)
            length = ev.vehicle.length
            if m.sign > 0:
                lo = min(lo, m.x0 - length)
                hi = max(hi, L + length + margin, float(X[:, k].max()) + 2.0 * m.top_speed(duration) * self.dt)
            else:
                lo = min(lo, -length - margin, float(X[:, k].min()) - 2.0 * m.top_speed(duration) * self.dt)
                hi = max(hi, m.x0 + length)
        return float(lo), float(hi)


def build_event_road(event: Event, n_profiles: int = 1) -> RoadProfile:
    """The road of ``event`` over :meth:`Event.road_extent` (m, upward positive): one surface for all vehicles."""
    from .road import load_profile_csv

    x_start, x_end = event.road_extent()
    spec = event.road
    if spec.kind == "file":
        profile = load_profile_csv(spec.path)
        if profile.x[0] > x_start + 1e-9 or profile.x[-1] < x_end - 1e-9:
            raise InputError(f"profile: {spec.path} covers x = {profile.x[0]:g}..{profile.x[-1]:g} m but the "
                             f"vehicles' paths need x = {x_start:g}..{x_end:g} m (x = 0 at the bridge's left end)")
        return profile
    return _generated_road(spec, (x_start, x_end), n_profiles, 0)


def event_crossing(model: BridgeModel, event: Event, road: RoadProfile, integrator: Integrator | None = None,
                   modes: str | int | None = None) -> Crossing:
    """The :class:`engine.march.Crossing` of ``event`` over ``road``: the combined system's tables, every
    axle's position and signed velocity at every step, the road's interpolation there."""
    integrator = integrator or event.make_integrator()
    basis = modal_basis(model, event.modes if modes is None else modes, integrator.dt)
    convoy, first = event.convoy, event.motions[0]
    t = event.time
    X = event.positions(t)
    index, weight = road.interpolation(X)
    return Crossing(basis, convoy, system_tables(convoy, integrator, convoy.inertial_loads()), first.v0,
                    first.acceleration, t, first.front(t), X, road, index.reshape(X.shape), weight.reshape(X.shape),
                    first_coupled_step(model.length, X), event.velocities(t))


def simulate_event(model: BridgeModel, event: Event, road: RoadProfile, integrator: Integrator | None = None,
                   modes: str | int | None = None) -> RunResult:
    """Time histories of ``event`` for every profile of ``road`` (the fields of :class:`engine.simulation.RunResult`
    over the combined axles and DOFs, vehicles in order; ``front_position`` and ``speed`` are the first
    vehicle's). Raises ``FloatingPointError`` if the solution is not finite."""
    integrator = integrator or event.make_integrator()
    c = event_crossing(model, event, road, integrator, modes)
    h = Histories()
    unsettled = march(c, h, event.contact)
    convoy = event.convoy
    result = RunResult(
        speed=float(c.speed), dt=float(integrator.dt), time=c.time, front_position=c.front, axle_positions=c.X,
        x_nodes=model.x_nodes, deflection=h.deflection, moments=h.moments,
        static_histories=StaticHistories(model, convoy, c.X), shears=h.shears, contact_forces=h.contact_forces,
        static_loads=convoy.static_loads, vehicle_displacements=h.vehicle_displacements,
        vehicle_velocities=h.vehicle_velocities, road_heights=h.road_heights, in_contact=h.in_contact,
        compression=h.compression, contact_model=event.contact, n_modes=c.basis.n_modes, unsettled_steps=unsettled,
        first_moving=c.first_coupled + 1,
    )
    check_finite_run(result)
    return result


def event_static_envelope(model: BridgeModel, event: Event, step: float = STATIC_STEP,
                          refine_levels: int = 3) -> StaticEnvelope:
    """Extremes of the static moments and shear forces of all vehicles' static axle loads along the event's
    own trajectory (``K_b y = f`` at every instant, exact influence lines).

    Instants: the event's time steps, each divided so that no axle moves more than ``step`` (m) between
    samples; then ``refine_levels`` times, around the instants of the largest and smallest value at every
    reference section (moments) and every :func:`engine.factors.shear_sections` node (shear), a grid ten
    times finer. ``front_positions`` holds the first vehicle's front axle at every instant sampled.
    """
    duration = event.n_steps * event.dt
    fastest = max(m.top_speed(duration) for m in event.motions)
    per_step = max(1, math.ceil(fastest * event.dt / step - 1e-9))
    times = np.arange(event.n_steps * per_step + 1) / per_step * event.dt
    front = event.motions[0].front

    def static(t: np.ndarray, quantity: str) -> np.ndarray:
        return static_moment_history(model, event.convoy, event.positions(t), quantity)

    def refined(quantity: str, nodes: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        samples, extremes = [times], [static(times, quantity)]
        width = event.dt / per_step
        for _ in range(refine_levels):
            level = extremes[-1][:, nodes]
            best = np.concatenate([samples[-1][np.argmax(level, axis=0)], samples[-1][np.argmin(level, axis=0)]])
            fine = np.clip((best[:, None] + np.linspace(-width, width, 21)[None, :]).ravel(), 0.0, duration)
            samples.append(fine)
            extremes.append(static(fine, quantity))
            width /= 10
        every = np.concatenate(extremes)
        return np.concatenate(samples), every.max(axis=0), every.min(axis=0)

    moments = refined("moment", [s.node for s in model.sections])
    shears = refined("shear", list(shear_sections(model).values()))
    return StaticEnvelope(front(np.concatenate([moments[0], shears[0]])), *moments[1:], *shears[1:])


@dataclass
class EventRun:
    """Everything one run of an event produced (the fields of :class:`engine.scenario.ScenarioRun`;
    ``result`` over the combined axles, :attr:`Convoy.axle_ranges` per vehicle)."""

    event: Event
    model: BridgeModel
    road: RoadProfile
    static: StaticEnvelope
    factors: Factors
    result: RunResult
    envelope: Envelope
    elapsed_s: float

    @property
    def convoy(self) -> Convoy:
        return self.event.convoy


def run_event(event: Event, n_profiles: int = 1) -> EventRun:
    """Build the model and the road, integrate the event keeping its histories, and reduce to factors against
    the static reference of the module docstring."""
    start = _time.perf_counter()
    model = build_bridge_model(event.bridge)
    road = build_event_road(event, n_profiles)
    result = simulate_event(model, event, road)
    envelope = Envelope.from_run(result)
    static = static_envelope(model, event.vehicles[0].vehicle) if event.single else event_static_envelope(model, event)
    factors = amplification_factors(model, envelope, static)
    return EventRun(event, model, road, static, factors, result, envelope, _time.perf_counter() - start)



def run_estimate(event: Event, n_profiles: int = 1):
    """Memory and time of :func:`run_event` (:class:`engine.limits.Estimate`), from the event's settings only:
    its time grid, road and every per-step output of the combined axles and DOFs."""
    from .limits import OVERHEAD, ROAD_SPACING, SECONDS_PER_PROFILE_STEP, SECONDS_PER_STEP, Estimate, model_dofs

    nodes, dofs = model_dofs(event.bridge)
    steps, convoy = float(event.n_steps), event.convoy
    lo, hi = event.road_extent()
    per_step = 3 * convoy.n_axles + 2 + nodes + n_profiles * (3 * nodes + 6 * convoy.n_axles + 2 * convoy.n_dof)
    floats = steps * per_step + (hi - lo) / ROAD_SPACING * n_profiles * 6 + 8.0 * dofs * nodes
    what = f"this event ({steps:.3g} steps of {event.dt:g} s, {len(event.vehicles)} vehicles)"
    return Estimate(what, OVERHEAD * 8.0 * floats, steps * (SECONDS_PER_STEP + SECONDS_PER_PROFILE_STEP * n_profiles))
