"""The kernel is compiled (or loaded) once, ahead of use, and a compile failure is one line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core.errors import TypingError
from waiting import wait_until

from explorer.cli import main

ROOT = Path(__file__).resolve().parent.parent


USER_PATHS = """
import dataclasses, json
from numba.core.event import install_recorder
from numba.core.registry import CPUDispatcher
from engine import approach, kernel, march, reducers
from engine.batch import class_factors, speed_factors
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.warmup import warm_up
from explorer import session

def loaded():   # compiled functions called from Python and their specialisations in this process
    return {f"{m.__name__}.{name}": len(getattr(m, name).signatures) for m in (kernel, march, reducers, approach)
            for name in dir(m) if isinstance(getattr(m, name), CPUDispatcher) and getattr(m, name).signatures}

warm_up()
after_warm_up = loaded()
two_span, truck = load_bridge("continuous-2x15"), load_vehicle("5-axle")
base = Scenario(bridge=two_span, vehicle=truck, speed=80 * KMH, road=RoadSpec(roughness="B", seed=2), approach=10.0)
with install_recorder("numba:compile") as recorder:
    for changes in ({}, {"contact": "unilateral"}, {"modes": "all"}, {"modes": 3},
                    {"vehicle": load_vehicle("moving-force")}, {"integrator": "newmark"},
                    {"road": RoadSpec(kind="bump", height=0.05, length=1.0)}):
        scenario = dataclasses.replace(base, **changes)
        run_scenario(scenario, n_profiles=1)
        run_scenario(scenario, n_profiles=3, histories=False)
    for contact in ("bilateral", "unilateral"):
        for modes in ("auto", "all"):
            unit = dataclasses.replace(base, speed=60 * KMH, approach=100.0, contact=contact, modes=modes)
            speed_factors(unit, 1)
            speed_factors(unit, 4)
            class_factors(unit, ("A", "B", "smooth"), 3)
    session.simulate(session.Settings(spans=(15.0, 20.0), contact="unilateral"))
compiled = [e.data["dispatcher"].py_func.__qualname__ for _, e in recorder.buffer if e.is_start]
print(json.dumps({"after_warm_up": after_warm_up, "after_use": loaded(), "compiled": compiled}))
"""


def test_warm_up_leaves_nothing_to_compile_for_the_user_paths():
    """In a fresh process, after warm_up no run, sweep unit or explorer run reaches a compiled function
    or a specialisation that warm_up did not load (which would mean a compile of many seconds in front
    of a user, e.g. a one-profile road passed as a read-only view). A fresh process, because this one
    has run everything already; with or without a compile cache on disk."""
    process = subprocess.run([sys.executable, "-c", USER_PATHS], capture_output=True, text=True, cwd=ROOT,
                             check=True)
    result = json.loads(process.stdout.strip().splitlines()[-1])
    assert result["compiled"] == []
    assert result["after_use"] == result["after_warm_up"]
    for name in ("engine.kernel.advance", "engine.kernel.advance_one", "engine.reducers._envelope_block"):
        assert name in result["after_warm_up"], name
    assert set(result["after_warm_up"].values()) == {1}, result["after_warm_up"]   # one specialisation each


RUN_PATHS = """
import dataclasses, json, sys
from numba.core.event import install_recorder
from numba.core.registry import CPUDispatcher
from engine import approach, kernel, march, reducers
from engine.event_file import load_event, scenario_names
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.traffic import run_event
from engine.warmup import warm_up

def loaded():   # compiled functions called from Python and their specialisations in this process
    return {f"{m.__name__}.{name}": len(getattr(m, name).signatures) for m in (kernel, march, reducers, approach)
            for name in dir(m) if isinstance(getattr(m, name), CPUDispatcher) and getattr(m, name).signatures}

CONTACT = sys.argv[1]
warm_up("run", contact=CONTACT)
after_warm_up = loaded()
base = Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("5-axle"), speed=80 * KMH,
                road=RoadSpec(roughness="B", seed=2), approach=10.0, contact=CONTACT)
with install_recorder("numba:compile") as recorder:
    for changes in ({}, {"modes": "all"}, {"vehicle": load_vehicle("moving-force")},
                    {"integrator": "newmark"}, {"road": RoadSpec(kind="bump", height=0.05, length=1.0)}):
        run_scenario(dataclasses.replace(base, **changes), n_profiles=1)
    for name in scenario_names():
        run_event(dataclasses.replace(load_event(name), contact=CONTACT))
compiled = [e.data["dispatcher"].py_func.__qualname__ for _, e in recorder.buffer if e.is_start]
print(json.dumps({"after_warm_up": after_warm_up, "after_use": loaded(), "compiled": compiled}))
"""


@pytest.mark.parametrize("contact", ["bilateral", "unilateral"])
def test_the_run_scope_of_warm_up_leaves_nothing_to_compile_for_a_run(contact):
    """``vbi run`` warms up only what a single crossing with full histories and its contact model reaches
    (``warm_up("run", contact=...)``): after it, no run of any kind with that contact model (modes, vehicle,
    integrator, road, the shipped several-vehicle events) compiles anything. With bilateral tyres that is the
    one-profile march alone: neither the batch march nor the lift-off iteration is compiled or loaded."""
    process = subprocess.run([sys.executable, "-c", RUN_PATHS, contact], capture_output=True, text=True, cwd=ROOT,
                             check=True)
    result = json.loads(process.stdout.strip().splitlines()[-1])
    assert result["compiled"] == [] and result["after_use"] == result["after_warm_up"]
    marches = {"engine.kernel.advance", "engine.kernel.advance_one"} & set(result["after_warm_up"])
    assert marches == ({"engine.kernel.advance_one"} if contact == "bilateral" else {"engine.kernel.advance"})
    assert "engine.reducers._envelope_block" not in result["after_warm_up"]     # the sweeps' pass: not loaded


COLD_WARM_UP = """
import json, sys
import numpy as np
from numba.core.event import install_recorder
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.warmup import warm_up

with install_recorder("numba:compile") as recorder:
    warm_up(sys.argv[1])
compiled = sorted({e.data["dispatcher"].py_func.__qualname__ for _, e in recorder.buffer if e.is_start})
run = run_scenario(Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("5-axle"), speed=80 * KMH,
                            road=RoadSpec(roughness="B", seed=2), approach=10.0), n_profiles=1).result
np.save(sys.argv[2], run.moments)
print(json.dumps(compiled))
"""


@pytest.mark.parametrize("scope", ["run", "all"])
def test_a_cold_warm_up_shares_the_compile_with_helper_processes(scope, tmp_path):
    """With nothing cached (a fresh numba cache folder) and two cores, helper processes compile the step and
    everything but the marches (then, for ``"all"``, the two marches): this process compiles only the march of
    ``"run"`` — or nothing — and loads the rest from their cache; a later process compiles nothing; and a crossing
    is the same, bit for bit, as this process's, compiled however it was."""
    if len(os.sched_getaffinity(0)) < 2:
        pytest.skip("one core: warm_up compiles in its own process")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    compiled = []
    for name in ("first", "later"):
        process = subprocess.run([sys.executable, "-c", COLD_WARM_UP, scope, str(tmp_path / name)],
                                 capture_output=True, text=True, cwd=ROOT, env=env, check=True)
        compiled.append(json.loads(process.stdout.strip().splitlines()[-1]))
    assert compiled == [["advance_one"] if scope == "run" else [], []]
    from engine.presets import load_bridge, load_vehicle
    from engine.scenario import KMH, RoadSpec, Scenario, run_scenario

    here = run_scenario(Scenario(bridge=load_bridge("continuous-2x15"), vehicle=load_vehicle("5-axle"),
                                 speed=80 * KMH, road=RoadSpec(roughness="B", seed=2), approach=10.0),
                        n_profiles=1).result.moments
    for name in ("first", "later"):
        np.testing.assert_array_equal(np.load(tmp_path / f"{name}.npy"), here)


def _children(pid: int) -> list[int]:
    path = Path(f"/proc/{pid}/task/{pid}/children")
    return [int(child) for child in path.read_text().split()] if path.exists() else []


def test_an_interrupted_cold_warm_up_leaves_no_helper_running(tmp_path):
    """Ctrl-C while the helpers compile: the command ends, and so do its helpers."""
    if len(os.sched_getaffinity(0)) < 2 or not Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists():
        pytest.skip("needs two cores and Linux's /proc children lists")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    process = subprocess.Popen([sys.executable, "-c", "from engine.warmup import warm_up; warm_up('run')"],
                               cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    def both_helpers():                                      # the first phase's two helpers running
        assert process.poll() is None, "the cold warm-up ended without starting helpers"
        children = _children(process.pid)
        return children if len(children) == 2 else None

    try:
        helpers = wait_until(both_helpers, what="the cold warm-up's two helpers")
    except AssertionError:
        process.kill()
        raise
    process.send_signal(signal.SIGINT)
    assert process.wait() != 0
    assert [pid for pid in helpers if Path(f"/proc/{pid}").exists()] == []


def test_a_warm_cache_starts_no_helper(monkeypatch):
    import engine.warmup

    engine.warmup.warm_up("run")                                   # compiles or loads: the cache is then warm

    def refuse(*args, **kwargs):
        raise AssertionError("a helper process was started with the kernel cached")

    monkeypatch.setattr(engine.warmup.subprocess, "Popen", refuse)
    engine.warmup.warm_up("run")
    assert not engine.warmup._parallel_compile_helps("run", "bilateral")


def test_warm_up_refuses_an_unknown_scope():
    from engine.warmup import warm_up

    with pytest.raises(ValueError, match="scope"):
        warm_up("everything")


def test_a_compile_failure_is_one_line_and_exit_status_1(capsys, monkeypatch):
    import engine.simulation

    def fail(*args, **kwargs):
        raise TypingError("Failed in nopython mode pipeline (step: nopython frontend)\nNo implementation of ...")

    monkeypatch.setattr(engine.simulation, "simulate", fail)
    assert main(["run", "--approach", "5"]) == 1
    out, err = capsys.readouterr()
    assert out == ""
    assert err == ("vbi: error: kernel: the compiled time-stepping kernel could not be built "
                   "(Failed in nopython mode pipeline (step: nopython frontend))\n")


@pytest.mark.parametrize("command", [["run"], ["explore"]])
def test_warm_up_runs_before_the_job(command, monkeypatch, capsys):
    """``vbi run`` loads the kernel before its clock starts; ``vbi explore`` before it serves its URL."""
    import engine.warmup

    calls = []

    def record(scope="all", contact="bilateral"):
        calls.append("warm_up")
        raise engine.warmup.KernelError("kernel: test stop")

    monkeypatch.setattr(engine.warmup, "warm_up", record)
    assert main(command) == 1
    out, err = capsys.readouterr()
    assert calls == ["warm_up"] and err.endswith("vbi: error: kernel: test stop\n") and out == ""
