"""The vehicle's state at the bridge entrance, as one linear map of the road heights.

On the approach the bridge is at rest and the vehicle alone is the linear
time-invariant recurrence ``s_{t+1} = T s_t + B f_θ,t`` (:meth:`engine.coupling.VehicleTables.approach_matrices`:
the kernel's step on a rigid road, bilateral tyres), driven by the θ-point road forces
``f_θ,t = w0·f_t + w1·f_{t+1}`` with
``f = K_t·r + C_t·v·dr/dx`` at the axles. Starting at rest, the state at the first
coupled step ``F`` is

    s_F = Σ_t T^(F-1-t) B f_θ,t,

and, ``r`` and ``dr/dx`` being linear interpolations of the profile's grid values, ``s_F`` is
``W_h·h + W_s·h'`` for fixed weight matrices over the grid. The weights depend on the
vehicle, the integrator, the speed and the grid but not on the profile, so a whole batch
of profiles costs two matrix products — the same sum as stepping the recurrence, to round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse

from .coupling import VehicleTables
from .road import RoadProfile


def impulse_responses(T: np.ndarray, B: np.ndarray, n: int) -> np.ndarray:
    """``(n, d, k)`` array of ``T^j B`` for ``j = 0 .. n-1`` (by repeated doubling)."""
    d, k = B.shape
    out = np.empty((d, max(n, 1) * k))
    out[:, :k] = B
    done, power = 1, T.copy()
    while done < n:
        step = min(done, n - done)
        np.matmul(power, out[:, :step * k], out=out[:, done * k:(done + step) * k])
        done += step
        power = power @ power
    return out[:, :n * k].reshape(d, n, k).transpose(1, 0, 2)


def entry_state(tables: VehicleTables, speed: float, road: RoadProfile, X: np.ndarray) -> np.ndarray:
    """Vehicle state (displacements, velocities, accelerations stacked) at the first coupled step.

    Parameters
    ----------
    tables : the vehicle's scheme tables (:func:`engine.coupling.vehicle_tables`).
    speed : vehicle speed (m/s).
    road : profiles (m, upward positive); the result has one column per profile.
    X : (F + 1, n_axles) axle positions (m) of steps ``0 .. F``, ``F`` the first coupled step
        (:func:`engine.march.first_coupled_step`); the vehicle starts at rest at step 0.

    Returns
    -------
    (3·n_v, n_p) array: ``y`` (m, rad), ``ẏ`` (m/s, rad/s), ``ÿ`` (m/s², rad/s²), upward positive.
    """
    nv, n_p = tables.n_v, road.n_profiles
    first = len(X) - 1
    if not tables.dynamic or first <= 0:
        return np.zeros((3 * nv, n_p))
    T, B = tables.approach_matrices()
    w0, w1 = tables.integrator.load_weights
    k = len(tables.P)
    gamma = impulse_responses(T, B, first)[::-1]                      # Γ_{F-1-t}, t = 0 .. F-1
    coef = np.zeros((first + 1, 3 * nv, k))                             # weight of f_s, s = 0 .. F
    coef[:-1] += w0 * gamma
    coef[1:] += w1 * gamma
    idx, t = road.interpolation(X)                                      # (F+1)·k entries, axle fastest
    lo, hi = int(idx.min()), int(idx.max()) + 2
    columns = np.concatenate([idx, idx + 1]) - lo
    rows = np.tile(np.arange(len(idx)), 2)
    C = coef.transpose(1, 0, 2).reshape(3 * nv, -1)                     # (3nv, (F+1)·k)
    state = np.zeros((3 * nv, n_p))
    for values, scale in ((road.heights, tables.kt), (road.slopes, tables.ct * speed)):
        s = np.tile(scale, first + 1)
        interp = sparse.csr_matrix((np.concatenate([s * (1.0 - t), s * t]), (rows, columns)),
                                   shape=(len(idx), hi - lo))
        weights = np.asarray((interp.T @ C.T).T)                          # (3nv, grid points)
        state += weights @ values[:, lo:hi].T
    return state
