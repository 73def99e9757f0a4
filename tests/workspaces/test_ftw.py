"""The failure-tolerant workspace of the planar 3R from closed forms (issue 23).

Oracles: the post-failure workspaces are annuli (sampled configurations with the joint
locked fill exactly the annulus the closed form names), the pre-failure workspace W(A)
agrees with a dense scan of the self-motion manifold (parametrized by the last link's
angle), the areas converge and agree with cell counts, widening a range never shrinks
W(A) nor enlarges the post-failure part, full circles leave no FTW, and the probability
of task completion matches a hand computation.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.workspaces.circle import partition
from fault_tolerance.workspaces.flags import closed_form_flags
from fault_tolerance.workspaces.grid import box_grid
from fault_tolerance.workspaces.limits import artificial_limits
from fault_tolerance.workspaces.planar3r import Planar3R, planar3r_of
from fault_tolerance.workspaces.polar import area_sequence, ftw_area, radial_nodes, rings
from fault_tolerance.workspaces.result import cells_measure
from tests.helpers import DATA

TWO_PI = 2 * np.pi
#: (arm, artificial limits) cases; the last one's FTW has two parts.
CASES = {
    "unequal": ((1.0, 0.8, 0.5), [[-0.6, 0.6], [0.5, 1.6], [0.6, 1.7]]),
    "equal": ((1.0, 1.0, 1.0), [[-0.32, 0.32], [-1.94, 1.94], [-1.94, 1.94]]),
    "long-last": ((0.6, 1.0, 0.9), [[-2.1, -0.4], [1.2, 3.6], [2.4, 3.7]]),
    "disconnected": ((1.0, 0.8, 0.5), [[-0.1, 0.4], [2.75, 3.25], [-0.8, 1.1]]),
}


def _lims(case):
    lengths, lim = CASES[case]
    lim = np.array(lim, dtype=float)
    return Planar3R(lengths), lim[:, 0], lim[:, 1]


def _wrap(a):
    return (np.asarray(a) + np.pi) % TWO_PI - np.pi


def manifold_scan(arm, x, lower, upper, samples=20000):
    """Configurations (K, 3) of the self-motion manifold of x, by the last link's angle."""
    l1, l2, l3 = arm.lengths
    ph = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    wx, wy = x[0] - l3 * np.cos(ph), x[1] - l3 * np.sin(ph)
    c2 = (wx * wx + wy * wy - l1 * l1 - l2 * l2) / (2 * l1 * l2)
    ok = np.abs(c2) <= 1
    out = []
    for s in (1.0, -1.0):
        q2 = s * np.arccos(np.clip(c2, -1, 1))
        q1 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        out.append(np.column_stack([q1, q2, ph - q1 - q2])[ok])
    return np.concatenate(out)


def _in_box(Q, lower, upper):
    c, h = 0.5 * (lower + upper), 0.5 * (upper - lower)
    return np.all(np.abs(_wrap(Q - c)) <= h, axis=1)


@pytest.mark.parametrize("joint", [0, 1, 2])
def test_post_failure_workspaces_are_annuli(joint):
    """Tips of configurations with joint i locked at c fill the annulus of the closed form."""
    mech = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    arm = planar3r_of(mech)
    l1, l2, l3 = arm.lengths
    rng = np.random.default_rng(joint)
    for c in rng.uniform(-np.pi, np.pi, 3):
        q = rng.uniform(-np.pi, np.pi, (4000, 3))
        q[:, joint] = c
        tip = mech.tip_positions(q)[:, :2]  # Pinocchio, not the closed form
        if joint == 0:
            centre, (lo, hi) = l1 * np.array([np.cos(c), np.sin(c)]), (abs(l2 - l3), l2 + l3)
        else:
            a, b, other = (l1, l2, l3) if joint == 1 else (l2, l3, l1)
            d = np.sqrt(a * a + b * b + 2 * a * b * np.cos(c))
            centre, (lo, hi) = np.zeros(2), (abs(d - other), d + other)
        r = np.linalg.norm(tip - centre, axis=1)
        assert r.min() >= lo - 1e-9 and r.max() <= hi + 1e-9
        assert r.min() < lo + 0.05 and r.max() > hi - 0.05  # the whole annulus is filled
        # the band Theta_i(x) of the closed form holds c exactly for the annulus' points
        x = rng.uniform(-2.3, 2.3, (400, 2))
        rho, th = np.hypot(*x.T), np.arctan2(x[:, 1], x[:, 0])
        shift, blo, bhi = arm.band(joint, rho, th)
        inside = (np.linalg.norm(x - centre, axis=1) >= lo) & \
            (np.linalg.norm(x - centre, axis=1) <= hi)
        band = (np.cos(c - shift) >= blo) & (np.cos(c - shift) <= bhi)
        assert np.array_equal(inside, band)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_pre_failure_workspace_matches_a_scan_of_the_manifold(case):
    arm, lower, upper = _lims(case)
    rng = np.random.default_rng(7)
    P = rng.uniform(-arm.reach, arm.reach, (150, 2))
    got = closed_form_flags(arm, lower, upper, P)
    for k, x in enumerate(P):
        Q = manifold_scan(arm, x, lower, upper)
        scan = bool(len(Q)) and bool(_in_box(Q, lower, upper).any())
        if got.pre[k] != scan:  # only a point within a scan step of the boundary may differ
            near = closed_form_flags(arm, lower, upper, x + 2e-3 * np.array(
                [[1, 0], [-1, 0], [0, 1], [0, -1]]))
            assert near.pre.any() and not near.pre.all(), (case, x)


@pytest.mark.slow
def test_a_point_of_the_ftw_survives_every_lock_value():
    """The FTW lies inside every post-failure workspace: the manifold scan of each FTW point
    holds every lock value of every A_i (and a configuration inside A)."""
    arm, lower, upper = _lims("unequal")
    g = np.linspace(-2.3, 2.3, 60)
    P = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    fl = closed_form_flags(arm, lower, upper, P)
    assert fl.inside.sum() >= 10
    for x in P[fl.inside][::3]:
        Q = manifold_scan(arm, x, lower, upper, 40000)
        assert _in_box(Q, lower, upper).any()
        for j in range(3):
            c = np.linspace(lower[j], upper[j], 25)
            gap = np.abs(_wrap(c[:, None] - Q[None, :, j])).min(axis=1)
            assert gap.max() < 2e-3, (x, j)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_areas_converge_and_agree_with_cell_counts(case):
    arm, lower, upper = _lims(case)
    arcs = arm.arcs(lower, upper)
    seq = area_sequence(arm, arcs, "ftw", 0.0025, levels=4)
    diffs = np.abs(np.diff([v for _, v in seq]))
    assert diffs[0] <= 1e-4 * max(seq[0][1], 1e-3)  # h = 0.0025 against 0.005
    assert diffs[0] <= diffs[-1] + 1e-12  # the changes shrink with the step
    grid = box_grid(np.array([-3.0, -3.0]), np.array([3.0, 3.0]), 0.02)
    fl = closed_form_flags(arm, lower, upper, grid.points())
    m = cells_measure(grid, fl.inside.reshape(grid.shape))
    assert m.lower <= seq[0][1] <= m.upper
    assert abs(m.value - seq[0][1]) < 0.02 * max(seq[0][1], 0.05)


@pytest.mark.slow
def test_the_disconnected_case_has_two_parts():
    from scipy import ndimage

    arm, lower, upper = _lims("disconnected")
    grid = box_grid(np.array([-2.3, -2.3]), np.array([2.3, 2.3]), 0.02)
    inside = closed_form_flags(arm, lower, upper, grid.points()).inside.reshape(grid.shape)
    labels, count = ndimage.label(inside)
    sizes = np.sort(ndimage.sum(inside, labels, range(1, count + 1)))[::-1]
    assert count >= 2 and sizes[1] > 0.3 * sizes[0]


def _post_area(arm, arcs, h=0.004):
    rho, wt = radial_nodes(arm.critical_radii(arcs), 0.0, arm.reach, h)
    rg = rings(arm, arcs, rho, wt, ("pre", "joint1", "joint2", "joint3"))
    post = rg.flags["joint1"] & rg.flags["joint2"] & rg.flags["joint3"]
    return rg.area("pre"), float(np.sum(rg.weight * rg.rho * rg.part.measure(post)))


@pytest.mark.slow
def test_widening_a_range_grows_w_and_shrinks_the_post_failure_part():
    rng = np.random.default_rng(11)
    for _ in range(12):
        arm = Planar3R(tuple(rng.uniform(0.4, 1.2, 3)))
        c = rng.uniform(-np.pi, np.pi, 3)
        w = rng.uniform(0.2, 3.0, 3)
        j = rng.integers(3)
        wider = w.copy()
        wider[j] += rng.uniform(0.05, 1.0)
        small, large = arm.arcs(c - w / 2, c + w / 2), arm.arcs(c - w / 2, c - w / 2 + wider)
        pre_s, post_s = _post_area(arm, small)
        pre_l, post_l = _post_area(arm, large)
        assert pre_l >= pre_s - 1e-9 and post_l <= post_s + 1e-9
        # and pointwise, on a lattice
        P = rng.uniform(-arm.reach, arm.reach, (2000, 2))
        a = closed_form_flags(arm, small.start, small.start + small.width, P)
        b = closed_form_flags(arm, large.start, large.start + large.width, P)
        assert not np.any(a.pre & ~b.pre)
        assert not np.any(b.post.all(axis=1) & ~a.post.all(axis=1))


@pytest.mark.parametrize("lengths", [(1.0, 1.0, 1.0), (1.0, 0.8, 0.5), (0.6, 1.0, 0.9),
                                     (0.3, 0.4, 1.5), (1.5, 0.4, 0.3)])
def test_no_artificial_limits_leave_no_ftw(lengths):
    arm = Planar3R(lengths)
    full = arm.arcs(np.full(3, -np.pi), np.full(3, np.pi))
    assert ftw_area(arm, full, 0.005) == pytest.approx(0.0, abs=1e-12)


def test_a_standby_joint_is_the_limit_of_narrowing_its_range():
    arm = Planar3R((0.5, 1.25, 1.25))
    lower = np.array([-np.pi, 1.13, -1.84])
    areas = []
    for w3 in (0.02, 0.005, 0.001, 0.0):
        upper = np.array([np.pi, 3.91, -1.84 + w3])
        areas.append(ftw_area(arm, arm.arcs(lower, upper), 0.005))
    assert areas[-1] > 5.0
    assert abs(areas[-2] - areas[-1]) < abs(areas[0] - areas[-1]) / 5


@pytest.mark.slow
def test_the_boundary_is_labelled_by_what_bounds_it():
    r = ft.ftw(str(DATA / "planar3r.csv"), "-0.6:0.6,0.5:1.6,0.6:1.7", task="planar-position")
    fr = r.boundary.fractions(r.joint_names)
    assert set(fr) == {"pre-failure", "joint1", "joint2"}
    assert sum(fr.values()) == pytest.approx(1.0)
    # each labelled point is on the boundary: the FTW flags differ within 2 mm of it
    arm = planar3r_of(ft.load(str(DATA / "planar3r.csv"), task="planar-position"))
    pts = r.boundary.points[::15]
    d = 2e-3 * np.array([[1, 0], [-1, 0], [0, 1], [0, -1], [0.7, 0.7], [-0.7, -0.7]])
    for p in pts:
        fl = closed_form_flags(arm, r.artificial[:, 0], r.artificial[:, 1], p + d)
        assert fl.inside.any() and not fl.inside.all(), p


def test_probability_of_task_completion_by_hand():
    """Equal links, one point x = (1.5, 0): Theta_1 = |c| <= acos(-1/4), Theta_2 = Theta_3 =
    |c| <= acos(-7/8); with A_1 = [-2, 2], A_2 = [0, 3], A_3 = [-1, 1] the lock fractions
    are acos(-1/4) / 2, acos(-7/8) / 3 and 1."""
    p = np.array([0.1, 0.2, 0.05])
    r = ft.ftw(str(DATA / "planar3r-equal.csv"), "-2:2,0:3,-1:1", task="planar-position",
               tasks=[[1.5, 0.0]], failure_probability=p)
    c = r.completion
    R = [np.arccos(-0.25) / 2.0, np.arccos(-0.875) / 3.0, 1.0]
    none = np.prod(1 - p)
    single = [p[i] * np.prod(np.delete(1 - p, i)) for i in range(3)]
    assert c.pre.all()
    assert c.probability == pytest.approx(none + sum(s * q for s, q in zip(single, R)),
                                          abs=1e-12)
    assert [t[2] for t in c.terms[1:]] == pytest.approx(R, abs=1e-12)
    # two failures leave a 1R arm: they complete nothing (measure zero)
    r2 = ft.ftw(str(DATA / "planar3r-equal.csv"), "-2:2,0:3,-1:1", task="planar-position",
                tasks=[[1.5, 0.0]], failure_probability=p, max_failures=2)
    assert all(t[2] == 0.0 for t in r2.completion.terms if len(t[0]) == 2)
    assert r2.completion.probability == pytest.approx(c.probability, abs=1e-12)


def test_partition_measures_a_set_exactly():
    part = partition(np.array([[0.5, 2.0, np.nan, -1.0]]))
    inside = (part.mid > 0.5) & (part.mid < 2.0)
    assert part.measure(inside)[0] == pytest.approx(1.5)
    assert part.width.sum() == pytest.approx(TWO_PI)


def test_closed_form_detection_and_offsets():
    arm = planar3r_of(ft.load(str(DATA / "planar3r-offset.csv"), task="planar-position"))
    assert arm is not None and arm.lengths == (0.6, 1.0, 0.9)
    assert planar3r_of(ft.load(str(DATA / "planar4r.csv"), task="planar-position")) is None
    assert planar3r_of(ft.load(str(DATA / "planar3r.csv"))) is None  # spatial task


def test_limits_are_checked(panda):
    with pytest.raises(InputError, match="outside its physical limits"):
        artificial_limits(panda, "0:3.5,-,-,-,-,-,-")
    with pytest.raises(InputError, match="is empty"):
        artificial_limits(panda, "0.5:0.1,-,-,-,-,-,-")
    with pytest.raises(InputError, match="7 ranges"):
        artificial_limits(panda, "0:1,0:1")
    lim = artificial_limits(panda, "0.2:0.2,-,-,-,-,-,-")  # a standby joint
    assert lim[0].tolist() == [0.2, 0.2] and lim[1].tolist() == [panda.lower[1], panda.upper[1]]
    mech = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    with pytest.raises(InputError, match="wider than a turn"):
        artificial_limits(mech, "-4:4,-,-")


def test_a_limits_file_with_a_one_sided_revolute_row_is_refused_as_self_motion_does(tmp_path):
    """Audit 39 U item 2: ftw filled the empty side from the physical turn ([-1, pi]) where
    self_motion and plan_path refuse the same file; one check (check_two_sided) for all."""
    from pathlib import Path

    from fault_tolerance.manifolds.inputs import read_limits

    mech = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    f = tmp_path / "onesided.csv"
    f.write_text("joint,lower,upper\njoint1,-1,\n")
    with pytest.raises(InputError) as ftw_error:
        artificial_limits(mech, Path(f))
    with pytest.raises(InputError) as engine_error:
        ft.self_motion(mech, [1.5, 0.5], limits=[[-1, np.inf], [-np.inf, np.inf],
                                                  [-np.inf, np.inf]], seeds=1)
    assert str(ftw_error.value) == str(engine_error.value) == (
        "revolute joint joint1 has lower limit -1 rad but no limit on the other side: on the "
        "circle of a revolute joint one side alone bounds nothing; give both sides (e.g. "
        "-3.1416 and 2) or neither")
    with pytest.raises(InputError, match="joint1 has lower limit -1 rad"):
        read_limits(mech, f)
    f.write_text("joint,lower,upper\njoint1,-1,2\njoint2,,\n")  # both sides, or neither
    assert artificial_limits(mech, Path(f)).tolist() == [[-1, 2], [-np.pi, np.pi],
                                                         [-np.pi, np.pi]]


@pytest.mark.slow
def test_a_coarse_step_that_splits_no_panel_is_halved_until_it_does():
    """At h = 0.28 m on the 2.3 m arm no panel between two cut radii was split at h or 2h:
    the three areas agreed to the last bit and the FTW read 0.283042 +- 0, outside the
    true 0.283049. h is halved until it splits a panel: the stated interval holds the
    default step's value."""
    src = str(DATA / "planar3r.csv")
    lim = "-0.6:0.6,0.5:1.6,0.6:1.7"
    fine = ft.ftw(src, lim, task="planar-position").ftw
    coarse = ft.ftw(src, lim, task="planar-position", resolution=0.28).ftw
    assert coarse.error > 0 and coarse.lower <= fine.value <= coarse.upper
    steps = [s for s, _ in coarse.sequence]
    assert steps[0] < 0.28 and steps == [steps[0] * 2**k for k in range(3)]


_PLANAR_URDF = """<?xml version="1.0"?>
<robot name="p3"><link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
<link name="tool0"/>
<joint name="j1" type="continuous"><parent link="base"/><child link="l1"/>
<origin xyz="0 0 0" rpy="0 0 0.3"/><axis xyz="0 0 1"/></joint>
<joint name="j2" type="continuous"><parent link="l1"/><child link="l2"/>
<origin xyz="1 0 0" rpy="0 0 -0.2"/><axis xyz="0 0 1"/></joint>
<joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
<origin xyz="0.8 0 0"/><axis xyz="0 0 1"/></joint>
<joint name="tip" type="fixed"><parent link="l3"/><child link="tool0"/>
<origin xyz="0.5 0 0"/></joint></robot>
"""


@pytest.mark.slow
def test_a_planar_3r_urdf_gets_the_closed_form(tmp_path):
    """A planar 3R given as a URDF (no DH table) is found by its kinematics: links and
    offsets read from the tip and the Jacobian, checked on the forward kinematics, and its
    FTW is the closed form's of the same arm (it was refused, or sent to the engine)."""
    path = tmp_path / "p3.urdf"
    path.write_text(_PLANAR_URDF)
    mech = ft.load(str(path), task="planar-position")
    arm = planar3r_of(mech)
    assert arm is not None
    np.testing.assert_allclose(arm.lengths, (1.0, 0.8, 0.5), atol=1e-12)
    np.testing.assert_allclose(arm.offsets, (0.3, -0.2, 0.0), atol=1e-12)
    table = tmp_path / "p3.csv"  # the same arm as a DH table
    table.write_text("alpha,a,theta,d\n0,1.0,0.3,0\n0,0.8,-0.2,0\n0,0.5,0,0\n")
    lim = CASES["unequal"][1]
    got = ft.ftw(mech, lim, resolution=0.05)
    want = ft.ftw(str(table), lim, task="planar-position", resolution=0.05)
    assert got.method == want.method == "closed form"
    assert got.ftw.value == pytest.approx(want.ftw.value, rel=1e-12) and got.ftw.value > 0
    # a URDF that is not a planar 3R about its base (joint 1 off the origin) is refused
    moved = tmp_path / "moved.urdf"
    moved.write_text(_PLANAR_URDF.replace('xyz="0 0 0" rpy="0 0 0.3"', 'xyz="0.1 0 0"'))
    assert planar3r_of(ft.load(str(moved), task="planar-position")) is None


@pytest.mark.slow
def test_an_empty_ftw_says_why_and_what_to_do():
    """The planar 3R with A the whole circle: joints 2 and 3 locked anywhere leave no common
    point, so the FTW is 0; the result's notes say which joints and how to get a non-empty
    one (audit 38: "0 m²" alone), and a non-empty FTW has no such note."""
    empty = ft.ftw("planar3r", task="planar-position")
    assert empty.ftw.value == 0.0
    [note] = [n for n in empty.notes if n.startswith("the FTW is empty")]
    assert "lock angle of joint2, joint3 within their artificial ranges" in note
    assert "--optimize-limits" in note
    assert "(--artificial or a --limits file; artificial= in ft.ftw)" in note  # not only one
    full = ft.ftw("planar3r", CASES["equal"][1], task="planar-position")
    assert full.ftw.value > 3.0
    assert not [n for n in full.notes if "empty" in n]


_PLANAR3R_LIMITS = [[-0.32, 0.32], [-1.94, 1.94], [-1.94, 1.94]]


def test_a_closed_form_step_too_fine_for_memory_is_refused_up_front():
    # resolution=1e-9 ran the quadrature for 43 s, then raised a raw MemoryError
    arm = ft.load("planar3r", task="planar-position")
    with pytest.raises(ft.ProblemTooLarge, match=r"^resolution 1e-09 m is finer than the "
                       r"reach / 20,000 = 0\.00015 m .*use resolution >= 0\.00015 m") as e:
        ft.ftw(arm, _PLANAR3R_LIMITS, resolution=1e-9)
    assert e.value.parameter == "resolution" and e.value.limit == 20000


def test_an_engine_lattice_too_large_is_refused_and_names_a_step_that_fits():
    from fault_tolerance.workspaces.cells import MAX_LATTICE_NODES, lattice
    from fault_tolerance.workspaces.engine_path import limits_box
    from fault_tolerance.workspaces.limits import physical_limits

    arm = ft.load("planar3r", task="planar-position")
    with pytest.raises(ft.ProblemTooLarge, match=r"^resolution 1e-09 m gives a lattice of "
                       r"about .* nodes .*more than the 4,000,000 supported") as e:
        ft.ftw(arm, _PLANAR3R_LIMITS, resolution=1e-9, method="engine")
    assert e.value.parameter == "resolution" and e.value.limit == MAX_LATTICE_NODES
    fits = float(str(e.value).rsplit(">= ", 1)[1].split()[0])
    box = limits_box(physical_limits(arm))
    grid = lattice(arm, box, fits, 2, 0)  # the suggested step fits
    assert MAX_LATTICE_NODES / 1.1 < np.prod(grid.shape) <= MAX_LATTICE_NODES


@pytest.mark.parametrize("p", [2, -0.1, [0.1, 0.1], 0.1])
def test_a_failure_probability_without_tasks_is_refused_not_ignored(p):
    # ftw returned an FTWResult for p = 2, -0.1 or the wrong count when no tasks were
    # given; search refuses probabilities its objective does not use, and so does ftw
    arm = ft.load("planar3r", task="planar-position")
    with pytest.raises(InputError, match=r"^failure_probability weighs the probability of "
                       r"task completion, which needs task points \(tasks=POINTS\)") as e:
        ft.ftw(arm, _PLANAR3R_LIMITS, resolution=0.1, failure_probability=p)
    assert e.value.parameter == "failure_probability"
