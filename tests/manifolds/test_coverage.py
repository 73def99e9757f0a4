"""The seeds' coverage: when a target gets more rounds, and the miss estimates it reports."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fault_tolerance.manifolds.coverage import (
    MIN_PER_COMPONENT,
    MIN_REGULAR,
    MISS_PROBABILITY,
    covering,
    miss_probabilities,
    thin,
)


def test_thin_targets_are_those_with_few_solutions_or_a_single_seed_component():
    assert not thin([30, 20, 14], 64)
    assert thin([30, 20, 1], 51)  # a component that one seed found: others may be missed
    assert thin([4, 3], MIN_REGULAR - 9)  # few regular solutions
    assert not thin([], 0)  # no regular solution (unreachable, or singular): no more seeds
    assert not thin([20], 20) and thin([8, 8], 16)  # two components want 35
    # eight components of 64 solutions: a ninth as large as their average (1/9 of the
    # seeds) escapes all 64 with probability (8/9)^64 = 5e-4: more seeds
    assert thin([8] * 8, 64)
    # a 7R target whose fourth component holds 4 % of 4096 seeds and none of the first 64:
    # a component of 3 says that basins that small exist (missed with probability ~e^-3)
    assert thin([54, 7, 3], 64)
    assert not thin([16] * 8, 128)


def test_covering_is_the_smallest_count_that_misses_an_average_basin_rarely():
    assert covering(0) == MIN_REGULAR and covering(1) == 20  # (1/2)^20 < 1e-6
    for c in range(1, 40):
        n = covering(c)
        assert (c / (c + 1)) ** n <= MISS_PROBABILITY < (c / (c + 1)) ** (n - 1) or (
            n == MIN_REGULAR and (c / (c + 1)) ** n <= MISS_PROBABILITY)
    assert [covering(c) for c in (2, 4, 8)] == [35, 62, 118]


def test_miss_probabilities_are_the_two_basin_models():
    # 8 components of 16 solutions: a ninth as large as their average escapes 128 with
    # (8/9)^128; one as small as the smallest (1/8 of them) with (7/8)^128
    avg, small = miss_probabilities([16] * 8)
    assert avg == pytest.approx((8 / 9) ** 128, rel=1e-12)
    assert small == pytest.approx((7 / 8) ** 128, rel=1e-12)
    assert miss_probabilities([64]) == (pytest.approx(0.5**64), 0.0)
    assert miss_probabilities([]) == (1.0, 1.0)
    # the 7R target whose fourth component escaped: both estimates small, as the rules say
    avg, small = miss_probabilities([16, 16, 27])
    assert avg < MISS_PROBABILITY and small < math.exp(-MIN_PER_COMPONENT)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 400), min_size=1, max_size=12))
def test_a_target_is_thin_where_its_estimates_exceed_the_rules(counts):
    """thin() on counts whose total is the regular solutions: exactly where the average
    estimate exceeds MISS_PROBABILITY (past MIN_REGULAR) or the smallest component holds
    fewer than MIN_PER_COMPONENT; the estimates lie in [0, 1] and fall as counts grow."""
    total = sum(counts)
    avg, small = miss_probabilities(counts)
    assert 0.0 <= avg <= 1.0 and 0.0 <= small <= 1.0
    want = total < MIN_REGULAR or avg > MISS_PROBABILITY * (1 + 1e-9) or \
        min(counts) < MIN_PER_COMPONENT
    if not math.isclose(avg, MISS_PROBABILITY, rel_tol=1e-6):
        assert thin(counts, total) == want
    more = miss_probabilities([2 * k for k in counts])
    assert more[0] <= avg and more[1] <= small + 1e-15
    assert np.isfinite(small)


@pytest.mark.slow
def test_a_result_reports_its_estimates_in_python_json_and_the_summary(run_cli):
    import fault_tolerance as ft
    from fault_tolerance.manifolds.engine import self_motion
    from tests.helpers import DATA

    arm = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    sm = self_motion(arm, [1.2, 0.5])
    counts = [c.seeds for c in sm.components]
    assert sum(counts) == sm.converged - sm.singular_seeds
    assert sm.miss_probabilities == miss_probabilities(counts)
    d = sm.to_dict()["miss_probability"]
    assert (d["average"], d["smallest"]) == sm.miss_probabilities
    code, out, err = run_cli("smm", str(DATA / "planar3r.csv"), "--task", "planar-position",
                             "--target", "1.2,0.5")
    assert code == 0, err
    total = sum(counts)
    assert (f"would have escaped all {total} solutions with probability "
            f"{sm.miss_probabilities[0]:.1g}") in out
