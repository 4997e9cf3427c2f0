"""A lecture hall's tabs come and go: every session is released when its client disconnects, and the
memory the server's Python objects and arrays hold does not grow round after round (in-process
websocket clients speaking viser's protocol, as in `vbi bench --explorer`). Memory is counted with
tracemalloc, not as the process's RSS, which the allocator and the rest of the test run move."""

from __future__ import annotations

import gc
import threading
import tracemalloc
import weakref

import pytest
from waiting import wait_until

from explorer.app import ExplorerApp
from explorer_clients import one_client
from explorer.bench_explorer import _drain, _free_port
from explorer.client_session import ClientSession

CLIENTS, ROUNDS = 6, 3
GROWTH_MIB = 8.0      # one leaked session would keep its run's histories, about 2.5 MiB each, x 6 per round


def _released(refs) -> bool:
    gc.collect()
    return all(ref() is None for ref in refs)


def test_sessions_are_released_on_disconnect_and_memory_stays_level(monkeypatch):
    refs: list = []
    init = ClientSession.__init__

    def tracked(self, *args, **kwargs):
        init(self, *args, **kwargs)
        refs.append(weakref.ref(self))

    monkeypatch.setattr(ClientSession, "__init__", tracked)
    port = _free_port()
    app = ExplorerApp(port=port)
    levels = []
    tracemalloc.start()
    try:
        for round_ in range(ROUNDS + 1):          # round 0 fills the per-process caches (models, roads)
            stop = threading.Event()
            clients = [threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
                       for _ in range(CLIENTS)]
            for client in clients:
                client.start()
            wait_until(lambda: len(app.sessions) == CLIENTS and all(s.run is not None for s in app.sessions.values()),
                       what=f"{CLIENTS} sessions showing their first run")
            stop.set()
            for client in clients:
                client.join()
            wait_until(lambda: not app.sessions, what="every session to be closed")
            wait_until(lambda: _released(refs), what="every closed session to be freed")
            levels.append(tracemalloc.get_traced_memory()[0] / 1024**2)
    finally:
        tracemalloc.stop()
        app.stop()
    assert len(refs) == CLIENTS * (ROUNDS + 1)
    # no growth after the caches are filled: every later round ends where the first did
    assert max(levels[1:]) < levels[0] + GROWTH_MIB, levels


def test_a_burst_of_2000_slider_updates_ends_showing_its_last_value():
    """What a slider dragged fast delivers: 2,000 speed updates through the connection's own message
    dispatch (viser runs the callbacks on its thread pool, concurrently). Ten bursts, each ending on
    another value: the run shown is always the last value's."""
    import asyncio

    from viser import _messages

    with one_client() as (app, session, stop, client):
        gui = session.client.gui
        uuid = session.panels.speed._impl.uuid

        async def burst(values):
            for value in values:
                message = _messages.GuiUpdateMessage(uuid, {"value": float(value)})
                await gui._websock_interface._handle_incoming_message(session.client.client_id, message)

        for trial in range(10):
            last = 60.0 + 7 * trial
            values = [5.0 + (k * 37) % 145 for k in range(1999)] + [last]
            asyncio.run_coroutine_threadsafe(burst(values), gui._event_loop).result(60)
            # the callbacks run after the dispatch returns: wait for the session to take the last value
            # (a stale value applied last would never get there) and for its run to be on screen
            wait_until(lambda: session.settings.speed_kmh == last, what=f"the session to take {last} km/h")
            wait_until(lambda: session.settled() and session.run_settings == session.settings,
                       what="the burst's run to be on screen")
            assert session.settings.speed_kmh == last, trial
            assert session.run_settings.speed_kmh == last and session.panels.speed.value == last, trial
            assert session.run.result.speed == pytest.approx(last / 3.6, rel=1e-12)


def test_moving_the_time_slider_pauses_playback_there():
    """Scrubbing while the crossing plays: the session shows the chosen time and pauses, and the
    stream keeps that time (it no longer moves the slider away under the user's hand)."""
    import asyncio

    from viser import _messages

    with one_client() as (app, session, stop, client):
        wait_until(lambda: session.run is not None and session.playback.playing, what="the crossing to play")
        gui = session.client.gui
        chosen = round(session.playback.duration / 3, 2)
        message = _messages.GuiUpdateMessage(session.panels.time._impl.uuid, {"value": chosen})
        dispatch = gui._websock_interface._handle_incoming_message(session.client.client_id, message)
        asyncio.run_coroutine_threadsafe(dispatch, gui._event_loop).result(10)
        wait_until(lambda: not session.playback.playing, what="playback to pause")
        passes = session.stream_passes
        wait_until(lambda: session.stream_passes > passes + 20, what="the stream to run on")
        assert session.playback.t == pytest.approx(chosen) and session.panels.time.value == pytest.approx(chosen)
        assert session.panels.play.label == "Play"


def test_the_panel_says_computing_while_a_run_is_computed(monkeypatch):
    """A run held in progress (an event the test controls): the status line says "Computing… x s"
    until the run is swapped in, then it is cleared."""
    from explorer import session as ss

    hold, entered = threading.Event(), threading.Event()
    simulate = ss.simulate

    def held(settings):
        if settings.speed_kmh == 93.0:
            entered.set()
            assert hold.wait(120)
        return simulate(settings)

    monkeypatch.setattr(ss, "simulate", held)
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    client = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
    try:
        client.start()
        session = wait_until(lambda: next(iter(app.sessions.values()), None), what="the session")
        wait_until(lambda: session.run is not None and session.settled(), what="the first run")
        session.request(speed_kmh=93.0)
        assert entered.wait(120)
        wait_until(lambda: session.panels.status.content.startswith("Computing… "), what="the computing line")
        hold.set()
        wait_until(lambda: session.settled() and session.run_settings.speed_kmh == 93.0, what="the run on screen")
        wait_until(lambda: session.panels.status.content == "", what="the computing line to go")
    finally:
        hold.set()
        stop.set()
        client.join(timeout=10)
        app.stop()


def test_a_rejection_is_shown_in_the_folder_of_the_control_that_caused_it():
    """A bad exaggeration is reported under the View controls, a bad playback rate under Playback;
    the Scenario folder's line stays as it was."""
    import asyncio

    from viser import _messages

    with one_client() as (app, session, stop, client):
        wait_until(lambda: session.run is not None and session.settled(), what="the first run")
        gui, p = session.client.gui, session.panels

        def send(handle, value):
            message = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value})
            dispatch = gui._websock_interface._handle_incoming_message(session.client.client_id, message)
            asyncio.run_coroutine_threadsafe(dispatch, gui._event_loop).result(10)

        send(p.deck_scale, 5000)                       # out of range
        wait_until(lambda: p.view_status.content.startswith("**Rejected**: deflection exaggeration"),
                   what="the View folder's message")
        send(p.rate, "fast")                           # wrong type
        wait_until(lambda: p.playback_status.content.startswith("**Rejected**: Playback rate ×: expected a number"),
                   what="the Playback folder's message")
        assert p.status.content == "" and p.deck_scale.value == 1000 and p.rate.value == 1.0
