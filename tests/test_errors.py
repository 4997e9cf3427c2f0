"""The check that keeps non-finite numbers out of every result."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from engine.errors import check_finite_result


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [0, 777, -1])
def test_a_single_non_finite_value_anywhere_is_an_error(bad, where):
    values = np.linspace(-1.0e6, 1.0e6, 2000).reshape(40, 50)
    values.flat[where] = bad
    with pytest.raises(FloatingPointError, match="run: the result contains NaN or inf"):
        check_finite_result("run", np.zeros(3), values)


def test_finite_values_whose_sum_overflows_pass_without_a_warning():
    values = np.full(10, 1.0e308)           # every value finite, their sum is not
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_finite_result("run", values, -values, np.array([np.finfo(float).max, np.finfo(float).max]))
