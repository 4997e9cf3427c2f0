"""The study path (engine.approach, engine.batch) gives the plain solution's numbers to round-off:
the approach as one linear map equals stepping it, the factor-only envelope equals the
envelope of the dense reference solution, and per-speed factors equal run_scenario's."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from engine.approach import entry_state, impulse_responses
from engine.batch import speed_factors
from engine.bridge import Bridge, build_bridge_model
from engine.coupling import vehicle_tables
from engine.integrators import newmark, wilson
from engine.march import make_crossing, march, profile_columns
from engine.reducers import Histories
from engine.modal import modal_basis
from engine.presets import load_bridge, load_vehicle
from engine.road import RoadProfile, iso8608_profiles
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.dense import simulate_dense
from engine.simulation import crossing_grid, moment_envelope, path_extent

VEHICLES = ["2-axle", "5-axle", "sprung-mass", "moving-force"]


def test_impulse_responses_are_matrix_powers():
    rng = np.random.default_rng(0)
    T, B = 0.3 * rng.standard_normal((4, 4)), rng.standard_normal((4, 2))
    gamma = impulse_responses(T, B, 13)
    assert gamma.shape == (13, 4, 2)
    for j in (0, 1, 5, 12):
        assert np.allclose(gamma[j], np.linalg.matrix_power(T, j) @ B, rtol=1e-12, atol=1e-14)


def test_impulse_responses_do_not_depend_on_their_count_or_the_cache():
    """Bit for bit: the responses of 3000 approach steps computed alone equal the first 3000 of 5000 (one
    table kept per process serves both), so a unit's entry state does not depend on the units before it."""
    from engine import approach

    tables = vehicle_tables(load_vehicle("5-axle"), wilson(0.002))
    T, B = tables.approach_matrices()
    approach._responses.clear()
    alone = impulse_responses(T, B, 3000).copy()
    approach._responses.clear()
    longer = impulse_responses(T, B, 5000)
    assert np.array_equal(impulse_responses(T, B, 3000), alone)          # a slice of the kept table
    assert np.array_equal(longer[:3000], alone) and np.abs(alone).max() > 0
    assert len(approach._responses) == 1 and not longer.flags.writeable


@pytest.mark.parametrize("method", [wilson, newmark])
@pytest.mark.parametrize("name", ["2-axle", "5-axle", "sprung-mass"])
def test_entry_state_equals_stepping_the_approach(name, method):
    model = build_bridge_model(Bridge(spans=(6.0, 6.0), element_length=1.0))
    veh, integ, speed, approach = load_vehicle(name), method(0.005), 15.0, 30.0
    road = iso8608_profiles("C", *path_extent(model.length, veh, speed, approach, integ.dt), n_profiles=3, seed=4)
    c = make_crossing(modal_basis(model, "all", integ.dt), veh, speed, road, approach, integ)
    assert c.first_coupled > 100
    stepped = Histories()
    march(c, stepped)
    first = c.first_coupled
    entry = entry_state(c.tables, speed, road, c.X[:first + 1])
    nv = veh.n_dof
    want_y, want_v = stepped.vehicle_displacements[:, first].T, stepped.vehicle_velocities[:, first].T
    assert np.max(np.abs(want_y)) > 1e-4
    for got, want in ((entry[:nv], want_y), (entry[nv:2 * nv], want_v)):
        assert np.max(np.abs(got - want)) <= 1e-11 * np.max(np.abs(want))


@pytest.mark.parametrize("name", ["5-axle", "sprung-mass"])
def test_entry_state_on_unequal_steps_equals_stepping_the_approach(name):
    """A measured road's grid (unequal steps: its slopes are other differences of the heights), through
    both ways of passing the heights."""
    model = build_bridge_model(Bridge(spans=(6.0, 6.0), element_length=1.0))
    veh, integ, speed, approach = load_vehicle(name), wilson(0.005), 15.0, 30.0
    grid = iso8608_profiles("C", *path_extent(model.length, veh, speed, approach, integ.dt), n_profiles=2, seed=4)
    rng = np.random.default_rng(2)
    x = grid.x + 0.3 * grid.spacing * rng.uniform(-1.0, 1.0, grid.x.size) * (np.arange(grid.x.size) % 3 == 1)
    road = RoadProfile(x, grid.heights, grid.gd_n0)
    assert not road._equal_steps
    c = make_crossing(modal_basis(model, "all", integ.dt), veh, speed, road, approach, integ)
    stepped = Histories()
    march(c, stepped)
    first = c.first_coupled
    nv = veh.n_dof
    want_y, want_v = stepped.vehicle_displacements[:, first].T, stepped.vehicle_velocities[:, first].T
    assert np.max(np.abs(want_y)) > 1e-4
    for columns in (None, profile_columns(road)):
        entry = entry_state(c.tables, speed, road, c.X[:first + 1], columns)
        for got, want in ((entry[:nv], want_y), (entry[nv:2 * nv], want_v)):
            assert np.max(np.abs(got - want)) <= 1e-11 * np.max(np.abs(want))


def test_entry_state_of_a_profile_does_not_depend_on_its_batch():
    """Bit for bit, alone and in batches of 5 and 40 (a BLAS product's sum may depend on the batch's size)."""
    veh, integ, speed = load_vehicle("5-axle"), wilson(0.002), 20.0
    model = build_bridge_model(load_bridge("continuous-2x15"))
    road = iso8608_profiles("B", *path_extent(model.length, veh, speed, 20.0, integ.dt), n_profiles=40, seed=8)
    c = make_crossing(modal_basis(model, "auto", integ.dt), veh, speed, road, 20.0, integ)
    X = c.X[:c.first_coupled + 1]
    batch = entry_state(c.tables, speed, road, X, profile_columns(road))
    for picks in (slice(3, 4), slice(3, 8)):
        part = road.select(picks)
        assert np.array_equal(entry_state(c.tables, speed, part, X, profile_columns(part)), batch[:, picks])
    assert np.abs(batch).max() > 0


@pytest.mark.parametrize("name", VEHICLES)
def test_moment_envelope_equals_dense_reference(name):
    model = build_bridge_model(Bridge(spans=(6.0, 6.0), element_length=1.0))
    veh, integ, speed, approach = load_vehicle(name), wilson(0.005), 20.0, 12.0
    road = iso8608_profiles("B", *path_extent(model.length, veh, speed, approach, integ.dt), n_profiles=2, seed=9)
    extremes = moment_envelope(model, veh, speed, road, approach, integ, modes="all")
    m_max, m_min = extremes.moment_max, extremes.moment_min
    for p in range(2):
        ref = simulate_dense(model, veh, speed, road.select(p), approach, integ).moments[0]
        scale = np.max(np.abs(ref))
        assert np.max(np.abs(m_max[p] - ref.max(axis=0))) < 1e-9 * scale
        assert np.max(np.abs(m_min[p] - ref.min(axis=0))) < 1e-9 * scale


@pytest.mark.parametrize("bridge, vehicle, approach, method", [
    ("continuous-2x15", "5-axle", 40.0, "wilson"),
    ("simply-supported-15", "2-axle", 0.0, "newmark"),
    ("continuous-3x15", "sprung-mass", 10.0, "wilson"),
])
def test_speed_factors_equal_run_scenario(bridge, vehicle, approach, method):
    b, v = load_bridge(bridge), load_vehicle(vehicle)
    scenario = Scenario(bridge=b, vehicle=v, speed=72 * KMH, road=RoadSpec(roughness="B", seed=5),
                        approach=approach, integrator=method)
    run = run_scenario(scenario, n_profiles=4, histories=False)
    row = speed_factors(scenario, 4)
    assert list(row)[:len(run.factors.values)] == list(run.factors.values)
    for name, values in run.factors.values.items():
        assert np.allclose(row[name], values, rtol=1e-11, atol=0), name
    assert np.array_equal(row["max_sagging_x"], run.factors.max_total_sagging_x)
    assert np.array_equal(row["max_hogging_x"], run.factors.max_total_hogging_x)


def test_road_extent_does_not_depend_on_speed():
    veh = load_vehicle("5-axle")
    extents = {path_extent(30.0, veh, v * KMH, 100.0, 0.002) for v in (10, 55.36, 120)}
    assert len(extents) == 1
    # and it covers every axle position of every crossing
    x0, x1 = extents.pop()
    for v in (10, 120):
        _, front = crossing_grid(30.0, veh, v * KMH, 100.0, 0.002)
        X = front[:, None] - veh.axle_offsets[None, :]
        assert X.min() >= x0 - 1e-9 and X.max() <= x1


@pytest.mark.parametrize("bridge", ["simply-supported-15", "continuous-2x15"])
@pytest.mark.parametrize("vehicle", ["2-axle", "5-axle"])
def test_study_factors_equal_the_dense_solution_for_the_paper_pairs(bridge, vehicle):
    """The published study's pairs, two speeds each: the study path (batch of two profiles, approach
    as a linear map) against the plain coupled solution assembled in physical coordinates, to 1e-9.

    Before the modes were refined (``engine.eigen.refine_modes``) this needed 3e-9: LAPACK's ω₁² of
    ``simply-supported-15`` was off by 8.7e-10 (its error is about ε·λ_max, λ_max/λ₁ ≈ 2e7), the 5-axle
    truck's factor at 60 km/h by 1.08e-9 on an AMD Zen 3 machine, and by up to 3.3e-9 with OpenBLAS's
    kernels forced in turn; refined, these factors are within 5.4e-11 of the dense solution whichever of
    OpenBLAS's kernels (Haswell, Sandybridge, Prescott, Zen) is forced."""
    from engine.factors import amplification_factors, static_envelope
    from engine.simulation import Envelope

    b, v = load_bridge(bridge), load_vehicle(vehicle)
    model = build_bridge_model(b)
    static = static_envelope(model, v)
    for speed_kmh in (60.0, 110.0):
        speed = speed_kmh * KMH
        row = speed_factors(Scenario(bridge=b, vehicle=v, speed=speed, road=RoadSpec(roughness="B", seed=3),
                                     approach=5.0, modes="all"), 2)
        road = iso8608_profiles("B", *path_extent(model.length, v, speed, 5.0, 0.002), n_profiles=2, seed=3)
        dense = simulate_dense(model, v, speed, road.select(1), 5.0, wilson())
        reference = amplification_factors(model, Envelope.from_run(dense), static)
        for name, value in reference.values.items():
            assert row[name][1] == pytest.approx(value[0], rel=1e-9), (name, speed_kmh)
        assert row["max_sagging_x"][1] == reference.max_total_sagging_x[0]
        assert row["max_hogging_x"][1] == reference.max_total_hogging_x[0]


def test_rougher_classes_are_the_first_class_scaled_unless_a_redraw_changed_the_phases():
    """The premise of crossing several classes in one march: with the same seed, class B's profile k is
    class A's scaled by sqrt(G_d ratio) — except profile 84 of seed 1, whose class-B G_d(n0) was redrawn."""
    from engine.iso8608 import gd_draws

    a = iso8608_profiles("A", -5.0, 40.0, n_profiles=86, seed=1)
    b = iso8608_profiles("B", -5.0, 40.0, n_profiles=86, seed=1)
    gd_a, draws_a = gd_draws("A", 1, 86)
    gd_b, draws_b = gd_draws("B", 1, 86)
    assert np.array_equal(gd_a, a.gd_n0) and np.array_equal(gd_b, b.gd_n0)
    assert np.flatnonzero(draws_a != draws_b).tolist() == [84]
    scaled = np.sqrt(gd_b / gd_a)[:, None] * a.heights
    same = draws_a == draws_b
    assert np.max(np.abs(scaled[same] - b.heights[same])) < 1e-12 * np.max(np.abs(b.heights))   # the transform's rounding
    assert np.max(np.abs(scaled[84] - b.heights[84])) > 1e-3 * np.max(np.abs(b.heights[84]))


def test_classes_crossed_in_one_march_equal_each_class_alone():
    """engine.batch.class_factors against speed_factors class by class, 85 profiles so that profile 84
    (phases of its own in classes B and C) is a lane of its own: the first class bit for bit, the others
    and the smooth road (scale 0) to round-off."""
    from engine.batch import class_factors, shared_roads

    classes = ("A", "B", "smooth", "C")
    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("2-axle"), speed=90 * KMH,
                        road=RoadSpec(roughness="A", seed=1), approach=5.0)
    rows = class_factors(scenario, classes, 85)
    assert list(rows) == list(classes)
    model = build_bridge_model(scenario.bridge)
    shared = shared_roads(classes, 1, 85, *path_extent(model.length, scenario.vehicle, scenario.speed, 5.0, 0.002))
    assert shared.extra == (("B", 84), ("C", 84)) and shared.road.n_profiles == 85 + 2 + 1
    for c in classes:
        alone = speed_factors(dataclasses.replace(scenario, road=RoadSpec(roughness=c, seed=1)), 85)
        assert list(alone) == list(rows[c])
        for name, values in alone.items():
            if c == "A":
                assert np.array_equal(rows[c][name], values), (c, name)
            elif name.endswith("_x"):
                assert np.mean(rows[c][name] == values) > 0.95, (c, name)   # a node, unless a near tie
            else:
                np.testing.assert_allclose(rows[c][name], values, rtol=1e-11, atol=0, err_msg=f"{c} {name}")


@pytest.mark.parametrize("n_profiles", [5, 11])
def test_classes_crossed_in_one_march_with_a_batch_off_the_padding(n_profiles):
    """As above with batches of 5 + 1 and 11 + 1 roads: not multiples of the envelope products' column
    padding (8), so that the smooth road's lane, whose totals the other classes are scaled about, is not
    the buffers' last column."""
    from engine.batch import class_factors

    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("5-axle"), speed=70 * KMH,
                        road=RoadSpec(roughness="A", seed=3), approach=5.0)
    rows = class_factors(scenario, ("A", "B"), n_profiles)
    for c in ("A", "B"):
        alone = speed_factors(dataclasses.replace(scenario, road=RoadSpec(roughness=c, seed=3)), n_profiles)
        for name, values in alone.items():
            if not name.endswith("_x"):
                np.testing.assert_allclose(rows[c][name], values, rtol=1e-11, atol=0, err_msg=f"{c} {name}")


def test_the_study_path_refuses_a_road_that_is_not_random():
    """The factors of many profiles draw the profiles from the road's class and seed: a scenario with a bump
    (or a ramp, or a file) is an error naming the road, not silently a class-B study."""
    from engine.batch import class_factors
    from engine.errors import InputError

    bump = Scenario(bridge=load_bridge("simply-supported-15"), vehicle=load_vehicle("2-axle"), speed=20.0,
                    road=RoadSpec(kind="bump", height=0.05, length=1.0, position=5.0), approach=5.0)
    with pytest.raises(InputError, match="^road: the factors of many profiles need a random road .* 'bump'"):
        speed_factors(bump, 2)
    with pytest.raises(InputError, match="^road: "):
        class_factors(bump, ("A", "B"), 2)
