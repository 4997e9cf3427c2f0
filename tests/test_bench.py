"""``vbi bench``: the documented fields, consistent figures, and bad options refused (no timing asserted)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from engine.modal import mode_count
from engine.presets import load_bridge
from engine.reuse import shared_model
from explorer.cli import main


def test_bench_reports_each_case_with_its_target(capsys):
    assert main(["bench", "--json", "--repeat", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["machine"]["cores"] >= 1
    case = data["case"]
    model = shared_model(load_bridge(case["bridge"]))
    assert case["modes_default"] == mode_count(model, "auto", case["dt_s"]) == 12
    assert case["modes_all"] == model.n_free == len(model.omega) == 119
    for name, target in (("crossing_1_profile", 0.010), ("crossing_1_profile_all_modes", 0.015),
                         ("crossing_100_profiles", 0.5)):
        figure = data[name]
        assert 0 < figure["min_s"] <= figure["median_s"] and figure["target_s"] == target, name
    hundred = data["crossing_100_profiles"]
    assert hundred["simulations_per_s"] == pytest.approx(100 / hundred["median_s"])


def test_bench_study_covers_the_whole_job(capsys):
    assert main(["bench", "--study", "--profiles", "1", "--speeds", "120", "--workers", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    study = data["study"]
    assert study["n_simulations"] == 2 * 2 * 2 * 1 * 1 and study["workers"] == 1
    assert 0 < data["compute_s"] <= data["total_s"]
    assert data["target_s"] is None            # the 10 s target is the whole paper study's
    assert data["simulations_per_s"] == pytest.approx(study["n_simulations"] / data["compute_s"])
    assert main(["bench", "--study", "--profiles", "1", "--speeds", "120", "--workers", "1"]) == 0
    assert "a reduced study: the 10 s target is for the whole paper study" in capsys.readouterr().out


def test_startup_runs_what_the_console_script_runs_and_says_when_bytecode_is_not_cached(monkeypatch):
    """The startup figures time ``vbi run --json`` as the console script starts it (its JSON on stdout, exit 0),
    and the text says when Python's bytecode cache is off (every process then compiles the engine's sources)."""
    from explorer import bench

    done = subprocess.run(bench.startup_command(), capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert "factors" in json.loads(done.stdout)
    monkeypatch.setenv("PYTHONDONTWRITEBYTECODE", "1")
    assert not bench.bytecode_cache()
    monkeypatch.delenv("PYTHONDONTWRITEBYTECODE")
    monkeypatch.setattr(sys, "dont_write_bytecode", False)
    assert bench.bytecode_cache()
    results = {"machine": {"cores": 2, "cpu": "x", "python": "3"},
               "case": {"bridge": "b", "vehicle": "v", "speed_kmh": 1.0, "roughness": "B", "approach_m": 1.0,
                        "dt_s": 0.002, "n_steps": 1, "modes_default": 1, "modes_all": 2},
               "crossing_1_profile": {"median_s": 1.0, "min_s": 1.0, "target_s": 1.0},
               "crossing_1_profile_all_modes": {"median_s": 1.0, "min_s": 1.0, "target_s": 1.0},
               "crossing_100_profiles": {"median_s": 1.0, "min_s": 1.0, "target_s": 1.0, "simulations_per_s": 1.0},
               "startup": {"cold_cache_s": 1.0, "cold_target_s": 20.0, "warm_cache_s": 1.0, "warm_target_s": 1.0,
                           "repeat": 1, "bytecode_cache": True}}
    assert "bytecode cache is off" not in bench.format_text(results)
    results["startup"]["bytecode_cache"] = False
    assert "bytecode cache is off" in bench.format_text(results)


@pytest.mark.parametrize("argv, message", [
    (["bench", "--repeat", "0"], "vbi: error: repeat: must be >= 1, got '0'"),
    (["bench", "--repeat", "x"], "vbi: error: repeat: must be an integer, got 'x'"),
    (["bench", "--study", "--workers", "0"], "vbi: error: workers: must be an integer >= 1 or auto, got 0"),
    (["bench", "--study", "--speeds", "abc"], "vbi: error: speeds: expected START:STOP:STEP in km/h"),
    (["bench", "--profiles", "2"], "vbi: error: profiles: --profiles applies only with --study"),
    (["bench", "--workers", "2"], "vbi: error: workers: --workers applies only with --study"),
    (["bench", "--speeds", "paper"], "vbi: error: speeds: --speeds applies only with --study"),
    (["bench", "--study", "--repeat", "3"], "vbi: error: repeat: --repeat applies only without --study"),
    (["bench", "--study", "--startup"], "vbi: error: startup: --startup applies only without --study"),
    (["bench", "--study", "--explorer"], "vbi: error: explorer: --explorer applies only without --study"),
    (["bench", "--clients", "30"], "vbi: error: clients: --clients applies only with --explorer"),
    (["bench", "--explorer", "--clients", "0"], "vbi: error: clients: must be in 1..100, got '0'"),
])
def test_bad_bench_options(argv, message, capsys):
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(message) and err.count("\n") == 1


def test_explorer_benchmark_measures_every_client_and_states_its_targets():
    from explorer import bench_explorer

    assert bench_explorer.targets(5) == (0.100, 30.0) and bench_explorer.targets(30) == (0.500, 10.0)
    results = bench_explorer.run_explorer_benchmarks(repeat=1, clients=2, seconds=0.5)
    assert results["case"]["clients"] == 2 and len(results["frame_rate"]["per_client_fps"]) == 2
    assert results["control_to_run_ready"]["target_max_s"] == 0.100
    assert 0 < results["control_to_run_ready"]["median_s"] <= results["control_to_run_ready"]["max_s"]
    assert min(results["frame_rate"]["per_client_fps"]) > 0
    text = bench_explorer.format_text(results)
    assert "2 clients streaming" in text and "target >= 30 fps" in text
