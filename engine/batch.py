"""The study path: amplification factors of many profiles at one speed, and nothing else.

A sweep needs, per crossing, only the extremes over time of the total moment at
every node. :func:`moment_envelope` computes them with the same equations and
scheme as :func:`engine.simulate.simulate`, to round-off, but

* the approach is one linear map of the road heights (:func:`engine.approach.entry_state`)
  instead of thousands of steps, and the road is sampled on the deck only;
* no deflection, contact-force or vehicle history is formed.

:func:`speed_factors` adds what stays the same over a sweep — bridge model, static
envelope, road profiles (their extent does not depend on the speed, see
:func:`engine.simulate.path_extent`) — from a small per-process cache, so a
sweep or a study pays for them once per process, in whatever order its work
units come.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .approach import entry_state
from .bridge import Bridge, BridgeModel, build_bridge_model
from .errors import check_finite_result
from .factors import StaticEnvelope, factor_values, static_envelope
from .integrators import WILSON_THETA, Integrator, make_integrator
from .marching import first_coupled_step, march
from .road import RoadProfile, iso8608_profiles
from .simulate import crossing_grid, path_extent
from .vehicle import Vehicle


def moment_envelope(model: BridgeModel, vehicle: Vehicle, speed: float, road: RoadProfile,
                    approach: float, integrator: Integrator,
                    transposed: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Largest and smallest total moment (N·m, sagging positive) at every node over a crossing.

    Same arguments as :func:`engine.simulate.simulate` (``transposed``: see :func:`deck_loads`);
    returns two (n_p, n_nodes) arrays, equal to the extremes of ``simulate(...).moments`` over
    time (the bridge at rest gives 0).
    """
    _, front = crossing_grid(model.length, vehicle, speed, approach, integrator.dt)
    X = front[:, None] - vehicle.axle_offsets[None, :]
    first = first_coupled_step(model.length, X)
    entry = entry_state(vehicle, integrator, speed, road, X[:first + 1])
    X_deck = X[first:]
    loads = deck_loads(vehicle, speed, road, X_deck, transposed)
    to_m = model.moment_matrix @ model.modes
    n_p = road.n_profiles
    m_max = np.zeros((model.n_nodes, n_p))
    m_min = np.zeros((model.n_nodes, n_p))
    for blk in march(model, vehicle, X_deck, loads, None, integrator, entry=entry):
        moments = to_m @ blk.eta                                     # (n, n_nodes, n_p)
        np.maximum(m_max, moments.max(axis=0), out=m_max)
        np.minimum(m_min, moments.min(axis=0), out=m_min)
    check_finite_result("run", m_max, m_min)
    return m_max.T.copy(), m_min.T.copy()


def deck_loads(vehicle: Vehicle, speed: float, road: RoadProfile, X: np.ndarray,
               transposed: tuple[np.ndarray, np.ndarray] | None = None):
    """``loads(t0, t1)`` for :func:`engine.marching.march`: the road forces of steps ``t0 .. t1-1``.

    Returns ``(g, f_axle)``, each (t1 - t0, n_axles, n_p) in N: ``f_axle = K_t·r + C_t·ṙ`` on the
    axle DOFs and ``g = −P − f_axle`` on the deck (same arithmetic as the whole-crossing inputs
    of :func:`engine.simulate.simulate`), sampled block by block from ``X`` (n_t, n_axles) in m.
    ``transposed``: the road's heights and slopes as (n_samples, n_p) C arrays, if already made.
    """
    n_axles = X.shape[1]
    index, weight = road.interpolation(X)
    weight = weight[:, None]
    heights, slopes = transposed if transposed is not None else _transposed(road)
    kt, ct = vehicle.tyre_stiffness[:, None], vehicle.tyre_damping[:, None]
    static = vehicle.static_loads[:, None]

    def loads(t0: int, t1: int) -> tuple[np.ndarray, np.ndarray]:
        rows = slice(t0 * n_axles, t1 * n_axles)
        j, t = index[rows], weight[rows]
        r = heights[j]
        r += (heights[j + 1] - r) * t
        slope = slopes[j]
        slope += (slopes[j + 1] - slope) * t
        f_axle = kt * r.reshape(t1 - t0, n_axles, -1) + ct * (speed * slope.reshape(t1 - t0, n_axles, -1))
        return -static - f_axle, f_axle

    return loads


def _transposed(road: RoadProfile) -> tuple[np.ndarray, np.ndarray]:
    """Heights and slopes as (n_samples, n_p) C arrays (one profile column per sample row).

    The last road's arrays are kept (for direct callers; :func:`speed_factors` keeps its own);
    the slot is replaced as a whole, so concurrent callers never see another road's arrays.
    """
    global _last_transposed
    cached = _last_transposed
    if cached is not None and cached[0] is road:
        return cached[1]
    values = (np.ascontiguousarray(road.heights.T), np.ascontiguousarray(road.slopes.T))
    _last_transposed = (road, values)
    return values


_last_transposed: tuple[RoadProfile, tuple[np.ndarray, np.ndarray]] | None = None


@lru_cache(maxsize=4)
def _model(bridge: Bridge) -> BridgeModel:
    return build_bridge_model(bridge)


@lru_cache(maxsize=8)
def _static(bridge: Bridge, vehicle: Vehicle) -> StaticEnvelope:
    return static_envelope(_model(bridge), vehicle)


@lru_cache(maxsize=8)   # the roads of a whole study (about 50 MB each for 100 profiles)
def _road(roughness: str, seed: int, n_profiles: int, x_start: float,
          x_end: float) -> tuple[RoadProfile, tuple[np.ndarray, np.ndarray]]:
    """The profiles and their transposed heights and slopes (work units of a study come interleaved)."""
    road = iso8608_profiles(roughness, x_start, x_end, n_profiles=n_profiles, seed=seed)
    return road, (np.ascontiguousarray(road.heights.T), np.ascontiguousarray(road.slopes.T))


def speed_factors(bridge: Bridge, vehicle: Vehicle, roughness: str, speed: float, n_profiles: int,
                  seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
                  theta: float = WILSON_THETA) -> dict[str, np.ndarray]:
    """Factors of profiles ``0 .. n_profiles - 1`` of ``(roughness, seed)`` crossed at ``speed`` (m/s).

    Returns factor name → (n_profiles,) (dimensionless) in report order, plus
    ``"max_sagging_x"`` / ``"max_hogging_x"`` (m): where the largest total sagging / hogging
    moment of each crossing occurred. Same numbers as :func:`engine.scenario.run_scenario`
    with ``n_profiles`` profiles, to round-off.
    """
    model = _model(bridge)
    scheme = make_integrator(integrator, dt, theta)
    road, transposed = _road(roughness, seed, n_profiles, *path_extent(model.length, vehicle, speed, approach, dt))
    m_max, m_min = moment_envelope(model, vehicle, speed, road, approach, scheme, transposed)
    row = factor_values(model, m_max, m_min, _static(bridge, vehicle))
    check_finite_result("factors", *row.values())
    row["max_sagging_x"] = model.x_nodes[np.argmax(m_max, axis=1)]
    row["max_hogging_x"] = model.x_nodes[np.argmin(m_min, axis=1)]
    return row
