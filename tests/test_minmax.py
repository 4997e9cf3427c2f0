"""The compiled extremes (engine.minmax): IEEE 754-2019 maximum and minimum, so that a NaN is never hidden in an envelope."""

from __future__ import annotations

import numpy as np
from numba import njit

from engine.minmax import maximum, minimum
from engine.reducers import history_extremes


@njit(cache=False)
def _running_extremes(values, high, low):
    for p in range(values.shape[0]):
        high[p] = maximum(high[p], values[p])
        low[p] = minimum(low[p], values[p])


def test_maximum_and_minimum_of_finite_values_are_python_max_and_min():
    rng = np.random.default_rng(3)
    values, high, low = rng.normal(size=1000), rng.normal(size=1000), rng.normal(size=1000)
    expected_high = [max(h, v) for h, v in zip(high, values)]
    expected_low = [min(lo, v) for lo, v in zip(low, values)]
    _running_extremes(values, high, low)
    np.testing.assert_array_equal(high, expected_high)
    np.testing.assert_array_equal(low, expected_low)


def test_a_nan_on_either_side_propagates_and_negative_zero_is_the_smaller_zero():
    values = np.array([np.nan, 1.0, -0.0, 0.0])
    high = np.array([0.0, np.nan, 0.0, -0.0])
    low = high.copy()
    _running_extremes(values, high, low)
    assert np.isnan(high[:2]).all() and np.isnan(low[:2]).all()
    assert not np.signbit(high[2]) and np.signbit(low[2])
    assert not np.signbit(high[3]) and np.signbit(low[3])


def test_a_nan_in_a_history_reaches_its_extremes():
    values = np.linspace(-1.0, 1.0, 2 * 50 * 3).reshape(2, 50, 3)
    values[1, 20, 2] = np.nan
    high, low = np.zeros((2, 3)), np.zeros((2, 3))
    history_extremes(values, 0, high, low)
    np.testing.assert_array_equal(np.isnan(high), [[False] * 3, [False, False, True]])
    np.testing.assert_array_equal(np.isnan(low), np.isnan(high))
    np.testing.assert_array_equal(high[0], values[0].max(axis=0))
    np.testing.assert_array_equal(low[0], values[0].min(axis=0))
