"""The ``vbi`` command line: ``vbi info``, ``vbi run``, ``vbi sweep``, ``vbi study``, ``vbi bench``,
``vbi explore``.

Bad input prints one line ``vbi: error: <field>: <problem>`` and exits with
status 2 before anything is written.
"""

from __future__ import annotations

import os

# The engine works with many small matrices: a multi-threaded BLAS only adds overhead
# (about 2x slower here). Must be set before numpy is imported; the user's setting wins.
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import argparse
import json
import sys
import warnings
from pathlib import Path

from engine.errors import InputError
from engine.host import avoid_huge_pages
from engine.integrators import WILSON_THETA

from .cli_options import (
    DEFAULT_ROUGHNESS,
    DEFAULT_SEED,
    DEFAULT_SPEED_KMH,
    Parser,
    announce_long,
    integrator_options,
    max_memory,
    memory_option,
    roughness_option,
    scenario_bridge,
    scenario_options,
    solver_options,
    subcommand,
    version,
)
from engine.validation import parse_integer, parse_number
from engine.validation import speed_kmh as speed_kmh_rule

from .cli_values import only_with


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="vbi", description="Vehicle–bridge interaction: coupled dynamics and amplification "
                                             "factors of sagging and hogging moments (docs/model.md).")
    parser.add_argument("--version", action="version", version=f"vbi {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    info = subcommand(sub, "info", "natural frequencies and static maxima of a bridge and a vehicle",
                      "The static maxima are the largest static moments at the reference sections (mid-spans C1, "
                      "C2, ...; internal supports B1, ...) over every position of the vehicle.")
    scenario_options(info)
    info.add_argument("--scenario", metavar="PRESET|FILE.toml",
                      help="the bridge and vehicles of a scenario of several vehicles (as vbi run --scenario); the "
                           "static maxima are those of the event's own trajectory")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    memory_option(info)

    run = subcommand(sub, "run", "simulate one crossing and report amplification factors",
                     "The vehicle starts --approach m before the bridge on a random ISO 8608 road (or a bump, "
                     "ramp or profile file) and drives at a constant speed until its last axle has left the "
                     "bridge.")
    scenario_options(run)
    run.add_argument("--speed", default=DEFAULT_SPEED_KMH, metavar="KMH", help="vehicle speed in km/h (default %(default)s)")
    run.add_argument("--acceleration", metavar="M/S2",
                     help="constant acceleration in m/s² from --speed at the start of the approach, negative to "
                          "brake (default 0); the bodies' cg_height gives their pitch moments")
    roughness_option(run, None, "ISO 8608 class of the random road")
    run.add_argument("--seed", metavar="N", help=f"random seed of the road profile (default {DEFAULT_SEED})")
    run.add_argument("--profile", metavar="FILE.csv",
                     help="road profile CSV (x m, height m; x = 0 at the bridge's left end)")
    run.add_argument("--bump", nargs=2, metavar=("HEIGHT", "LENGTH"),
                     help="deterministic (1-cos) bump of HEIGHT m over LENGTH m instead of a random road")
    run.add_argument("--ramp", nargs=2, metavar=("HEIGHT", "LENGTH"),
                     help="deterministic ramp rising HEIGHT m over LENGTH m instead of a random road")
    run.add_argument("--shape-at", metavar="X_M", help="x (m) where --bump/--ramp starts (default 0)")
    run.add_argument("--approach", default="100", metavar="M", help="road length before the bridge in m (default %(default)s)")
    integrator_options(run)
    solver_options(run)
    run.add_argument("--json", action="store_true", help="print one JSON object")
    run.add_argument("--out", metavar="FILE.csv|FILE.npz", help="write the time histories to a CSV or NPZ file")
    run.add_argument("--rrd", metavar="FILE.rrd", help="write a rerun recording (histories, 3D beam, factors)")
    run.add_argument("--allow-coarse", action="store_true",
                     help="accept a time step in which the vehicle moves more than one element, or that "
                          "does not resolve the vehicle's frequencies")
    run.add_argument("--scenario", metavar="PRESET|FILE.toml",
                     help="several vehicles in one event, from a scenario preset (" + ", ".join(_scenario_names())
                          + ") or TOML file with [[vehicles]] tables; the file sets the bridge, the vehicles, the "
                            "road and the solver (docs/model.md §4.4)")
    memory_option(run)

    from . import studies

    studies.add_parsers(sub)

    bench = subcommand(sub, "bench", "measure the engine's speed",
                       "Times whole jobs (model, road, integration, factors) on this machine: single crossings, "
                       "or with --study the whole paper study.")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--repeat", metavar="N", help="repetitions per case, median reported (default 7; not with --study)")
    bench.add_argument("--study", action="store_true", help="time the whole paper study instead (vbi study --paper)")
    bench.add_argument("--workers", metavar="N|auto", help="with --study: local worker processes (default auto: the cores)")
    bench.add_argument("--profiles", metavar="N", help="with --study: profiles per speed (default: the paper's 100)")
    bench.add_argument("--speeds", metavar="START:STOP:STEP|KMH|paper",
                       help="with --study: km/h, a range (stop included), one speed or the paper's grid of 104 "
                            "speeds (default paper)")
    bench.add_argument("--explorer", action="store_true",
                       help="also time the explorer: control change to new run, frame rate with 5 clients")
    bench.add_argument("--clients", metavar="N",
                       help="with --explorer: streaming clients (default 5; 30 for a lecture hall)")
    bench.add_argument("--startup", action="store_true",
                       help="also time whole `vbi run` processes with a cold and a warm compile cache")

    verify = subcommand(sub, "verify", "check the engine against closed forms and independent solutions",
                        "Runs the verification cases (closed-form frequencies and influence lines, Frýba's "
                        "moving-force series, an independent sprung-mass solution, the dense solver, crawl → DAF 1, "
                        "a ballistic lift-off) and prints one table; exit status 1 if any case fails.")
    verify.add_argument("--json", action="store_true", help="print one JSON object {\"cases\": [...]}")

    explore = subcommand(sub, "explore", "interactive 3D explorer in the browser (viser)",
                         "Serves the explorer and prints its URL; every browser tab gets its own session.")
    explore.add_argument("--host", default="127.0.0.1", metavar="ADDRESS", help="address to bind (default %(default)s)")
    explore.add_argument("--port", default="8080", metavar="PORT",
                         help="port (default %(default)s; the next free one if taken)")
    explore.add_argument("--output-dir", default="./recordings", metavar="DIR",
                         help="folder for saved recordings (default %(default)s)")
    solver_options(explore)
    explore.add_argument("--scenario", metavar="PRESET|FILE.toml",
                         help="show an event of several vehicles, from a scenario preset or TOML file (as vbi run "
                              "--scenario; the file sets the vehicles, bridge, road, modes and contact)")
    return parser


def _scenario_names() -> list[str]:
    from engine.event_file import scenario_names

    return scenario_names()


SCENARIO_SETS = ("bridge", "support_stiffness", "rotational_stiffness", "damage", "vehicle", "speed", "acceleration",
                 "roughness", "seed", "profile", "bump", "ramp", "shape_at", "approach", "dt", "integrator", "theta",
                 "modes", "contact")


def _event(args: argparse.Namespace):
    """The :class:`engine.traffic.Event` of ``--scenario``; an option the scenario file sets is an error."""
    from engine import limits
    from engine.event_file import load_event
    from engine.traffic import run_estimate

    defaults = vars(build_parser().parse_args(["run"]))
    for name in SCENARIO_SETS:
        if getattr(args, name) != defaults[name]:
            option = name.replace("_", "-")
            raise InputError(f"{option}: --{option} does not apply with --scenario (the scenario file sets it)")
    event = load_event(args.scenario)
    if args.allow_coarse:
        import dataclasses

        event = dataclasses.replace(event, allow_coarse=True)
    budget = max_memory(args)
    model, estimate = limits.model_estimate(event.bridge), run_estimate(event)
    limits.check_memory(model, budget)
    limits.check_memory(estimate, budget)
    announce_long(model.seconds + estimate.seconds, "this run")
    from engine.modal import mode_count
    from engine.reuse import shared_model

    mode_count(shared_model(event.bridge), event.modes, event.dt)
    return event


def _scenario(args: argparse.Namespace):
    from engine.presets import load_vehicle
    from engine.scenario import KMH, RoadSpec, Scenario

    bridge = scenario_bridge(args)
    vehicle = load_vehicle(args.vehicle)
    speed_kmh = speed_kmh_rule("speed", parse_number("speed", args.speed))
    chosen = [name for name in ("profile", "bump", "ramp") if getattr(args, name)]
    if len(chosen) > 1:
        raise InputError(f"{chosen[1]}: choose only one of --profile, --bump, --ramp")
    only_with(args, "shape-at", bool(args.bump or args.ramp), "with --bump or --ramp")
    for name in ("roughness", "seed"):
        only_with(args, name, not chosen, f"to a random road, not with --{chosen[0]}" if chosen else "")
    only_with(args, "theta", args.integrator == "wilson", "with --integrator wilson")
    if not chosen:
        only_with(args, "seed", args.roughness != "smooth", "to a rough road, not with --roughness smooth")
    if args.profile:
        from engine.errors import check_input_file

        check_input_file("profile", args.profile)
        road = RoadSpec(kind="file", path=args.profile)
    elif args.bump or args.ramp:
        kind = "bump" if args.bump else "ramp"
        height_text, length_text = args.bump or args.ramp
        length = parse_number(f"{kind} length", length_text)
        if length <= 0:
            raise InputError(f"{kind} length: must be > 0 m, got {length_text!r}")
        road = RoadSpec(kind=kind, height=parse_number(f"{kind} height", height_text), length=length,
                        position=parse_number("shape-at", args.shape_at or "0"))
    else:
        road = RoadSpec(roughness=args.roughness or DEFAULT_ROUGHNESS, seed=parse_integer("seed", args.seed or DEFAULT_SEED))
    approach = parse_number("approach", args.approach)
    if approach < 0:
        raise InputError(f"approach: must be >= 0 m, got {args.approach!r}")
    dt = parse_number("dt", args.dt)
    if dt <= 0:
        raise InputError(f"dt: must be > 0 s, got {args.dt!r}")
    scenario = Scenario(bridge=bridge, vehicle=vehicle, speed=speed_kmh * KMH, road=road, approach=approach,
                        integrator=args.integrator, dt=dt, theta=parse_number("theta", args.theta or str(WILSON_THETA)),
                        modes=args.modes, contact=args.contact, allow_coarse=args.allow_coarse,
                        acceleration=parse_number("acceleration", args.acceleration or "0"))
    from engine import limits
    from engine.modal import mode_count
    from engine.reuse import shared_model
    from engine.road import check_shape_on_path
    from engine.simulation import path_extent

    if road.kind in ("bump", "ramp"):
        check_shape_on_path(road.kind, road.length, road.position,
                            *path_extent(bridge.length, vehicle, scenario.speed, approach, dt),
                            length_field=f"{road.kind} length", position_field="shape-at")
    budget = max_memory(args)
    model, crossing = limits.model_estimate(bridge), limits.run_estimate(bridge, vehicle, scenario.speed, approach, dt,
                                                                          1, histories=True)
    limits.check_memory(model, budget)
    limits.check_memory(crossing, budget)
    announce_long(model.seconds + crossing.seconds, "this run")
    mode_count(shared_model(bridge), scenario.modes, dt)     # more modes than the bridge has: refused before running
    return scenario


def _check_out(path_text: str | None) -> Path | None:
    if not path_text:
        return None
    from engine.errors import check_output_path

    return check_output_path("out", path_text, (".csv", ".npz"))


def _check_rrd(path_text: str | None) -> Path | None:
    if not path_text:
        return None
    from .recording import check_rrd_path

    return check_rrd_path(path_text, "rrd")


def cmd_info(args: argparse.Namespace) -> int:
    from engine import limits
    from engine.bridge import build_bridge_model
    from engine.factors import static_envelope
    from engine.presets import load_vehicle

    from . import report

    if args.scenario is not None:
        return _info_event(args)
    bridge, vehicle = scenario_bridge(args), load_vehicle(args.vehicle)
    estimate = limits.model_estimate(bridge, runs=False)
    limits.check_memory(estimate, max_memory(args))
    announce_long(estimate.seconds, f"building {estimate.what}")
    model = build_bridge_model(bridge)
    static = static_envelope(model, vehicle)
    data = report.info_dict(model, vehicle, static)
    print(json.dumps(data, indent=2) if args.json else report.info_text(data))
    return 0


def _info_event(args: argparse.Namespace) -> int:
    """``vbi info --scenario``: the bridge, every vehicle and the static maxima of the event's static reference."""
    from engine import limits
    from engine.bridge import build_bridge_model
    from engine.event_file import load_event
    from engine.factors import static_envelope
    from engine.traffic import event_static_envelope

    from . import report

    defaults = vars(build_parser().parse_args(["info"]))
    for name in ("bridge", "support_stiffness", "rotational_stiffness", "damage", "vehicle"):
        if getattr(args, name) != defaults[name]:
            option = name.replace("_", "-")
            raise InputError(f"{option}: --{option} does not apply with --scenario (the scenario file sets it)")
    event = load_event(args.scenario)
    estimate = limits.model_estimate(event.bridge, runs=False)
    limits.check_memory(estimate, max_memory(args))
    announce_long(estimate.seconds, f"building {estimate.what}")
    model = build_bridge_model(event.bridge)
    static = static_envelope(model, event.vehicles[0].vehicle) if event.single else event_static_envelope(model, event)
    data = report.event_info_dict(model, event, static)
    print(json.dumps(data, indent=2) if args.json else report.info_text(data))
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from engine.scenario import run_scenario
    from engine.warmup import warm_up

    from . import report

    event = _event(args) if args.scenario is not None else None
    scenario = _scenario(args) if event is None else None
    out = _check_out(args.out)
    rrd = _check_rrd(args.rrd)
    # load the compiled kernel (compile it, the first time) before the job's clock starts
    warm_up("run", contact=(event if event is not None else scenario).contact)
    if event is not None:
        from engine.traffic import run_event

        run = run_event(event)
        data = report.event_dict(run)
    else:
        run = run_scenario(scenario)
        data = report.run_dict(run)
    if out is not None:
        report.write_histories(run, out)
        data["out"] = str(out)
    if rrd is not None:
        from .recording import save_event_recording, save_run_recording

        (save_run_recording if event is None else save_event_recording)(run, rrd)
        data["rrd"] = str(rrd)
    text = report.run_text if event is None else report.event_text
    print(json.dumps(data, indent=2) if args.json else text(data))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    for name in ("workers", "profiles", "speeds"):
        only_with(args, name, args.study, "with --study")
    for name in ("repeat", "explorer", "startup", "clients"):
        only_with(args, name, not args.study, "without --study (it times the single crossings)")
    only_with(args, "clients", args.explorer, "with --explorer")
    clients = parse_integer("clients", args.clients or "5")
    if not 1 <= clients <= 100:
        raise InputError(f"clients: must be in 1..100, got {args.clients!r}")
    if args.study:
        results = bench.run_study_benchmark(args.workers or "auto", args.profiles, args.speeds)
        print(json.dumps(results, indent=2) if args.json else bench.format_study_text(results))
        return 0
    repeat = parse_integer("repeat", args.repeat or "7")
    if repeat < 1:
        raise InputError(f"repeat: must be >= 1, got {args.repeat!r}")
    results = bench.run_benchmarks(repeat, startup=args.startup)
    text = bench.format_text(results)
    if args.explorer:
        from . import bench_explorer

        results["explorer"] = bench_explorer.run_explorer_benchmarks(repeat, clients=clients)
        text += "\n" + bench_explorer.format_text(results["explorer"])
    print(json.dumps(results, indent=2) if args.json else text)
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from engine.verification import all_passed, format_table, run_checks
    from engine.warmup import warm_up

    warm_up()
    checks = run_checks()
    print(json.dumps({"cases": [c.as_dict() for c in checks]}, indent=2) if args.json else format_table(checks))
    return 0 if all_passed(checks) else 1


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import studies

    return studies.cmd_sweep(args)


def cmd_study(args: argparse.Namespace) -> int:
    from . import studies

    return studies.cmd_study(args)


def cmd_explore(args: argparse.Namespace) -> int:
    from .app import serve

    port = parse_integer("port", args.port)
    if not 1 <= port <= 65535:
        raise InputError(f"port: must be in 1..65535, got {args.port!r}")
    from engine.march import check_contact
    from engine.modal import check_modes

    event = _explore_event(args) if args.scenario is not None else None
    return serve(args.host, port, Path(args.output_dir), modes=check_modes(args.modes), contact=check_contact(args.contact),
                 event=event)


def _explore_event(args: argparse.Namespace):
    """The :class:`engine.traffic.Event` of ``vbi explore --scenario``, checked before the server starts
    (the file, its memory and time, its modes); ``--modes``/``--contact`` are the file's."""
    from engine import limits
    from engine.event_file import load_event
    from engine.modal import mode_count
    from engine.reuse import shared_model
    from engine.traffic import run_estimate

    defaults = vars(build_parser().parse_args(["explore"]))
    for name in ("modes", "contact"):
        if getattr(args, name) != defaults[name]:
            raise InputError(f"{name}: --{name} does not apply with --scenario (the scenario file sets it)")
    event = load_event(args.scenario)
    model, estimate = limits.model_estimate(event.bridge), run_estimate(event)
    limits.check_memory(model)
    limits.check_memory(estimate)
    mode_count(shared_model(event.bridge), event.modes, event.dt)
    return event


COMMANDS = {"info": cmd_info, "run": cmd_run, "sweep": cmd_sweep, "study": cmd_study, "bench": cmd_bench,
            "verify": cmd_verify, "explore": cmd_explore}


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``vbi`` console script; returns the exit status."""
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] in (["study"], ["sweep"]):   # engine.host: their processes grow by hundreds of MB
        avoid_huge_pages()
    # numpy's overflow/invalid warnings would print source lines: a non-finite result is an error anyway
    warnings.filterwarnings("ignore", category=RuntimeWarning, module="numpy")
    warnings.filterwarnings("ignore", category=RuntimeWarning, module=r"engine\.")
    try:
        args = build_parser().parse_args(argv)
        if args.command is None:
            build_parser().print_help()
            return 2
        return COMMANDS[args.command](args)
    except InputError as exc:
        print(f"vbi: error: {exc}", file=sys.stderr)
        return 2
    except FloatingPointError as exc:
        print(f"vbi: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:          # writing an output failed (disk full, permissions): nothing is left half-written
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"vbi: error: {where}cannot write ({exc.strerror or exc})", file=sys.stderr)
        return 2
    except Exception as exc:       # a compile failure of the numba kernel: one line, no traceback
        from engine.warmup import KernelError

        try:
            from numba.core.errors import NumbaError
        except ImportError:         # pragma: no cover
            NumbaError = KernelError
        if not isinstance(exc, (KernelError, NumbaError)):
            raise
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        message = first if isinstance(exc, KernelError) else f"kernel: the compiled kernel failed ({first})"
        print(f"vbi: error: {message}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("vbi: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    from explorer.fast_exit import exit_now

    try:
        status = main()
    except SystemExit as exc:
        if exc.code is not None and not isinstance(exc.code, int):
            raise
        status = exc.code or 0
    exit_now(status)
