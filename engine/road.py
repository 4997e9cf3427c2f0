"""Road profiles: ISO 8608 random roughness, teaching shapes and CSV files.

Coordinates and signs
---------------------
* ``x`` (m) is the absolute position along the road. The project puts
  ``x = 0`` at the bridge's left end; the approach lies at negative ``x``.
* Heights ``r(x)`` (m) are positive **upward**; slopes ``dr/dx`` are
  dimensionless (m/m).
* A :class:`RoadProfile` holds one or several profiles sampled on one common
  uniform grid: ``heights[p, j]`` is the height of profile ``p`` at ``x[j]``.

ISO 8608 random profiles
------------------------
The one-sided displacement PSD is ``G_d(n) = G_d(n0)·(n/n0)^-2`` with
``n0 = 0.1`` cycle/m. A profile is the sum of ``n_waves`` cosines::

    r(x) = sum_i A_i cos(2π n_i x + φ_i),   A_i = sqrt(2 G_d(n_i) Δn)

with ``n_i = linspace(n_min, n_max, n_waves)`` (both ends included, default
1000 waves over 0.01–4 cycle/m), ``Δn`` the grid step and ``φ_i`` uniform in
``[0, 2π)``. For every profile ``G_d(n0)`` itself is drawn from a normal
distribution per roughness class (redrawn while ``<= 0``).

Profile number ``k`` of seed ``s`` uses its own generator
``np.random.default_rng(np.random.SeedSequence([s, k]))`` and draws, in this
order, ``G_d(n0)`` (repeated until > 0) and then the ``n_waves`` phases. The
cosines are evaluated at absolute ``x``, so a profile depends only on
``(seed, k)`` and the generation parameters - not on how many profiles are
generated together (bit-identical) nor on the requested ``x`` range (equal
to rounding, ~1e-13 relative, provided both ranges lie on the same grid,
e.g. both ends multiples of the spacing).

Fast evaluation
---------------
On the uniform grid ``x_j = x0 + j·dx`` and the uniform frequency grid
``n_i = n_min + i·Δn`` the sum is ``Re[e^{2πi n_min j dx} Σ_i c_i W^{ij}]``
with ``c_i = A_i e^{iφ_i} e^{2πi n_i x0}`` and ``W = e^{2πi dx Δn}``: a chirp
z-transform, computed exactly (no approximation, only rounding) with
Bluestein's algorithm (FFT convolutions of length ``L``, blocks of
``L - n_waves + 1`` samples, vectorised over profiles). The chirp phases
``dx·Δn·k²/2`` are reduced modulo one cycle exactly, so the result agrees with
a direct sum of cosines to ~1e-13 relative for ``|x|`` up to a few hundred
metres (the direct sum's own rounding of ``2π·n·x`` is of that order).

Tyre-patch moving average
-------------------------
After generation the heights are averaged over ``average_length`` (default
0.24 m) with a centred window of ``m = max(1, round(average_length/dx))``
samples:

* ``m`` odd: the plain mean of the ``m`` samples ``j - (m-1)/2 .. j + (m-1)/2``;
* ``m`` even (e.g. 24 for 0.24 m at 0.01 m): the ``m + 1`` samples
  ``j - m/2 .. j + m/2`` with weight 1/2 on the two end samples and 1 on the
  others, divided by ``m`` (a centred trapezoidal mean over exactly ``m·dx``).

Either way the weights sum to ``m`` (effective length ``m·dx``) and the window
is symmetric, so it introduces no phase shift. The raw profile is generated
on the requested range extended by half a window (``(m-1)/2`` resp. ``m/2``
samples) on each side, the running sums are taken with ``cumsum``
differences, and exactly the requested samples are returned. ``m = 1``
(``average_length = 0`` or shorter than 1.5 samples) leaves the heights
unchanged.

Grids and errors
----------------
Every generator samples ``x_start .. x_end`` (both ends included) with
``ceil((x_end - x_start)/spacing)`` equal intervals, so the actual spacing is
``<= spacing``. Invalid input raises :class:`engine.errors.InputError` (a
``ValueError``) with a one-line message that starts with the offending field.
"""

from __future__ import annotations

import functools
import math
import numbers
import os
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.fft as _sfft

from .errors import InputError

__all__ = [
    "ROUGHNESS_CLASSES",
    "check_shape_on_path",
    "N0",
    "RoughnessClass",
    "roughness_class",
    "RoadProfile",
    "iso8608_profiles",
    "smooth_profile",
    "bump_profile",
    "ramp_profile",
    "load_profile_csv",
]

ROUGHNESS_CLASSES: tuple[str, ...] = ("smooth", "A", "B", "C", "D", "E")

N0 = 0.1  # cycle/m, ISO 8608 reference spatial frequency

_MAX_SAMPLES = 50_000_000  # samples of one profile (400 MB)
_MAX_ELEMENTS = 100_000_000  # profiles x samples of one call (800 MB of float64)
_MAX_WAVES = 50_000  # keeps the Bluestein FFT length <= 2**18 (exact chirp phases)
_BATCH_BYTES = 2_500_000  # one batch's complex FFT array; cache-sized batches are fastest


@dataclass(frozen=True)
class RoughnessClass:
    """Distribution of ``G_d(n0)`` for one ISO 8608 roughness class.

    Attributes
    ----------
    name : str
        ``"smooth"`` or ``"A"`` .. ``"E"``.
    gd_mean : float
        Mean of ``G_d(n0)`` (m³, i.e. m²/(cycle/m)), ``n0 = 0.1`` cycle/m.
    gd_std : float
        Standard deviation of ``G_d(n0)`` (m³).
    """

    name: str
    gd_mean: float
    gd_std: float


_B_MEAN = 82.5e-6
_B_STD = 31.05e-6
_CLASSES = {
    "smooth": RoughnessClass("smooth", 0.0, 0.0),
    "A": RoughnessClass("A", 24e-6, 4.95e-6),
    "B": RoughnessClass("B", _B_MEAN, _B_STD),
    # each further class: 4x the previous class's mean and std
    "C": RoughnessClass("C", 4.0 * _B_MEAN, 4.0 * _B_STD),
    "D": RoughnessClass("D", 16.0 * _B_MEAN, 16.0 * _B_STD),
    "E": RoughnessClass("E", 64.0 * _B_MEAN, 64.0 * _B_STD),
}


def roughness_class(name: str) -> RoughnessClass:
    """Return the :class:`RoughnessClass` called ``name``.

    Parameters
    ----------
    name : str
        ``"smooth"``, ``"A"``, ``"B"``, ``"C"``, ``"D"`` or ``"E"``
        (case-insensitive, surrounding blanks ignored).

    Returns
    -------
    RoughnessClass

    Raises
    ------
    ValueError
        ``roughness: unknown class 'F' (choose from smooth, A, B, C, D, E)``.
    """
    key = name.strip() if isinstance(name, str) else None
    if key is not None:
        key = "smooth" if key.lower() == "smooth" else key.upper()
    if key not in _CLASSES:
        shown = name if isinstance(name, str) else repr(name)
        raise InputError(f"roughness: unknown class '{shown}' (choose from {', '.join(ROUGHNESS_CLASSES)})")
    return _CLASSES[key]


# ---------------------------------------------------------------------------
# validation helpers
# ---------------------------------------------------------------------------


def _number(field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{field}: must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{field}: must be finite, got {value!r}")
    return number


def _positive(field: str, value: object, unit: str = "") -> float:
    number = _number(field, value)
    if number <= 0:
        raise InputError(f"{field}: must be > 0{unit}, got {value!r}")
    return number


def _integer(field: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise InputError(f"{field}: must be an integer >= {minimum}, got {value!r}")
    number = int(value)
    if number < minimum:
        raise InputError(f"{field}: must be >= {minimum}, got {number}")
    return number


def _grid(x_start: object, x_end: object, spacing: object) -> tuple[np.ndarray, float]:
    """Uniform grid from ``x_start`` to ``x_end`` (both included), step <= ``spacing``.

    The number of intervals is ``ceil((x_end - x_start)/spacing)`` (a ratio
    within 1e-9 of an integer counts as that integer), the actual step is
    ``dx = (x_end - x_start)/intervals`` and ``x_j = x_start + j·dx``.
    """
    x0 = _number("x_start", x_start)
    x1 = _number("x_end", x_end)
    step = _positive("spacing", spacing, " m")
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


# ---------------------------------------------------------------------------
# RoadProfile
# ---------------------------------------------------------------------------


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


# ---------------------------------------------------------------------------
# ISO 8608 generation
# ---------------------------------------------------------------------------


def _frac_times(a: float, k2: np.ndarray) -> np.ndarray:
    """``(a·k2) mod 1`` for ``a > 0`` and integer-valued ``k2 < 2**36``, without cancellation.

    ``a`` is split into pieces of at most 17 significant bits; each piece times
    ``k2`` is exact in float64, and so is its remainder modulo 1. Only the
    final sum of the (at most four) remainders is rounded.
    """
    out = np.zeros_like(k2)
    rest = float(a)
    while rest != 0.0:
        mantissa, exponent = math.frexp(rest)
        piece = math.ldexp(round(math.ldexp(mantissa, 17)), exponent - 17)
        out += np.mod(piece * k2, 1.0)
        rest -= piece  # exact (Sterbenz)
    return np.mod(out, 1.0)


@functools.lru_cache(maxsize=16)
def _bluestein(n_min: float, n_max: float, n_waves: int, dx: float, n_samples: int) -> "_Bluestein":
    """Cached :class:`_Bluestein` plan (its chirps and kernel depend only on the grids)."""
    return _Bluestein(np.linspace(n_min, n_max, n_waves), dx, n_samples)


class _Bluestein:
    """``Re Σ_i c[p,i] exp(2πi (n_min + i·dn)(x0 + j·dx))``, ``j = 0..n_samples-1``.

    Bluestein: ``i·j = (i² + j² - (j-i)²)/2`` turns ``Σ_i c_i W^{ij}`` into a
    convolution with the chirp ``W^{-k²/2}``, evaluated by FFT in blocks of
    ``M = L - N + 1`` output samples. The block layout depends only on the
    grid and on ``N``, never on the number of profiles.
    """

    def __init__(self, freqs: np.ndarray, dx: float, n_samples: int) -> None:
        n_waves = freqs.size
        self.freqs = freqs
        self.dx = dx
        base = max(8192, 1 << (4 * n_waves - 1).bit_length())
        length = min(base, _sfft.next_fast_len(n_samples + n_waves - 1))
        self.L = length
        self.M = length - n_waves + 1
        dn = (freqs[-1] - freqs[0]) / (n_waves - 1)
        half_a = 0.5 * dx * dn  # chirp phase (cycles) is half_a * k**2
        i = np.arange(n_waves, dtype=float)
        self.chirp_in = _frac_times(half_a, i * i)  # cycles, added to each block's phases
        idx = np.arange(length)
        k = np.where(idx < self.M, idx, length - idx).astype(float)
        self.kernel = _sfft.fft(np.exp(-2j * np.pi * _frac_times(half_a, k * k)))
        j = np.arange(self.M, dtype=float)
        phase = np.mod(_frac_times(half_a, j * j) + np.mod(j * (dx * freqs[0]), 1.0), 1.0)
        self.chirp_out = np.exp(2j * np.pi * phase)

    def evaluate(self, amplitudes: np.ndarray, x0: float, out: np.ndarray, buffer: np.ndarray) -> None:
        """Write the real sums for complex ``amplitudes`` ``(P, N)`` into ``out`` ``(P, n)``.

        ``buffer`` is complex scratch space of at least ``(P, L)``; all FFTs run
        in place in it (no large temporaries).
        """
        n_waves = amplitudes.shape[1]
        n_samples = out.shape[1]
        work = buffer[: amplitudes.shape[0], : self.L]
        for j0 in range(0, n_samples, self.M):
            count = min(self.M, n_samples - j0)
            x_block = x0 + j0 * self.dx
            phase = np.mod(np.mod(x_block * self.freqs, 1.0) + self.chirp_in, 1.0)
            np.multiply(amplitudes, np.exp(2j * np.pi * phase), out=work[:, :n_waves])
            work[:, n_waves:] = 0.0
            spectrum = _sfft.fft(work, axis=1, workers=-1, overwrite_x=True)
            spectrum *= self.kernel
            conv = _sfft.ifft(spectrum, axis=1, workers=-1, overwrite_x=True)[:, :count]
            conv *= self.chirp_out[:count]
            out[:, j0 : j0 + count] = conv.real


def _window(average_length: float, dx: float) -> tuple[int, int]:
    """Moving-average window: ``(m, half)``; ``half`` samples are needed on each side."""
    m = max(1, int(round(average_length / dx)))
    half = (m - 1) // 2 if m % 2 else m // 2
    return m, half


def _moving_average(raw: np.ndarray, m: int, half: int, out: np.ndarray, work: np.ndarray) -> None:
    """Centred moving average along axis 1 of ``raw`` into ``out`` (``raw.shape[1] - 2·half`` samples).

    Odd ``m``: mean of ``m = 2·half + 1`` samples. Even ``m``: ``m + 1 = 2·half + 1``
    samples with half weight on both end samples, divided by ``m``. ``work`` is a
    scratch array of at least ``raw.shape[1] + 1`` columns (running sums).
    """
    if m == 1:
        out[...] = raw
        return
    width = 2 * half + 1
    n_out = out.shape[1]
    cums = work[: raw.shape[0], : raw.shape[1] + 1]
    cums[:, 0] = 0.0
    np.cumsum(raw, axis=1, out=cums[:, 1:])
    np.subtract(cums[:, width:], cums[:, :n_out], out=out)
    if m % 2 == 0:
        ends = np.add(raw[:, :n_out], raw[:, width - 1 :], out=cums[:, :n_out])
        ends *= 0.5
        out -= ends
    out /= m


def _draw(rc: RoughnessClass, seed: int, index: int, n_waves: int) -> tuple[float, np.ndarray]:
    """``G_d(n0)`` (redrawn while <= 0) then the phases of profile ``index``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    while True:
        gd = float(rng.normal(rc.gd_mean, rc.gd_std))
        if gd > 0.0:
            break
    return gd, rng.uniform(0.0, 2.0 * np.pi, n_waves)


def iso8608_profiles(
    roughness: str,
    x_start: float,
    x_end: float,
    *,
    n_profiles: int = 1,
    seed: int = 1,
    first_index: int = 0,
    spacing: float = 0.01,
    average_length: float = 0.24,
    n_waves: int = 1000,
    n_min: float = 0.01,
    n_max: float = 4.0,
    gd_n0: float | None = None,
) -> RoadProfile:
    """Random ISO 8608 road profiles (sum of cosines, tyre-patch averaged).

    Parameters
    ----------
    roughness : str
        Roughness class ``"smooth"``, ``"A"`` .. ``"E"`` (case-insensitive).
        ``"smooth"`` gives all-zero heights and ``gd_n0 = 0``.
    x_start, x_end : float
        Range (m, absolute road coordinate) to cover; ``x_end > x_start``.
        Both ends are samples of the returned grid.
    n_profiles : int, optional
        Number of profiles (>= 1).
    seed : int, optional
        Base seed (>= 0).
    first_index : int, optional
        Profile ``j`` of the result is profile number ``first_index + j`` of
        the seed, so a study can generate its profiles in chunks.
    spacing : float, optional
        Largest sample spacing (m), default 0.01. The actual spacing is
        ``(x_end - x_start)/ceil((x_end - x_start)/spacing)``.
    average_length : float, optional
        Length (m) of the centred moving average (tyre contact patch), default
        0.24; 0 disables it. See the module notes for the exact window.
    n_waves : int, optional
        Number of cosine waves (2 .. 50000), default 1000.
    n_min, n_max : float, optional
        Lowest and highest spatial frequency (cycle/m), both included,
        default 0.01 and 4.
    gd_n0 : float or None, optional
        If given, ``G_d(n0)`` (m³, >= 0) of every profile instead of the
        random draw. The draw still happens (and is discarded), so the phases
        equal those of the random profiles of the same seed and index.

    Returns
    -------
    RoadProfile
        ``heights`` shape ``(n_profiles, n_samples)`` (m, upward positive),
        ``gd_n0`` the ``G_d(n0)`` of each profile.

    Raises
    ------
    ValueError
        For an unknown class or an invalid parameter (the message names it).
    """
    rc = roughness_class(roughness)
    count = _integer("profiles", n_profiles, 1)
    seed = _integer("seed", seed, 0)
    first = _integer("first_index", first_index, 0)
    x, dx = _grid(x_start, x_end, spacing)
    average = _number("average_length", average_length)
    if average < 0:
        raise InputError(f"average_length: must be >= 0 m, got {average_length!r}")
    waves = _integer("n_waves", n_waves, 2)
    if waves > _MAX_WAVES:
        raise InputError(f"n_waves: must be <= {_MAX_WAVES}, got {waves}")
    low = _positive("n_min", n_min, " cycle/m")
    high = _number("n_max", n_max)
    if not high > low:
        raise InputError(f"n_max: must be greater than n_min ({low:g} cycle/m), got {n_max!r}")
    fixed = None
    if gd_n0 is not None:
        fixed = _number("gd_n0", gd_n0)
        if fixed < 0:
            raise InputError(f"gd_n0: must be >= 0 m^3, got {gd_n0!r}")
        if rc.name == "smooth" and fixed != 0:
            raise InputError("gd_n0: cannot be combined with roughness class 'smooth'")
    label = f"ISO 8608 class {rc.name}, seed {seed}"
    if count * x.size > _MAX_ELEMENTS:
        raise InputError(
            f"profiles: {count} profiles x {x.size} samples exceed the limit of {_MAX_ELEMENTS} values; "
            "generate them in chunks with first_index"
        )
    if rc.name == "smooth":
        return RoadProfile(x, np.zeros((count, x.size)), np.zeros(count), label)

    m, half = _window(average, dx)
    n_ext = x.size + 2 * half
    x_ext0 = x[0] - half * dx
    freqs = np.linspace(low, high, waves)
    dn = (high - low) / (waves - 1)
    unit_amp = math.sqrt(2.0 * dn) * N0 / freqs  # A_i / sqrt(G_d(n0))
    engine = _bluestein(low, high, waves, dx, n_ext)
    group = max(1, min(count, _BATCH_BYTES // (16 * engine.L)))

    heights = np.empty((count, x.size))
    gd_values = np.empty(count)
    raw = np.empty((group, n_ext))
    work = np.empty((group, n_ext + 1))
    buffer = np.empty((group, engine.L), dtype=complex)
    for g0 in range(0, count, group):
        size = min(group, count - g0)
        amps = np.empty((size, waves), dtype=complex)
        for row in range(size):
            gd, phases = _draw(rc, seed, first + g0 + row, waves)
            if fixed is not None:
                gd = fixed
            gd_values[g0 + row] = gd
            amps[row] = (math.sqrt(gd) * unit_amp) * np.exp(1j * phases)
        block = raw[:size]
        engine.evaluate(amps, x_ext0, block, buffer)
        _moving_average(block, m, half, heights[g0 : g0 + size], work)
    return RoadProfile(x, heights, gd_values, label)


# ---------------------------------------------------------------------------
# deterministic profiles
# ---------------------------------------------------------------------------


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
    h = _number("height", height)
    base = _positive("length", length, " m")
    start = _number("position", position)
    check_shape_on_path(kind, base, start, x_start, x_end, spacing)
    x, _ = _grid(x_start, x_end, spacing)
    return RoadProfile(x, shape((x - start) / base, h)[np.newaxis, :], np.zeros(1), f"{kind} {h:g} m {joint} {base:g} m")


# ---------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_profile_csv(path: str | os.PathLike) -> RoadProfile:
    """Read a measured profile from a two-column CSV file ``x,height`` (m, m).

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
