"""One driver for every use of the kernel: a crossing is marched block by block and each
block of end-of-step states goes to a *reducer* — :class:`Histories` keeps everything,
:class:`MomentEnvelope` only the extremes the factors need.

:func:`march` starts either at rest at the first step (the approach is stepped like the rest,
the bridge skipped while nothing is on it) or, with ``entry``, at the first coupled step from a
given vehicle state (:func:`engine.approach.entry_state`: the approach as one exact linear map,
bilateral contact only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, uint64

from . import kernel
from .coupling import VehicleTables, vehicle_tables
from .errors import InputError
from .integrators import Integrator
from .modal import ModalBasis
from .road import RoadProfile
from .vehicle import Vehicle

CONTACT_MODELS = ("bilateral", "unilateral")
BLOCK_VALUES = 16384  # step × profile entries per block (measured: larger blocks spend less time in Python)


def check_contact(contact: str) -> str:
    """``contact`` if it names a contact model, else :class:`InputError` naming ``contact``."""
    if contact not in CONTACT_MODELS:
        raise InputError(f"contact: unknown model {contact!r} (choose from {', '.join(CONTACT_MODELS)})")
    return contact


def crossing_grid(bridge_length: float, vehicle: Vehicle, speed: float, approach: float,
                  dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and front-axle position (m) of every step of a crossing.

    The front axle starts at ``-approach``; the run ends at the first step at which the last
    axle has left the bridge (``x_last >= bridge_length``).
    """
    distance = approach + bridge_length + vehicle.length
    n_steps = max(1, math.ceil(distance / (speed * dt) - 1e-9))
    time = np.arange(n_steps + 1) * dt
    return time, -approach + speed * time


def first_coupled_step(bridge_length: float, X: np.ndarray) -> int:
    """First step whose start or end has an axle on the deck (``len(X) - 1`` if none): before it the bridge is at rest."""
    on_deck = np.any((X >= 0.0) & (X <= bridge_length), axis=1)
    coupled = on_deck[:-1] | on_deck[1:]
    return int(np.argmax(coupled)) if np.any(coupled) else len(X) - 1


@dataclass(eq=False)
class Crossing:
    """What every march of one crossing shares: the modal basis, the vehicle and its scheme tables, the
    time grid, the axle positions ``X`` (n_t, n_axles) in m and the road's interpolation at them."""

    basis: ModalBasis
    vehicle: Vehicle
    tables: VehicleTables
    speed: float
    time: np.ndarray
    front: np.ndarray
    X: np.ndarray
    road: RoadProfile
    road_index: np.ndarray
    road_weight: np.ndarray
    first_coupled: int

    @property
    def integrator(self) -> Integrator:
        return self.tables.integrator

    @property
    def n_t(self) -> int:
        return len(self.time)

    def road_at(self, values: np.ndarray) -> np.ndarray:
        """``values`` (n_p, n_samples) of the road grid interpolated under every axle: (n_p, n_t, n_axles)."""
        j, w = self.road_index, self.road_weight
        left = values[:, j]
        return left + (values[:, j + 1] - left) * w


def profile_columns(road: RoadProfile) -> tuple[np.ndarray, np.ndarray]:
    """The road's heights (m) and slopes (m/m) as new writable (n_samples, n_p) C arrays: the layout the
    kernel reads, and always the same array type, so one compiled specialisation serves every batch
    size (a one-profile transpose would otherwise be a read-only view)."""
    return np.array(road.heights.T, order="C"), np.array(road.slopes.T, order="C")


def make_crossing(basis: ModalBasis, vehicle: Vehicle, speed: float, road: RoadProfile, approach: float,
                  integrator: Integrator) -> Crossing:
    """The :class:`Crossing` of ``vehicle`` at ``speed`` (m/s) from ``-approach`` (m) over ``road``."""
    time, front = crossing_grid(basis.model.length, vehicle, speed, approach, integrator.dt)
    X = front[:, None] - vehicle.axle_offsets[None, :]
    index, weight = road.interpolation(X)
    return Crossing(basis, vehicle, vehicle_tables(vehicle, integrator), float(speed), time, front, X, road,
                    index.reshape(X.shape), weight.reshape(X.shape), first_coupled_step(basis.model.length, X))


def _kernel_inputs(c: Crossing):
    I, b, v = c.integrator, c.basis, c.tables
    scheme = kernel.Scheme(float(I.A_M), float(I.A_C), np.asarray(I.m_coef, float), np.asarray(I.c_coef, float),
                           float(I.load_weights[0]), float(I.load_weights[1]), np.asarray(I.L0, float),
                           np.ascontiguousarray(I.L1, dtype=float))
    omega2 = b.omega**2
    inv_D = 1.0 / (omega2 + I.A_M + I.A_C * b.modal_damping)
    deck = kernel.Deck(float(b.model.length), float(b.model.bridge.element_length), inv_D, b.modal_damping,
                       b.dof_modes, b.residual_flexibility, b.residual_moments, b.residual_deflections,
                       not b.complete)
    axles = kernel.Axles(v.P, v.kt, v.ct, v.h, v.dof, v.Q, v.Rv, v.V)
    path = kernel.Path(c.X, c.road_index.astype(np.int64), c.road_weight, c.speed, c.first_coupled)
    return scheme, deck, axles, path


def _outputs(n: int, n_p: int, n_modes: int, n_axles: int, n_v: int, histories: bool):
    full = n if histories else 0
    return kernel.Outputs(
        np.zeros((n_modes, n, n_p)), np.zeros((n_modes, full, n_p)), np.zeros((n, n_axles, n_p)),
        np.zeros((n, n_axles, n_p)), np.zeros((n, n_axles, n_p)),
        np.zeros((full, n_v, n_p)), np.zeros((full, n_v, n_p)), np.zeros((full, n_axles, n_p)),
        np.zeros((full, n_axles, n_p)), np.zeros((full, n_axles, n_p)), np.zeros((full, n_axles, n_p)),
        np.full((n, n_axles), -1, dtype=np.int64), np.zeros((n, n_axles, 4)), np.zeros(n_p))


def march(c: Crossing, reducer, contact: str = "bilateral", entry: np.ndarray | None = None,
          heights: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Integrate crossing ``c`` for every profile of its road and feed ``reducer`` block by block.

    Parameters
    ----------
    c : the crossing (:func:`make_crossing`).
    reducer : an object with ``start(c, state, t0)``, ``add(row, n, out)`` and ``histories`` (whether it
        needs every output); ``add`` gets the end states of steps ``row - 1 .. row + n - 2``, i.e. the
        states at time indices ``row .. row + n - 1`` (:data:`engine.kernel.Outputs`).
    contact : ``"bilateral"`` or ``"unilateral"`` tyres.
    entry : optional (3·n_v, n_p) vehicle state (m, m/s, m/s²) at the first coupled step; then the
        approach is not stepped. Bilateral contact only.
    heights : the road's heights and slopes as (n_samples, n_p) C arrays, if already made.

    Returns
    -------
    (n_p,) number of steps whose contact set did not settle (always 0 for bilateral contact).
    """
    check_contact(contact)
    unilateral = contact == "unilateral"
    if entry is not None and unilateral:
        raise ValueError("march: an entry state assumes bilateral contact on the approach")
    road = c.road
    n_p = road.n_profiles
    if heights is None:
        heights = profile_columns(c.road)
    scheme, deck, axles, path = _kernel_inputs(c)
    n_modes, n_axles, n_v = c.basis.n_modes, len(c.tables.P), c.tables.n_v
    state = kernel.State(np.zeros((3, n_modes, n_p)), np.zeros((3, n_v, n_p)), np.ones((n_axles, n_p)),
                         np.zeros((n_axles, n_p)))
    g = kernel.geometry_buffers(n_axles, n_modes)
    t0 = 0
    if entry is not None:
        t0 = c.first_coupled
        state.vehicle[:] = np.asarray(entry, dtype=float).reshape(3, n_v, n_p)
    _start(t0, deck, axles, path, heights[0], heights[1], state, g.psi)
    if unilateral and c.tables.dynamic:     # a tyre that would pull or hangs above the road at the start is off
        v = c.tables
        forces = start_forces(c, state)
        squeeze = v.P[:, None] / v.kt[:, None] + c.road_at(road.heights)[:, t0].T - state.vehicle[0][v.dof]
        state.contact[:] = ((forces >= 0.0) & (squeeze >= 0.0)).astype(float)
    reducer.start(c, state, t0)
    histories = bool(reducer.histories)
    block = int(np.clip(BLOCK_VALUES // max(1, n_p), 8, 1024))
    out = _outputs(block, n_p, n_modes, n_axles, n_v, histories)
    w = kernel.step_buffers(n_axles, n_modes, n_v, n_p)
    spare_bridge, spare_vehicle = np.zeros_like(state.bridge), np.zeros_like(state.vehicle)
    for start in range(t0, c.n_t - 1, block):
        stop = min(c.n_t - 1, start + block)
        kernel.advance(start, stop, scheme, deck, axles, path, heights[0], heights[1], state, spare_bridge,
                       spare_vehicle, out, unilateral, histories, g, w)
        reducer.add(start + 1, stop - start, out)
    return out.unsettled.copy()


@njit(cache=True)
def _start(t, deck, axles, path, heights, slopes, state, psi):
    """Shapes under the axles (into ``psi``) and road forces (into ``state.q``) at the starting step ``t``."""
    element = np.zeros(psi.shape[0], dtype=np.int64)
    shape = np.zeros((psi.shape[0], 4))
    kernel.shapes_under_axles(path.X[t], deck, element, shape, psi)
    if axles.dof.shape[0] == 0:
        return
    for i in range(state.q.shape[0]):
        j = path.road_index[t, i]
        wgt = path.road_weight[t, i]
        for p in range(state.q.shape[1]):
            r = heights[j, p] + (heights[j + 1, p] - heights[j, p]) * wgt
            s = slopes[j, p] + (slopes[j + 1, p] - slopes[j, p]) * wgt
            state.q[i, p] = axles.kt[i] * r + axles.ct[i] * (path.speed * s)


def _residual_scheme(c: Crossing) -> np.ndarray:
    """Coefficients of the residual modes' step (:func:`_residual_step`): the scheme applied to an
    inertia-free mode whose damping is the Rayleigh stiffness term, ``τ ẏ + y = y_static`` with
    ``τ = β`` (s)."""
    I, tau = c.integrator, c.basis.model.beta
    return np.concatenate([[I.load_weights[0], I.load_weights[1], 1.0 / (1.0 + tau * I.A_C), tau],
                           I.c_coef, I.L0, I.L1.ravel()]).astype(float)


def start_forces(c: Crossing, state) -> np.ndarray:
    """Tyre forces (N) at the march's first step, deck at rest: ``P + q − K_t y − C_t ẏ`` (the force a tyre
    would have, whatever its contact flag), (n_axles, n_p)."""
    v = c.tables
    n_p = state.contact.shape[1]
    if not v.dynamic:
        return np.repeat(v.P[:, None], n_p, axis=1)
    y, yd = state.vehicle[0][v.dof], state.vehicle[1][v.dof]
    return v.P[:, None] + state.q - v.kt[:, None] * y - v.ct[:, None] * yd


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
        kernel.shapes_under_axles(c.X[first], _kernel_inputs(c)[1], element, shape, np.zeros((n_axles, c.basis.n_modes)))
        self.lines = np.zeros((n_axles, n_nodes))                 # at the start of the next step
        kernel.residual_lines(table, element, shape, self.lines)
        self.load = np.zeros(max(n_nodes, n_p))                   # scratch of the residual step

    def add(self, out, k: int, n: int, total: np.ndarray, high: np.ndarray | None = None,
            low: np.ndarray | None = None) -> None:
        """Step through rows ``k .. n-1`` of a block ``out`` (:data:`engine.kernel.Outputs`). Without
        ``high``/``low`` the residual is added to ``total`` (n_nodes, n - k, n_p); with them, ``total`` +
        residual only updates their max/min (n_nodes, n_p)."""
        reduce = high is not None
        if not reduce:
            high = low = np.zeros((0, 0))
        _residual_step(out.elements[k:n], out.shapes[k:n], self.table, out.theta_forces[k:n], out.start_loads[k:n],
                       self.coef, self.state, self.lines, total, reduce, high, low, self.load)


@njit(cache=True, nogil=True, fastmath={"contract"})
def _residual_step(elements, shapes, table, theta_forces, start_loads, coef, state, lines0, total, reduce, high,
                   low, load):
    """``total[:, t, :] +=`` the residual response after step t (see :class:`Residual`), or with ``reduce``
    ``high``/``low`` ← max/min of that sum; ``lines0`` holds the lines at the first step's start and is
    left at the last step's end; ``load`` is scratch of at least max(n_nodes, n_p)."""
    w0, k1, tau = coef[0], coef[2], coef[3]
    c0, c1, c2 = coef[4], coef[5], coef[6]
    l0, l1, l2 = coef[7], coef[8], coef[9]
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = coef[10], coef[11], coef[12], coef[13], coef[14], coef[15], \
        coef[16], coef[17], coef[18]
    n, n_axles, n_p = theta_forces.shape
    n_nodes = table.shape[1]
    small = n_p < kernel.SMALL_BATCH          # one or a few profiles: the node loop innermost
    n_p = uint64(n_p)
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
                    u1 = l0 * x + a00 * u + a01 * v + a02 * a
                    state[1, node, p] = l1 * x + a10 * u + a11 * v + a12 * a
                    state[2, node, p] = l2 * x + a20 * u + a21 * v + a22 * a
                    state[0, node, p] = u1
                    if reduce:
                        value = total[node, t, p] + u1
                        high[node, p] = max(high[node, p], value)
                        low[node, p] = min(low[node, p], value)
                    else:
                        total[node, t, p] += u1
        else:
            for node in range(n_nodes):
                for p in range(n_p):
                    load[p] = 0.0
                for i in range(n_axles):
                    end = 0.0
                    if elements[t, i] >= 0:
                        row = uint64(2 * elements[t, i])
                        end = (shapes[t, i, 0] * table[row, node] + shapes[t, i, 1] * table[row + uint64(1), node]
                               + shapes[t, i, 2] * table[row + uint64(2), node]
                               + shapes[t, i, 3] * table[row + uint64(3), node])
                    shift = w0 * (lines0[i, node] - end)
                    if end != 0.0 or shift != 0.0:
                        for p in range(n_p):
                            load[p] -= end * theta_forces[t, i, p] + shift * start_loads[t, i, p]
                for p in range(n_p):
                    u, v, a = state[0, node, p], state[1, node, p], state[2, node, p]
                    x = k1 * (load[p] + tau * (c0 * u + c1 * v + c2 * a))
                    u1 = l0 * x + a00 * u + a01 * v + a02 * a
                    state[1, node, p] = l1 * x + a10 * u + a11 * v + a12 * a
                    state[2, node, p] = l2 * x + a20 * u + a21 * v + a22 * a
                    state[0, node, p] = u1
                    if reduce:
                        value = total[node, t, p] + u1
                        high[node, p] = max(high[node, p], value)
                        low[node, p] = min(low[node, p], value)
                    else:
                        total[node, t, p] += u1
        kernel.residual_lines(table, elements[t], shapes[t], lines0)


class Histories:
    """Reducer keeping every step (profile axis first; SI units, upward positive, sagging positive).

    After :func:`march`: ``moments``, ``deflection`` (n_p, n_t, n_nodes); ``contact_forces``, ``in_contact``
    (bool), ``compression`` (m, the tyre's compression including the static one; negative: the wheel
    is above the surface), ``road_heights`` (n_p, n_t, n_axles); ``vehicle_displacements``,
    ``vehicle_velocities`` (n_p, n_t, n_v). Steps before the march's start (an entry state) stay zero.
    """

    histories = True

    def start(self, c: Crossing, state, t0: int) -> None:
        n_p = state.contact.shape[1]
        n_t, n_axles, n_nodes, n_v = c.n_t, c.X.shape[1], c.basis.model.n_nodes, c.tables.n_v
        self.c = c
        self.moments = np.zeros((n_p, n_t, n_nodes))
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
            self.residual = (Residual(c, b.residual_moments, state, t0), Residual(c, b.residual_deflections, state, t0))

    def add(self, row: int, n: int, out) -> None:
        b = self.c.basis
        rows = slice(row, row + n)
        forces = out.forces[:n]                                              # (n, n_axles, n_p)
        k = max(0, min(n, self.c.first_coupled + 1 - row))                  # rows before it: the bridge is at rest
        if k < n:
            flat = out.eta[:, k:n].reshape(b.n_modes, -1)                    # (n_modes, (n - k) n_p)
            moments = (b.moment_modes @ flat).reshape(b.model.n_nodes, n - k, -1)   # (n_nodes, n - k, n_p)
            deflection = (b.deflection_modes @ flat).reshape(b.model.n_nodes, n - k, -1)
            if not b.complete:
                self.residual[0].add(out, k, n, moments)
                self.residual[1].add(out, k, n, deflection)
            self.moments[:, row + k:row + n] = moments.transpose(2, 1, 0)
            self.deflection[:, row + k:row + n] = deflection.transpose(2, 1, 0)
        self.contact_forces[:, rows] = forces.transpose(2, 0, 1)
        if self.c.tables.dynamic:
            self.in_contact[:, rows] = out.contact[:n].transpose(2, 0, 1) != 0.0
            self.compression[:, rows] = out.compression[:n].transpose(2, 0, 1)
        self.vehicle_displacements[:, rows] = out.vehicle[:n].transpose(2, 0, 1)
        self.vehicle_velocities[:, rows] = out.vehicle_rate[:n].transpose(2, 0, 1)


class MomentEnvelope:
    """Reducer keeping, per profile and node, the largest and smallest total moment (N·m) over the
    crossing (the bridge at rest counts as 0), and optionally the smallest nodal displacement (m)
    and the smallest tyre force (N). After :func:`march`: ``moment_max``, ``moment_min``,
    ``deflection_min`` (n_p, n_nodes) and ``contact_min`` (n_p, n_axles)."""

    histories = False

    def __init__(self, deflections: bool = False, contact: bool = False) -> None:
        self.deflections = deflections
        self.contact = contact

    def start(self, c: Crossing, state, t0: int) -> None:
        n_p, n_nodes = state.contact.shape[1], c.basis.model.n_nodes
        self.c = c
        self._high = np.zeros((n_nodes, n_p))
        self._low = np.zeros((n_nodes, n_p))
        self._deflection_low = np.zeros((n_nodes, n_p))
        self._contact_low = start_forces(c, state) * state.contact
        b = c.basis
        if not b.complete:
            self.residual = (Residual(c, b.residual_moments, state, t0), Residual(c, b.residual_deflections, state, t0))

    def add(self, row: int, n: int, out) -> None:
        b = self.c.basis
        if self.contact:
            np.minimum(self._contact_low, out.forces[:n].min(axis=0), out=self._contact_low)
        k = max(0, min(n, self.c.first_coupled + 1 - row))                  # rows before it: the bridge is at rest
        if k == n:
            return
        flat = out.eta[:, k:n].reshape(b.n_modes, -1)
        quantities = [(b.moment_modes, self._high, self._low, 0)]
        if self.deflections:
            quantities.append((b.deflection_modes, np.zeros_like(self._deflection_low), self._deflection_low, 1))
        for modes, high, low, which in quantities:
            values = (modes @ flat).reshape(b.model.n_nodes, n - k, -1)
            if b.complete:
                _extremes(values, high, low)
            else:
                self.residual[which].add(out, k, n, values, high, low)

    @property
    def moment_max(self) -> np.ndarray:
        return self._high.T

    @property
    def moment_min(self) -> np.ndarray:
        return self._low.T

    @property
    def deflection_min(self) -> np.ndarray:
        return self._deflection_low.T

    @property
    def contact_min(self) -> np.ndarray:
        return self._contact_low.T


@njit(cache=True)
def _extremes(values, high, low):
    """``high``/``low`` (n_nodes, n_p) ← the max/min over the block's steps of ``values`` (n_nodes, n, n_p)."""
    n_nodes, n, n_p = values.shape
    n_p = uint64(n_p)
    for node in range(n_nodes):
        for t in range(n):
            for p in range(n_p):
                x = values[node, t, p]
                high[node, p] = max(high[node, p], x)
                low[node, p] = min(low[node, p], x)
