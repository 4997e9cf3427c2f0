"""The bridge's generalised eigenproblem ``K φ = ω² M φ``, dense or sparse.

* **dense** (small models, every preset and every explorer layout): all ``n_free`` modes by
  LAPACK's divide and conquer (``scipy.linalg.eigh``, driver ``gvd``);
* **sparse** (long bridges, more than :data:`DENSE_DOF_LIMIT` free DOFs): only the lowest modes,
  by shift-invert Lanczos about ω² = 0 (ARPACK through ``scipy.sparse.linalg.eigsh``, one sparse LU of
  ``K``), with a fixed starting vector so that a model always gets the same modes; the number of modes
  below a frequency comes from a Sturm count (Sylvester's law of inertia: the negative pivots of
  ``K − λ M`` factorised without pivoting), without computing them.

Both return the circular frequencies ``ω`` (rad/s) ascending and the mass-normalised mode shapes
(``Φᵀ M Φ = I``; the sign of each mode is arbitrary).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.linalg

DENSE_DOF_LIMIT = 1500      # free DOFs up to which every mode is computed densely (all presets, explorer layouts)
INITIAL_SPARSE_MODES = 12   # modes a sparse model solves when it is built (reports list 10)
DENSE_FRACTION = 0.25       # a sparse model asked for more than this share of its modes solves them all densely


def dense_modes(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every mode of ``K`` (N/m), ``M`` (kg), dense arrays: ``(omega (n,) rad/s, modes (n, n))``."""
    # divide and conquer, all modes: LAPACK's dsygvd as scipy.linalg.eigh(K, M, driver="gvd") calls it (the
    # same numbers), without its argument checks and look-ups (0.07 ms of a 1.2 ms solve at 119 DOF)
    omega2, modes, info = scipy.linalg.lapack.dsygvd(K, M, itype=1, jobz="V", uplo="L")
    if info != 0:
        raise np.linalg.LinAlgError(f"eigenproblem: LAPACK dsygvd failed (info {info})")
    return np.sqrt(np.maximum(omega2, 0.0)), np.ascontiguousarray(modes)


def sparse_modes(K, M, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """The lowest ``n_modes`` modes of sparse ``K`` (N/m), ``M`` (kg): ``(omega (n_modes,) rad/s,
    modes (n, n_modes))``, mass-normalised. Shift-invert Lanczos about 0 from a fixed starting
    vector (reproducible); for more than :data:`DENSE_FRACTION` of the modes, all densely."""
    n = K.shape[0]
    if n_modes > DENSE_FRACTION * n:
        omega, modes = dense_modes(K.toarray(), M.toarray())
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
