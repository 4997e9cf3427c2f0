"""``vbi bench``: wall-clock figures of whole jobs (model, road, integration, factors).

The case: ``continuous-2x15`` crossed by the ``5-axle`` truck at 100 km/h, class B road, 100 m
approach, Δt = 0.002 s, Wilson-θ — one profile keeping full time histories (as ``vbi run`` does),
with the default modes and with all modes, and 100 profiles at once reduced on the fly to
factors. ``--startup`` also times whole ``vbi run`` processes, with an empty compile cache (the
first run after installing: numba compiles the kernel) and with a warm one.
"""

from __future__ import annotations

import os
import platform
import statistics
import sys
import time

from engine.validation import parse_integer

from .cli_values import cpu_name

BENCH_CASE = {"bridge": "continuous-2x15", "vehicle": "5-axle", "speed_kmh": 100.0, "roughness": "B",
              "approach_m": 100.0, "dt_s": 0.002}


def _time(job, repeat: int) -> dict:
    job()  # warm-up: imports, FFT plans, page cache
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        job()
        times.append(time.perf_counter() - start)
    return {"median_s": statistics.median(times), "min_s": min(times), "repeat": repeat}


def run_benchmarks(repeat: int = 7, startup: bool = False) -> dict:
    """Run every benchmark case; returns a JSON-ready dict."""
    import dataclasses

    from engine.presets import load_bridge, load_vehicle
    from engine.scenario import KMH, RoadSpec, Scenario, run_scenario
    from engine.warmup import warm_up

    warm_up()
    scenario = Scenario(bridge=load_bridge(BENCH_CASE["bridge"]), vehicle=load_vehicle(BENCH_CASE["vehicle"]),
                        speed=BENCH_CASE["speed_kmh"] * KMH, road=RoadSpec(roughness="B", seed=1),
                        approach=BENCH_CASE["approach_m"], dt=BENCH_CASE["dt_s"])
    every_mode = dataclasses.replace(scenario, modes="all")
    single = _time(lambda: run_scenario(scenario, 1, histories=True), repeat)
    single_all = _time(lambda: run_scenario(every_mode, 1, histories=True), repeat)
    batch = _time(lambda: run_scenario(scenario, 100, histories=False), max(1, repeat // 2))
    run = run_scenario(scenario, 1)
    results = {
        "machine": {"cores": os.cpu_count(), "cpu": cpu_name(), "python": platform.python_version()},
        "case": BENCH_CASE | {"n_steps": run.result.n_steps, "modes_default": run.result.n_modes,
                              "modes_all": run.model.n_free},
        "crossing_1_profile": single | {"target_s": 0.010},
        "crossing_1_profile_all_modes": single_all | {"target_s": 0.015},
        "crossing_100_profiles": batch | {"target_s": 0.5, "simulations_per_s": 100 / batch["median_s"]},
    }
    if startup:
        results["startup"] = process_startup(max(1, min(repeat, 3)))
    return results


def process_startup(repeat: int = 3) -> dict:
    """Wall time (s) of whole ``vbi run`` processes (default case), as the console script starts them: with an
    empty numba cache folder (everything compiled, as after a fresh install) and with the warm cache."""
    import subprocess
    import tempfile

    command = startup_command()

    def once(env: dict | None) -> float:
        start = time.perf_counter()
        subprocess.run(command, env=env, check=True, capture_output=True)
        return time.perf_counter() - start

    cold = []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory(prefix="vbi-bench-cache-") as folder:
            cold.append(once(os.environ | {"NUMBA_CACHE_DIR": folder}))
    warm = [once(None) for _ in range(repeat)]
    return {"cold_cache_s": statistics.median(cold), "cold_target_s": 20.0,
            "warm_cache_s": statistics.median(warm), "warm_target_s": 1.0, "repeat": repeat,
            "bytecode_cache": bytecode_cache()}


def startup_command() -> list[str]:
    """What the ``vbi`` console script runs for ``vbi run --json``, with this interpreter (``python -m explorer.cli``
    would compile the command line's module from source every time: Python caches no bytecode for a script's
    main module)."""
    return [sys.executable, "-c", "from explorer.launch import console; console()", "run", "--json"]


def bytecode_cache() -> bool:
    """Whether Python writes its compiled bytecode (``__pycache__``): off (``PYTHONDONTWRITEBYTECODE`` set, or
    ``-B``), a process whose package was installed editable compiles every module of the engine from source
    each time it starts (measured here: 4.5 % of a warm ``vbi run``, a few hundredths of a second)."""
    return not (sys.dont_write_bytecode or os.environ.get("PYTHONDONTWRITEBYTECODE"))


def format_text(results: dict) -> str:
    m, c = results["machine"], results["case"]
    one, every, hundred = results["crossing_1_profile"], results["crossing_1_profile_all_modes"], \
        results["crossing_100_profiles"]
    lines = [
        f"machine: {m['cores']} cores, {m['cpu']}, Python {m['python']}",
        f"case: {c['bridge']} + {c['vehicle']} at {c['speed_kmh']:g} km/h, class {c['roughness']}, "
        f"{c['approach_m']:g} m approach, dt {c['dt_s']:g} s, {c['n_steps']} steps",
        f"  1 profile, full histories, {c['modes_default']} modes + static correction (default):"
        f"  median {one['median_s'] * 1e3:6.1f} ms  (min {one['min_s'] * 1e3:.1f} ms, target <= {one['target_s'] * 1e3:.0f} ms)",
        f"  1 profile, full histories, all {c['modes_all']} modes:"
        f"  median {every['median_s'] * 1e3:6.1f} ms  (min {every['min_s'] * 1e3:.1f} ms, target <= {every['target_s'] * 1e3:.0f} ms)",
        f"  100 profiles, factors only:  median {hundred['median_s'] * 1e3:7.1f} ms  (min {hundred['min_s'] * 1e3:.1f} ms, "
        f"target <= {hundred['target_s'] * 1e3:.0f} ms, {hundred['simulations_per_s']:.0f} crossings/s)",
    ]
    if "startup" in results:
        st = results["startup"]
        lines.append(f"  whole `vbi run` process: cold compile cache {st['cold_cache_s']:.1f} s (target <= "
                     f"{st['cold_target_s']:.0f} s), warm {st['warm_cache_s']:.2f} s (target <= {st['warm_target_s']:.0f} s)")
        if not st.get("bytecode_cache", True):
            lines.append("  (Python's bytecode cache is off, PYTHONDONTWRITEBYTECODE: each process compiles the "
                         "engine's sources, a few hundredths of a second)")
    return "\n".join(lines)


def run_study_benchmark(workers: str = "auto", profiles: str | None = None, speeds: str | None = None) -> dict:
    """Wall time of the whole paper study (``vbi study --paper``: units, report, CSV, JSON, figures).

    Runs in a temporary folder that is deleted afterwards; ``profiles``/``speeds`` reduce the
    study (for quick checks). Returns a JSON-ready dict.
    """
    import shutil
    import tempfile
    from pathlib import Path

    from engine.study_spec import paper_study, run_study
    from engine.validation import speed_range
    from engine.study_exec import check_workers

    from . import study_figures, study_report

    n_workers = check_workers(workers)
    spec = paper_study()
    spec = spec.with_overrides(n_profiles=parse_integer("profiles", profiles) if profiles is not None else None,
                               speeds_kmh=speed_range(speeds) if speeds is not None else None)
    folder = tempfile.mkdtemp(prefix="vbi-bench-study-")
    try:
        start = time.perf_counter()
        # as `vbi study` does: matplotlib is imported in a thread of this process while the workers run
        study = run_study(spec, workers=workers, store=Path(folder) / "units",
                          progress=study_figures.LoadWhileComputing())
        compute_s = time.perf_counter() - start
        figures = study_figures.write_figures(study, Path(folder) / "figures") if study_figures.have_matplotlib() else None
        study.elapsed_s = time.perf_counter() - start
        study_report.write_study(study, Path(folder), figures, study_figures.MISSING_NOTE)
        total_s = time.perf_counter() - start
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {
        "machine": {"cores": os.cpu_count(), "cpu": cpu_name(), "python": platform.python_version()},
        "study": {"bridges": [b.name for b in spec.bridges], "vehicles": [v.name for v in spec.vehicles],
                  "classes": list(spec.classes), "n_speeds": len(spec.speeds_kmh), "n_profiles": spec.n_profiles,
                  "n_simulations": spec.n_simulations, "workers": n_workers, "figures": figures is not None},
        "compute_s": compute_s,
        "total_s": total_s,
        "target_s": 10.0 if spec.n_simulations == paper_study().n_simulations else None,
        "simulations_per_s": spec.n_simulations / compute_s,
    }


def format_study_text(results: dict) -> str:
    m, s = results["machine"], results["study"]
    return "\n".join([
        f"machine: {m['cores']} cores, {m['cpu']}, Python {m['python']}",
        f"study: {len(s['bridges'])} bridges x {len(s['vehicles'])} vehicles x {len(s['classes'])} classes x "
        f"{s['n_speeds']} speeds x {s['n_profiles']} profiles = {s['n_simulations']} simulations, "
        f"{s['workers']} worker(s)",
        f"  simulations:                  {results['compute_s']:8.1f} s  ({results['simulations_per_s']:.0f} simulations/s)",
        f"  whole study (report, figures): {results['total_s']:7.1f} s  ("
        + (f"target <= {results['target_s']:.0f} s)" if results["target_s"] is not None
           else "a reduced study: the 10 s target is for the whole paper study)"),
    ])
