"""Coupled vehicle–bridge time integration (SPEC §4).

The coupled system ``M_g ü + C_g u̇ + K_g u = f`` with ``u = [y_v; q_b]`` is
advanced by an :class:`~engine.integrators.Integrator` (Wilson-θ by default);
matrices and loads are taken at the vehicle position of the step's end. Each
tyre couples its axle DOF to the deck displacement under it through the Hermite
shape functions ``N_b``; off the deck a tyre acts on the rigid road.

Coupling and loads (vertical upward positive, loads downward):

* axle DOF:    ``K_t·r + C_t·ṙ``          (``r`` road height, ``ṙ = v·dr/dx``)
* bridge DOFs: ``N_bᵀ·(−P − K_t·r − C_t·ṙ)``
* tyre terms: ``K_t·(y_u − N_b·q_b)`` and ``C_t·(ẏ_u − N_b·q̇_b)`` (the deck
  velocity under a tyre is ``N_b·q̇_b``; the convective term ``v·N_b'·q_b`` is
  not included, as in the paper's Eqs. 5–7).

Two solvers integrate exactly the same equations:

* :func:`simulate_dense` — assembles the full physical matrices every step and
  calls a dense solver (reference, slow, one profile at a time).
* :func:`simulate` — the fast path: the bridge in its mass-normalised modal
  coordinates (*all* modes, so nothing is truncated), where its Rayleigh-damped
  matrices are diagonal, and the tyre coupling as a small Schur complement of
  size ``n_vehicle_dofs + n_axles`` whose inverses are precomputed for every
  step at once; on the approach the bridge is at rest and only the vehicle is
  stepped. All road profiles of a batch share every matrix.

They agree to round-off (see ``tests/test_solver_paths.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bridge import BridgeModel
from .errors import check_finite_result, check_non_negative, check_positive
from .integrators import Integrator, wilson
from .marching import march
from .road import RoadProfile
from .vehicle import Vehicle


@dataclass
class RunResult:
    """Time histories of one crossing, for ``n_profiles`` road profiles at once.

    Arrays have the profile axis first. Units SI; displacements upward positive,
    moments sagging positive, contact forces positive in compression.

    Attributes
    ----------
    time : (n_t,) s, from 0 (front axle at ``-approach``).
    front_position : (n_t,) m, x of the front axle (x = 0 at the bridge's left end).
    axle_positions : (n_t, n_axles) m.
    x_nodes : (n_nodes,) m.
    deflection : (n_p, n_t, n_nodes) nodal vertical displacement (m).
    moments : (n_p, n_t, n_nodes) nodal bending moment, total (N·m).
    static_moments : (n_t, n_nodes) nodal bending moment of the static axle loads at
        the same positions (N·m).
    contact_forces : (n_p, n_t, n_axles) total tyre force ``P_i`` + dynamic (N).
    vehicle_displacements : (n_p, n_t, n_vehicle_dofs) vehicle DOFs (m, rad).
    vehicle_velocities : (n_p, n_t, n_vehicle_dofs) (m/s, rad/s).
    road_heights : (n_p, n_t, n_axles) road height under each axle (m).
    """

    speed: float
    dt: float
    time: np.ndarray
    front_position: np.ndarray
    axle_positions: np.ndarray
    x_nodes: np.ndarray
    deflection: np.ndarray
    moments: np.ndarray
    static_moments: np.ndarray
    contact_forces: np.ndarray
    static_loads: np.ndarray
    vehicle_displacements: np.ndarray
    vehicle_velocities: np.ndarray
    road_heights: np.ndarray

    @property
    def n_profiles(self) -> int:
        return self.moments.shape[0]

    @property
    def n_steps(self) -> int:
        return len(self.time) - 1


def crossing_grid(bridge_length: float, vehicle: Vehicle, speed: float, approach: float,
                  dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and front-axle position (m) of every step of a crossing.

    The front axle starts at ``-approach`` and the run ends at the first step at
    which the last axle has left the bridge (``x_last >= bridge_length``).
    """
    check_positive("speed", speed)
    check_non_negative("approach", approach)
    check_positive("dt", dt)
    distance = approach + bridge_length + vehicle.length
    n_steps = max(1, math.ceil(distance / (speed * dt) - 1e-9))
    time = np.arange(n_steps + 1) * dt
    return time, -approach + speed * time


def path_extent(bridge_length: float, vehicle: Vehicle, speed: float, approach: float,
                dt: float) -> tuple[float, float]:
    """Interval of x (m) that the road profile must cover for this crossing.

    From the last axle's start, ``-approach - vehicle.length``, to
    ``bridge_length + vehicle.length + max(1 m, 2·speed·dt)``, which is past the front
    axle's last position. For ordinary speeds (``speed·dt <= 0.5`` m) the interval does not
    depend on the speed, so one set of random profiles serves a whole speed sweep
    unchanged.
    """
    check_positive("speed", speed)
    check_positive("dt", dt)
    check_non_negative("approach", approach)
    return (float(-approach - vehicle.length),
            float(bridge_length + vehicle.length + max(1.0, 2.0 * speed * dt)))


# ---------------------------------------------------------------------------
# shared pieces
# ---------------------------------------------------------------------------
@dataclass
class _Inputs:
    time: np.ndarray
    front: np.ndarray
    X: np.ndarray        # (n_t, n_axles)
    r: np.ndarray        # (n_p, n_t, n_axles)
    rdot: np.ndarray     # (n_p, n_t, n_axles)
    g: np.ndarray        # (n_t, n_axles, n_p) bridge load per axle: -P - Kt r - Ct rdot
    f_axle: np.ndarray   # (n_t, n_axles, n_p) vehicle load per axle: Kt r + Ct rdot


def _inputs(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile, approach: float,
            dt: float) -> _Inputs:
    time, front = crossing_grid(model.length, vehicle, speed, approach, dt)
    X = front[:, None] - vehicle.axle_offsets[None, :]
    r, slope = road.sample(X)
    rdot = speed * slope
    kt, ct = vehicle.tyre_stiffness, vehicle.tyre_damping
    f_axle = kt * r + ct * rdot                       # (n_p, n_t, n_axles)
    g = -vehicle.static_loads - f_axle
    return _Inputs(time, front, X, r, rdot, np.ascontiguousarray(g.transpose(1, 2, 0)),
                   np.ascontiguousarray(f_axle.transpose(1, 2, 0)))


def static_moment_history(model: BridgeModel, vehicle: Vehicle, X: np.ndarray) -> np.ndarray:
    """Nodal moments (N·m) of the static axle loads at axle positions ``X`` (n_t, n_axles) → (n_t, n_nodes)."""
    n_t, n_axles = X.shape
    out = np.zeros((n_t, model.n_nodes))
    rows = np.nonzero(np.any((X >= 0.0) & (X <= model.length), axis=1))[0]   # loaded steps only
    index, values = model.load_vectors(X[rows])                  # (n_rows, n_axles, 4)
    weights = values * vehicle.static_loads[None, :, None]
    flat = (np.arange(len(rows))[:, None, None] * model.n_free + index).reshape(-1)
    loads = np.bincount(flat, weights.reshape(-1), minlength=len(rows) * model.n_free).reshape(len(rows), -1)
    out[rows] = -(loads @ model.moment_flexibility.T)
    return out


def contact_forces(vehicle: Vehicle, r, rdot, w_axle, wdot_axle, y_v, v_v) -> np.ndarray:
    """Total tyre forces (N, compression positive), shape of ``r`` (..., n_axles).

    ``P_i + K_t·(w + r − y_u) + C_t·(ẇ + ṙ − ẏ_u)`` with ``w``/``ẇ`` the deck displacement and
    velocity under the axle (zero off the deck) and ``y_u`` the axle DOF; a moving force is ``P_i``.
    """
    P = vehicle.static_loads
    contact = np.broadcast_to(P, r.shape).copy()
    dof = vehicle.axle_dof
    dyn = dof >= 0
    if np.any(dyn):
        kt, ct = vehicle.tyre_stiffness[dyn], vehicle.tyre_damping[dyn]
        contact[..., dyn] += kt * (w_axle[..., dyn] + r[..., dyn] - y_v[..., dof[dyn]]) \
            + ct * (wdot_axle[..., dyn] + rdot[..., dyn] - v_v[..., dof[dyn]])
    return contact


def _result(model, vehicle, speed, dt, inp, deflection, moments, contact, yv, vv) -> RunResult:
    result = RunResult(
        speed=float(speed), dt=float(dt), time=inp.time, front_position=inp.front, axle_positions=inp.X,
        x_nodes=model.x_nodes, deflection=deflection, moments=moments,
        static_moments=static_moment_history(model, vehicle, inp.X),
        contact_forces=contact, static_loads=vehicle.static_loads, vehicle_displacements=yv,
        vehicle_velocities=vv, road_heights=inp.r,
    )
    check_finite_result("run", deflection, moments, contact, yv)
    return result


# ---------------------------------------------------------------------------
# reference solver
# ---------------------------------------------------------------------------
def simulate_dense(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
                   approach: float = 100.0, integrator: Integrator | None = None) -> RunResult:
    """Reference solution: assemble the full coupled physical matrices at every step and solve densely.

    Slow (for tests); same equations and scheme as :func:`simulate`.
    Parameters and result as in :func:`simulate`.
    """
    integrator = integrator or wilson()
    inp = _inputs(model, vehicle, speed, road, approach, integrator.dt)
    n_t, n_axles = inp.X.shape
    n_p = road.n_profiles
    Mv, Cv, Kv = vehicle.matrices
    nv, nb = vehicle.n_dof, model.n_free
    n = nv + nb
    M = np.zeros((n, n))
    M[:nv, :nv] = Mv
    M[nv:, nv:] = model.M
    dof = vehicle.axle_dof
    kt, ct = vehicle.tyre_stiffness, vehicle.tyre_damping
    Nb = np.stack([model.load_matrix(inp.X[t]) for t in range(n_t)])     # (n_t, nb, n_axles)

    def matrices(t):
        K = np.zeros((n, n))
        C = np.zeros((n, n))
        K[:nv, :nv] = Kv
        C[:nv, :nv] = Cv
        K[nv:, nv:] = model.K
        C[nv:, nv:] = model.C
        for i in range(n_axles):
            if dof[i] < 0:
                continue
            N = Nb[t][:, i]
            for mat, coef in ((K, kt[i]), (C, ct[i])):
                mat[nv:, nv:] += coef * np.outer(N, N)
                mat[dof[i], nv:] -= coef * N
                mat[nv:, dof[i]] -= coef * N
        return C, K

    def force(t, p):
        f = np.zeros(n)
        for i in range(n_axles):
            if dof[i] >= 0:
                f[dof[i]] += inp.f_axle[t, i, p]
            f[nv:] += Nb[t][:, i] * inp.g[t, i, p]
        return f

    U = np.zeros((n_p, n_t, n))
    V = np.zeros((n_p, n_t, n))
    for p in range(n_p):
        state = (np.zeros(n), np.zeros(n), np.zeros(n))
        f_prev = force(0, p)
        for t in range(1, n_t):
            C, K = matrices(t)
            f_next = force(t, p)
            state = integrator.step(M, C, K, f_prev, f_next, state)
            f_prev = f_next
            U[p, t], V[p, t] = state[0], state[1]
    qb, vb = U[:, :, nv:], V[:, :, nv:]
    deflection = qb @ model.deflection_matrix.T
    moments = qb @ model.moment_matrix.T
    w_axle = np.einsum("ptb,tba->pta", qb, Nb)
    wdot_axle = np.einsum("ptb,tba->pta", vb, Nb)
    yv, vv = U[:, :, :nv], V[:, :, :nv]
    contact = contact_forces(vehicle, inp.r, inp.rdot, w_axle, wdot_axle, yv, vv)
    return _result(model, vehicle, speed, integrator.dt, inp, deflection, moments, contact, yv, vv)


# ---------------------------------------------------------------------------
# fast solver
# ---------------------------------------------------------------------------
def simulate(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
             approach: float = 100.0, integrator: Integrator | None = None) -> RunResult:
    """Simulate one crossing for every profile of ``road`` at once, keeping full time histories.

    Parameters
    ----------
    model : the bridge FE model (:func:`engine.bridge.build_bridge_model`).
    vehicle : the vehicle.
    speed : vehicle speed (m/s), > 0.
    road : road profiles (m, upward positive) covering :func:`path_extent`.
    approach : length of road (m) before the bridge; the front axle starts at ``-approach``.
    integrator : time-stepping scheme, Wilson-θ with Δt = 0.002 s by default.

    Returns
    -------
    RunResult
        Raises ``FloatingPointError`` if the solution is not finite.
    """
    integrator = integrator or wilson()
    inp = _inputs(model, vehicle, speed, road, approach, integrator.dt)
    n_t, n_axles = inp.X.shape
    n_p, nv = road.n_profiles, vehicle.n_dof
    to_w = model.deflection_matrix @ model.modes
    to_m = model.moment_matrix @ model.modes
    deflection = np.zeros((n_p, n_t, model.n_nodes))
    moments = np.zeros((n_p, n_t, model.n_nodes))
    w_axle = np.zeros((n_p, n_t, n_axles))
    wdot_axle = np.zeros((n_p, n_t, n_axles))
    yv = np.zeros((n_p, n_t, nv))
    vv = np.zeros((n_p, n_t, nv))
    for blk in march(model, vehicle, inp.X, inp.g, inp.f_axle, integrator):
        span = slice(blk.start, blk.start + blk.n)
        yv[:, span] = blk.y_v.transpose(2, 0, 1)
        vv[:, span] = blk.v_v.transpose(2, 0, 1)
        if blk.eta is not None:   # one product per block: rows (step, profile), columns modes
            eta = blk.eta.transpose(0, 2, 1).reshape(-1, model.n_free)
            deflection[:, span] = (eta @ to_w.T).reshape(blk.n, n_p, -1).transpose(1, 0, 2)
            moments[:, span] = (eta @ to_m.T).reshape(blk.n, n_p, -1).transpose(1, 0, 2)
            w_axle[:, span] = np.einsum("tam,tmp->pta", blk.psi, blk.eta)
            wdot_axle[:, span] = np.einsum("tam,tmp->pta", blk.psi, blk.eta_dot)
    contact = contact_forces(vehicle, inp.r, inp.rdot, w_axle, wdot_axle, yv, vv)
    return _result(model, vehicle, speed, integrator.dt, inp, deflection, moments, contact, yv, vv)


@dataclass
class Envelope:
    """Extremes over the whole crossing, per profile (what the amplification factors need).

    Attributes
    ----------
    moment_max, moment_min : (n_p, n_nodes) largest / smallest total moment at each node (N·m).
    deflection_min : (n_p, n_nodes) smallest (most downward) nodal displacement (m, upward positive).
    contact_min : (n_p, n_axles) smallest total tyre force (N).
    """

    moment_max: np.ndarray
    moment_min: np.ndarray
    deflection_min: np.ndarray
    contact_min: np.ndarray

    @classmethod
    def from_run(cls, run: RunResult) -> "Envelope":
        """Envelope of a :class:`RunResult` (same numbers as :func:`simulate_envelope`)."""
        return cls(run.moments.max(axis=1), run.moments.min(axis=1), run.deflection.min(axis=1),
                   run.contact_forces.min(axis=1))


def simulate_envelope(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
                      approach: float = 100.0, integrator: Integrator | None = None) -> Envelope:
    """Like :func:`simulate` but reduce on the fly to an :class:`Envelope` (no histories kept).

    Memory stays bounded whatever the number of profiles and steps; use it for
    batches and studies.
    """
    integrator = integrator or wilson()
    inp = _inputs(model, vehicle, speed, road, approach, integrator.dt)
    n_p, n_axles = road.n_profiles, inp.X.shape[1]
    to_w = model.deflection_matrix @ model.modes
    to_m = model.moment_matrix @ model.modes
    m_max = np.zeros((model.n_nodes, n_p))
    m_min = np.zeros((model.n_nodes, n_p))
    w_min = np.zeros((model.n_nodes, n_p))
    c_min = np.full((n_axles, n_p), np.inf)
    for blk in march(model, vehicle, inp.X, inp.g, inp.f_axle, integrator):
        span = slice(blk.start, blk.start + blk.n)
        if blk.eta is not None:
            mom = to_m @ blk.eta                                    # (n, n_nodes, n_p)
            np.maximum(m_max, mom.max(axis=0), out=m_max)
            np.minimum(m_min, mom.min(axis=0), out=m_min)
            np.minimum(w_min, (to_w @ blk.eta).min(axis=0), out=w_min)
            w_axle = blk.psi @ blk.eta                              # (n, n_axles, n_p)
            wdot_axle = blk.psi @ blk.eta_dot
        else:
            w_axle = wdot_axle = np.zeros((blk.n, n_axles, n_p))
        r = inp.r[:, span].transpose(1, 2, 0)
        rdot = inp.rdot[:, span].transpose(1, 2, 0)
        yv = blk.y_v.transpose(0, 2, 1)
        vv = blk.v_v.transpose(0, 2, 1)
        contact = contact_forces(vehicle, r.transpose(0, 2, 1), rdot.transpose(0, 2, 1),
                                 w_axle.transpose(0, 2, 1), wdot_axle.transpose(0, 2, 1), yv, vv)
        np.minimum(c_min, contact.min(axis=0).T, out=c_min)
    envelope = Envelope(m_max.T.copy(), m_min.T.copy(), w_min.T.copy(), c_min.T.copy())
    check_finite_result("run", envelope.moment_max, envelope.moment_min, envelope.deflection_min,
                        envelope.contact_min)
    return envelope
