"""``vbi sweep`` and ``vbi study``: speed sweeps and Monte-Carlo studies from the command line.

Both check every input before anything runs or is written (one-line error, exit 2), show a
tqdm progress bar on stderr (``--quiet`` turns it off), run work units here, in local
processes (``--workers N``) or on a Dask cluster (``--scheduler ADDRESS``), and save every
finished unit in ``OUT/units/`` so that Ctrl-C loses nothing and ``--resume`` continues.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from engine.errors import InputError
from engine.integrators import WILSON_THETA
from engine.study_store import UnitStore

from .cli_options import (
    announce_long,
    integrator_options,
    max_memory,
    memory_option,
    roughness_option,
    scenario_bridge,
    scenario_options,
    solver_options,
    subcommand,
)
from .cli_values import only_with
from .progress import ProgressBar

DEFAULT_SPEEDS = "paper"
DEFAULT_PROFILES = "100"
UNITS_FOLDER = "units"
DEFAULT_SCHEDULER_TIMEOUT = "10"
MAX_SCHEDULER_TIMEOUT = 600.0     # s: a scheduler that does not answer in 10 minutes is not coming


def _cores() -> int:
    from engine.study_exec import available_cores

    return available_cores()


def add_execution_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", default="auto", metavar="N|auto",
                   help="local worker processes; auto: the cores available (%(cores)s here), small jobs in this "
                        "process (default %(default)s)".replace("%(cores)s", str(_cores())))
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786")
    p.add_argument("--scheduler-timeout", metavar="S",
                   help=f"with --scheduler: seconds to wait for it (default {DEFAULT_SCHEDULER_TIMEOUT})")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--resume", action="store_true", help="skip work units already saved in OUT/units/")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--rrd", metavar="FILE.rrd",
                   help="also save mean ± std of every factor versus speed as a rerun recording")
    p.add_argument("--record-critical", metavar="DIR",
                   help="for every factor, re-run the worst profile at its critical speed and save its "
                        "rerun recording in DIR (created if missing)")


SPEEDS_HELP = ("km/h: START:STOP:STEP (STOP included), one number (one speed), a TOML-style list such as "
               "'[40, 60, 80]', or paper: 10 km/h, the multiples of 1.08 km/h from 10.8 to 119.88, and 120")


def add_parsers(sub) -> None:
    """Add ``sweep`` and ``study`` to the ``vbi`` subcommands."""
    sweep = subcommand(sub, "sweep", "speed sweep of one bridge, vehicle and road class over random profiles",
                       "The same --profiles random ISO 8608 profiles are crossed at every speed; per speed it "
                       "reports the mean and std of every factor, per factor its critical speed.")
    scenario_options(sweep)
    roughness_option(sweep, "B", "ISO 8608 class of the random roads")
    sweep.add_argument("--speeds", default=DEFAULT_SPEEDS, metavar="START:STOP:STEP|KMH|LIST|paper",
                       help=f"{SPEEDS_HELP} (default %(default)s)")
    sweep.add_argument("--profiles", default=DEFAULT_PROFILES, metavar="N",
                       help="random profiles per speed (default %(default)s)")
    sweep.add_argument("--seed", metavar="N", help="random seed of the profiles (default 1; not with smooth)")
    sweep.add_argument("--approach", default="100", metavar="M", help="road before the bridge in m (default %(default)s)")
    integrator_options(sweep)
    solver_options(sweep)
    sweep.add_argument("--out", metavar="DIR", help="folder for the CSV tables and the resume store (created if missing)")
    add_execution_options(sweep)
    memory_option(sweep)

    study = subcommand(sub, "study", "a whole study: bridges x vehicles x classes x speeds x profiles",
                       "The published study (--paper) or your own (--config FILE.toml), with a report, tables, "
                       "figures and a resume store in --out DIR.")
    which = study.add_mutually_exclusive_group()
    which.add_argument("--paper", action="store_true", help="the published study (docs/model.md §6)")
    which.add_argument("--config", metavar="FILE.toml",
                       help="a study TOML file (bridges, vehicles, classes, speeds, profiles, ...)")
    study.add_argument("--out", metavar="DIR", help="folder for the report, tables, figures and resume store (required)")
    study.add_argument("--speeds", metavar="START:STOP:STEP|KMH|LIST|paper", help=f"override the speeds, {SPEEDS_HELP}")
    study.add_argument("--profiles", metavar="N", help="override the number of profiles per speed")
    study.add_argument("--seed", metavar="N", help="override the random seed")
    study.add_argument("--modes", metavar="all|auto|N", help="override the bridge modes integrated (default auto)")
    study.add_argument("--contact", metavar="bilateral|unilateral", help="override the tyre contact (default bilateral)")
    add_execution_options(study)
    memory_option(study)


def check_budget(units, args: argparse.Namespace, workers, what: str) -> tuple[float, str]:
    """Refuse work units past the memory budget (each worker holds one unit at a time), before anything
    runs; returns the estimated seconds and what they are for (:func:`explorer.cli_options.announce_long`)."""
    from engine import limits
    from engine.study_exec import available_cores, check_workers

    budget = max_memory(args)
    parallel = available_cores() if str(workers).strip().lower() == "auto" else check_workers(workers)
    parallel = max(1, min(parallel, len(units)))
    for bridge in {u.bridge for u in units}:
        limits.check_memory(limits.model_estimate(bridge), budget)
    largest = max(units, key=lambda u: u.cost)
    s = largest.scenario
    unit = limits.run_estimate(s.bridge, s.vehicle, s.speed, s.approach, s.dt,
                               largest.n_profiles + len(largest.classes), histories=False)
    limits.check_memory(limits.Estimate(f"{parallel} work unit(s) at once, the largest {unit.what.removeprefix('this ')}",
                                        unit.bytes * parallel, unit.seconds), budget)
    # a unit steps the deck only while an axle is on it (the approach is its exact linear map)
    seconds = sum(u.n_profiles * limits.crossing_steps(u.bridge.length, u.vehicle.length, u.scenario.speed, 0.0,
                                                       u.scenario.dt) for u in units) * limits.SECONDS_PER_PROFILE_STEP / parallel
    return seconds, f"{what} ({sum(u.n_simulations for u in units)} crossings, {parallel} process(es))"


def _number(field: str, text: str, kind=float):
    from engine.validation import parse_integer, parse_number

    return parse_number(field, text) if kind is float else parse_integer(field, text)


def _out_folder(text: str | None, required: bool) -> Path | None:
    if not text:
        if required:
            raise InputError("out: give the output folder with --out DIR")
        return None
    from engine.errors import check_output_path

    return check_output_path("out", text, folder=True)


def _execution(args: argparse.Namespace):
    """(workers, client or None) — connects to the scheduler now, before anything is written."""
    from engine.study_exec import check_workers, connect

    workers = check_workers(args.workers)
    only_with(args, "scheduler-timeout", args.scheduler is not None, "with --scheduler")
    if args.scheduler is None:
        return args.workers if str(args.workers).strip().lower() == "auto" else workers, None
    if str(args.workers).strip().lower() == "auto":
        return 1, connect(args.scheduler, _scheduler_timeout(args))
    if workers > 1:
        raise InputError("workers: choose either --workers or --scheduler")
    return workers, connect(args.scheduler, _scheduler_timeout(args))


def _scheduler_timeout(args: argparse.Namespace) -> float:
    timeout = _number("scheduler-timeout", args.scheduler_timeout or DEFAULT_SCHEDULER_TIMEOUT)
    if not 0 < timeout <= MAX_SCHEDULER_TIMEOUT:
        raise InputError(f"scheduler-timeout: must be in (0, {MAX_SCHEDULER_TIMEOUT:g}] s, got {args.scheduler_timeout!r}")
    return timeout


def _recording_targets(args: argparse.Namespace) -> tuple[Path | None, Path | None]:
    """``(--rrd file, --record-critical folder)``, checked before anything runs (rerun is imported only
    when a recording is asked for: about 0.4 s before a study's workers could start)."""
    rrd = None
    if args.rrd:
        from .recording import check_rrd_path

        rrd = check_rrd_path(args.rrd, "rrd")
    folder = None
    if args.record_critical:
        from engine.errors import check_output_path

        folder = check_output_path("record-critical", args.record_critical, folder=True)
    return rrd, folder


def _write_recordings(sweeps: list, rrd: Path | None, folder: Path | None, data: dict) -> None:
    """Save the sweep recording and the critical-velocity recordings; list them in ``data`` (rerun is
    imported only for them)."""
    if rrd is None and folder is None:
        return
    from engine.study import critical_runs

    from .sweep_recording import record_critical, save_sweep_recording

    if rrd is not None:
        data["rrd"] = str(save_sweep_recording(sweeps, rrd))
    if folder is not None:
        folder.mkdir(exist_ok=True)
        data["critical_recordings"] = [str(path) for sweep in sweeps
                                       for path in record_critical(sweep, critical_runs(sweep), folder)]


def _recordings_text(data: dict) -> str:
    lines = []
    if "rrd" in data:
        lines.append(f"  rerun recording of the factor curves written to {data['rrd']}")
    if "critical_recordings" in data:
        lines.append(f"  {len(data['critical_recordings'])} critical-velocity recordings written:")
        lines += [f"    {path}" for path in data["critical_recordings"]]
    return "\n".join(lines)


def _report_corrupt(store) -> None:
    """One line per unit file that ``--resume`` found corrupt (and so computed again)."""
    for path in [] if store is None else store.corrupt:
        print(f"vbi: unit {path.name}: corrupt, recomputed", file=sys.stderr)
    if store is not None:
        store.corrupt.clear()


def _interrupted(store: UnitStore | None, total_units: int) -> int:
    if store is None:
        print("vbi: interrupted (nothing saved: give --out DIR to keep finished work units)", file=sys.stderr)
    else:
        saved = store.count()
        print(f"vbi: interrupted; {saved} of {total_units} work units saved in {store.folder} "
              f"(run the same command with --resume to continue)", file=sys.stderr)
    return 130


def cmd_sweep(args: argparse.Namespace) -> int:
    from engine.presets import load_vehicle
    from engine.study import sweep, sweep_units
    from engine.validation import speed_range

    from . import study_report

    start = time.perf_counter()
    bridge, vehicle = scenario_bridge(args), load_vehicle(args.vehicle)
    only_with(args, "theta", args.integrator == "wilson", "with --integrator wilson")
    only_with(args, "seed", args.roughness != "smooth", "to a rough road, not with --roughness smooth")
    speeds = speed_range(args.speeds)
    settings = dict(n_profiles=_number("profiles", args.profiles, int), seed=_number("seed", args.seed or "1", int),
                    approach=_number("approach", args.approach), dt=_number("dt", args.dt),
                    integrator=args.integrator, theta=_number("theta", args.theta or str(WILSON_THETA)),
                    modes=args.modes, contact=args.contact)
    units = sweep_units(bridge, vehicle, args.roughness, speeds, **settings)   # validated and sized before it runs
    out = _out_folder(args.out, required=False)
    if args.resume and out is None:
        raise InputError("resume: needs --out DIR (finished work units are saved in DIR/units/)")
    rrd, critical_folder = _recording_targets(args)
    estimate = check_budget(units, args, args.workers if args.scheduler is None else 1, "this sweep")
    workers, client = _execution(args)
    announce_long(*estimate, threshold=30.0)
    store = UnitStore(out / UNITS_FOLDER) if out is not None else None
    try:
        result = sweep(bridge, vehicle, args.roughness, speeds, **settings, workers=workers, scheduler=client,
                       store=store, resume=args.resume, progress=None if args.quiet else ProgressBar())
    except KeyboardInterrupt:
        return _interrupted(store, len(units))
    finally:
        _report_corrupt(store)
        if client is not None:
            client.close()
    data = study_report.sweep_dict(result)
    if out is not None:
        for name, text in study_report.sweep_tables(result).items():
            study_report.write_text(out / name, text)
        data["out"] = str(out)
    data["elapsed_s"] = time.perf_counter() - start
    if out is not None:
        study_report.write_text(out / "sweep.json", json.dumps(data, indent=1) + "\n")
    _write_recordings([result], rrd, critical_folder, data)
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print(study_report.sweep_text(result, data["elapsed_s"]))
        if out is not None:
            print(f"  tables written to {out}/ (sweep.csv, critical.csv, profiles.csv, sweep.json)")
        if rrd is not None or critical_folder is not None:
            print(_recordings_text(data))
    return 0


def study_spec(args: argparse.Namespace):
    """The :class:`~engine.study.StudySpec` of ``--paper`` or ``--config`` with the overrides applied."""
    from engine.study_spec import load_study, paper_study
    from engine.validation import speed_range

    if args.config:
        from engine.errors import check_input_file

        check_input_file("config", args.config)
        spec = load_study(args.config)
    elif args.paper:
        spec = paper_study()
    else:
        raise InputError("study: choose --paper or --config FILE.toml")
    return spec.with_overrides(
        speeds_kmh=speed_range(args.speeds) if args.speeds is not None else None,
        n_profiles=_number("profiles", args.profiles, int) if args.profiles is not None else None,
        seed=_number("seed", args.seed, int) if args.seed is not None else None,
        modes=args.modes, contact=args.contact,
    )


def machine_label() -> str:
    from .cli_values import cpu_name

    return f"{os.cpu_count()} cores ({cpu_name()})"


def cmd_study(args: argparse.Namespace) -> int:
    from engine.study_spec import run_study
    from engine.study_exec import check_workers

    from . import study_figures, study_report

    start = time.perf_counter()
    spec = study_spec(args)
    out = _out_folder(args.out, required=True)
    rrd, critical_folder = _recording_targets(args)
    estimate = check_budget(spec.units(), args, args.workers if args.scheduler is None else 1, "this study")
    workers, client = _execution(args)
    announce_long(*estimate, threshold=30.0)
    store = UnitStore(out / UNITS_FOLDER)
    try:
        progress = study_figures.LoadWhileComputing(None if args.quiet else ProgressBar())
        study = run_study(spec, workers=workers, scheduler=client, store=store, resume=args.resume,
                          progress=progress)
        _report_corrupt(store)
        figures, note = None, study_figures.MISSING_NOTE
        if study_figures.have_matplotlib():
            figures = study_figures.write_figures(study, out / "figures")
        study.elapsed_s = time.perf_counter() - start
        n_workers = check_workers(workers)
        workers_note = f"{client.scheduler.address} (Dask)" if client is not None else \
            f"{n_workers} worker process(es)" if n_workers > 1 else "1 process"
        study_report.write_study(study, out, figures, note, machine=f"{machine_label()}, {workers_note}")
    except KeyboardInterrupt:
        return _interrupted(store, len(spec.units()))
    finally:
        if client is not None:
            client.close()
    recordings: dict = {}
    _write_recordings(list(study.sweeps.values()), rrd, critical_folder, recordings)
    if args.json:
        print(json.dumps(study_report.study_dict(study) | {"out": str(out)} | recordings, indent=2))
    else:
        print(study_report.study_text(study))
        print(f"report written to {out / 'report.md'}" + ("" if figures else " (no figures: matplotlib missing)"))
        if recordings:
            print(_recordings_text(recordings))
    return 0
