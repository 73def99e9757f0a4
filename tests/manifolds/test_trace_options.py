"""The engine's seeds, step and seed are checked; an open curve's ranges are not certified.

Stop 35's audit: ``seeds=0`` leaked numpy's reshape error, ``step=0`` returned 13 "certified"
components of 100,001 identical stations, ``step=nan`` never returned, and a curve whose
tracing stopped at the step cap had "certified" ranges that were only the traced part's.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft

ARM = ft.load("planar3r", task="planar-position")
TARGET = [1.5, 0.5]


@pytest.mark.parametrize("kw,name", [
    ({"seeds": 0}, "seeds"), ({"seeds": -1}, "seeds"), ({"seeds": 2.5}, "seeds"),
    ({"step": 0.0}, "step"), ({"step": -0.1}, "step"), ({"step": float("nan")}, "step"),
    ({"step": float("inf")}, "step"), ({"seed": -1}, "seed"), ({"max_failures": 0},
                                                               "max_failures"),
])
def test_bad_engine_options_are_input_errors(kw: dict, name: str) -> None:
    with pytest.raises(ft.InputError, match=name) as err:
        ft.self_motion(ARM, TARGET, **kw)
    assert err.value.parameter == name


def test_more_seeds_than_supported_are_too_large() -> None:
    """Stop 40's audit: 2^30 seeds reached the Sobol sampler's ValueError."""
    from fault_tolerance.manifolds.inputs import MAX_SEEDS, check_seeds

    assert check_seeds(MAX_SEEDS, 0) == (MAX_SEEDS, 0)
    with pytest.raises(ft.ProblemTooLarge, match="seeds = 1,048,577 is more than") as err:
        ft.self_motion(ARM, TARGET, seeds=MAX_SEEDS + 1)
    assert (err.value.parameter, err.value.count, err.value.limit) == (
        "seeds", MAX_SEEDS + 1, MAX_SEEDS)


@pytest.mark.slow
def test_a_curve_stopped_by_the_step_cap_has_uncertified_ranges() -> None:
    whole = ft.self_motion(ARM, TARGET)
    (comp,) = whole.components
    assert comp.closed and all(r.certified for r in comp.ranges)
    # 100,000 steps of 1e-4 rad cover 10 rad of a 17.5 rad curve
    short = ft.self_motion(ARM, TARGET, step=1e-4, seeds=4)
    part = short.components[0]
    assert not part.closed and part.reason == "steps"
    assert part.length == pytest.approx(10.0, rel=1e-6) and part.length < comp.length
    assert not any(r.certified for r in part.ranges if not r.full)
    # the traced part's range lies inside the component's, short of it in some joint
    inner = [(r.lower >= w.lower - 1e-9 and r.upper <= w.upper + 1e-9) for r, w in
             zip(part.ranges, comp.ranges, strict=True) if not w.full]
    assert all(inner)
    assert max(w.width - r.width for r, w in zip(part.ranges, comp.ranges, strict=True)) > 0.5
    assert not np.isnan(part.points).any()
    # stop 37's audit: the target's merged ranges said "certified" over uncertified parts,
    # and the count did not say its components were open (pieces of one curve counted apart)
    assert whole.open_components == 0 and whole.to_dict()["open"] == 0
    assert short.open_components == len(short.components) == short.to_dict()["open"]
    assert not any(r.certified for j in range(3) for r in short.joint_range(j, False)
                   if not r.full)
    assert all(r.certified for j in range(3) for r in whole.joint_range(j, False))


def test_joints_held_by_a_branch_through_singular_points_are_stationary() -> None:
    """Target (1, 0) of the unit planar 3R: the branches q2 = pi and q1 = 0, q3 = pi cross
    the regular one at singular points, where the tangent is undefined."""
    sm = ft.self_motion(ARM, [1.0, 0.0])
    assert len(sm.components) == 3
    held = sorted(tuple(c.stationary) for c in sm.components)
    assert held == [(), (0, 2), (1,)]
    for c in sm.components:
        assert c.singular  # each passes the crossings
        assert all(p.rho <= 1e-9 for p in c.critical)
        assert not any(p.joint in c.stationary for p in c.critical)
        for j in c.stationary:
            assert c.ranges[j].width <= 1e-8


@pytest.mark.slow
def test_an_unreachable_target_says_its_row_across_passes() -> None:
    # the row among the call's targets, past the first pass of TARGET_CHUNK (256) targets:
    # smm --targets names the file's line from it
    X = np.tile(TARGET, (300, 1))
    X[270] = [5.0, 5.0]
    with pytest.raises(ft.UnreachableTarget) as err:
        ft.self_motions(ARM, X, seeds=8)
    assert err.value.index == 270 and "(5,5)" in str(err.value)
