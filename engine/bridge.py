"""Bridge finite-element model: planar Euler–Bernoulli beam on pinned (or elastic) supports.

Sign conventions (used throughout the engine)
---------------------------------------------
* ``x`` (m) runs along the bridge from its left end (x = 0) to its right end.
* Vertical displacements ``w`` (m) are positive **upward**; a downward load
  gives a negative ``w``. Rotations (rad) are ``dw/dx``.
* Bending moments (N·m) are ``M = EI·w''``: **sagging positive, hogging
  negative**.

Each node has two degrees of freedom, ``2*i`` (vertical displacement) and
``2*i + 1`` (rotation). Pinned supports restrain the vertical displacement only;
elastic supports add a vertical (N/m) and/or rotational (N·m/rad) spring to the support node's
DOFs instead; damage multiplies the EI of the elements in given x-ranges.
The model works on the *free* DOFs (all DOFs but the restrained ones).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg
import scipy.linalg.lapack
import scipy.sparse
import scipy.sparse.linalg

from . import eigen
from .errors import InputError
from .validation import non_negative, number, positive, shown


@dataclass(frozen=True)
class Damage:
    """A stiffness reduction: every element between ``x_start`` and ``x_end`` (m from the left end,
    element boundaries) has its bending stiffness EI multiplied by ``factor`` (0 < factor <= 1)."""

    x_start: float
    x_end: float
    factor: float

    def __post_init__(self) -> None:
        for key in ("x_start", "x_end", "factor"):
            object.__setattr__(self, key, number(f"damage: {key}", getattr(self, key)))
        if not 0.0 < self.factor <= 1.0:
            raise InputError(f"damage: factor: must be in (0, 1] (a fraction of the stiffness EI), got {shown(self.factor)}")
        if not self.x_end > self.x_start:
            raise InputError(f"damage: x_end: must be greater than x_start ({shown(self.x_start)} m), "
                             f"got {shown(self.x_end)}")


@dataclass(frozen=True)
class Bridge:
    """Bridge description (SI units).

    Parameters
    ----------
    spans : tuple of float
        Span lengths (m), left to right. One span is simply supported,
        several spans are continuous over pinned internal supports.
    element_length : float
        Finite-element length (m); every span must be an even multiple of it (a node at mid-span).
    E : float
        Young's modulus (Pa).
    I : float
        Second moment of area (m⁴).
    mass_per_length : float
        Mass per unit length μ (kg/m).
    damping_ratio : float
        Rayleigh damping ratio ζ in [0, 1), applied to the first two modes.
    name : str
        Label for reports.
    support_stiffness : None, float or tuple of float
        Vertical stiffness (N/m, > 0) of the supports, left to right: one number for every support or
        one per support (``len(spans) + 1``). ``None`` (default): pinned, no vertical movement.
    rotational_stiffness : None, float or tuple of float
        Rotational stiffness (N·m/rad, >= 0) of the supports, the same form. ``None`` (default): free
        rotation.
    damage : tuple of :class:`Damage`
        Stiffness reductions over x-ranges (element boundaries, not overlapping).
    """

    spans: tuple[float, ...]
    element_length: float = 0.5
    E: float = 35e9
    I: float = 0.5273
    mass_per_length: float = 28125.0
    damping_ratio: float = 0.03
    name: str = "bridge"
    support_stiffness: tuple[float, ...] | None = None
    rotational_stiffness: tuple[float, ...] | None = None
    damage: tuple[Damage, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "spans", tuple(float(s) for s in self.spans))
        if len(self.spans) == 0:
            raise InputError("spans: at least one span is needed, got []")
        for i, span in enumerate(self.spans):
            positive(f"span {i + 1}", span)
        positive("element_length", self.element_length)
        positive("E", self.E)
        positive("I", self.I)
        positive("mass_per_length", self.mass_per_length)
        zeta = self.damping_ratio
        if not (isinstance(zeta, (int, float)) and np.isfinite(zeta) and 0.0 <= zeta < 1.0):
            raise InputError(f"damping_ratio: must be in [0, 1), got {zeta!r}")
        for i, span in enumerate(self.spans):
            n = span / self.element_length
            if abs(n - round(n)) > 1e-9 * max(1.0, n):
                raise InputError(
                    f"span {i + 1}: {span:g} m is not a whole multiple of "
                    f"element_length {self.element_length:g} m"
                )
            if round(n) % 2:
                raise InputError(f"span {i + 1}: {span:g} m is {round(n)} element(s) of {self.element_length:g} m; a "
                                 f"span needs an even number of elements, so that a node lies at mid-span")
        object.__setattr__(self, "support_stiffness", self._per_support("support_stiffness", self.support_stiffness,
                                                                         positive, "N/m"))
        object.__setattr__(self, "rotational_stiffness", self._per_support("rotational_stiffness",
                                                                            self.rotational_stiffness, non_negative,
                                                                            "N·m/rad"))
        object.__setattr__(self, "damage", self._checked_damage(tuple(self.damage)))

    def _per_support(self, key: str, value, rule, unit: str) -> tuple[float, ...] | None:
        """``value`` (None, one number or one per support) as one number per support, checked by ``rule``."""
        if value is None:
            return None
        n = len(self.spans) + 1
        if not isinstance(value, (list, tuple)):
            return (rule(key, value, unit),) * n
        if len(value) != n:
            raise InputError(f"{key}: give one number for every support or a list of {n} (one per support, "
                             f"left to right), got {value!r}")
        return tuple(rule(f"{key} {i + 1}", v, unit) for i, v in enumerate(value))

    def _checked_damage(self, damage: tuple) -> tuple["Damage", ...]:
        """The damage ranges, each on element boundaries within the bridge, sorted, none overlapping."""
        if not all(isinstance(d, Damage) for d in damage):
            raise InputError(f"damage: expected Damage(x_start, x_end, factor) ranges, got {damage!r}")
        le, length = self.element_length, self.length
        for i, d in enumerate(damage):
            for key in ("x_start", "x_end"):
                x = getattr(d, key)
                if not -1e-9 <= x <= length + 1e-9:
                    raise InputError(f"damage {i + 1}: {key} must lie on the bridge (0..{length:g} m), got {shown(x)}")
                if abs(x / le - round(x / le)) > 1e-9 * max(1.0, x / le):
                    raise InputError(f"damage {i + 1}: {key} {shown(x)} m is not an element boundary (a multiple "
                                     f"of element_length {le:g} m)")
        ranges = sorted(damage, key=lambda d: d.x_start)
        for a, b in zip(ranges, ranges[1:]):
            if b.x_start < a.x_end - 1e-9:
                raise InputError(f"damage: the ranges {a.x_start:g}..{a.x_end:g} m and {b.x_start:g}..{b.x_end:g} m "
                                 f"overlap")
        return tuple(ranges)

    def element_stiffness(self) -> np.ndarray:
        """(n_elements,) bending stiffness EI (N·m²) of every element, damage included."""
        n_el = int(round(self.length / self.element_length))
        ei = np.full(n_el, self.E * self.I)
        for d in self.damage:
            first, last = int(round(d.x_start / self.element_length)), int(round(d.x_end / self.element_length))
            ei[first:last] *= d.factor
        return ei

    @property
    def pinned(self) -> bool:
        """True for the SPEC's supports: vertically rigid, free to rotate, no damage."""
        return self.support_stiffness is None and self.rotational_stiffness is None and not self.damage

    @property
    def length(self) -> float:
        """Total length (m)."""
        return float(sum(self.spans))

    @property
    def is_continuous(self) -> bool:
        return len(self.spans) > 1


@dataclass(frozen=True)
class Section:
    """A reference section: mid-span ``C<i>`` (sagging) or internal support ``B<j>`` (hogging).

    ``region`` is the x interval (m) over which the "full-length" factor
    (FDAF / FSDAF_i / FHDAF) takes its maximum total moment.
    """

    name: str
    kind: str  # "sagging" or "hogging"
    x: float
    node: int
    region: tuple[float, float]


def hermite_shape(xi: np.ndarray, le: float) -> np.ndarray:
    """Hermite cubic shape functions at local coordinate ``xi`` in [0, 1].

    Returns an array ``(..., 4)`` ordered (w_left, θ_left, w_right, θ_right).
    """
    xi = np.asarray(xi, dtype=float)
    xi2, xi3 = xi * xi, xi * xi * xi
    return np.stack(
        [1 - 3 * xi2 + 2 * xi3, le * (xi - 2 * xi2 + xi3), 3 * xi2 - 2 * xi3, le * (xi3 - xi2)],
        axis=-1,
    )


def hermite_third_derivative(le: float) -> np.ndarray:
    """Third x-derivatives (1/m³, 1/m²) of the Hermite shape functions: constant along an element, (4,)."""
    return np.array([12.0 / le**3, 6.0 / le**2, -12.0 / le**3, 6.0 / le**2])


def hermite_curvature(xi: np.ndarray, le: float) -> np.ndarray:
    """Second x-derivatives (1/m², 1/m) of the Hermite shape functions, shape ``(..., 4)``."""
    xi = np.asarray(xi, dtype=float)
    return np.stack(
        [(12 * xi - 6) / le**2, (6 * xi - 4) / le, (6 - 12 * xi) / le**2, (6 * xi - 2) / le],
        axis=-1,
    )


@dataclass
class BridgeModel:
    """Assembled FE model of a :class:`Bridge` (all matrices on the free DOFs).

    Attributes
    ----------
    x_nodes : (n_nodes,) node coordinates (m).
    free_dofs : (n_free,) global DOF numbers kept in the matrices.
    M, K, C : (n_free, n_free) mass (kg), stiffness (N/m) and Rayleigh damping
        (N·s/m) matrices; ``scipy.sparse`` matrices for a :attr:`sparse` model (a long bridge).
    omega : (n_solved,) circular natural frequencies (rad/s), ascending: all ``n_free`` of them for a
        dense model, the lowest ones for a sparse one (:meth:`solve_modes` adds more).
    modes : (n_free, n_solved) mass-normalised mode shapes, ``modes.T @ M @ modes = I``.
    alpha, beta : Rayleigh coefficients, ``C = alpha*M + beta*K``.
    moment_matrix : (n_nodes, n_free) nodal bending moments (N·m) from the free-DOF (CSR for a sparse model)
        displacements, ``EI·w''`` averaged over the two elements adjacent to a node.
    """

    bridge: Bridge
    x_nodes: np.ndarray
    free_dofs: np.ndarray
    support_nodes: np.ndarray
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    omega: np.ndarray
    modes: np.ndarray
    alpha: float
    beta: float
    moment_matrix: np.ndarray
    sections: tuple[Section, ...] = field(default=())

    @property
    def n_nodes(self) -> int:
        return len(self.x_nodes)

    @property
    def n_free(self) -> int:
        return len(self.free_dofs)

    @property
    def length(self) -> float:
        return self.bridge.length

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies (Hz), ascending."""
        return self.omega / (2 * np.pi)

    @cached_property
    def dof_to_free(self) -> np.ndarray:
        """Map global DOF → free index, ``-1`` for a restrained DOF."""
        table = -np.ones(2 * self.n_nodes, dtype=int)
        table[self.free_dofs] = np.arange(self.n_free)
        return table

    @cached_property
    def deflection_matrix(self) -> np.ndarray:
        """(n_nodes, n_free) nodal vertical displacements (m) from the free DOFs."""
        free_w = self.dof_to_free[0::2]
        nodes = np.nonzero(free_w >= 0)[0]
        if self.sparse:
            return scipy.sparse.csr_matrix((np.ones(len(nodes)), (nodes, free_w[nodes])), shape=(self.n_nodes, self.n_free))
        out = np.zeros((self.n_nodes, self.n_free))
        out[nodes, free_w[nodes]] = 1.0
        return out

    def load_vectors(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Consistent nodal load pattern of a unit vertical point force at positions ``x``.

        Parameters
        ----------
        x : array (m), any shape. Positions off the deck (x < 0 or x > L) give zero.

        Returns
        -------
        index : int array ``(*x.shape, 4)`` of free-DOF indices (0 where restrained / off deck)
        value : float array ``(*x.shape, 4)`` of Hermite shape-function values N_b(x);
            zero for restrained DOFs and for positions off the deck. A unit *upward*
            force at x contributes ``value`` to the free DOFs ``index``.
        """
        x = np.asarray(x, dtype=float)
        le = self.bridge.element_length
        n_el = self.n_nodes - 1
        on_deck = (x >= 0.0) & (x <= self.length)
        element = np.clip(np.floor(x / le).astype(int), 0, n_el - 1)
        xi = np.clip(x / le - element, 0.0, 1.0)
        values = hermite_shape(xi, le)
        dofs = 2 * element[..., None] + np.array([0, 1, 2, 3])
        index = self.dof_to_free[dofs]
        values = np.where((index >= 0) & on_deck[..., None], values, 0.0)
        return np.maximum(index, 0), values

    @cached_property
    def element_modes(self) -> np.ndarray:
        """(n_elements, 4, n_modes) mode shapes at each element's DOFs (w_l, θ_l, w_r, θ_r); 0 where restrained."""
        free = self.dof_to_free[2 * np.arange(self.n_nodes - 1)[:, None] + np.arange(4)]
        return np.where((free >= 0)[..., None], self.modes[np.maximum(free, 0)], 0.0)

    def modal_shapes(self, x: np.ndarray) -> np.ndarray:
        """Modal shapes ``ψ(x) = Φᵀ N_b(x)`` of unit point forces at positions ``x``.

        Parameters
        ----------
        x : (n, m) positions (m); each column is one axle's path (fastest when it moves steadily
            along the deck). Positions off the deck give zero.

        Returns
        -------
        (n, m, n_modes) array: the modal force of a unit **upward** force at ``x[t, i]``
        (mass-normalised modes, so 1/√kg). Evaluated element by element: one product per run of
        consecutive positions in the same element, without gathering mode rows.
        """
        x = np.asarray(x, dtype=float)
        le = self.bridge.element_length
        on_deck = (x >= 0.0) & (x <= self.length)
        element = np.clip(np.floor(x / le).astype(int), 0, self.n_nodes - 2)
        values = hermite_shape(np.clip(x / le - element, 0.0, 1.0), le)
        element = np.where(on_deck, element, -1)
        modes = self.element_modes
        out = np.zeros(x.shape + (self.n_free,))
        for axle in range(x.shape[1]):
            path = element[:, axle]
            starts = np.flatnonzero(np.diff(path, prepend=-2))
            for start, stop in zip(starts, np.append(starts[1:], len(path))):
                if path[start] >= 0:
                    np.matmul(values[start:stop, axle], modes[path[start]], out=out[start:stop, axle])
        return out

    def load_matrix(self, x: np.ndarray) -> np.ndarray:
        """Dense ``(n_free, len(x))`` matrix whose column j is N_b(x_j) (see :meth:`load_vectors`)."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        index, values = self.load_vectors(x)
        out = np.zeros((self.n_free, len(x)))
        cols = np.broadcast_to(np.arange(len(x))[:, None], index.shape)
        np.add.at(out, (index, cols), values)
        return out

    @property
    def sparse(self) -> bool:
        """True for a model with sparse matrices and only its lowest modes solved (:mod:`engine.eigen`)."""
        return scipy.sparse.issparse(self.K)

    @property
    def n_solved(self) -> int:
        """Modes solved so far: all ``n_free`` for a dense model, the lowest ones for a sparse one."""
        return len(self.omega)

    def solve_modes(self, n_modes: int) -> None:
        """Make at least the lowest ``n_modes`` modes available (``omega``, ``modes``); a sparse model solves
        them again with more (its modal bases and mode tables are formed anew). Rayleigh damping stays as
        built (it needs only the first two modes)."""
        n_modes = min(int(n_modes), self.n_free)
        if n_modes <= self.n_solved:
            return
        self.omega, self.modes = eigen.sparse_modes(self.K, self.M, n_modes)
        for name in ("element_modes", "_modal_bases"):
            self.__dict__.pop(name, None)

    def count_modes_below(self, frequency_hz: float) -> int:
        """How many natural frequencies lie at or below ``frequency_hz`` (Hz), without solving a sparse
        model's modes beyond those it has (a Sturm count)."""
        if not self.sparse or (self.n_solved and self.frequencies_hz[-1] > frequency_hz):
            return int(np.count_nonzero(self.frequencies_hz <= frequency_hz))
        return eigen.modes_below(self.K, self.M, 2 * np.pi * frequency_hz * (1 + 1e-12))

    @cached_property
    def _banded_factor(self) -> np.ndarray:
        """Banded Cholesky factor of a sparse model's ``K`` (its free DOFs couple at most 3 apart)."""
        return _cholesky(self.K, True, self.bridge)

    def static_solve(self, loads: np.ndarray, overwrite: bool = False) -> np.ndarray:
        """``K⁻¹ loads`` (m, rad per N, N·m): static displacements of the free DOFs under ``loads`` (n_free, ...);
        ``overwrite`` lets a sparse model solve in place of an F-ordered ``loads``."""
        if self.sparse:
            return scipy.linalg.cho_solve_banded((self._banded_factor, False), loads, overwrite_b=overwrite)
        return self.static_flexibility @ loads

    @cached_property
    def static_flexibility(self) -> np.ndarray:
        """``K⁻¹`` (m/N) on the free DOFs (Cholesky-based; a banded Cholesky factor for a sparse model)."""
        if self.sparse:
            return self.static_solve(np.eye(self.n_free), overwrite=True)
        return _dense_flexibility(_cholesky(self.K, False, self.bridge))

    @cached_property
    def moment_flexibility(self) -> np.ndarray:
        """(n_nodes, n_free) nodal moments (N·m) per unit upward nodal force: ``moment_matrix @ K⁻¹``."""
        if self.sparse:                                     # K symmetric: (K⁻¹ Bᵀ)ᵀ, without forming K⁻¹
            return self.static_solve(self.moment_matrix.toarray().T, overwrite=True).T     # F-ordered, solved in place
        return self.moment_matrix @ self.static_flexibility

    @cached_property
    def shear_matrix(self) -> np.ndarray:
        """(n_nodes, n_free) nodal shear forces (N) from the free-DOF displacements: ``V = dM/dx = EI·w‴``,
        constant along an element, averaged over the two elements adjacent to a node as the moments are.
        Sign: positive where the (sagging-positive) moment grows with x; under a downward load on a
        simply supported span, positive left of the load and negative right of it."""
        le = self.bridge.element_length
        element = self.bridge.element_stiffness()[:, None] * hermite_third_derivative(le)[None, :]   # (n_el, 4)
        return _nodal_operator(self.n_nodes, element, element, self.free_dofs, self.sparse)

    @cached_property
    def dof_shear_flexibility(self) -> np.ndarray:
        """(2·n_nodes, n_nodes) nodal shear forces (N) per unit upward force on each nodal DOF (zero rows for
        restrained DOFs), as :attr:`dof_moment_flexibility` for moments."""
        out = np.zeros((2 * self.n_nodes, self.n_nodes))
        if self.sparse:
            out[self.free_dofs] = self.static_solve(self.shear_matrix.toarray().T, overwrite=True)
        else:
            out[self.free_dofs] = (self.shear_matrix @ self.static_flexibility).T
        return out

    @cached_property
    def dof_moment_flexibility(self) -> np.ndarray:
        """(2·n_nodes, n_nodes) :attr:`moment_flexibility` transposed over all nodal DOFs (zero rows for
        restrained DOFs): row d holds the nodal moments (N·m) of a unit upward force on DOF d."""
        out = np.zeros((2 * self.n_nodes, self.n_nodes))
        out[self.free_dofs] = self.moment_flexibility.T
        return out

    def moment_influence(self, x: np.ndarray) -> np.ndarray:
        """Nodal bending moments (N·m) due to a unit **downward** force at each position.

        Returns ``(len(x), n_nodes)``: row j is the moment at every node when a
        1 N downward force stands at ``x[j]`` (zero if ``x[j]`` is off the deck).
        """
        return -(self.moment_flexibility @ self.load_matrix(x)).T

    def deflection_influence(self, x: np.ndarray) -> np.ndarray:
        """Nodal vertical displacements (m, upward positive) for a unit downward force, ``(len(x), n_nodes)``."""
        return -(self.deflection_matrix @ self.static_solve(self.load_matrix(x))).T


def _element_matrices(E: float, I: float, mu: float, le: float) -> tuple[np.ndarray, np.ndarray]:
    l2 = le * le
    k = (E * I / le**3) * np.array(
        [[12, 6 * le, -12, 6 * le], [6 * le, 4 * l2, -6 * le, 2 * l2],
         [-12, -6 * le, 12, -6 * le], [6 * le, 2 * l2, -6 * le, 4 * l2]]
    )
    m = (mu * le / 420.0) * np.array(
        [[156, 22 * le, 54, -13 * le], [22 * le, 4 * l2, 13 * le, -3 * l2],
         [54, 13 * le, 156, -22 * le], [-13 * le, -3 * l2, -22 * le, 4 * l2]]
    )
    return k, m


def _nodal_operator(n_nodes: int, left: np.ndarray, right: np.ndarray, free: np.ndarray, sparse: bool):
    """(n_nodes, n_free) nodal values from the free DOFs: element e contributes ``left[e]`` (4,) over its DOFs to
    its left node and ``right[e]`` to its right node, averaged over the elements meeting at a node. A
    ``scipy.sparse`` CSR matrix when ``sparse``."""
    n_el = n_nodes - 1
    elements = np.arange(n_el)
    dofs = 2 * elements[:, None] + np.arange(4)
    count = np.full(n_nodes, 2.0)
    count[[0, -1]] = 1.0
    if sparse:
        rows = np.concatenate([np.repeat(elements, 4), np.repeat(elements + 1, 4)])
        values = np.concatenate([left.ravel(), right.ravel()]) / count[rows]
        full = scipy.sparse.coo_matrix((values, (rows, np.concatenate([dofs.ravel(), dofs.ravel()]))),
                                       shape=(n_nodes, 2 * n_nodes)).tocsc()
        return full[:, free].tocsr()
    out = np.zeros((n_nodes, 2 * n_nodes))
    np.add.at(out, (elements[:, None], dofs), left)          # the element right of its left node
    np.add.at(out, (elements[:, None] + 1, dofs), right)     # ... and left of its right node
    return (out / count[:, None])[:, free]


def _moment_matrix(n_nodes: int, le: float, EI: np.ndarray, free: np.ndarray, sparse: bool = False):
    """(n_nodes, n_free) nodal moments from the free DOFs (element-end curvatures times each element's EI,
    averaged)."""
    EI = np.asarray(EI, dtype=float)[:, None]
    return _nodal_operator(n_nodes, EI * hermite_curvature(0.0, le), EI * hermite_curvature(1.0, le), free, sparse)


def build_bridge_model(bridge: Bridge, eigen_solver: str = "auto") -> BridgeModel:
    """Assemble the FE matrices, modes and Rayleigh damping of ``bridge``: ``M`` (kg), ``K`` (N/m), ``C`` (N·s/m)
    on the free DOFs (vertical displacements w upward positive, m; rotations dw/dx, rad),
    ``omega`` (rad/s) ascending and mass-normalised ``modes`` (1/√kg) (:class:`BridgeModel`).

    ``eigen_solver``: ``"dense"`` (every mode), ``"sparse"`` (sparse matrices, only the lowest modes, more
    on request: :meth:`BridgeModel.solve_modes`) or ``"auto"`` — dense up to
    :data:`engine.eigen.DENSE_DOF_LIMIT` free DOFs, sparse beyond (:mod:`engine.eigen`).
    """
    assembly = _Assembly(bridge, eigen_solver)
    assembly.stiffness_factor()                                    # a singular K is an input error, here
    return assembly.finish(*assembly.solve())


def start_bridge_model(bridge: Bridge, eigen_solver: str = "auto") -> "PendingModel":
    """:func:`build_bridge_model` begun: the matrices are assembled here and a dense model's eigenproblem
    is solved in a background thread (LAPACK, without the interpreter lock), so that the caller can do
    other work meanwhile — a crossing generates its road. :meth:`PendingModel.result` returns the same
    model as :func:`build_bridge_model`."""
    return PendingModel(_Assembly(bridge, eigen_solver))


class PendingModel:
    """A bridge model whose modes are being solved (:func:`start_bridge_model`)."""

    def __init__(self, assembly: "_Assembly") -> None:
        self._assembly = assembly
        self._modes = None if assembly.sparse else _solver_thread().submit(assembly.solve)
        assembly.stiffness_factor()                                  # beside the solve; a singular K is an input error

    def result(self) -> BridgeModel:
        """The :class:`BridgeModel`, once its eigenproblem is solved (its errors are raised here); a dense
        model's ``K⁻¹`` (:attr:`BridgeModel.static_flexibility`) is formed here meanwhile."""
        if self._modes is None:
            return self._assembly.finish(*self._assembly.solve())
        flexibility = _dense_flexibility(self._assembly.stiffness_factor())   # beside the solve: every crossing needs it
        model = self._assembly.finish(*self._modes.result())
        model.__dict__["static_flexibility"] = flexibility           # the cached property's value, as it forms it
        return model


_SOLVER: dict[int, object] = {}


def _solver_thread():
    """The process's one background thread for eigenproblems, started on first use (and anew in a forked
    child, which does not inherit its parent's threads)."""
    import os

    pid = os.getpid()
    if pid not in _SOLVER:
        from concurrent.futures import ThreadPoolExecutor

        _SOLVER.clear()
        _SOLVER[pid] = ThreadPoolExecutor(max_workers=1, thread_name_prefix="vbi-modes")
    return _SOLVER[pid]


def stop_solver_thread() -> None:
    """End this process's background eigenproblem thread if it runs (the next solve starts it again): a
    process that forks children, such as the study workers' fork server, then has no other thread."""
    import os

    executor = _SOLVER.pop(os.getpid(), None)
    if executor is not None:
        executor.shutdown(wait=True)


def _dense_flexibility(factor: np.ndarray) -> np.ndarray:
    """``K⁻¹`` (m/N) from a dense ``K``'s upper Cholesky factor (:func:`_cholesky`): LAPACK's dpotrs as
    scipy.linalg.cho_solve calls it (the same numbers), without its checks."""
    inverse, info = scipy.linalg.lapack.dpotrs(factor, np.eye(factor.shape[0]), lower=False)
    if info != 0:   # pragma: no cover - dpotrs fails only on an argument error
        raise np.linalg.LinAlgError(f"static flexibility: LAPACK dpotrs failed (info {info})")
    return inverse


def _cholesky(K, sparse: bool, bridge: Bridge) -> np.ndarray:
    """``K``'s upper Cholesky factor — dense (LAPACK's dpotrf as scipy.linalg.cho_factor calls it), or in
    upper banded form for a sparse ``K`` (its free DOFs couple at most 3 apart) — or :class:`InputError` when
    ``K`` is not positive definite to working precision: the beam then floats on supports too soft for it, or a
    damaged range is so weak that the beam is a mechanism (:func:`_singular_stiffness`)."""
    if sparse:
        dia = K.todia()
        band = np.zeros((4, K.shape[0]))
        for offset in range(4):                             # upper form: row 3 - offset holds diagonal +offset
            band[3 - offset, offset:] = dia.diagonal(offset)
        try:
            return scipy.linalg.cholesky_banded(band)
        except np.linalg.LinAlgError:
            raise _singular_stiffness(bridge) from None
    factor, info = scipy.linalg.lapack.dpotrf(K, lower=False, clean=False)
    if info != 0:
        raise _singular_stiffness(bridge)
    return factor


def _singular_stiffness(bridge: Bridge) -> InputError:
    """The error of a bridge whose stiffness matrix is not positive definite, naming the settings that can
    make it so: the softest support and the weakest damaged range."""
    causes = []
    if bridge.support_stiffness is not None:
        i = int(np.argmin(bridge.support_stiffness))
        causes.append(f"support_stiffness: {shown(bridge.support_stiffness[i])} N/m (support {i + 1})")
    if bridge.damage:
        i = min(range(len(bridge.damage)), key=lambda k: bridge.damage[k].factor)
        causes.append(f"damage {i + 1}: factor {shown(bridge.damage[i].factor)}")
    what = " with ".join(causes) if causes else "bridge"
    remedy = " or ".join(r for r, cause in (("stiffer supports", bridge.support_stiffness is not None),
                                             ("a milder damage", bool(bridge.damage))) if cause)
    return InputError(f"{what}: the bridge's stiffness matrix is singular to working precision (not positive "
                      f"definite){': give ' + remedy if remedy else ''}")


class _Assembly:
    """The assembled matrices of a bridge, before its modes are solved (:func:`build_bridge_model`)."""

    def __init__(self, bridge: Bridge, eigen_solver: str) -> None:
        if eigen_solver not in ("auto", "dense", "sparse"):
            raise InputError(f"eigen_solver: must be auto, dense or sparse, got {eigen_solver!r}")
        self.bridge = bridge
        le = bridge.element_length
        n_el_span = [int(round(s / le)) for s in bridge.spans]
        n_el = sum(n_el_span)
        n_nodes = n_el + 1
        self.x_nodes = np.arange(n_nodes) * le
        self.support_nodes = support_nodes = np.concatenate([[0], np.cumsum(n_el_span)]).astype(int)

        ke, me = _element_matrices(bridge.E, bridge.I, bridge.mass_per_length, le)
        self.EI = EI = bridge.element_stiffness()                           # (n_el,) N·m², damage included
        n_dof = 2 * n_nodes
        dofs = 2 * np.arange(n_el)[:, None] + np.arange(4)                  # (n_el, 4) DOFs of each element
        rows, cols = np.broadcast_arrays(dofs[:, :, None], dofs[:, None, :])
        stiffness = ke[None] * (EI / (bridge.E * bridge.I))[:, None, None]
        diagonal = np.zeros(n_dof)                                          # the supports' springs
        if bridge.rotational_stiffness is not None:                          # rotational springs at the supports
            diagonal[2 * support_nodes + 1] += bridge.rotational_stiffness
        if bridge.support_stiffness is None:                                # pinned: no vertical movement
            restrained = 2 * support_nodes
        else:                                                               # vertical springs: the DOF stays free
            diagonal[2 * support_nodes] += bridge.support_stiffness
            restrained = np.zeros(0, dtype=int)
        free_mask = np.ones(n_dof, dtype=bool)
        free_mask[restrained] = False
        self.free = free = np.flatnonzero(free_mask)
        self.sparse = eigen_solver == "sparse" or (eigen_solver == "auto" and len(free) > eigen.DENSE_DOF_LIMIT)
        if self.sparse:
            self.K = _sparse_assembly(rows, cols, stiffness, diagonal, n_dof)[free][:, free]
            self.M = _sparse_assembly(rows, cols, np.broadcast_to(me, stiffness.shape), np.zeros(n_dof),
                                      n_dof)[free][:, free]
        else:
            K = np.zeros((n_dof, n_dof))
            M = np.zeros((n_dof, n_dof))
            np.add.at(K, (rows, cols), stiffness)
            np.add.at(M, (rows, cols), me)
            K[np.arange(n_dof), np.arange(n_dof)] += diagonal
            self.K = K[np.ix_(free, free)]
            self.M = M[np.ix_(free, free)]
        self._factor = None

    def stiffness_factor(self) -> np.ndarray:
        """``K``'s Cholesky factor (:func:`_cholesky`; formed once), or :class:`InputError` when ``K`` is singular."""
        if self._factor is None:
            self._factor = _cholesky(self.K, self.sparse, self.bridge)
        return self._factor

    def solve(self) -> tuple[np.ndarray, np.ndarray]:
        """The modes (:mod:`engine.eigen`): ``(omega, modes)``, a dense model's as LAPACK gives them (:meth:`finish`
        refines them)."""
        if self.sparse:
            return eigen.sparse_modes(self.K, self.M, min(eigen.INITIAL_SPARSE_MODES, len(self.free) - 1))
        return eigen.dense_modes(self.K, self.M)

    def finish(self, omega: np.ndarray, modes: np.ndarray) -> BridgeModel:
        """The model with its modes (:meth:`solve`'s; a dense model's refined here, :func:`engine.eigen.refine_modes`,
        in the caller's thread: measured, as fast as in the solver's thread beside a crossing's road generation,
        about 5 % of a crossing), Rayleigh damping and moment operator."""
        bridge, M, K = self.bridge, self.M, self.K
        if not (np.all(np.isfinite(omega)) and np.all(np.isfinite(modes))):
            raise InputError(f"bridge: E {shown(bridge.E)} Pa, I {shown(bridge.I)} m⁴ and mass_per_length "
                             f"{shown(bridge.mass_per_length)} kg/m give natural frequencies or modes that double "
                             f"precision cannot hold")
        if not self.sparse:
            omega, modes = eigen.refine_modes(K, M, omega, modes)
        zeta = bridge.damping_ratio
        if len(omega) >= 2:
            w1, w2 = omega[0], omega[1]
        else:  # pragma: no cover - a single element still has 2 free rotations
            w1 = w2 = omega[0]
        alpha = 2 * zeta * w1 * w2 / (w1 + w2)
        beta = 2 * zeta / (w1 + w2)
        C = alpha * M + beta * K
        n_nodes = len(self.x_nodes)
        moment_matrix = _moment_matrix(n_nodes, bridge.element_length, self.EI, self.free, self.sparse)
        model = BridgeModel(
            bridge=bridge, x_nodes=self.x_nodes, free_dofs=self.free, support_nodes=self.support_nodes,
            M=M, K=K, C=C, omega=omega, modes=modes, alpha=alpha, beta=beta,
            moment_matrix=moment_matrix,
        )
        model.sections = reference_sections(bridge, self.x_nodes, self.support_nodes)
        if self.sparse and self._factor is not None:
            model.__dict__["_banded_factor"] = self._factor          # the cached property's value, as it forms it
        return model


def _sparse_assembly(rows, cols, element_blocks, diagonal, n_dof: int):
    """CSR matrix (n_dof, n_dof) summing the element blocks at (rows, cols) and ``diagonal``."""
    everything = np.arange(n_dof)
    data = np.concatenate([np.ravel(element_blocks), diagonal])
    return scipy.sparse.coo_matrix((data, (np.concatenate([rows.ravel(), everything]),
                                           np.concatenate([cols.ravel(), everything]))),
                                   shape=(n_dof, n_dof)).tocsr()


def reference_sections(bridge: Bridge, x_nodes: np.ndarray, support_nodes: np.ndarray) -> tuple[Section, ...]:
    """Mid-spans ``C1, C2, …`` (sagging, region = their span) and internal supports
    ``B1, B2, …`` (hogging, region = whole beam). A mid-span that falls between
    nodes is taken at the node nearest to it (the left one on a tie)."""
    sections: list[Section] = []
    x_support = x_nodes[support_nodes]
    for i in range(len(bridge.spans)):
        a, b = x_support[i], x_support[i + 1]
        mid = 0.5 * (a + b)
        node = int(np.argmin(np.abs(x_nodes - mid) + 1e-12 * x_nodes))
        sections.append(Section(f"C{i + 1}", "sagging", float(x_nodes[node]), node, (float(a), float(b))))
    for j, node in enumerate(support_nodes[1:-1]):
        sections.append(Section(f"B{j + 1}", "hogging", float(x_nodes[node]), int(node),
                                (0.0, float(bridge.length))))
    return tuple(sections)
