"""The compiled extremes (engine.minmax): IEEE 754-2019 maximum and minimum, so that a NaN is never hidden in an
envelope, and the finite-only ones of the study's envelope pass, whose NaNs the last step's totals show."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from numba import njit

from engine.bridge import build_bridge_model
from engine.integrators import wilson
from engine.march import profile_columns
from engine.minmax import max_of_finite, maximum, min_of_finite, minimum
from engine.presets import load_bridge, load_vehicle
from engine.reducers import history_extremes
from engine.road import iso8608_profiles
from engine.simulation import moment_envelope, path_extent


@njit(cache=False)
def _running_extremes(values, high, low):
    for p in range(values.shape[0]):
        high[p] = maximum(high[p], values[p])
        low[p] = minimum(low[p], values[p])


@njit(cache=False)
def _running_extremes_of_finite(values, high, low):
    for p in range(values.shape[0]):
        high[p] = max_of_finite(high[p], values[p])
        low[p] = min_of_finite(low[p], values[p])


@pytest.mark.parametrize("extremes", [_running_extremes, _running_extremes_of_finite])
def test_maximum_and_minimum_of_finite_values_are_python_max_and_min(extremes):
    rng = np.random.default_rng(3)
    values, high, low = rng.normal(size=1000), rng.normal(size=1000), rng.normal(size=1000)
    values[::7] = high[::7]                                            # ties too
    expected_high = [max(h, v) for h, v in zip(high, values)]
    expected_low = [min(lo, v) for lo, v in zip(low, values)]
    extremes(values, high, low)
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


def test_a_nan_in_one_step_of_a_study_crossing_is_in_its_last_totals_and_is_an_error(monkeypatch):
    """The study's envelope compares with max_of_finite, which may drop a NaN: the NaN that one road sample
    puts into one step's tyre force must still be in the march's last step, whose totals are checked."""
    model, vehicle, integrator, speed = (build_bridge_model(load_bridge("continuous-2x15")), load_vehicle("2-axle"),
                                         wilson(0.002), 20.0)
    road = iso8608_profiles("A", *path_extent(model.length, vehicle, speed, 10.0, integrator.dt), n_profiles=3, seed=1)
    heights, slopes = (column.copy() for column in profile_columns(road))
    heights[heights.shape[0] // 2, 1] = np.nan                        # one sample under the deck, profile 1 only
    with pytest.raises(FloatingPointError, match="run: the result contains NaN or inf"):
        moment_envelope(model, vehicle, speed, road, 10.0, integrator, "auto", heights=(heights, slopes))
    monkeypatch.setattr(importlib.import_module("engine.simulation"), "check_finite_result", lambda name, *arrays: None)
    envelope = moment_envelope(model, vehicle, speed, road, 10.0, integrator, "auto", heights=(heights, slopes))
    for totals in envelope.last_totals:                                # (n_nodes, padded profile columns)
        np.testing.assert_array_equal(np.isfinite(totals[:, :3]).all(axis=0), [True, False, True])
