"""The manifold engine (ft.self_motion) against exact oracles.

- A planar 3R arm on the planar-position task (m = 2, r = 1): the self-motion manifold of x
  is parametrized in closed form by phi, the absolute angle of the last link (the wrist
  w = x - l3 u(phi) must lie in the 2R annulus [|l1 - l2|, l1 + l2]); its components are the
  arcs of feasible phi (two when every phi is feasible), and the critical points have closed
  forms: rho_1 = 0 where the elbow, wrist and tip are collinear (q3 = 0 or pi), rho_2 = 0 where
  the base, wrist and tip are, rho_3 = 0 where the base, elbow and tip are.
- A planar 4R (r = 2): the range of q1 is {q1 : |x - l1 u(q1)| in the 3R annulus}.
- Spatial arms: every station reaches the target to 1e-10, every component closes, and the
  configuration the target was made from lies on a found component.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.manifolds.engine import UnreachableTarget, self_motion, self_motions
from fault_tolerance.manifolds.extremes import joint_extremes
from fault_tolerance.manifolds.result import JointRange, merge_ranges
from fault_tolerance.manifolds.torus import difference, inside_limits, wrap
from fault_tolerance.robot.task import task_coordinates, task_residuals, task_targets
from tests.helpers import DATA, ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
from oracles import (
    planar3r_components,
    planar3r_critical_values,
    planar3r_point_error,
)
from oracles import wrap_pi as _w

TWO_PI = 2 * np.pi


@pytest.fixture(scope="module")
def planar3r():
    return ft.load(str(DATA / "planar3r.csv"), task="planar-position")


def _targets(radii, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.uniform(-np.pi, np.pi, len(radii))
    return np.column_stack([np.asarray(radii) * np.cos(a), np.asarray(radii) * np.sin(a)])


# the count is 2 below 0.3, 1 up to 0.7, 2 up to 1.3 and 1 beyond: targets on both sides
RADII = [0.05, 0.2, 0.29, 0.31, 0.5, 0.69, 0.71, 1.0, 1.29, 1.31, 1.7, 2.0, 2.25]


@pytest.mark.slow
def test_planar3r_matches_the_closed_form(planar3r):
    X = _targets(RADII + list(np.random.default_rng(5).uniform(0.02, 2.28, 27)))
    for x, sm in zip(X, self_motions(planar3r, X, limits="none")):
        assert len(sm.components) == planar3r_components(x), x
        exact = planar3r_critical_values(x)
        for j in range(3):
            got = np.sort(_w([c.value for comp in sm.components for c in comp.critical
                              if c.joint == j]))
            assert got.size == exact[j].size, (x, j)
            assert np.abs(_w(got - exact[j])).max(initial=0) < 1e-9, (x, j)
        for comp in sm.components:
            assert comp.closed and comp.reason == "closed"
            assert comp.residual < 1e-10
            assert planar3r_point_error(x, comp.points) < 1e-9
            assert all(c.rho < 1e-10 for c in comp.critical)
            # a range that is not the whole circle is bounded by its critical values
            for r in comp.ranges:
                if not r.full:
                    vals = [c.value for c in comp.critical if c.joint == r.joint]
                    lo = min(vals, key=lambda v: abs(_w(v - r.lower)))
                    hi = min(vals, key=lambda v: abs(_w(v - r.upper)))
                    assert abs(_w(lo - r.lower)) < 1e-12 and abs(_w(hi - r.upper)) < 1e-12


def test_planar3r_counts_change_across_the_workspace(planar3r):
    X = _targets([0.2, 0.5, 1.0, 1.8], seed=1)
    got = [len(sm.components) for sm in self_motions(planar3r, X, limits="none")]
    assert got == [2, 1, 2, 1]


def _member(mech, x, q, comp, periodic):
    """q lies on the traced component: the corrector on its section lands on q itself."""
    d = np.linalg.norm(difference(comp.points, q, periodic), axis=1)
    k = int(np.argmin(d))
    p = q - difference(q, comp.points[k], periodic)
    t = difference(comp.points[min(k + 1, len(comp.points) - 1)], comp.points[max(k - 1, 0)],
                   periodic)
    t /= np.linalg.norm(t)
    tg = task_targets(mech, x)
    s = t @ (q - p)
    qc, _, ok, _, _ = correct(mech, tg, (p + s * t)[None], t[None], anchor=q[None])
    return bool(ok[0]) and np.linalg.norm(difference(qc[0], q, periodic)) < 1e-7


@pytest.mark.slow
@pytest.mark.parametrize("name", ["panda", "table2-7r", "xarm7", "iiwa14"])
def test_spatial_components_close_and_hold_the_seed_configuration(name):
    mech = ft.load(str(DATA / "iiwa14-dh.csv")) if name == "iiwa14" else ft.load(name)
    rng = np.random.default_rng(2)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    Q = lo + (hi - lo) * rng.uniform(0.1, 0.9, size=(3, mech.n))
    X = task_coordinates(mech, Q)
    periodic = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    for q, x, sm in zip(Q, X, self_motions(mech, X)):
        assert sm.components and all(c.closed for c in sm.components)
        assert max(c.residual for c in sm.components) < 1e-10
        for comp in sm.components:
            e, _ = task_residuals(mech, comp.points, task_targets(mech, x).take(
                np.zeros(len(comp.points), dtype=int)))
            assert np.linalg.norm(e, axis=1).max() < 1e-10
            assert all(c.rho < 1e-9 for c in comp.critical)
        assert any(_member(mech, x, q, c, periodic) for c in sm.components)


def test_critical_points_are_where_rho_i_vanishes_on_the_spatial_task():
    mech = ft.load("panda")
    q0 = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    sm = self_motion(mech, task_coordinates(mech, q0[None])[0], limits="none")
    crit = [c for comp in sm.components for c in comp.critical]
    assert crit
    # rho_i of the analysis (the kernel, an independent path) is 0 there too
    wc = ft.worst_case(mech, np.array([c.q for c in crit]))
    rho = wc.rho1[np.arange(len(crit)), [c.joint for c in crit]]
    assert np.all(rho < 1e-7)


def test_runs_inside_artificial_limits_match_bounded_extremes():
    mech = ft.load("panda")
    q0 = np.array([0.4, 0.3, -0.5, -1.2, 0.6, 1.1, -0.3])
    x = task_coordinates(mech, q0[None])[0]
    lim = np.column_stack([np.full(7, -1.5), np.full(7, 1.5)])
    sm = self_motion(mech, x, limits=lim)
    periodic = np.ones(7, dtype=bool)
    checked = 0
    for comp in sm.components:
        inside = inside_limits(comp.points, lim[:, 0], lim[:, 1], periodic).all(axis=1)
        for run in comp.runs:
            if run.start is None:
                sel = np.ones(len(comp.arc), dtype=bool)
            elif run.start <= run.end:
                sel = (comp.arc >= run.start) & (comp.arc <= run.end)
            else:
                sel = (comp.arc >= run.start) | (comp.arc <= run.end)
            st = comp.points[sel & inside]
            if len(st) < 2:
                continue
            for j in range(7):
                for d, ref in ((1.0, run.ranges[j].upper), (-1.0, run.ranges[j].lower)):
                    # from the three best stations and the two ends: an ascent reaches the
                    # local extreme it starts near; the best of them is the run's extreme
                    order = np.argsort(-d * st[:, j])
                    starts = st[np.unique(np.r_[order[:3], 0, len(st) - 1])]
                    ex = joint_extremes(mech, task_targets(mech, x).take(
                        np.zeros(len(starts), dtype=int)), starts, np.full(len(starts), j),
                        np.full(len(starts), d), lim[:, 0], lim[:, 1])
                    assert ex.certified.any()
                    vals = ex.value[ex.certified]
                    # never beyond the traced range, and the traced extreme is reached
                    assert np.all(d * _w(vals - ref) <= 1e-8)
                    assert np.abs(_w(vals - ref)).min() < 1e-8
                    checked += 1
    assert checked >= 14


@pytest.mark.slow
def test_sampled_manifold_range_of_the_first_joint_of_a_planar_4r():
    mech = ft.load(str(DATA / "planar4r-unequal.csv"), task="planar-position")
    L = np.array([1.0, 0.8, 0.6, 0.5])
    rmax = L[1:].sum()
    rmin = max(0.0, 2 * L[1:].max() - L[1:].sum())
    X = _targets([0.4, 1.2, 2.0, 2.8], seed=4)
    ph = np.linspace(-np.pi, np.pi, 721)
    for x, sm in zip(X, self_motions(mech, X, limits="none")):
        assert sm.r == 2
        got = merge_ranges([c.ranges[0] for c in sm.components], True)
        r = np.hypot(x[0] - L[0] * np.cos(ph), x[1] - L[0] * np.sin(ph))
        exact = (r >= rmin - 1e-9) & (r <= rmax + 1e-9)
        margin = np.minimum(np.abs(r - rmin), np.abs(r - rmax)) > 1e-6
        inside = np.array([any(g.contains(p, True, 1e-9) for g in got) for p in ph])
        assert np.array_equal(inside[margin], exact[margin]), x


def test_merge_ranges_on_the_circle():
    R = JointRange
    assert merge_ranges([R(0, -3.0, -2.9), R(0, 2.5, 3.5)], True) == (R(0, 2.5, 3.5),)
    got = merge_ranges([R(0, -1.0, 0.0), R(0, -0.5, 1.0), R(0, 2.0, 2.5)], True)
    assert got == (R(0, -1.0, 1.0), R(0, 2.0, 2.5))
    assert merge_ranges([R(0, 0.0, 4.0), R(0, 3.9, 6.3)], True)[0].full
    assert merge_ranges([R(0, -1.0, 0.0), R(0, -0.5, 1.0)], False) == (R(0, -1.0, 1.0),)


def test_merged_range_is_certified_only_where_every_part_is():
    R = JointRange
    sampled = R(0, -0.5, 1.0, certified=False)  # an inner approximation
    got = merge_ranges([R(0, -1.0, 0.0), sampled, R(0, 2.0, 2.5)], False)
    assert [g.certified for g in got] == [False, True]
    got = merge_ranges([R(0, -1.0, 0.0), sampled, R(0, 2.0, 2.5)], True)
    assert [(g.lower, g.upper, g.certified) for g in got] == [(-1.0, 1.0, False),
                                                              (2.0, 2.5, True)]
    # across pi: the uncertified part is merged through its copy one turn up
    got = merge_ranges([R(0, -3.0, -2.9, certified=False), R(0, 2.5, 3.5)], True)
    assert got == (R(0, 2.5, 3.5, certified=False),)
    assert merge_ranges([R(0, 0.0, 4.0, certified=False), R(0, 3.9, 6.3)], True)[0].certified


def test_merged_range_is_exact_only_where_every_part_is():
    """``exact`` (the whole range, not an inner approximation) survives a merge only where
    every merged part is exact; uncertified ends are never exact; a full circle is."""
    R = JointRange
    inner = R(0, -0.5, 1.0, exact=False)  # a sampled range: certified local extremes
    assert inner.certified and not inner.exact
    assert not R(0, 0.0, 1.0, certified=False).exact and R(0, -np.pi, np.pi, True).exact
    got = merge_ranges([R(0, -1.0, 0.0), inner, R(0, 2.0, 2.5)], False)
    assert [(g.lower, g.upper, g.certified, g.exact) for g in got] == [
        (-1.0, 1.0, True, False), (2.0, 2.5, True, True)]
    got = merge_ranges([R(0, -3.0, -2.9, exact=False), R(0, 2.5, 3.5)], True)
    assert got == (R(0, 2.5, 3.5, exact=False),)
    assert merge_ranges([inner, R(0, 0.9, 6.3)], True)[0].exact  # a full circle
    assert inner.to_dict(("j",))["exact"] is False


def test_torus_helpers():
    periodic = np.array([True, False])
    assert np.allclose(wrap(np.array([3.5, 3.5]), periodic), [3.5 - TWO_PI, 3.5])
    assert np.allclose(difference(np.array([3.1, 0.0]), np.array([-3.1, 0.0]), periodic),
                       [6.2 - TWO_PI, 0.0])
    lo, hi = np.array([2.5, -1.0]), np.array([3.5, 1.0])  # an interval across pi
    assert inside_limits(np.array([-3.0, 0.0]), lo, hi, periodic).all()
    assert not inside_limits(np.array([2.0, 0.0]), lo, hi, periodic).all()


def test_target_forms_agree():
    import pinocchio as pin

    mech = ft.load("panda")
    q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    M = mech.tip_pose(q)
    rpy = task_coordinates(mech, q[None])[0]
    quat = np.r_[M.translation, pin.Quaternion(M.rotation).coeffs()]
    for form in (rpy, quat, M.homogeneous.reshape(-1)):
        e, _ = task_residuals(mech, q[None], task_targets(mech, form))
        assert np.abs(e).max() < 1e-12


def test_bad_targets_get_clear_errors(planar3r):
    with pytest.raises(InputError, match="2 numbers: x,y"):
        self_motion(planar3r, [1.0, 2.0, 3.0])
    with pytest.raises(UnreachableTarget, match="unreachable") as err:
        self_motion(planar3r, [5.0, 0.0])
    assert err.value.distance == pytest.approx(5.0 - 2.3, abs=1e-3)
    with pytest.raises(NotRedundantError):  # planar pose of a planar 3R: r = 0
        self_motion(planar3r.with_task("planar"), [1.0, 0.5, 0.2])
    with pytest.raises(InputError, match="unit norm"):
        self_motion(ft.load("panda"), [0.3, 0.0, 0.5, 0.0, 0.0, 0.0, 2.0])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["table2-7r", "panda"])
def test_search_pose_agrees_with_the_best_along_the_manifold(name):
    """search --pose maximizes the worst case at one task point; along the traced manifold
    the same maximum is found (refined to rounding) and never lower than the search's."""
    from fault_tolerance.manifolds.best import best_along

    mech = ft.load(name)
    for q0 in (np.array([0.3, -0.2, 0.5, -1.1, -0.4, 1.2, 0.6]),
               np.array([-0.5, 0.4, 0.1, -1.5, 0.7, 0.9, -0.3])):
        x = task_coordinates(mech, q0[None])[0]
        found = ft.search(mech, pose=x, max_failures=1, starts=40, min_manipulability=0)
        sm = self_motion(mech, x)
        tg = task_targets(mech, x)
        lim = (sm.lower, sm.upper, sm.periodic)
        best = max(b.value for c in sm.components
                   if (b := best_along(mech, tg, c, 1, *lim)) is not None)
        assert best >= found.level(1).worst - 1e-9
        # the best station within the limits is below the refined maximum, within a step
        station = sm.best_levels(within_limits=True)[0][1]
        assert station.inside_limits and best - 0.05 < station.worst <= best + 1e-12
        # the search's configuration is on a component, and the local maximum along it
        # next to that configuration is the search's value
        on = [c for c in sm.components if _member(mech, x, np.asarray(found.q), c, sm.periodic)]
        assert on
        local = best_along(mech, tg, on[0], 1, *lim, near=np.asarray(found.q))
        assert local.value == pytest.approx(found.level(1).worst, abs=1e-6)


def test_singular_solutions_are_not_traced():
    """The Panda's pose at q = 0 (joints 1, 3, 5 and 7 in line) is also reached on a singular
    family of configurations of dimension 3: solutions there are not starts (tracing from
    them wandered along the family), and only the two regular components are traced."""
    mech = ft.load("panda")
    sm = self_motion(mech, task_coordinates(mech, np.zeros((1, 7)))[0])
    assert sm.singular_seeds > 0
    assert len(sm.components) == 2 and all(c.closed for c in sm.components)
    assert min(c.sigma_min.min() for c in sm.components) > 1e-3
