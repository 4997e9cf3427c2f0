"""The same equations give the same numbers however they are solved: the compiled modal kernel
with every mode kept vs the dense physical-coordinate reference (bilateral and unilateral tyres),
batched vs one profile at a time, and the on-the-fly envelope vs the envelope of the histories."""

from __future__ import annotations

import numpy as np
import pytest

from engine.bridge import Bridge, build_bridge_model
from engine.integrators import newmark, wilson
from engine.presets import load_bridge, load_vehicle
from engine.road import iso8608_profiles
from engine.dense import simulate_dense
from engine.simulation import Envelope, check_finite_run, path_extent, simulate, simulate_envelope

VEHICLES = ["2-axle", "5-axle", "sprung-mass", "moving-force"]
INTEGRATORS = {"wilson": lambda: wilson(0.005), "newmark": lambda: newmark(0.005)}
SPEED = 20.0  # m/s; with Δt = 5 ms: 0.1 m per step, 120-370 steps on the small bridges


@pytest.fixture(scope="module")
def two_span():
    return build_bridge_model(Bridge(spans=(6.0, 6.0), element_length=1.0))


@pytest.fixture(scope="module")
def three_span():
    return build_bridge_model(Bridge(spans=(6.0, 6.0, 6.0), element_length=1.0))


def _road(model, vehicle, speed, approach, dt, n_profiles=1, seed=11):
    return iso8608_profiles("B", *path_extent(model.length, vehicle, speed, approach, dt),
                            n_profiles=n_profiles, seed=seed)


def _rel(a, b):
    scale = np.max(np.abs(b))
    return np.max(np.abs(a - b)) / scale if scale > 0 else np.max(np.abs(a - b))


def _assert_same(fast, ref, vehicle, tol):
    assert fast.moments.shape == ref.moments.shape
    assert np.array_equal(fast.time, ref.time) and np.array_equal(fast.front_position, ref.front_position)
    assert np.max(np.abs(ref.moments)) > 0
    assert _rel(fast.moments, ref.moments) < tol
    assert _rel(fast.shears, ref.shears) < tol
    assert _rel(fast.deflection, ref.deflection) < tol
    # dynamic part of the contact forces (the static P would hide errors)
    assert _rel(fast.contact_forces - vehicle.static_loads, ref.contact_forces - vehicle.static_loads) < tol
    if vehicle.n_dof:
        assert np.max(np.abs(ref.vehicle_displacements)) > 0
        assert _rel(fast.vehicle_displacements, ref.vehicle_displacements) < tol
        assert _rel(fast.vehicle_velocities, ref.vehicle_velocities) < tol
    assert np.array_equal(fast.static_moments, ref.static_moments)
    assert np.array_equal(fast.static_shears, ref.static_shears)


@pytest.mark.parametrize("method", list(INTEGRATORS))
@pytest.mark.parametrize("name", VEHICLES)
def test_fast_equals_dense_two_spans(two_span, name, method):
    veh = load_vehicle(name)
    integ = INTEGRATORS[method]()
    road = _road(two_span, veh, SPEED, 5.0, integ.dt)
    fast = simulate(two_span, veh, SPEED, road, approach=5.0, integrator=integ, modes="all")
    ref = simulate_dense(two_span, veh, SPEED, road, approach=5.0, integrator=integ)
    assert 100 < fast.n_steps < 400
    _assert_same(fast, ref, veh, 1e-9)


@pytest.mark.parametrize("method", list(INTEGRATORS))
@pytest.mark.parametrize("name", ["2-axle", "5-axle"])
def test_fast_equals_dense_zero_approach(two_span, name, method):
    """approach = 0: the coupled march starts at the first step (rear axles still on the road)."""
    veh = load_vehicle(name)
    integ = INTEGRATORS[method]()
    road = _road(two_span, veh, SPEED, 0.0, integ.dt, seed=12)
    fast = simulate(two_span, veh, SPEED, road, approach=0.0, integrator=integ, modes="all")
    ref = simulate_dense(two_span, veh, SPEED, road, approach=0.0, integrator=integ)
    assert fast.front_position[0] == 0.0
    _assert_same(fast, ref, veh, 1e-9)


@pytest.mark.parametrize("name", ["5-axle", "sprung-mass"])
def test_fast_equals_dense_three_spans(three_span, name):
    veh = load_vehicle(name)
    integ = wilson(0.005)
    road = _road(three_span, veh, SPEED, 5.0, integ.dt, seed=13)
    fast = simulate(three_span, veh, SPEED, road, approach=5.0, integrator=integ, modes="all")
    ref = simulate_dense(three_span, veh, SPEED, road, approach=5.0, integrator=integ)
    _assert_same(fast, ref, veh, 1e-9)


def test_fast_equals_dense_preset_two_span_two_axle_100kmh():
    """The paper's case: continuous-2x15, 2-axle truck, 100 km/h, 100 m approach, Δt = 2 ms.

    With 0.5 m elements one static solve K⁻¹f by a direct solver and by LAPACK's all-mode
    eigen-decomposition differed by ~4e-10 in the moments; with the refined modes
    (``engine.eigen.refine_modes``) by about 5e-12, and the whole crossing agrees to about 1e-10.
    """
    model = build_bridge_model(load_bridge("continuous-2x15"))
    veh = load_vehicle("2-axle")
    speed = 100 / 3.6
    road = _road(model, veh, speed, 100.0, 0.002, seed=3)
    fast = simulate(model, veh, speed, road, modes="all")
    ref = simulate_dense(model, veh, speed, road)
    assert fast.front_position[0] == -100.0 and fast.n_steps > 2000
    _assert_same(fast, ref, veh, 1e-9)


@pytest.mark.parametrize("modes", ["all", "auto"])
@pytest.mark.parametrize("n_profiles", [3, 150])
@pytest.mark.parametrize("name", ["2-axle", "5-axle"])
def test_batched_equals_single_profile_runs(two_span, name, n_profiles, modes):
    """150 profiles also changes the block length and the loop order of the small products."""
    veh = load_vehicle(name)
    integ = wilson(0.005)
    approach = 30.0
    road = _road(two_span, veh, SPEED, approach, integ.dt, n_profiles=n_profiles, seed=21)
    batch = simulate(two_span, veh, SPEED, road, approach=approach, integrator=integ, modes=modes)
    assert batch.moments.shape[0] == n_profiles
    picks = range(n_profiles) if n_profiles <= 3 else (0, 77, n_profiles - 1)
    for i in picks:
        one = simulate(two_span, veh, SPEED, road.select(i), approach=approach, integrator=integ, modes=modes)
        for field in ("moments", "deflection", "vehicle_displacements", "vehicle_velocities"):
            assert _rel(getattr(batch, field)[i], getattr(one, field)[0]) < 1e-12, field
        assert _rel(batch.contact_forces[i] - veh.static_loads, one.contact_forces[0] - veh.static_loads) < 1e-12
    # the profiles really differ (so the comparison is not trivially satisfied)
    assert _rel(batch.moments[0], batch.moments[1]) > 1e-3


@pytest.mark.parametrize("modes", ["all", "auto"])
@pytest.mark.parametrize("method", list(INTEGRATORS))
@pytest.mark.parametrize("name", VEHICLES)
def test_envelope_equals_envelope_of_run(two_span, name, method, modes):
    veh = load_vehicle(name)
    integ = INTEGRATORS[method]()
    approach = 5.0
    road = _road(two_span, veh, SPEED, approach, integ.dt, n_profiles=4, seed=31)
    run = simulate(two_span, veh, SPEED, road, approach=approach, integrator=integ, modes=modes)
    env = simulate_envelope(two_span, veh, SPEED, road, approach=approach, integrator=integ, modes=modes)
    ref = Envelope.from_run(run)
    for field in ("moment_max", "moment_min", "deflection_min", "contact_min"):
        got, want = getattr(env, field), getattr(ref, field)
        assert got.shape == want.shape, field
        assert _rel(got, want) < 1e-12, field
    # and the envelope is what it claims to be
    assert np.all(ref.moment_max >= ref.moment_min)
    assert np.allclose(ref.moment_max, run.moments.max(axis=1))
    assert np.min(ref.deflection_min) < 0
    assert np.all(ref.contact_min <= veh.static_loads)


@pytest.mark.parametrize("modes", ["all", "auto"])
def test_envelope_of_a_profile_does_not_depend_on_its_batch(modes):
    """Bit for bit: a profile alone, in a batch of 3 and in a batch of 11 (the envelope's matrix products
    by BLAS would otherwise sum a column in an order that depends on the batch from 24 modes on)."""
    model = build_bridge_model(load_bridge("continuous-2x15"))
    veh, integ = load_vehicle("5-axle"), wilson(0.002)
    road = _road(model, veh, SPEED, 5.0, integ.dt, n_profiles=11, seed=17)
    kw = dict(approach=5.0, integrator=integ, modes=modes, shears=True)
    batch = simulate_envelope(model, veh, SPEED, road, **kw)
    alone = simulate_envelope(model, veh, SPEED, road.select(0), **kw)
    three = simulate_envelope(model, veh, SPEED, road.select(slice(4, 7)), **kw)
    for field in ("moment_max", "moment_min", "deflection_min", "shear_max", "shear_min"):
        got = getattr(batch, field)
        assert np.array_equal(getattr(alone, field)[0], got[0]), field
        assert np.array_equal(getattr(three, field), got[4:7]), field
    assert _rel(batch.moment_max[0], batch.moment_max[1]) > 1e-3        # the profiles differ


def test_fast_equals_dense_across_block_boundaries(two_span):
    """One profile, slow 5-axle: > 2048 coupled steps, i.e. many blocks of the march."""
    veh = load_vehicle("5-axle")
    integ = wilson(0.002)
    speed = 5.0
    road = _road(two_span, veh, speed, 5.0, integ.dt, seed=41)
    fast = simulate(two_span, veh, speed, road, approach=5.0, integrator=integ, modes="all")
    ref = simulate_dense(two_span, veh, speed, road, approach=5.0, integrator=integ)
    on_deck = np.any((fast.axle_positions >= 0) & (fast.axle_positions <= two_span.length), axis=1)
    assert np.count_nonzero(on_deck) > 2048
    _assert_same(fast, ref, veh, 1e-9)


@pytest.mark.parametrize("approach", [0.0, 7.0])
def test_the_bridge_is_exactly_at_rest_before_first_moving(two_span, approach):
    """Before an axle reaches the deck the bridge does not move at all; the envelope, which reads only the
    rows from ``first_moving`` on, is the envelope of every row."""
    vehicle = load_vehicle("5-axle")
    run = simulate(two_span, vehicle, SPEED, _road(two_span, vehicle, SPEED, approach, 0.005, n_profiles=2),
                   approach, wilson(0.005))
    first_axle = run.axle_positions[:, 0]
    assert run.first_moving == int(np.argmax(first_axle[1:] >= 0.0)) + 1      # the step that brings it on
    assert (run.first_moving > 3) == (approach > 0)
    for name in ("moments", "shears", "deflection", "static_moments", "static_shears"):
        history = getattr(run, name)
        rest = history[:, :run.first_moving] if history.ndim == 3 else history[:run.first_moving]
        assert np.all(rest == 0.0), name
    assert np.any(run.moments[:, run.first_moving] != 0.0)
    envelope = Envelope.from_run(run)
    np.testing.assert_array_equal(envelope.moment_max, run.moments.max(axis=1))
    np.testing.assert_array_equal(envelope.moment_min, run.moments.min(axis=1))
    np.testing.assert_array_equal(envelope.shear_max, run.shears.max(axis=1))
    np.testing.assert_array_equal(envelope.shear_min, run.shears.min(axis=1))
    np.testing.assert_array_equal(envelope.deflection_min, run.deflection.min(axis=1))
    run.moments[1, run.first_moving, 3] = np.nan                 # the first row that may move is checked
    with pytest.raises(FloatingPointError, match="run: the result contains NaN or inf"):
        check_finite_run(run)
