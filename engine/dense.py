"""The reference solver: the full coupled physical matrices assembled and solved densely at every step.

Slow (for tests and ``vbi verify``); the same equations, scheme and contact rule as
:func:`engine.simulation.simulate` with every mode kept, written without modal coordinates, so
that the two paths check each other. SI units; signs as in :mod:`engine.bridge` and
:mod:`engine.vehicle`.
"""

from __future__ import annotations

import numpy as np

from .bridge import BridgeModel
from .errors import check_finite_result
from .integrators import Integrator, wilson
from .road import RoadProfile
from .simulation import RunResult, StaticHistories, checked_crossing
from .vehicle import Vehicle

MAX_CONTACT_TRIES = 12     # re-solves of one step while its contact set changes


class _CoupledSystem:
    """The vehicle and the bridge as one system of ``n = n_v + n_b`` DOFs (vehicle first) along a crossing:
    its matrices, loads and tyre forces at every step, for a given contact set ``on`` (n_axles,) of bools."""

    def __init__(self, model: BridgeModel, vehicle: Vehicle, c, road: RoadProfile, inertial: np.ndarray) -> None:
        self.model, self.vehicle = model, vehicle
        self.r = c.road_at(road.heights)                                     # (n_p, n_t, n_axles) m
        self.rdot = c.velocities[None] * c.road_at(road.slopes)               # m/s, each axle's signed velocity
        self.inertial = inertial                                              # constant loads on the vehicle
        self.nv, nb = vehicle.n_dof, model.n_free
        self.n = self.nv + nb
        Mv, self.Cv, self.Kv = vehicle.matrices
        self.M = np.zeros((self.n, self.n))
        self.M[:self.nv, :self.nv] = Mv
        self.M[self.nv:, self.nv:] = model.M
        self.dof = vehicle.axle_dof
        self.kt, self.ct, self.P = vehicle.tyre_stiffness, vehicle.tyre_damping, vehicle.static_loads
        self.Nb = np.stack([model.load_matrix(c.X[t]) for t in range(c.n_t)])   # (n_t, nb, n_axles)

    def matrices(self, t: int, on: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Damping and stiffness (N·s/m, N/m) at step t: each tyre in contact couples its axle to the deck."""
        nv, n = self.nv, self.n
        K, C = np.zeros((n, n)), np.zeros((n, n))
        K[:nv, :nv], C[:nv, :nv] = self.Kv, self.Cv
        K[nv:, nv:], C[nv:, nv:] = self.model.K, self.model.C
        for i, d in enumerate(self.dof):
            if d < 0:
                continue
            N = self.Nb[t][:, i]
            for mat, coef in ((K, self.kt[i]), (C, self.ct[i])):
                if on[i]:
                    mat[nv:, nv:] += coef * np.outer(N, N)
                    mat[d, nv:] -= coef * N
                    mat[nv:, d] -= coef * N
                else:                                          # no tyre: the axle hangs on its suspension
                    mat[d, d] -= coef
        return C, K

    def force(self, t: int, p: int, on: np.ndarray) -> np.ndarray:
        """Loads (N) at step t for profile p: the road through the tyres in contact, the static loads on the
        deck (or on the axle of a wheel in the air), the vehicle's constant inertial loads."""
        nv, r, rdot, kt, ct, P = self.nv, self.r, self.rdot, self.kt, self.ct, self.P
        f = np.zeros(self.n)
        f[:nv] += self.inertial
        for i, d in enumerate(self.dof):
            N = self.Nb[t][:, i]
            if d >= 0:
                f[d] += kt[i] * r[p, t, i] + ct[i] * rdot[p, t, i] if on[i] else -P[i]
                if on[i]:
                    f[nv:] += N * (-P[i] - kt[i] * r[p, t, i] - ct[i] * rdot[p, t, i])
            else:
                f[nv:] -= N * P[i]
        return f

    def tyre(self, t: int, p: int, state) -> tuple[np.ndarray, np.ndarray]:
        """End-of-step tyre forces (N) and compressions (m) for the state ``(u, v, a)`` at step t."""
        nv, r, rdot, kt, ct, P = self.nv, self.r, self.rdot, self.kt, self.ct, self.P
        u, v = state[0], state[1]
        w, wd = self.Nb[t].T @ u[nv:], self.Nb[t].T @ v[nv:]
        forces, squeeze = P.astype(float).copy(), np.zeros(len(P))
        for i, d in enumerate(self.dof):
            if d >= 0:
                forces[i] += kt[i] * (w[i] + r[p, t, i] - u[d]) + ct[i] * (wd[i] + rdot[p, t, i] - v[d])
                squeeze[i] = P[i] / kt[i] + r[p, t, i] + w[i] - u[d]
        return forces, squeeze


def simulate_dense(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
                   approach: float = 100.0, integrator: Integrator | None = None,
                   contact: str = "bilateral", acceleration: float = 0.0) -> RunResult:
    """Reference solution of :func:`engine.simulation.simulate` (all modes) in physical coordinates: the same
    arguments (``speed`` m/s, ``approach`` m, ``acceleration`` m/s², negative for braking) and the same
    :class:`engine.simulation.RunResult` (SI units, upward positive, sagging positive).

    For unilateral contact a tyre is out of contact for a step when the step, solved with it in
    contact, ends with its force or its compression negative, and back in when both are ≥ 0; the
    contact set of the step is iterated until it no longer changes (a set that cycles: every tyre
    out of contact in any try is taken out, the step solved once more and counted as unsettled).
    """
    integrator = integrator or wilson()
    c = checked_crossing(model, vehicle, speed, road, approach, integrator, "all", contact, acceleration)
    return dense_march(model, vehicle, c, road, integrator, contact, vehicle.inertial_loads(acceleration))


def dense_march(model: BridgeModel, vehicle, c, road: RoadProfile, integrator: Integrator, contact: str,
                inertial: np.ndarray) -> RunResult:
    """The dense reference solution along a given crossing ``c`` (:class:`engine.march.Crossing`, also an
    event's, :mod:`engine.traffic`): ``vehicle`` has the :class:`~engine.vehicle.Vehicle` matrices and axle
    tables (or is an event's combined system) and ``inertial`` (n_dof,) its constant loads (N, N·m)."""
    system = _CoupledSystem(model, vehicle, c, road, inertial)
    n_p, n_t, n_axles, n, nv, dof = road.n_profiles, c.n_t, c.X.shape[1], system.n, system.nv, system.dof
    U, V = np.zeros((n_p, n_t, n)), np.zeros((n_p, n_t, n))
    F, S = np.zeros((n_p, n_t, n_axles)), np.zeros((n_p, n_t, n_axles))
    ON = np.ones((n_p, n_t, n_axles), dtype=bool)
    unsettled = np.zeros(n_p, dtype=int)
    unilateral = contact == "unilateral"

    def solve(t, p, on, state):
        C, K = system.matrices(t, on)
        new = integrator.step(system.M, C, K, system.force(t - 1, p, on), system.force(t, p, on), state)
        return (new, *system.tyre(t, p, new))

    for p in range(n_p):
        state = (np.zeros(n), np.zeros(n), np.zeros(n))
        forces, squeeze = system.tyre(0, p, state)
        on = (forces >= 0.0) & (squeeze >= 0.0) | (dof < 0) if unilateral else np.ones(n_axles, dtype=bool)
        F[p, 0], S[p, 0], ON[p, 0] = np.where(on, forces, 0.0), squeeze, on
        for t in range(1, n_t):
            new, forces, squeeze = solve(t, p, on, state)
            ever_off = ~on
            for _ in range(MAX_CONTACT_TRIES if unilateral else 0):
                now = (forces >= 0.0) & (squeeze >= 0.0) | (dof < 0)
                ever_off |= ~now
                if np.array_equal(now, on):
                    break
                on = now
                new, forces, squeeze = solve(t, p, on, state)
            else:
                if unilateral:
                    unsettled[p] += 1
                    on = on & ~ever_off
                    new, forces, squeeze = solve(t, p, on, state)
            state = new
            U[p, t], V[p, t] = state[0], state[1]
            F[p, t] = np.where(on, forces, 0.0)
            ON[p, t], S[p, t] = on, squeeze
    qb, X = U[:, :, nv:], c.X
    result = RunResult(
        speed=float(c.speed), dt=float(integrator.dt), time=c.time, front_position=c.front, axle_positions=X,
        x_nodes=model.x_nodes, deflection=qb @ model.deflection_matrix.T, moments=qb @ model.moment_matrix.T,
        static_histories=StaticHistories(model, vehicle, X), shears=qb @ model.shear_matrix.T, contact_forces=F,
        static_loads=vehicle.static_loads,
        vehicle_displacements=U[:, :, :nv], vehicle_velocities=V[:, :, :nv], road_heights=system.r, in_contact=ON,
        compression=S, contact_model=contact, n_modes=model.n_free, unsettled_steps=unsettled,
    )
    check_finite_result("run", result.deflection, result.moments, result.contact_forces)
    return result
