"""Design requests of the wrong type are InputError; impossible ones stay DesignError."""

from __future__ import annotations

import math
import re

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
    with pytest.raises(ft.InputError, match=rf"^{name} must be a whole number( >= 1)?, got ") \
            as e:
        optimal_null_space(*args)
    assert e.value.parameter == name


def test_a_design_takes_k_as_an_integral_float_as_every_entry_point_does():
    """Audit 39 U item 4: K = 1.0 was refused by the design (and map, ftw, theory) while
    analyze, worst_case and search took it; K > r keeps its reason in the shared wording."""
    N = optimal_null_space(7, 1, 1.0)
    assert N.shape == (7, 1) and np.allclose(np.abs(N[:, 0]), 1 / np.sqrt(7))
    with pytest.raises(ft.DesignError, match=r"^max_failures must be <= 1 \(r = 1 degrees of "
                       r"redundancy: any 2 failures leave rho = 0, so no design tolerates "
                       r"them\), got 2$"):
        optimal_null_space(7, 1, 2.0)


def test_impossible_designs_are_still_design_errors_and_valid_ones_unchanged():
    with pytest.raises(ft.DesignError, match="at least 7 joints"):
        ft.design_robot(6)
    with pytest.raises(ft.DesignError):
        optimal_null_space(8, 2, 3)
    N = optimal_null_space(np.int64(7), 1, np.int64(1))
    assert np.allclose(np.abs(N), 1 / np.sqrt(7))


_LINES = ft.synthesize_jacobian(optimal_null_space(7, 1))


def test_design_functions_refuse_complex_matrices():
    # the imaginary part was dropped with a ComplexWarning: a (6, 7) Jacobian came back
    N = optimal_null_space(7, 1)
    with pytest.raises(ft.InputError, match="^the null-space matrix must be real; got complex"):
        ft.synthesize_jacobian(N + 1j)
    with pytest.raises(ft.InputError, match="^the Jacobian must be real; got complex values$"):
        ft.dh_from_jacobian(_LINES + 1j)
    with pytest.raises(ft.InputError, match="^the null space must be real; got complex"):
        ft.design_robot(7, null_space=N + 1j)


@pytest.mark.parametrize("tip", [math.nan, math.inf, -math.inf, 1e7, "1", None, True])
def test_dh_from_jacobian_checks_tip_length_as_design_robot_does(tip):
    # NaN and inf were written into the DH table (d_n = nan); "1" raised a numpy error
    message = r"^tip_length must be a finite length within \+-1e\+06 "
    with pytest.raises(ft.DesignError, match=message) as e:
        ft.dh_from_jacobian(_LINES, tip_length=tip)
    assert e.value.parameter == "tip_length"
    with pytest.raises(ft.DesignError, match=message):
        ft.design_robot(7, tip_length=tip)


def test_dh_from_jacobian_keeps_a_valid_tip_length():
    for tip in (0, 2.5, np.float32(-1.0), 10**6):
        assert ft.dh_from_jacobian(_LINES, tip_length=tip).d[-1] == float(tip)


@pytest.mark.parametrize("seed", [-1, 2.5, None, "1", True])
def test_null_space_and_synthesis_check_the_seed_as_design_robot_does(seed):
    # -1 and 2.5 raised numpy's ValueError / TypeError; None gave an unreproducible result
    message = rf"^seed must be a whole number >= 0, got {re.escape(repr(seed))}$"
    calls = [lambda: optimal_null_space(8, 2, 2, method="numerical", starts=1, seed=seed),
             lambda: optimal_null_space(7, 1, seed=seed),
             lambda: ft.synthesize_jacobian(optimal_null_space(7, 1), seed=seed),
             lambda: ft.design_robot(7, seed=seed)]
    for call in calls:
        with pytest.raises(ft.InputError, match=message) as e:
            call()
        assert e.value.parameter == "seed"


def test_a_null_space_of_many_joints_takes_no_n_by_n_projector():
    # optimal_null_space(10**6, 1) formed the (n, n) projector for the f = 1 check: a raw
    # MemoryError of 7.28 TiB; its rho are the row norms (as analyze takes them)
    n = 10**6
    N = optimal_null_space(n, 1)
    assert N.shape == (n, 1) and np.allclose(N, 1 / np.sqrt(n))
    H = optimal_null_space(200_000, 2)  # theorem 5: a pair's rho is (2/n) |sin(pi (j-i)/n)|
    pair = ft.rho_from_null_space(H, 2, np.array([[0, 50_000], [3, 100_003]]))
    assert pair == pytest.approx([1e-5 * np.sin(np.pi / 4), 1e-5], rel=1e-9)
    assert ft.rho_from_null_space(H, 1, np.array([[7]])) == pytest.approx([np.sqrt(1e-5)])


def test_a_design_too_large_for_memory_is_refused_before_any_work():
    with pytest.raises(ft.ProblemTooLarge, match=r"^a design of n = 1,000,000 joints "
                       r"realizes a \(999999, 1000000\) Jacobian .*use n <= 7,071$") as e:
        ft.design_robot(10**6, 10**6 - 1)
    assert e.value.parameter == "n" and e.value.limit == 50_000_000
