"""The kernel is compiled (or loaded) once, ahead of use, and a compile failure is one line."""

from __future__ import annotations

import dataclasses

import pytest
from numba.core.errors import TypingError
from numba.core.event import install_recorder
from numba.core.registry import CPUDispatcher as Dispatcher

from engine import approach, kernel, march

from engine.batch import speed_factors
from engine.presets import load_bridge, load_vehicle
from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
from engine.warmup import warm_up
from explorer import session
from explorer.cli import main


def test_warm_up_leaves_nothing_to_compile_for_the_user_paths():
    """After warm_up, no run, sweep unit or explorer run meets a new specialisation (which would mean
    a compile of many seconds in front of a user, e.g. a one-profile road being a read-only view)."""
    warm_up()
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
            speed_factors(two_span, truck, "A", 60 * KMH, 1, contact=contact)
            speed_factors(two_span, truck, "A", 60 * KMH, 4, contact=contact)
        session.simulate(session.Settings(spans=(15.0, 20.0), contact="unilateral"))
    compiled = [event.data["dispatcher"].py_func.__qualname__ for _, event in recorder.buffer if event.is_start]
    assert compiled == []
    # also when a stale on-disk cache would have served a second specialisation without compiling:
    called_from_python = {name: getattr(module, name) for module in (kernel, march, approach)
                          for name in dir(module) if isinstance(getattr(module, name), Dispatcher)}
    versions = {name: len(f.signatures) for name, f in called_from_python.items() if f.signatures}
    assert {"advance", "_start", "_residual_step", "_extremes", "_accumulate_weights"} <= set(versions)
    assert set(versions.values()) == {1}, versions


def test_a_compile_failure_is_one_line_and_exit_status_1(capsys, monkeypatch):
    import engine.simulate

    def fail(*args, **kwargs):
        raise TypingError("Failed in nopython mode pipeline (step: nopython frontend)\nNo implementation of ...")

    monkeypatch.setattr(engine.simulate, "simulate", fail)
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

    def record():
        calls.append("warm_up")
        raise engine.warmup.KernelError("kernel: test stop")

    monkeypatch.setattr(engine.warmup, "warm_up", record)
    assert main(command) == 1
    out, err = capsys.readouterr()
    assert calls == ["warm_up"] and err.endswith("vbi: error: kernel: test stop\n") and out == ""
