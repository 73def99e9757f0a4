"""The configuration search: the paper's optima from random starts, limits, poses, errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.configsearch import null_space_shape
from fault_tolerance.configsearch.evaluator import Evaluator
from fault_tolerance.configsearch.floor import DexterityFloor
from fault_tolerance.configsearch.objective import RhoObjective
from fault_tolerance.configsearch.problem import SearchProblem
from fault_tolerance.io.documents import to_json
from fault_tolerance.optimize import select
from fault_tolerance.robot.loaders.dh import format_dh_table
from fault_tolerance.sampling.box import joint_box
from tests.helpers import ROOT, expect_error

REFERENCE = ROOT / "robots" / "reference" / "panda_search.json"


# The robots (table2, table4, panda) are session fixtures of conftest.py.


# ----------------------------------------------------------------- the paper's arms
# Starts: with 50 all of seeds 0..7 reach the optimum (and the spread below), with 20 six of
# eight, with 10 four of eight: 50 is where the property still bites (was 200, 4x the cost).
@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_table2_from_random_starts_reaches_one_over_sqrt7(table2, seed):
    result = ft.search(table2, max_failures=1, starts=50, seed=seed, include_nominal=False)
    lvl = result.level(1)
    assert lvl.worst >= 0.3775  # 1/sqrt(7) = 0.37796 up to the table's rounding
    assert lvl.bound == pytest.approx(1 / np.sqrt(7))
    assert lvl.worst <= lvl.bound + 1e-12
    # Optimal for one failure: all rows of the null vector have |n_i| ~ 1/sqrt(7).
    assert result.null_space.norm_spread < 3e-3
    # Not the nominal configuration q = 0 (which is optimal by construction).
    assert result.history[0][2] >= 0
    assert np.all((result.q >= -np.pi) & (result.q < np.pi))  # periodic joints wrapped


# With 12 starts seeds 0..7 reach both levels in 7 of 8 (seed 1 misses rho2), with 6 in 5 of
# 8; the differential-evolution screen dominates the cost, so one seed runs (was 0 and 2).
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0])
def test_table4_two_failures_from_random_starts(table4, seed):
    result = ft.search(table4, max_failures=2, starts=12, seed=seed, include_nominal=False)
    rho1, rho2 = result.worst
    assert rho1 >= 0.4995
    assert rho2 >= 0.0955  # Theorem 5: 2 sin(pi/8)/8 = 0.0957
    assert result.level(2).bound == pytest.approx(1 / np.sqrt(28))
    # Eq. (23): the rows of N on the half circle are pi/8 apart.
    shape = result.null_space
    assert shape.r == 2 and shape.gap_spread < 0.02
    assert shape.ideal_gap == pytest.approx(np.pi / 8)


@pytest.mark.slow  # two searches per seed
@pytest.mark.parametrize("seed", [0, 2])
def test_lexicographic_levels_respect_the_tolerance(table4, seed):
    single = ft.search(table4, max_failures=1, starts=6, seed=seed, include_nominal=False,
                       screen=1024)
    assert single.levels[0].optimized and len(single.levels) == 1
    double = ft.search(table4, max_failures=2, starts=6, seed=seed, include_nominal=False,
                       explore=0, screen=1024)
    # Level 2 is chosen only among the refined starts within the tolerance at level 1 (the
    # starts' own values: two independent random searches need not reach the same level 1,
    # and with seed 2 they do not)
    values = double.start_values
    assert values.shape == (6, 2)
    best1 = np.nanmax(values[:, 0])
    within = values[:, 0] >= best1 - double.level_tolerance
    assert double.level(1).worst >= best1 - double.level_tolerance - 1e-12
    assert double.level(2).worst >= np.nanmax(values[within, 1]) - 1e-12
    assert double.level(1).worst <= ft.bound(8, 2, 1) + 1e-12  # 0.5, bound (9)


@pytest.mark.slow  # two searches per seed
@pytest.mark.parametrize("seed", [0, 2])
def test_two_levels_keep_the_single_failure_optimum(table4, seed):
    # audit 39 R: the screen ranked starts by worst1/b1 + worst2/b2, so a two-level search
    # refined other starts than the one-level search and returned a worse level 1 (here
    # seed 0: 0.49837 against 0.49861, seed 2: 0.49683 against 0.49824; on the Panda's
    # position task 0.68490 against 0.69210). Ranked lexicographically, the same starts are
    # refined and level 1 stays within the tolerance (level 2 holds it within tol / 2).
    kw = dict(starts=6, seed=seed, include_nominal=False, screen=1024, robust_radius=0)
    single = ft.search(table4, max_failures=1, **kw)
    double = ft.search(table4, max_failures=2, explore=0, **kw)
    tol = double.level_tolerance
    assert double.level(1).worst >= single.level(1).worst - tol / 2 - 1e-9
    assert double.level(1).worst <= ft.bound(8, 2, 1) + 1e-12
    assert double.level(2).worst > 0.01


def test_select_is_lexicographic_with_tolerance(table4):
    # the search's rule (the rho objective): within level_tolerance of the best at a level
    values = [(0.50, 0.01), (0.49995, 0.09), (0.47, 0.2)]

    def problem(tol):
        return SearchProblem(Evaluator(table4, (1, 2)), RhoObjective(),
                             joint_box(table4), tol, DexterityFloor())

    assert select(values, problem(1e-4).selection_floor) == 1  # within at level 1, better at 2
    assert select(values, problem(1e-6).selection_floor) == 0  # outside: level 1 decides
    assert select([(0.3,), (0.4,)], problem(1e-4).selection_floor) == 1
    # the floors of the lower levels and the pruning line: tolerance / 2
    assert problem(1e-4).lower(0, 0.5) == pytest.approx(0.5 - 5e-5)


# ----------------------------------------------------------------- the Panda
def test_panda_reference_file_is_complete(panda):
    ref = json.loads(REFERENCE.read_text())
    for key in ("worst_rho1", "q", "command", "date", "starts", "seed"):
        assert key in ref
    assert ref["starts"] >= 1000
    mech = panda
    q = np.array(ref["q"])
    assert not mech.outside_limits(q)
    report = ft.analyze(mech.jacobian(q), 1)
    assert report.levels[0].worst == pytest.approx(ref["worst_rho1"], abs=1e-9)


@pytest.mark.slow
def test_panda_unconstrained_search_reaches_the_reference(panda):
    ref = json.loads(REFERENCE.read_text())["worst_rho1"]
    result = ft.search(panda, seed=3, min_manipulability=0, robust_radius=0.01)
    assert result.level(1).worst >= ref - 1e-3
    assert result.level(1).worst <= ref + 1e-6  # the reference is the best known value
    assert not panda.outside_limits(result.q)  # joint limits respected
    for name in result.at_limits:
        i = panda.joint_names.index(name)
        q = result.q[i]
        assert min(abs(q - panda.lower[i]), abs(q - panda.upper[i])) < 1e-6
    # No floor, so the optimum is razor sharp (the reason for the default dexterity floor):
    # sigma_min ~ 0.006, and 0.01 rad perturbations lose about half of rho.
    assert not result.floor.active
    assert result.dexterity.sigma_min < 0.02
    assert result.robust.worst[0] < 0.7 * result.level(1).worst


@pytest.mark.slow
def test_panda_search_is_deterministic(panda):
    a = ft.search(panda, starts=8, seed=7)
    b = ft.search(panda, starts=8, seed=7)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.evaluations == b.evaluations
    c = ft.search(panda, starts=8, seed=8)
    assert not np.array_equal(a.q, c.q)


def test_nominal_start_is_used_and_never_worse(panda):
    nominal = ft.analyze(panda.jacobian(panda.q0), 1).levels[0].worst
    result = ft.search(panda, starts=1, seed=0, screen=256)
    assert result.level(1).worst >= nominal - 1e-12
    assert result.starts == 1


def test_no_limits_treats_revolute_joints_as_periodic(panda):
    """Without limits every revolute joint is periodic: nothing is at a limit, and each angle
    is reported as its least equivalent (mod 2 pi) inside the URDF's limits where there is
    one (Panda's joint 6, limited to [-0.0175, 3.7525], may read 3.22 for -3.06), else in
    [-pi, pi]."""
    result = ft.search(panda, starts=6, seed=0, use_limits=False, screen=1024)
    assert result.at_limits == ()
    q = result.q
    np.testing.assert_array_equal(panda.canonical(q), q)
    inside = (q >= panda.lower) & (q <= panda.upper)
    assert np.all(inside | (np.abs(q) <= np.pi))
    assert np.all(np.abs(q) <= 2 * np.pi)


def test_time_limit_stops_early_with_the_best_so_far(panda):
    result = ft.search(panda, starts=5000, seed=0, time_limit=0.15)
    assert result.timed_out
    assert 1 <= result.starts < 5000
    assert result.level(1).worst > 0


# ----------------------------------------------------------------- holding a pose
def test_pose_is_held_and_fault_tolerance_improves(panda):
    q_start = np.array([0.2, -0.3, 0.1, -2.0, 0.2, 1.9, 0.5])
    T = panda.tip_pose(q_start)
    import pinocchio as pin

    pose = np.concatenate([T.translation, pin.rpy.matrixToRpy(T.rotation)])
    before = ft.analyze(panda.jacobian(q_start), 1).levels[0].worst
    result = ft.search(panda, starts=6, seed=0, pose=pose)
    assert result.pose_error <= 1e-6
    dp, dr = result.pose_errors
    assert dp <= 1e-6 and dr <= 1e-6
    T2 = panda.tip_pose(result.q)
    np.testing.assert_allclose(T2.translation, T.translation, atol=1e-6)
    np.testing.assert_allclose(T2.rotation, T.rotation, atol=1e-6)
    assert not panda.outside_limits(result.q)
    assert result.level(1).worst > before  # the self-motion improved the worst case
    d = result.to_dict()
    assert d["pose_error"] <= 1e-6 and len(d["pose"]) == 6


def test_position_task_pose_takes_three_numbers():
    mech = ft.load("panda", task="position", geometry=False)
    q = np.array([0.2, -0.3, 0.1, -2.0, 0.2, 1.9, 0.5])
    p = mech.tip_pose(q).translation
    result = ft.search(mech, max_failures=1, starts=3, seed=0, pose=p)
    assert result.pose_errors[0] <= 1e-6


def test_unreachable_pose_is_a_search_error(panda):
    with pytest.raises(ft.SearchError, match=r"unreachable.*closest the tip came"):
        ft.search(panda, starts=4, seed=0, pose=[3.0, 0.0, 0.5, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("pose,match", [([0.1, 0.2], "6"), ([0, 0, 0, 0, 0, np.nan], "finite")])
def test_malformed_pose(panda, pose, match):
    with pytest.raises(ft.InputError, match=match):
        ft.search(panda, starts=1, pose=pose)


def test_a_position_task_pose_of_six_numbers_is_refused_like_a_self_motion_target():
    """Audit 39 U item 1: the rpy of 6 numbers was dropped and the orientation error
    reported 0; the pose now goes through the self-motion target parser (task_targets)."""
    mech = ft.load("panda", task="position", geometry=False)
    pose = [0.4, 0.1, 0.5, 3.1416, 0.0, 0.0]
    with pytest.raises(ft.InputError) as held:
        ft.search(mech, max_failures=1, starts=1, pose=pose)
    assert str(held.value) == "a position pose takes 3 numbers: x,y,z (m); got 6 numbers"
    assert held.value.parameter == "pose"
    with pytest.raises(ft.InputError) as target:
        ft.self_motion(mech, pose, seeds=1)
    assert str(target.value) == str(held.value).replace("pose", "target")


def test_pose_takes_every_form_of_a_spatial_target(panda):
    """The quaternion (7) and 4x4 matrix (16, or a (4, 4) array) forms hold the same pose as
    x, y, z, roll, pitch, yaw, and the result's pose is those 6 numbers."""
    import pinocchio as pin

    from fault_tolerance.configsearch.pose import pose_target

    T = panda.tip_pose(np.array([0.3, -0.4, 0.2, -2.0, 0.1, 1.7, 0.6]))
    rpy = np.r_[T.translation, pin.rpy.matrixToRpy(T.rotation)]
    quaternion = np.r_[T.translation, pin.Quaternion(T.rotation).coeffs()]  # scalar last
    for pose in (rpy, quaternion, T.homogeneous, T.homogeneous.reshape(-1)):
        target = pose_target(panda, pose)
        np.testing.assert_allclose(target.placement.homogeneous, T.homogeneous, atol=1e-12)
        np.testing.assert_allclose(target.values, rpy, atol=1e-12)
    assert pose_target(panda, rpy).values.tolist() == rpy.tolist()  # as given
    position = ft.load("panda", task="position", geometry=False)
    assert pose_target(position, T).values.tolist() == T.translation.tolist()


@pytest.mark.parametrize("pose,match", [
    ([0.4, 0.1, 0.5, 1.0, 1.0, 0.0, 0.0], "a quaternion pose must have unit norm"),
    (np.diag([2.0, 1.0, 1.0, 1.0]), "the rotation part of a 4x4 pose must be a rotation"),
    (np.ones((4, 4)), "the last row of a 4x4 pose must be 0,0,0,1"),
    ([[0.4, 0.1, 0.5, 0, 0, 0], [0.4, 0.1, 0.5, 0, 0, 0]], "pose is one target"),
])
def test_pose_that_is_no_single_spatial_target(panda, pose, match):
    with pytest.raises(ft.InputError, match=match) as e:
        ft.search(panda, starts=1, pose=pose)
    assert e.value.parameter == "pose"


def test_pose_needs_spatial_or_position_task():
    mech = ft.load("panda", task="orientation", geometry=False)
    with pytest.raises(ft.InputError, match="spatial or position"):
        ft.search(mech, starts=1, pose=[0, 0, 0, 0, 0, 0])


# ----------------------------------------------------------------- never fault tolerant
def test_robot_that_cannot_be_fault_tolerant_names_the_joint(tmp_path):
    # A slider along z under a planar 3R arm, analyzed for tip position: only the slider
    # moves the tip along z, so it never takes part in the self-motion (rho = 0 always).
    path = tmp_path / "slider.csv"
    path.write_text(
        format_dh_table([0, 0, 0, 0], [0, 1, 1, 1], [0, 0, 0, 0], [0, 0, 0, 0],
                        types=["P", "R", "R", "R"], names=["slider", "j1", "j2", "j3"],
                        name="slider-arm")
    )
    mech = ft.load(str(path), task="position", geometry=False)
    result = ft.search(mech, starts=10, seed=0)
    assert not result.fault_tolerant
    assert result.critical_joints == ("slider",)
    assert "cannot be fault tolerant" in result.message and "slider" in result.message
    assert result.to_dict()["critical_joints"] == ["slider"]
    assert result.always_critical_joints == ("slider",)


# ----------------------------------------------------------------- levels and shapes
def test_levels_above_r_are_reported_not_optimized(table2):
    result = ft.search(table2, max_failures=2, starts=3, seed=0, screen=256)
    assert [lvl.f for lvl in result.levels] == [1, 2]
    assert result.level(2).worst == 0.0 and not result.level(2).optimized
    assert result.level(2).bound == 0.0


def test_null_space_shape_of_theorem5():
    n = 8
    k = np.arange(n)
    N = np.sqrt(2 / n) * np.column_stack([np.cos(np.pi * k / n), np.sin(np.pi * k / n)])
    perm = np.random.default_rng(0).permutation(n)
    signs = np.where(np.arange(n) % 3 == 0, -1.0, 1.0)[:, None]
    c, s = np.cos(0.7), np.sin(0.7)
    shape = null_space_shape(signs * N[perm] @ np.array([[c, -s], [s, c]]))
    assert shape.norm_spread < 1e-12
    assert shape.gap_spread < 1e-12
    assert shape.gaps.sum() == pytest.approx(np.pi)
    bad = N.copy()
    bad[1] = bad[0]
    assert null_space_shape(bad).gap_spread == pytest.approx(np.pi / n)
    one = null_space_shape(np.ones((7, 1)) / np.sqrt(7))
    assert one.norm_spread < 1e-12 and one.angles is None


def test_result_dict_has_the_contract_fields(table2):
    result = ft.search(table2, starts=2, seed=0, screen=256)
    d = json.loads(to_json(result.to_dict()))
    for key in ("robot", "joints", "q", "failures", "evaluations", "starts", "seconds", "seed"):
        assert key in d
    for key in ("f", "worst", "worst_joints", "bound"):
        assert key in d["failures"][0]
    assert "pose_error" not in d
    assert result.configuration() == dict(zip(result.joint_names, result.q.tolist()))
    # A source name works as well as a mechanism.
    np.testing.assert_array_equal(ft.search("table2-7r", starts=2, seed=0, screen=256).q, result.q)


# ----------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"starts": 0}, "starts"),
        ({"time_limit": 0}, "time_limit"),
        ({"time_limit": -1.0}, "time_limit"),
        ({"max_failures": 0}, "max_failures"),
        ({"max_failures": 9}, "cannot fail"),
        ({"level_tolerance": 0.0}, "level_tolerance"),
        ({"seed": -1}, "seed"),
        ({"explore": -1}, "explore"),
    ],
)
def test_bad_arguments(table2, kwargs, match):
    with pytest.raises(ft.InputError, match=match):
        ft.search(table2, **kwargs)


def test_constant_jacobian_cannot_be_searched():
    with pytest.raises(ft.SearchError, match="constant Jacobian"):
        ft.search(ft.load("table3-gsp8", geometry=False))


def test_a_held_pose_is_exact_when_the_optimum_sits_on_a_joint_limit():
    """The projection onto the pose holds a joint that a step would push past its limit
    and moves the others (clipping alone stalled at ~1e-6 short of the pose)."""
    from fault_tolerance.configsearch.pose import PoseConstraint, pose_target

    mech = ft.load("panda")
    q0 = np.array([0.3, -0.2, 0.5, -1.1, -0.4, 1.2, 0.6])
    M = mech.tip_pose(q0)
    import pinocchio as pin

    pose = np.r_[M.translation, pin.rpy.matrixToRpy(M.rotation)]
    res = ft.search(mech, pose=pose, max_failures=1, starts=40, min_manipulability=0)
    q = np.asarray(res.q)
    assert np.isclose(q, mech.lower, atol=1e-12).any()  # the optimum is on a limit
    dp, dr = PoseConstraint(mech, pose_target(mech, pose)).errors(q)
    assert dp < 1e-10 and dr < 1e-10


# ----------------------------------------------------------------- a constant Jacobian
def test_constant_jacobian_search_points_to_analyze_in_each_language(run_cli, table2):
    mech = ft.load("table1-gsp7")
    with pytest.raises(ft.SearchError, match=r"\(ft\.analyze\)") as e:
        ft.search(mech)
    assert "fault-tolerance" not in str(e.value)
    assert "('fault-tolerance analyze')" in expect_error(run_cli, "search", "table1-gsp7")


def test_a_robust_sample_cut_by_the_time_limit_says_how_many_were_asked_for():
    # stop 37's audit: --time-limit cut 2000 perturbations to 64 without a word
    import time

    from fault_tolerance.configsearch.robust import robust_worst
    from fault_tolerance.sampling import joint_box

    mech = ft.load("table2-7r")
    space = joint_box(mech)
    whole = robust_worst(mech, space, mech.q0, 1, 0.01, 5000, 0)
    cut = robust_worst(mech, space, mech.q0, 1, 0.01, 5000, 0, deadline=time.perf_counter())
    assert whole.samples == whole.requested == 5000
    assert cut.requested == 5000 and 1 <= cut.samples < 5000
    assert cut.to_dict()["requested"] == 5000


def test_the_verdict_counts_the_tied_sets_in_the_right_number():
    # docs40: "worst rho2 = 0.0956 ... at joint1, joint2 (and 1 more sets tied with it)"
    from fault_tolerance.configsearch.assemble import tie_note

    assert tie_note(1) == "" and tie_note(0) == ""
    assert tie_note(2) == " (and 1 more set tied with it)"
    assert tie_note(4) == " (and 3 more sets tied with it)"
