"""The options the ``vbi`` subcommands share, and the parser that turns argparse's errors into the
project's one-line ``<option>: <problem>`` form (exit status 2)."""

from __future__ import annotations

import argparse
import importlib.metadata
import re
import sys

from engine.errors import InputError
from engine.integrators import METHODS, WILSON_THETA
from engine.road import ROUGHNESS_CLASSES
from engine.scenario import DEFAULT_CONTACT, DEFAULT_MODES

from engine.validation import parse_number


DEFAULT_BRIDGE = "continuous-2x15"
DEFAULT_VEHICLE = "2-axle"
DEFAULT_SPEED_KMH = "80"
DEFAULT_ROUGHNESS = "B"
DEFAULT_SEED = "1"


NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")   # -5, -0.5, -.5, -1e3, -2.5E-4


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors ``<option>: <problem>`` and exit status 2, and negative numbers in exponent
    form read as values (``--acceleration -1e-3``), as argparse reads ``-5`` and ``-0.5``: its own pattern for
    what looks like a negative number (an attribute of the parser; no option of ``vbi`` looks like one) leaves
    the exponent out, and ``-1e-3`` was taken for an unknown option."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> None:  # type: ignore[override]
        choice = re.match(r"argument (?:--)?([\w-]+)(?:/\S+)?: invalid choice: (.+?) \(choose from (.+)\)$", message)
        if choice:
            name, value, choices = choice.groups()
            raise InputError(f"{name}: unknown value {value} (choose from {choices.replace(chr(39), '')})")
        named = re.match(r"argument (?:--)?([\w-]+)(?:/\S+)?: (.*)$", message)
        raise InputError(f"{named.group(1)}: {named.group(2)}" if named else message)


def _roughness_name(text: str) -> str:
    """A roughness class as its canonical name (``b`` → ``B``); argparse then checks the choices."""
    return "smooth" if text.strip().lower() == "smooth" else text.strip().upper()


def scenario_options(p: argparse.ArgumentParser) -> None:
    """``--bridge`` with its support and damage options, and ``--vehicle`` (info, run, sweep)."""
    p.add_argument("--bridge", default=DEFAULT_BRIDGE, metavar="PRESET|FILE.toml",
                   help="preset name or bridge TOML file (default %(default)s)")
    p.add_argument("--support-stiffness", metavar="N/M[,N/M...]",
                   help="elastic supports instead of the bridge's: vertical stiffness in N/m, one number for "
                        "every support or one per support, left to right")
    p.add_argument("--rotational-stiffness", metavar="NM/RAD[,NM/RAD...]",
                   help="rotational springs at the supports in N·m/rad, one number for every support or one per "
                        "support (default: the bridge's, free rotation)")
    p.add_argument("--damage", action="append", metavar="X_START:X_END:FACTOR",
                   help="multiply EI by FACTOR (0 < FACTOR <= 1) over x = X_START..X_END m (element "
                        "boundaries); repeat for several ranges, which replace the bridge's")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, metavar="PRESET|FILE.toml",
                   help="preset name or vehicle TOML file (default %(default)s)")


def scenario_bridge(args: argparse.Namespace):
    """The bridge of ``--bridge`` with ``--support-stiffness``, ``--rotational-stiffness`` and ``--damage``."""
    import dataclasses

    from engine.bridge import Damage
    from engine.presets import load_bridge

    bridge = load_bridge(args.bridge)
    changes = {}
    for option in ("support_stiffness", "rotational_stiffness"):
        text = getattr(args, option)
        if text is not None:
            field = option.replace("_", "-")
            values = tuple(parse_number(field, part) for part in str(text).split(","))
            changes[option] = values[0] if len(values) == 1 else values
    if args.damage:
        ranges = []
        for text in args.damage:
            parts = str(text).split(":")
            if len(parts) != 3:
                raise InputError(f"damage: expected X_START:X_END:FACTOR, got {text!r}")
            ranges.append(Damage(*(parse_number(f"damage {k}", v) for k, v in zip(("x_start", "x_end", "factor"), parts))))
        changes["damage"] = tuple(ranges)
    if not changes:
        return bridge
    return dataclasses.replace(bridge, **changes)


def solver_options(p: argparse.ArgumentParser) -> None:
    """``--modes`` and ``--contact`` (run, sweep, study, explore)."""
    p.add_argument("--modes", default=DEFAULT_MODES, metavar="all|auto|N",
                   help="bridge modes integrated, the rest by static correction: all, auto (modes below the "
                        "time step's Nyquist frequency 1/(2 dt)) or a number (default %(default)s)")
    p.add_argument("--contact", default=DEFAULT_CONTACT, metavar="bilateral|unilateral",
                   help="tyre contact: bilateral (the paper's linear tyre, may pull) or unilateral (wheels lift "
                        "off) (default %(default)s)")


def memory_option(p: argparse.ArgumentParser) -> None:
    """``--max-memory`` (info, run, sweep, study): the job's memory budget."""
    from engine.limits import DEFAULT_MAX_MEMORY_GIB

    p.add_argument("--max-memory", metavar="GIB",
                   help=f"memory budget of the job in GiB; a larger job is refused before it starts "
                        f"(default {DEFAULT_MAX_MEMORY_GIB:g})")


def version() -> str:
    """The installed package's version."""
    try:
        return importlib.metadata.version("vbi-explorer")
    except importlib.metadata.PackageNotFoundError:     # pragma: no cover - run from a source tree
        return "unknown (not installed)"


def subcommand(sub, name: str, summary: str, details: str = "") -> argparse.ArgumentParser:
    """A subcommand whose ``--help`` starts with ``summary`` (the line ``vbi --help`` lists) and ``details``."""
    return sub.add_parser(name, help=summary, description=f"{summary[0].upper()}{summary[1:]}. {details}".strip())


def roughness_option(p: argparse.ArgumentParser, default: str | None, what: str) -> None:
    """``--roughness`` with the ISO 8608 classes as argparse choices (case-insensitive)."""
    shown = default or DEFAULT_ROUGHNESS
    p.add_argument("--roughness", default=default, type=_roughness_name, choices=ROUGHNESS_CLASSES,
                   help=f"{what} (default {shown})")


def integrator_options(p: argparse.ArgumentParser) -> None:
    """``--dt``, ``--integrator`` (argparse choices) and ``--theta`` (run, sweep)."""
    p.add_argument("--dt", default="0.002", metavar="S", help="time step in s (default %(default)s)")
    p.add_argument("--integrator", default="wilson", choices=METHODS,
                   help="wilson (Wilson-θ) or newmark (average acceleration) (default %(default)s)")
    p.add_argument("--theta", metavar="THETA", help=f"Wilson θ >= 1.37, with --integrator wilson (default {WILSON_THETA})")


def max_memory(args: argparse.Namespace) -> float:
    """``--max-memory`` in GiB (the engine's default when not given)."""
    from engine import limits

    if args.max_memory is None:
        return limits.DEFAULT_MAX_MEMORY_GIB
    return limits.check_max_memory(parse_number("max-memory", args.max_memory), repr(args.max_memory))


def announce_long(seconds: float, what: str, threshold: float = 10.0) -> None:
    """Say on stderr how long ``what`` will take when that is more than ``threshold`` s."""
    from engine.limits import format_duration

    if seconds > threshold:
        print(f"vbi: {what} takes {format_duration(seconds)} on this machine (a rough estimate)", file=sys.stderr)
