"""Several vehicles in one event (engine/traffic.py, docs/model.md §4.3): one vehicle is today's run bit for
bit, superposition where the equations are linear and the vehicles do not meet on the deck, mirror symmetry
of a meeting pair, the dense reference solver, the kinematics and the static reference."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from engine.bridge import Bridge, build_bridge_model
from engine.dense import dense_march
from engine.errors import InputError
from engine.factors import static_envelope
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.traffic import (Event, EventVehicle, build_event_road, event_crossing, event_static_envelope,
                            run_event, simulate_event)
from engine.vehicle import moving_force

SS15 = load_bridge("simply-supported-15")


def _braking_truck(h: float = 1.5):
    truck = load_vehicle("2-axle")
    return dataclasses.replace(truck, bodies=(dataclasses.replace(truck.bodies[0], cg_height=h),))


@pytest.mark.parametrize("acceleration, contact", [(0.0, "bilateral"), (-1.5, "unilateral")])
def test_an_event_of_one_vehicle_is_the_single_run_bit_for_bit(acceleration, contact):
    vehicle = _braking_truck()
    road = RoadSpec(roughness="C", seed=2)
    single = run_scenario(Scenario(bridge=SS15, vehicle=vehicle, speed=70 * KMH, road=road, approach=30.0,
                                   acceleration=acceleration, contact=contact))
    event = run_event(Event(bridge=SS15, vehicles=(EventVehicle(vehicle, 70 * KMH, acceleration=acceleration),),
                            road=road, approach=30.0, contact=contact))
    for name in ("time", "axle_positions", "moments", "shears", "deflection", "contact_forces", "in_contact",
                 "vehicle_displacements", "static_moments", "road_heights"):
        assert np.array_equal(getattr(single.result, name), getattr(event.result, name)), name
    assert np.array_equal(single.road.heights, event.road.heights)
    for name, values in single.factors.values.items():
        assert values[0] == event.factors.values[name][0], name


def _two_events(first: EventVehicle, second: EventVehicle, bridge=SS15, roughness="A", duration=None):
    """The event of both vehicles and the events of each alone, all on the first one's road and time grid."""
    model = build_bridge_model(bridge)
    both = Event(bridge=bridge, vehicles=(first, second), road=RoadSpec(roughness=roughness, seed=5),
                 duration=duration)
    road = build_event_road(both)
    whole = both.n_steps * both.dt
    alone = [dataclasses.replace(both, vehicles=(v,), duration=whole) for v in (first, second)]
    assert all(e.n_steps == both.n_steps for e in alone)
    return model, both, [simulate_event(model, e, road) for e in (both, *alone)]


def test_moving_forces_superpose_exactly_even_when_both_are_on_the_deck():
    # no vehicle DOF: the bridge alone is linear and time-invariant, so the response to two forces is the sum
    # of the responses to each, at every step (here they meet on the deck, one from each end)
    a = EventVehicle(moving_force(150e3), 60 * KMH, entry_position=-5.0)
    b = EventVehicle(moving_force(90e3), 45 * KMH, direction="right-to-left", entry_position=22.0)
    _, both, (ab, alone_a, alone_b) = _two_events(a, b)
    X = ab.axle_positions
    assert np.any((X[:, 0] >= 0) & (X[:, 0] <= 15) & (X[:, 1] >= 0) & (X[:, 1] <= 15))   # both on the deck
    for name in ("moments", "shears", "deflection"):
        total, parts = getattr(ab, name), getattr(alone_a, name) + getattr(alone_b, name)
        assert np.max(np.abs(total - parts)) <= 1e-10 * np.max(np.abs(total)), name


def test_two_trucks_far_apart_in_time_are_the_sum_of_their_single_crossings():
    # bilateral tyres: the coupled equations are linear, but the second truck's tyres couple it to the deck
    # from its entry on, so the sum is exact only (1) before the second truck reaches the deck and (2) after
    # it, as far as the bridge's residual vibration from the first truck has died out by then. With 30 s
    # between them the slowest decay, ζ₁ω₁ = 0.03 · 2π · 5.65 Hz ≈ 1.07 /s, leaves e^(-1.07·(30 − 1.4)) ≈ 1e-13.
    truck = load_vehicle("2-axle")
    speed = 80 * KMH
    a = EventVehicle(truck, speed, time_offset=0.0)
    b = EventVehicle(truck, speed, time_offset=30.0)
    _, both, (ab, alone_a, alone_b) = _two_events(a, b)
    enters = int(np.argmax(ab.axle_positions[:, 2] >= 0.0))            # the step the second truck's front reaches x = 0
    a_leaves = int(np.argmax(ab.axle_positions[:, 1] >= 15.0))
    assert a_leaves < enters
    peak = np.max(np.abs(ab.moments))
    residual = np.max(np.abs(alone_a.moments[0, enters - 50:enters]))   # the first truck's vibration left there
    assert residual <= 1e-11 * peak
    for name in ("moments", "shears", "deflection"):
        total, parts = getattr(ab, name), getattr(alone_a, name) + getattr(alone_b, name)
        scale = np.max(np.abs(total))
        assert np.max(np.abs(total[:, :enters] - parts[:, :enters])) <= 1e-12 * scale, name     # exactly linear
        assert np.max(np.abs(total - parts)) <= 1e-9 * scale, name                              # the whole event
    n_v = truck.n_dof
    assert np.max(np.abs(ab.vehicle_displacements[..., :n_v] - alone_a.vehicle_displacements)) <= 1e-12   # m, rad
    assert np.max(np.abs(ab.vehicle_displacements[..., n_v:] - alone_b.vehicle_displacements)) <= 1e-12
    assert np.max(np.abs(ab.contact_forces[..., :2] - alone_a.contact_forces)) <= 1e-6                   # N
    assert np.max(np.abs(ab.contact_forces[..., 2:] - alone_b.contact_forces)) <= 1e-6


@pytest.mark.parametrize("road_kind", ["smooth", "bump"])
def test_a_meeting_pair_with_mirrored_speeds_on_a_symmetric_bridge_is_symmetric(road_kind):
    # a bump centred at mid-span is the same road for both trucks only if the right-to-left truck's road
    # velocity is ṙ = −|v|·dr/dx: the symmetry checks the sign of the road's damper force too
    truck = _braking_truck()
    a = EventVehicle(truck, 75 * KMH, entry_position=-20.0, acceleration=-0.8)
    b = EventVehicle(truck, 75 * KMH, direction="right-to-left", entry_position=35.0, acceleration=-0.8)
    road = RoadSpec(roughness="smooth") if road_kind == "smooth" else \
        RoadSpec(kind="bump", height=0.03, length=2.0, position=6.5)
    event = Event(bridge=SS15, vehicles=(a, b), road=road, approach=20.0)
    run = run_event(event)
    r = run.result
    assert np.allclose(r.axle_positions[:, :2], 15.0 - r.axle_positions[:, 2:], rtol=0, atol=1e-12)
    scale = np.max(np.abs(r.moments))
    assert np.max(np.abs(r.moments - r.moments[:, :, ::-1])) <= 1e-9 * scale
    assert np.max(np.abs(r.deflection - r.deflection[:, :, ::-1])) <= 1e-9 * np.max(np.abs(r.deflection))
    assert np.max(np.abs(r.shears + r.shears[:, :, ::-1])) <= 1e-9 * np.max(np.abs(r.shears))   # V = dM/dx: odd
    assert np.max(np.abs(r.contact_forces[..., :2] - r.contact_forces[..., 2:])) <= 1e-9 * 190e3
    if road_kind == "bump":
        dynamic = r.contact_forces[0] - r.static_loads
        assert np.max(np.abs(dynamic)) > 1e3        # the bump does excite the trucks


@pytest.mark.parametrize("contact", ["bilateral", "unilateral"])
def test_the_dense_solver_equals_the_kernel_for_a_two_vehicle_event(contact):
    truck = _braking_truck()
    a = EventVehicle(truck, 70 * KMH, entry_position=-8.0)
    b = EventVehicle(load_vehicle("5-axle"), 60 * KMH, direction="right-to-left", entry_position=20.0,
                     acceleration=-1.0)
    road = RoadSpec(roughness="C", seed=3) if contact == "bilateral" else \
        RoadSpec(kind="bump", height=0.12, length=0.5, position=7.0)       # every axle jumps
    small = Bridge(spans=(6.0, 6.0), element_length=1.0)                 # few DOFs: a well-conditioned dense solve
    event = Event(bridge=small, vehicles=(a, b), road=road, approach=8.0, modes="all", contact=contact)
    model = build_bridge_model(small)
    road = build_event_road(event)
    kernel_run = simulate_event(model, event, road)
    c = event_crossing(model, event, road)
    dense = dense_march(model, event.convoy, c, road, event.make_integrator(), contact,
                        event.convoy.inertial_loads())
    for name in ("moments", "deflection", "shears", "contact_forces", "vehicle_displacements"):
        k, d = getattr(kernel_run, name), getattr(dense, name)
        assert np.max(np.abs(k - d)) <= 1e-9 * np.max(np.abs(d)), name
    assert np.array_equal(kernel_run.in_contact, dense.in_contact)
    if contact == "unilateral":
        assert not kernel_run.in_contact[0, :, :2].all() and not kernel_run.in_contact[0, :, 2:].all()


def test_positions_velocities_and_the_end_of_the_event():
    truck = load_vehicle("5-axle")
    a = EventVehicle(truck, 20.0, time_offset=1.5, acceleration=0.6)
    b = EventVehicle(load_vehicle("2-axle"), 15.0, direction="right-to-left", entry_position=60.0, acceleration=-0.5)
    event = Event(bridge=load_bridge("continuous-2x15"), vehicles=(a, b), road=RoadSpec(roughness="smooth"))
    t = event.time
    X, U = event.positions(t), event.velocities(t)
    # the first truck reaches its approach's start (x = -100 m) at t = 1.5 s with 20 m/s
    v0 = 20.0 - 0.6 * 1.5
    front_a = -100.0 - (20.0 * 1.5 - 0.5 * 0.6 * 1.5**2) + v0 * t + 0.3 * t**2
    assert np.allclose(X[:, :5], front_a[:, None] - truck.axle_offsets[None, :], rtol=0, atol=1e-9)
    assert np.allclose(np.interp(1.5, t, front_a), -100.0, atol=1e-9)
    assert np.allclose(U[:, :5], (v0 + 0.6 * t)[:, None], rtol=0, atol=1e-12)
    front_b = 60.0 - (15.0 * t - 0.25 * t**2)
    assert np.allclose(X[:, 5:], front_b[:, None] + np.array([0.0, 4.5])[None, :], rtol=0, atol=1e-9)
    assert np.allclose(U[:, 5:], -(15.0 - 0.5 * t)[:, None], rtol=0, atol=1e-12)
    # the event ends at the first step at which both last axles have left the bridge
    gone = (X[:, 4] >= 30.0) & (X[:, 6] <= 0.0)
    assert gone[-1] and not gone[-2]
    lo, hi = event.road_extent()
    assert lo <= X.min() and hi >= X.max()


def test_the_static_reference_of_an_event():
    model = build_bridge_model(load_bridge("continuous-2x15"))
    truck = load_vehicle("5-axle")
    # one vehicle: the trajectory's envelope is the crawl envelope (to the refinement's resolution)
    one = Event(bridge=model.bridge, vehicles=(EventVehicle(truck, 25.0),), road=RoadSpec(roughness="smooth"))
    crawl, along = static_envelope(model, truck), event_static_envelope(model, one)
    for s in model.sections:
        assert along.moment_max[s.node] == pytest.approx(crawl.moment_max[s.node], rel=1e-6)
        assert along.moment_min[s.node] == pytest.approx(crawl.moment_min[s.node], rel=1e-6)
    # two vehicles: the static moments of the event at a step are K⁻¹ of all the axle loads there
    pair = Event(bridge=model.bridge, vehicles=(EventVehicle(truck, 25.0),
                 EventVehicle(truck, 20.0, direction="right-to-left")), road=RoadSpec(roughness="smooth"))
    run = run_event(pair)
    X, P = run.result.axle_positions, pair.convoy.static_loads
    for step in np.linspace(0, len(X) - 1, 23).astype(int):
        y = np.linalg.solve(model.K, model.load_matrix(X[step]) @ -P)
        assert np.allclose(run.result.static_moments[step], model.moment_matrix @ y, rtol=0, atol=1e-6 * 1e6)
    envelope = event_static_envelope(model, pair)
    assert np.all(envelope.moment_max >= run.result.static_moments.max(axis=0) - 1e-6)
    assert np.all(envelope.moment_min <= run.result.static_moments.min(axis=0) + 1e-6)
    meet = run.result.static_moments[:, [s.node for s in model.sections if s.kind == "hogging"][0]].min()
    assert envelope.moment_min[30] == pytest.approx(meet, rel=1e-3)
    # the hogging influence line of the internal support is negative over both spans: the second truck only adds
    assert -envelope.moment_min[30] > -crawl.moment_min[30]


def test_the_static_reference_of_trucks_never_together_on_the_deck_is_one_trucks_crawl():
    # 3 s apart at 100 km/h: 83 m between the front axles, more than the 30 m bridge and the 14.1 m truck, so
    # the event's static history is one truck's crawl twice over, at 100 km/h sampled finer than every step
    model = build_bridge_model(load_bridge("continuous-2x15"))
    truck = load_vehicle("5-axle")
    pair = Event(bridge=model.bridge, vehicles=(EventVehicle(truck, 100 * KMH), EventVehicle(truck, 100 * KMH,
                 time_offset=3.0)), road=RoadSpec(roughness="smooth"))
    crawl, along = static_envelope(model, truck), event_static_envelope(model, pair)
    for s in model.sections:
        assert along.moment_max[s.node] == pytest.approx(crawl.moment_max[s.node], rel=1e-6)
        assert along.moment_min[s.node] == pytest.approx(crawl.moment_min[s.node], rel=1e-6)
    for node in (1, 29, 31, 59):                                       # next to the supports
        assert along.shear_max[node] == pytest.approx(crawl.shear_max[node], rel=1e-6)
        assert along.shear_min[node] == pytest.approx(crawl.shear_min[node], rel=1e-6)


@pytest.mark.parametrize("change, field", [
    ({"direction": "up"}, "direction"),
    ({"entry_position": -10.0, "time_offset": 1.0}, "entry_position"),
    ({"entry_position": 5.0}, "entry_position"),
    ({"acceleration": -3.0}, "acceleration"),
    ({"speed": -1.0}, "speed"),
])
def test_bad_event_vehicles_are_refused_naming_the_field(change, field):
    with pytest.raises(InputError, match=rf"^(vehicle 2: )?{field}: "):
        ev = EventVehicle(**({"vehicle": load_vehicle("5-axle"), "speed": 20.0} | change))
        Event(bridge=SS15, vehicles=(EventVehicle(load_vehicle("2-axle"), 20.0), ev))


def test_a_moving_force_does_not_share_an_event_with_a_truck():
    with pytest.raises(InputError, match="^vehicles: a moving force"):
        Event(bridge=SS15, vehicles=(EventVehicle(load_vehicle("2-axle"), 20.0), EventVehicle(moving_force(1e5), 20.0)))


def test_one_road_surface_for_both_directions():
    # a right-to-left axle at x reads the same height as a left-to-right axle at x
    truck = load_vehicle("2-axle")
    event = Event(bridge=SS15, vehicles=(EventVehicle(truck, 20.0), EventVehicle(truck, 20.0, direction="right-to-left")),
                  road=RoadSpec(roughness="B", seed=7))
    road = build_event_road(event)
    r = simulate_event(build_bridge_model(SS15), event, road)
    X = r.axle_positions
    heights = np.asarray(road.sample(X)[0]).reshape(r.road_heights.shape)
    assert np.allclose(r.road_heights, heights, rtol=0, atol=1e-12)
    assert np.ptp(heights) > 1e-3
