"""Checking the values users give: one set of rules and messages for every entry point.

The command line (text), TOML files (typed values), the explorer's controls (JSON values) and
Python callers all check numbers here, so the same bad value gets the same one-line
:class:`~engine.errors.InputError` wherever it comes from, e.g. ``speed: must be > 0 km/h, got -3``
or ``profiles: must be an integer >= 1, got 0``. A message starts with the field, then the rule,
then the value as given (numbers in their shortest form, so ``-3``, ``-3.0`` and the command line's
``-3`` all read ``-3``; anything else as its ``repr``).

Typed values (TOML, JSON, Python) must be numbers (never text or a bool); the command line's text
goes through :func:`parse_number`/:func:`parse_integer` first and then the same rules.
"""

from __future__ import annotations

import math
import numbers
import tomllib

import numpy as np

from .errors import InputError


def shown(value: object) -> str:
    """``value`` as a message shows it: a whole number without a decimal point, other numbers in their
    shortest round-trip form, anything else as its repr."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        number = float(value)
        if math.isfinite(number) and number == int(number) and abs(number) < 1e16:
            return str(int(number))
        return repr(number)
    return repr(value)


def number(field: str, value: object) -> float:
    """``value`` (a real number, not a bool or text) as a finite float; :class:`InputError` naming ``field``
    otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{field}: must be a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"{field}: must be finite, got {shown(value)}")
    return float(value)


def parse_number(field: str, text: str) -> float:
    """Command-line ``text`` as a finite float (then checked like any other number)."""
    try:
        value = float(str(text).strip())
    except ValueError:
        raise InputError(f"{field}: must be a number, got {text!r}") from None
    return number(field, value)


def parse_integer(field: str, text: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """Command-line ``text`` as an integer (then checked like any other, :func:`integer`)."""
    try:
        value = int(str(text).strip())
    except ValueError:
        at_least = f" >= {minimum}" if minimum is not None else ""
        raise InputError(f"{field}: must be an integer{at_least}, got {text!r}") from None
    return integer(field, value, minimum, maximum)


def positive(field: str, value: object, unit: str = "") -> float:
    """:func:`number` that must be > 0 (``unit``, e.g. ``"km/h"``, is named in the message)."""
    parsed = number(field, value)
    if parsed <= 0:
        raise InputError(f"{field}: must be > 0{' ' + unit if unit else ''}, got {shown(value)}")
    return parsed


def non_negative(field: str, value: object, unit: str = "") -> float:
    """:func:`number` that must be >= 0."""
    parsed = number(field, value)
    if parsed < 0:
        raise InputError(f"{field}: must be >= 0{' ' + unit if unit else ''}, got {shown(value)}")
    return parsed


def within(field: str, value: object, low: float, high: float, unit: str = "") -> float:
    """:func:`number` in ``[low, high]`` (a control's range)."""
    parsed = number(field, value)
    if not low <= parsed <= high:
        raise InputError(f"{field}: must be in [{low:g}, {high:g}]{' ' + unit if unit else ''}, got {shown(value)}")
    return parsed


def integer(field: str, value: object, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` (an integer, or a float with no fraction: JSON has no integers) as an int, at least
    ``minimum`` and at most ``maximum`` when given; :class:`InputError` naming ``field``."""
    at_least = f" >= {minimum}" if minimum is not None else ""
    whole = isinstance(value, numbers.Integral) or (isinstance(value, numbers.Real) and math.isfinite(value)
                                                   and value == int(value))
    if isinstance(value, bool) or not whole:
        raise InputError(f"{field}: must be an integer{at_least}, got {value!r}")
    parsed = int(value)
    if minimum is not None and parsed < minimum:
        raise InputError(f"{field}: must be an integer{at_least}, got {shown(value)}")
    if maximum is not None and parsed > maximum:
        raise InputError(f"{field}: must be an integer <= {maximum}, got {shown(value)}")
    return parsed


def speed_kmh(field: str, value: object) -> float:
    """A vehicle speed in km/h: a finite number > 0 (``speed: must be > 0 km/h, got -3``)."""
    return positive(field, value, "km/h")


def profile_count(value: object) -> int:
    """A number of road profiles: an integer >= 1 (``profiles: must be an integer >= 1, got 0``)."""
    return integer("profiles", value, 1)


MAX_SPEEDS = 100_000


def paper_speeds() -> np.ndarray:
    """The published study's speeds (km/h): 10, then 1.08·k for k = 10 … 111 (10.8 … 119.88), then 120.

    Every speed the paper reports is a multiple of 1.08 km/h (0.3 m/s); 104 speeds.
    """
    return np.round(np.concatenate([[10.0], 1.08 * np.arange(10, 112), [120.0]]), 10)


def speed_range(text: str) -> np.ndarray:
    """Speeds (km/h) from ``"start:stop:step"``: start, start + step, … up to stop, stop always included.

    A single number gives one speed; ``"paper"`` gives :func:`paper_speeds`; a TOML array such as
    ``"[40, 60, 80]"`` gives those speeds. Raises :class:`InputError` naming ``speeds``.
    """
    text = str(text)
    if text.strip().lower() == "paper":
        return paper_speeds()
    if text.strip().startswith("["):
        try:
            listed = tomllib.loads(f"speeds = {text}")["speeds"]
        except tomllib.TOMLDecodeError:
            raise InputError(f"speeds: expected a list of km/h such as [40, 60, 80], got {text!r}") from None
        return speed_list(listed)
    parts = text.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 3) or not all(math.isfinite(v) for v in values):
        raise InputError(f"speeds: expected START:STOP:STEP in km/h, one speed, a list such as [40, 60, 80] "
                         f"or paper, got {text!r}")
    if len(values) == 1:
        return speed_list(values)
    start, stop, step = values
    speed_kmh("speeds", start)
    if stop < start or step <= 0:
        raise InputError(f"speeds: need START <= STOP and STEP > 0, got {text!r}")
    count = int(np.floor((stop - start) / step + 1e-9)) + 1
    if count > MAX_SPEEDS:
        raise InputError(f"speeds: {text!r} gives {count} speeds (at most {MAX_SPEEDS})")
    speeds = start + step * np.arange(count)
    if stop - speeds[-1] > 1e-9 * max(1.0, stop):
        speeds = np.append(speeds, stop)
    return np.round(speeds, 10)


def speed_list(speeds_kmh) -> np.ndarray:
    """Speeds (km/h) from a list of numbers, one number, or a text of :func:`speed_range`: each > 0, none
    twice. Raises :class:`InputError` naming ``speeds``."""
    if isinstance(speeds_kmh, str):
        return speed_range(speeds_kmh)
    if isinstance(speeds_kmh, numbers.Real) and not isinstance(speeds_kmh, bool):
        speeds_kmh = [speeds_kmh]
    listed = list(np.ravel(speeds_kmh)) if isinstance(speeds_kmh, (list, tuple, np.ndarray)) else None
    if listed is None or not all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in listed):
        raise InputError(f"speeds: expected a list of numbers in km/h, got {speeds_kmh!r}")
    if len(listed) == 0:
        raise InputError("speeds: no speed given")
    speeds = np.array([speed_kmh("speeds", v) for v in listed])
    if len(np.unique(speeds)) != len(speeds):
        raise InputError("speeds: a speed is listed twice")
    return speeds
