"""Inputs that used to raise a traceback, exhaust memory, hang or give silent nonsense: each is one
line naming the option, exit status 2, nothing written, and refused before anything large is
allocated (the peak of traced memory stays small)."""

from __future__ import annotations

import errno
import tracemalloc

from engine import limits
from explorer.cli import main

BRIDGE = """spans = [{spans}]
element_length = {element}
E = 35e9
I = 0.5273
mass_per_length = 28125.0
damping_ratio = 0.03
"""


def bridge(folder, name, spans="15.0", element="0.5"):
    path = folder / name
    path.write_text(BRIDGE.format(spans=spans, element=element))
    return str(path)


def cases(folder):
    """(argv, what the one error line must contain)."""
    not_utf8 = folder / "latin1.toml"
    not_utf8.write_bytes(b'name = "Br\xfccke"\nspans = [15.0]\n')
    stiff = folder / "stiff.toml"
    stiff.write_text('model = "sprung-mass"\nm = 2e4\nk = 1e300\nc = 5e4\n')
    strings = folder / "strings.toml"
    strings.write_text('bridges = ["continuous-2x15"]\nvehicles = ["2-axle"]\nclasses = ["A"]\nspeeds = [60, "80"]\n')
    (folder / "folder.csv").mkdir()
    (folder / "folder.rrd").mkdir()
    (folder / "a-file").write_text("")
    return [
        (["run", "--speed", "1e-300"], "max-memory: this crossing (2.42e+305 steps of 0.002 s x 1 profile(s)) would need "
                                       "more than 1e9 GiB, more than the budget of 4 GiB"),
        (["run", "--speed", "1e-3"], "max-memory: this crossing (2.42e+08 steps"),
        (["run", "--dt", "1e-9"], "max-memory: this crossing (6.05e+09 steps of 1e-09 s"),
        (["sweep", "--speeds", "1e-3:1e-3:1", "--profiles", "2"], "max-memory: 1 work unit(s) at once"),
        (["run", "--speed", "1e9"], "dt: at 1e+09 km/h the vehicle moves 5.56e+05 m in a step of 0.002 s"),
        (["run", "--dt", "10"], "dt: at 80 km/h the vehicle moves 222 m in a step of 10 s, more than one element"),
        (["run", "--dt", "1"], "dt: at 80 km/h the vehicle moves 22.2 m"),
        (["run", "--dt", "0.05", "--speed", "20"], "vehicle: '2-axle' has a natural frequency of 10.2 Hz, above the "
                                                   "10 Hz that a time step of 0.05 s resolves"),
        (["run", "--vehicle", "moving-force", "--dt", "0.1", "--speed", "4"],
         "dt: 0.1 s is too coarse for the bridge's first mode (5.66 Hz needs dt <= 0.0884 s: auto would keep no "
         "mode); use a smaller dt, or a number of modes (--modes N, modes = N in a file)"),
        (["run", "--vehicle", "moving-force", "--dt", "0.1", "--speed", "4", "--allow-coarse"],
         "dt: 0.1 s is too coarse for the bridge's first mode"),          # not waived: auto would keep no mode
        (["run", "--theta", "1e9"], "theta: must be <= 2"),
        (["run", "--bump", "0.05", "0.001"], "bump length: 0.001 m is shorter than two road samples (0.02 m)"),
        (["run", "--bump", "1e9", "1", "--shape-at", "5"], "bump height: 1000000000 m is more than 1 m either way"),
        (["run", "--ramp", "-1.5", "2", "--shape-at", "5"], "ramp height: -1.5 m is more than 1 m either way"),
        (["run", "--bump", "0.05", "1", "--shape-at", "500"], "shape-at: the bump at x = 500..501 m is off the vehicle's path"),
        (["run", "--ramp", "0.05", "1", "--shape-at", "-500"], "shape-at: the ramp at x = -500..-499 m is off"),
        (["run", "--bridge", bridge(folder, "one-element.toml", "0.5")], "span 1: 0.5 m is 1 element(s) of 0.5 m"),
        (["run", "--bridge", bridge(folder, "many.toml", ", ".join(["15.0"] * 1000))],
         "max-memory: the model of bridge 'many' (30001 nodes, 59001 DOF) would need ≈ 352 GiB"),
        (["info", "--bridge", bridge(folder, "fine.toml", element="0.001")], "max-memory: the model of bridge 'fine'"),
        (["run", "--bridge", bridge(folder, "fine2.toml", element="0.001")], "more than one element (0.001 m)"),
        (["run", "--bridge", bridge(folder, "long.toml", "1e5")], "max-memory: the model of bridge 'long'"),
        (["info", "--bridge", bridge(folder, "hundred.toml", ", ".join(["15.0"] * 100)), "--max-memory", "1"],
         "max-memory: the model of bridge 'hundred' (3001 nodes, 5901 DOF)"),
        (["run", "--max-memory", "0"], "max-memory: must be > 0 GiB, got '0'"),
        (["run", "--vehicle", str(stiff)], "vehicle: 'stiff' has a natural frequency of 1.13e+147 Hz, above the 250 Hz that"),
        (["run", "--bridge", str(not_utf8)], "bridge: " + str(not_utf8) + ": is not a text file (TOML is UTF-8)"),
        (["run", "--vehicle", str(not_utf8)], "is not a text file (TOML is UTF-8)"),
        (["study", "--config", str(not_utf8), "--out", str(folder / "o")], "study latin1.toml: is not a text file"),
        (["study", "--config", str(strings), "--out", str(folder / "o")],
         "speeds: expected a list of numbers in km/h, got [60, '80']"),
        (["sweep", "--scheduler", "tcp://127.0.0.1:9", "--scheduler-timeout", "1e9"],
         "scheduler-timeout: must be in (0, 600] s, got '1e9'"),
        (["run", "--profile", "/dev/zero"], "profile: '/dev/zero' is not a regular file"),
        (["run", "--profile", str(folder)], f"profile: {str(folder)!r} is a folder, not a file"),
        (["run", "--out", str(folder / "folder.csv")], "out: " + repr(str(folder / "folder.csv")) + " is a folder"),
        (["run", "--rrd", str(folder / "folder.rrd")], "rrd: " + repr(str(folder / "folder.rrd")) + " is a folder"),
        (["sweep", "--out", str(folder / "a-file")], "exists and is not a folder"),
        (["sweep", "--record-critical", str(folder / "a-file")], "record-critical: "),
    ]


def test_each_case_is_one_line_exit_2_nothing_written_and_nothing_large_allocated(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv, needle in cases(tmp_path):
        before = sorted(p.name for p in tmp_path.rglob("*"))
        tracemalloc.start()
        try:
            status = main(argv)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert status == 2 and out == "", (argv, out, err)
        assert len(lines) == 1 and lines[0].startswith("vbi: error: ") and needle in lines[0], (argv, err)
        assert sorted(p.name for p in tmp_path.rglob("*")) == before, argv
        assert peak < 200 * 1024**2, (argv, peak)       # refused before the job's arrays were made


def test_a_full_disk_while_writing_is_one_line_and_leaves_nothing(capsys, tmp_path, monkeypatch):
    import numpy as np

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full)
    target = tmp_path / "run.csv"
    status = main(["run", "--approach", "5", "--out", str(target)])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err == f"vbi: error: {target}: cannot write (No space left on device)\n"
    assert list(tmp_path.iterdir()) == []


def test_a_long_job_says_how_long_before_it_starts(capsys, monkeypatch):
    from engine import study

    def stop(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(study, "execute_units", stop)
    monkeypatch.setattr("explorer.studies.execute_units", stop, raising=False)
    status = main(["sweep", "--speeds", "5:120:0.5", "--profiles", "1000", "--quiet"])
    err = capsys.readouterr().err
    assert status == 130
    assert err.startswith("vbi: this sweep (231000 crossings") and "on this machine (a rough estimate)" in err


def test_estimates_grow_with_the_job():
    from engine.presets import load_bridge, load_vehicle

    b, v = load_bridge("continuous-2x15"), load_vehicle("5-axle")
    one = limits.run_estimate(b, v, 20.0, 100.0, 0.002, 1, histories=True)
    many = limits.run_estimate(b, v, 20.0, 100.0, 0.002, 100, histories=True)
    slow = limits.run_estimate(b, v, 2.0, 100.0, 0.002, 1, histories=True)
    envelope = limits.run_estimate(b, v, 20.0, 100.0, 0.002, 100, histories=False)
    assert one.bytes < many.bytes and one.bytes < slow.bytes and envelope.bytes < many.bytes
    assert 9 * one.seconds < slow.seconds < 11 * one.seconds
    # the default crossing is far inside the budget; its estimate is of the right order (histories ~ 10 MB)
    assert 1e6 < one.bytes < 1e8
    assert limits.model_dofs(b) == (61, 119)


def test_allow_coarse_is_a_bool_and_waives_the_vehicle_frequency_rule_too():
    """``Scenario.allow_coarse`` waives both time-step rules of the README's Limits (the step length and the
    vehicle's frequencies), and only a bool turns it on: ``"no"`` is an error, not a truthy yes."""
    import pytest

    from engine.errors import InputError
    from engine.presets import load_bridge
    from engine.scenario import Scenario
    from engine.vehicle import sprung_mass

    bridge, stiff = load_bridge("continuous-2x15"), sprung_mass(1e3, 1e9, 0.0)      # 159 Hz: needs dt <= 3.1 ms
    with pytest.raises(InputError, match="^vehicle: 'sprung-mass' has a natural frequency of 159 Hz, above the 100 Hz"):
        Scenario(bridge=bridge, vehicle=stiff, speed=20.0, dt=0.005)
    Scenario(bridge=bridge, vehicle=stiff, speed=20.0, dt=0.005, allow_coarse=True)
    with pytest.raises(InputError, match="^allow_coarse: must be True or False, got 'no'"):
        Scenario(bridge=bridge, vehicle=stiff, speed=20.0, allow_coarse="no")
