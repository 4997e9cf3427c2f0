"""Modal truncation with static correction (mode acceleration) of a bridge model.

The bridge is integrated in its lowest ``n`` mass-normalised modes ``Φ_k`` (``q ≈ Φ_k η``).
The other modes are taken to respond quasi-statically: their contribution to the nodal
displacements under a load vector ``f`` is the *residual flexibility*

    F_r = K⁻¹ − Φ_k Ω_k⁻² Φ_kᵀ                           (m/N)

times ``f``. The engine uses it in two places:

* the deck displacement under the tyres: ``w_i = ψ_iᵀη − Σ_j R_ij F_j`` with
  ``R_ij = N_iᵀ F_r N_j`` (m/N), the residual flexibility between axles i and j, and ``F_j``
  the tyre forces (N, compression positive, i.e. downward on the deck);
* the bending moments and deflections: ``M = (B Φ_k) η − Σ_j (B F_r N_j) F_j`` — the
  residual influence lines ``B F_r N(x)`` (N·m per N) added to the modal moments.

With every mode kept ``F_r = 0`` exactly and the solution is the full modal one. A static
load (η = Ω_k⁻² Φ_kᵀ f) gives ``K⁻¹ f`` for any cut-off, so static responses do not depend on it.

Choosing the cut-off (:func:`mode_count`): ``"all"``, an integer, or ``"auto"`` — every mode
whose period is at least :data:`AUTO_STEPS_PER_PERIOD` time steps (f ≤ 1 / (that × Δt));
the reasons and the error table are in ``docs/model.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .bridge import BridgeModel
from .errors import InputError

AUTO_STEPS_PER_PERIOD = 2.0   # "auto": keep the modes with T >= 2 Δt (f <= 1/(2 Δt), the step's Nyquist frequency)


def mode_count(model: BridgeModel, modes: str | int, dt: float) -> int:
    """Number of kept modes for the setting ``modes`` (``"all"``, ``"auto"`` or an integer ≥ 1).

    ``"auto"`` keeps every mode with ``f ≤ 1 / (AUTO_STEPS_PER_PERIOD · dt)`` (Hz, ``dt`` in s); a
    ``dt`` too coarse for the first mode is an :class:`InputError` naming ``dt``. Raises
    :class:`InputError` naming ``modes`` for anything else.
    """
    n = model.n_free
    modes = check_modes(modes)
    if modes == "all":
        return n
    if modes == "auto":
        limit = 1.0 / (AUTO_STEPS_PER_PERIOD * dt)
        kept = model.count_modes_below(limit)
        if kept == 0:
            f1 = model.frequencies_hz[0]
            raise InputError(f"dt: {dt:g} s is too coarse for the bridge's first mode ({f1:.3g} Hz needs "
                             f"dt <= {1.0 / (AUTO_STEPS_PER_PERIOD * f1):.3g} s: auto would keep no mode); use a smaller dt, "
                             f"or a number of modes (--modes N, modes = N in a file)")
        return kept
    if modes > n:
        raise InputError(f"modes: {modes} is more than the {n} modes of bridge {model.bridge.name!r} "
                         f"(use all)")
    return modes


def check_modes(modes) -> str | int:
    """``modes`` as stored in a scenario: ``"all"``, ``"auto"`` or an integer ≥ 1 (not yet checked against a bridge)."""
    if isinstance(modes, str):
        text = modes.strip().lower()
        if text in ("all", "auto"):
            return text
        try:
            modes = int(text)
        except ValueError:
            raise InputError(f"modes: must be all, auto or a whole number of modes >= 1, got {modes!r}") from None
    if isinstance(modes, bool) or not isinstance(modes, (int, np.integer)):
        raise InputError(f"modes: must be all, auto or a whole number of modes >= 1, got {modes!r}")
    if modes < 1:
        raise InputError(f"modes: must be >= 1, got {modes}")
    return int(modes)


@dataclass(frozen=True, eq=False)
class ModalBasis:
    """The kept modes of a :class:`BridgeModel` and the static correction of the others.

    Attributes (SI units; DOF tables over *all* nodal DOFs ``2·node + (0: w, 1: θ)``, zero rows
    for restrained DOFs)
    ----------
    model : the FE model.
    n_modes : number of kept modes (the lowest ones).
    dof_modes : (2·n_nodes, n_modes) kept mode shapes (1/√kg).
    residual_flexibility : (2·n_nodes, 2·n_nodes) ``F_r`` (m/N); all zero when every mode is kept.
    residual_moments : (2·n_nodes, n_nodes) row d: nodal moments (N·m) of a unit upward nodal
        force on DOF d through the residual modes, ``(B F_r)ᵀ``.
    residual_deflections : (2·n_nodes, n_nodes) the same for nodal vertical displacements (m).
    """

    model: BridgeModel
    n_modes: int

    @property
    def complete(self) -> bool:
        """True when every mode is kept (no residual)."""
        return self.n_modes == self.model.n_free

    @property
    def omega(self) -> np.ndarray:
        """(n_modes,) circular frequencies (rad/s) of the kept modes."""
        return self.model.omega[:self.n_modes]

    @property
    def modal_damping(self) -> np.ndarray:
        """(n_modes,) ``α + β ω²`` (1/s): the Rayleigh damping in modal coordinates (2 ζ_m ω_m)."""
        return self.model.alpha + self.model.beta * self.omega**2

    @cached_property
    def _free_to_dof(self) -> np.ndarray:
        return np.asarray(self.model.free_dofs)

    @cached_property
    def dof_modes(self) -> np.ndarray:
        out = np.zeros((2 * self.model.n_nodes, self.n_modes))
        out[self._free_to_dof] = self.model.modes[:, :self.n_modes]
        return out

    @cached_property
    def moment_modes(self) -> np.ndarray:
        """(n_nodes, n_modes) nodal moments (N·m) per unit modal displacement, ``B Φ_k``."""
        return np.ascontiguousarray(self.model.moment_matrix @ self.model.modes[:, :self.n_modes])

    @cached_property
    def shear_modes(self) -> np.ndarray:
        """(n_nodes, n_modes) nodal shear forces (N) per unit modal displacement, ``S Φ_k``."""
        return np.ascontiguousarray(self.model.shear_matrix @ self.model.modes[:, :self.n_modes])

    @cached_property
    def deflection_modes(self) -> np.ndarray:
        """(n_nodes, n_modes) nodal vertical displacements (m) per unit modal displacement."""
        return np.ascontiguousarray(self.model.deflection_matrix @ self.model.modes[:, :self.n_modes])

    @cached_property
    def _residual_free(self) -> np.ndarray:
        """``F_r`` on the free DOFs (m/N): ``K⁻¹ − Φ_k Ω_k⁻² Φ_kᵀ``, exactly zero for all modes."""
        m = self.model
        if self.complete:
            return np.zeros((m.n_free, m.n_free))
        kept = m.modes[:, :self.n_modes]
        residual = m.static_flexibility - (kept / m.omega[:self.n_modes] ** 2) @ kept.T
        return 0.5 * (residual + residual.T)

    @cached_property
    def residual_flexibility(self) -> np.ndarray:
        out = np.zeros((2 * self.model.n_nodes, 2 * self.model.n_nodes))
        if not self.complete:                      # all modes kept: no residual, the zeros as they are
            out[np.ix_(self._free_to_dof, self._free_to_dof)] = self._residual_free
        return out

    @cached_property
    def residual_moments(self) -> np.ndarray:
        out = np.zeros((2 * self.model.n_nodes, self.model.n_nodes))
        if not self.complete:
            out[self._free_to_dof] = (self.model.moment_matrix @ self._residual_free).T
        return out

    @cached_property
    def residual_shears(self) -> np.ndarray:
        """(2·n_nodes, n_nodes) row d: nodal shear forces (N) of a unit upward nodal force on DOF d through the
        residual modes."""
        out = np.zeros((2 * self.model.n_nodes, self.model.n_nodes))
        if not self.complete:
            out[self._free_to_dof] = (self.model.shear_matrix @ self._residual_free).T
        return out

    @cached_property
    def residual_deflections(self) -> np.ndarray:
        out = np.zeros((2 * self.model.n_nodes, self.model.n_nodes))
        if not self.complete:
            out[self._free_to_dof] = (self.model.deflection_matrix @ self._residual_free).T
        return out


def modal_basis(model: BridgeModel, modes: str | int = "auto", dt: float = 0.002) -> ModalBasis:
    """The :class:`ModalBasis` of ``model`` for the setting ``modes`` at time step ``dt`` (s).

    Kept with the model: its tables are formed once per model and cut-off. A sparse model
    (:attr:`engine.bridge.BridgeModel.sparse`) solves the kept modes first.
    """
    n = mode_count(model, modes, dt)
    model.solve_modes(n)                       # a sparse model (a long bridge) solves only the modes kept
    bases = model.__dict__.setdefault("_modal_bases", {})
    if n not in bases:
        bases[n] = ModalBasis(model, n)
    return bases[n]
