"""Values from the command line and the machine, shared by the ``vbi`` subcommands.

Numbers are parsed with a one-line :class:`engine.errors.InputError` naming the option, and an
option that does not apply to the others given is refused the same way (:func:`only_with`).
"""

from __future__ import annotations

import math
import platform

from engine.errors import InputError


def number(field: str, text: str) -> float:
    """``text`` as a finite float; an :class:`InputError` naming ``field`` otherwise."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{field}: must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{field}: must be finite, got {text!r}")
    return value


def integer(field: str, text: str) -> int:
    """``text`` as an integer; an :class:`InputError` naming ``field`` otherwise."""
    try:
        return int(text)
    except (TypeError, ValueError):
        raise InputError(f"{field}: must be an integer, got {text!r}") from None


def only_with(args, name: str, applies: bool, where: str) -> None:
    """An option given where it does not apply is an error naming it (never silently ignored):
    ``--name`` was given (not None/False) but ``applies`` is false; ``where`` says when it does."""
    if not applies and getattr(args, name.replace("-", "_")) not in (None, False):
        raise InputError(f"{name}: --{name} applies only {where}")


def cpu_name() -> str:
    """The processor's model name (for benchmark and study reports)."""
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
