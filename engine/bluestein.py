"""The chirp z-transform that evaluates a sum of cosines on a uniform grid exactly (Bluestein's algorithm).

Used by :func:`engine.iso8608.iso8608_profiles`; the method and its accuracy are described there.

The transforms are pocketfft's: ``numpy.fft`` for one or a few profiles and, from
:data:`THREADED_BATCH` profiles on, ``scipy.fft`` with a thread per core. The two are the same
pocketfft code and give the same numbers bit for bit (tests/test_road.py); ``scipy.fft`` is imported
only for batches, so a process that crosses one profile at a time (``vbi run``, the explorer) does
not import it and ``scipy.special`` behind it (about 0.1 s).
"""

from __future__ import annotations

import functools
import math

import numpy as np

THREADED_BATCH = 8   # profiles from which a batch's transforms run on every core (scipy.fft's workers)
SINGLE_TRANSFORM = 32768   # a grid whose whole convolution fits in this length is one block (see _Bluestein)


def next_fast_len(n: int) -> int:
    """The smallest length ``m ≥ n`` whose prime factors are among 2, 3, 5, 7 and 11, the lengths pocketfft
    transforms fastest: ``scipy.fft.next_fast_len(n)`` for complex data, without importing ``scipy.fft``."""
    m = max(1, int(n))
    while True:
        k = m
        for p in (2, 3, 5, 7, 11):
            while k % p == 0:
                k //= p
        if k == 1:
            return m
        m += 1


def _transform(work: np.ndarray, inverse: bool) -> np.ndarray:
    """The FFT (or inverse) of every row of the complex array ``work``, in place where it can be."""
    if work.shape[0] >= THREADED_BATCH:
        import scipy.fft

        return (scipy.fft.ifft if inverse else scipy.fft.fft)(work, axis=1, workers=-1, overwrite_x=True)
    return (np.fft.ifft if inverse else np.fft.fft)(work, axis=1, out=work)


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
    grid and on ``N``, never on the number of profiles: a grid whose whole
    convolution fits in :data:`SINGLE_TRANSFORM` points is one block (a single
    crossing's road, about 16,000 samples: 0.68× the time of three blocks of
    8192, measured in turn), a longer one blocks of ``max(8192, 4N)`` rounded
    up to a power of two (a hundred profiles of a long road then still make
    batches that run on every core, :data:`THREADED_BATCH`).
    """

    def __init__(self, freqs: np.ndarray, dx: float, n_samples: int) -> None:
        n_waves = freqs.size
        self.freqs = freqs
        self.dx = dx
        whole = next_fast_len(n_samples + n_waves - 1)
        length = whole if whole <= SINGLE_TRANSFORM else min(max(8192, 1 << (4 * n_waves - 1).bit_length()), whole)
        self.L = length
        self.M = length - n_waves + 1
        dn = (freqs[-1] - freqs[0]) / (n_waves - 1)
        half_a = 0.5 * dx * dn  # chirp phase (cycles) is half_a * k**2
        i = np.arange(n_waves, dtype=float)
        self.chirp_in = _frac_times(half_a, i * i)  # cycles, added to each block's phases
        idx = np.arange(length)
        k = np.where(idx < self.M, idx, length - idx).astype(float)
        self.kernel = np.fft.fft(np.exp(-2j * np.pi * _frac_times(half_a, k * k)))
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
            spectrum = _transform(work, inverse=False)
            spectrum *= self.kernel
            conv = _transform(spectrum, inverse=True)[:, :count]
            conv *= self.chirp_out[:count]
            out[:, j0 : j0 + count] = conv.real
