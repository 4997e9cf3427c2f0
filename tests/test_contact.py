"""Unilateral tyre contact: the wheel lifts off instead of pulling, and lands again.

Checked against the dense reference solver (same contact rule, physical coordinates), a closed
form (the ballistic arc of a sprung mass dropping off a step), and invariants (bilateral equality
without lift-off, no negative force, no energy gained after a bump)."""

from __future__ import annotations

import numpy as np
import pytest

from engine.bridge import Bridge, build_bridge_model
from engine.errors import InputError
from engine.integrators import newmark, wilson
from engine.presets import load_bridge, load_vehicle
from engine.road import RoadProfile, bump_profile, iso8608_profiles, smooth_profile
from engine.dense import simulate_dense
from engine.simulation import lift_off_intervals, path_extent, simulate
from engine.vehicle import GRAVITY

FIELDS = ("moments", "deflection", "contact_forces", "vehicle_displacements", "vehicle_velocities", "compression")


@pytest.fixture(scope="module")
def small():
    return build_bridge_model(Bridge(spans=(6.0, 6.0), element_length=1.0))


@pytest.fixture(scope="module")
def two_span():
    return build_bridge_model(load_bridge("continuous-2x15"))


@pytest.fixture(scope="module")
def single_span():
    return build_bridge_model(load_bridge("simply-supported-15"))


@pytest.mark.parametrize("roughness", ["smooth", "A"])
def test_without_lift_off_unilateral_equals_bilateral(two_span, roughness):
    veh, speed = load_vehicle("5-axle"), 100 / 3.6
    extent = path_extent(two_span.length, veh, speed, 100.0, 0.002)
    road = smooth_profile(*extent) if roughness == "smooth" else iso8608_profiles("A", *extent, n_profiles=3, seed=2)
    bilateral = simulate(two_span, veh, speed, road)
    unilateral = simulate(two_span, veh, speed, road, contact="unilateral")
    assert unilateral.in_contact.all() and unilateral.contact_model == "unilateral"
    for field in FIELDS:
        a, b = getattr(unilateral, field), getattr(bilateral, field)
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b)), field


@pytest.mark.parametrize("method", [wilson, newmark])
@pytest.mark.parametrize("name", ["2-axle", "5-axle", "sprung-mass"])
def test_lift_offs_equal_the_dense_solution(small, name, method):
    """Class E at 108 km/h: wheels leave the surface hundreds of times; the modal kernel (all modes)
    and the dense solver take the same contact decisions step by step and give the same numbers."""
    veh, integ, speed, approach = load_vehicle(name), method(0.002), 30.0, 5.0
    road = iso8608_profiles("E", *path_extent(small.length, veh, speed, approach, integ.dt), n_profiles=2, seed=3)
    fast = simulate(small, veh, speed, road, approach, integ, modes="all", contact="unilateral")
    ref = simulate_dense(small, veh, speed, road, approach, integ, contact="unilateral")
    assert np.count_nonzero(~ref.in_contact) > 50
    np.testing.assert_array_equal(fast.in_contact, ref.in_contact)
    np.testing.assert_array_equal(fast.unsettled_steps, ref.unsettled_steps)
    for field in FIELDS:
        a, b = getattr(fast, field), getattr(ref, field)
        assert np.max(np.abs(a - b)) <= 1e-9 * np.max(np.abs(b)), field


@pytest.mark.parametrize("method", [wilson, newmark])
@pytest.mark.parametrize("height", [0.1, 0.2])
def test_sprung_mass_dropped_off_a_step_flies_its_ballistic_arc_and_lands(single_span, height, method):
    """A step down of h on the rigid approach at 10 m/s: the spring (static compression mg/k) unloads at
    once, the mass falls freely from rest and lands when it has fallen h − mg/k, after
    t = sqrt(2 (h − mg/k) / g)."""
    veh, integ, speed, approach = load_vehicle("sprung-mass"), method(), 10.0, 30.0
    m, k = veh.axles[0].unsprung_mass, veh.axles[0].tyre_stiffness
    x0, x1 = path_extent(single_span.length, veh, speed, approach, integ.dt)
    x = np.linspace(x0, x1, int(round((x1 - x0) / 0.01)) + 1)
    road = RoadProfile(x, np.where(x < -20.0, 0.0, -height), np.zeros(1), label="step")
    run = simulate(single_span, veh, speed, road, approach, integ, contact="unilateral")
    flight = lift_off_intervals(run)[0][0]
    fall = height - m * GRAVITY / k
    assert flight["x_start"] == pytest.approx(-20.0, abs=speed * integ.dt)
    assert flight["duration"] == pytest.approx(np.sqrt(2 * fall / GRAVITY), abs=integ.dt)
    assert flight["max_gap"] == pytest.approx(fall, rel=2e-3)
    k0, k1 = np.searchsorted(run.time, [flight["t_start"], flight["t_end"]])
    acceleration = np.diff(run.vehicle_displacements[0, k0 + 1:k1, 0], 2) / integ.dt**2
    settled = 1 if method is newmark else 20     # Wilson-θ's acceleration state settles within ~15 steps
    np.testing.assert_allclose(acceleration[settled:], -GRAVITY, rtol=1e-9)      # free fall: only gravity
    assert np.all(run.contact_forces[0, k0:k1 - 1, 0] == 0.0)
    assert run.in_contact[0, k1, 0] and run.contact_forces[0, k1 + 1, 0] > 0    # it lands and pushes again


def test_no_contact_force_is_ever_negative(two_span):
    veh, speed = load_vehicle("5-axle"), 120 / 3.6
    road = iso8608_profiles("E", *path_extent(two_span.length, veh, speed, 100.0, 0.002), n_profiles=3, seed=1)
    bilateral = simulate(two_span, veh, speed, road)
    unilateral = simulate(two_span, veh, speed, road, contact="unilateral")
    assert bilateral.contact_forces.min() < -50e3                  # the linear tyre pulls
    assert unilateral.contact_forces.min() >= 0.0
    assert np.count_nonzero(~unilateral.in_contact) > 10
    lifted = ~unilateral.in_contact
    assert np.all(unilateral.contact_forces[lifted] == 0.0)


@pytest.mark.parametrize("method", [wilson, newmark])
@pytest.mark.parametrize("speed", [10.0, 20.0, 30.0])
def test_energy_does_not_grow_after_a_bump(single_span, speed, method):
    """After an 8 cm bump on the rigid approach (flights and landings included at 20 and 30 m/s) the
    sprung mass's energy — kinetic, gravity and tyre spring while in contact — only decreases."""
    veh, integ, approach = load_vehicle("sprung-mass"), method(), 40.0
    m, k = veh.axles[0].unsprung_mass, veh.axles[0].tyre_stiffness
    road = bump_profile(0.08, 1.0, *path_extent(single_span.length, veh, speed, approach, integ.dt), position=-35.0)
    run = simulate(single_span, veh, speed, road, approach, integ, contact="unilateral")
    y, v = run.vehicle_displacements[0, :, 0], run.vehicle_velocities[0, :, 0]
    spring = np.where(run.in_contact[0, :, 0], np.maximum(run.compression[0, :, 0], 0.0), 0.0)
    energy = 0.5 * m * v**2 + m * GRAVITY * y + 0.5 * k * spring**2
    flat = (run.axle_positions[:, 0] > -34.0) & (run.axle_positions[:, 0] < -0.5)
    if speed >= 20.0:
        assert lift_off_intervals(run)[0], "the bump should throw the wheel off the road"
    assert np.max(np.diff(energy[flat])) <= 1e-9 * energy[flat][0]


def test_lift_off_intervals(two_span):
    veh, speed = load_vehicle("2-axle"), 120 / 3.6
    road = iso8608_profiles("E", *path_extent(two_span.length, veh, speed, 100.0, 0.002), n_profiles=1, seed=1)
    run = simulate(two_span, veh, speed, road, contact="unilateral")
    intervals = lift_off_intervals(run)
    assert len(intervals) == 2 and any(intervals)
    for axle, items in enumerate(intervals):
        for item in items:
            assert set(item) == {"t_start", "t_end", "x_start", "x_end", "duration", "max_gap"}
            k0, k1 = np.searchsorted(run.time, [item["t_start"], item["t_end"]])
            assert not run.in_contact[0, k0:k1, axle].any() and run.in_contact[0, k1, axle]
            assert item["duration"] == pytest.approx(item["t_end"] - item["t_start"])
            assert item["x_start"] == run.axle_positions[k0, axle] and item["max_gap"] >= 0.0
    bilateral = simulate(two_span, veh, speed, road)
    assert lift_off_intervals(bilateral) == [[], []]


def test_unknown_contact_model_is_refused(two_span):
    veh = load_vehicle("2-axle")
    road = smooth_profile(*path_extent(two_span.length, veh, 20.0, 0.0, 0.002))
    with pytest.raises(InputError, match=r"^contact: unknown model 'sticky' \(choose from bilateral, unilateral\)"):
        simulate(two_span, veh, 20.0, road, 0.0, contact="sticky")
