"""Design requests of the wrong type are InputError; impossible ones stay DesignError."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.design.null_space import optimal_null_space


@pytest.mark.parametrize("n", ["abc", None, math.nan, math.inf, "7", True, 7.0, [7]])
def test_design_robot_refuses_a_joint_count_that_is_not_a_whole_number(n):
    # int("abc") leaked a ValueError, None a TypeError, inf an OverflowError, and "7" said
    # "n must be >= 7 ... got 7"
    with pytest.raises(ft.InputError, match=r"^n must be a whole number, got ") as e:
        ft.design_robot(n)
    assert e.value.parameter == "n" and repr(n) in str(e.value)


@pytest.mark.parametrize("kw, name", [(dict(m="6"), "m"), (dict(m=None), "m"),
                                      (dict(max_failures="a"), "max_failures"),
                                      (dict(max_failures=math.nan), "max_failures")])
def test_design_robot_refuses_other_counts_that_are_not_whole_numbers(kw, name):
    with pytest.raises(ft.InputError, match=rf"^{name} must be a whole number") as e:
        ft.design_robot(7, **kw)
    assert e.value.parameter == name


@pytest.mark.parametrize("args, name", [((7, 1, "a"), "max_failures"), ((7.0, 1), "n"),
                                        ((7, math.nan), "r"), ((7, True), "r")])
def test_optimal_null_space_refuses_counts_that_are_not_whole_numbers(args, name):
    with pytest.raises(ft.InputError, match=rf"^{name} must be a whole number, got ") as e:
        optimal_null_space(*args)
    assert e.value.parameter == name


def test_impossible_designs_are_still_design_errors_and_valid_ones_unchanged():
    with pytest.raises(ft.DesignError, match="at least 7 joints"):
        ft.design_robot(6)
    with pytest.raises(ft.DesignError):
        optimal_null_space(8, 2, 3)
    N = optimal_null_space(np.int64(7), 1, np.int64(1))
    assert np.allclose(np.abs(N), 1 / np.sqrt(7))
