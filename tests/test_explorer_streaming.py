"""A lecture hall's streams: one streaming thread serves every tab (explorer.streaming.Streamer), a run
that is ready is swapped in before the plain frames of the other tabs, and a closed tab is no longer
drawn. In-process websocket clients speaking viser's protocol, as in `vbi bench --explorer`.

No timing decides these tests: they record the order of what the server does (frames drawn, runs
swapped in) and wait only for observable events (tests/waiting.py)."""

from __future__ import annotations

import threading

import pytest
from waiting import wait_until

from explorer import streaming
from explorer_clients import one_client
from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port
from explorer.scene_view import SceneView

SESSIONS = 8
TRIALS = 12


@pytest.fixture
def hall():
    """An explorer with :data:`SESSIONS` streaming clients, each showing its first run and settled."""
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    clients = [threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
               for _ in range(SESSIONS)]
    try:
        for client in clients:
            client.start()
        wait_until(lambda: len(app.sessions) == SESSIONS
                   and all(s.run is not None and s.settled() for s in app.sessions.values()),
                   what=f"{SESSIONS} sessions showing their first run")
        yield app
    finally:
        stop.set()
        for client in clients:
            client.join(timeout=10)
        app.stop()


def _record_frames(monkeypatch, app) -> list:
    """Record every frame drawn, as ``(session, the other sessions' runs waiting to be swapped in, thread)``
    at the moment the frame starts."""
    frames: list = []
    owner = {id(s.view): s for s in app.sessions.values()}
    draw = SceneView.frame

    def frame(view, k):
        session = owner.get(id(view))
        if session is not None:
            waiting = tuple(id(other._pending) for other in list(app.sessions.values())
                            if other is not session and other._pending is not None)
            frames.append((session, waiting, threading.get_ident()))
        return draw(view, k)

    monkeypatch.setattr(SceneView, "frame", frame)
    return frames


def test_a_ready_run_is_swapped_in_before_the_next_plain_frame_of_the_other_sessions(hall, monkeypatch):
    """A session's run, once handed on by its simulator, is installed before any other session's next
    frame: of the frames of the other sessions, at most one — the one already being drawn when the run
    was handed on — starts while it waits. (With a streaming thread per session, the other sessions'
    threads went on drawing while it waited for the interpreter lock.)"""
    app = hall
    sessions = list(app.sessions.values())
    frames = _record_frames(monkeypatch, app)
    installed: list = []
    swap = streaming.install

    def install(session, run, settings):
        installed.append(id(session._pending))
        return swap(session, run, settings)

    monkeypatch.setattr(streaming, "install", install)
    for trial in range(TRIALS):
        session = sessions[trial % SESSIONS]
        speed = 61.0 + trial
        drawn = len(frames)        # the other sessions are streaming: each has drawn a frame since the last trial
        wait_until(lambda: {s for s, _, _ in frames[drawn:]} >= set(sessions) - {session},
                   what="a frame of every other session")
        session.request(speed_kmh=speed)
        wait_until(lambda: session.run_settings.speed_kmh == speed and session.settled(),
                   what=f"the run at {speed} km/h on screen")
    assert len(installed) == TRIALS
    drawn_while_waiting = {run: sum(run in waiting for _, waiting, _ in frames) for run in installed}
    assert all(n <= 1 for n in drawn_while_waiting.values()), list(drawn_while_waiting.values())


def test_one_thread_draws_every_session_and_a_closed_session_is_no_longer_drawn(hall, monkeypatch):
    """Every session's frames come from one thread (the only writer of every scene); once a session is
    closed, none of its frames is drawn while the others go on."""
    app = hall
    frames = _record_frames(monkeypatch, app)
    wait_until(lambda: {s for s, _, _ in frames} == set(app.sessions.values()), what="a frame of every session")
    assert len({thread for _, _, thread in frames}) == 1
    closed = next(iter(app.sessions.values()))
    closed.close()
    after = len(frames)
    others = [s for s in app.sessions.values() if s is not closed]
    passes = {s: s.stream_passes for s in others}
    wait_until(lambda: all(s.stream_passes > passes[s] + 5 for s in others),
               what="five more passes of every other session")
    assert closed not in [s for s, _, _ in frames[after:]]
    assert not closed.streamer.sessions.count(closed)


def test_a_pass_racing_a_closing_tab_warns_nothing_and_other_writes_still_would():
    """A tab closes while the streaming thread draws it: the pass's writes to the closed connection are
    expected (viser's sanctioned scope, :func:`explorer.streaming.departed_writes_allowed`) and warn nothing in
    the server's terminal — a write to the same closed connection outside a pass still gets viser's warning."""
    import time
    import warnings

    with one_client() as (app, session, stop, client):
        wait_until(session.settled, what="the session settled")
        buffer = session.client._websock_connection.get_message_buffer()
        stop.set()
        client.join(timeout=10)
        wait_until(lambda: buffer.done and session._closed, what="the tab's connection closed")
        now = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            assert streaming.stream_pass(session, streaming.StreamState(last=now, next_frame=now, next_slow=now),
                                         now) is False        # the frame drawn; the stream of a closed session ends
            drawn = list(caught)
            session.view.frame(0)                             # the same writes outside a pass
            outside = caught[len(drawn):]
        assert not [w for w in drawn if "closed connection" in str(w.message)], [str(w.message) for w in drawn]
        assert any("closed connection" in str(w.message) for w in outside)


def test_the_home_view_set_as_a_tab_closes_warns_nothing_and_other_writes_still_would():
    """The home view is also set from the camera's update callback (a canvas of another shape) and the Home
    button's, which viser may run just after the tab has closed: those writes warn nothing in the server's
    terminal either — a plain write to the same closed connection still gets viser's warning."""
    import warnings

    with one_client() as (app, session, stop, client):
        wait_until(session.settled, what="the session settled")
        camera = session.client.camera
        camera.position = (1.0, 2.0, 3.0)                    # away from the home view, so that it is written anew
        buffer = session.client._websock_connection.get_message_buffer()
        stop.set()
        client.join(timeout=10)
        wait_until(lambda: buffer.done and session._closed, what="the tab's connection closed")
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            streaming.home_camera(camera, session.run)
            homed = list(caught)
            camera.position = (4.0, 5.0, 6.0)                # a write outside the home view's scope
            outside = caught[len(homed):]
        assert not [w for w in homed if "closed connection" in str(w.message)], [str(w.message) for w in homed]
        assert any("closed connection" in str(w.message) for w in outside)
