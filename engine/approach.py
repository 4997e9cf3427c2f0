"""The vehicle's state at the bridge entrance, as one linear map of the road heights.

On the approach the bridge is at rest and the vehicle alone is the linear
time-invariant recurrence ``s_{t+1} = T s_t + B f_θ,t`` (:meth:`engine.coupling.VehicleTables.approach_matrices`:
the kernel's step on a rigid road, bilateral tyres), driven by the θ-point road forces
``f_θ,t = w0·f_t + w1·f_{t+1}`` with
``f = K_t·r + C_t·v·dr/dx`` at the axles. Starting at rest, the state at the first
coupled step ``F`` is

    s_F = Σ_t T^(F-1-t) B f_θ,t,

and, ``r`` and ``dr/dx`` being linear interpolations of the profile's grid values, ``s_F`` is
``W_h·h + W_s·h'`` for fixed weight matrices over the grid. The slopes being differences of
the heights (``np.gradient``), ``W_s·h'`` is itself a map of the heights, and ``s_F = W·h``. The
weights depend on the vehicle, the integrator, the speed and the grid but not on the profile, so
a whole batch of profiles costs one weighted sum of the grid's rows — the same sum as stepping
the recurrence, to round-off.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .coupling import VehicleTables
from .kernel import FAST_MATH
from .road import RoadProfile


RESPONSE_TABLES = 4      # (T, B) pairs whose impulse responses a process keeps: the vehicles of a study
RESPONSE_TABLE_BYTES = 64 << 20   # larger tables (very slow crossings) are not kept
_responses: dict[bytes, np.ndarray] = {}


def impulse_responses(T: np.ndarray, B: np.ndarray, n: int) -> np.ndarray:
    """``(n, d, k)`` array of ``T^j B`` for ``j = 0 .. n-1`` (by repeated doubling), read-only.

    Computed transposed, ``(T^j B)ᵀ = Bᵀ (Tᵀ)^j``, so that the result is a view of an ``(n, k, d)``
    C array: column i of ``T^j B`` is contiguous, the layout :func:`entry_state` reads.

    The doubling always runs in whole blocks ``j = 2^i .. 2^(i+1) - 1`` (up to the first power of
    two ≥ n), so ``T^j B`` is the same arithmetic for every ``n``, and a process keeps the table of
    the last :data:`RESPONSE_TABLES` pairs (T, B) (each up to :data:`RESPONSE_TABLE_BYTES`; the paper
    study's largest, the 5-axle truck at 10 km/h, is 35 MB): the units of a sweep share their vehicle
    and step and differ only in the number of approach steps, and then take a slice of it.
    """
    d, k = B.shape
    key = np.asarray(T.shape + B.shape).tobytes() + np.ascontiguousarray(T).tobytes() + np.ascontiguousarray(B).tobytes()
    table = _responses.get(key)
    if table is None or table.shape[0] < max(n, 1) * k:
        table = _doubled_responses(T, B, n)
        _responses.pop(key, None)
        if table.nbytes <= RESPONSE_TABLE_BYTES:
            while len(_responses) >= RESPONSE_TABLES:
                _responses.pop(next(iter(_responses)))
            _responses[key] = table
    return table[:n * k].reshape(n, k, d).transpose(0, 2, 1)


def _doubled_responses(T: np.ndarray, B: np.ndarray, n: int) -> np.ndarray:
    """``(2^m k, d)`` rows ``(T^j B)ᵀ`` for ``j = 0 .. 2^m - 1``, ``2^m`` the first power of two ≥ n, read-only."""
    d, k = B.shape
    size = 1 << max(0, int(n) - 1).bit_length()
    out = np.empty((size * k, d))
    out[:k] = B.T
    done, power = 1, T.T.copy()
    while done < size:
        np.matmul(out[:done * k], power, out=out[done * k:2 * done * k])
        done *= 2
        power = power @ power
    out.flags.writeable = False
    return out


def entry_state(tables: VehicleTables, speed: float, road: RoadProfile, X: np.ndarray,
                heights: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Vehicle state (displacements, velocities, accelerations stacked) at the first coupled step.

    Parameters
    ----------
    tables : the vehicle's scheme tables (:func:`engine.coupling.vehicle_tables`).
    speed : vehicle speed (m/s).
    road : profiles (m, upward positive); the result has one column per profile.
    X : (F + 1, n_axles) axle positions (m) of steps ``0 .. F``, ``F`` the first coupled step
        (:func:`engine.march.first_coupled_step`); the vehicle starts at rest at step 0.
    heights : the road's heights and slopes as (n_samples, n_p) C arrays, if already made (only the
        heights are read).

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
    gamma = impulse_responses(T, B, first)                              # Γ_j = T^j B, j = 0 .. F-1
    idx, t = road.interpolation(X)
    idx, t = idx.reshape(X.shape), t.reshape(X.shape)
    lo, hi = int(idx.min()), int(idx.max()) + 2
    w_heights = np.zeros((hi - lo, 3 * nv))                            # grid point by grid point: the loop
    w_slopes = np.zeros((hi - lo, 3 * nv))                             # below writes 3·n_v contiguous values
    by_axle = gamma.transpose(0, 2, 1)                                 # (F, k, d) C array: Γ_j's column i contiguous
    _accumulate_weights(by_axle, w0, w1, idx - lo, t, tables.kt, tables.ct * speed, w_heights, w_slopes)
    # the slopes are differences of the heights (RoadProfile.slope_stencil): their weights move onto the
    # heights of grid points lo - 1 .. hi
    weights = np.zeros((hi - lo + 2, 3 * nv))                          # grid points lo - 1 .. hi
    _fold_slopes(w_heights, w_slopes, *road.slope_stencil(lo, hi), weights)
    start, stop = max(lo - 1, 0), min(hi + 1, road.n_samples)           # the grid's points among them
    if heights is None:
        columns, offset = np.ascontiguousarray(road.heights[:, start:stop].T), 0
    else:
        columns, offset = heights[0], start
    out = np.empty((3 * nv, n_p))
    _weighted_rows(weights, start - (lo - 1), stop - start, columns, offset, out)
    return out


@njit(cache=True, fastmath=FAST_MATH)
def _fold_slopes(w_heights, w_slopes, a, b, c, out):
    """``out[k + 1, r]`` (grid point lo + k; ``out`` (n_points + 2, n_rows), zeroed) ← the weight of the height
    there: its own, ``w_heights[k, r]``, plus those of the slopes it enters (``slope_k = a_k h_{k-1} +
    b_k h_k + c_k h_{k+1}``, :meth:`engine.road.RoadProfile.slope_stencil`)."""
    for k in range(w_heights.shape[0]):
        ak, bk, ck = a[k], b[k], c[k]
        for r in range(w_heights.shape[1]):
            ws = w_slopes[k, r]
            out[k, r] += ak * ws
            out[k + 1, r] += w_heights[k, r] + bk * ws
            out[k + 2, r] += ck * ws


@njit(cache=True, fastmath=FAST_MATH)
def _weighted_rows(weights, first, n_points, heights, offset, out):
    """``out[r, p] = Σ_j weights[first + j, r] · heights[offset + j, p]`` for ``j = 0 .. n_points - 1``
    (``out`` (n_rows, n_p)), summed over j in order — the same sum for a profile in any batch (a BLAS product's
    order may depend on the batch's size) — three rows and four grid points per pass over the profiles
    (measured: as fast as one BLAS product here)."""
    n_rows, n_p = out.shape                  # weights: (grid point, row)
    for r in range(n_rows):
        for p in range(n_p):
            out[r, p] = 0.0
    weights = weights[first:]
    j = 0
    while j + 4 <= n_points:
        h0, h1, h2, h3 = heights[offset + j], heights[offset + j + 1], heights[offset + j + 2], heights[offset + j + 3]
        r = 0
        while r + 3 <= n_rows:
            a0, a1, a2, a3 = weights[j, r], weights[j + 1, r], weights[j + 2, r], weights[j + 3, r]
            b0, b1, b2, b3 = weights[j, r + 1], weights[j + 1, r + 1], weights[j + 2, r + 1], weights[j + 3, r + 1]
            c0, c1, c2, c3 = weights[j, r + 2], weights[j + 1, r + 2], weights[j + 2, r + 2], weights[j + 3, r + 2]
            ra, rb, rc = out[r], out[r + 1], out[r + 2]
            for p in range(n_p):
                x0, x1, x2, x3 = h0[p], h1[p], h2[p], h3[p]
                ra[p] = ra[p] + a0 * x0 + a1 * x1 + a2 * x2 + a3 * x3
                rb[p] = rb[p] + b0 * x0 + b1 * x1 + b2 * x2 + b3 * x3
                rc[p] = rc[p] + c0 * x0 + c1 * x1 + c2 * x2 + c3 * x3
            r += 3
        for r in range(r, n_rows):
            a0, a1, a2, a3 = weights[j, r], weights[j + 1, r], weights[j + 2, r], weights[j + 3, r]
            ra = out[r]
            for p in range(n_p):
                ra[p] = ra[p] + a0 * h0[p] + a1 * h1[p] + a2 * h2[p] + a3 * h3[p]
        j += 4
    for j in range(j, n_points):
        h = heights[offset + j]
        for r in range(n_rows):
            a, ra = weights[j, r], out[r]
            for p in range(n_p):
                ra[p] = ra[p] + a * h[p]


@njit(cache=True)
def _accumulate_weights(gamma, w0, w1, idx, t, kt, ct_v, w_heights, w_slopes):
    """Weights of the road's grid heights and slopes in the entry state.

    Step s's road force on axle i, ``K_t r + C_t v r'`` with ``r`` interpolated between grid points
    ``idx[s, i]`` and ``idx[s, i] + 1`` (weight ``t[s, i]``), enters the state at the first coupled
    step ``F`` with ``w0 Γ_{F-1-s}`` (the θ-point load of step s) plus ``w1 Γ_{F-s}`` (of step s-1);
    ``gamma[j, i, r]`` is row r of ``Γ_j`` in column i; ``w_heights``/``w_slopes`` are (grid point, state row).
    """
    first = gamma.shape[0]
    rows = gamma.shape[2]
    for s in range(first + 1):
        for i in range(idx.shape[1]):
            j, right = idx[s, i], t[s, i]
            left = 1.0 - right
            for r in range(rows):
                c = 0.0
                if s < first:
                    c += w0 * gamma[first - 1 - s, i, r]
                if s > 0:
                    c += w1 * gamma[first - s, i, r]
                if c != 0.0:
                    ch, cs = c * kt[i], c * ct_v[i]
                    w_heights[j, r] += ch * left
                    w_heights[j + 1, r] += ch * right
                    w_slopes[j, r] += cs * left
                    w_slopes[j + 1, r] += cs * right
