"""The runs inside the joint limits where a joint crosses two limits within one step.

A joint monotone over a step can sweep a whole narrow range (from below it to above it),
or on the circle the whole narrow arc outside a wide range: its insideness is the same at
the two stations, yet the curve crosses two limits in between (a short run inside, or a
short excursion out). The oracle is the same component traced with a step a tenth of the
range's width, whose stations see every crossing (no step of it sweeps a range): the runs
must be the same, range for range.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.batch import compiled
from fault_tolerance.manifolds.engine import self_motion
from fault_tolerance.manifolds.runs import _double_crossings, narrow_sweep
from fault_tolerance.manifolds.torus import TWO_PI, inside_limits
from tests.helpers import DATA

PLANAR3R = DATA / "planar3r.csv"
PRR = DATA / "planar-prr.urdf"


def _window(arm: ft.Mechanism, x: np.ndarray, joint: int, kind: str, kernel: str):
    """(limits (n, 2), its window's half width, the coarse component, the fine component).

    The window is centred halfway along the segment of the unlimited component where
    ``joint`` moves the most, its half width a quarter of that move (so that step sweeps
    it); "inside": the joint's limits are the window; "outside" (a revolute joint): the
    limits are the whole circle but the window.
    """
    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    with compiled.use_kernel(kernel):
        free = self_motion(arm, x, limits="none").components[0]
        d = np.diff(free.points[:, joint])
        if arm.joint_types[joint] != "prismatic":
            d = (d + np.pi) % TWO_PI - np.pi
        k = int(np.argmax(np.abs(d)))
        assert not any(free.arc[k] <= c.arc <= free.arc[k + 1] for c in free.critical
                       if c.joint == joint)  # the joint is monotone over that step
        v0, eps = free.points[k, joint] + 0.5 * d[k], 0.25 * abs(d[k])
        limits = np.column_stack([np.full(arm.n, -np.inf), np.full(arm.n, np.inf)])
        limits[joint] = (v0 - eps, v0 + eps) if kind == "inside" else \
            (v0 + eps, v0 + TWO_PI - eps)
        coarse = self_motion(arm, x, limits=limits).components[0]
        fine = self_motion(arm, x, limits=limits, step=0.2 * eps).components[0]
    per = np.array([t != "prismatic" for t in arm.joint_types])
    ins = inside_limits(coarse.points, limits[:, 0], limits[:, 1], per)[:, joint]
    assert ins[k] == ins[k + 1]  # the coarse stations alone see no crossing on that step
    assert np.abs(np.diff(fine.points[:, joint])).max() < eps  # the fine ones see them all
    return limits, eps, coarse, fine


def _same_runs(coarse, fine, joint: int, limits: np.ndarray) -> None:
    """The runs of the two traces of one component agree: count, limits and ranges."""
    assert coarse.runs and len(coarse.runs) == len(fine.runs)

    def key(run):
        return (run.start_limit, run.end_limit, tuple(round(r.lower, 6) for r in run.ranges))

    for a, b in zip(sorted(coarse.runs, key=key), sorted(fine.runs, key=key)):
        assert {a.start_limit, a.end_limit} == {b.start_limit, b.end_limit}
        assert {a.start_limit[0], a.end_limit[0]} == {joint}
        assert abs(a.length - b.length) < 1e-3 * max(b.length, 1e-2)  # chords against arcs
        for ra, rb in zip(a.ranges, b.ranges):
            assert ra.full == rb.full
            if not ra.full:
                assert abs(ra.lower - rb.lower) < 1e-8 and abs(ra.upper - rb.upper) < 1e-8


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_narrow_range_swept_within_one_step_is_a_run(kernel):
    """A revolute joint whose range is narrower than one step's move: every pass through it
    is a run from one limit to the other, the range of the joint over it the whole range."""
    arm = ft.load(str(PLANAR3R), task="planar-position")
    limits, eps, coarse, fine = _window(arm, np.array([1.2, 0.7]), 0, "inside", kernel)
    _same_runs(coarse, fine, 0, limits)
    for run in coarse.runs:
        assert {run.start_limit, run.end_limit} == {(0, "lower"), (0, "upper")}
        assert abs(run.ranges[0].lower - limits[0, 0]) < 1e-9
        assert abs(run.ranges[0].upper - limits[0, 1]) < 1e-9


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_narrow_arc_outside_crossed_within_one_step_cuts_the_run(kernel):
    """On the circle: limits that hold all but a narrow arc, crossed within one step
    (every station inside): the closed component is cut there into runs, not one."""
    arm = ft.load(str(PLANAR3R), task="planar-position")
    limits, eps, coarse, fine = _window(arm, np.array([1.2, 0.7]), 0, "outside", kernel)
    assert len(coarse.runs) >= 1 and all(r.start_limit is not None for r in coarse.runs)
    _same_runs(coarse, fine, 0, limits)
    assert sum(r.length for r in coarse.runs) < coarse.length - 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_narrow_range_of_a_prismatic_joint_swept_within_one_step(kernel):
    """The same on a line (a prismatic joint, metres): the crossings of both limits."""
    arm = ft.load(str(PRR), task="planar-position")
    limits, eps, coarse, fine = _window(arm, np.array([0.3, 0.6]), 0, "inside", kernel)
    _same_runs(coarse, fine, 0, limits)
    for run in coarse.runs:
        assert abs(run.ranges[0].lower - limits[0, 0]) < 1e-9
        assert abs(run.ranges[0].upper - limits[0, 1]) < 1e-9


def test_double_crossings_and_narrow_sweeps():
    """The split point is halfway between the two limits crossed, and the event's other
    zero v + W (and v + W - 2 pi on the circle) lies outside the sweep."""
    assert _double_crossings(0.0, 1.0, 0.2, 0.4, False) == pytest.approx((0.3, 1.7))
    assert _double_crossings(1.0, 0.0, 0.2, 0.4, False)[0] == pytest.approx(0.3)
    assert _double_crossings(0.0, 1.0, 0.2, 1.4, False) is None  # one limit crossed
    assert _double_crossings(0.0, 1.0, -1.0, 2.0, False) is None  # none
    # on the circle: the narrow arc outside [-3.1, 3.1] crossed from 3.0 to -3.0 (wrapping)
    v, w = _double_crossings(3.0, -3.0, -3.1, 3.1, True)
    assert (v - np.pi + np.pi) % TWO_PI - np.pi == pytest.approx(0.0, abs=1e-12)
    s0, s1 = 3.0, 3.0 + (TWO_PI - 6.0)
    assert v + w > s1 and v + w - TWO_PI < s0
    v, _ = _double_crossings(2.0, 2.2, 2.05 + TWO_PI, 2.1 + TWO_PI, True)  # a sheet apart
    assert v == pytest.approx(2.075)
    lo, hi = np.array([-1.0, 0.0, -3.0, -np.inf]), np.array([1.0, 6.0, 3.0, 1.0])
    np.testing.assert_allclose(narrow_sweep(lo, hi, np.array([False, True, True, True])),
                               [2.0, TWO_PI - 6.0, TWO_PI - 6.0, np.inf])


#: A Panda pose whose second component winds once in joint 5 (index 4) and has a run from
#: joint 1's lower limit, through the component's start, to joint 5's lower limit 7.2 rad
#: of arc later.
_WINDING_PANDA = [0.4098946330540406, -0.26745951263029316, 0.6016653289052364,
                  2.9689366212530373, -0.2366978337342163, -0.981466813736342]


@pytest.mark.slow
def test_the_ranges_of_a_run_through_the_start_of_a_winding_component():
    """Each run's joint ranges lie within the limits, and equal those of a trace with a
    step of 0.02 to rounding. (The run's end was moved to the sheet after the start only
    when it was nearer the first station than the last; ending far along the component, it
    was not, and joint 5's range was that of the run's complement.)"""
    panda = ft.load("panda")
    coarse = self_motion(panda, _WINDING_PANDA)
    fine = self_motion(panda, _WINDING_PANDA, step=0.02)
    comp = coarse.components[1]
    assert comp.closed and comp.ranges[4].full and not any(c.joint == 4 for c in comp.critical)
    through = [r for r in comp.runs if r.end < r.start]  # through the start
    assert through and through[0].end_limit == (4, "lower")
    assert through[0].ranges[4].lower == pytest.approx(panda.lower[4], abs=1e-9)
    for sm in (coarse, fine):
        for c in sm.components:
            for run in c.runs:
                for j, r in enumerate(run.ranges):
                    assert not r.full
                    lo = r.lower + TWO_PI * np.round((panda.lower[j] - r.lower) / TWO_PI)
                    if lo < panda.lower[j] - 1e-9:
                        lo += TWO_PI  # on the limits' sheet
                    assert lo >= panda.lower[j] - 1e-9 and lo + r.width <= panda.upper[j] + 1e-9
    for j in range(panda.n):
        for a, b in zip(coarse.joint_range(j, True), fine.joint_range(j, True)):
            assert abs(a.lower - b.lower) < 1e-8 and abs(a.upper - b.upper) < 1e-8
