"""Measured road profiles read from a two-column CSV file."""

from __future__ import annotations

import math
import os

import numpy as np

from .errors import InputError
from .road_profile import _MAX_SAMPLES, RoadProfile, _grid




def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_profile_csv(path: str | os.PathLike) -> RoadProfile:
    """Read a measured profile from a two-column CSV file ``x,height`` (m, m; x along the road, height
    upward positive).

    Format: one ``x,height`` pair per line, comma separated. The first
    non-blank line is skipped as a header if its first field is not a number.
    Blank lines and lines starting with ``#`` are ignored. At least two data
    rows, all values finite, ``x`` strictly increasing (non-uniform spacing
    allowed).

    The data are resampled by linear interpolation onto a uniform grid from
    the first to the last ``x`` of the file with spacing
    ``<= min(0.01 m, smallest spacing in the file)`` (the same grid rule as
    :func:`iso8608_profiles`); a file already uniform at that spacing is
    reproduced exactly.

    Parameters
    ----------
    path : str or os.PathLike
        The CSV file.

    Returns
    -------
    RoadProfile
        One profile, ``gd_n0 = [0]``, label ``"file <file name>"``.

    Raises
    ------
    ValueError
        One line starting with ``"profile: <path>"`` naming the problem, e.g.
        ``profile: road.csv line 5: expected two numbers 'x,height', got '1.0'``.
    """
    name = os.fspath(path)
    if isinstance(name, bytes):
        name = os.fsdecode(name)
    try:
        with open(name, encoding="utf-8-sig") as handle:
            lines = handle.read().splitlines()
    except FileNotFoundError:
        raise InputError(f"profile: {name}: file not found") from None
    except IsADirectoryError:
        raise InputError(f"profile: {name}: is a directory, not a CSV file") from None
    except UnicodeDecodeError:
        raise InputError(f"profile: {name}: not a text file (UTF-8 expected)") from None
    except OSError as exc:
        raise InputError(f"profile: {name}: cannot read file ({exc.strerror or exc})") from None

    xs: list[float] = []
    hs: list[float] = []
    rows: list[int] = []
    first_content = True
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = [field.strip() for field in text.split(",")]
        if first_content:
            first_content = False
            if not _is_number(fields[0]):
                continue  # header line
        if len(fields) != 2 or not (_is_number(fields[0]) and _is_number(fields[1])):
            raise InputError(f"profile: {name} line {number}: expected two numbers 'x,height', got '{text}'")
        xv, hv = float(fields[0]), float(fields[1])
        if not (math.isfinite(xv) and math.isfinite(hv)):
            raise InputError(f"profile: {name} line {number}: values must be finite, got '{text}'")
        xs.append(xv)
        hs.append(hv)
        rows.append(number)
    if len(xs) < 2:
        raise InputError(f"profile: {name}: need at least 2 data rows 'x,height', got {len(xs)}")
    xf = np.asarray(xs)
    hf = np.asarray(hs)
    steps = np.diff(xf)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        raise InputError(f"profile: {name}: x must be strictly increasing (line {rows[bad[0] + 1]})")
    target = min(0.01, float(steps.min()))
    try:
        x, _ = _grid(float(xf[0]), float(xf[-1]), target)
    except InputError:
        raise InputError(
            f"profile: {name}: resampling {xf[-1] - xf[0]:g} m at {target:g} m spacing "
            f"would need more than {_MAX_SAMPLES} samples"
        ) from None
    heights = np.interp(x, xf, hf)
    return RoadProfile(x, heights[np.newaxis, :], np.zeros(1), f"file {os.path.basename(name)}")
