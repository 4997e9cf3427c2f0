"""``vbi study`` starts its worker processes before the command line's imports (explorer.launch,
engine.study_exec.start_workers): the study then runs on those workers, with the same numbers,
and workers that no job takes are ended."""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from engine import study_exec
from engine.presets import load_bridge, load_vehicle
from engine.study_spec import StudySpec, run_study
from explorer.launch import early_workers

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def no_workers_left():
    """Whatever a test leaves started is ended (the next test starts from none)."""
    yield
    study_exec.stop_workers()


@pytest.mark.parametrize("argv, expected", [
    (["study", "--paper", "--out", "o"], "auto"),
    (["study", "--paper", "--workers", "2", "--out", "o"], "2"),
    (["study", "--workers=3"], "3"),
    (["study", "--workers", "AUTO"], "auto"),
    (["study", "--workers", "1"], None),
    (["study", "--workers", "two"], None),
    (["study", "--workers"], None),
    (["study", "--scheduler", "tcp://127.0.0.1:8786"], None),
    (["study", "--help"], None),
    (["sweep", "--workers", "2"], None),
    (["run"], None),
    ([], None),
])
def test_early_workers_read_from_the_command_line(argv, expected):
    assert early_workers(argv) == expected


def _small_study() -> StudySpec:
    return StudySpec(bridges=(load_bridge("simply-supported-15"),), vehicles=(load_vehicle("2-axle"),),
                     classes=("A",), speeds_kmh=(40.0, 60.0, 80.0), n_profiles=3, approach=2.0)


def test_a_study_runs_on_the_workers_started_ahead_with_the_same_numbers(monkeypatch):
    alone = run_study(_small_study(), workers=1)
    assert study_exec.start_workers(2) == 2 and study_exec.start_workers(2) == 0     # the second: some wait
    started = study_exec._started[0]

    def no_new_pool(workers):
        raise AssertionError("a second pool was started")

    monkeypatch.setattr(study_exec, "_new_pool", no_new_pool)
    ahead = run_study(_small_study(), workers=2)
    assert study_exec._started == [] and len(started) == 2 and all(pool._shutdown_thread for pool in started)
    for key, sweep in alone.sweeps.items():
        for name, values in sweep.values.items():
            np.testing.assert_array_equal(ahead.sweeps[key].values[name], values, err_msg=name)


def _server_pid():
    """The fork server's pid (None when none runs): the standard library keeps it in a private attribute."""
    from multiprocessing import forkserver

    return forkserver._forkserver._forkserver_pid


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def _loaded_functions(warm: bool = False) -> list[str]:
    """In a worker: the compiled kernel's functions with a specialisation loaded in this process (after
    ``warm_up("all")`` if ``warm``)."""
    from engine import kernel, reducers
    from engine.warmup import warm_up

    if warm:
        warm_up("all")
    return sorted(f"{module.__name__}.{name}" for module in (kernel, reducers) for name, f in vars(module).items()
                  if getattr(f, "overloads", None))


forks = pytest.mark.skipif(study_exec._context().get_start_method() != "forkserver", reason="no fork server here")


@forks
def test_workers_no_job_takes_are_ended_with_their_fork_server():
    assert study_exec.start_workers(2) == 2
    server = _server_pid()
    assert server is not None and _running(server)               # started at once, loading the engine
    study_exec.stop_workers()
    assert study_exec._started == [] and _server_pid() is None and not _running(server)
    assert study_exec.start_workers(2) == 2                       # a job with another count: new workers
    pools = study_exec._pool(3)
    try:
        assert study_exec._started == [] and len(pools) == 3
        assert pools[2].submit(os.getpid).result(timeout=120) != os.getpid()
    finally:
        for pool in pools:
            pool.shutdown()


@forks
def test_forked_workers_start_with_the_kernel_loaded():
    """The fork server has loaded the kernel (engine.worker_preload): a forked worker has, before any work,
    every function that a fresh process has after the warm-up, which a spawned worker has not."""
    spawned = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
    pools = study_exec._new_pool(1)
    try:
        assert spawned.submit(_loaded_functions).result(timeout=120) == []
        reference = spawned.submit(_loaded_functions, True).result(timeout=300)
        assert pools[0].submit(_loaded_functions).result(timeout=300) == reference != []
    finally:
        spawned.shutdown()
        study_exec._terminate(pools)
        study_exec._stop_server()


def test_spawned_workers_no_job_takes_are_ended(monkeypatch):
    monkeypatch.setattr(study_exec, "_context", lambda: multiprocessing.get_context("spawn"))
    assert study_exec.start_workers(2) == 2
    processes = [p for pool in study_exec._started[0] for p in pool._processes.values()]
    assert len(processes) == 2
    study_exec.stop_workers()
    assert study_exec._started == [] and not any(p.is_alive() for p in processes)
    assert study_exec.start_workers(2) == 2                       # a job with another count: new workers
    processes = [p for pool in study_exec._started[0] for p in pool._processes.values()]
    pools = study_exec._pool(3)
    try:
        assert study_exec._started == [] and not any(p.is_alive() for p in processes) and len(pools) == 3
    finally:
        for pool in pools:
            pool.shutdown()


def test_bad_input_with_early_workers_is_one_line_exit_2_and_nothing_written(tmp_path):
    out = tmp_path / "out"
    done = subprocess.run([sys.executable, "-m", "explorer.launch", "study", "--paper", "--profiles", "0",
                           "--workers", "2", "--out", str(out)], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [done.stderr.strip()] and done.stderr.startswith("vbi: error: ")
    assert not out.exists()
