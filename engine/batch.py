"""The study path: amplification factors of many profiles at one speed, and nothing else.

A sweep needs, per crossing, only the extremes over time of the total moment at every node:
:func:`engine.simulate.moment_envelope` (bilateral tyres: the approach as its exact linear map,
only the deck marched) or :func:`engine.simulate.simulate_envelope` (unilateral tyres, which may
lift off on the approach too). :func:`speed_factors` adds what stays the same over a sweep —
bridge model and modal basis, static envelope (:mod:`engine.reuse`), road profiles (their
extent does not depend on the speed, see :func:`engine.simulate.path_extent`) — from small per-process caches, so a
sweep or a study pays for them once per process, in whatever order its work units come.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .bridge import Bridge
from .errors import check_finite_result
from .factors import factor_values
from .integrators import WILSON_THETA, make_integrator
from .reuse import shared_model, shared_static_envelope
from .road import RoadProfile, iso8608_profiles
from .march import profile_columns
from .simulate import moment_envelope, path_extent, simulate_envelope
from .vehicle import Vehicle


@lru_cache(maxsize=8)   # the roads of a whole study (about 50 MB each for 100 profiles)
def _road(roughness: str, seed: int, n_profiles: int, x_start: float,
          x_end: float) -> tuple[RoadProfile, tuple[np.ndarray, np.ndarray]]:
    """The profiles and their transposed heights and slopes (work units of a study come interleaved)."""
    road = iso8608_profiles(roughness, x_start, x_end, n_profiles=n_profiles, seed=seed)
    return road, profile_columns(road)


def speed_factors(bridge: Bridge, vehicle: Vehicle, roughness: str, speed: float, n_profiles: int,
                  seed: int = 1, approach: float = 100.0, dt: float = 0.002, integrator: str = "wilson",
                  theta: float = WILSON_THETA, modes: str | int = "auto",
                  contact: str = "bilateral") -> dict[str, np.ndarray]:
    """Factors of profiles ``0 .. n_profiles - 1`` of ``(roughness, seed)`` crossed at ``speed`` (m/s).

    Returns factor name → (n_profiles,) (dimensionless) in report order, plus
    ``"max_sagging_x"`` / ``"max_hogging_x"`` (m): where the largest total sagging / hogging
    moment of each crossing occurred. Same numbers as :func:`engine.scenario.run_scenario`
    with ``n_profiles`` profiles, to round-off.
    """
    model = shared_model(bridge)
    scheme = make_integrator(integrator, dt, theta)
    road, transposed = _road(roughness, seed, n_profiles, *path_extent(model.length, vehicle, speed, approach, dt))
    if contact == "bilateral":
        m_max, m_min = moment_envelope(model, vehicle, speed, road, approach, scheme, modes, transposed)
    else:
        envelope = simulate_envelope(model, vehicle, speed, road, approach, scheme, modes, contact,
                                     deflections=False, heights=transposed)
        m_max, m_min = envelope.moment_max, envelope.moment_min
    row = factor_values(model, m_max, m_min, shared_static_envelope(bridge, vehicle))
    check_finite_result("factors", *row.values())
    row["max_sagging_x"] = model.x_nodes[np.argmax(m_max, axis=1)]
    row["max_hogging_x"] = model.x_nodes[np.argmin(m_min, axis=1)]
    return row
