"""The compiled time-stepping kernel of the coupled vehicle–bridge equations (numba).

:func:`coupled_step` is one step, from t_n to t_{n+1}, of the scheme of :mod:`engine.integrators`
(Wilson-θ or Newmark) for a range of road profiles, as it would be written on paper. Symbols (SI units,
upward positive, tyre forces positive in compression):

* bridge: kept modes ``m`` with state ``s_b = (η, η̇, η̈)``, ``D_m = ω_m² + A_M + A_C c_m``
  (``c_m = α + β ω_m²``), kept mode shapes under axle ``i`` at the step's start ``ψ_i⁰`` and
  end ``ψ_i`` (1/√kg);
* vehicle: DOFs ``d`` with state ``s_v = (y, ẏ, ÿ)``; axle ``i`` has the DOF ``d_i``, tyre stiffness
  ``K_t``, damping ``C_t``, ``h = K_t + A_C C_t`` and static load ``P`` (a moving-force vehicle has
  no DOF: its axles always press with ``P``);
* road force of a tyre ``q = K_t r + C_t ṙ`` (``r`` road height, ``ṙ = u_i dr/dx`` with ``u_i`` the axle's
  signed velocity along x: negative for a vehicle driving right to left);
* ``m·s = m0 u + m1 v + m2 a`` and ``c·s = c0 u + c1 v + c2 a`` are the scheme's combinations of a
  state; ``x`` is the displacement at the scheme's θ-point (the step's end for Newmark).

The step:

1. The deck's free θ-displacement, without the tyre forces except the part of their load
   that the scheme keeps at the step's start position (weight ``w0``):
   ``x_s = [m·s_b + c_m (c·s_b) − w0 Σ_i (ψ_i⁰ − ψ_i)(P_i + q_i⁰)] / D``.
2. The vehicle's free θ-displacement ``x_f = Q s_v`` (``Q = S⁻¹ [M_v m + C_v' c]``, ``S`` the
   vehicle's effective stiffness without its tyres, :mod:`engine.coupling`).
3. The θ-point tyre forces ``F = P + ΔF`` from the tyre law
   ``F_i = P_i + q_i^θ + h_i (ψ_iᵀx_b − x_{d_i}) − C_t,i (ψ_iᵀ(c·s_b) − (c·s_v)_{d_i}) − K_t,i Σ_j R_ij F_j``
   with ``x_b = x_s − D⁻¹ Σ_j ψ_j F_j`` and ``x_v = x_f + R_v ΔF``: a small system ``A ΔF = b`` for the
   dynamic part, ``A = I + H (G + V) + K_t R`` (``G = ψᵀ D⁻¹ ψ``, ``V = EᵀS⁻¹E`` the vehicle's
   compliance at its axles, ``R`` the residual flexibility between the axles, :mod:`engine.modal`),
   ``b = q^θ + H (ψᵀx_s − x_f) − C_t (ψᵀ(c·s_b) − c·s_v) − H G P − K_t R P`` — so that a vehicle at
   rest on a smooth road stays exactly at rest.
4. ``x_b``, ``x_v`` and the new states ``s ← L0 x + L1 s``.
5. The tyre forces at the step's end ``F' = P + q + K_t (w − y_d) + C_t (ẇ − ẏ_d)``, the deck under
   the tyres being ``w = ψᵀη − R F'`` (a second small system when there is a residual), and the
   tyre compressions ``δ = P/K_t + r + w − y_d`` (m).

What does not depend on the profile (ψ, ``G``, ``R``, ``A⁻¹`` …) is formed once per step by
:func:`step_geometry`; :func:`advance` marches a block of steps for every profile, :func:`advance_one` for a
single profile with bilateral tyres.

Unilateral contact: a tyre whose end-of-step force would be negative, or whose wheel is above
the surface (``δ < 0``), is out of contact for the step: it carries nothing (``F = 0``: the deck
loses the axle's load and the axle feels ``−P``, its weight) and its spring and damper leave the
step. A profile's step is repeated until its contact set is the one its own forces and gaps
give, at most :data:`MAX_CONTACT_ITERATIONS` times (a step that does not settle is counted).

Only :func:`advance` and :func:`advance_one` (and the reducers' residual step) release the interpreter
lock: a thread that runs compiled code must win the lock back on return, so short calls keep it (the
explorer streams scenes from other threads meanwhile).

Arrays hold the profile index last and contiguous and every inner loop runs over profiles, so
a batch of profiles is computed in SIMD lanes. Tuples of arrays are unpacked once per call and
there are no slice assignments: in numba both cost far more than the arithmetic of a step.
:func:`advance` and :func:`advance_one` are compiled without numba's reference counting (``_nrt=False``,
a numba target option): every array the kernel uses is allocated by the caller (:func:`step_buffers`,
:func:`geometry_buffers`) and outlives the call, so counting references — two atomic
operations for every array passed to every function, several hundred per step — would only
cost time (measured: half of a one-profile step).
Sums may be fused into multiply-adds (:data:`FAST_MATH`), never reordered: a profile gets the
same arithmetic whatever the batch, so results do not depend on how profiles are batched.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, uint64

from .minmax import maximum, minimum

MAX_CONTACT_ITERATIONS = 12
FAST_MATH = {"contract"}   # fused multiply-adds only: no reordering, NaN and inf keep their meaning

Scheme = namedtuple("Scheme", "A_M A_C m c w0 w1 L0 L1")
"""The integrator's coefficients (:class:`engine.integrators.Integrator`): floats, ``m``, ``c``, ``L0`` (3,), ``L1`` (3, 3)."""

Deck = namedtuple("Deck", "length element_length inv_D modal_damping dof_modes residual_flexibility "
                          "residual_moments residual_deflections has_residual")
"""Bridge tables: length and element length (m), ``1/D`` and ``c_m`` (1/s) per kept mode, and the
:class:`engine.modal.ModalBasis` tables over all nodal DOFs."""

Axles = namedtuple("Axles", "P kt ct h dof Q Rv V load has_load")
"""Per axle ``P`` (N), ``kt`` (N/m), ``ct`` (N·s/m), ``h = kt + A_C ct``, vehicle ``dof``; the vehicle's
``Q`` (n_v, 3 n_v), ``Rv = S⁻¹E`` (n_v, n_axles) and ``V = EᵀS⁻¹E`` (n_axles, n_axles); ``load`` (n_v,)
``S⁻¹ f`` of a constant external load ``f`` on the vehicle (the pitch moments of braking or
accelerating, m and rad) and ``has_load`` whether it is not zero. A moving force has no vehicle DOF and
an empty ``dof``."""

Path = namedtuple("Path", "X road_index road_weight velocities first_coupled")
"""Axle positions ``X`` (n_t, n_axles) in m, road interpolation (interval, weight) per step and axle,
every axle's signed velocity along x at every step ``velocities`` (n_t, n_axles) in m/s (negative for a
vehicle driving right to left; the axles of one vehicle share it) and the first step that has an axle
on the deck at its start or end."""

State = namedtuple("State", "bridge vehicle contact q")
"""At the current step, profile index last: ``bridge`` (3, n_modes, n_p) = (η, η̇, η̈); ``vehicle``
(3, n_v, n_p); ``contact`` (n_axles, n_p), 1.0 in contact; ``q`` (n_axles, n_p) road forces (N)."""

Outputs = namedtuple("Outputs", "eta eta_rate forces theta_forces start_loads vehicle vehicle_rate contact "
                                "compression road deck elements shapes unsettled loads")
"""One entry per step end of a block of B steps, profile index last: ``eta``, ``eta_rate`` (B, n_modes, n_c);
``forces`` (N), ``contact``, ``compression`` (m), ``road`` (m), ``deck`` (deck displacement under the tyre, m)
(B, n_axles, n_p); ``loads`` (B, 2 n_axles, n_c): the θ-point tyre forces ``theta_forces`` (N) and the loads
kept at the step's start position ``start_loads`` (N, ``P + q⁰`` in contact) are its even and odd rows (views,
(B, n_axles, n_c): an axle's two loads side by side). ``n_c ≥ n_p``: without histories the columns are padded
(:func:`engine.march.padded_columns`) and those past the profiles stay zero, so that a step's ``eta[t]`` and
``loads[t]`` are the padded operands of the envelope's matrix products; ``vehicle``, ``vehicle_rate``
(B, n_v, n_p); the element under each axle ``elements`` (B, n_axles; -1 off the deck) and its
Hermite values ``shapes`` (B, n_axles, 4), from which the residual influence lines follow
(:func:`residual_lines`); ``unsettled`` (n_p,) a count. Rows of steps before the first coupled
one hold the vehicle's outputs and its tyre loads, not the bridge's (``eta``, ``eta_rate``, ``elements``,
``shapes``: the bridge is at rest; the reducers do not read those rows); without histories ``eta_rate``, ``vehicle``, ``vehicle_rate``,
``contact``, ``compression``, ``road`` and ``deck`` are not written (they have no rows)."""


Geometry = namedtuple("Geometry", "element shape psi psi0 G R A A_inv B1 B1_inv correction load_shape vehicle_static "
                                  "pairs")
"""What a step shares between all profiles (:func:`step_geometry`); ``pairs`` (n_axles (n_axles + 1) / 2, 2) the
axle pairs (i, j ≥ i) of the upper triangle of ``G``, row by row."""

Work = namedtuple("Work", "xs zb proj_x proj_z b F xf zv F1 delta r1 q1 w_deck lifted column loads "
                          "contact_column system ever_off")
"""Scratch and end-of-step results of :func:`coupled_step`, profile index last; ``lifted`` (n_p,) 1.0 for a
profile with a tyre out of contact; ``column``, ``contact_column``, ``ever_off`` (n_axles,) and ``system``
(n_axles, n_axles) for the small systems solved one profile at a time. The kernel allocates nothing:
every buffer comes from here or :data:`Geometry`."""


@njit(cache=True, fastmath=FAST_MATH)
def shapes_under_axles(x_row, deck, element, shape, psi):
    """Element, Hermite values N(ξ) and kept-mode shapes ψ = Φᵀ N under every axle at ``x_row`` (m).

    Off the deck (x < 0 or x > L): element -1, N = 0, ψ = 0.
    """
    length, le, dof_modes = deck.length, deck.element_length, deck.dof_modes
    n_el = dof_modes.shape[0] // 2 - 1
    for i in range(x_row.shape[0]):
        x = x_row[i]
        for mode in range(psi.shape[1]):
            psi[i, mode] = 0.0
        for d in range(4):
            shape[i, d] = 0.0
        element[i] = -1
        if x < 0.0 or x > length:
            continue
        el = min(max(int(np.floor(x / le)), 0), n_el - 1)
        xi = min(max(x / le - el, 0.0), 1.0)
        xi2 = xi * xi
        xi3 = xi2 * xi
        element[i] = el
        shape[i, 0] = 1.0 - 3.0 * xi2 + 2.0 * xi3
        shape[i, 1] = le * (xi - 2.0 * xi2 + xi3)
        shape[i, 2] = 3.0 * xi2 - 2.0 * xi3
        shape[i, 3] = le * (xi3 - xi2)
        row = uint64(2 * el)             # unsigned: no negative-index check in the loop below
        r0, r1, r2, r3 = dof_modes[row], dof_modes[row + uint64(1)], dof_modes[row + uint64(2)], dof_modes[row + uint64(3)]
        s0, s1, s2, s3 = shape[i, 0], shape[i, 1], shape[i, 2], shape[i, 3]
        for mode in range(psi.shape[1]):
            psi[i, mode] = s0 * r0[mode] + s1 * r1[mode] + s2 * r2[mode] + s3 * r3[mode]


@njit(cache=True, fastmath=FAST_MATH)
def residual_lines(table, element, shape, out):
    """``out[i, node] = Σ_d N_i,d · table[dof_d, node]``: a residual influence line per axle (zero off the deck)."""
    n_nodes = table.shape[1]
    for i in range(element.shape[0]):
        line = out[i]
        if element[i] < 0:
            for node in range(n_nodes):
                line[node] = 0.0
            continue
        row = uint64(2 * element[i])     # unsigned: no negative-index check in the loop below
        r0, r1, r2, r3 = table[row], table[row + uint64(1)], table[row + uint64(2)], table[row + uint64(3)]
        s0, s1, s2, s3 = shape[i, 0], shape[i, 1], shape[i, 2], shape[i, 3]
        for node in range(n_nodes):
            line[node] = s0 * r0[node] + s1 * r1[node] + s2 * r2[node] + s3 * r3[node]


@njit(cache=True, fastmath=FAST_MATH, inline="always")
def _static_line(table, x_row, P, length, le, line):
    """``line[node] = −Σ_i P_i Σ_d N_d(ξ_i) table[dof_d, node]`` for the axles of ``x_row`` (m) on the deck
    (zero when none is); returns whether an axle is on the deck."""
    n_el = table.shape[0] // 2 - 1
    n_nodes = table.shape[1]
    for node in range(n_nodes):
        line[node] = 0.0
    loaded = False
    for i in range(x_row.shape[0]):
        x = x_row[i]
        if x < 0.0 or x > length:
            continue
        loaded = True
        el = min(max(int(np.floor(x / le)), 0), n_el - 1)
        xi = min(max(x / le - el, 0.0), 1.0)
        xi2 = xi * xi
        xi3 = xi2 * xi
        w = -P[i]
        s0, s1 = w * (1.0 - 3.0 * xi2 + 2.0 * xi3), w * le * (xi - 2.0 * xi2 + xi3)
        s2, s3 = w * (3.0 * xi2 - 2.0 * xi3), w * le * (xi3 - xi2)
        row = uint64(2 * el)
        r0, r1, r2, r3 = table[row], table[row + uint64(1)], table[row + uint64(2)], table[row + uint64(3)]
        for node in range(n_nodes):
            line[node] += s0 * r0[node] + s1 * r1[node] + s2 * r2[node] + s3 * r3[node]
    return loaded


@njit(cache=True, fastmath=FAST_MATH, _nrt=False)
def static_moments(table, X, P, length, le, out, line):
    """``out[t, node] = −Σ_i P_i Σ_d N_d(ξ_i) table[dof_d, node]``: nodal values of the static axle loads
    ``P`` (N, downward) standing at positions ``X[t]`` (m); ``table`` (2·n_nodes, n_nodes) is the response
    to unit upward nodal forces (:attr:`engine.bridge.BridgeModel.moment_flexibility`, expanded). Rows
    with no axle on the deck are not written: ``out`` must come zeroed. ``line`` (n_nodes,) is scratch."""
    for t in range(X.shape[0]):
        if _static_line(table, X[t], P, length, le, line):
            for node in range(line.shape[0]):
                out[t, node] = line[node]


@njit(cache=True, fastmath=FAST_MATH, _nrt=False)
def static_extremes(table, front, offsets, P, length, le, nodes, largest, smallest, best_max, best_min, work):
    """Over the front-axle positions ``front`` (m; axle i at ``front − offsets[i]``): ``largest``/``smallest``
    (n_nodes,) ← the largest / smallest static nodal value of :func:`static_moments` (0 with no axle on the
    deck), and ``best_max``/``best_min`` (len(nodes),) ← the first position of the largest / smallest value
    at each of ``nodes``. The same values as :func:`static_moments`, never stored. ``work`` is scratch of
    n_nodes + n_axles + 2·len(nodes) values."""
    n_nodes, n_axles, n_best = table.shape[1], offsets.shape[0], nodes.shape[0]
    line, x_row = work[:n_nodes], work[n_nodes:n_nodes + n_axles]
    at_max, at_min = work[n_nodes + n_axles:n_nodes + n_axles + n_best], work[n_nodes + n_axles + n_best:]
    for t in range(front.shape[0]):
        for i in range(n_axles):
            x_row[i] = front[t] - offsets[i]
        _static_line(table, x_row, P, length, le, line)
        if t == 0:
            for node in range(n_nodes):
                largest[node] = line[node]
                smallest[node] = line[node]
            for k in range(nodes.shape[0]):
                at_max[k] = at_min[k] = line[nodes[k]]
                best_max[k] = best_min[k] = front[0]
            continue
        for node in range(n_nodes):
            largest[node] = maximum(largest[node], line[node])
            smallest[node] = minimum(smallest[node], line[node])
        for k in range(nodes.shape[0]):       # strict: the first position of the extreme stays, as argmax
            value = line[nodes[k]]
            if value > at_max[k]:
                at_max[k], best_max[k] = value, front[t]
            if value < at_min[k]:
                at_min[k], best_min[k] = value, front[t]


@njit(cache=True)
def _invert(A, out, M):
    """``out = A⁻¹`` by Gauss–Jordan elimination without pivoting (``A`` has positive leading minors);
    ``M`` is scratch of A's shape."""
    k = A.shape[0]
    for i in range(k):
        for j in range(k):
            M[i, j] = A[i, j]
    for i in range(k):
        for j in range(k):
            out[i, j] = 1.0 if i == j else 0.0
    for col in range(k):
        pivot = 1.0 / M[col, col]
        for j in range(k):
            M[col, j] *= pivot
            out[col, j] *= pivot
        for row in range(k):
            f = M[row, col]
            if row != col and f != 0.0:
                for j in range(k):
                    M[row, j] -= f * M[col, j]
                    out[row, j] -= f * out[col, j]


@njit(cache=True)
def _solve_in_contact(A, b, on, out, M):
    """``A_SS F_S = b_S`` over the tyres in contact (``on`` 1.0) and ``F = 0`` for the others, into ``out``
    (which may be ``b``); ``M`` is scratch of A's shape.

    Gaussian elimination without pivoting: ``A`` is the identity plus a positive diagonal times a
    symmetric positive semi-definite matrix, so its leading principal minors are positive.
    """
    k = b.shape[0]
    r = out                             # the right-hand side is eliminated in place
    for i in range(k):
        r[i] = b[i] * on[i]
        for j in range(k):
            M[i, j] = A[i, j] * on[i] * on[j] + (1.0 - on[i] if i == j else 0.0)
    for col in range(k):
        for row in range(col + 1, k):
            f = M[row, col] / M[col, col]
            if f != 0.0:
                for j in range(col, k):
                    M[row, j] -= f * M[col, j]
                r[row] -= f * r[col]
    for row in range(k - 1, -1, -1):
        s = r[row]
        for j in range(row + 1, k):
            s -= M[row, j] * out[j]
        out[row] = s / M[row, row]


@njit(cache=True, fastmath=FAST_MATH)
def step_geometry(x_next, scheme, deck, axles, g):
    """The step's geometry shared by all profiles, into ``g`` (:data:`Geometry`).

    Shapes ψ under the axles at the step's end ``x_next`` (m; ``psi0`` must hold those of the
    step's start), ``G = ψᵀD⁻¹ψ``, the residual flexibility ``R`` between axles,
    ``A = I + H(G + V) + K_t R``, ``B1 = I + K_t R``, their inverses, the load-position correction
    ``−w0 (ψ⁰ − ψ)/D`` and ``−ψ/D`` (stored transposed: (n_axles, n_modes), a row per axle), and ``H G P + K_t R P`` per axle (what the
    static loads take from the tyre law through the deck).
    """
    P, kt, ct, h, dof, Q, Rv, V, _, _ = axles
    element, shape, psi, psi0, G, R, A, A_inv, B1, B1_inv, correction, load_shape, vehicle_static, pairs = g
    w0 = scheme.w0
    length, le, inv_D, modal_damping, dof_modes, residual_flexibility, _, _, has_residual = deck
    n_axles = P.shape[0]
    n_modes = psi.shape[1]
    shapes_under_axles(x_next, deck, element, shape, psi)
    for i in range(n_axles):
        for mode in range(n_modes):
            correction[i, mode] = -w0 * (psi0[i, mode] - psi[i, mode]) * inv_D[mode]
            load_shape[i, mode] = -inv_D[mode] * psi[i, mode]
    _weighted_gram(psi, inv_D, pairs, G)
    for i in range(n_axles):
        for j in range(n_axles):
            r = 0.0
            if has_residual and element[i] >= 0 and element[j] >= 0:
                ri, rj = uint64(2 * element[i]), uint64(2 * element[j])
                for d in range(4):
                    row = residual_flexibility[ri + uint64(d)]
                    r += shape[i, d] * (row[rj] * shape[j, 0] + row[rj + uint64(1)] * shape[j, 1]
                                        + row[rj + uint64(2)] * shape[j, 2] + row[rj + uint64(3)] * shape[j, 3])
            R[i, j] = r
    if dof.shape[0] > 0:
        for i in range(n_axles):
            vehicle_static[i] = 0.0
            for j in range(n_axles):
                A[i, j] = (1.0 if i == j else 0.0) + h[i] * (G[i, j] + V[i, j]) + kt[i] * R[i, j]
                B1[i, j] = (1.0 if i == j else 0.0) + kt[i] * R[i, j]
                vehicle_static[i] += (h[i] * G[i, j] + kt[i] * R[i, j]) * P[j]
        _invert(A, A_inv, G)              # G (no longer needed) is the scratch
        if has_residual:                  # without a residual B1 = I, and the step never reads B1⁻¹
            _invert(B1, B1_inv, G)


@njit(cache=True, fastmath=FAST_MATH, inline="always")
def _weighted_gram(psi, weight, pairs, G):
    """``G[i, j] = Σ_m ψ_im ψ_jm w_m`` over the upper triangle's ``pairs`` (i, j), mirrored: eight entries side by
    side, then four, then one at a time — independent sums, each in the order m = 0, 1, … (a sum is a chain of
    dependent multiply-adds; eight chains keep both of a core's multiply-add units busy)."""
    n_modes, n_pairs = psi.shape[1], pairs.shape[0]
    q = 0
    while q + 8 <= n_pairs:
        i0, j0, i1, j1 = pairs[q, 0], pairs[q, 1], pairs[q + 1, 0], pairs[q + 1, 1]
        i2, j2, i3, j3 = pairs[q + 2, 0], pairs[q + 2, 1], pairs[q + 3, 0], pairs[q + 3, 1]
        i4, j4, i5, j5 = pairs[q + 4, 0], pairs[q + 4, 1], pairs[q + 5, 0], pairs[q + 5, 1]
        i6, j6, i7, j7 = pairs[q + 6, 0], pairs[q + 6, 1], pairs[q + 7, 0], pairs[q + 7, 1]
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = 0.0
        for m in range(n_modes):
            w = weight[m]
            s0 += psi[i0, m] * psi[j0, m] * w
            s1 += psi[i1, m] * psi[j1, m] * w
            s2 += psi[i2, m] * psi[j2, m] * w
            s3 += psi[i3, m] * psi[j3, m] * w
            s4 += psi[i4, m] * psi[j4, m] * w
            s5 += psi[i5, m] * psi[j5, m] * w
            s6 += psi[i6, m] * psi[j6, m] * w
            s7 += psi[i7, m] * psi[j7, m] * w
        G[i0, j0], G[i1, j1], G[i2, j2], G[i3, j3] = s0, s1, s2, s3
        G[i4, j4], G[i5, j5], G[i6, j6], G[i7, j7] = s4, s5, s6, s7
        q += 8
    while q + 4 <= n_pairs:
        i0, j0, i1, j1 = pairs[q, 0], pairs[q, 1], pairs[q + 1, 0], pairs[q + 1, 1]
        i2, j2, i3, j3 = pairs[q + 2, 0], pairs[q + 2, 1], pairs[q + 3, 0], pairs[q + 3, 1]
        s0 = s1 = s2 = s3 = 0.0
        for m in range(n_modes):
            w = weight[m]
            s0 += psi[i0, m] * psi[j0, m] * w
            s1 += psi[i1, m] * psi[j1, m] * w
            s2 += psi[i2, m] * psi[j2, m] * w
            s3 += psi[i3, m] * psi[j3, m] * w
        G[i0, j0], G[i1, j1], G[i2, j2], G[i3, j3] = s0, s1, s2, s3
        q += 4
    for q in range(q, n_pairs):
        i, j = pairs[q, 0], pairs[q, 1]
        s = 0.0
        for m in range(n_modes):
            s += psi[i, m] * psi[j, m] * weight[m]
        G[i, j] = s
    for q in range(n_pairs):
        G[pairs[q, 1], pairs[q, 0]] = G[pairs[q, 0], pairs[q, 1]]


SMALL_BATCH = 8   # below this many profiles a small matrix product runs its sum innermost, else its profiles


@njit(cache=True, fastmath=FAST_MATH)
def product(A, X, Y, p0, p1, accumulate):
    """``Y[:, p] (+)= A @ X[:, p]`` for profiles ``p0 .. p1-1`` (``A`` (n, k), ``X`` (k, n_p), ``Y`` (n, n_p)).

    The same sums either way; for batches the profile loop is innermost (it vectorises), for one or
    a few profiles the sum is, four rows at a time (their sums, each a chain of dependent
    multiply-adds, then run side by side).
    """
    n, k = A.shape
    p0, p1 = uint64(p0), uint64(p1)     # unsigned profile indices: no negative-index check, the loops vectorise
    if p1 - p0 < SMALL_BATCH:
        for p in range(p0, p1):
            i = 0
            while i + 4 <= n:           # four rows side by side: four independent sums, each in order
                s0 = Y[i, p] if accumulate else 0.0
                s1 = Y[i + 1, p] if accumulate else 0.0
                s2 = Y[i + 2, p] if accumulate else 0.0
                s3 = Y[i + 3, p] if accumulate else 0.0
                for j in range(k):
                    x = X[j, p]
                    s0 += A[i, j] * x
                    s1 += A[i + 1, j] * x
                    s2 += A[i + 2, j] * x
                    s3 += A[i + 3, j] * x
                Y[i, p], Y[i + 1, p], Y[i + 2, p], Y[i + 3, p] = s0, s1, s2, s3
                i += 4
            for i in range(i, n):
                s = Y[i, p] if accumulate else 0.0
                for j in range(k):
                    s += A[i, j] * X[j, p]
                Y[i, p] = s
    else:
        if not accumulate:
            for i in range(n):
                for p in range(p0, p1):
                    Y[i, p] = 0.0
        for i in range(n):
            for j in range(k):
                a = A[i, j]
                if a != 0.0:
                    for p in range(p0, p1):
                        Y[i, p] += a * X[j, p]


@njit(cache=True, fastmath=FAST_MATH)
def accumulate_transposed(AT, X, Y, p0, p1):
    """``Y[:, p] += ATᵀ @ X[:, p]`` for profiles ``p0 .. p1-1`` (``AT`` (k, n), ``X`` (k, n_p), ``Y`` (n, n_p)): each
    ``Y[m, p]`` gets ``AT[0, m] X[0, p]``, then ``AT[1, m] X[1, p]``, … in that order — the sums of
    :func:`product` of ``AT``'s transpose — with the rows of ``AT`` contiguous, so that for one profile the
    loop over ``m`` (the modes) vectorises."""
    k, n = AT.shape
    p0, p1 = uint64(p0), uint64(p1)
    if p1 - p0 < SMALL_BATCH:
        for p in range(p0, p1):
            for j in range(k):
                x = X[j, p]
                row = AT[j]
                for m in range(n):
                    Y[m, p] += row[m] * x
    else:
        for m in range(n):
            for j in range(k):
                a = AT[j, m]
                if a != 0.0:
                    for p in range(p0, p1):
                        Y[m, p] += a * X[j, p]


@njit(cache=True, fastmath=FAST_MATH)
def product_pair(A, X1, Y1, X2, Y2, p0, p1):
    """``Y1[:, p] = A @ X1[:, p]`` and ``Y2[:, p] = A @ X2[:, p]`` (:func:`product` twice, the same sums): for one
    or a few profiles the two products run side by side, eight sums at a time — the deck's projections
    under the axles (``A = ψ``, a few rows and one column per mode) are long sums, each a chain of
    dependent multiply-adds, so twice as many chains take about the time of one product."""
    n, k = A.shape
    p0, p1 = uint64(p0), uint64(p1)
    if p1 - p0 >= SMALL_BATCH:
        product(A, X1, Y1, p0, p1, False)
        product(A, X2, Y2, p0, p1, False)
        return
    for p in range(p0, p1):
        i = 0
        while i + 4 <= n:
            a0 = a1 = a2 = a3 = b0 = b1 = b2 = b3 = 0.0
            for j in range(k):
                x, z = X1[j, p], X2[j, p]
                a0 += A[i, j] * x
                a1 += A[i + 1, j] * x
                a2 += A[i + 2, j] * x
                a3 += A[i + 3, j] * x
                b0 += A[i, j] * z
                b1 += A[i + 1, j] * z
                b2 += A[i + 2, j] * z
                b3 += A[i + 3, j] * z
            Y1[i, p], Y1[i + 1, p], Y1[i + 2, p], Y1[i + 3, p] = a0, a1, a2, a3
            Y2[i, p], Y2[i + 1, p], Y2[i + 2, p], Y2[i + 3, p] = b0, b1, b2, b3
            i += 4
        while i + 2 <= n:
            a0 = a1 = b0 = b1 = 0.0
            for j in range(k):
                x, z = X1[j, p], X2[j, p]
                a0 += A[i, j] * x
                a1 += A[i + 1, j] * x
                b0 += A[i, j] * z
                b1 += A[i + 1, j] * z
            Y1[i, p], Y1[i + 1, p], Y2[i, p], Y2[i + 1, p] = a0, a1, b0, b1
            i += 2
        if i < n:
            a0 = b0 = 0.0
            for j in range(k):
                a0 += A[i, j] * X1[j, p]
                b0 += A[i, j] * X2[j, p]
            Y1[i, p], Y2[i, p] = a0, b0


@njit(cache=True, fastmath=FAST_MATH)
def coupled_step(p0, p1, t, coupled, scheme, deck, axles, path, heights, slopes, state, new_bridge, new_vehicle,
                 g, w, out, row):
    """The step t → t+1 of the module docstring for profiles ``p0 .. p1-1``, each with its contact set.

    Reads the states at t (``state``) and the step's geometry ``g`` (:func:`step_geometry`); writes the
    states at t+1 into ``new_bridge`` (3, n_modes, n_p) and ``new_vehicle`` (3, n_v, n_p), into row ``row`` of
    ``out`` (:data:`Outputs`, in the passes that form them) the new ``η``, the θ-point tyre forces, the loads kept
    at the start position and the end-of-step tyre forces (0 out of contact), and, into ``w``,
    the θ-point tyre forces ``F`` and the end-of-step tyre forces ``F1`` (N; for a tyre out of contact
    the force it would have), compressions ``delta`` (m), road heights ``r1`` (m) and forces ``q1``
    (N) and deck displacements under the tyres ``w_deck`` (m), all (n_axles, n_p). ``coupled`` False:
    the bridge is at rest and no axle is on it (the approach).
    """
    # tuples are unpacked once: reading an array out of a tuple inside a loop costs a reference count
    A_M, A_C, m, c, w0, w1, L0, L1 = scheme
    P, kt, ct, h, dof, Q, Rv, V, vehicle_load, has_load = axles
    length, le, inv_D, modal_damping, dof_modes, residual_flexibility, _, _, has_residual = deck
    X, road_index, road_weight, velocities, first_coupled = path
    element, shape, psi, psi0, G, R, A, A_inv, B1, B1_inv, correction, load_shape, vehicle_static, _ = g
    xs, zb, proj_x, proj_z, b, F, xf, zv, F1, delta, r1, q1, w_deck, lifted, column, loads, contact_column, system, _ = w
    bridge, vehicle, on, q0 = state
    eta_row, theta_row, start_row, forces_row = out.eta[row], out.theta_forces[row], out.start_loads[row], out.forces[row]
    n_axles = P.shape[0]
    n_modes = psi.shape[1]
    nv = Q.shape[0]
    dynamic = dof.shape[0] > 0          # False for a moving force: F = P, no vehicle DOF
    m0, m1, m2, c0, c1, c2 = m[0], m[1], m[2], c[0], c[1], c[2]
    p0, p1 = uint64(p0), uint64(p1)     # unsigned profile indices: no negative-index check, the loops vectorise

    any_lifted = False                  # profiles with a tyre out of contact get their small systems one by one
    for p in range(p0, p1):
        lifted[p] = 0.0
    for i in range(n_axles):
        for p in range(p0, p1):
            if on[i, p] == 0.0:
                lifted[p] = 1.0
                any_lifted = True

    # road heights and forces under the tyres at t+1; the loads kept at the start position, on (P + q⁰)
    if dynamic:
        for i in range(n_axles):
            j = uint64(road_index[t + 1, i])  # unsigned: no negative-index check in the profile loop
            h0, h1, s0, s1 = heights[j], heights[j + uint64(1)], slopes[j], slopes[j + uint64(1)]
            wgt = road_weight[t + 1, i]
            k_t, c_v = kt[i], ct[i] * velocities[t + 1, i]     # ṙ = u_i dr/dx, u_i signed
            for p in range(p0, p1):
                r = h0[p] + (h1[p] - h0[p]) * wgt
                r1[i, p] = r
                q1[i, p] = k_t * r + c_v * (s0[p] + (s1[p] - s0[p]) * wgt)
    for i in range(n_axles):
        static = P[i]
        for p in range(p0, p1):
            kept = on[i, p] * (static + q0[i, p])
            loads[i, p] = kept
            start_row[i, p] = kept

    # 1. the deck's free θ-displacement x_s and its projections under the tyres, ψᵀx_s and ψᵀ(c·s_b)
    if coupled:
        for mode in range(n_modes):
            d_inv, damping = inv_D[mode], modal_damping[mode]
            for p in range(p0, p1):
                u, v, a = bridge[0, mode, p], bridge[1, mode, p], bridge[2, mode, p]
                z = c0 * u + c1 * v + c2 * a
                zb[mode, p] = z
                xs[mode, p] = d_inv * (m0 * u + m1 * v + m2 * a + damping * z)
        accumulate_transposed(correction, loads, xs, p0, p1)   # correction = −w0 (ψ⁰ − ψ) / D
        product_pair(psi, xs, proj_x, zb, proj_z, p0, p1)
    else:
        for i in range(n_axles):
            for p in range(p0, p1):
                proj_x[i, p] = 0.0
                proj_z[i, p] = 0.0

    if dynamic:
        # 2. the vehicle's free θ-displacement x_f = Q s_v, and c·s_v
        product(Q, vehicle.reshape(3 * nv, vehicle.shape[2]), xf, p0, p1, False)
        if has_load:                                         # + S⁻¹ f of a constant external load
            for d in range(nv):
                extra = vehicle_load[d]
                for p in range(p0, p1):
                    xf[d, p] += extra
        for d in range(nv):
            for p in range(p0, p1):
                zv[d, p] = c0 * vehicle[0, d, p] + c1 * vehicle[1, d, p] + c2 * vehicle[2, d, p]

        # 3. the θ-point tyre forces F = P + ΔF: A ΔF = b
        for i in range(n_axles):
            d = uint64(dof[i])
            static, h_i, c_i = vehicle_static[i], h[i], ct[i]     # H G P + K_t R P
            for p in range(p0, p1):
                b[i, p] = (w0 * q0[i, p] + w1 * q1[i, p] + h_i * (proj_x[i, p] - xf[d, p])
                           - c_i * (proj_z[i, p] - zv[d, p]) - static)
        product(A_inv, b, F, p0, p1, False)                  # F holds ΔF for now
        if any_lifted:                                       # out of contact: F = 0, i.e. ΔF = −P
            for p in range(p0, p1):
                if lifted[p] != 0.0:
                    for i in range(n_axles):             # in ΔF form: A ΔF = b, with ΔF_i = −P_i fixed off contact
                        column[i] = b[i, p]
                        for j in range(n_axles):
                            if on[j, p] == 0.0:
                                column[i] += A[i, j] * P[j]
                    for i in range(n_axles):
                        contact_column[i] = on[i, p]
                    _solve_in_contact(A, column, contact_column, column, system)
                    for i in range(n_axles):
                        F[i, p] = column[i] if on[i, p] != 0.0 else -P[i]
        for i in range(n_axles):
            for p in range(p0, p1):
                b[i, p] = F[i, p]                            # ΔF, for x_v = x_f + R_v ΔF
            static = P[i]
            for p in range(p0, p1):
                force = F[i, p] + static
                F[i, p] = force
                theta_row[i, p] = force
    else:
        for i in range(n_axles):
            for p in range(p0, p1):
                F[i, p] = P[i]
                theta_row[i, p] = P[i]

    # 4. θ-point displacements and the new states s ← L0 x + L1 s
    if coupled:
        accumulate_transposed(load_shape, F, xs, p0, p1)    # x_b = x_s − D⁻¹ Σ_i ψ_i F_i (load_shape = −ψ/D)
        for mode in range(n_modes):
            for p in range(p0, p1):
                x, u, v, a = xs[mode, p], bridge[0, mode, p], bridge[1, mode, p], bridge[2, mode, p]
                eta_new = L0[0] * x + L1[0, 0] * u + L1[0, 1] * v + L1[0, 2] * a
                new_bridge[0, mode, p] = eta_new
                eta_row[mode, p] = eta_new
                new_bridge[1, mode, p] = L0[1] * x + L1[1, 0] * u + L1[1, 1] * v + L1[1, 2] * a
                new_bridge[2, mode, p] = L0[2] * x + L1[2, 0] * u + L1[2, 1] * v + L1[2, 2] * a
    if dynamic:
        product(Rv, b, xf, p0, p1, True)
    for d in range(nv):
        for p in range(p0, p1):
            x, y, yd, ydd = xf[d, p], vehicle[0, d, p], vehicle[1, d, p], vehicle[2, d, p]
            new_vehicle[0, d, p] = L0[0] * x + L1[0, 0] * y + L1[0, 1] * yd + L1[0, 2] * ydd
            new_vehicle[1, d, p] = L0[1] * x + L1[1, 0] * y + L1[1, 1] * yd + L1[1, 2] * ydd
            new_vehicle[2, d, p] = L0[2] * x + L1[2, 0] * y + L1[2, 1] * yd + L1[2, 2] * ydd

    # 5. end-of-step tyre forces F' (for a tyre out of contact: the force it would have) and compressions δ
    if not dynamic:
        for i in range(n_axles):
            for p in range(p0, p1):
                F1[i, p] = P[i]
                forces_row[i, p] = P[i]
        return
    rate = proj_z                                            # reused: the deck's velocity under the tyres, ψᵀη̇
    if coupled:
        product_pair(psi, new_bridge[0], w_deck, new_bridge[1], rate, p0, p1)
    else:
        for i in range(n_axles):
            for p in range(p0, p1):
                w_deck[i, p] = 0.0
                rate[i, p] = 0.0
    for i in range(n_axles):
        d = uint64(dof[i])
        static, k_t, c_t = P[i], kt[i], ct[i]
        for p in range(p0, p1):
            F1[i, p] = (static + q1[i, p] + k_t * (w_deck[i, p] - new_vehicle[0, d, p])
                        + c_t * (rate[i, p] - new_vehicle[1, d, p]))
    if has_residual and coupled:                             # the deck under a tyre also moves by −R F': B1 F' = F'_free
        free = proj_x                                        # reused: the forces without the residual coupling
        for i in range(n_axles):
            for p in range(p0, p1):
                free[i, p] = F1[i, p]
        product(B1_inv, free, F1, p0, p1, False)
        if any_lifted:
            for p in range(p0, p1):
                if lifted[p] != 0.0:
                    for i in range(n_axles):
                        column[i] = free[i, p]
                        contact_column[i] = on[i, p]
                    _solve_in_contact(B1, column, contact_column, column, system)
                    for i in range(n_axles):
                        F1[i, p] = column[i]
        for i in range(n_axles):                             # w −= R (on F'): the tyres in contact
            for p in range(p0, p1):
                b[i, p] = -F1[i, p] * on[i, p]
        product(R, b, w_deck, p0, p1, True)
        if any_lifted:                                       # a tyre out of contact would feel the others' residual
            for i in range(n_axles):
                k_t = kt[i]
                for p in range(p0, p1):
                    if on[i, p] == 0.0:
                        F1[i, p] = free[i, p] + k_t * _residual_here(R, F1, on, i, p)
    for i in range(n_axles):
        d = uint64(dof[i])
        static = P[i] / kt[i]
        for p in range(p0, p1):
            delta[i, p] = static + r1[i, p] + w_deck[i, p] - new_vehicle[0, d, p]
            forces_row[i, p] = F1[i, p] if on[i, p] != 0.0 else 0.0


@njit(cache=True)
def _residual_here(R, F1, on, i, p):
    """``−Σ_j R_ij F'_j`` over the tyres in contact: the residual deck displacement under tyre ``i`` (m)."""
    s = 0.0
    for j in range(R.shape[0]):
        s -= R[i, j] * F1[j, p] * on[j, p]
    return s


@njit(cache=True, inline="always")   # inlined by numba into advance, its one caller: not a compile of its own
def _settle_contact(p, t, coupled, scheme, deck, axles, path, heights, slopes, state, new_bridge, new_vehicle,
                    g, w, out, row):
    """Repeat profile ``p``'s step until its contact set is the one its end-of-step forces and gaps give
    (a tyre is in contact when both its force and its compression are ≥ 0). Returns True if it settled.

    A set that does not settle (it cycles) is resolved by taking out every tyre that was out of
    contact in any of the tries — a tyre never pulls — and solving the step once more.
    """
    on = state.contact
    F1, delta = w.F1, w.delta
    n_axles = on.shape[0]
    ever_off = w.ever_off
    for i in range(n_axles):
        ever_off[i] = 0.0
    for _ in range(MAX_CONTACT_ITERATIONS):
        changed = False
        for i in range(n_axles):
            now = 1.0 if (delta[i, p] >= 0.0 and F1[i, p] >= 0.0) else 0.0
            if now != on[i, p]:
                on[i, p] = now
                changed = True
            if on[i, p] == 0.0:
                ever_off[i] = 1.0
        if not changed:
            return True
        coupled_step(p, p + uint64(1), t, coupled, scheme, deck, axles, path, heights, slopes, state, new_bridge,
                     new_vehicle, g, w, out, row)
    for i in range(n_axles):
        if ever_off[i] != 0.0:
            on[i, p] = 0.0
    coupled_step(p, p + uint64(1), t, coupled, scheme, deck, axles, path, heights, slopes, state, new_bridge, new_vehicle,
                 g, w, out, row)
    return False


@njit(cache=True, nogil=True, _nrt=False)
def advance(t0, t1, scheme, deck, axles, path, heights, slopes, state, spare_bridge, spare_vehicle, out,
            unilateral, histories, g, w):
    """March steps ``t0 .. t1-1`` for every profile; the end state of step ``t`` goes to entry ``t - t0`` of ``out``.

    ``state`` holds the state at ``t0`` (``g.psi`` the shapes under the axles there) and is left at
    ``t1``; ``spare_bridge``/``spare_vehicle`` have the shapes of ``state.bridge``/``state.vehicle``
    and are zero while the bridge is at rest. ``unilateral``: tyres may lift off; ``histories``:
    write every output, else only what the moment envelope needs. One profile with bilateral tyres
    has its own march, :func:`advance_one` (the same numbers).
    """
    bridge, vehicle, contact, q = state
    unsettled = out.unsettled
    n_p = uint64(contact.shape[1])
    dynamic = axles.dof.shape[0] > 0
    # the next state is written into the spare buffers, which then become the current ones (no copies);
    # while the bridge is at rest nothing writes its buffers, so both stay zero
    current_bridge, current_vehicle, next_bridge, next_vehicle = bridge, vehicle, spare_bridge, spare_vehicle
    for t in range(t0, t1):
        coupled = _next_geometry(t, t0, scheme, deck, axles, path, g)
        current = State(current_bridge, current_vehicle, contact, q)
        row = t - t0
        coupled_step(uint64(0), n_p, t, coupled, scheme, deck, axles, path, heights, slopes, current, next_bridge,
                     next_vehicle, g, w, out, row)
        if unilateral and dynamic:
            for p in range(n_p):
                if not _settle_contact(p, t, coupled, scheme, deck, axles, path, heights, slopes, current,
                                       next_bridge, next_vehicle, g, w, out, row):
                    unsettled[p] += 1
        current_bridge, next_bridge = next_bridge, current_bridge
        current_vehicle, next_vehicle = next_vehicle, current_vehicle
        _keep_outputs(row, coupled, histories, dynamic, current_bridge, current_vehicle, contact, q, g, w, out)
    _state_home(t1 - t0, state, spare_bridge, spare_vehicle)


@njit(cache=True, nogil=True, _nrt=False)
def advance_one(t0, t1, scheme, deck, axles, path, heights, slopes, state, spare_bridge, spare_vehicle, out,
                histories, g, w):
    """:func:`advance` for one profile with bilateral tyres (a single crossing: ``vbi run``, the explorer).

    The same arithmetic, in a compiled copy of the step in which every profile loop is known to run
    once (measured: a step before the deck 0.74 → 0.3 µs: the loops' set-up, not their work, had set
    its pace). That copy is LLVM's inlining of the step at this call, which its size limits decide: a
    batch product blocked four rows by four terms (7 % faster for 100 profiles) made the step too large
    for it, and a one-profile march took 1.7× as long; numba's own inlining (``inline="always"``) keeps
    the copy but doubled the kernel's compile time. A march of its own, so that a first single
    crossing after installing compiles only this copy, not the batch's and the lift-off iteration's.
    """
    bridge, vehicle, contact, q = state
    dynamic = axles.dof.shape[0] > 0
    current_bridge, current_vehicle, next_bridge, next_vehicle = bridge, vehicle, spare_bridge, spare_vehicle
    for t in range(t0, t1):
        coupled = _next_geometry(t, t0, scheme, deck, axles, path, g)
        current = State(current_bridge, current_vehicle, contact, q)
        row = t - t0
        coupled_step(uint64(0), uint64(1), t, coupled, scheme, deck, axles, path, heights, slopes, current,
                     next_bridge, next_vehicle, g, w, out, row)
        current_bridge, next_bridge = next_bridge, current_bridge
        current_vehicle, next_vehicle = next_vehicle, current_vehicle
        _keep_outputs(row, coupled, histories, dynamic, current_bridge, current_vehicle, contact, q, g, w, out)
    _state_home(t1 - t0, state, spare_bridge, spare_vehicle)


@njit(cache=True, _nrt=False, inline="always")   # the marches' own code: not a compile of its own
def _next_geometry(t, t0, scheme, deck, axles, path, g):
    """Whether step ``t`` moves the bridge; the step's geometry into ``g`` (``g.psi0`` ← the shapes at its start).
    Before the deck the geometry (nothing on it) is the same every step: formed at the block's first step only."""
    coupled = t >= path.first_coupled
    if coupled or t == t0:
        psi, psi0 = g.psi, g.psi0
        for i in range(psi.shape[0]):
            for mode in range(psi.shape[1]):
                psi0[i, mode] = psi[i, mode]
        step_geometry(path.X[t + 1], scheme, deck, axles, g)
    return coupled


@njit(cache=True, _nrt=False, inline="always")   # the marches' own code: not a compile of its own
def _keep_outputs(row, coupled, histories, dynamic, bridge, vehicle, contact, q, g, w, out):
    """Row ``row`` of ``out`` ← the outputs at the step's end that the step does not write itself (η and the tyre
    forces it does; before the deck only the vehicle's count: the bridge is at rest), and ``q`` ← the road forces
    at the step's end (the next step's start)."""
    _, eta_rate, _, _, _, out_vehicle, out_rate, out_contact, compression, road, deck_out, elements, shapes, _, _ = out
    element, shape = g.element, g.shape
    delta, r1, q1, w_deck = w.delta, w.r1, w.q1, w.w_deck
    n_axles, n_p = contact.shape
    n_p = uint64(n_p)
    if coupled:
        for i in range(n_axles):
            elements[row, i] = element[i]
            for d in range(4):
                shapes[row, i, d] = shape[i, d]
    if dynamic:
        for i in range(n_axles):
            for p in range(n_p):
                q[i, p] = q1[i, p]
    if not histories:
        return
    if coupled:
        for mode in range(bridge.shape[1]):
            for p in range(n_p):
                eta_rate[row, mode, p] = bridge[1, mode, p]
    for d in range(vehicle.shape[1]):
        for p in range(n_p):
            out_vehicle[row, d, p] = vehicle[0, d, p]
            out_rate[row, d, p] = vehicle[1, d, p]
    for i in range(n_axles):
        for p in range(n_p):
            out_contact[row, i, p] = contact[i, p]
            if dynamic:
                compression[row, i, p] = delta[i, p]
                road[row, i, p] = r1[i, p]
                deck_out[row, i, p] = w_deck[i, p]


@njit(cache=True, _nrt=False, inline="always")   # the marches' own code: not a compile of its own
def _state_home(n_steps, state, spare_bridge, spare_vehicle):
    """After a march of ``n_steps`` steps: an odd number of swaps left the end state in the spare buffers; swap
    it back into ``state``."""
    if n_steps % 2 == 0:
        return
    bridge, vehicle = state.bridge, state.vehicle
    for s in range(3):
        for mode in range(bridge.shape[1]):
            for p in range(bridge.shape[2]):
                x = bridge[s, mode, p]
                bridge[s, mode, p] = spare_bridge[s, mode, p]
                spare_bridge[s, mode, p] = x
        for d in range(vehicle.shape[1]):
            for p in range(vehicle.shape[2]):
                x = vehicle[s, d, p]
                vehicle[s, d, p] = spare_vehicle[s, d, p]
                spare_vehicle[s, d, p] = x


def geometry_buffers(n_axles: int, n_modes: int) -> Geometry:
    """Work arrays of :func:`step_geometry`."""
    square = lambda: np.zeros((n_axles, n_axles))  # noqa: E731
    pairs = np.array([(i, j) for i in range(n_axles) for j in range(i, n_axles)], dtype=np.int64).reshape(-1, 2)
    return Geometry(np.full(n_axles, -1, dtype=np.int64), np.zeros((n_axles, 4)), np.zeros((n_axles, n_modes)),
                    np.zeros((n_axles, n_modes)), square(), square(), square(), square(), square(), square(),
                    np.zeros((n_axles, n_modes)), np.zeros((n_axles, n_modes)), np.zeros(n_axles), pairs)


def step_buffers(n_axles: int, n_modes: int, n_v: int, n_p: int) -> Work:
    """Scratch and results of :func:`coupled_step` (profile index last)."""
    axle = lambda: np.zeros((n_axles, n_p))  # noqa: E731
    return Work(np.zeros((n_modes, n_p)), np.zeros((n_modes, n_p)), axle(), axle(), axle(), axle(),
                np.zeros((n_v, n_p)), np.zeros((n_v, n_p)), axle(), axle(), axle(), axle(), axle(), np.zeros(n_p),
                np.zeros(n_axles), axle(), np.zeros(n_axles), np.zeros((n_axles, n_axles)), np.zeros(n_axles))
