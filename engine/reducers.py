"""Reducers of a march (:func:`engine.march.march`): what is kept of each block of end-of-step states.

* :class:`Histories` — every step: moments, deflections, tyre forces and contact, vehicle motion;
* :class:`MomentEnvelope` — only the extremes over the crossing that the factors need, formed on
  the fly (memory bounded whatever the number of profiles and steps).

Both add to the kept modes' response ``B Φ_k η`` (N·m, m) the residual modes' contribution
(:class:`Residual`, the static correction of :mod:`engine.modal`) when the basis is truncated.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, uint64

from . import kernel
from .march import Crossing, padded_columns, start_forces
from .minmax import max_of_finite, maximum, min_of_finite, minimum

FAST_MATH = kernel.FAST_MATH


def _residual_scheme(c: Crossing) -> np.ndarray:
    """Coefficients of the residual modes' step (:func:`_residual_node`): the scheme applied to an
    inertia-free mode whose damping is the Rayleigh stiffness term, ``τ ẏ + y = y_static`` with
    ``τ = β`` (s)."""
    I, tau = c.integrator, c.basis.model.beta
    return np.concatenate([[I.load_weights[0], I.load_weights[1], 1.0 / (1.0 + tau * I.A_C), tau],
                           I.c_coef, I.L0, I.L1.ravel()]).astype(float)


class Residual:
    """The residual modes' contribution to one nodal quantity (moments or deflections).

    The residual modes are stepped by the scheme itself, as modes without inertia whose damping is
    the Rayleigh stiffness term (time constant ``τ = β``, which does not vanish for high modes: a
    purely static one would lag the full solution by β). They share τ, so one step per node
    does for all of them: at the θ-point their static response is
    ``S_θ = −Σ_i [lines_i F_θ,i + w0 (lines_i⁰ − lines_i) L_i]`` with ``F_θ`` the step's θ-point tyre
    forces, ``L`` the loads the scheme keeps at the step's start position and ``lines``/``lines⁰``
    the residual influence lines at the step's end/start, ``lines_i = Σ_d N_d(ξ_i) table[dof_d]``
    (:func:`engine.kernel.residual_lines`; ``table`` (2·n_nodes, n_nodes) per unit nodal force).
    State (value, rate, acceleration) per node and profile, zero at rest.
    """

    def __init__(self, c: Crossing, table: np.ndarray, state, t0: int) -> None:
        n_p, n_nodes = state.contact.shape[1], table.shape[1]
        self.table = table
        self.coef = _residual_scheme(c)
        self.state = np.zeros((3, n_nodes, n_p))
        n_axles = c.X.shape[1]
        element, shape = np.zeros(n_axles, dtype=np.int64), np.zeros((n_axles, 4))
        first = max(t0, c.first_coupled)                          # the first step that moves the bridge
        kernel.shapes_under_axles(c.X[first], c.kernel_inputs[1], element, shape, np.zeros((n_axles, c.basis.n_modes)))
        self.lines = np.zeros((n_axles, n_nodes))                 # at the start of the next step
        kernel.residual_lines(table, element, shape, self.lines)
        self.load = np.zeros(max(n_nodes, n_p))                   # scratch of the residual step

    def add(self, out, k: int, n: int, total: np.ndarray, first: int) -> None:
        """Step through rows ``k .. n-1`` of a block ``out`` (:data:`engine.kernel.Outputs`), adding the
        residual to the histories ``total`` (n_p, n_t, n_nodes) at time indices ``first ..``."""
        n_p = total.shape[0]                                      # the outputs' padding columns are not read
        _residual_step(out.elements[k:n], out.shapes[k:n], self.table, out.theta_forces[k:n, :, :n_p],
                       out.start_loads[k:n, :, :n_p], self.coef, self.state, self.lines, total, first, self.load)


@njit(cache=True, fastmath=FAST_MATH, inline="always")
def _residual_node(t, node, elements, shapes, table, theta_forces, start_loads, coef, state, lines0, value):
    """Step the residual state of ``node`` through step ``t`` for every profile; ``value[p]`` (n_p,) gets
    the new residual value (the quantity's unit). ``lines0`` holds the lines at the step's start."""
    w0, k1, tau = coef[0], coef[2], coef[3]
    c0, c1, c2 = coef[4], coef[5], coef[6]
    l0, l1, l2 = coef[7], coef[8], coef[9]
    n_axles, n_p = theta_forces.shape[1], uint64(theta_forces.shape[2])
    for p in range(n_p):
        value[p] = 0.0
    for i in range(n_axles):
        end = 0.0
        if elements[t, i] >= 0:
            row = uint64(2 * elements[t, i])
            end = (shapes[t, i, 0] * table[row, node] + shapes[t, i, 1] * table[row + uint64(1), node]
                   + shapes[t, i, 2] * table[row + uint64(2), node] + shapes[t, i, 3] * table[row + uint64(3), node])
        shift = w0 * (lines0[i, node] - end)
        if end != 0.0 or shift != 0.0:
            for p in range(n_p):
                value[p] -= end * theta_forces[t, i, p] + shift * start_loads[t, i, p]
    for p in range(n_p):
        u, v, a = state[0, node, p], state[1, node, p], state[2, node, p]
        x = k1 * (value[p] + tau * (c0 * u + c1 * v + c2 * a))
        u1 = l0 * x + coef[10] * u + coef[11] * v + coef[12] * a
        state[1, node, p] = l1 * x + coef[13] * u + coef[14] * v + coef[15] * a
        state[2, node, p] = l2 * x + coef[16] * u + coef[17] * v + coef[18] * a
        state[0, node, p] = u1
        value[p] = u1


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _residual_step(elements, shapes, table, theta_forces, start_loads, coef, state, lines0, total, first, load):
    """``total[:, first + t, :] +=`` the residual response after each step t of a block (see :class:`Residual`);
    ``lines0`` holds the lines at the first step's start and is left at the last step's end; ``load``
    is scratch of at least max(n_nodes, n_p)."""
    w0, k1, tau = coef[0], coef[2], coef[3]
    c0, c1, c2 = coef[4], coef[5], coef[6]
    l0, l1, l2 = coef[7], coef[8], coef[9]
    n, n_axles, n_p = theta_forces.shape
    n_nodes = table.shape[1]
    small = n_p < kernel.SMALL_BATCH          # one or a few profiles: the node loop innermost
    for t in range(n):
        if small:
            for p in range(n_p):
                for node in range(n_nodes):
                    load[node] = 0.0
                for i in range(n_axles):
                    f, L = theta_forces[t, i, p], start_loads[t, i, p]
                    if elements[t, i] < 0:
                        for node in range(n_nodes):
                            load[node] -= w0 * lines0[i, node] * L
                        continue
                    row = uint64(2 * elements[t, i])
                    r0, r1, r2, r3 = table[row], table[row + uint64(1)], table[row + uint64(2)], table[row + uint64(3)]
                    s0, s1, s2, s3 = shapes[t, i, 0], shapes[t, i, 1], shapes[t, i, 2], shapes[t, i, 3]
                    for node in range(n_nodes):
                        end = s0 * r0[node] + s1 * r1[node] + s2 * r2[node] + s3 * r3[node]
                        load[node] -= end * f + w0 * (lines0[i, node] - end) * L
                for node in range(n_nodes):
                    u, v, a = state[0, node, p], state[1, node, p], state[2, node, p]
                    x = k1 * (load[node] + tau * (c0 * u + c1 * v + c2 * a))
                    u1 = l0 * x + coef[10] * u + coef[11] * v + coef[12] * a
                    state[1, node, p] = l1 * x + coef[13] * u + coef[14] * v + coef[15] * a
                    state[2, node, p] = l2 * x + coef[16] * u + coef[17] * v + coef[18] * a
                    state[0, node, p] = u1
                    total[p, first + t, node] += u1
        else:
            for node in range(n_nodes):
                _residual_node(t, node, elements, shapes, table, theta_forces, start_loads, coef, state, lines0, load)
                for p in range(n_p):
                    total[p, first + t, node] += load[p]
        kernel.residual_lines(table, elements[t], shapes[t], lines0)


class Histories:
    """Reducer keeping every step (profile axis first; SI units, upward positive, sagging positive).

    After :func:`engine.march.march`: ``moments``, ``shears``, ``deflection`` (n_p, n_t, n_nodes); ``contact_forces``,
    ``in_contact`` (bool), ``compression`` (m, the tyre's compression including the static one; negative:
    the wheel is above the surface), ``road_heights`` (n_p, n_t, n_axles); ``vehicle_displacements``,
    ``vehicle_velocities`` (n_p, n_t, n_v). Steps before the march's start (an entry state) stay zero.
    """

    histories = True

    def start(self, c: Crossing, state, t0: int) -> None:
        n_p = state.contact.shape[1]
        n_t, n_axles, n_nodes, n_v = c.n_t, c.X.shape[1], c.basis.model.n_nodes, c.tables.n_v
        self.c = c
        self.moments = np.zeros((n_p, n_t, n_nodes))
        self.shears = np.zeros((n_p, n_t, n_nodes))
        self.deflection = np.zeros((n_p, n_t, n_nodes))
        self.contact_forces = np.zeros((n_p, n_t, n_axles))
        self.in_contact = np.ones((n_p, n_t, n_axles), dtype=bool)
        self.compression = np.zeros((n_p, n_t, n_axles))
        self.vehicle_displacements = np.zeros((n_p, n_t, n_v))
        self.vehicle_velocities = np.zeros((n_p, n_t, n_v))
        self.road_heights = c.road_at(c.road.heights)
        v = c.tables
        self.vehicle_displacements[:, t0] = state.vehicle[0].T
        self.vehicle_velocities[:, t0] = state.vehicle[1].T
        self.contact_forces[:, t0] = (start_forces(c, state) * state.contact).T
        self.in_contact[:, t0] = state.contact.T != 0.0
        if v.dynamic:
            self.compression[:, t0] = v.P / v.kt + self.road_heights[:, t0] - state.vehicle[0][v.dof].T
        b = c.basis
        if not b.complete:
            self.residual = (Residual(c, b.residual_moments, state, t0), Residual(c, b.residual_deflections, state, t0),
                             Residual(c, b.residual_shears, state, t0))

    def add(self, row: int, n: int, out) -> None:
        b = self.c.basis
        rows = slice(row, row + n)
        forces = out.forces[:n]                                              # (n, n_axles, n_p)
        k = max(0, min(n, self.c.first_coupled + 1 - row))                  # rows before it: the bridge is at rest
        if k < n:                                                           # kept modes, straight into the histories
            first, last = row + k, row + n
            for p in range(self.moments.shape[0]):
                eta = out.eta[k:n, :, p]                                    # (n - k, n_modes)
                np.matmul(eta, b.moment_modes.T, out=self.moments[p, first:last])
                np.matmul(eta, b.deflection_modes.T, out=self.deflection[p, first:last])
                np.matmul(eta, b.shear_modes.T, out=self.shears[p, first:last])
            if not b.complete:
                self.residual[0].add(out, k, n, self.moments, first)
                self.residual[1].add(out, k, n, self.deflection, first)
                self.residual[2].add(out, k, n, self.shears, first)
        self.contact_forces[:, rows] = forces.transpose(2, 0, 1)
        if self.c.tables.dynamic:
            self.in_contact[:, rows] = out.contact[:n].transpose(2, 0, 1) != 0.0
            self.compression[:, rows] = out.compression[:n].transpose(2, 0, 1)
        self.vehicle_displacements[:, rows] = out.vehicle[:n].transpose(2, 0, 1)
        self.vehicle_velocities[:, rows] = out.vehicle_rate[:n].transpose(2, 0, 1)


@njit(cache=True, nogil=True, _nrt=False)
def history_extremes(values, first, high, low):
    """``high``/``low`` (n_p, n_nodes) ← the largest / smallest of ``values`` (n_p, n_t, n_nodes) over the time
    rows ``first ..``, and 0 as well when ``first > 0`` (the bridge at rest before it): ``values[:, first:]``'s
    ``max(axis=1)``/``min(axis=1)`` (with 0), in one pass; a NaN propagates (:mod:`engine.minmax`)."""
    n_p, n_t, n_nodes = values.shape
    for p in range(n_p):
        start = first
        if first > 0:
            for node in range(n_nodes):
                high[p, node] = 0.0
                low[p, node] = 0.0
        else:
            for node in range(n_nodes):
                high[p, node] = values[p, 0, node]
                low[p, node] = values[p, 0, node]
            start = 1
        for t in range(start, n_t):
            for node in range(n_nodes):
                v = values[p, t, node]
                high[p, node] = maximum(high[p, node], v)
                low[p, node] = minimum(low[p, node], v)


class MomentEnvelope:
    """Reducer keeping, per profile and node, the largest and smallest total moment (N·m) over the
    crossing (the bridge at rest counts as 0), and optionally the smallest nodal displacement (m)
    and the smallest tyre force (N). After :func:`engine.march.march`: ``moment_max``, ``moment_min``,
    ``deflection_min`` (n_p, n_nodes) and ``contact_min`` (n_p, n_axles).

    The total at a node and step — kept modes plus residual — is formed step by step (two BLAS
    products and one compiled pass, :func:`_envelope_block`), compared and never stored. The comparisons
    assume finite totals (:func:`engine.minmax.max_of_finite`, which may drop a NaN): a NaN or inf that
    arises in a step stays in the march's states to its end, so checking the extremes together with the
    last step's totals, :attr:`last_totals`, finds every non-finite value.

    ``scales`` (n_scaled, n_ref), optional, adds roads that are the first ``n_ref`` profiles scaled:
    bilateral contact makes the response affine in the road, so the total moment of road
    ``s·r_p`` is ``M_0 + s (M_p − M_0)`` with ``M_0`` that of a smooth road, which must be the
    march's last profile. Their extremes are ``scaled_max``/``scaled_min`` (n_scaled, n_ref, n_nodes).

    ``shear_nodes`` (node indices), optional, also keeps the largest and smallest total shear force
    (N, :attr:`engine.bridge.BridgeModel.shear_matrix`'s sign) at those nodes only — the sections next
    to the supports need a few of them, not all: ``shear_max``/``shear_min`` (n_p, n_shear) and, with
    ``scales``, ``scaled_shear_max``/``scaled_shear_min`` (n_scaled, n_ref, n_shear).
    """

    histories = False

    def __init__(self, deflections: bool = False, contact: bool = False, scales: np.ndarray | None = None,
                 shear_nodes: np.ndarray | None = None) -> None:
        self.deflections = deflections
        self.contact = contact
        self.scales = np.zeros((0, 0)) if scales is None else np.ascontiguousarray(scales, dtype=float)
        self.shear_nodes = np.zeros(0, dtype=np.int64) if shear_nodes is None else np.asarray(shear_nodes, dtype=np.int64)

    def start(self, c: Crossing, state, t0: int) -> None:
        n_p, n_nodes = state.contact.shape[1], c.basis.model.n_nodes
        self.c = c
        self._contact_low = start_forces(c, state) * state.contact
        n_scaled, n_ref = self.scales.shape
        if n_scaled and n_ref >= n_p:
            raise ValueError("MomentEnvelope: scaled roads need the smooth road as the march's last profile")
        b, n_axles, n_shear = c.basis, len(c.tables.P), len(self.shear_nodes)
        # the moments at every node and the shears at the shear nodes are one quantity (rows n_nodes ..): one pass
        # and its two products per step for both (measured: a separate pass for four shear nodes cost half as much
        # as the 61 nodes' moments, mostly in its calls and loops' set-up)
        rows = n_nodes + n_shear
        high, low = np.zeros((rows, n_p)), np.zeros((rows, n_p))
        scaled_high, scaled_low = np.zeros((n_scaled, rows, n_ref)), np.zeros((n_scaled, rows, n_ref))
        self._high, self._shear_high, self._low, self._shear_low = high[:n_nodes], high[n_nodes:], low[:n_nodes], low[n_nodes:]
        self._scaled_high, self._scaled_shear_high = scaled_high[:, :n_nodes], scaled_high[:, n_nodes:]
        self._scaled_low, self._scaled_shear_low = scaled_low[:, :n_nodes], scaled_low[:, n_nodes:]
        modes = np.ascontiguousarray(np.vstack([b.moment_modes, b.shear_modes[self.shear_nodes]]))
        table = None if b.complete else np.ascontiguousarray(
            np.hstack([b.residual_moments, b.residual_shears[:, self.shear_nodes]]))
        # (modes, high, low, residual, scales, scaled high, scaled low, buffers) of every quantity kept
        self._quantities = [(modes, high, low, self._residual(c, table, rows, state, t0), self.scales, scaled_high,
                             scaled_low)]
        self._deflection_high, self._deflection_low = np.zeros((n_nodes, n_p)), np.zeros((n_nodes, n_p))
        if self.deflections:
            self._quantities.append((np.ascontiguousarray(b.deflection_modes), self._deflection_high,
                                     self._deflection_low, self._residual(c, b.residual_deflections, n_nodes, state, t0),
                                     np.zeros((0, 0)), scaled_high, scaled_low))
        self._quantities = [q + (envelope_buffers(n_axles, q[0].shape[0], n_p),) for q in self._quantities]

    def _residual(self, c: Crossing, table: np.ndarray | None, n_out: int, state, t0: int) -> Residual:
        """The residual of one quantity (``table`` (2·n_nodes, n_out)); without residual modes empty tables, never read."""
        if not c.basis.complete:
            return Residual(c, table, state, t0)
        none = Residual.__new__(Residual)
        none.table, none.coef = np.zeros((0, n_out)), np.zeros(19)
        none.state, none.lines = np.zeros((3, n_out, state.contact.shape[1])), np.zeros((len(c.tables.P), n_out))
        return none

    def add(self, row: int, n: int, out) -> None:
        b = self.c.basis
        if self.contact:
            np.minimum(self._contact_low, out.forces[:n].min(axis=0), out=self._contact_low)
        k = max(0, min(n, self.c.first_coupled + 1 - row))                  # rows before it: the bridge is at rest
        if k == n:
            return
        for modes, high, low, residual, scales, scaled_high, scaled_low, buffers in self._quantities:
            _envelope_block(out.eta, k, n, modes, not b.complete, out.elements, out.shapes, residual.table,
                            out.loads, residual.coef, residual.state, residual.lines, high, low, scales, scaled_high,
                            scaled_low, buffers)

    @property
    def moment_max(self) -> np.ndarray:
        return self._high.T

    @property
    def last_totals(self) -> list[np.ndarray]:
        """The totals of the march's last step, one (n_nodes, n_c) array per quantity kept (moments and shears,
        deflections): not finite if any step of the crossing had a NaN or inf in the bridge's response, which stays in
        the march's states (see the class docstring)."""
        return [quantity[-1].modal for quantity in self._quantities]

    @property
    def moment_min(self) -> np.ndarray:
        return self._low.T

    @property
    def deflection_min(self) -> np.ndarray:
        return self._deflection_low.T

    @property
    def contact_min(self) -> np.ndarray:
        return self._contact_low.T

    @property
    def shear_max(self) -> np.ndarray:
        return self._shear_high.T

    @property
    def shear_min(self) -> np.ndarray:
        return self._shear_low.T

    @property
    def scaled_shear_max(self) -> np.ndarray:
        return self._scaled_shear_high.transpose(0, 2, 1)

    @property
    def scaled_shear_min(self) -> np.ndarray:
        return self._scaled_shear_low.transpose(0, 2, 1)

    @property
    def scaled_max(self) -> np.ndarray:
        return self._scaled_high.transpose(0, 2, 1)

    @property
    def scaled_min(self) -> np.ndarray:
        return self._scaled_low.transpose(0, 2, 1)


EnvelopeBuffers = namedtuple("EnvelopeBuffers", "weights lines modal residual")
"""Scratch of :func:`_envelope_block` for one quantity (profile index last): ``weights`` (n_nodes·2·n_axles,: a
step's (n_nodes, 2·n_loaded) matrix is its start) and ``lines`` (n_axles, n_nodes) the residual's influence
coefficients, ``modal`` and ``residual`` (n_nodes, n_c) the kept modes' response and the residual's static load
at every node."""


def envelope_buffers(n_axles: int, n_nodes: int, n_p: int) -> EnvelopeBuffers:
    """Zeroed :data:`EnvelopeBuffers` with the march's padded profile columns
    (:func:`engine.march.padded_columns`: a profile's moments do not depend on its batch)."""
    n_c = padded_columns(n_p)
    return EnvelopeBuffers(np.zeros(n_nodes * 2 * n_axles), np.zeros((n_axles, n_nodes)), np.zeros((n_nodes, n_c)),
                           np.zeros((n_nodes, n_c)))


@njit(cache=True, nogil=True, fastmath=FAST_MATH)     # with reference counting: np.dot returns its output
def _envelope_block(eta, k, n, modes, has_residual, elements, shapes, table, step_loads, coef, state, lines0, high,
                    low, scales, scaled_high, scaled_low, buffers):
    """``high``/``low`` (n_nodes, n_p) ← max/min over rows ``k .. n-1`` of the block of the nodal total
    ``modes @ η`` (``modes`` (n_nodes, n_modes) C array, ``η`` = ``eta`` (B, n_modes, n_c), ``step_loads`` the
    block's :data:`engine.kernel.Outputs` ``loads`` (B, 2 n_axles, n_c): axle i's θ-point force and start load in
    rows 2i and 2i + 1, zero past the n_p profiles) plus, with
    ``has_residual``, the residual (the step of :class:`Residual`; ``lines0`` the lines at row k's start,
    left at the last row's end). For every row c of ``scales`` (n_scaled, n_ref):
    ``scaled_high/low[c]`` (n_nodes, n_ref) ← the same of ``m0 + s (value − m0)``, ``m0`` the last
    profile's total (see :class:`MomentEnvelope`). ``buffers``: :func:`envelope_buffers`.

    A step is two matrix products by BLAS — the kept modes' response ``modes @ η_t`` and the
    residual's static load ``S = W_t @ [F_θ; L]`` (``W_t``'s columns ``−lines_i`` and ``−w0 (lines⁰_i − lines_i)``,
    the influence lines of :class:`Residual` at the step's end and start, for the axles from the first to
    the last one on the deck at the step's start or end: the others' columns are zero) — and one pass over
    nodes and profiles for the residual's state, the total and its extremes (measured: 1.2–1.3× faster than
    sums over modes and axles node by node, whose short loops set the pace).
    """
    w0, k1, tau = coef[0], coef[2], coef[3]
    c0, c1, c2 = coef[4], coef[5], coef[6]
    # the residual's step s' = L0 x + L1 s with x = k1 (S + τ c·s), as one map s' = b S + M s (the same
    # recurrence in 15 operations per node and profile instead of 21: this pass runs at the core's peak)
    b0, b1, b2 = coef[7] * k1, coef[8] * k1, coef[9] * k1
    m00, m01, m02 = coef[10] + b0 * tau * c0, coef[11] + b0 * tau * c1, coef[12] + b0 * tau * c2
    m10, m11, m12 = coef[13] + b1 * tau * c0, coef[14] + b1 * tau * c1, coef[15] + b1 * tau * c2
    m20, m21, m22 = coef[16] + b2 * tau * c0, coef[17] + b2 * tau * c1, coef[18] + b2 * tau * c2
    weights, lines, modal, residual = buffers
    n_nodes, n_p = high.shape
    n_axles = step_loads.shape[1] // 2
    n_scaled, n_ref = scales.shape
    for t in range(k, n):
        np.dot(modes, eta[t], modal)                                 # the kept modes' response
        if has_residual:
            kernel.residual_lines(table, elements[t], shapes[t], lines)
            first, last = _loaded_axles(elements[t], lines0)
            if last < first:                                         # no axle on the deck: S = 0
                for node in range(n_nodes):
                    for p in range(n_p):
                        residual[node, p] = 0.0
            else:
                columns = 2 * (last - first + 1)
                w = weights[:n_nodes * columns].reshape((n_nodes, columns))
                for node in range(n_nodes):
                    for i in range(first, last + 1):
                        end = lines[i, node]
                        w[node, 2 * (i - first)] = -end
                        w[node, 2 * (i - first) + 1] = -(w0 * (lines0[i, node] - end))
                np.dot(w, step_loads[t, 2 * first:2 * last + 2], residual)   # the residual's static load S
            for node in range(n_nodes):
                u_, v_, a_, load, total = state[0, node], state[1, node], state[2, node], residual[node], modal[node]
                hi, lo = high[node], low[node]
                for p in range(n_p):
                    u, v, a, S = u_[p], v_[p], a_[p], load[p]
                    u1 = b0 * S + m00 * u + m01 * v + m02 * a
                    v_[p] = b1 * S + m10 * u + m11 * v + m12 * a
                    a_[p] = b2 * S + m20 * u + m21 * v + m22 * a
                    u_[p] = u1
                    value = total[p] + u1
                    total[p] = value
                    hi[p] = max_of_finite(hi[p], value)
                    lo[p] = min_of_finite(lo[p], value)
                _scaled_extremes(total, n_p, scales, scaled_high, scaled_low, node)   # while the node's row is in cache
            for i in range(n_axles):
                for node in range(n_nodes):
                    lines0[i, node] = lines[i, node]
        else:
            for node in range(n_nodes):
                total, hi, lo = modal[node], high[node], low[node]
                for p in range(n_p):
                    hi[p] = max_of_finite(hi[p], total[p])
                    lo[p] = min_of_finite(lo[p], total[p])
                _scaled_extremes(total, n_p, scales, scaled_high, scaled_low, node)


@njit(cache=True, inline="always")
def _loaded_axles(elements, lines0):
    """The first and the last axle on the deck at the step's end (an element) or start (a line not zero);
    ``last < first`` when none is."""
    first, last = elements.shape[0], -1
    for i in range(elements.shape[0]):
        on = elements[i] >= 0
        if not on:
            for node in range(lines0.shape[1]):
                if lines0[i, node] != 0.0:
                    on = True
                    break
        if on:
            first, last = min(first, i), i
    return first, last


@njit(cache=True, fastmath=FAST_MATH, inline="always")
def _scaled_extremes(total, n_p, scales, scaled_high, scaled_low, node):
    """``scaled_high/low[c, node]`` ← max/min with ``m0 + s (total − m0)`` for every row ``s`` of ``scales``,
    ``m0 = total[n_p - 1]`` the last profile's total at the node (see :class:`MomentEnvelope`)."""
    n_scaled, n_ref = scales.shape
    if n_scaled == 0:
        return
    m0 = total[n_p - 1]
    for c in range(n_scaled):
        s, h, lo = scales[c], scaled_high[c, node], scaled_low[c, node]
        for p in range(n_ref):
            value = m0 + s[p] * (total[p] - m0)
            h[p] = max_of_finite(h[p], value)
            lo[p] = min_of_finite(lo[p], value)
