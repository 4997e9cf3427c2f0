"""Tests of engine.road: ISO 8608 profiles, deterministic shapes, sampling, CSV input."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.signal import welch

from engine.road import (
    ROUGHNESS_CLASSES,
    RoadProfile,
    bump_profile,
    iso8608_profiles,
    load_profile_csv,
    ramp_profile,
    roughness_class,
    smooth_profile,
)

B_MEAN = 82.5e-6
B_STD = 31.05e-6


def _direct_profile(roughness, seed, index, x, *, n_waves=1000, n_min=0.01, n_max=4.0, transfer=None):
    """Reference: the spec's sum of cosines evaluated term by term at ``x``.

    ``transfer(n)`` optionally scales each wave's amplitude (moving-average check).
    """
    rc = roughness_class(roughness)
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    while True:
        gd = rng.normal(rc.gd_mean, rc.gd_std)
        if gd > 0:
            break
    phases = rng.uniform(0.0, 2.0 * np.pi, n_waves)
    n = np.linspace(n_min, n_max, n_waves)
    dn = n[1] - n[0]
    amp = np.sqrt(2.0 * gd * (n / 0.1) ** -2 * dn)
    if transfer is not None:
        amp = amp * transfer(n)
    return np.cos(2.0 * np.pi * np.outer(x, n) + phases) @ amp, gd


def _rel_err(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


# ---------------------------------------------------------------------------
# fast evaluation == direct sum
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("x_start, x_end", [(-3.0, 2.0), (147.5, 150.0)])
def test_fast_evaluation_equals_direct_cosine_sum(x_start, x_end):
    prof = iso8608_profiles("B", x_start, x_end, n_profiles=3, seed=3, average_length=0.0)
    assert prof.heights.shape == (3, prof.x.size)
    for k in range(3):
        ref, gd = _direct_profile("B", 3, k, prof.x)
        assert prof.gd_n0[k] == gd
        assert _rel_err(prof.heights[k], ref) < 1e-10


def test_block_layout_one_transform_for_a_crossing_blocks_for_a_long_road():
    """A single crossing's road (about 16,000 samples) is one transform; a road whose convolution does not fit
    in SINGLE_TRANSFORM points is evaluated in blocks, and equals the direct sum across their boundaries."""
    from engine.bluestein import SINGLE_TRANSFORM, _bluestein, next_fast_len

    crossing = iso8608_profiles("B", -114.1, 45.1, seed=3)        # the default crossing's path, 0.24 m average
    n_ext = crossing.x.size + 24                                   # the moving average's 12 extra samples each side
    plan = _bluestein(0.01, 4.0, 1000, crossing.x[1] - crossing.x[0], n_ext)
    assert plan.L == next_fast_len(n_ext + 999) <= SINGLE_TRANSFORM and plan.M >= n_ext

    long_road = iso8608_profiles("B", 0.0, 400.0, seed=3, average_length=0.0)
    plan = _bluestein(0.01, 4.0, 1000, long_road.x[1] - long_road.x[0], long_road.x.size)
    assert plan.L == 8192 and plan.M == 8192 - 999
    boundaries = np.arange(plan.M, long_road.x.size, plan.M)
    assert len(boundaries) >= 4
    rows = np.unique(np.clip((boundaries[:, None] + np.arange(-3, 3)[None, :]).ravel(), 0, long_road.x.size - 1))
    ref, _ = _direct_profile("B", 3, 0, long_road.x[rows])
    assert _rel_err(long_road.heights[0, rows], ref) < 1e-10


def test_fast_evaluation_with_other_wave_grid():
    prof = iso8608_profiles(
        "A", 10.0, 13.0, n_profiles=2, seed=9, first_index=4, average_length=0.0,
        n_waves=300, n_min=0.05, n_max=3.0, spacing=0.005,
    )
    for j in range(2):
        ref, _ = _direct_profile("A", 9, 4 + j, prof.x, n_waves=300, n_min=0.05, n_max=3.0)
        assert _rel_err(prof.heights[j], ref) < 1e-10


@pytest.mark.parametrize("average_length, m", [(0.24, 24), (0.25, 25)])
def test_moving_average_is_the_documented_centred_window(average_length, m):
    """Averaged profile == direct sum with each wave scaled by the window's transfer function.

    Even m: m+1 samples, half weight at both ends; odd m: m samples; weights sum to m.
    Checked over the whole range, so the half-window extension at both ends is verified too.
    """
    dx = 0.01
    half = m // 2
    offsets = np.arange(-half, half + 1) * dx
    weights = np.ones(offsets.size)
    if m % 2 == 0:
        weights[[0, -1]] = 0.5
    assert weights.sum() == m

    def transfer(n):
        return np.cos(2.0 * np.pi * np.outer(n, offsets)) @ weights / m

    prof = iso8608_profiles("B", -2.0, 3.0, seed=4, first_index=1, average_length=average_length)
    ref, _ = _direct_profile("B", 4, 1, prof.x, transfer=transfer)
    assert _rel_err(prof.heights[0], ref) < 1e-10
    raw = iso8608_profiles("B", -2.0, 3.0, seed=4, first_index=1, average_length=0.0)
    assert _rel_err(raw.heights[0], ref) > 1e-3  # the average does change the profile


# ---------------------------------------------------------------------------
# spectrum
# ---------------------------------------------------------------------------

BANDS = [(0.0625, 0.125), (0.125, 0.25), (0.25, 0.5), (0.5, 1.0), (1.0, 2.0)]


def _psd_check(prof: RoadProfile, gd_n0: float):
    """Band-level ratios (estimate / model) and the log-log slope over 0.05-2 cycle/m."""
    spacing = prof.x[1] - prof.x[0]
    f, pxx = welch(prof.heights, fs=1.0 / spacing, nperseg=8192, scaling="density", axis=-1)
    keep = f > 0
    f, pxx = f[keep], pxx[:, keep].mean(axis=0)
    model = gd_n0 * (f / 0.1) ** -2.0
    ratios = []
    for lo, hi in BANDS:
        band = (f >= lo) & (f < hi)
        ratios.append(pxx[band].mean() / model[band].mean())
    fit = (f >= 0.05) & (f <= 2.0)
    slope = np.polyfit(np.log10(f[fit]), np.log10(pxx[fit]), 1)[0]
    return np.array(ratios), slope


def _psd_ok(prof, gd_n0):
    ratios, slope = _psd_check(prof, gd_n0)
    return bool(np.all(np.abs(ratios - 1.0) < 0.25) and abs(slope + 2.0) < 0.15)


def test_psd_follows_iso8608_level_and_slope():
    prof = iso8608_profiles("B", 0.0, 400.0, n_profiles=4, seed=11, average_length=0.0, gd_n0=B_MEAN)
    assert np.all(prof.gd_n0 == B_MEAN)
    ratios, slope = _psd_check(prof, B_MEAN)
    assert np.all(np.abs(ratios - 1.0) < 0.25), ratios
    assert abs(slope + 2.0) < 0.15, slope
    # the check is sensitive to the level: a 4x rougher road fails it
    rough = iso8608_profiles("B", 0.0, 400.0, n_profiles=4, seed=11, average_length=0.0, gd_n0=4 * B_MEAN)
    assert not _psd_ok(rough, B_MEAN)
    assert _psd_ok(rough, 4 * B_MEAN)
    # fixed G_d keeps the phases of the random draw: same shape, scaled amplitude
    rand = iso8608_profiles("B", 0.0, 20.0, n_profiles=2, seed=11, average_length=0.0)
    fixed = iso8608_profiles("B", 0.0, 20.0, n_profiles=2, seed=11, average_length=0.0, gd_n0=B_MEAN)
    scale = np.sqrt(B_MEAN / rand.gd_n0)[:, None]
    np.testing.assert_allclose(fixed.heights, rand.heights * scale, rtol=1e-9, atol=1e-15)


def test_moving_average_attenuates_high_frequencies_like_sinc2():
    raw = iso8608_profiles("B", 0.0, 200.0, n_profiles=2, seed=2, average_length=0.0)
    avg = iso8608_profiles("B", 0.0, 200.0, n_profiles=2, seed=2)
    f, p_raw = welch(raw.heights, fs=100.0, nperseg=4096, axis=-1)
    _, p_avg = welch(avg.heights, fs=100.0, nperseg=4096, axis=-1)
    band = (f > 2.8) & (f < 3.2)
    ratio = p_avg[:, band].sum() / p_raw[:, band].sum()
    expected = np.sinc(3.0 * 0.24) ** 2  # ~0.116
    assert abs(ratio / expected - 1.0) < 0.15, (ratio, expected)
    low = (f > 0.05) & (f < 0.2)
    assert abs(p_avg[:, low].sum() / p_raw[:, low].sum() - 1.0) < 0.02


# ---------------------------------------------------------------------------
# G_d(n0) draws and classes
# ---------------------------------------------------------------------------


def test_drawn_gd_n0_follows_class_b_distribution():
    prof = iso8608_profiles("B", 0.0, 0.1, n_profiles=2000, seed=5, n_waves=2, average_length=0.0)
    gd = prof.gd_n0
    assert gd.shape == (2000,)
    assert np.all(gd > 0)
    assert abs(gd.mean() / B_MEAN - 1.0) < 0.03
    assert abs(gd.std() / B_STD - 1.0) < 0.06
    assert np.unique(gd).size == 2000


def test_class_parameters():
    assert ROUGHNESS_CLASSES == ("smooth", "A", "B", "C", "D", "E")
    a, b = roughness_class("A"), roughness_class("B")
    assert (a.gd_mean, a.gd_std) == (24e-6, 4.95e-6)
    assert (b.gd_mean, b.gd_std) == (B_MEAN, B_STD)
    for name, factor in (("C", 4.0), ("D", 16.0), ("E", 64.0)):
        rc = roughness_class(name)
        assert rc.name == name
        assert rc.gd_mean == pytest.approx(factor * B_MEAN, rel=1e-15)
        assert rc.gd_std == pytest.approx(factor * B_STD, rel=1e-15)
    assert roughness_class("b") == b
    assert roughness_class("Smooth").gd_mean == 0.0
    # rougher class -> larger profiles (same phases, larger G_d)
    pb = iso8608_profiles("B", 0.0, 5.0, seed=1, gd_n0=B_MEAN)
    pd = iso8608_profiles("D", 0.0, 5.0, seed=1, gd_n0=16 * B_MEAN)
    np.testing.assert_allclose(pd.heights, 4.0 * pb.heights, rtol=1e-9, atol=1e-15)


def test_unknown_class_message():
    with pytest.raises(ValueError) as err:
        roughness_class("F")
    assert str(err.value) == "roughness: unknown class 'F' (choose from smooth, A, B, C, D, E)"
    with pytest.raises(ValueError, match=r"roughness: unknown class 'F' \(choose from smooth, A, B, C, D, E\)"):
        iso8608_profiles("F", 0.0, 10.0)


def test_smooth_is_zero():
    prof = iso8608_profiles("smooth", -5.0, 5.0, n_profiles=3, seed=2)
    assert prof.heights.shape == (3, 1001)
    assert np.all(prof.heights == 0.0) and np.all(prof.gd_n0 == 0.0)
    single = smooth_profile(0.0, 2.0)
    assert single.n_profiles == 1 and np.all(single.heights == 0.0)
    assert single.x[0] == 0.0 and single.x[-1] == 2.0


# ---------------------------------------------------------------------------
# reproducibility
# ---------------------------------------------------------------------------


def test_same_seed_identical_different_seed_different():
    a = iso8608_profiles("C", -10.0, 10.0, n_profiles=3, seed=7)
    b = iso8608_profiles("C", -10.0, 10.0, n_profiles=3, seed=7)
    c = iso8608_profiles("C", -10.0, 10.0, n_profiles=3, seed=8)
    assert np.array_equal(a.heights, b.heights) and np.array_equal(a.gd_n0, b.gd_n0)
    assert not np.allclose(a.heights, c.heights)
    assert not np.allclose(a.heights[0], a.heights[1])  # profiles of one batch differ


def test_profile_k_alone_equals_profile_k_of_a_batch():
    """Also the two transform paths: the batch of 10 runs on scipy.fft's threads, the chunk of 3 and the
    profile alone on numpy.fft — the same pocketfft, bit for bit."""
    from engine.bluestein import THREADED_BATCH

    assert 3 < THREADED_BATCH <= 10
    batch = iso8608_profiles("B", -20.0, 180.0, n_profiles=10, seed=1)
    alone = iso8608_profiles("B", -20.0, 180.0, n_profiles=1, seed=1, first_index=7)
    chunk = iso8608_profiles("B", -20.0, 180.0, n_profiles=3, seed=1, first_index=6)
    assert np.array_equal(batch.heights[7], alone.heights[0])
    assert np.array_equal(batch.heights[6:9], chunk.heights)
    assert batch.gd_n0[7] == alone.gd_n0[0]


def test_transform_lengths_are_scipys_fast_lengths():
    import scipy.fft

    from engine.bluestein import next_fast_len

    for n in [1, 2, 13, 97, 1000, 8191, 8193, *range(20000, 20400), 123457, 2 ** 17 + 1]:
        assert next_fast_len(n) == scipy.fft.next_fast_len(n), n


def test_heights_do_not_depend_on_requested_range():
    a = iso8608_profiles("B", 0.0, 50.0, n_profiles=2, seed=3)
    b = iso8608_profiles("B", 20.0, 80.0, n_profiles=2, seed=3)
    ia = slice(2000, None)  # x = 20 .. 50 in a
    ib = slice(0, 3001)  # x = 20 .. 50 in b
    np.testing.assert_allclose(a.x[ia], b.x[ib], rtol=0, atol=1e-12)
    scale = np.abs(a.heights).max()
    np.testing.assert_allclose(a.heights[:, ia], b.heights[:, ib], rtol=0, atol=1e-12 * scale)
    assert scale > 1e-4


def test_grid_and_validation():
    prof = iso8608_profiles("A", 0.0, 1.005, seed=1)
    assert prof.x[0] == 0.0 and prof.x[-1] == 1.005
    assert prof.x.size == 102
    assert np.all(np.diff(prof.x) <= 0.01 + 1e-15)
    with pytest.raises(ValueError, match=r"^profiles: must be an integer >= 1, got 0$"):
        iso8608_profiles("B", 0.0, 10.0, n_profiles=0)
    with pytest.raises(ValueError, match=r"^x_end: "):
        iso8608_profiles("B", 10.0, 10.0)
    with pytest.raises(ValueError, match=r"^spacing: "):
        iso8608_profiles("B", 0.0, 10.0, spacing=0.0)
    with pytest.raises(ValueError, match=r"^seed: "):
        iso8608_profiles("B", 0.0, 10.0, seed=-1)
    with pytest.raises(ValueError, match=r"^seed: "):
        iso8608_profiles("B", 0.0, 10.0, seed=1.5)
    with pytest.raises(ValueError, match=r"^average_length: "):
        iso8608_profiles("B", 0.0, 10.0, average_length=-0.1)
    with pytest.raises(ValueError, match=r"^n_waves: "):
        iso8608_profiles("B", 0.0, 10.0, n_waves=1)
    with pytest.raises(ValueError, match=r"^gd_n0: "):
        iso8608_profiles("B", 0.0, 10.0, gd_n0=-1e-6)
    with pytest.raises(ValueError, match=r"^x_start: "):
        iso8608_profiles("B", float("nan"), 10.0)


# ---------------------------------------------------------------------------
# sampling
# ---------------------------------------------------------------------------


def test_sample_ramp_exact_and_slope():
    height, length, pos = 0.1, 2.0, 1.0
    ramp = ramp_profile(height, length, 0.0, 5.0, position=pos)
    assert ramp.label == "ramp 0.1 m over 2 m"
    rng = np.random.default_rng(0)
    xq = rng.uniform(0.0, 5.0, size=(3, 4))
    r, s = ramp.sample(xq)
    assert r.shape == (1, 3, 4) and s.shape == (1, 3, 4)
    np.testing.assert_allclose(r[0], height * np.clip((xq - pos) / length, 0.0, 1.0), rtol=0, atol=1e-14)
    mid = np.linspace(1.2, 2.8, 17)
    _, s_mid = ramp.sample(mid)
    np.testing.assert_allclose(s_mid[0], height / length, rtol=1e-9)
    _, s_flat = ramp.sample(np.array([0.3, 4.5]))
    np.testing.assert_allclose(s_flat[0], 0.0, atol=1e-12)
    r_end, _ = ramp.sample(np.array([0.0, 5.0]))
    np.testing.assert_allclose(r_end[0], [0.0, height], atol=1e-15)
    r_scalar, _ = ramp.sample(2.0)
    assert r_scalar.shape == (1,) and r_scalar[0] == pytest.approx(0.05, abs=1e-14)


def test_sample_out_of_range_raises():
    ramp = ramp_profile(0.1, 2.0, 0.0, 5.0)
    for bad in ([-0.5, 1.0], [1.0, 5.2]):
        with pytest.raises(ValueError) as err:
            ramp.sample(np.array(bad))
        message = str(err.value)
        assert "[0, 5] m" in message  # range covered
        assert f"{min(bad):.6g} m" in message and f"{max(bad):.6g} m" in message  # range needed
    with pytest.raises(ValueError):
        ramp.sample(np.array([np.nan]))


def test_sample_is_vectorised_over_profiles():
    prof = iso8608_profiles("B", 0.0, 10.0, n_profiles=4, seed=6)
    xq = np.random.default_rng(1).uniform(0.0, 10.0, 257)
    r, s = prof.sample(xq)
    assert r.shape == (4, 257)
    grad = np.gradient(prof.heights, prof.x, axis=1)
    for p in range(4):
        np.testing.assert_allclose(r[p], np.interp(xq, prof.x, prof.heights[p]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(s[p], np.interp(xq, prof.x, grad[p]), rtol=0, atol=1e-13)
    r_grid, s_grid = prof.sample(prof.x)
    np.testing.assert_allclose(r_grid, prof.heights, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s_grid, grad, rtol=0, atol=1e-12)


def test_select():
    prof = iso8608_profiles("B", 0.0, 2.0, n_profiles=5, seed=1)
    one = prof.select(3)
    assert one.n_profiles == 1 and np.array_equal(one.heights[0], prof.heights[3])
    assert one.gd_n0[0] == prof.gd_n0[3] and one.label == prof.label
    some = prof.select(slice(1, 4))
    assert some.n_profiles == 3 and np.array_equal(some.heights, prof.heights[1:4])
    picked = prof.select(np.array([4, 0]))
    assert np.array_equal(picked.heights, prof.heights[[4, 0]])
    with pytest.raises(ValueError):
        prof.select(7)
    with pytest.raises(ValueError):
        prof.select(slice(5, 9))


# ---------------------------------------------------------------------------
# bump
# ---------------------------------------------------------------------------


def test_bump_shape():
    bump = bump_profile(0.05, 1.0, -2.0, 4.0, position=1.0)
    assert bump.label == "bump 0.05 m x 1 m"
    x, h = bump.x, bump.heights[0]
    peak = np.argmin(np.abs(x - 1.5))
    assert h[peak] == pytest.approx(0.05, rel=1e-12)
    assert h.max() == pytest.approx(0.05, rel=1e-12)
    outside = (x < 1.0 - 1e-9) | (x > 2.0 + 1e-9)
    assert np.all(h[outside] == 0.0)
    inside = (x > 1.0 + 1e-9) & (x < 2.0 - 1e-9)
    assert np.all(h[inside] > 0.0)
    r, _ = bump.sample(np.array([1.25, 1.75]))
    np.testing.assert_allclose(r[0], [0.025, 0.025], rtol=1e-6)
    pothole = bump_profile(-0.03, 0.5, 0.0, 2.0, position=0.5)
    assert pothole.heights.min() == pytest.approx(-0.03, rel=1e-12) and pothole.heights.max() == 0.0


def test_bump_validation():
    for length in (0.0, -1.0):
        with pytest.raises(ValueError, match=r"^length: "):
            bump_profile(0.05, length, 0.0, 5.0)
    with pytest.raises(ValueError, match=r"^bump height: "):
        bump_profile(float("nan"), 1.0, 0.0, 5.0)
    for height in (1.0 + 1e-9, -2.0):                    # a road's bump or pothole, at most a metre either way
        with pytest.raises(ValueError, match=r"^bump height: .* m is more than 1 m either way"):
            bump_profile(height, 1.0, 0.0, 5.0)
    assert bump_profile(-1.0, 1.0, 0.0, 5.0).heights.min() == pytest.approx(-1.0, rel=1e-12)
    with pytest.raises(ValueError, match=r"^length: "):
        ramp_profile(0.05, 0.0, 0.0, 5.0)


# ---------------------------------------------------------------------------
# CSV
# ---------------------------------------------------------------------------


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def test_csv_round_trip_with_header(tmp_path):
    x = np.round(np.arange(0, 501) * 0.01 - 1.0, 10)
    h = 0.01 * np.sin(x)
    body = "".join(f"{float(xi)!r},{float(hi)!r}\n" for xi, hi in zip(x, h))
    path = _write(tmp_path / "road.csv", "x (m),height (m)\n" + body)
    prof = load_profile_csv(path)
    assert prof.label == "file road.csv" and prof.n_profiles == 1
    assert prof.x.size == x.size
    np.testing.assert_allclose(prof.x, x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(prof.heights[0], h, rtol=0, atol=1e-15)
    assert prof.gd_n0[0] == 0.0
    no_header = load_profile_csv(_write(tmp_path / "plain.csv", body))
    np.testing.assert_array_equal(no_header.heights, prof.heights)


def test_csv_non_uniform_is_resampled(tmp_path):
    path = _write(tmp_path / "coarse.csv", "x,height\n0,0\n0.5,0.1\n2.0,0.4\n")
    prof = load_profile_csv(str(path))
    assert prof.x[0] == 0.0 and prof.x[-1] == 2.0
    np.testing.assert_allclose(np.diff(prof.x), 0.01, rtol=1e-9)
    r, _ = prof.sample(np.array([0.25, 1.25, 2.0]))
    np.testing.assert_allclose(r[0], [0.05, 0.25, 0.4], rtol=1e-12)
    fine = load_profile_csv(_write(tmp_path / "fine.csv", "0,0\n0.005,0.001\n0.010,0.0\n1.0,0.0\n"))
    np.testing.assert_allclose(np.diff(fine.x), 0.005, rtol=1e-9)
    assert fine.heights[0, 1] == pytest.approx(0.001)


@pytest.mark.parametrize(
    "text, expected",
    [
        ("x,height\n0,0\n1,abc\n", r"line 3: expected two numbers 'x,height', got '1,abc'"),
        ("0,0\n0.5,0\n1,0\n2,0\n1.0\n", r"line 5: expected two numbers 'x,height', got '1.0'"),
        ("0,0\n1,0,5\n", r"line 2: expected two numbers"),
        ("x,h\n0,0\n1,0\n2,0\n3,0\n4,0\n3.5,0\n", r": x must be strictly increasing \(line 7\)"),
        ("0,0\n1,0\n1,0.2\n", r": x must be strictly increasing \(line 3\)"),
        ("0,0\n1,nan\n2,0\n", r"line 2: values must be finite"),
        ("x,height\n0,0\n", r": need at least 2 data rows"),
        ("", r": need at least 2 data rows"),
    ],
)
def test_csv_malformed(tmp_path, text, expected):
    path = _write(tmp_path / "bad_road.csv", text)
    with pytest.raises(ValueError) as err:
        load_profile_csv(path)
    message = str(err.value)
    assert message.startswith(f"profile: {path}")
    assert "\n" not in message
    assert re.search(expected, message), message


def test_csv_not_found(tmp_path):
    path = tmp_path / "missing.csv"
    with pytest.raises(ValueError) as err:
        load_profile_csv(path)
    assert str(err.value) == f"profile: {path}: file not found"


def test_road_profile_validates_its_arrays():
    with pytest.raises(ValueError):
        RoadProfile(np.array([0.0, 1.0, 1.0]), np.zeros((1, 3)), np.zeros(1), "x")
    with pytest.raises(ValueError):
        RoadProfile(np.array([0.0, 1.0]), np.zeros((2, 3)), np.zeros(2), "x")
    prof = RoadProfile(np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 0.0]), np.zeros(1), "tri")
    assert prof.heights.shape == (1, 3)
    with pytest.raises(ValueError):
        prof.heights[0, 0] = 1.0  # read-only


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_slope_stencil_gives_the_slopes(jitter):
    """The stencil's differences of the heights are :attr:`RoadProfile.slopes` (np.gradient), ends included,
    on a generated grid and on one with unequal steps."""
    rng = np.random.default_rng(5)
    x = np.cumsum(1.0 + jitter * rng.uniform(-1.0, 1.0, 40)) * 0.05
    road = RoadProfile(x, rng.standard_normal((3, x.size)) * 1e-3, np.zeros(3))
    assert road._equal_steps == (jitter == 0.0)
    n = x.size
    for lo, hi in ((0, n), (0, 7), (5, 19), (30, n)):
        a, b, c = road.slope_stencil(lo, hi)
        h = np.pad(road.heights, ((0, 0), (1, 1)))          # h_{-1} and h_n are multiplied by zero
        got = a * h[:, lo:hi] + b * h[:, lo + 1:hi + 1] + c * h[:, lo + 2:hi + 2]
        np.testing.assert_allclose(got, road.slopes[:, lo:hi], rtol=1e-12, atol=1e-12 * np.abs(road.slopes).max())
