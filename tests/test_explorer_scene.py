"""Pure scene geometry: the explorer's vertices equal the engine's arrays under the stated scales."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from engine.bridge import build_bridge_model
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from explorer import scene as geo
from explorer.session import bridge_for


@pytest.fixture(scope="module")
def run():
    return run_scenario(Scenario(load_bridge("continuous-2x15"), load_vehicle("5-axle"), speed=90 * KMH,
                                 road=RoadSpec(roughness="C", seed=3)))


def _on_deck_step(run):
    res = run.result
    return int(np.argmin(np.abs(res.axle_positions[:, 0] - 0.6 * run.model.length)))


def test_deck_vertices_are_exaggerated_engine_deflections(run):
    k = _on_deck_step(run)
    w = run.result.deflection[0, k]
    assert np.min(w) < -1e-4   # the truck is on the deck
    for factor in (1.0, 500.0, 1234.0):
        v = geo.deck_vertices(run.model.x_nodes, w, geo.VerticalScale(deck=factor, road=7.0)).reshape(-1, 4, 3)
        np.testing.assert_allclose(v[:, 0, 2], -geo.ROAD_LAYER + factor * w, rtol=0, atol=1e-12)
        np.testing.assert_allclose(v[:, 2, 2], -geo.ROAD_LAYER - geo.DECK_DEPTH + factor * w, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(v[:, 0, 0], run.model.x_nodes)


def test_deck_mesh_is_a_closed_box_of_the_deck_volume(run):
    x = run.model.x_nodes
    mesh = trimesh.Trimesh(geo.deck_vertices(x, np.zeros(len(x)), geo.VerticalScale()), geo.deck_faces(len(x)),
                           process=False)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(run.model.length * geo.DECK_WIDTH * geo.DECK_DEPTH, rel=1e-9)


@pytest.mark.parametrize("spans", [(15.0,), (15.0, 15.0), (15.0, 15.0, 15.0), (12.0, 21.0, 9.0, 30.0)])
def test_one_pier_per_support_and_markers_at_sections(spans):
    model = build_bridge_model(bridge_for(spans))
    piers = geo.pier_boxes(model)
    assert len(piers) == len(spans) + 1 == len(model.support_nodes)
    np.testing.assert_allclose([c[0] for c, _ in piers], np.concatenate([[0.0], np.cumsum(spans)]))
    for centre, dims in piers:   # from the ground to the underside of the deck
        assert centre[2] - dims[2] / 2 == pytest.approx(geo.GROUND_Z)
        assert centre[2] + dims[2] / 2 == pytest.approx(-geo.ROAD_LAYER - geo.DECK_DEPTH)
    markers = geo.section_markers(model)
    assert sorted(markers) == sorted((s.name, s.x) for s in model.sections)
    names = [m[0] for m in markers]
    expected = ["C1"] + sum(([f"B{i}", f"C{i + 1}"] for i in range(1, len(spans))), [])
    assert names == expected


def test_wheels_rest_on_the_displayed_road_and_deck_surface(run):
    scale = geo.VerticalScale(deck=400.0, road=12.0)
    res, vehicle = run.result, run.scenario.vehicle
    for k in (0, _on_deck_step(run), len(res.time) - 1):
        x_axle = res.axle_positions[k]
        w = res.deflection[0, k]
        # the road heights under the axles are exactly the engine's
        np.testing.assert_allclose(np.interp(x_axle, run.road.x, run.road.heights[0]), res.road_heights[0, k],
                                   atol=1e-12)
        surface = geo.surface_height(x_axle, run.road.x, run.road.heights[0], run.model.x_nodes, w, scale)
        on_deck = (x_axle >= 0) & (x_axle <= run.model.length)
        w_axle = np.where(on_deck, np.interp(x_axle, run.model.x_nodes, w), 0.0)
        np.testing.assert_allclose(surface, scale.road * res.road_heights[0, k] + scale.deck * w_axle, atol=1e-12)
        pose = geo.truck_pose(vehicle, x_axle, surface, res.contact_forces[0, k], res.vehicle_displacements[0, k],
                              scale)
        bottom = pose.wheel_centre[:, 2] - geo.WHEEL_RADIUS * pose.wheel_squash
        np.testing.assert_allclose(bottom, surface, atol=1e-12)            # every force here is > 0
        np.testing.assert_allclose(pose.contact[:, 2], surface, atol=1e-12)
        np.testing.assert_allclose(pose.tyre_compression, res.contact_forces[0, k] / vehicle.tyre_stiffness)
        np.testing.assert_allclose(2 * geo.WHEEL_RADIUS * (1 - pose.wheel_squash), pose.tyre_compression)
    # the road strip over the deck passes through the same surface
    k = _on_deck_step(run)
    grid = geo.display_grid(0.0, run.model.length)
    strip = geo.strip_vertices(grid, geo.surface_height(grid, run.road.x, run.road.heights[0], run.model.x_nodes,
                                                        res.deflection[0, k], scale)).reshape(-1, 2, 3)
    x_axle = res.axle_positions[k, 0]
    surface = geo.surface_height(np.array([x_axle]), run.road.x, run.road.heights[0], run.model.x_nodes,
                                 res.deflection[0, k], scale)[0]
    assert np.interp(x_axle, strip[:, 0, 0], strip[:, 0, 2]) == pytest.approx(surface, abs=5e-3)


def test_bodies_bounce_and_pitch_with_the_vehicle_dofs():
    vehicle = load_vehicle("2-axle")
    scale = geo.VerticalScale(deck=500.0, road=10.0)
    x = np.array([10.0, 10.0 - vehicle.axles[1].offset])
    flat = np.zeros(2)
    forces = vehicle.static_loads
    rest = geo.truck_pose(vehicle, x, flat, forces, np.zeros(vehicle.n_dof), scale)
    # at rest the body only tilts by the difference of the (true-scale) static tyre compressions:
    # each hub sits at the centre of its squashed wheel, half the compression lower
    compression = forces / vehicle.tyre_stiffness
    assert np.tan(rest.body_pitch[0]) == pytest.approx(0.5 * (compression[1] - compression[0]) / (x[0] - x[1]))
    bounce = np.zeros(vehicle.n_dof)
    bounce[0] = 0.02
    up = geo.truck_pose(vehicle, x, flat, forces, bounce, scale)
    assert up.body_centre[0, 2] - rest.body_centre[0, 2] == pytest.approx(scale.road * 0.02)
    pitch = np.zeros(vehicle.n_dof)
    pitch[1] = 0.004   # front rises
    nose = geo.truck_pose(vehicle, x, flat, forces, pitch, scale)
    assert np.tan(nose.body_pitch[0]) - np.tan(rest.body_pitch[0]) == pytest.approx(scale.road * 0.004, rel=1e-9)
    assert nose.attach[0, 2] > rest.attach[0, 2] > nose.attach[1, 2]
    w, x_, y, z = geo.pitch_quaternion(nose.body_pitch[0])
    front = trimesh.transformations.quaternion_matrix([w, x_, y, z])[:3, :3] @ np.array([1.0, 0, 0])
    assert front[2] == pytest.approx(np.sin(nose.body_pitch[0]))


def test_loss_of_contact_and_arrows_scale_with_force():
    vehicle = load_vehicle("2-axle")
    scale = geo.VerticalScale()
    forces = np.array([-5e3, 150e3])
    pose = geo.truck_pose(vehicle, np.array([5.0, 0.5]), np.zeros(2), forces, np.zeros(vehicle.n_dof), scale)
    assert pose.lost_contact.tolist() == [True, False]
    assert pose.wheel_squash[0] == 1.0 and pose.wheel_centre[0, 2] > geo.WHEEL_RADIUS   # lifted, not squashed
    segs, cols = geo.arrow_segments(pose)
    shafts = segs[0::3]
    np.testing.assert_allclose(np.abs(shafts[:, 0, 2] - shafts[:, 1, 2]), np.abs(forces) * geo.ARROW_M_PER_N)
    assert tuple(cols[0, 0]) == (230, 30, 30) and tuple(cols[3, 0]) != (230, 30, 30)


def test_springs_join_contact_hub_and_body_on_both_sides():
    vehicle = load_vehicle("5-axle")
    dofs = np.linspace(-0.01, 0.02, vehicle.n_dof)
    pose = geo.truck_pose(vehicle, np.array([30.0, 25.2, 21.6, 17.2, 15.9]), np.full(5, 0.01),
                          vehicle.static_loads * 1.1, dofs, geo.VerticalScale(deck=1e3, road=10.0))
    springs = geo.spring_segments(pose, vehicle)
    n, suspension, tyre = vehicle.n_axles, 4 * 6, 4 * 4
    assert springs.shape == (2 * n * (suspension + tyre), 2, 3)
    for s, side in enumerate((1.0, -1.0)):
        block = springs[s * n * (suspension + tyre):(s + 1) * n * (suspension + tyre)]
        upper = block[:n * suspension].reshape(n, suspension, 2, 3)
        lower = block[n * suspension:].reshape(n, tyre, 2, 3)
        for coil in (upper, lower):                   # each spring is one connected polyline
            np.testing.assert_allclose(coil[:, 1:, 0], coil[:, :-1, 1], atol=1e-12)
        np.testing.assert_allclose(upper[:, 0, 0, [0, 2]], pose.wheel_centre[:, [0, 2]] + [0.0, 0.05])
        np.testing.assert_allclose(upper[:, -1, 1, [0, 2]], pose.attach[:, [0, 2]])
        np.testing.assert_allclose(lower[:, 0, 0, [0, 2]], pose.contact[:, [0, 2]])
        np.testing.assert_allclose(lower[:, -1, 1, [0, 2]], pose.wheel_centre[:, [0, 2]])
        assert np.all(upper[..., 1] == side * (geo.TRACK / 2 - geo.WHEEL_WIDTH))
        assert np.all(lower[..., 1] == side * (geo.TRACK / 2 + geo.WHEEL_WIDTH / 2 + 0.12))
        # the coils zigzag sideways in x by at most their radius, never beyond the ends' straight part
        along = np.linspace(0.0, 1.0, suspension + 1)
        straight = upper[:, 0, 0, 0][:, None] + along * (upper[:, -1, 1, 0] - upper[:, 0, 0, 0])[:, None]
        points = np.concatenate([upper[:, :, 0, 0], upper[:, -1:, 1, 0]], axis=1)
        assert np.abs(points - straight).max() == pytest.approx(0.12, rel=0.05)


def test_moving_force_has_no_springs():
    vehicle = load_vehicle("moving-force")
    pose = geo.truck_pose(vehicle, np.array([5.0]), np.zeros(1), vehicle.static_loads, np.zeros(0), geo.VerticalScale())
    assert geo.spring_segments(pose, vehicle).shape == (0, 2, 3)


def test_road_strip_faces_point_up():
    x = np.linspace(0.0, 2.0, 5)
    mesh = trimesh.Trimesh(geo.strip_vertices(x, np.zeros(5)), geo.strip_faces(5), process=False)
    assert np.all(mesh.face_normals[:, 2] > 0.99)


# canvases (width, height) and the fraction of their width the bridge may take: between the docked
# panels of a 1400 × 900 and an 1100 × 680 window, the same in projector mode, and a canvas whose
# right 28 % a floating panel covers
CANVASES = [(610.0, 900.0, 1.0), (310.0, 680.0, 1.0), (400.0, 900.0, 1.0), (1600.0, 1000.0, 0.72)]


@pytest.mark.parametrize("canvas", CANVASES)
@pytest.mark.parametrize("length", [5.0, 10.0, 15.0, 30.0, 45.0, 90.0, 180.0, 300.0])
def test_home_view_shows_a_bridge_of_any_length_whole_in_the_canvas_the_panels_leave(length, canvas):
    """Pinhole projection with the viewer's 75° vertical field of view: both ends of the deck inside the
    part of the canvas the bridge may take (all of it beside the docked panels) and inside its height, the deck with its margins of road
    filling most of that part's width (5–300 m: the explorer's layouts)."""
    width, height, visible = canvas
    position, look_at = (np.asarray(v, dtype=float) for v in geo.home_view(length, width / height, visible))
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, (0.0, 0.0, 1.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    f = 1.0 / np.tan(np.radians(75.0) / 2)

    def pixel(x):
        rel = np.array([x, 0.0, 0.0]) - position
        depth = rel @ forward
        assert depth > 0
        return ((f * (rel @ right) / depth / (width / height) + 1) / 2 * width, (1 - f * (rel @ up) / depth) / 2 * height)

    (x0, y0), (xm, _), (x1, y1) = pixel(0.0), pixel(length / 2), pixel(length)
    assert 0 < x0 < xm < x1 < visible * width and 0 < y0 < height and 0 < y1 < height
    assert x1 - x0 > 0.75 * visible * width * length / (length + 2 * geo.HOME_MARGIN_M)


@pytest.mark.parametrize("contact", ["bilateral", "unilateral"])
def test_the_readout_names_the_tyre_contact_and_says_the_largest_moments_are_at_sections(contact):
    """The Results readout's first line names the contact model (a bilateral and a unilateral run over the
    same road otherwise read the same), and the largest moments' x is that of a section of the beam."""
    from explorer.panels import factors_markdown

    run = run_scenario(Scenario(load_bridge("continuous-2x15"), load_vehicle("2-axle"), speed=80 * KMH,
                                road=RoadSpec(roughness="B", seed=1), approach=10.0, contact=contact))
    text = factors_markdown(run)
    first = text.split("\n\n")[0]
    assert first.startswith("**Run**: 2-axle on continuous-2x15 at 80 km/h, road ") and f", {contact} tyres — " in first
    assert "Max sagging " in text and " kN·m at the section x = " in text
    assert "Max hogging " in text
