"""One sweep, three front doors: the explorer's Speed sweep panel, ``vbi sweep`` and the Python API
all run the engine's sweep (:func:`engine.study.sweep`) and give the same numbers."""

from __future__ import annotations

import json
import threading

import numpy as np
from waiting import wait_until

from engine import load_bridge, load_vehicle, sweep
from explorer.app import ExplorerApp
from explorer.bench_explorer import _drain, _free_port
from explorer.cli import main

SPEEDS = (60.0, 70.0, 80.0)
PROFILES = 2


def test_the_panel_the_command_line_and_the_python_api_sweep_the_same_numbers(capsys):
    # the explorer's default tab: continuous-2x15, 2-axle truck, class B, seed 1, 100 m approach
    port = _free_port()
    app = ExplorerApp(port=port)
    stop = threading.Event()
    client = threading.Thread(target=_drain, args=(f"ws://127.0.0.1:{port}", stop, [0]), daemon=True)
    try:
        client.start()
        session = wait_until(lambda: next(iter(app.sessions.values()), None), what="the session")
        wait_until(lambda: session.run is not None, what="the first run")
        session.start_sweep(SPEEDS[0], SPEEDS[-1], 10.0, PROFILES)
        panel = wait_until(lambda: session.sweep, what="the panel's sweep")
        assert session.panels.sweep_progress.value == 100.0
    finally:
        stop.set()
        client.join()
        app.stop()

    capsys.readouterr()
    assert main(["sweep", "--bridge", "continuous-2x15", "--vehicle", "2-axle", "--roughness", "B",
                 "--speeds", "60:80:10", "--profiles", str(PROFILES), "--seed", "1", "--json", "--quiet"]) == 0
    command_line = json.loads(capsys.readouterr().out)

    api = sweep(load_bridge("continuous-2x15"), load_vehicle("2-axle"), "B", list(SPEEDS), PROFILES, seed=1)

    assert list(panel.speeds_kmh) == list(api.speeds_kmh) == command_line["speeds_kmh"] == list(SPEEDS)
    assert panel.factor_names == api.factor_names == list(command_line["factors"])
    for name in api.factor_names:
        np.testing.assert_array_equal(panel.values[name], api.values[name])      # bit-identical per profile
        assert command_line["factors"][name]["mean"] == api.mean(name).tolist()
        assert command_line["factors"][name]["std"] == api.std(name).tolist()
    assert (panel.contact, panel.modes, panel.approach) == (api.contact, api.modes, api.approach)
