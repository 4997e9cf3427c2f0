"""A vehicle accelerating or braking at a constant rate (docs/model.md §2.1): positions, the kernel against
the dense solver, the load transfer of braking in the quasi-static limit, and the vehicle that would stop."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from engine.bridge import build_bridge_model
from engine.errors import InputError
from engine.integrators import wilson
from engine.presets import load_bridge, load_vehicle
from engine.road import iso8608_profiles
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.dense import simulate_dense
from engine.simulation import path_extent, simulate
from explorer.cli import main

H = 1.5   # m, height of the truck body's centre of gravity above the road


def _truck():
    truck = load_vehicle("2-axle")
    return dataclasses.replace(truck, bodies=(dataclasses.replace(truck.bodies[0], cg_height=H),))


def test_zero_acceleration_is_the_constant_speed_run_exactly():
    base = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=_truck(), speed=70 * KMH,
                    road=RoadSpec(roughness="B", seed=4), approach=20.0)
    still = run_scenario(base).result
    zero = run_scenario(dataclasses.replace(base, acceleration=0.0)).result
    for name in ("moments", "shears", "contact_forces", "vehicle_displacements"):
        assert np.array_equal(getattr(still, name), getattr(zero, name)), name
    assert np.array_equal(still.front_position, -20.0 + 70 * KMH * still.time)


@pytest.mark.parametrize("acceleration", [-1.5, 1.5])
def test_positions_follow_the_constant_acceleration_and_the_run_ends_as_the_last_axle_leaves(acceleration):
    scenario = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=_truck(), speed=60 * KMH,
                        road=RoadSpec(roughness="smooth"), approach=30.0, acceleration=acceleration)
    run = run_scenario(scenario).result
    t = run.time
    np.testing.assert_allclose(run.front_position, -30.0 + 60 * KMH * t + 0.5 * acceleration * t**2, rtol=0,
                               atol=1e-12)
    last = run.axle_positions[:, -1]
    assert last[-1] >= 30.0 and last[-2] < 30.0


@pytest.mark.parametrize("acceleration", [-3.0, 2.0])
def test_the_kernel_equals_the_dense_solver_when_accelerating(acceleration):
    model = build_bridge_model(load_bridge("continuous-2x15"))
    truck = _truck()
    road = iso8608_profiles("B", *path_extent(model.length, truck, 25.0, 5.0, 0.002), n_profiles=1, seed=3)
    fast = simulate(model, truck, 25.0, road, 5.0, wilson(), "all", acceleration=acceleration)
    dense = simulate_dense(model, truck, 25.0, road, 5.0, wilson(), acceleration=acceleration)
    for name in ("moments", "shears", "vehicle_displacements"):
        a, b = getattr(fast, name), getattr(dense, name)
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b)), name
    dynamic = dense.contact_forces - truck.static_loads
    assert np.max(np.abs(fast.contact_forces - dense.contact_forces)) < 1e-9 * np.max(np.abs(dynamic))


def test_braking_loads_the_front_axle_by_m_a_h_over_the_wheelbase():
    """Braking at 1 m/s² on a smooth approach: once the pitch transient of the sudden start has died away,
    the body is in quasi-static equilibrium and the front axle carries m·|a|·h/L more, the rear that much
    less (a rigid body on two axles is statically determinate, whatever the springs). The dampers are made
    ten times stronger, so that the transient dies away on the approach."""
    truck = _truck()
    truck = dataclasses.replace(truck, axles=tuple(dataclasses.replace(x, suspension_damping=10 * x.suspension_damping,
                                                                       tyre_damping=10 * x.tyre_damping)
                                                   for x in truck.axles))
    a = -1.0
    scenario = Scenario(bridge=load_bridge("simply-supported-15"), vehicle=truck, speed=15.0,
                        road=RoadSpec(roughness="smooth"), approach=80.0, acceleration=a)
    run = run_scenario(scenario).result
    on_approach = run.axle_positions[:, 0] < -1.0
    late = np.flatnonzero(on_approach)[-1]                      # the last step before the bridge
    transfer = truck.bodies[0].mass * abs(a) * H / truck.length
    change = run.contact_forces[0, late] - truck.static_loads
    assert change[0] == pytest.approx(transfer, rel=2e-3) and change[1] == pytest.approx(-transfer, rel=2e-3)
    # at constant speed the same road gives no change at all
    steady = run_scenario(dataclasses.replace(scenario, acceleration=0.0)).result
    before = np.flatnonzero(steady.axle_positions[:, 0] < -1.0)[-1]
    assert np.max(np.abs(steady.contact_forces[0, before] - truck.static_loads)) < 1e-6 * transfer


def test_a_vehicle_that_would_stop_before_leaving_the_bridge_is_refused(capsys):
    with pytest.raises(InputError, match="^acceleration: at -20 m/s² the vehicle stops"):
        Scenario(bridge=load_bridge("continuous-2x15"), vehicle=_truck(), speed=60 * KMH, acceleration=-20.0)
    assert main(["run", "--acceleration", "-20"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("vbi: error: acceleration: at -20 m/s² the vehicle stops") and \
        err.count("\n") == 1
    assert main(["run", "--acceleration", "abc"]) == 2
    assert "acceleration: must be a number, got 'abc'" in capsys.readouterr().err
