"""ISO 8608 random road profiles: the roughness classes, the random draws and the fast sum of cosines.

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
``L - n_waves + 1`` samples, vectorised over profiles; one block for a grid of
up to about 31,000 samples, :data:`engine.bluestein.SINGLE_TRANSFORM`). The chirp phases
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
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bluestein import _bluestein
from .errors import InputError
from .road_profile import RoadProfile, _grid
from .validation import integer, number, positive

ROUGHNESS_CLASSES: tuple[str, ...] = ("smooth", "A", "B", "C", "D", "E")

N0 = 0.1  # cycle/m, ISO 8608 reference spatial frequency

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


def _draw_gd(rc: RoughnessClass, rng: np.random.Generator) -> tuple[float, int]:
    """``G_d(n0)`` (m³, redrawn while <= 0) and the number of draws it took."""
    draws = 0
    while True:
        draws += 1
        gd = float(rng.normal(rc.gd_mean, rc.gd_std))
        if gd > 0.0:
            return gd, draws


def _draw(rc: RoughnessClass, seed: int, index: int, n_waves: int) -> tuple[float, np.ndarray]:
    """``G_d(n0)`` (redrawn while <= 0) then the phases of profile ``index``."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    gd, _ = _draw_gd(rc, rng)
    return gd, rng.uniform(0.0, 2.0 * np.pi, n_waves)


def gd_draws(roughness: str, seed: int, n_profiles: int) -> tuple[np.ndarray, np.ndarray]:
    """``G_d(n0)`` (m³) of profiles ``0 .. n_profiles - 1`` of ``(roughness, seed)`` and how many normal
    draws each took (0 for ``"smooth"``).

    Every class draws ``G_d(n0)`` from the same standard normal numbers (``mean + std·z``), so two
    classes' profile k have the same phases exactly when they took the same number of draws; the
    rougher one is then the smoother one scaled by ``sqrt(G_d ratio)``.
    """
    rc = roughness_class(roughness)
    gd, draws = np.zeros(n_profiles), np.zeros(n_profiles, dtype=np.int64)
    if rc.name != "smooth":
        for k in range(n_profiles):
            gd[k], draws[k] = _draw_gd(rc, np.random.default_rng(np.random.SeedSequence([seed, k])))
    return gd, draws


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
    count = integer("profiles", n_profiles, 1)
    seed = integer("seed", seed, 0)
    first = integer("first_index", first_index, 0)
    x, dx = _grid(x_start, x_end, spacing)
    average = number("average_length", average_length)
    if average < 0:
        raise InputError(f"average_length: must be >= 0 m, got {average_length!r}")
    waves = integer("n_waves", n_waves, 2)
    if waves > _MAX_WAVES:
        raise InputError(f"n_waves: must be <= {_MAX_WAVES}, got {waves}")
    low = positive("n_min", n_min, "cycle/m")
    high = number("n_max", n_max)
    if not high > low:
        raise InputError(f"n_max: must be greater than n_min ({low:g} cycle/m), got {n_max!r}")
    fixed = None
    if gd_n0 is not None:
        fixed = number("gd_n0", gd_n0)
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
