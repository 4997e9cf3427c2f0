"""A plain frame's cost (explorer.scene_writes): every property a frame writes is queued as the message viser's
own setter would queue, without going through that setter (its casts and comparisons took a third of the
streaming thread's time with 30 tabs), and the truck is drawn where it was before.

Nothing here is timed: the tests count and compare the messages queued."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import viser
import viser._scene_handles as scene_handles
from viser._assignable_props_api import AssignablePropsBase
from viser.infra._async_message_buffer import AsyncMessageBuffer
from waiting import wait_until

from explorer import scene as geo
from explorer import scene_writes as sw
from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port

MAX_SCENE_MESSAGES_5_AXLE = 28    # deck, road, 5 axles (position, squash), 2 bodies (position, pitch), springs,
#                                   arrows, 5 force labels (position, text): one message per part that moved


def _capture(monkeypatch) -> list:
    """The messages queued from this thread from now on."""
    queued: list = []
    me = threading.get_ident()
    push = AsyncMessageBuffer.push

    def record(buffer, message):
        if threading.get_ident() == me:
            queued.append(message)
        return push(buffer, message)

    monkeypatch.setattr(AsyncMessageBuffer, "push", record)
    return queued


def _payload(message) -> tuple:
    """What a message sends, its node's name and owner left out; arrays as (dtype, shape, values)."""
    def plain(value):
        if isinstance(value, np.ndarray):
            return (str(value.dtype), value.shape, value.tolist())
        if isinstance(value, dict):
            return {k: plain(v) for k, v in value.items()}
        if isinstance(value, (tuple, list)):
            return tuple(plain(v) for v in value)
        return value
    fields = {k: plain(v) for k, v in vars(message).items() if k not in ("name", "uuid", "owner") and not k.startswith("_")}
    return type(message).__name__, fields


@pytest.fixture
def server():
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    yield server
    server.stop()


def test_each_write_queues_the_message_of_viser_s_setter_and_nothing_for_an_equal_value(server, monkeypatch):
    """Written through viser's setter on one node and through explorer.scene_writes on a twin: the same
    message (type and values), the same value held by the handle, and no message for an equal value."""
    scene = server.scene
    queued = _capture(monkeypatch)
    points = np.random.default_rng(1).normal(size=(12, 2, 3))
    cases = [
        (lambda name: scene.add_frame(name, show_axes=False), "position", (1.5, -0.25, 3.0), sw.set_position),
        (lambda name: scene.add_frame(name, show_axes=False), "wxyz", geo.pitch_quaternion(0.01), sw.set_wxyz),
        (lambda name: scene.add_frame(name, show_axes=False), "scale", (1.0, 1.0, 0.93), None),
        (lambda name: scene.add_label(name, "0.0 kN"), "text", "51.3 kN", None),
        (lambda name: scene.add_line_segments(name, np.zeros((1, 2, 3)), (0, 0, 0)), "points", points, None),
        (lambda name: scene.add_line_segments(name, np.zeros((12, 2, 3)), (0, 0, 0)), "colors",
         np.full((12, 2, 3), 230, dtype=np.uint8), None),
        (lambda name: scene.add_mesh_simple(name, np.zeros((8, 3)), np.zeros((2, 3), np.uint32)), "vertices",
         np.arange(24.0).reshape(8, 3) / 7, None),
    ]
    for i, (make, prop, value, write) in enumerate(cases):
        theirs, mine = make(f"/theirs/{i}"), make(f"/mine/{i}")
        del queued[:]
        setattr(theirs, prop, value)
        expected = [_payload(m) for m in queued]
        del queued[:]
        if write is not None:
            assert write(mine, value)
        elif isinstance(value, np.ndarray):
            assert sw.set_array(mine, prop, value)
        else:
            assert sw.set_value(mine, prop, value)
        assert [_payload(m) for m in queued] == expected, prop
        assert queued[0].name == f"/mine/{i}"
        np.testing.assert_array_equal(np.asarray(getattr(mine, prop)), np.asarray(getattr(theirs, prop)))
        del queued[:]
        if write is not None:
            assert not write(mine, value)
        elif isinstance(value, np.ndarray):
            assert not sw.set_array(mine, prop, value.copy())
        else:
            assert not sw.set_value(mine, prop, value)
        assert queued == [], f"{prop}: an equal value is not sent again"
    plot = server.gui.add_uplot(data=(np.arange(5.0), np.zeros(5), np.zeros(5)), series=(
        viser.uplot.Series(label="t"), viser.uplot.Series(label="a"), viser.uplot.Series(label="marker")))
    twin = server.gui.add_uplot(data=(np.arange(5.0), np.zeros(5), np.zeros(5)), series=plot.series)
    data = (np.arange(5.0), np.linspace(0, 1, 5), np.eye(5)[2])
    del queued[:]
    plot.data = data
    expected = [_payload(m) for m in queued]
    del queued[:]
    sw.set_plot_data(twin, data)
    assert [_payload(m) for m in queued] == expected


@pytest.fixture
def five_axle():
    """An explorer with one streaming client showing the 5-axle truck; the session is then taken off the
    streaming thread, so that only the test draws its frames."""
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    client = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
    client.start()
    try:
        session = wait_until(lambda: next(iter(app.sessions.values()), None), what="a session")
        wait_until(lambda: session.run is not None and session.settled(), what="the first run")
        session.request(vehicle="5-axle")
        wait_until(lambda: session.run_settings.vehicle == "5-axle" and session.settled(), what="the 5-axle run")
        app.streamer.remove(session)
        yield session
    finally:
        stop.set()
        client.join(timeout=10)
        app.stop()


def _reference_pose(run, k: int, scale: geo.VerticalScale) -> dict:
    """The truck at step ``k`` as the scene drew it before explorer.scene_writes (np.polyfit per body)."""
    res, model, vehicle = run.result, run.model, run.scenario.vehicle
    x = res.axle_positions[k]
    w = res.deflection[0, k]
    on_deck = (x >= model.x_nodes[0]) & (x <= model.x_nodes[-1])
    surface = scale.road * np.interp(x, run.road.x, run.road.heights[0]) + \
        scale.deck * np.where(on_deck, np.interp(x, model.x_nodes, w), 0.0)
    compression = res.compression[0, k]
    squash = (2 * geo.WHEEL_RADIUS - np.maximum(compression, 0.0)) / (2 * geo.WHEEL_RADIUS)
    centre_z = surface + np.maximum(-compression, 0.0) + geo.WHEEL_RADIUS * squash
    dofs = res.vehicle_displacements[0, k]
    attach_z = centre_z + geo.SUSPENSION_LENGTH
    for i, axle in enumerate(vehicle.axles):
        if axle.body is not None and vehicle.axle_dof[i] >= 0:
            lever = vehicle.bodies[axle.body].x_cg - axle.offset
            attach_z[i] += scale.road * (dofs[2 * axle.body] + lever * dofs[2 * axle.body + 1] - dofs[vehicle.axle_dof[i]])
    bodies = []
    for b, (front, rear) in enumerate(geo.body_extents(vehicle)):
        carried = [i for i, a in enumerate(vehicle.axles) if a.body == b]
        slope, intercept = np.polyfit(x[carried], attach_z[carried], 1)
        x_mid = x[0] - 0.5 * (front + rear)
        pitch = np.arctan(slope)
        bodies.append(((x_mid, 0.0, intercept + slope * x_mid + geo.BODY_HEIGHT / 2 * np.cos(pitch)), pitch))
    return {"wheel_centre": np.stack([x, np.zeros_like(x), centre_z], axis=1), "squash": squash, "bodies": bodies}


def test_a_plain_frame_of_the_5_axle_truck_bypasses_viser_s_setters_and_draws_the_truck_where_it_was(
        five_axle, monkeypatch):
    """A frame of the 5-axle truck on the deck queues at most MAX_SCENE_MESSAGES_5_AXLE scene messages, none
    of them through viser's property or pose setters (the code before this went through them for every
    write), and its axles, wheels' squash, bodies and force labels are where the previous drawing put them."""
    session = five_axle
    run, view = session.run, session.view
    res = run.result
    setters = []
    assign = AssignablePropsBase.__setattr__
    pose_vector = scene_handles._set_pose_vector

    def counted_assign(handle, name, value):
        if name != "_impl":
            setters.append((type(handle).__name__, name))
        return assign(handle, name, value)

    def counted_pose(*args, **kwargs):
        setters.append(("pose", None))
        return pose_vector(*args, **kwargs)

    queued = _capture(monkeypatch)
    monkeypatch.setattr(AssignablePropsBase, "__setattr__", counted_assign)
    monkeypatch.setattr(scene_handles, "_set_pose_vector", counted_pose)
    on_deck = np.flatnonzero((res.axle_positions[:, -1] > 2.0) & (res.axle_positions[:, 0] < run.model.length - 2.0))
    for k in on_deck[[len(on_deck) // 3, 2 * len(on_deck) // 3]]:
        k = int(k)
        del queued[:], setters[:]
        with session.client.atomic():
            pose = view.frame(k)
        scene = [m for m in queued if type(m).__name__ != "GuiUpdateMessage"]
        assert setters == [] and 0 < len(scene) <= MAX_SCENE_MESSAGES_5_AXLE, (setters, [(type(m).__name__, m.name, list(getattr(m, "updates", {}))) for m in scene])
        assert not pose.lost_contact.any()     # no colour change in this frame (the colours' setter is viser's)
        ref = _reference_pose(run, k, view.scale)
        np.testing.assert_allclose([rod.position for rod in view.axle_rods], ref["wheel_centre"], atol=1e-9)
        np.testing.assert_allclose([rod.scale[2] for rod in view.axle_rods], ref["squash"], rtol=1e-12)
        for handle, (centre, pitch) in zip(view.bodies, ref["bodies"]):
            np.testing.assert_allclose(handle.position, centre, atol=1e-9)
            np.testing.assert_allclose(handle.wxyz, geo.pitch_quaternion(pitch), atol=1e-12)
        forces = res.contact_forces[0, k]
        assert [h.text for h in view.force_labels] == [f"{f / 1e3:.1f} kN" for f in forces]
        for h, f, x in zip(view.force_labels, forces, res.axle_positions[k]):
            assert h.position[0] == pytest.approx(x)
        np.testing.assert_allclose(view.springs.points, geo.spring_segments(pose, run.scenario.vehicle), atol=1e-5)
        assert view.step == k
