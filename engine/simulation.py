"""Coupled vehicle–bridge time integration (the model: ``docs/model.md``).

The coupled system ``M_g ü + C_g u̇ + K_g u = f`` with ``u = [y_v; q_b]`` is advanced by an
:class:`~engine.integrators.Integrator` (Wilson-θ by default); matrices and loads are taken at
the vehicle position of the step's end. Each tyre couples its axle DOF to the deck displacement
under it through the Hermite shape functions ``N_b``; off the deck a tyre acts on the rigid road.

Coupling and loads (vertical upward positive, loads downward):

* axle DOF:    ``K_t·r + C_t·ṙ``          (``r`` road height, ``ṙ = v·dr/dx``)
* bridge DOFs: ``N_bᵀ·(−P − K_t·r − C_t·ṙ)``
* tyre terms: ``K_t·(y_u − N_b·q_b)`` and ``C_t·(ẏ_u − N_b·q̇_b)`` (the deck velocity under a tyre is
  ``N_b·q̇_b``; the convective term ``v·N_b'·q_b`` is not included, as in the paper's Eqs. 5–7).

Two solvers integrate the same equations:

* :func:`simulate` / :func:`simulate_envelope` — the compiled kernel (:mod:`engine.kernel`) in
  the bridge's modal coordinates, all modes or a cut-off with static correction
  (:mod:`engine.modal`), many profiles at once, full histories or only the extremes;
* :func:`engine.dense.simulate_dense` — the reference: the full physical matrices assembled and
  solved densely every step, one profile at a time, all modes (slow; for tests).

With every mode kept they agree to round-off (``tests/test_solver_paths.py``). Tyre contact is
``"bilateral"`` (the linear tyre also pulls; a force ≤ 0 is only flagged) or ``"unilateral"``
(the wheel lifts off; see :mod:`engine.kernel`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import kernel
from .approach import entry_state
from .bridge import BridgeModel
from .errors import InputError, check_finite_result
from .validation import non_negative, positive
from .integrators import Integrator, wilson
from .march import (CONTACT_MODELS, Crossing, check_contact, crossing_grid, make_crossing,  # noqa: F401 (re-exported)
                    march)
from .reducers import Histories, MomentEnvelope, history_extremes
from .modal import modal_basis
from .road import RoadProfile
from .vehicle import Vehicle

__all__ = ["RunResult", "Envelope", "simulate", "simulate_envelope", "moment_envelope", "path_extent",
           "crossing_grid", "static_moment_history", "StaticHistories", "lift_off_intervals", "CONTACT_MODELS"]


@dataclass
class RunResult:
    """Time histories of one crossing, for ``n_profiles`` road profiles at once.

    Arrays have the profile axis first. Units SI; displacements upward positive, moments sagging
    positive, contact forces positive in compression.

    Attributes
    ----------
    time : (n_t,) s, from 0 (front axle at ``-approach``).
    front_position : (n_t,) m, x of the front axle (x = 0 at the bridge's left end).
    axle_positions : (n_t, n_axles) m.
    x_nodes : (n_nodes,) m.
    deflection : (n_p, n_t, n_nodes) nodal vertical displacement (m).
    moments : (n_p, n_t, n_nodes) nodal bending moment, total (N·m).
    static_moments : (n_t, n_nodes) nodal bending moment of the static axle loads at the same
        positions (N·m); formed on first use (``static_histories``, a :class:`StaticHistories`).
    shears, static_shears : the same for the nodal shear force ``V = dM/dx`` (N;
        :attr:`engine.bridge.BridgeModel.shear_matrix` gives the sign).
    contact_forces : (n_p, n_t, n_axles) total tyre force ``P_i`` + dynamic (N); 0 while a wheel is
        off the surface (unilateral contact).
    vehicle_displacements, vehicle_velocities : (n_p, n_t, n_vehicle_dofs) vehicle DOFs (m, rad) and
        rates (m/s, rad/s).
    road_heights : (n_p, n_t, n_axles) road height under each axle (m).
    in_contact : (n_p, n_t, n_axles) whether each tyre touches the surface (always for bilateral).
    compression : (n_p, n_t, n_axles) tyre compression ``P/K_t + r + w − y_u`` (m); negative: the
        wheel is above the surface by that much (0 for a moving force).
    contact_model : ``"bilateral"`` or ``"unilateral"``; n_modes : bridge modes integrated.
    unsettled_steps : (n_p,) steps whose contact set did not settle (always 0 for bilateral).
    first_moving : time index before which the bridge is exactly at rest (no axle has reached the deck):
        ``deflection``, ``moments`` and ``shears`` (and the static ones) are exactly zero there.
    """

    speed: float
    dt: float
    time: np.ndarray
    front_position: np.ndarray
    axle_positions: np.ndarray
    x_nodes: np.ndarray
    deflection: np.ndarray
    moments: np.ndarray
    static_histories: "StaticHistories"
    shears: np.ndarray
    contact_forces: np.ndarray
    static_loads: np.ndarray
    vehicle_displacements: np.ndarray
    vehicle_velocities: np.ndarray
    road_heights: np.ndarray
    in_contact: np.ndarray
    compression: np.ndarray
    contact_model: str = "bilateral"
    n_modes: int = 0
    unsettled_steps: np.ndarray | None = None
    first_moving: int = 0

    @property
    def static_moments(self) -> np.ndarray:
        return self.static_histories.moments

    @property
    def static_shears(self) -> np.ndarray:
        return self.static_histories.shears

    @property
    def n_profiles(self) -> int:
        return self.moments.shape[0]

    @property
    def n_steps(self) -> int:
        return len(self.time) - 1


def path_extent(bridge_length: float, vehicle: Vehicle, speed: float, approach: float,
                dt: float) -> tuple[float, float]:
    """Interval of x (m, from the bridge's left end) that the road profile must cover for this crossing of a
    bridge ``bridge_length`` (m) long at ``speed`` (m/s), with an ``approach`` (m) and time step ``dt`` (s).

    From the last axle's start, ``-approach - vehicle.length``, to
    ``bridge_length + vehicle.length + max(1 m, 2·speed·dt)``, which is past the front axle's last
    position. For ordinary speeds (``speed·dt <= 0.5`` m) the interval does not depend on the speed,
    so one set of random profiles serves a whole speed sweep unchanged.
    """
    positive("speed", speed)
    positive("dt", dt)
    non_negative("approach", approach)
    return (float(-approach - vehicle.length),
            float(bridge_length + vehicle.length + max(1.0, 2.0 * speed * dt)))


class StaticHistories:
    """The static response at every step of a run, formed when first read: ``moments`` (N·m) and ``shears``
    (N), (n_t, n_nodes) each, of the static axle loads of ``vehicle`` at the axle positions ``X``
    (n_t, n_axles) (:func:`static_moment_history`). A run whose static histories nobody reads (a factors-only
    ``vbi run``) does not pay for them (0.3–0.4 ms of a crossing)."""

    def __init__(self, model: BridgeModel, vehicle: Vehicle, X: np.ndarray) -> None:
        self.model, self.vehicle, self.X = model, vehicle, X

    @cached_property
    def moments(self) -> np.ndarray:
        return static_moment_history(self.model, self.vehicle, self.X)

    @cached_property
    def shears(self) -> np.ndarray:
        return static_moment_history(self.model, self.vehicle, self.X, "shear")

    def __getstate__(self) -> dict:
        """Pickled formed (a background run's result crosses to the explorer without the model's tables)."""
        return {"moments": self.moments, "shears": self.shears}


def static_moment_history(model: BridgeModel, vehicle: Vehicle, X: np.ndarray, quantity: str = "moment") -> np.ndarray:
    """Nodal moments (N·m) of the static axle loads at axle positions ``X`` (n_t, n_axles) → (n_t, n_nodes);
    with ``quantity="shear"`` the nodal shear forces (N) instead.

    ``K_b y = f`` for each position: the exact static influence line of every axle (``K⁻¹``),
    weighted by its static load.
    """
    X = np.ascontiguousarray(X, dtype=float)
    out = np.zeros((X.shape[0], model.n_nodes))         # rows with no axle on the deck stay untouched
    table = model.dof_moment_flexibility if quantity == "moment" else model.dof_shear_flexibility
    kernel.static_moments(table, X, vehicle.static_loads.astype(float), float(model.length),
                          float(model.bridge.element_length), out, np.zeros(model.n_nodes))
    return out


def checked_crossing(model, vehicle, speed, road, approach, integrator, modes, contact,
                     acceleration: float = 0.0) -> Crossing:
    """The :class:`~engine.march.Crossing` of :func:`simulate`'s arguments (``speed`` m/s, ``approach`` m,
    ``acceleration`` m/s²) once ``speed``, ``approach`` and ``contact`` are checked (:class:`InputError`)."""
    positive("speed", speed)
    non_negative("approach", approach)
    check_contact(contact)
    return make_crossing(modal_basis(model, modes, integrator.dt), vehicle, speed, road, approach, integrator,
                         acceleration)


def simulate(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile, approach: float = 100.0,
             integrator: Integrator | None = None, modes: str | int = "auto",
             contact: str = "bilateral", acceleration: float = 0.0) -> RunResult:
    """Simulate one crossing for every profile of ``road`` at once, keeping full time histories.

    Parameters
    ----------
    model : the bridge FE model (:func:`engine.bridge.build_bridge_model`).
    vehicle : the vehicle.
    speed : vehicle speed (m/s), > 0.
    road : road profiles (m, upward positive) covering :func:`path_extent`.
    approach : length of road (m) before the bridge; the front axle starts at ``-approach``.
    integrator : time-stepping scheme, Wilson-θ with Δt = 0.002 s by default.
    modes : bridge modes integrated: ``"all"``, ``"auto"`` (see :func:`engine.modal.mode_count`) or a number.
    contact : ``"bilateral"`` or ``"unilateral"`` tyres.
    acceleration : constant acceleration (m/s², negative: braking) from ``speed`` at the start; the
        bodies' pitch moments from their inertia included (:meth:`engine.vehicle.Vehicle.inertial_loads`).

    Returns
    -------
    RunResult
        Raises ``FloatingPointError`` if the solution is not finite.
    """
    integrator = integrator or wilson()
    c = checked_crossing(model, vehicle, speed, road, approach, integrator, modes, contact, acceleration)
    h = Histories()
    unsettled = march(c, h, contact)
    result = RunResult(
        speed=float(speed), dt=float(integrator.dt), time=c.time, front_position=c.front, axle_positions=c.X,
        x_nodes=model.x_nodes, deflection=h.deflection, moments=h.moments,
        static_histories=StaticHistories(model, vehicle, c.X), shears=h.shears, contact_forces=h.contact_forces,
        static_loads=vehicle.static_loads, vehicle_displacements=h.vehicle_displacements,
        vehicle_velocities=h.vehicle_velocities, road_heights=h.road_heights, in_contact=h.in_contact,
        compression=h.compression, contact_model=contact, n_modes=c.basis.n_modes, unsettled_steps=unsettled,
        first_moving=c.first_coupled + 1,
    )
    check_finite_run(result)
    return result


def check_finite_run(result: RunResult) -> None:
    """``FloatingPointError`` if a result of the run is NaN or inf (the bridge's only where it moves)."""
    moving = slice(result.first_moving, None)
    check_finite_result("run", result.deflection[:, moving], result.moments[:, moving], result.shears[:, moving],
                        result.contact_forces, result.vehicle_displacements)


@dataclass
class Envelope:
    """Extremes over the whole crossing, per profile (what the amplification factors need).

    Attributes
    ----------
    moment_max, moment_min : (n_p, n_nodes) largest / smallest total moment at each node (N·m).
    deflection_min : (n_p, n_nodes) smallest (most downward) nodal displacement (m, upward positive).
    contact_min : (n_p, n_axles) smallest total tyre force (N).
    shear_max, shear_min : (n_p, n_nodes) largest / smallest total shear force (N), or None (only runs with
        histories keep shear).
    """

    moment_max: np.ndarray
    moment_min: np.ndarray
    deflection_min: np.ndarray
    contact_min: np.ndarray
    shear_max: np.ndarray | None = None
    shear_min: np.ndarray | None = None

    @classmethod
    def from_run(cls, run: RunResult) -> "Envelope":
        """Envelope of a :class:`RunResult` (the same moments as :func:`simulate_envelope`, and shear).

        Read only where the bridge moves (``run.first_moving`` on); the zeros of its rest before count."""
        shape = (run.n_profiles, len(run.x_nodes))
        extremes = []
        for values in (run.moments, run.shears, run.deflection):         # one compiled pass each
            high, low = np.empty(shape), np.empty(shape)
            history_extremes(values, int(run.first_moving), high, low)
            extremes += [high, low]
        moment_max, moment_min, shear_max, shear_min, _, deflection_min = extremes
        return cls(moment_max, moment_min, deflection_min, run.contact_forces.min(axis=1), shear_max, shear_min)


def simulate_envelope(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
                      approach: float = 100.0, integrator: Integrator | None = None, modes: str | int = "auto",
                      contact: str = "bilateral", deflections: bool = True,
                      heights: tuple[np.ndarray, np.ndarray] | None = None, acceleration: float = 0.0,
                      shears: bool = False) -> Envelope:
    """Like :func:`simulate` (the same arguments and units: ``speed`` m/s, ``approach`` m, ``acceleration`` m/s²)
    but reduce on the fly to an :class:`Envelope` (no histories kept; N·m, m upward positive, N).

    Memory stays bounded whatever the number of profiles and steps; use it for batches.
    ``deflections`` False leaves ``deflection_min`` zero (faster); ``heights``: the road's heights
    and slopes as (n_samples, n_p) C arrays, if already made; ``shears`` True also keeps the shear
    extremes at every node (``shear_max``/``shear_min``; slower).
    """
    integrator = integrator or wilson()
    c = checked_crossing(model, vehicle, speed, road, approach, integrator, modes, contact, acceleration)
    reducer = MomentEnvelope(deflections=deflections, contact=True,
                             shear_nodes=np.arange(model.n_nodes) if shears else None)
    march(c, reducer, contact, heights=heights)
    envelope = Envelope(reducer.moment_max.copy(), reducer.moment_min.copy(), reducer.deflection_min.copy(),
                        reducer.contact_min.copy(), reducer.shear_max.copy() if shears else None,
                        reducer.shear_min.copy() if shears else None)
    check_finite_result("run", envelope.moment_max, envelope.moment_min, envelope.deflection_min,
                        envelope.contact_min, reducer.shear_max, reducer.shear_min, *reducer.last_totals)
    return envelope


def moment_envelope(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile, approach: float,
                    integrator: Integrator, modes: str | int = "auto",
                    heights: tuple[np.ndarray, np.ndarray] | None = None,
                    scales: np.ndarray | None = None, shear_nodes: np.ndarray | None = None) -> MomentEnvelope:
    """The extremes over the crossing that the factors need, as a :class:`engine.reducers.MomentEnvelope`:
    ``moment_max``/``moment_min``, the largest and smallest total moment (N·m, sagging positive) at every
    node, (n_p, n_nodes) each.

    The factors-only path of studies (bilateral contact): the approach is not stepped — the vehicle's
    state at the bridge entrance is its exact linear map of the road (:func:`engine.approach.entry_state`),
    the same recurrence summed in closed form — so only the deck is marched. Equal to the extremes
    of :func:`simulate`'s moments to round-off. With ``scales`` (n_scaled, n_ref) (the road's last
    profile smooth) also the extremes of the scaled roads, ``scaled_max``/``scaled_min``
    (n_scaled, n_ref, n_nodes); with ``shear_nodes`` the shear extremes (N) at those nodes,
    ``shear_max``/``shear_min`` (n_p, n_shear) and ``scaled_shear_max``/``scaled_shear_min``.
    """
    c = checked_crossing(model, vehicle, speed, road, approach, integrator, modes, "bilateral")
    entry = entry_state(c.tables, speed, road, c.X[:c.first_coupled + 1], heights)
    reducer = MomentEnvelope(scales=scales, shear_nodes=shear_nodes)
    march(c, reducer, "bilateral", entry=entry, heights=heights)
    check_finite_result("run", reducer.moment_max, reducer.moment_min, reducer.scaled_max, reducer.scaled_min,
                        reducer.shear_max, reducer.shear_min, reducer.scaled_shear_max, reducer.scaled_shear_min,
                        *reducer.last_totals)
    return reducer


def lift_off_intervals(result: RunResult, profile: int = 0, lost: np.ndarray | None = None) -> list[list[dict]]:
    """Every interval in which a wheel was off the surface, per axle, for one profile.

    Returns one list per axle of ``{"t_start", "t_end", "x_start", "x_end", "duration", "max_gap"}``:
    times (s) of the first step off the surface and of the first step back on it (the last time
    of the run if it never lands), the axle's x (m from the bridge's left end) at those steps, the
    duration (s) and the largest wheel–surface gap (m, ``max(0, −compression)``). Empty lists for
    bilateral contact, where the tyre never leaves the surface. ``lost`` (n_t, n_axles) bool replaces
    "off the surface" by another condition, e.g. a bilateral tyre's force ≤ 0 (its "gap" is then how
    far the pulling tyre is stretched).
    """
    n_p, n_t, n_axles = result.in_contact.shape
    if isinstance(profile, bool) or not isinstance(profile, (int, np.integer)) or not 0 <= profile < n_p:
        raise InputError(f"profile: must be a whole number 0 .. {n_p - 1} (the run's profiles), got {profile!r}")
    if lost is not None and np.shape(lost) != (n_t, n_axles):
        raise InputError(f"lost: must have the shape (n_t, n_axles) = ({n_t}, {n_axles}) of the run, got "
                         f"{np.shape(lost)}")
    out = []
    for i in range(result.axle_positions.shape[1]):
        off = ~result.in_contact[profile, :, i] if lost is None else np.asarray(lost[:, i], dtype=bool)
        intervals = []
        edges = np.flatnonzero(np.diff(np.concatenate([[0], off.astype(np.int8), [0]])))
        for start, stop in zip(edges[::2], edges[1::2]):
            end = min(stop, len(result.time) - 1)
            gap = float(np.max(np.maximum(0.0, -result.compression[profile, start:stop, i])))
            intervals.append({"t_start": float(result.time[start]), "t_end": float(result.time[end]),
                              "x_start": float(result.axle_positions[start, i]),
                              "x_end": float(result.axle_positions[end, i]),
                              "duration": float(result.time[end] - result.time[start]), "max_gap": gap})
        out.append(intervals)
    return out
