"""Bound (9) for every level in O(K): the log1p sum against exact binomial ratios."""

from __future__ import annotations

import importlib
import math
from fractions import Fraction

import numpy as np
import pytest

from fault_tolerance.core.analysis import bound

th = importlib.import_module("fault_tolerance.core.theory")  # the package exports a function too


def exact(n: int, r: int, f: int) -> float:
    """Oracle: sqrt(C(r, f) / C(n, f)) from exact integers."""
    return math.sqrt(Fraction(math.comb(r, f), math.comb(n, f))) if f <= r else 0.0


@pytest.mark.parametrize(("n", "m"), [(7, 6), (8, 6), (16, 6), (40, 6), (30, 1), (12, 3)])
def test_log_path_matches_the_exact_ratio_for_small_arms(monkeypatch, n, m):
    r = n - m
    monkeypatch.setattr(th, "EXACT_BOUND_JOINTS", 0)  # force the log1p path
    got = th.level_bounds(n, r, n)
    want = np.array([exact(n, r, f) for f in range(1, n + 1)])
    assert got[r:].tolist() == [0.0] * (n - r)  # f > r: full motion is lost
    np.testing.assert_allclose(got[:r], want[:r], rtol=1e-13, atol=0)
    np.testing.assert_allclose(got, [bound(n, r, f) for f in range(1, n + 1)], rtol=1e-13)


def test_large_arm_bounds_at_sampled_levels():
    n, m, K = 20_000, 6, 10_000
    got = th.level_bounds(n, n - m, K)
    assert got.shape == (K,)
    assert np.all(np.diff(got) < 0) and np.all(got > 0)  # (9) decreases with f
    for f in (1, 2, 3, 10, 1000, 5_000, K):
        assert got[f - 1] == pytest.approx(exact(n, n - m, f), rel=1e-12)


def test_theory_with_ten_thousand_levels_is_linear_work():
    rep = th.theory(20_000, 1, 10_000)  # m = 1: every level is equally fault tolerant
    assert len(rep.levels) == 10_000
    last = rep.levels[-1]
    assert last.equal_possible and last.optimum == last.bound
    assert last.bound == pytest.approx(exact(20_000, 19_999, 10_000), rel=1e-12)


def test_more_levels_than_a_report_holds_is_refused_up_front(run_cli):
    from fault_tolerance.errors import ProblemTooLarge

    with pytest.raises(ProblemTooLarge) as e:
        th.theory(10**8, 6, 5 * 10**7)
    assert e.value.count == 5 * 10**7 and e.value.limit == th.MAX_LEVELS
    code, out, err = run_cli("theory", "100000000", "--failures", "50000000")
    assert code == 2 and out == ""
    assert err.startswith("error: ") and "--failures" in err and err.count("\n") == 1
