"""The bridge's generalised eigenproblem ``K φ = ω² M φ``, dense or sparse.

* **dense** (small models, every preset and every explorer layout): all ``n_free`` modes by
  LAPACK's divide and conquer (``dsygvd``, the routine of ``scipy.linalg.eigh``'s driver ``gvd``, called
  through ``scipy.linalg.cython_lapack`` with the interpreter lock released, so that a crossing can
  generate its road while its bridge's modes are solved: :func:`engine.bridge.start_bridge_model`);
* **sparse** (long bridges, more than :data:`DENSE_DOF_LIMIT` free DOFs): only the lowest modes,
  by shift-invert Lanczos about ω² = 0 (ARPACK through ``scipy.sparse.linalg.eigsh``, one sparse LU of
  ``K``), with a fixed starting vector so that a model always gets the same modes; the number of modes
  below a frequency comes from a Sturm count (Sylvester's law of inertia: the negative pivots of
  ``K − λ M`` factorised without pivoting), without computing them.

Both return the circular frequencies ``ω`` (rad/s) ascending and the mass-normalised mode shapes
(``Φᵀ M Φ = I``; the sign of each mode is arbitrary).

A dense solution is then refined (:func:`refine_modes`): LAPACK's eigenvalues are accurate to about
ε·λ_max in absolute terms, so the lowest ones — those that carry a crossing's response — only to
ε·λ_max/λ_min relative (a beam's stiffest modes are 10⁷ times stiffer than its first: measured
8.7e-10 for ``simply-supported-15``'s ω₁²), and with them the modes' static response ``Φ Ω⁻² Φᵀ``
missed ``K⁻¹`` by up to 9e-10. One refinement step brings both to the accuracy of ``K⁻¹`` itself
(a few 1e-12).
"""

from __future__ import annotations

import ctypes
import functools

import numpy as np
import scipy.linalg
import scipy.linalg.cython_lapack
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.linalg

DENSE_DOF_LIMIT = 1500      # free DOFs up to which every mode is computed densely (all presets, explorer layouts)
INITIAL_SPARSE_MODES = 12   # modes a sparse model solves when it is built (reports list 10)
REFINE_TOLERANCE = 1e-13    # relative eigenvalue error (estimated) above which refine_modes refines a mode
DENSE_FRACTION = 0.25       # a sparse model asked for more than this share of its modes solves them all densely


def dense_modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every mode of ``K`` (N/m), ``M`` (kg), dense arrays: ``(omega (n,) rad/s, modes (n, n))``.

    LAPACK's ``dsygvd`` with the workspace sizes scipy's wrapper gives it, so the same numbers as
    ``scipy.linalg.eigh(K, M, driver="gvd")``; called by ``ctypes``, which releases the interpreter lock
    while it runs (the wrapper holds it)."""
    n = K.shape[0]
    a = np.array(K, dtype=float, order="F")                 # overwritten by the modes
    b = np.array(M, dtype=float, order="F")                 # overwritten by M's Cholesky factor
    omega2 = np.empty(n)
    lwork, liwork = 1 + 6 * n + 2 * n * n, 5 * n + 3
    work, iwork = np.empty(lwork), np.empty(liwork, dtype=np.intc)
    info = ctypes.c_int(0)
    size = ctypes.byref(ctypes.c_int(n))
    _dsygvd()(ctypes.byref(ctypes.c_int(1)), b"V", b"L", size, _doubles(a), size, _doubles(b), size, _doubles(omega2),
              _doubles(work), ctypes.byref(ctypes.c_int(lwork)), iwork.ctypes.data_as(ctypes.POINTER(ctypes.c_int)),
              ctypes.byref(ctypes.c_int(liwork)), ctypes.byref(info))
    if info.value != 0:
        raise np.linalg.LinAlgError(f"eigenproblem: LAPACK dsygvd failed (info {info.value})")
    return np.sqrt(np.maximum(omega2, 0.0)), np.ascontiguousarray(a)


def refine_modes(K: np.ndarray, M: np.ndarray, omega: np.ndarray, modes: np.ndarray,
                 tolerance: float = REFINE_TOLERANCE) -> tuple[np.ndarray, np.ndarray]:
    """Every mode of ``K`` (N/m), ``M`` (kg), dense arrays, refined from an approximate full set ``omega``
    (rad/s) ascending, ``modes`` (n, n) mass-normalised (:func:`dense_modes`): ``(omega (n,) rad/s
    ascending, modes (n, n))``, mass-normalised.

    A solver whose eigenvalues are accurate to about ``ε λ_max`` leaves mode j a relative error of about
    ``ε λ_max / λ_j``; the modes where that exceeds ``tolerance`` — the lowest ones — are refined, the
    others kept. One step of Ogita and Aishima's iterative refinement of a symmetric eigendecomposition,
    for the generalised problem ``K φ = λ M φ`` and those columns j only: with ``S = XᵀKX_j`` and
    ``R = I − XᵀMX_j``, ``λ̃_j = S_jj / (1 − R_jj)`` and ``X_j ← X_j + Σ_i X_i E_ij``,
    ``E_ij = (S_ij + λ̃_j R_ij) / (λ̃_j − λ_i)`` for every mode i whose eigenvalue is further from λ̃_j than
    the products' own error ``δ = 2 (‖S − diag λ̃‖ + λ_max ‖R‖)`` (Frobenius norms), ``E_ij = R_ij / 2``
    otherwise (a cluster's modes are only kept orthogonal). The refined modes are then made exactly
    mass-orthonormal again lowest first (``X_j ← X_j C⁻¹``, ``CᵀC = X_jᵀMX_j``, Cholesky: a mode changes
    only by the lower ones), and each refined ``λ`` is its mode's Rayleigh quotient ``φᵀKφ / φᵀMφ``.
    Measured on the presets: the modal flexibility ``Φ Ω⁻² Φᵀ`` against ``K⁻¹`` from 5–9e-10 to about
    1e-11, ω₁² from 8.7e-10 to 3e-12 (against Rayleigh quotients summed in 80-bit precision).
    """
    lam = np.asarray(omega, dtype=float) ** 2
    X = np.array(modes, dtype=float)
    n = X.shape[1]
    m = int(np.count_nonzero(np.finfo(float).eps * lam[-1] > tolerance * lam))
    if m == 0:
        return np.asarray(omega, dtype=float), np.ascontiguousarray(X)
    low = X[:, :m]
    S = X.T @ (K @ low)                                                 # (n, m)
    R = np.eye(n, m) - X.T @ (M @ low)
    S[:m], R[:m] = 0.5 * (S[:m] + S[:m].T), 0.5 * (R[:m] + R[:m].T)
    refined = np.diag(S[:m]) / (1.0 - np.diag(R[:m]))
    others = np.concatenate([refined, lam[m:]])
    off = S.copy()
    off[np.arange(m), np.arange(m)] = 0.0
    delta = 2.0 * (np.linalg.norm(off) + lam[-1] * np.linalg.norm(R))
    gap = refined[None, :] - others[:, None]                            # gap[i, j] = λ̃_j − λ_i
    apart = np.abs(gap) > delta
    E = np.where(apart, (S + R * refined[None, :]) / np.where(apart, gap, 1.0), 0.5 * R)
    low = low + X @ E
    # X_jᵀMX_j = CᵀC, C upper triangular; X_j C⁻¹ (finite operands: LAPACK's modes and their products)
    factor = scipy.linalg.cholesky(low.T @ (M @ low), lower=False, check_finite=False)
    low = scipy.linalg.solve_triangular(factor, low.T, trans="T", lower=False, check_finite=False).T
    lam[:m] = np.einsum("ij,ij->j", low, K @ low) / np.einsum("ij,ij->j", low, M @ low)
    X[:, :m] = low
    if np.any(np.diff(lam) < 0.0):                                      # a refined mode passed a neighbour
        order = np.argsort(lam, kind="stable")
        lam, X = lam[order], np.ascontiguousarray(X[:, order])
    return np.sqrt(np.maximum(lam, 0.0)), X


def _doubles(array: np.ndarray):
    return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


@functools.cache
def _dsygvd():
    """scipy's ``dsygvd`` (``scipy.linalg.cython_lapack``) as a ``ctypes`` function."""
    get_name = ctypes.pythonapi.PyCapsule_GetName
    get_name.restype, get_name.argtypes = ctypes.c_char_p, [ctypes.py_object]
    get_pointer = ctypes.pythonapi.PyCapsule_GetPointer
    get_pointer.restype, get_pointer.argtypes = ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    capsule = scipy.linalg.cython_lapack.__pyx_capi__["dsygvd"]
    integer, double = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_double)
    signature = ctypes.CFUNCTYPE(None, integer, ctypes.c_char_p, ctypes.c_char_p, integer, double, integer, double,
                                 integer, double, double, integer, integer, integer, integer)
    return signature(get_pointer(capsule, get_name(capsule)))


def sparse_modes(K, M, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``n_modes`` modes of sparse ``K`` (N/m), ``M`` (kg): ``(omega (n_modes,) rad/s,
    modes (n, n_modes))``, mass-normalised. Shift-invert Lanczos about 0 from a fixed starting
    vector (reproducible; shift-invert resolves the lowest modes to about ε relative, no refinement needed);
    for more than :data:`DENSE_FRACTION` of the modes, all densely (and refined, :func:`refine_modes`)."""
    n = K.shape[0]
    if n_modes > DENSE_FRACTION * n:
        dense_K, dense_M = K.toarray(), M.toarray()
        omega, modes = refine_modes(dense_K, dense_M, *dense_modes(dense_K, dense_M))
        return omega[:n_modes], np.ascontiguousarray(modes[:, :n_modes])
    start = np.random.default_rng(0).standard_normal(n)
    omega2, modes = scipy.sparse.linalg.eigsh(K.tocsc(), k=n_modes, M=M.tocsc(), sigma=0.0, which="LM", v0=start,
                                              ncv=min(n, max(2 * n_modes + 1, 40)))
    order = np.argsort(omega2)
    omega2, modes = omega2[order], modes[:, order]
    modes = modes / np.sqrt(np.einsum("ij,ij->j", modes, M @ modes))
    return np.sqrt(np.maximum(omega2, 0.0)), np.ascontiguousarray(modes)


def modes_below(K, M, omega_limit: float) -> int:
    """How many modes of ``K`` (N/m), ``M`` (kg) have ``ω < omega_limit`` (rad/s): the negative pivots of
    ``K − ω_limit² M`` factorised in its natural (banded) order without pivoting."""
    shifted = (scipy.sparse.csc_matrix(K) - omega_limit**2 * scipy.sparse.csc_matrix(M)).tocsc()
    lu = scipy.sparse.linalg.splu(shifted, permc_spec="NATURAL", diag_pivot_thresh=0.0,
                                  options={"SymmetricMode": True})
    if np.any(lu.perm_r != np.arange(shifted.shape[0])):       # pragma: no cover - a zero pivot forced a swap
        raise FloatingPointError("Sturm count: the factorisation needed pivoting")
    return int(np.count_nonzero(lu.U.diagonal() < 0.0))
