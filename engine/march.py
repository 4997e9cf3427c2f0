"""One driver for every use of the kernel: a crossing is marched block by block and each
block of end-of-step states goes to a *reducer* (:mod:`engine.reducers`) —
:class:`~engine.reducers.Histories` keeps everything, :class:`~engine.reducers.MomentEnvelope`
only the extremes the factors need.

:func:`march` starts either at rest at the first step (the approach is stepped like the rest,
the bridge skipped while nothing is on it) or, with ``entry``, at the first coupled step from a
given vehicle state (:func:`engine.approach.entry_state`: the approach as one exact linear map,
bilateral contact only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from . import kernel
from .coupling import VehicleTables, vehicle_tables
from .errors import InputError
from .integrators import Integrator
from .modal import ModalBasis
from .road import RoadProfile
from .vehicle import Vehicle

CONTACT_MODELS = ("bilateral", "unilateral")
BLOCK_VALUES = 16384  # step × profile entries per block (measured: larger blocks spend less time in Python)
PRODUCT_COLUMNS = 8   # the reducers' matrix products get their profile columns padded to a multiple of this


def padded_columns(n_p: int) -> int:
    """``n_p`` rounded up to a multiple of :data:`PRODUCT_COLUMNS`: the profile columns of the reducers'
    matrix products (:func:`engine.reducers.envelope_buffers`), whose extra columns stay zero. BLAS sums a
    column of a product in an order that may depend on the number of columns left over after its blocks of
    8 (measured with OpenBLAS's Sandy Bridge, Haswell and Skylake-X kernels, from 24 modes on), so that
    without padding a profile's moments would depend on its batch in the last bit
    (tests/test_solver_paths.py checks that they do not)."""
    return -(-max(n_p, 1) // PRODUCT_COLUMNS) * PRODUCT_COLUMNS


def check_contact(contact: str) -> str:
    """``contact`` if it names a contact model, else :class:`InputError` naming ``contact``."""
    if contact not in CONTACT_MODELS:
        raise InputError(f"contact: unknown model {contact!r} (choose from {', '.join(CONTACT_MODELS)})")
    return contact


def crossing_grid(bridge_length: float, vehicle: Vehicle, speed: float, approach: float,
                  dt: float, acceleration: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Time (s) and front-axle position (m) of every step of a crossing.

    The front axle starts at ``-approach`` with ``speed`` (m/s) and ``acceleration`` (m/s², negative:
    braking), ``x(t) = -approach + speed·t + acceleration·t²/2``; the run ends at the first step at
    which the last axle has left the bridge (``x_last >= bridge_length``).
    """
    steps = crossing_steps(bridge_length, vehicle.length, speed, approach, dt, acceleration)
    time = np.arange(steps + 1) * dt
    if acceleration == 0.0:
        return time, -approach + speed * time
    return time, -approach + speed * time + 0.5 * acceleration * time * time


def crossing_steps(bridge_length: float, vehicle_length: float, speed: float, approach: float, dt: float,
                   acceleration: float = 0.0) -> int:
    """Number of time steps of :func:`crossing_grid` (lengths in m, speed in m/s, acceleration in m/s², dt
    in s), without building the grid (which for absurd settings would not fit in memory)."""
    distance = approach + bridge_length + vehicle_length
    if acceleration == 0.0:
        return max(1, math.ceil(distance / (speed * dt) - 1e-9))
    # x(t) = distance: t = 2·distance / (v + sqrt(v² + 2 a distance)) (the form without cancellation)
    root = speed * speed + 2.0 * acceleration * distance
    if not root > 0.0:
        raise InputError(f"acceleration: at {acceleration:g} m/s² the vehicle stops before its last axle has left "
                         f"the bridge; brake less or start faster")
    return max(1, math.ceil(2.0 * distance / (speed + math.sqrt(root)) / dt - 1e-9))


def first_coupled_step(bridge_length: float, X: np.ndarray) -> int:
    """First step whose start or end has an axle on the deck (``len(X) - 1`` if none): before it the bridge is at rest."""
    on_deck = np.any((X >= 0.0) & (X <= bridge_length), axis=1)
    coupled = on_deck[:-1] | on_deck[1:]
    return int(np.argmax(coupled)) if np.any(coupled) else len(X) - 1


@dataclass(eq=False)
class Crossing:
    """What every march of one crossing shares: the modal basis, the vehicle and its scheme tables, the
    time grid, the axle positions ``X`` (n_t, n_axles) in m and the road's interpolation at them; for an
    event of several vehicles (:mod:`engine.traffic`) ``vehicle`` is their combined system, ``speed``,
    ``acceleration`` and ``front`` those of its first vehicle and ``axle_velocities`` (n_t, n_axles)
    every axle's signed velocity (m/s)."""

    basis: ModalBasis
    vehicle: Vehicle
    tables: VehicleTables
    speed: float
    acceleration: float
    time: np.ndarray
    front: np.ndarray
    X: np.ndarray
    road: RoadProfile
    road_index: np.ndarray
    road_weight: np.ndarray
    first_coupled: int
    axle_velocities: np.ndarray | None = None

    @property
    def integrator(self) -> Integrator:
        return self.tables.integrator

    @cached_property
    def kernel_inputs(self) -> tuple:
        """The kernel's (:class:`engine.kernel.Scheme`, :class:`~engine.kernel.Deck`, :class:`~engine.kernel.Axles`,
        :class:`~engine.kernel.Path`) of this crossing, formed once (a crossing is not changed after it is made)."""
        return _kernel_inputs(self)

    @property
    def speeds(self) -> np.ndarray:
        """(n_t,) the vehicle's speed (m/s) at every step (one vehicle driving towards +x)."""
        if self.acceleration == 0.0:
            return np.full(len(self.time), self.speed)
        return self.speed + self.acceleration * self.time

    @property
    def velocities(self) -> np.ndarray:
        """(n_t, n_axles) every axle's signed velocity along x (m/s) at every step: ``axle_velocities`` when
        given (an event of several vehicles, :mod:`engine.traffic`), else :attr:`speeds` for every axle."""
        if self.axle_velocities is not None:
            return self.axle_velocities
        return np.ascontiguousarray(np.repeat(self.speeds[:, None], self.X.shape[1], axis=1))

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
                  integrator: Integrator, acceleration: float = 0.0) -> Crossing:
    """The :class:`Crossing` of ``vehicle`` starting at ``speed`` (m/s) from ``-approach`` (m) over ``road``,
    with a constant ``acceleration`` (m/s², negative: braking; the bodies' pitch moments from their inertia
    included, :meth:`engine.vehicle.Vehicle.inertial_loads`)."""
    time, front = crossing_grid(basis.model.length, vehicle, speed, approach, integrator.dt, acceleration)
    X = front[:, None] - vehicle.axle_offsets[None, :]
    index, weight = road.interpolation(X)
    return Crossing(basis, vehicle, vehicle_tables(vehicle, integrator, acceleration), float(speed),
                    float(acceleration), time, front, X, road, index.reshape(X.shape), weight.reshape(X.shape),
                    first_coupled_step(basis.model.length, X))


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
    axles = kernel.Axles(v.P, v.kt, v.ct, v.h, v.dof, v.Q, v.Rv, v.V, v.load, bool(np.any(v.load != 0.0)))
    path = kernel.Path(c.X, c.road_index.astype(np.int64), c.road_weight, c.velocities, c.first_coupled)
    return scheme, deck, axles, path


def _outputs(n: int, n_p: int, n_modes: int, n_axles: int, n_v: int, histories: bool):
    full = n if histories else 0
    n_c = n_p if histories else padded_columns(n_p)     # the padding is for the envelope's products only
    loads = np.zeros((n, 2 * n_axles, n_c))
    return kernel.Outputs(
        np.zeros((n, n_modes, n_c)), np.zeros((full, n_modes, n_c)), np.zeros((n, n_axles, n_p)),
        loads[:, 0::2], loads[:, 1::2],
        np.zeros((full, n_v, n_p)), np.zeros((full, n_v, n_p)), np.zeros((full, n_axles, n_p)),
        np.zeros((full, n_axles, n_p)), np.zeros((full, n_axles, n_p)), np.zeros((full, n_axles, n_p)),
        np.full((n, n_axles), -1, dtype=np.int64), np.zeros((n, n_axles, 4)), np.zeros(n_p), loads)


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
    if entry is not None and (unilateral or c.acceleration != 0.0):
        raise ValueError("march: an entry state assumes bilateral contact and a constant speed on the approach")
    road = c.road
    n_p = road.n_profiles
    if heights is None:
        heights = profile_columns(c.road)
    scheme, deck, axles, path = c.kernel_inputs
    n_modes, n_axles, n_v = c.basis.n_modes, len(c.tables.P), c.tables.n_v
    state = kernel.State(np.zeros((3, n_modes, n_p)), np.zeros((3, n_v, n_p)), np.ones((n_axles, n_p)),
                         np.zeros((n_axles, n_p)))
    g = kernel.geometry_buffers(n_axles, n_modes)
    t0 = 0
    if entry is not None:
        t0 = c.first_coupled
        state.vehicle[:] = np.asarray(entry, dtype=float).reshape(3, n_v, n_p)
    _start(t0, deck, axles, path, heights[0], heights[1], state, g)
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
    one = n_p == 1 and not unilateral        # a single crossing: its own compiled march (the same numbers)
    for start in range(t0, c.n_t - 1, block):
        stop = min(c.n_t - 1, start + block)
        if one:
            kernel.advance_one(start, stop, scheme, deck, axles, path, heights[0], heights[1], state, spare_bridge,
                               spare_vehicle, out, histories, g, w)
        else:
            kernel.advance(start, stop, scheme, deck, axles, path, heights[0], heights[1], state, spare_bridge,
                           spare_vehicle, out, unilateral, histories, g, w)
        reducer.add(start + 1, stop - start, out)
    return out.unsettled.copy()


def _start(t, deck, axles, path, heights, slopes, state, g):
    """Shapes under the axles (into ``g.psi``; ``g.element``/``g.shape`` as scratch) and road forces (into
    ``state.q``) at the starting step ``t``. Once per march, so in numpy rather than one more compiled function to
    build after installing (about 1 s); the numbers of the compiled loop it replaced (no fused multiply-adds)."""
    kernel.shapes_under_axles(path.X[t], deck, g.element, g.shape, g.psi)
    if axles.dof.shape[0] == 0:
        return
    j, wgt = path.road_index[t], path.road_weight[t][:, None]
    r = heights[j] + (heights[j + 1] - heights[j]) * wgt
    slope = slopes[j] + (slopes[j + 1] - slopes[j]) * wgt
    state.q[:] = axles.kt[:, None] * r + axles.ct[:, None] * (path.velocities[t][:, None] * slope)


def start_forces(c: Crossing, state) -> np.ndarray:
    """Tyre forces (N) at the march's first step, deck at rest: ``P + q − K_t y − C_t ẏ`` (the force a tyre
    would have, whatever its contact flag), (n_axles, n_p)."""
    v = c.tables
    n_p = state.contact.shape[1]
    if not v.dynamic:
        return np.repeat(v.P[:, None], n_p, axis=1)
    y, yd = state.vehicle[0][v.dof], state.vehicle[1][v.dof]
    return v.P[:, None] + state.q - v.kt[:, None] * y - v.ct[:, None] * yd
