"""The FTW through the manifold engine against the planar 3R's closed forms (issue 23).

At task points away from the closed-form boundaries (all flags equal within 5 mm), the
engine's three conditions (in W(A); A_i inside Theta_i(x) for every joint) must equal the
closed forms', on several arms (offsets and a negative link included) and limit sets, one
of them with a disconnected FTW. Arms without closed forms (a planar 4R, r = 2; the Panda,
position task, r = 4) are checked by locking each joint at values across its range.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.workspaces.flags import closed_form_flags, engine_flags
from fault_tolerance.workspaces.limits import physical_limits
from fault_tolerance.workspaces.planar3r import planar3r_of
from fault_tolerance.workspaces.reach import locked_boxes, reachable_in_boxes
from tests.helpers import DATA

CASES = {
    "unequal": ("planar3r.csv", [[-0.6, 0.6], [0.5, 1.6], [0.6, 1.7]]),
    "equal": ("planar3r-equal.csv", [[-0.32, 0.32], [-1.94, 1.94], [-1.94, 1.94]]),
    "offsets": ("planar3r-offset.csv", [[-2.4, -0.7], [-1.74, 0.66], [-0.84, 0.46]]),
    "disconnected": ("planar3r.csv", [[-0.1, 0.4], [2.75, 3.25], [-0.8, 1.1]]),
}
_RING = 5e-3 * np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [0.7, 0.7], [-0.7, 0.7],
                         [0.7, -0.7], [-0.7, -0.7]])


def _clear_points(arm, lower, upper, count, seed):
    """Random points whose closed-form flags are the same everywhere within 5 mm."""
    rng = np.random.default_rng(seed)
    P = rng.uniform(-arm.reach, arm.reach, (6 * count, 2))
    inside = closed_form_flags(arm, lower, upper, P).inside
    # half the points from near the FTW, so that both answers are tested
    near = P[inside]
    if len(near):
        P = np.vstack([P, near[rng.integers(len(near), size=3 * count)] +
                       rng.normal(0, 0.05, (3 * count, 2))])
    keep = []
    for k, x in enumerate(P):
        fl = closed_form_flags(arm, lower, upper, np.vstack([x, x + _RING]))
        same = all((getattr(fl, f) == getattr(fl, f)[0]).all() for f in ("pre", "reachable"))
        same &= bool((fl.post == fl.post[0]).all())
        if same:
            keep.append(k)
    sel = np.array(keep)
    inside = closed_form_flags(arm, lower, upper, P[sel]).inside
    order = np.r_[np.flatnonzero(inside)[: count // 2], np.flatnonzero(~inside)[: count // 2]]
    return P[sel][order]


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_engine_matches_the_closed_forms(case):
    path, lim = CASES[case]
    mech = ft.load(str(DATA / path), task="planar-position")
    arm = planar3r_of(mech)
    lim = np.array(lim)
    P = _clear_points(arm, lim[:, 0], lim[:, 1], 60, seed=3)
    exact = closed_form_flags(arm, lim[:, 0], lim[:, 1], P)
    got = engine_flags(mech, P, lim[:, 0], lim[:, 1])
    assert exact.inside.sum() >= 10 and (~exact.inside).sum() >= 10
    for field in ("reachable", "pre"):
        bad = np.flatnonzero(getattr(got, field) != getattr(exact, field))
        assert not bad.size, (case, field, P[bad])
    bad = np.flatnonzero((got.post != exact.post).any(axis=1))
    assert not bad.size, (case, "post", P[bad], got.post[bad], exact.post[bad])


@pytest.mark.slow
@pytest.mark.parametrize("case", ["unequal", "disconnected"])
def test_engine_w_of_a_matches_the_closed_forms_at_its_boundary(case):
    """x in W(A) at points 1e-5 to 1e-3 m either side of W(A)'s closed-form boundary,
    where the runs inside A are arcs far shorter than one step (0.25 rad): the engine's
    runs alone (their crossings located between stations) give the closed forms' answer.
    (Before the crossings were located between stations, most of the points inside were
    missed: 894 of 900 for "unequal".)"""
    path, lim = CASES[case]
    mech = ft.load(str(DATA / path), task="planar-position")
    arm = planar3r_of(mech)
    lo, hi = np.array(lim)[:, 0], np.array(lim)[:, 1]
    rng = np.random.default_rng(2)
    P = rng.uniform(-arm.reach, arm.reach, (4000, 2))
    pre = closed_form_flags(arm, lo, hi, P).pre
    a = P[pre][:40]
    b = P[~pre][rng.integers((~pre).sum(), size=len(a))]
    for _ in range(30):  # bisection to the boundary between a (in W(A)) and b (not)
        m = 0.5 * (a + b)
        f = closed_form_flags(arm, lo, hi, m).pre[:, None]
        a, b = np.where(f, m, a), np.where(f, b, m)
    u = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    X = np.vstack([a - d * u for d in (1e-3, 1e-4, 1e-5)] +
                  [b + d * u for d in (1e-3, 1e-4, 1e-5)])
    exact = closed_form_flags(arm, lo, hi, X).pre
    assert exact.sum() == 3 * len(a)
    got = engine_flags(mech, X, lo, hi).pre
    bad = np.flatnonzero(got != exact)
    assert not bad.size, (case, X[bad], exact[bad])


@pytest.mark.slow
def test_engine_area_brackets_the_exact_area():
    lim = "-0.6:0.6,0.5:1.6,0.6:1.7"
    src = str(DATA / "planar3r.csv")
    exact = ft.ftw(src, lim, task="planar-position")
    cells = ft.ftw(src, lim, task="planar-position", method="engine", resolution=0.2)
    assert cells.method == "manifold engine" and exact.method == "closed form"
    assert cells.ftw.lower <= exact.ftw.value <= cells.ftw.upper
    assert cells.pre.lower <= exact.pre.value <= cells.pre.upper
    for m_cells, m_exact in zip(cells.post, exact.post):
        assert m_cells.lower <= m_exact.value <= m_cells.upper
    # the per-cell table agrees with the closed forms at its nodes, away from boundaries
    arm = planar3r_of(ft.load(src, task="planar-position"))
    pts = cells.cells.grid.points(cells.cells.evaluated)
    ring = closed_form_flags(arm, exact.artificial[:, 0], exact.artificial[:, 1],
                             (pts[:, None, :] + np.vstack([[0, 0], 5 * _RING])).reshape(-1, 2))
    inside = ring.inside.reshape(len(pts), -1)
    clear = inside.all(axis=1) | ~inside.any(axis=1)
    got = cells.cells.inside[cells.cells.evaluated]
    assert np.array_equal(got[clear], inside[clear, 0])


def _check_by_locking(mech, nodes, lower, upper, values=5):
    """Every node is reachable with each joint locked at values across its artificial range."""
    phys = physical_limits(mech)
    for i in range(mech.n):
        for c in np.linspace(lower[i], upper[i], values):
            lo, hi = locked_boxes(phys, (i,), np.full((len(nodes), 1), c))
            ok = reachable_in_boxes(mech, nodes, lo, hi, starts=24, seed=5)
            assert ok.all(), (i, c, nodes[~ok])


@pytest.mark.slow
def test_a_planar_4r_ftw_survives_locking_each_joint():
    mech = ft.load(str(DATA / "planar4r-unequal.csv"), task="planar-position")
    assert mech.r == 2
    lim = np.array([[-0.5, 0.5], [-1.0, 1.0], [-1.0, 1.0], [-1.0, 1.0]])
    res = ft.ftw(mech, lim, resolution=0.3)
    assert res.method == "manifold engine" and res.ftw.value > 0
    nodes = res.cells.grid.points(res.cells.inside)
    _check_by_locking(mech, nodes, lim[:, 0], lim[:, 1])


@pytest.mark.slow
def test_a_spatial_ftw_of_the_panda(panda):
    mech = panda.with_task("position")
    c, w = 0.5 * (mech.lower + mech.upper), mech.upper - mech.lower
    lim = np.column_stack([c - 0.25 * w, c + 0.25 * w])
    rng = np.random.default_rng(0)
    from fault_tolerance.robot.task import task_coordinates

    X = task_coordinates(mech, lim[:, 0] + (lim[:, 1] - lim[:, 0]) *
                         rng.uniform(0, 1, (40, 7))) + rng.normal(0, 0.05, (40, 3))
    fl = engine_flags(mech, X, lim[:, 0], lim[:, 1])
    assert fl.pre.sum() >= 30 and fl.inside.sum() >= 5
    _check_by_locking(mech, X[fl.inside], lim[:, 0], lim[:, 1], values=4)


@pytest.mark.slow
def test_the_engine_runs_the_same_on_dask(reuse_dask_cluster):
    src = str(DATA / "planar3r.csv")
    kw = dict(task="planar-position", method="engine", resolution=0.45)
    here = ft.ftw(src, "-0.6:0.6,0.5:1.6,0.6:1.7", **kw)
    there = ft.ftw(src, "-0.6:0.6,0.5:1.6,0.6:1.7", workers=2, **kw)
    assert np.array_equal(here.cells.inside, there.cells.inside)
    assert here.ftw == there.ftw


@pytest.mark.slow
def test_an_orientation_set_is_the_intersection():
    """A planar 4R on the planar pose task (r = 1) at theta = 0, at 0.2, and at both."""
    mech = ft.load(str(DATA / "planar4r-unequal.csv"), task="planar")
    lim = np.array([[-0.3, 0.3], [-2.0, 2.0], [-2.0, 2.0], [-1.0, 1.0]])
    kw = dict(resolution=0.4)
    one, two = ft.ftw(mech, lim, orientation=0.0, **kw), ft.ftw(mech, lim, orientation=0.2, **kw)
    both = ft.ftw(mech, lim, orientation=[[0.0], [0.2]], **kw)
    assert one.ftw.value > 0 and two.ftw.value > 0
    assert np.array_equal(both.cells.inside, one.cells.inside & two.cells.inside)
