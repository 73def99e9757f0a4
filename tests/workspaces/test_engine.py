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
from fault_tolerance.workspaces.reach import locked_boxes, reachable_in_boxes, solve_in_boxes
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


def _planar_links(mech):
    """(base (2,), link vectors (n, 2)) at q = 0 of a planar arm of revolute +z joints, read
    off its forward kinematics (joint k's centre: midway between the tips at q_k = 0, pi)."""
    def tip(q):
        return mech.tip_pose(np.asarray(q, float)).translation[:2]

    n, t0 = mech.n, tip(np.zeros(mech.n))
    centres = np.array([0.5 * (t0 + tip(np.pi * np.eye(n)[k])) for k in range(n)])
    links = np.diff(np.vstack([centres, t0]), axis=0)
    q = np.random.default_rng(0).uniform(-3, 3, (5, n))
    angle = np.cumsum(q, axis=1)
    rot = np.stack([np.stack([np.cos(angle), -np.sin(angle)], -1),
                    np.stack([np.sin(angle), np.cos(angle)], -1)], -2)  # (5, n, 2, 2)
    model = centres[0] + np.einsum("skij,kj->si", rot, links)
    assert np.allclose(model, [tip(qq) for qq in q], atol=1e-12)
    return centres[0], links


def _locked_reach_oracle(mech, points, lower, upper, values=201):
    """(P, n) every lock of joint i across [lower_i, upper_i] leaves the point reachable, for
    an unlimited planar arm: with joint i locked at c the rest is a 3-link chain (joint 1:
    from the rotated first link's end; joint i > 1: links i-1 and i one rigid link), whose
    reach about its base is the annulus [max(0, 2 max L - sum L), sum L]."""
    base, v = _planar_links(mech)
    n, out = mech.n, np.ones((len(points), mech.n), dtype=bool)
    for i in range(n):
        for c in np.linspace(lower[i], upper[i], values):
            rot = np.array([[np.cos(c), -np.sin(c)], [np.sin(c), np.cos(c)]])
            L = list(np.linalg.norm(v, axis=1))
            if i == 0:
                start, L = base + rot @ v[0], L[1:]
            else:
                start, L[i - 1] = base, float(np.linalg.norm(v[i - 1] + rot @ v[i]))
                del L[i]
            d = np.linalg.norm(points - start, axis=1)
            out[:, i] &= (d >= max(0.0, 2 * max(L) - sum(L)) - 1e-12) & (d <= sum(L) + 1e-12)
    return out


_R2_LIMITS = np.array([[-0.8, 0.8]] * 4)


def test_r2_flags_test_every_joint_on_its_own():
    """planar4r, r = 2, A_i = [-0.8, 0.8]: at points where joint 4 (or joints 1 and 4)
    cannot lock everywhere in A_i, the other joints' flags are still their own answers
    (against locked closed-form reach). Before, a joint with an unreachable end left every
    flag False there: (3.0, 0.3) read (False, False, False, False), not (T, T, T, F)."""
    mech = ft.load("planar4r", task="planar-position")
    X = np.array([[3.0, 0.3], [-1.5, 2.1], [-1.8, 1.5], [-1.5, 0.6], [1.5, 2.4]])
    exact = _locked_reach_oracle(mech, X, _R2_LIMITS[:, 0], _R2_LIMITS[:, 1])
    assert exact.tolist() == [[True, True, True, False], [False, True, True, False],
                              [False, True, True, True], [True] * 4, [True, True, True, False]]
    got = engine_flags(mech, X, _R2_LIMITS[:, 0], _R2_LIMITS[:, 1])
    assert got.pre.all()
    assert np.array_equal(got.post, exact)
    assert got.inside.tolist() == [False, False, False, True, False]


@pytest.mark.slow
def test_r2_post_failure_parts_and_boundary_against_locked_reach():
    """The per-joint post-failure parts of planar4r (r = 2) are the oracle's at every node
    in W(A) (176, 225, 225 and 131 cells of 0.09 m²; before: 125 each, the FTW's), the FTW
    has 127 cells (125 before the face-aware box steps of manifolds/ik.py found 5 more
    nodes of W(A), 227), and joint 4, which fails at more of the FTW's outer
    neighbours, bounds more of it than joint 1 (before: joint 1 54 %, joint 4 none)."""
    mech = ft.load("planar4r", task="planar-position")
    res = ft.ftw(mech, _R2_LIMITS, resolution=0.3)
    cells = res.cells
    pre = cells.pre & cells.evaluated
    exact = _locked_reach_oracle(mech, cells.grid.points(pre), _R2_LIMITS[:, 0],
                                 _R2_LIMITS[:, 1])
    assert np.array_equal(cells.post[pre], exact)
    assert exact.sum(axis=0).tolist() == [176, 225, 225, 131]
    assert [m.value for m in res.post] == pytest.approx([15.84, 20.25, 20.25, 11.79])
    assert int(cells.inside.sum()) == 127 and res.ftw.value == pytest.approx(11.43)
    assert res.pre.value == pytest.approx(20.43)
    # the seeds of --seeds are the sampled manifolds'; W(A) and the ends take 12 starts
    assert res.notes[0].endswith("(W(A) and the locked ends by inverse kinematics from "
                                 "12 starts per node, 32 seeds for the sampled manifolds)")
    fr = res.boundary.fractions(res.joint_names)
    assert set(fr) == {"pre-failure", "joint1", "joint4"}
    assert fr["joint4"] > fr["joint1"] > 0.1 and sum(fr.values()) == pytest.approx(1.0)


def test_a_cells_boundary_names_every_joint_that_fails_next_to_it():
    """A 1 x 4 row: FTW, FTW, a node where joints 2 and 3 fail, a node outside W(A). The
    second node is labelled by joints 2 and 3 (before: joint 1, the first False flag), the
    first by the lattice's edge (pre-failure)."""
    from fault_tolerance.workspaces.engine_path import cells_boundary
    from fault_tolerance.workspaces.grid import Grid
    from fault_tolerance.workspaces.result import Cells

    grid = Grid(step=0.5, first=np.array([0, 0]), shape=(4, 1))
    post = np.ones((4, 1, 3), dtype=bool)
    post[2, 0] = [True, False, False]
    pre = np.array([[True], [True], [True], [False]])
    cells = Cells(grid=grid, evaluated=np.ones((4, 1), bool), reachable=pre.copy(), pre=pre,
                  post=post)
    b = cells_boundary(cells)
    assert b.points.tolist() == [[0.0, 0.0], [0.5, 0.0], [0.5, 0.0]]
    assert b.bound.tolist() == [0, 2, 3]
    assert b.fractions(("j1", "j2", "j3")) == pytest.approx(
        {"pre-failure": 1 / 3, "j2": 1 / 3, "j3": 1 / 3})


_FACE_LIMITS = np.array([[-0.5, 0.5], [0.3, 1.2], [0.3, 1.2], [0.3, 1.2]])


def test_w_of_a_holds_the_tips_of_configurations_on_the_faces_of_a():
    """planar4r (r = 2): the tip of a configuration inside A with two joints on their
    artificial limits is in W(A). Before, the box-clipped steps approached such solutions
    linearly and stopped short (residuals 3e-8 to 8e-5 against 1e-9): 14 of these 400 tips
    were missed, among them the lattice nodes (0.2, 1.4) and (1.2, -0.6) of ``ftw
    --resolution 0.2`` (reached at q = (0.5, 1.1752, 1.0491, 1.1989) and
    (-0.5, 0.4703, 1.1942, 0.4173))."""
    from fault_tolerance.robot.task import task_coordinates

    mech = ft.load("planar4r", task="planar-position")
    lo, hi = _FACE_LIMITS[:, 0], _FACE_LIMITS[:, 1]
    rng = np.random.default_rng(3)
    q = lo + rng.uniform(0, 1, (400, 4)) * (hi - lo)
    for k in range(len(q)):
        j = rng.choice(4, 2, replace=False)
        q[k, j] = _FACE_LIMITS[j, rng.integers(0, 2, 2)]
    lattice = np.array([[0.5, 1.17517314, 1.04910743, 1.19885314],
                        [-0.5, 0.47025881, 1.19422999, 0.41725346]])
    X = task_coordinates(mech, np.vstack([q, lattice]))
    assert np.allclose(X[-2:], [[0.2, 1.4], [1.2, -0.6]], atol=1e-7)
    assert engine_flags(mech, X, lo, hi, sampled=False).pre.all()
    # the solutions found lie in A and reach the tips
    sols, ok = solve_in_boxes(mech, X, np.tile(lo, (len(X), 1)), np.tile(hi, (len(X), 1)))
    best = sols[np.arange(len(X)), np.argmax(ok, axis=1)]
    assert ok.any(axis=1).all() and np.all(best >= lo) and np.all(best <= hi)
    assert np.abs(task_coordinates(mech, best) - X).max() < 1e-8
