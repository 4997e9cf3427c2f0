"""Fast time-marching kernel of the coupled vehicle–bridge equations.

Same equations and scheme as the dense reference (:func:`engine.simulate.simulate_dense`),
solved in a cheaper but exactly equivalent way:

* The bridge is written in its mass-normalised modal coordinates ``η`` with
  *all* modes kept (``q = Φ η``): its Rayleigh-damped matrices become diagonal,
  ``K̂_b = diag(D)``, and nothing is truncated.
* Let ``ψ_i = Φᵀ N_b(x_i)`` be the modal shape under axle ``i`` (zero off the
  deck). Introducing the θ-point tyre forces ``λ`` the step's system
  ``K̂ x = R̂`` reduces to a small Schur system of size ``n_v + n_axles``::

      [ K̂_v − E H Eᵀ     E      ] [x_v]   [ f + M_v(m·s_v) + C_v'(c·s_v)      ]
      [ −H Eᵀ          I + H G ] [ λ ] = [ −H ψᵀ x_f + C_t ψᵀ z_b − C_t Eᵀ z_v ]

  with ``H = diag(K_t + A_C·C_t)``, ``G = ψᵀ D⁻¹ ψ``, ``x_f`` the deck's free
  θ-point displacement and ``z = c·(u, v, a)``; then
  ``x_b = x_f + D⁻¹ ψ λ``. The Schur matrices depend only on the axle positions,
  so their inverses are computed for a whole block of steps at once and shared
  by every road profile of the batch.
* While no axle is on the deck the bridge stays exactly at rest and the vehicle
  alone is a linear time-invariant recurrence.

:func:`march` yields the states block by block so that callers can keep full
histories or reduce them on the fly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from .bridge import BridgeModel
from .integrators import Integrator
from .vehicle import Vehicle


@dataclass
class Block:
    """States at the consecutive time indices ``start .. start + n - 1``.

    The bridge arrays are views of a buffer that :func:`march` reuses: they are valid until
    the next block is requested (copy them to keep them).

    ``eta``/``eta_dot`` (n, n_modes, n_p) are modal displacements/velocities of the
    bridge (``None`` while the bridge is at rest), ``psi`` (n, n_axles, n_modes) the modal
    shapes under the axles, ``y_v``/``v_v`` (n, n_v, n_p) the vehicle DOFs and their rates.
    """

    start: int
    y_v: np.ndarray
    v_v: np.ndarray
    eta: np.ndarray | None = None
    eta_dot: np.ndarray | None = None
    psi: np.ndarray | None = None

    @property
    def n(self) -> int:
        return self.y_v.shape[0]


BLOCK_STEPS = 32  # most steps per block on the deck
BLOCK_BYTES = 8 * 2**20  # bridge states per block kept near this size (measured fastest; 16-32 steps for 1-100 profiles)
SHAPE_STEPS = 512  # modal shapes under the axles are formed this many deck steps at a time
APPROACH_VALUES = 32768  # vehicle state values per block yielded on the approach (small working set)


def first_coupled_step(bridge_length: float, X: np.ndarray) -> int:
    """Index of the first step whose end has an axle on the deck (``n_t - 1`` if none).

    Steps ``0 .. first - 1`` are the approach: the bridge stays at rest.
    """
    on_deck = np.any((X >= 0.0) & (X <= bridge_length), axis=1)
    coupled = on_deck[:-1] | on_deck[1:]
    return int(np.argmax(coupled)) if np.any(coupled) else len(X) - 1


@dataclass
class VehicleSystem:
    """Position-independent parts of the Schur system of one step (see the module docstring).

    ``dyn``: axles with a DOF (index into the axles), ``k = len(dyn)``; ``h = K_t + A_C·C_t``;
    block elimination of the constant ``S_vv``: ``x_v = P_top·in − R·λ`` with
    ``λ = (Σ0 + H G)⁻¹ W·in``, where ``in`` = [s_v (3n_v), ψᵀx_f, ψᵀz_b, f_θ (k each)].
    """

    nv: int
    k: int
    dyn: np.ndarray
    h: np.ndarray
    P_top: np.ndarray | None
    R: np.ndarray | None
    W: np.ndarray | None
    Sigma0: np.ndarray | None

    def approach_matrices(self, integrator: Integrator) -> tuple[np.ndarray, np.ndarray]:
        """``T`` (3n_v, 3n_v) and ``B`` (3n_v, k) of the vehicle alone on a rigid road:
        ``s_{t+1} = T s_t + B f_θ,t`` with ``s = (y, ẏ, ÿ)`` stacked and ``f_θ`` the θ-point road forces (N)."""
        I, nv, k = integrator, self.nv, self.k
        A0 = self.P_top - self.R @ np.linalg.solve(self.Sigma0, self.W)     # x_v from (s_v, ·, ·, f_θ)
        T = np.kron(I.L1, np.eye(nv)) + np.kron(I.L0[:, None], A0[:, :3 * nv])
        B = np.kron(I.L0[:, None], A0[:, 3 * nv + 2 * k:])
        return T, B


def vehicle_system(vehicle: Vehicle, integrator: Integrator) -> VehicleSystem:
    """The :class:`VehicleSystem` of ``vehicle`` stepped by ``integrator``."""
    I = integrator
    Mv, Cv, Kv = vehicle.matrices
    nv = vehicle.n_dof
    dof = vehicle.axle_dof
    dyn = np.nonzero(dof >= 0)[0]
    k = len(dyn)
    kt, ct = vehicle.tyre_stiffness[dyn], vehicle.tyre_damping[dyn]
    h = kt + I.A_C * ct
    if nv + k == 0:
        return VehicleSystem(nv, k, dyn, h, None, None, None, None)
    E = np.zeros((nv, k))
    E[dof[dyn], np.arange(k)] = 1.0
    S_vv = Kv + I.A_M * Mv + I.A_C * Cv - E @ np.diag(h) @ E.T
    Cv_free = Cv - E @ np.diag(ct) @ E.T
    inputs = np.zeros((nv + k, 3 * nv + 3 * k))     # columns: vehicle state (3nv), ψᵀx_f, ψᵀz_b, f_θ (k each)
    for j in range(3):
        inputs[:nv, j * nv:(j + 1) * nv] = I.m_coef[j] * Mv + I.c_coef[j] * Cv_free
        inputs[nv:, j * nv:(j + 1) * nv] = -I.c_coef[j] * ct[:, None] * E.T
    inputs[nv:, 3 * nv:3 * nv + k] = -np.diag(h)
    inputs[nv:, 3 * nv + k:3 * nv + 2 * k] = np.diag(ct)
    inputs[dof[dyn], 3 * nv + 2 * k + np.arange(k)] = 1.0
    # block elimination of S_vv (constant): S⁻¹·inputs = [P − R Λ; Λ], Λ = (Σ0 + H G)⁻¹ W
    S_vv_inv = np.linalg.inv(S_vv)
    P_top = S_vv_inv @ inputs[:nv]
    R = S_vv_inv @ E
    W = h[:, None] * (E.T @ P_top) + inputs[nv:]
    Sigma0 = np.eye(k) + h[:, None] * (E.T @ R)
    return VehicleSystem(nv, k, dyn, h, P_top, R, W, Sigma0)


def march(model: BridgeModel, vehicle: Vehicle, X: np.ndarray, g, f_axle: np.ndarray | None,
          integrator: Integrator, block: int | None = None, entry: np.ndarray | None = None) -> Iterator[Block]:
    """Integrate a crossing and yield its states block by block, in time order.

    Parameters
    ----------
    model, vehicle : the bridge model and the vehicle.
    X : (n_t, n_axles) axle positions (m) at every time step.
    g : (n_t, n_axles, n_p) force on the deck under each axle (N, upward positive):
        ``−P − K_t·r − C_t·ṙ``.
    f_axle : (n_t, n_axles, n_p) road force on each axle DOF, ``K_t·r + C_t·ṙ`` (N).
        Alternatively ``f_axle = None`` and ``g`` a function ``loads(t0, t1)`` returning both
        arrays for steps ``t0 .. t1 - 1`` only (inputs made block by block, small memory).
    integrator : the time-stepping scheme.
    block : steps per block on the deck (default: as many as keep a block near
        :data:`BLOCK_BYTES`, at most :data:`BLOCK_STEPS`).
    entry : optional (3·n_v, n_p) vehicle state (displacements, velocities, accelerations) at
        the first coupled step (:func:`first_coupled_step`), e.g. from
        :func:`engine.approach.entry_state`. ``X``, ``g`` and ``f_axle`` must then start at
        that step; the approach is not integrated, only the deck blocks are yielded, and block
        starts count from ``X[0]``.
    """
    if f_axle is None:
        loads = g
    else:
        def loads(t0: int, t1: int) -> tuple[np.ndarray, np.ndarray]:
            return g[t0:t1], f_axle[t0:t1]
    n_t, n_axles = X.shape
    n_p = loads(0, 1)[0].shape[2]
    if block is None:
        block = int(np.clip(BLOCK_BYTES // (32 * model.n_free * n_p), 2, BLOCK_STEPS))
    I = integrator
    w0, w1 = I.load_weights
    L = np.hstack([I.L0[:, None], I.L1])                                  # (3, 4): (x, u, v, a) → (u, v, a)
    vs = vehicle_system(vehicle, integrator)
    nv, nb, k, m, dyn, h = vs.nv, model.n_free, vs.k, vs.nv + vs.k, vs.dyn, vs.h
    P_top, R, W, Sigma0 = vs.P_top, vs.R, vs.W, vs.Sigma0

    omega2 = model.omega**2
    c_modal = model.alpha + model.beta * omega2
    inv_D = 1.0 / (omega2 + I.A_M + I.A_C * c_modal)
    # free θ-point deck displacement from the modal state: D⁻¹ (m·s + c_modal (c·s))
    free_from_state = inv_D * (I.m_coef[:, None] + c_modal[None, :] * I.c_coef[:, None])   # (3, nb)

    first = first_coupled_step(model.length, X)

    if entry is not None:
        if first != 0:
            raise ValueError("march: with an entry state, X must start at the first coupled step")
        state_v = np.array(entry, dtype=float).reshape(3 * nv, n_p)
    else:
        zeros_v = np.zeros((1, nv, n_p))
        yield Block(0, zeros_v, zeros_v.copy())
        state_v = np.zeros((3 * nv, n_p))
        # --- approach: vehicle alone, linear time-invariant
        if first > 0 and nv:
            T, B_force = vs.approach_matrices(I)
            f_app = loads(0, first + 1)[1][:, dyn]
            f_theta = w0 * f_app[:-1] + w1 * f_app[1:]                    # (first, k, n_p)
            approach_block = int(np.clip(APPROACH_VALUES // (3 * nv * n_p), block, 1024))
            for t0, states in _lti_blocks(T, B_force, f_theta, state_v, approach_block):
                state_v = states[-1].copy()
                s = states.reshape(len(states), 3, nv, n_p)
                yield Block(t0 + 1, s[:, 0], s[:, 1])
        elif first > 0:
            yield Block(1, np.zeros((first, 0, n_p)), np.zeros((first, 0, n_p)))

    # --- on the deck: coupled steps, in blocks
    # Bridge slot j: rows (x_b, u, v, a) of the modal state at t0 + j; row 0 first holds the free
    # deck load and is then overwritten by the step's θ-point displacement x_b.
    # Vehicle slot j: rows [s_v (3nv) | ψᵀx_f, ψᵀz_b (2k) | f_θ (k) | λ (k)]; λ_j is the step's
    # λ-map times the first n_in rows, then s_v(j+1) one constant map of the whole slot.
    free_coef = np.ones((4, nb))                     # x_f = load + D⁻¹(m·s + c_modal (c·s)), per mode
    free_coef[1:] = free_from_state
    fused = n_p > 2   # batches: x_f in one einsum pass (multiply + reduce is cheaper for 1-2 profiles)
    products, coef = np.empty((4, nb, n_p)), free_coef[:, :, None]
    z_row = np.concatenate([[0.0], I.c_coef])[None, :]   # z_b = c·s, the same for every mode
    state_b = np.zeros((3, nb, n_p))
    work = np.empty((2, nb, n_p))
    n_in = 3 * nv + 3 * k
    rows = n_in + k
    if m:   # s_v(j+1) = L1 s_v + L0 x_v with x_v = P_top·in − R·λ: one constant map of slot j
        vehicle_map = np.hstack([np.kron(I.L0[:, None], P_top), -np.kron(I.L0[:, None], R)])
        vehicle_map[:, :3 * nv] += np.kron(I.L1, np.eye(nv))                # (3nv, n_in + k)
    chunk = block * max(1, SHAPE_STEPS // block)     # steps whose modal shapes are formed at once
    if fused:
        psi_pair = np.empty((block, nb, 2 * n_axles))
    bridge_buffer = np.empty((block + 1, 4, nb, n_p))     # reused by every block (no fresh pages)
    for t0 in range(first, n_t - 1, block):
        t1 = min(n_t - 1, t0 + block)
        n = t1 - t0
        if (t0 - first) % chunk == 0:   # ψ (and D⁻¹ψ) under the axles, steps t0 .. t0 + chunk
            c0 = t0
            psi_chunk = model.modal_shapes(X[c0:min(c0 + chunk, n_t - 1) + 1])   # (chunk+1, a, nb)
            psi_chunk_D = psi_chunk * inv_D
            psi_dyn = psi_chunk if k == n_axles else np.ascontiguousarray(psi_chunk[:, dyn])
            psi_dyn_D = psi_chunk_D if k == n_axles else np.ascontiguousarray(psi_chunk_D[:, dyn])
        psi = psi_chunk[t0 - c0:t1 + 1 - c0]                                # (n+1, a, nb)
        g_block, f_block = loads(t0, t1 + 1)
        hb = bridge_buffer[:n + 1]
        # free deck load at the θ-point, D⁻¹ (w0 ψ_jᵀ g_j + w1 ψ_{j+1}ᵀ g_{j+1})
        if fused:   # batches: one product per step, no temporaries of the batch's size
            psi_D = psi_chunk_D[t0 - c0:t1 + 1 - c0].transpose(0, 2, 1)
            psi_pair[:n, :, :n_axles], psi_pair[:n, :, n_axles:] = psi_D[:-1], psi_D[1:]
            g_pair = np.concatenate([w0 * g_block[:-1], w1 * g_block[1:]], axis=1)
            np.matmul(psi_pair[:n], g_pair, out=hb[:n, 0])
        else:       # one or two profiles: fewer operations (measured faster)
            modal_load = psi.transpose(0, 2, 1) @ g_block                # (n+1, nb, n_p)
            np.multiply(modal_load[:-1], w0, out=hb[:n, 0])
            hb[:n, 0] += w1 * modal_load[1:]
            hb[:n, 0] *= inv_D[:, None]
        hb[0, 1:] = state_b
        hb_flat = hb.reshape(n + 1, 4, nb * n_p)
        if m:
            psi_next = psi_dyn[t0 + 1 - c0:t1 + 1 - c0]                     # (n, k, nb)
            psi_next_D = psi_dyn_D[t0 + 1 - c0:t1 + 1 - c0]
            G = psi_next_D @ psi_next.transpose(0, 2, 1)
            lam = (np.linalg.inv(Sigma0 + h[None, :, None] * G).reshape(n * k, k) @ W).reshape(n, k, n_in)
            slots = np.empty((n + 1, rows, n_p))
            slots[0, :3 * nv] = state_v
            slots[:n, 3 * nv + 2 * k:n_in] = w0 * f_block[:-1, dyn] + w1 * f_block[1:, dyn]
            x_free, z_free = work[0], work[1].reshape(1, nb * n_p)
            steps = zip(hb, hb_flat, hb_flat[1:, 1:], hb[:, 0], psi_next, psi_next_D.transpose(0, 2, 1), lam,
                        slots, slots[:, :n_in], slots[:, n_in:], slots[1:, :3 * nv],
                        slots[:, 3 * nv:3 * nv + 2 * k].reshape(n + 1, 2, k, n_p))
            for hb_j, flat_j, next_j, x_j, psi_j, psi_DT_j, lam_j, slot, inputs, lam_out, v_next, q_j in steps:
                if fused:
                    np.einsum("cm,cmp->mp", free_coef, hb_j, out=x_free)
                else:
                    np.add.reduce(np.multiply(coef, hb_j, out=products), axis=0, out=x_free)
                np.matmul(z_row, flat_j, out=z_free)
                np.matmul(psi_j, work, out=q_j)                     # ψᵀx_f, ψᵀz_b
                np.matmul(lam_j, inputs, out=lam_out)               # λ
                np.matmul(vehicle_map, slot, out=v_next)            # s_v(j+1)
                np.matmul(psi_DT_j, lam_out, out=x_j)               # x_b = x_f + D⁻¹ψλ
                x_j += x_free
                np.matmul(L, flat_j, out=next_j)                    # s_b(j+1)
            state_v = slots[n, :3 * nv].copy()
            sv = slots[1:, :3 * nv].reshape(n, 3, nv, n_p)
        else:
            for j in range(n):
                np.einsum("cm,cmp->mp", free_coef, hb[j], out=hb[j, 0])
                np.matmul(L, hb_flat[j], out=hb_flat[j + 1, 1:])
            sv = np.zeros((n, 3, 0, n_p))
        state_b = hb[n, 1:].copy()
        yield Block(t0 + 1, sv[:, 0], sv[:, 1], hb[1:, 1], hb[1:, 2], psi[1:])


def _lti_blocks(T: np.ndarray, B: np.ndarray, u: np.ndarray, s0: np.ndarray, block: int):
    """States of ``s_{t+1} = T s_t + B u_t`` for t = 0 .. len(u)-1, yielded as ``(t0, states[t0+1 .. t1])``.

    Advances ``lift`` steps per matrix product (powers of ``T`` precomputed), which is the same
    recurrence to round-off: 8 steps for up to 16 profiles, 4 for more (measured fastest).
    """
    d, n_p = T.shape[0], s0.shape[1]
    lift = 8 if n_p <= 16 else 4
    powers = [np.eye(d)]
    for _ in range(lift):
        powers.append(T @ powers[-1])
    T_lift = np.concatenate(powers[1:], axis=0)                          # (lift·d, d)
    kk = B.shape[1]
    powers_B = np.stack(powers[:lift]) @ B                                 # T^d B, d = 0 .. lift-1
    rows, cols = np.tril_indices(lift)
    conv = np.zeros((lift, d, lift, kk))
    conv[rows, :, cols, :] = powers_B[rows - cols]
    conv = conv.reshape(lift * d, lift * kk)                               # block (j, i) = T^(j-i) B
    n_total = len(u)
    state = s0
    for t0 in range(0, n_total, block):
        t1 = min(n_total, t0 + block)
        states = np.empty((t1 - t0, d, n_p))
        for a in range(t0, t1, lift):
            n = min(lift, t1 - a)
            flat = states[a - t0:a - t0 + n].reshape(n * d, n_p)
            np.matmul(T_lift[:n * d], state, out=flat)
            flat += conv[:n * d, :n * kk] @ u[a:a + n].reshape(n * kk, n_p)
            state = states[a - t0 + n - 1]
        yield t0, states
