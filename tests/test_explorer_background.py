"""Runs past a session's interactive budget: computed in a child process with a progress bar and a
Cancel button, never blocking the session or another one (server-side objects with in-process
websocket clients, as tests/test_explorer_release.py). Every wait is on an observable event: a child
held at its start by the simulator's gate, a state, a process's exit, a run on screen."""

from __future__ import annotations

import asyncio
import os
import signal
import threading

import numpy as np
import pytest
from waiting import wait_until

from engine.errors import InputError
from explorer import session as ss
from explorer.app import ExplorerApp
from explorer.background import BackgroundRun
from explorer.bench_explorer import _drain, _free_port

HEAVY_SPANS = "60, 60, 60, 60, 60"
HEAVY = ss.Settings(spans=(60.0,) * 5, vehicle="5-axle", speed_kmh=10.0)   # ≈ 23 s and ≈ 1.8 GiB


@pytest.fixture
def app():
    """An explorer server and a way to connect in-process websocket clients to it."""
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    threads: list = []

    def connect():
        known = set(app.sessions)
        thread = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
        thread.start()
        threads.append(thread)
        session = wait_until(lambda: next((s for k, s in list(app.sessions.items()) if k not in known), None),
                             what="the new client's session")
        wait_until(lambda: session.run is not None and session.settled(), what="its first run on screen")
        return session

    app.connect = connect
    try:
        yield app
    finally:
        stop.set()
        for thread in threads:
            thread.join(timeout=10)
        app.stop()


def send(session, handle, value) -> None:
    """A value from the browser for ``handle``, through the connection's own dispatch (its callbacks
    run on viser's thread pool, as for a real browser)."""
    from viser import _messages

    gui = session.client.gui
    message = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value})
    dispatch = gui._websock_interface._handle_incoming_message(session.client.client_id, message)
    asyncio.run_coroutine_threadsafe(dispatch, gui._event_loop).result(10)


def choose_heavy(session) -> None:
    """The heavy setting chosen with the controls, as a user would: the 5-axle truck at 10 km/h over
    five 60 m spans (the last change starts the background run)."""
    p = session.panels
    send(session, p.vehicle, "5-axle")
    send(session, p.speed, 10.0)
    send(session, p.layout, "custom")
    wait_until(lambda: session.settled() and session.run_settings.spans == (15.0, 20.0),
               what="the custom 15 + 20 m layout on screen")
    send(session, p.spans, HEAVY_SPANS)


def test_the_budgets_interactive_background_and_refused():
    """The default crossing is interactive; the heavy setting is past the interactive budget but within
    the background one; five 60 m spans at 5 km/h (≈ 3.3 GiB) are refused with their estimate."""
    assert not ss.run_cost(ss.Settings()).background
    cost = ss.check_session_budget(HEAVY)
    assert cost.background and ss.INTERACTIVE_SECONDS < cost.seconds <= ss.BACKGROUND_SECONDS
    assert cost.bytes <= ss.BACKGROUND_MEMORY_GIB * 1024**3
    with pytest.raises(InputError, match=r"^run: this run would take ≈ .* and ≈ 3\.\d+ GiB, more than a session may "
                                         r"use \(3 min and 2 GiB, in the background\); choose a higher speed"):
        ss.validate(HEAVY.replace(speed_kmh=5.0))


def test_a_heavy_setting_runs_in_the_background_with_progress_and_cancel_stops_it(app):
    session = app.connect()
    p = session.panels
    choose_heavy(session)
    job = wait_until(lambda: session.simulator.background, what="the background run to start")
    assert job.settings == HEAVY and session.settings == HEAVY
    wait_until(lambda: p.background_progress.visible and p.background_cancel.visible and p.background_progress.value > 0
               and p.status.content.startswith("Computing in the background… "), what="the progress bar and Cancel")
    first = p.background_progress.value
    wait_until(lambda: p.background_progress.value > first, what="the progress to advance")
    before = session.run_settings
    assert before.spans == (15.0, 20.0) and job.process.poll() is None     # computing, the previous run shown

    send(session, p.background_cancel, True)                                # Cancel, clicked
    wait_until(lambda: job.state == "cancelled" and job.process.returncode is not None, what="the child to end")
    assert job.process.returncode == -signal.SIGKILL                       # killed while it computed
    assert not os.path.exists(job.path)
    wait_until(lambda: session.settled() and not p.background_progress.visible, what="the session to be idle")
    assert session.run_settings == before and session.settings == before  # the previous run stays, in force
    assert p.speed.value == 10.0 and p.spans.value == "15, 20" and p.layout.value == "custom"
    assert not p.background_cancel.visible and p.status.content.startswith("**Cancelled**: the run at 10 km/h")
    assert session.simulator.runs_cancelled == 1 and session.shown[-1] == before


def test_another_session_is_served_and_a_new_change_supersedes_the_background_run(app):
    """Session A's background run is held in progress (its child waits at the gate); session B's speed
    change is served meanwhile; A's next control change kills A's run and is shown; closing the session
    (its tab disconnects) kills a background run still in progress."""
    a, b = app.connect(), app.connect()
    a.simulator.gate = threading.Event()            # never set: A's child waits, in progress, until killed
    choose_heavy(a)
    job = wait_until(lambda: a.simulator.background, what="A's background run to start")
    wait_until(lambda: a.panels.background_progress.visible, what="A's progress bar")

    send(b, b.panels.speed, 95.0)
    wait_until(lambda: b.settled() and b.run_settings.speed_kmh == 95.0, what="B's run at 95 km/h on screen")
    assert job.state == "running" and job.process.poll() is None and not a.settled()   # A's run still in progress
    assert b.run.result.speed == pytest.approx(95.0 / 3.6, rel=1e-12)

    send(a, a.panels.layout, "2×15 m")               # A's next change: the latest request wins
    wait_until(lambda: a.settled() and a.run_settings.spans == (15.0, 15.0), what="A's new run on screen")
    assert job.state == "cancelled" and job.process.returncode == -signal.SIGKILL
    assert a.run_settings == a.settings == ss.Settings(vehicle="5-axle", speed_kmh=10.0)
    assert a.simulator.runs_cancelled == 1
    # the streaming thread hides the bar in its next slow pass (the clock's, a few times a second)
    wait_until(lambda: not a.panels.background_progress.visible, what="A's progress bar hidden")

    a.request(spans=HEAVY.spans)                      # again in the background, then the tab closes
    second = wait_until(lambda: a.simulator.background, what="A's second background run")
    a.close()                                         # what the server does when the tab disconnects
    assert second.state == "cancelled" and second.process.returncode == -signal.SIGKILL


def test_a_finished_background_run_is_shown_like_any_run(app, monkeypatch):
    """With the interactive budget at 0 s every run goes to the background: the run the child computed
    is shown with the engine's numbers of the same settings, and its hand-over file is gone."""
    session = app.connect()
    monkeypatch.setattr(ss, "INTERACTIVE_SECONDS", 0.0)
    send(session, session.panels.speed, 70.0)
    wait_until(lambda: session.settled() and session.run_settings.speed_kmh == 70.0, what="the run at 70 km/h")
    job = session.simulator.finished_background[-1]
    assert job.state == "done" and job.process.returncode == 0 and not os.path.exists(job.path)
    reference = ss.simulate(session.run_settings)
    np.testing.assert_array_equal(session.run.result.moments, reference.result.moments)
    assert session.run.factors.values == reference.factors.values
    wait_until(lambda: session.panels.status.content == "" and not session.panels.background_progress.visible,
               what="the computing line and the progress bar to go")


def test_a_background_run_that_fails_reports_one_line():
    job = BackgroundRun(ss.Settings(vehicle="no-such-truck"), 1.0)
    wait_until(lambda: job.wait(0.05), what="the child to end")
    assert job.state == "failed" and job.process.returncode == 1
    assert "\n" not in job.message and "Traceback" not in job.message and "no-such-truck" in job.message
    with pytest.raises(InputError):
        job.result()
    assert not os.path.exists(job.path)
