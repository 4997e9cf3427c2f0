"""`vbi explore --scenario meeting-pair` in a real browser: both trucks at the event's axle positions, the
right-to-left one facing −x, the contact plot with every axle of both, the readout naming both vehicles,
the controls the scenario file sets switched off.

One browser, one server (showing the event) and one tab for the module, with the helpers of
``tests/test_explorer_browser.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from engine.errors import InputError
from engine.event_file import load_event
from engine.traffic import run_event
from explorer import event_view
from explorer import session as ss
import test_explorer_browser as shared
from test_explorer_browser import _free_port, readout, wait_for, wait_stream_passes
from test_explorer_compare import chart, pause

browser = shared.browser


@pytest.fixture(scope="module")
def event_run():
    return run_event(load_event("meeting-pair"))


@pytest.fixture(scope="module")
def app(tmp_path_factory, event_run):
    from explorer.app import ExplorerApp

    explorer = ExplorerApp(host="127.0.0.1", port=_free_port(), output_dir=tmp_path_factory.mktemp("recordings"),
                           event_run=event_run)
    yield explorer
    explorer.stop()


@pytest.fixture(scope="module")
def tab(browser, app):
    before = set(app.sessions)
    context, page = shared.new_page(browser, app.url)
    (client_id,) = wait_for(lambda: tuple(set(app.sessions) - before)[:1], what="the client to connect")
    session = app.sessions[client_id]
    page.wait_for_selector("canvas", state="attached")
    page.get_by_text("the scenario file sets the vehicles").wait_for()
    wait_for(lambda: session.run is not None and session.frames.count > 5, what="the event to play")
    yield page, session
    context.close()


def test_both_trucks_are_drawn_at_the_events_axle_positions_the_westbound_one_facing_minus_x(tab, event_run):
    page, session = tab
    pause(page, session)
    k = ss.step_index(event_run.result.time, session.playback.t)
    wait_for(lambda: session.view.step == k, what="the paused step on screen")
    view, convoy = session.view, event_run.convoy
    assert len(view.trucks) == 2 and [ev.direction for ev in event_run.event.vehicles] == ["left-to-right",
                                                                                         "right-to-left"]
    # the playback starts as the first axles near the deck: both trucks are in view on the road
    for truck, axles in zip(view.trucks, convoy.axle_ranges):
        expected = event_run.result.axle_positions[k, axles]
        shown = np.array([rod.position[0] for rod in truck.axle_rods])
        np.testing.assert_allclose(shown, expected, atol=1e-6)
    east, west = view.trucks
    east_front = event_run.result.axle_positions[k, convoy.axle_ranges[0].start]
    west_front = event_run.result.axle_positions[k, convoy.axle_ranges[1].start]
    # the eastbound body lies behind (−x of) its front axle; the westbound's extends to +x of it
    assert max(b.position[0] for b in east.bodies) < east_front
    assert min(b.position[0] for b in west.bodies) > west_front
    assert np.all(np.diff([r.position[0] for r in west.axle_rods]) > 0)     # its rear axles at larger x
    # another step moves both, each to its own axles
    page.get_by_role("button", name="Play").click()
    wait_for(lambda: session.view.step != k, what="playback to move on")
    pause(page, session)
    k2 = ss.step_index(event_run.result.time, session.playback.t)
    wait_for(lambda: session.view.step == k2, what="the paused step on screen")
    for truck, axles in zip(view.trucks, convoy.axle_ranges):
        np.testing.assert_allclose([rod.position[0] for rod in truck.axle_rods],
                                   event_run.result.axle_positions[k2, axles], atol=1e-6)
    # the deck deflects with the event's deflections
    top = session.view.deck.vertices[::4, 2] + 0.25
    np.testing.assert_allclose(top, session.view.scale.deck * event_run.result.deflection[0, k2], atol=1e-6)  # float32


def test_contact_plot_has_one_series_per_axle_of_both_vehicles(tab, event_run):
    page, _ = tab
    n = [a.stop - a.start for a in event_run.convoy.axle_ranges]
    expected = [f"{k + 1}.{i + 1}" for k in range(2) for i in range(n[k])]
    plot = chart(page, "Contact force per axle")
    assert plot["labels"][1:1 + sum(n)] == expected            # after the x series; then zero, lift-off, now
    assert not any(label.startswith("axle") for label in plot["labels"])
    forces = np.asarray(plot["data"][1:1 + sum(n)])
    start = event_view.start_time(event_run)
    first = int(np.searchsorted(event_run.result.time, start - 1e-9))
    # the first sample plotted is every axle's force (kN) at the playback's start
    np.testing.assert_allclose(forces[:, 0], event_run.result.contact_forces[0, first] / 1e3, rtol=1e-6)


def test_readout_names_both_vehicles_the_factors_and_the_static_reference(tab, event_run):
    page, session = tab
    text = wait_for(lambda: (lambda t: t if "westbound" in t else None)(readout(page)), what="the readout")
    for v in event_run.event.vehicles:
        assert f"{v.name} ({v.vehicle.name}): {v.direction}, {v.speed_kmh:.0f} km/h" in text
    for name, values in event_run.factors.values.items():
        assert f"{name} {float(values[0]):.3f}" in text
    assert "Static reference: every vehicle's static axle loads along the event's own trajectory" in text
    assert "AASHTO LRFD" in text


def test_the_controls_the_scenario_file_sets_are_off_and_a_forged_change_is_refused(tab):
    page, session = tab
    panels = session.panels
    locked = (panels.speed, panels.vehicle, panels.layout, panels.road, panels.contact, panels.preset,
              panels.compare, panels.sweep_run)
    assert all(h.disabled and not h.visible for h in locked)
    page.get_by_text("the scenario file sets the vehicles").wait_for()
    assert not page.get_by_text("Speed [km/h]").is_visible()
    assert page.get_by_text("Time [s]").is_visible()             # playback stays
    with pytest.raises(InputError, match="speed_kmh: the scenario file sets"):
        session.request(speed_kmh=50.0)
    wait_stream_passes(session, 3)
    assert session.run is session.event_run        # nothing re-simulated


def test_loss_of_contact_entries_name_the_vehicle_and_its_axle(event_run):
    """Server side: a lift-off of the event's 7th axle is the westbound truck's 2nd (5 axles each)."""
    from explorer.panels import event_label

    named = event_view.name_events(event_run, [{"axle": 7, "t_start": 1.0, "t_end": 1.1, "x_start": 20.0,
                                                "x_end": 18.0, "duration": 0.1, "max_gap": 1e-3}])
    assert (named[0]["vehicle"], named[0]["vehicle_name"], named[0]["vehicle_axle"]) == (1, "westbound", 2)
    assert event_label(named[0]).startswith("westbound axle 2: t = 1.000 s")


def test_save_recording_writes_the_events_recording_with_both_vehicles(tab, event_run):
    """The Recording folder's Save, server side: the event shown (not re-simulated), every vehicle's contact."""
    from rerun.chunk import RrdReader

    _, session = tab
    path = session.save_recording()
    assert path.name.startswith("meeting-pair_") and path.suffix == ".rrd"
    entities = {chunk.entity_path for chunk in RrdReader(path).stream()}
    for k, v in enumerate(event_run.event.vehicles):
        assert any(e.startswith(f"/contact/{k + 1}_{v.name}/axle") for e in entities), sorted(entities)


def test_truck_pose_of_a_right_to_left_truck_is_the_mirror_image_about_its_front_axle():
    """Pure geometry: the same DOFs (a body bouncing and pitching, front up) driving towards −x give the
    body centres mirrored about the front axle and the displayed pitch reversed (its front is at −x)."""
    from engine.presets import load_vehicle
    from explorer import scene as geo

    vehicle = load_vehicle("5-axle")
    offsets = np.array([a.offset for a in vehicle.axles])
    dofs = np.zeros(vehicle.n_dof)
    dofs[0], dofs[1] = 0.01, 0.02            # m, rad: the first body's bounce and pitch
    x0, flat = 12.0, np.zeros(len(offsets))
    forces = np.full(len(offsets), 50e3)
    east = geo.truck_pose(vehicle, x0 - offsets, flat, forces, dofs, geo.VerticalScale())
    west = geo.truck_pose(vehicle, x0 + offsets, flat, forces, dofs, geo.VerticalScale(), direction=-1.0)
    np.testing.assert_allclose(west.body_centre[:, 0] - x0, -(east.body_centre[:, 0] - x0), atol=1e-12)
    np.testing.assert_allclose(west.body_centre[:, 2], east.body_centre[:, 2], atol=1e-12)
    np.testing.assert_allclose(west.body_pitch, -east.body_pitch, atol=1e-12)
    assert east.body_pitch[0] != 0.0 and np.all(west.body_centre[:, 0] > x0)
