"""Sampled road profiles: the :class:`RoadProfile` container, its grid and the checks of the generators' inputs.

Coordinates and signs
---------------------
* ``x`` (m) is the absolute position along the road. The project puts
  ``x = 0`` at the bridge's left end; the approach lies at negative ``x``.
* Heights ``r(x)`` (m) are positive **upward**; slopes ``dr/dx`` are
  dimensionless (m/m).
* A :class:`RoadProfile` holds one or several profiles sampled on one common
  uniform grid: ``heights[p, j]`` is the height of profile ``p`` at ``x[j]``.

Grids and errors
----------------
Every generator samples ``x_start .. x_end`` (both ends included) with
``ceil((x_end - x_start)/spacing)`` equal intervals, so the actual spacing is
``<= spacing``. Invalid input raises :class:`engine.errors.InputError` (a
``ValueError``) with a one-line message that starts with the offending field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .errors import InputError
from .validation import number, positive

_MAX_SAMPLES = 50_000_000  # samples of one profile (400 MB)


def _grid(x_start: object, x_end: object, spacing: object) -> tuple[np.ndarray, float]:
    """Uniform grid from ``x_start`` to ``x_end`` (both included), step <= ``spacing``.

    The number of intervals is ``ceil((x_end - x_start)/spacing)`` (a ratio
    within 1e-9 of an integer counts as that integer), the actual step is
    ``dx = (x_end - x_start)/intervals`` and ``x_j = x_start + j·dx``.
    """
    x0 = number("x_start", x_start)
    x1 = number("x_end", x_end)
    step = positive("spacing", spacing, "m")
    if not x1 > x0:
        raise InputError(f"x_end: must be greater than x_start, got x_start={x0:g} m, x_end={x1:g} m")
    span = x1 - x0
    ratio = span / step
    intervals = round(ratio)
    if abs(ratio - intervals) > 1e-9 * max(1.0, ratio):
        intervals = math.ceil(ratio)
    intervals = max(int(intervals), 1)
    if intervals + 1 > _MAX_SAMPLES:
        raise InputError(
            f"spacing: {step:g} m over {span:g} m would need {intervals + 1} samples "
            f"(limit {_MAX_SAMPLES}); use a larger spacing or a shorter range"
        )
    return np.linspace(x0, x1, intervals + 1), span / intervals




@dataclass(frozen=True, eq=False)
class RoadProfile:
    """Sampled road heights on a uniform grid, one or several profiles.

    Attributes
    ----------
    x : numpy.ndarray
        ``(n_samples,)`` absolute positions along the road (m), uniform and
        strictly increasing, ``n_samples >= 2``.
    heights : numpy.ndarray
        ``(n_profiles, n_samples)`` road heights (m), positive upward. A 1-D
        array is accepted as a single profile.
    gd_n0 : numpy.ndarray
        ``(n_profiles,)`` value of ``G_d(n0)`` (m³) used for each profile; 0
        for smooth and deterministic profiles.
    label : str
        Human-readable origin, e.g. ``"ISO 8608 class B, seed 1"``,
        ``"bump 0.05 m x 1 m"`` or ``"file road.csv"``.

    Notes
    -----
    The arrays are stored as read-only views. Instances compare by identity.
    """

    x: np.ndarray
    heights: np.ndarray
    gd_n0: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        if x.ndim != 1 or x.size < 2:
            raise InputError(f"profile: x must be a 1-D array of at least 2 samples, got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise InputError("profile: x must be finite")
        steps = np.diff(x)
        if not np.all(steps > 0):
            raise InputError(f"profile: x must be strictly increasing (index {int(np.argmin(steps > 0)) + 1})")
        heights = np.asarray(self.heights, dtype=float)
        if heights.ndim == 1:
            heights = heights[np.newaxis, :]
        if heights.ndim != 2 or heights.shape[1] != x.size or heights.shape[0] < 1:
            raise InputError(
                f"profile: heights must have shape (n_profiles, {x.size}), got {np.shape(self.heights)}"
            )
        if not np.all(np.isfinite(heights)):
            raise InputError("profile: heights must be finite")
        gd = np.atleast_1d(np.asarray(self.gd_n0, dtype=float))
        if gd.shape != (heights.shape[0],):
            raise InputError(f"profile: gd_n0 must have shape ({heights.shape[0]},), got {gd.shape}")
        if not isinstance(self.label, str):
            raise InputError(f"profile: label must be a string, got {self.label!r}")
        for name, array in (("x", x), ("heights", heights), ("gd_n0", gd)):
            view = array.view()
            view.flags.writeable = False
            object.__setattr__(self, name, view)
        mean_step = (x[-1] - x[0]) / (x.size - 1)
        object.__setattr__(self, "_dx", float(mean_step))
        spread = float(steps.max() - steps.min()) / mean_step
        object.__setattr__(self, "_uniform", spread <= 1e-6)
        object.__setattr__(self, "_equal_steps", spread <= 1e-8)    # equal to round-off (a generated grid)

    @property
    def n_profiles(self) -> int:
        """Number of profiles (rows of :attr:`heights`)."""
        return int(self.heights.shape[0])

    @property
    def n_samples(self) -> int:
        """Number of samples per profile (length of :attr:`x`)."""
        return int(self.x.size)

    @property
    def spacing(self) -> float:
        """Mean sample spacing (m)."""
        return self._dx

    @cached_property
    def slopes(self) -> np.ndarray:
        """``(n_profiles, n_samples)`` slopes ``dr/dx`` (m/m) at :attr:`x`.

        ``np.gradient(heights, x, axis=1)``: central differences inside,
        one-sided first-order differences at the two ends (on a grid whose steps are equal to
        round-off, as a generated one, with the grid's spacing: the same differences, faster).
        """
        slopes = np.gradient(self.heights, self._dx if self._equal_steps else self.x, axis=1)
        slopes.flags.writeable = False
        return slopes

    def sample(self, x_query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Heights and slopes at arbitrary positions.

        Parameters
        ----------
        x_query : array_like
            Positions (m), any shape, all within ``[x[0], x[-1]]`` (a
            tolerance of 1e-9 relative to the largest ``|x|``, at least 1e-9 m,
            absorbs rounding; such points are clamped to the range).

        Returns
        -------
        r : numpy.ndarray
            Heights (m, positive upward), shape ``(n_profiles, *x_query.shape)``:
            linear interpolation of :attr:`heights`.
        slope : numpy.ndarray
            ``dr/dx`` (m/m), same shape: linear interpolation of
            :attr:`slopes` (``np.gradient`` of the heights).

        Raises
        ------
        ValueError
            If ``x_query`` holds non-finite values or leaves the covered range;
            the message names the range needed and the range covered.

        Notes
        -----
        The interval indices and weights are computed once and applied to all
        profiles at the same time.
        """
        xq = np.asarray(x_query, dtype=float)
        shape = (self.n_profiles, *xq.shape)
        if xq.size == 0:
            return np.empty(shape), np.empty(shape)
        idx, t = self.interpolation(xq)
        heights, slopes = self.heights, self.slopes
        h0 = heights[:, idx]
        r = h0 + (heights[:, idx + 1] - h0) * t
        g0 = slopes[:, idx]
        g = g0 + (slopes[:, idx + 1] - g0) * t
        return r.reshape(shape), g.reshape(shape)

    def slope_stencil(self, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The differences that make :attr:`slopes` at samples ``lo .. hi-1``: arrays ``(a, b, c)`` of
        ``hi - lo`` coefficients (1/m) with ``slope_j = a_j h_{j-1} + b_j h_j + c_j h_{j+1}``
        (``a = 0`` at the first sample and ``c = 0`` at the last: one-sided differences there).

        ``np.gradient``'s coefficients on this grid, so that a linear map of the slopes can be
        applied to the heights instead (:func:`engine.approach.entry_state`).
        """
        n = self.n_samples
        j = np.arange(lo, hi)
        if self._equal_steps:
            a, b, c = np.full(j.size, -0.5 / self._dx), np.zeros(j.size), np.full(j.size, 0.5 / self._dx)
            first = last = 1.0 / self._dx
        else:
            x = self.x
            inside = np.clip(j, 1, n - 2)
            hs, hd = x[inside] - x[inside - 1], x[inside + 1] - x[inside]
            a, b, c = -hd / (hs * (hd + hs)), (hd - hs) / (hd * hs), hs / (hd * (hd + hs))
            first, last = 1.0 / (x[1] - x[0]), 1.0 / (x[n - 1] - x[n - 2])
        for edge, (left, middle, right) in ((j == 0, (0.0, -first, first)), (j == n - 1, (-last, last, 0.0))):
            a[edge], b[edge], c[edge] = left, middle, right
        return a, b, c

    def interpolation(self, x_query: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Linear interpolation at ``x_query`` (m): flat interval indices ``j`` and weights ``t``.

        A value at ``x`` is ``(1 - t)·v[j] + t·v[j + 1]``, written ``v[j] + (v[j+1] - v[j])·t``
        by :meth:`sample`. Same range checks and clamping as :meth:`sample`.
        """
        flat = np.asarray(x_query, dtype=float).reshape(-1)
        if not np.all(np.isfinite(flat)):
            raise InputError(f"road profile ({self.label}): x positions must be finite")
        x = self.x
        lo, hi = float(flat.min()), float(flat.max())
        tol = 1e-9 * max(1.0, abs(float(x[0])), abs(float(x[-1])))
        if lo < x[0] - tol or hi > x[-1] + tol:
            raise InputError(
                f"road profile ({self.label}): positions from {lo:.6g} m to {hi:.6g} m are needed "
                f"but the profile covers only [{x[0]:.6g}, {x[-1]:.6g}] m"
            )
        flat = np.clip(flat, x[0], x[-1])
        last = x.size - 2
        if self._uniform:
            idx = np.floor((flat - x[0]) / self._dx).astype(np.intp)
            np.clip(idx, 0, last, out=idx)
        else:
            idx = np.searchsorted(x, flat, side="right") - 1
            np.clip(idx, 0, last, out=idx)
        x_left = x[idx]
        return idx, (flat - x_left) / (x[idx + 1] - x_left)

    def select(self, index: int | slice | np.ndarray) -> "RoadProfile":
        """Return a :class:`RoadProfile` with the profiles ``[index]``.

        Parameters
        ----------
        index : int, slice or array of int / bool
            Profile selection (numpy semantics). An integer keeps the result
            two-dimensional (one profile).

        Raises
        ------
        ValueError
            If the selection is invalid or empty.
        """
        try:
            chosen = np.arange(self.n_profiles)[index]
        except (IndexError, TypeError, ValueError):
            raise InputError(
                f"profile: invalid selection {index!r} for {self.n_profiles} profile(s)"
            ) from None
        chosen = np.atleast_1d(chosen)
        if chosen.ndim != 1 or chosen.size == 0:
            raise InputError(f"profile: selection {index!r} picks no profile out of {self.n_profiles}")
        return RoadProfile(self.x, self.heights[chosen], self.gd_n0[chosen], self.label)
