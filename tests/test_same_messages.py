"""The same bad value gets the same one-line message from every entry point: the command line, a study
TOML file and the explorer's fields (engine/validation.py holds the rules). The explorer is driven
through its own connection: an in-process websocket client, and the control values a client sends
dispatched as viser dispatches them."""

from __future__ import annotations

import asyncio
import threading

import pytest
from waiting import wait_until

from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port
from explorer.cli import main

STUDY = 'bridges = ["simply-supported-15"]\nvehicles = ["2-axle"]\nclasses = ["A"]\n'

# (bad value, message, command line, study TOML lines, explorer fields: panel attribute → value, or None)
CASES = [
    ("speed -3", "speed: must be > 0 km/h, got -3",
     ["run", "--speed", "-3"], None, {"speed": -3.0}),       # no TOML file holds one speed
    ("speeds -3", "speeds: must be > 0 km/h, got -3",
     ["sweep", "--speeds", "-3"], "speeds = [-3]", {"sweep_from": "-3"}),
    ("profiles 0", "profiles: must be an integer >= 1, got 0",
     ["sweep", "--profiles", "0"], "profiles = 0", {"sweep_profiles": "0"}),
    ("a malformed range", "speeds: need START <= STOP and STEP > 0, got '100:50:10'",
     ["sweep", "--speeds", "100:50:10"], 'speeds = "100:50:10"', {"sweep_from": "100", "sweep_to": "50",
                                                                  "sweep_step": "10"}),
]


@pytest.fixture(scope="module")
def explorer():
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    client = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
    client.start()
    try:
        session = wait_until(lambda: next(iter(app.sessions.values()), None), what="the session")
        wait_until(lambda: session.run is not None and session.settled(), what="the first run")
        yield session
    finally:
        stop.set()
        client.join()
        app.stop()


def _explorer_message(session, fields: dict) -> str:
    """Send ``fields`` as a client would, then (for the sweep's fields) click Run sweep; the rejection shown."""
    from viser import _messages

    gui, p = session.client.gui, session.panels
    before = len(session.rejected)
    saved = {name: getattr(p, name).value for name in fields}

    async def send(handle, value):
        message = _messages.GuiUpdateMessage(handle._impl.uuid, {"value": value})
        await gui._websock_interface._handle_incoming_message(session.client.client_id, message)

    def dispatch(handle, value):
        asyncio.run_coroutine_threadsafe(send(handle, value), gui._event_loop).result(30)

    for name, value in fields.items():
        dispatch(getattr(p, name), value)
    if any(name.startswith("sweep_") for name in fields):
        wait_until(lambda: all(getattr(p, n).value == v for n, v in fields.items()), what="the sweep fields")
        dispatch(p.sweep_run, True)
    wait_until(lambda: len(session.rejected) > before, what=f"the rejection of {fields}")
    for name, value in saved.items():             # the panel as it was, for the next case
        getattr(p, name).value = value
    return session.rejected[-1]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_the_same_bad_value_gets_the_same_message_everywhere(case, capsys, tmp_path, explorer):
    _, message, argv, toml_line, fields = case
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"vbi: error: {message}\n"
    if toml_line is not None:
        config = tmp_path / "study.toml"
        config.write_text(STUDY + toml_line + "\n")
        assert main(["study", "--config", str(config), "--out", str(tmp_path / "out")]) == 2
        out, err = capsys.readouterr()
        assert out == "" and err == f"vbi: error: {message}\n"
        assert not (tmp_path / "out").exists()
    assert _explorer_message(explorer, fields) == message
