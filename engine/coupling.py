"""The vehicle's side of a coupled step: constant matrices of the vehicle for a given integrator.

The vehicle's equations without its tyres, ``M_v ÿ + C_v' ẏ + K_v' y = E (F − P)`` (``E`` puts the
axle forces on the axle DOFs, ``F`` the tyre forces in N, compression positive), stepped by the
scheme of :mod:`engine.integrators`, give the θ-point displacement

    x_v = Q s_v + R_v (F − P),    Q = S⁻¹ [m0 M + c0 C', m1 M + c1 C', m2 M + c2 C'],   R_v = S⁻¹ E,

with ``S = K_v' + A_M M_v + A_C C_v'`` and ``s_v = (y, ẏ, ÿ)`` stacked. ``V = Eᵀ S⁻¹ E`` (m/N) is the
vehicle's compliance at its axles within a step. On a rigid road (the approach) the vehicle alone is
the linear time-invariant recurrence ``s_{n+1} = T s_n + B q_θ`` of :meth:`VehicleTables.approach_matrices`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .integrators import Integrator
from .vehicle import Vehicle


@dataclass(frozen=True)
class VehicleTables:
    """Per axle (N, N/m, N·s/m): ``P``, ``kt``, ``ct``, ``h = kt + A_C ct``, vehicle ``dof`` (empty for a
    moving force); ``Q`` (n_v, 3 n_v), ``Rv`` (n_v, n_axles), ``V`` (n_axles, n_axles); ``load`` (n_v,)
    ``S⁻¹ f`` (m, rad) of the constant inertial loads ``f`` of an accelerating vehicle (zero at constant
    speed)."""

    P: np.ndarray
    kt: np.ndarray
    ct: np.ndarray
    h: np.ndarray
    dof: np.ndarray
    Q: np.ndarray
    Rv: np.ndarray
    V: np.ndarray
    integrator: Integrator
    load: np.ndarray

    @property
    def n_v(self) -> int:
        return self.Q.shape[0]

    @property
    def dynamic(self) -> bool:
        """False for a moving force (no vehicle DOF; every axle presses with P)."""
        return len(self.dof) > 0

    def approach_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``T`` (3 n_v, 3 n_v) and ``B`` (3 n_v, n_axles) of the vehicle alone on a rigid road (bilateral):
        ``s_{n+1} = T s_n + B q_θ`` with ``q_θ = w0 q_n + w1 q_{n+1}`` the θ-point road forces (N)."""
        I, nv = self.integrator, self.n_v
        E = np.zeros((nv, len(self.P)))
        E[self.dof, np.arange(len(self.P))] = 1.0
        c_state = np.hstack([c * np.eye(nv) for c in I.c_coef])               # (nv, 3nv): c·s
        A = np.eye(len(self.P)) + self.h[:, None] * self.V
        solve = np.linalg.solve(A, np.eye(len(self.P)))
        free = self.Q - self.Rv @ solve @ (self.h[:, None] * (E.T @ self.Q) - self.ct[:, None] * (E.T @ c_state))
        T = np.kron(I.L1, np.eye(nv)) + np.kron(I.L0[:, None], free)
        B = np.kron(I.L0[:, None], self.Rv @ solve)
        return T, B


def vehicle_tables(vehicle: Vehicle, integrator: Integrator, acceleration: float = 0.0) -> VehicleTables:
    """The :class:`VehicleTables` of ``vehicle`` stepped by ``integrator``, accelerating at ``acceleration``
    (m/s², negative: braking)."""
    return system_tables(vehicle, integrator, vehicle.inertial_loads(acceleration) if acceleration != 0.0 else None)


def system_tables(vehicle, integrator: Integrator, loads: np.ndarray | None = None) -> VehicleTables:
    """The :class:`VehicleTables` of a vehicle system stepped by ``integrator``: a :class:`Vehicle` or the
    combined vehicles of an event (:class:`engine.traffic.Convoy`: the same matrices and axle tables,
    block-diagonal), with ``loads`` (n_dof,) its constant external generalised forces (N, N·m; None: none)."""
    I = integrator
    P = vehicle.static_loads.astype(float)
    n_axles = len(P)
    if vehicle.model == "moving-force":
        empty = np.zeros((0, 0))
        zeros = np.zeros(n_axles)
        return VehicleTables(P, zeros, zeros, zeros, np.zeros(0, dtype=np.int64), empty, np.zeros((0, n_axles)),
                             np.zeros((n_axles, n_axles)), I, np.zeros(0))
    Mv, Cv, Kv = vehicle.matrices
    nv = vehicle.n_dof
    dof = vehicle.axle_dof.astype(np.int64)
    kt, ct = vehicle.tyre_stiffness.astype(float), vehicle.tyre_damping.astype(float)
    E = np.zeros((nv, n_axles))
    E[dof, np.arange(n_axles)] = 1.0
    K_free = Kv - E @ np.diag(kt) @ E.T              # without the tyres
    C_free = Cv - E @ np.diag(ct) @ E.T
    S = K_free + I.A_M * Mv + I.A_C * C_free
    Q = np.linalg.solve(S, np.hstack([I.m_coef[j] * Mv + I.c_coef[j] * C_free for j in range(3)]))
    Rv = np.linalg.solve(S, E)
    load = np.linalg.solve(S, loads) if loads is not None else np.zeros(nv)
    return VehicleTables(P, kt, ct, kt + I.A_C * ct, dof, np.ascontiguousarray(Q), np.ascontiguousarray(Rv),
                         np.ascontiguousarray(E.T @ Rv), I, load)
