"""The study path: amplification factors of many profiles at one speed, and nothing else.

A sweep needs, per crossing, only the extremes over time of the total moment at every node (and of
the shear force at the nodes next to the supports, for the shear factors):
:func:`engine.simulation.moment_envelope` (bilateral tyres: the approach as its exact linear map,
only the deck marched) or :func:`engine.simulation.simulate_envelope` (unilateral tyres, which may
lift off on the approach too). :func:`speed_factors` adds what stays the same over a sweep —
bridge model and modal basis, static envelope (:mod:`engine.reuse`), road profiles (their
extent does not depend on the speed, see :func:`engine.simulation.path_extent`) — from small per-process caches, so a
sweep or a study pays for them once per process, in whatever order its work units come.

:func:`class_factors` crosses several roughness classes in one march (bilateral tyres): the
crossing is linear in the road, and the classes' profiles of one seed are, but for a few, the same
roads scaled (:func:`engine.iso8608.gd_draws`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .errors import InputError, check_finite_result
from .factors import factor_values, shear_sections
from .iso8608 import gd_draws
from .march import profile_columns
from .reuse import shared_model, shared_static_envelope
from .road import RoadProfile, iso8608_profiles
from .scenario import RoadSpec, Scenario
from .simulation import moment_envelope, path_extent, simulate_envelope

SHEAR_PREFIX = "shear_"   # a work unit's shear factors: "shear_V0R", … (the name after it as in engine.factors.shear_sections)


@lru_cache(maxsize=8)   # the roads of a whole study (about 50 MB each for 100 profiles)
def _road(roughness: str, seed: int, n_profiles: int, x_start: float,
          x_end: float) -> tuple[RoadProfile, tuple[np.ndarray, np.ndarray]]:
    """The profiles and their transposed heights and slopes (work units of a study come interleaved)."""
    road = iso8608_profiles(roughness, x_start, x_end, n_profiles=n_profiles, seed=seed)
    return road, profile_columns(road)


def speed_factors(scenario: Scenario, n_profiles: int) -> dict[str, np.ndarray]:
    """Factors of profiles ``0 .. n_profiles - 1`` of ``scenario``'s random road (ISO 8608 class and seed).

    Returns factor name → (n_profiles,) (dimensionless) in report order, then the shear factors next
    to the supports (``"shear_V0R"``, …: largest total |V| / largest static |V| at the node), plus
    ``"max_sagging_x"`` / ``"max_hogging_x"`` (m): where the largest total sagging / hogging
    moment of each crossing occurred. Same numbers as :func:`engine.scenario.run_scenario`
    with ``n_profiles`` profiles, to round-off.
    """
    s = scenario
    _random_road(s)
    model = shared_model(s.bridge)
    scheme = s.make_integrator()
    road, columns = _road(s.road.roughness, s.road.seed, n_profiles,
                          *path_extent(model.length, s.vehicle, s.top_speed, s.approach, s.dt))
    nodes = _shear_nodes(model)
    if s.contact == "bilateral" and s.acceleration == 0.0:       # the approach as its linear map
        e = moment_envelope(model, s.vehicle, s.speed, road, s.approach, scheme, s.modes, columns, shear_nodes=nodes)
        return _row(s, e.moment_max, e.moment_min, e.shear_max, e.shear_min)
    envelope = simulate_envelope(model, s.vehicle, s.speed, road, s.approach, scheme, s.modes, s.contact,
                                 deflections=False, heights=columns, acceleration=s.acceleration, shears=True)
    return _row(s, envelope.moment_max, envelope.moment_min, envelope.shear_max[:, nodes], envelope.shear_min[:, nodes])


def _random_road(scenario: Scenario) -> None:
    """:class:`InputError` unless ``scenario``'s road is random (ISO 8608): the profiles here are drawn from
    its class and seed, never a bump, a ramp or a file."""
    if scenario.road.kind != "iso8608":
        raise InputError(f"road: the factors of many profiles need a random road (kind iso8608), got kind "
                         f"{scenario.road.kind!r}")


def _shear_nodes(model) -> np.ndarray:
    """The nodes next to the supports (:func:`engine.factors.shear_sections`), in its order."""
    return np.array(list(shear_sections(model).values()), dtype=np.int64)


@dataclass(frozen=True)
class SharedRoads:
    """The roads of several roughness classes as one batch (:func:`shared_roads`).

    ``road``'s profiles are the reference class's ``0 .. n_ref - 1``, then the profiles ``extra``
    (class, index) whose phases differ from the reference's, then a smooth road;
    ``scales[c, k]`` (n_others, n_ref) makes class ``others[c]``'s profile k ``scales[c, k]`` times
    reference profile k (``sqrt`` of their ``G_d(n0)`` ratio; 0 for ``"smooth"``).
    """

    reference: str
    others: tuple[str, ...]
    scales: np.ndarray
    extra: tuple[tuple[str, int], ...]
    road: RoadProfile
    columns: tuple[np.ndarray, np.ndarray]


@lru_cache(maxsize=4)   # one per (bridge, vehicle) of a study: the path's extent does not depend on the speed
def shared_roads(classes: tuple[str, ...], seed: int, n_profiles: int, x_start: float, x_end: float) -> SharedRoads:
    """Profiles ``0 .. n_profiles - 1`` of every class of ``classes`` (canonical names; the first rough
    one is the reference) over ``[x_start, x_end]`` (m), as one :class:`SharedRoads` batch."""
    reference = next(c for c in classes if c != "smooth")
    others = tuple(c for c in classes if c != reference)
    base = iso8608_profiles(reference, x_start, x_end, n_profiles=n_profiles, seed=seed)
    gd_reference, draws_reference = gd_draws(reference, seed, n_profiles)
    scales, extra, heights = np.zeros((len(others), n_profiles)), [], [base.heights]
    for c, name in enumerate(others):
        gd, draws = gd_draws(name, seed, n_profiles)
        same = (draws == draws_reference) | (name == "smooth")
        scales[c] = np.where(same, np.sqrt(gd / gd_reference), 1.0)
        for k in np.flatnonzero(~same):
            extra.append((name, int(k)))
            heights.append(iso8608_profiles(name, x_start, x_end, seed=seed, first_index=int(k)).heights)
    heights.append(np.zeros((1, base.x.size)))
    heights = np.concatenate(heights)
    road = RoadProfile(base.x, heights, np.zeros(len(heights)), base.label)
    return SharedRoads(reference, others, scales, tuple(extra), road, profile_columns(road))


def class_factors(scenario: Scenario, classes: tuple[str, ...], n_profiles: int) -> dict[str, dict[str, np.ndarray]]:
    """:func:`speed_factors` of ``scenario`` for every roughness class of ``classes`` (canonical names,
    ``scenario``'s seed), as class → row.

    With bilateral tyres all classes share one march — of the first rough class's profiles, the
    few other profiles whose phases differ, and a smooth road — and the other classes' moments are
    those scaled (:class:`engine.reducers.MomentEnvelope`): the crossing is linear in the road.
    Equal to :func:`speed_factors` class by class to round-off; the first rough class's numbers are
    the same arithmetic. Unilateral tyres, an accelerating vehicle or a single class run class by class.
    """
    s = scenario
    _random_road(s)
    rough = [c for c in classes if c != "smooth"]
    if s.contact != "bilateral" or s.acceleration != 0.0 or len(classes) == 1 or not rough:
        return {c: speed_factors(replace(s, road=RoadSpec(roughness=c, seed=s.road.seed)), n_profiles)
                for c in classes}
    model = shared_model(s.bridge)
    shared = shared_roads(tuple(classes), s.road.seed, n_profiles,
                          *path_extent(model.length, s.vehicle, s.speed, s.approach, s.dt))
    e = moment_envelope(model, s.vehicle, s.speed, shared.road, s.approach, s.make_integrator(), s.modes,
                        shared.columns, shared.scales, _shear_nodes(model))
    reference = (e.moment_max, e.moment_min, e.shear_max, e.shear_min)
    extremes = {shared.reference: tuple(a[:n_profiles] for a in reference)}
    for c, name in enumerate(shared.others):
        extremes[name] = (e.scaled_max[c], e.scaled_min[c], e.scaled_shear_max[c], e.scaled_shear_min[c])
    for lane, (name, k) in enumerate(shared.extra, start=n_profiles):
        for scaled, lanes in zip(extremes[name], reference):
            scaled[k] = lanes[lane]
    return {name: _row(s, *extremes[name]) for name in classes}


def _row(scenario: Scenario, m_max: np.ndarray, m_min: np.ndarray, v_max: np.ndarray,
         v_min: np.ndarray) -> dict[str, np.ndarray]:
    """Factors, the locations of the largest total moments (from the moment extremes (n_p, n_nodes), N·m)
    and the shear factors next to the supports (from the shear extremes (n_p, n_shear), N, at
    :func:`_shear_nodes`): ``shear_<name>`` = largest total |V| / largest static |V| there, as
    :class:`engine.factors.ShearResult`'s factor."""
    model = shared_model(scenario.bridge)
    static = shared_static_envelope(scenario.bridge, scenario.vehicle)
    row = factor_values(model, m_max, m_min, static)
    for j, (name, node) in enumerate(shear_sections(model).items()):
        static_shear = max(float(static.shear_max[node]), float(-static.shear_min[node]))
        row[SHEAR_PREFIX + name] = np.maximum(v_max[:, j], -v_min[:, j]) / static_shear
    check_finite_result("factors", *row.values())
    row["max_sagging_x"] = model.x_nodes[np.argmax(m_max, axis=1)]
    row["max_hogging_x"] = model.x_nodes[np.argmin(m_min, axis=1)]
    return row
