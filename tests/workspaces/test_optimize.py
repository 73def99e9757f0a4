"""Optimized artificial limits and designs of the planar 3R; locked joints (issue 23)."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.workspaces.flags import closed_form_flags
from fault_tolerance.workspaces.planar3r import Planar3R
from fault_tolerance.workspaces.polar import ftw_area
from fault_tolerance.workspaces.search import pattern_search

#: The best FTW area of the equal-link arm (benchmarks/bench_ftw.py, 12 starts).
EQUAL_LINK_BEST = 3.5621


def test_pattern_search_follows_a_diagonal_ridge():
    """Every coordinate move from a point of the ridge x = y is uphill; the diagonal is not."""
    def f(x):
        return 3 * abs(x[0] - x[1]) + (x[0] + x[1] - 2) ** 2

    x, fx, _ = pattern_search(f, np.array([0.3, 0.3]), 0.1, 1e-7)
    assert fx < 1e-10 and np.allclose(x, [1.0, 1.0], atol=1e-6)
    x, fx, _ = pattern_search(f, np.array([0.3, 0.3]), 0.1, 1e-7, diagonals=False)
    assert fx > 0.1  # the coordinate directions alone stall on the ridge


@pytest.mark.slow
def test_optimized_limits_of_the_equal_link_arm():
    res = ft.ftw("planar3r", task="planar-position", optimize_limits=True, starts=1)
    opt = res.optimization
    best = opt.optima[0]
    assert best.value == pytest.approx(res.ftw.value, abs=1e-4)
    assert best.value == pytest.approx(EQUAL_LINK_BEST, abs=2e-3)
    lim = best.limits
    # symmetric about 0, joints 2 and 3 alike (the ridge where both bound the annulus)
    assert np.allclose(lim[:, 0], -lim[:, 1], atol=5e-3)
    assert lim[1] == pytest.approx(lim[2], abs=5e-3)
    # a local optimum: nudging any end loses area
    arm = Planar3R((1.0, 1.0, 1.0))
    for j in range(3):
        for k, d in ((0, -0.02), (1, 0.02), (0, 0.02), (1, -0.02)):
            moved = lim.copy()
            moved[j, k] += d
            area = ftw_area(arm, arm.arcs(moved[:, 0], moved[:, 1]), 0.005)
            assert area <= best.value + 1e-4, (j, k, d)


@pytest.mark.slow
def test_optimized_limits_for_a_task_set():
    tasks = np.array([[1.2, 0.3], [1.5, -0.2], [0.9, 0.9]])
    p = [0.02, 0.05, 0.05]
    opt = ft.ftw("planar3r", task="planar-position", optimize_limits=True, starts=1,
                 tasks=tasks, failure_probability=p)
    ref = ft.ftw("planar3r", "-0.32:0.32,-1.94:1.94,-1.94:1.94", task="planar-position",
                 tasks=tasks, failure_probability=p)
    assert opt.optimization.objective == "probability"
    assert opt.completion.pre.all()
    assert opt.completion.probability >= ref.completion.probability - 1e-12
    assert opt.completion.probability == pytest.approx(opt.optimization.optima[0].value)


@pytest.mark.slow
def test_a_standby_design_more_than_doubles_the_area():
    # standby=2: joint3 (0-based column index, the library rule)
    res = ft.ftw("planar3r", task="planar-position", design=True, standby=2, starts=1)
    best = res.optimization.optima[0]
    assert sum(best.lengths) == pytest.approx(3.0, abs=1e-9)
    assert best.limits[2, 0] == best.limits[2, 1]  # joint 3 held still
    assert best.value > 2 * EQUAL_LINK_BEST
    assert res.ftw.value == pytest.approx(best.value, abs=1e-3)
    assert "designed" in res.robot


@pytest.mark.slow
def test_the_workspace_after_a_lock_is_the_annulus():
    res = ft.ftw("planar3r", "-0.32:0.32,-1.94:1.94,-1.94:1.94", task="planar-position",
                 locked="joint2=0.5", max_failures=2)
    d = abs(1 + np.exp(0.5j))
    exact = np.pi * ((d + 1) ** 2 - (d - 1) ** 2)
    m = res.locked.measure
    assert m.lower <= exact <= m.upper and abs(m.value - exact) < 0.01 * exact
    assert res.multi.measure.value == 0.0 and "no redundancy" in res.multi.note
    # the locked workspace holds the FTW (every FTW node survives joint 2 at 0.5)
    assert not np.any(res.cells.inside & ~res.locked.reachable)


def test_bad_optimization_requests():
    with pytest.raises(InputError, match="standby: unknown joint .joint9."):
        ft.ftw("planar3r", task="planar-position", design=True, standby="joint9")
    with pytest.raises(InputError, match="locked joint"):
        ft.ftw("planar3r", task="planar-position", locked="joint7=0.1")
    with pytest.raises(InputError, match="a design maximizes the FTW area"):
        ft.ftw("planar3r", task="planar-position", design=True, tasks=[[1.0, 0.0]])


def test_closed_form_flags_at_the_optimum_are_symmetric():
    """Mirroring every link angle mirrors the FTW: the optimum's FTW is symmetric about x."""
    arm = Planar3R((1.0, 1.0, 1.0))
    lower = np.array([-0.3178, -1.9431, -1.9431])
    P = np.random.default_rng(1).uniform(-3, 3, (400, 2))
    a = closed_form_flags(arm, lower, -lower, P)
    b = closed_form_flags(arm, lower, -lower, P * [1, -1])
    assert np.array_equal(a.inside, b.inside)


@pytest.mark.slow
def test_integer_joints_are_0_based_columns_as_everywhere_in_the_library():
    """Audit 39 U item 6: ftw's standby=1 and locked={1: ...} were joint1 (1-based) where
    analyze(exclude=[1]), view(failed=[1]) and plan_path(fail=(1, ...)) mean joint2."""
    from fault_tolerance.core.validate import check_exclude
    from fault_tolerance.workspaces.locked import parse_locked
    from fault_tolerance.workspaces.optimize import standby_joint

    m = ft.load("planar3r", task="planar-position")
    assert standby_joint(m, 1) == 1 == check_exclude([1], m.joint_names)[0]
    assert standby_joint(m, np.int64(0)) == 0 and standby_joint(m, "joint3") == 2
    joints, values = parse_locked(m, {1: 0.5, "joint3": -0.25})
    assert joints == (1, 2) and values.tolist() == [0.5, -0.25]
    assert parse_locked(m, "joint1=0.5")[0] == (0,)
    with pytest.raises(InputError, match=r"standby takes joint names or column indices in "
                       r"0\.\.2, got 3"):
        standby_joint(m, 3)
    with pytest.raises(InputError, match=r"locked joint 3 is not a joint \(joint1, joint2, "
                       r"joint3, or a column index 0\.\.2\)"):
        parse_locked(m, {3: 0.5})
    for text in ("1=0.5", {"1": 0.5}):  # text is a name: numbers are the command line's
        with pytest.raises(InputError, match="locked joint '1' is not a joint"):
            parse_locked(m, text)
