"""Deterministic road profiles for teaching and contact studies: a smooth road, a bump and a ramp."""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .road_profile import RoadProfile, _grid
from .validation import number, positive, shown

MAX_SHAPE_HEIGHT = 1.0   # m, either way: a bump, pothole, ramp or step higher than this is no road's




def smooth_profile(x_start: float, x_end: float, spacing: float = 0.01) -> RoadProfile:
    """A perfectly smooth road: one profile of zero heights.

    Parameters
    ----------
    x_start, x_end : float
        Range (m), ``x_end > x_start``.
    spacing : float, optional
        Largest sample spacing (m).

    Returns
    -------
    RoadProfile
        Label ``"smooth road"``, ``gd_n0 = [0]``.
    """
    x, _ = _grid(x_start, x_end, spacing)
    return RoadProfile(x, np.zeros((1, x.size)), np.zeros(1), "smooth road")


def check_shape_on_path(kind: str, length: float, position: float, x_start: float, x_end: float,
                        spacing: float = 0.01, length_field: str | None = None, position_field: str | None = None) -> None:
    """A bump or ramp of ``length`` (m) from ``position`` (m) must span at least two road samples
    (``spacing`` m) and lie on the path ``x_start .. x_end`` (m) — else it would silently be a smooth
    road. :class:`InputError` naming ``length_field`` / ``position_field`` (default ``"<kind> length"``
    / ``"<kind> position"``)."""
    if length < 2.0 * spacing:
        raise InputError(f"{length_field or kind + ' length'}: {length:g} m is shorter than two road samples "
                         f"({2.0 * spacing:g} m)")
    if not (position + length > x_start and position < x_end):
        raise InputError(f"{position_field or kind + ' position'}: the {kind} at x = {position:g}..{position + length:g}"
                         f" m is off the vehicle's path (x = {x_start:.4g}..{x_end:.4g} m)")


def bump_profile(
    height: float,
    length: float,
    x_start: float,
    x_end: float,
    *,
    position: float = 0.0,
    spacing: float = 0.01,
) -> RoadProfile:
    """A single ``(1 - cos)/2`` bump (or pothole), zero elsewhere.

    ``r(x) = height·(1 - cos(2π (x - position)/length))/2`` for
    ``position <= x <= position + length``, 0 outside.

    Parameters
    ----------
    height : float
        Peak height (m) at ``x = position + length/2``; negative for a pothole.
    length : float
        Base length (m), > 0.
    x_start, x_end : float
        Range (m) covered by the samples.
    position : float, optional
        Start of the bump (m, absolute).
    spacing : float, optional
        Largest sample spacing (m).

    Returns
    -------
    RoadProfile
        One profile, label ``"bump <height> m x <length> m"``.
    """
    def bump(s, h):
        return np.where((s >= 0.0) & (s <= 1.0), 0.5 * h * (1.0 - np.cos(2.0 * np.pi * s)), 0.0)

    return _shape_profile("bump", bump, height, length, x_start, x_end, position, spacing, "x")


def ramp_profile(
    height: float,
    length: float,
    x_start: float,
    x_end: float,
    *,
    position: float = 0.0,
    spacing: float = 0.01,
) -> RoadProfile:
    """A linear ramp: 0 before ``position``, rising to ``height`` over ``length``, then constant.

    Parameters
    ----------
    height : float
        Final height (m, positive upward; negative for a step down).
    length : float
        Horizontal length of the rise (m), > 0.
    x_start, x_end : float
        Range (m) covered by the samples.
    position : float, optional
        Foot of the ramp (m, absolute).
    spacing : float, optional
        Largest sample spacing (m).

    Returns
    -------
    RoadProfile
        One profile, label ``"ramp <height> m over <length> m"``.
    """
    return _shape_profile("ramp", lambda s, h: h * np.clip(s, 0.0, 1.0), height, length, x_start, x_end, position,
                          spacing, "over")


def _shape_profile(kind, shape, height, length, x_start, x_end, position, spacing, joint) -> RoadProfile:
    """One profile ``shape(s, height)`` of ``s = (x - position)/length`` on the grid of ``x_start .. x_end``
    (m), labelled ``"<kind> <height> m <joint> <length> m"``; the inputs checked as their names say."""
    h = number(f"{kind} height", height)
    if abs(h) > MAX_SHAPE_HEIGHT:
        raise InputError(f"{kind} height: {shown(h)} m is more than {MAX_SHAPE_HEIGHT:g} m either way (a road's "
                         f"{kind}, not a wall or a pit)")
    base = positive("length", length, "m")
    start = number("position", position)
    check_shape_on_path(kind, base, start, x_start, x_end, spacing)
    x, _ = _grid(x_start, x_end, spacing)
    return RoadProfile(x, shape((x - start) / base, h)[np.newaxis, :], np.zeros(1), f"{kind} {h:g} m {joint} {base:g} m")
