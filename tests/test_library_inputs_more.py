"""More library inputs an audit found mishandled: a robot name where a Mechanism is expected,
free-swinging subsets and f, rank tolerances, null-space matrices, report levels and joint
names."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import FaultToleranceError, InputError

_RNG = np.random.default_rng(7)
J = _RNG.standard_normal((3, 7))
M = np.eye(7) + 0.1 * np.ones((7, 7))

# --------------------------------------------------------- a Mechanism, not its name (1)
_MECHANISM_CALLS = {
    "analyze_mechanism": lambda m: ft.analyze_mechanism(m),
    "q_from_degrees": lambda m: ft.q_from_degrees(m, [0.0] * 7),
    "q_to_degrees": lambda m: ft.q_to_degrees(m, [0.0] * 7),
    "rho_gradient": lambda m: ft.rho_gradient(m, [0.0] * 7, 1),
    "structural_zeros": lambda m: ft.structural_zeros(m, 1),
    "self_motion": lambda m: ft.self_motion(m, [0.4, 0.1, 0.5, np.pi, 0.0, 0.0]),
    "self_motions": lambda m: ft.self_motions(m, [[0.4, 0.1, 0.5, np.pi, 0.0, 0.0]]),
    "line_path": lambda m: ft.line_path(m, [0.4, 0.0, 0.5], [0.5, 0.0, 0.5]),
    "arc_path": lambda m: ft.arc_path(m, [0.4, 0, 0.5], [0.5, 0.1, 0.5], [0.6, 0, 0.5]),
    "plan_path": lambda m: ft.plan_path(m, [[0.4, 0.0, 0.5], [0.5, 0.0, 0.5]]),
}


@pytest.mark.parametrize("function", sorted(_MECHANISM_CALLS))
def test_a_robot_name_is_not_a_mechanism(function):
    with pytest.raises(InputError, match=rf"^{function} takes a Mechanism \(ft\.load\(\.\.\.\)\)"
                       r", got 'table2-7r' \(a str\); load it first") as info:
        _MECHANISM_CALLS[function]("table2-7r")
    assert info.value.parameter == "mech"


@pytest.mark.parametrize("function", sorted(_MECHANISM_CALLS))
def test_none_is_not_a_mechanism(function):
    with pytest.raises(InputError, match=rf"^{function} takes a Mechanism .*, got None$"):
        _MECHANISM_CALLS[function](None)


@pytest.mark.slow  # loads a robot (~0.35 s)
def test_a_mechanism_still_passes_the_check(table2):
    q = ft.q_from_degrees(table2, [10.0] * table2.n)
    np.testing.assert_allclose(ft.q_to_degrees(table2, q), [10.0] * table2.n)
    assert ft.analyze_mechanism(table2, q).n == table2.n


# ------------------------------------------------------ free-swinging idx and f (2)
@pytest.mark.parametrize(("idx", "message"), [
    ([[-1]], "idx holds column indices outside 0..6"),
    ([[9]], "idx holds column indices outside 0..6"),
    ([[0, 1]], r"idx must be a \(C, 1\) array of failed sets"),
    ([[0.7]], "idx must hold whole-number column indices"),
])
def test_free_swinging_rho_checks_idx(idx, message):
    with pytest.raises(InputError, match=message):
        ft.free_swinging_rho(J, M, 1, idx=idx)


@pytest.mark.parametrize(("f", "message"), [
    ("a", "f must be a whole number >= 1, got 'a'"),
    (None, "f must be a whole number >= 1, got None"),
    (True, "f must be a whole number >= 1, got True"),
    (0, "f must be >= 1, got 0"),
    (8, r"f must be <= 7 \(cannot fail 8 of 7 joints\)"),
])
def test_free_swinging_rho_checks_f(f, message):
    with pytest.raises(InputError, match=message) as info:
        ft.free_swinging_rho(J, M, f)
    assert info.value.parameter == "f"


def test_free_swinging_rho_with_valid_subsets_is_unchanged():
    every = ft.free_swinging_rho(J, M, 2)
    some = ft.free_swinging_rho(J, M, 2, idx=[[0, 1], [5, 6]])
    np.testing.assert_array_equal(some, every[[0, -1]])
    np.testing.assert_array_equal(ft.free_swinging_rho(J, M, 1, idx=[[3]]),
                                  ft.free_swinging_rho(J, M, 1)[[3]])


# ------------------------------------------------------------------------ rtol (3)
_BAD_RTOL = [np.nan, np.inf, 2, 1.0, 0, -1, "a", True, None]


@pytest.mark.parametrize("rtol", _BAD_RTOL, ids=repr)
def test_null_space_checks_rtol(rtol):
    with pytest.raises(InputError, match=r"rtol must be a finite real number in \(0, 1\)") as info:
        ft.null_space(J, rtol=rtol)
    assert info.value.parameter == "rtol"


@pytest.mark.parametrize("rtol", _BAD_RTOL, ids=repr)
def test_singular_mask_checks_rtol(rtol):
    with pytest.raises(InputError, match=r"rtol must be a finite real number in \(0, 1\)") as info:
        ft.singular_mask(J[None], rtol=rtol)
    assert info.value.parameter == "rtol"


def test_valid_rtol_gives_the_same_values():
    np.testing.assert_array_equal(ft.null_space(J, rtol=1e-9), ft.null_space(J))
    np.testing.assert_array_equal(ft.null_space(J, rtol=np.float64(1e-6)), ft.null_space(J))
    stack = np.stack([J, np.zeros((3, 7))])
    assert ft.singular_mask(stack, rtol=1e-6).tolist() == [False, True]
    assert ft.singular_mask(stack).tolist() == [False, True]
    assert "rtol" in ft.null_space.__doc__


# --------------------------------------------------------------- null-space matrices (4)
N = ft.null_space(J)


@pytest.mark.parametrize(("value", "message"), [
    (np.where(np.arange(28).reshape(7, 4) == 5, np.nan, N), "N has non-finite entries"),
    (np.stack([N, N * np.inf]), "N has non-finite entries"),
    (N + 0j, "N must be real; got complex values"),
    (N.astype(str), "N must be an .* of real numbers, got values of dtype <U"),
    ([[0.5, 0.5], [0.5]], "N must be an .* of real numbers: "),
    (None, "N must be an .* of real numbers, got values of dtype object"),
    ([0.5, 0.5], r"N must be an \(n, r\) null-space matrix .*, got shape \(2,\)"),
], ids=["nan", "inf-stack", "complex", "strings", "ragged", "none", "1-D"])
def test_rho_from_null_space_refuses_bad_matrices(value, message):
    with pytest.raises(InputError, match=message) as info:
        ft.rho_from_null_space(value, 1)
    assert info.value.parameter == "N"


def test_rho_from_null_space_takes_array_likes():
    for f in (1, 2):
        want = ft.rho_from_null_space(N, f)
        np.testing.assert_array_equal(ft.rho_from_null_space(N.tolist(), f), want)
        np.testing.assert_array_equal(ft.rho_from_null_space([N.tolist()] * 2, f),
                                      np.stack([want, want]))
    np.testing.assert_array_equal(ft.rho_from_null_space(N.astype(np.float32), 1),
                                  ft.rho_from_null_space(N.astype(np.float32).astype(float), 1))


# ----------------------------------------------------------------- Report.level (5)
@pytest.mark.parametrize("f", ["1", True, np.bool_(True), 0, 3, 1.5, None], ids=repr)
def test_report_level_checks_f(f):
    report = ft.analyze(J, 2)
    with pytest.raises(InputError, match=rf"^f must be a whole number in 1\.\.2, got "
                       rf"{repr(f).replace('(', '[(]').replace(')', '[)]')}$"):
        report.level(f)


def test_report_level_of_a_whole_number():
    report = ft.analyze(J, 2)
    assert report.level(1) is report.levels[0]
    assert report.level(np.int64(2)) is report.levels[1]
    assert report.level(2.0) is report.levels[1]


# ----------------------------------------------------------------- joint_names (6)
def test_joint_names_string_is_split_at_commas():
    report = ft.analyze(J, 1, joint_names="j1, j2,j3,j4,j5,j6,j7")
    assert report.joint_names == ("j1", "j2", "j3", "j4", "j5", "j6", "j7")
    listed = ft.analyze(J, 1, joint_names=[f"j{i}" for i in range(1, 8)])
    np.testing.assert_array_equal(report.level(1).rho, listed.level(1).rho)


@pytest.mark.parametrize(("names", "message"), [
    ("j1,j2,j3,j4,j5", "5 joint names for a Jacobian with 7 columns"),
    (["a", "b", "a", "c", "d", "e", "f"], "joint_names must be distinct; given twice: a"),
    (["a", None, "c", "d", "e", "f", "g"], "joint_names must be a list of strings"),
    ([1, 2, 3, 4, 5, 6, 7], "joint_names must be a list of strings"),
    (7, "joint_names must be a list of strings"),
])
def test_joint_names_are_checked(names, message):
    with pytest.raises(FaultToleranceError, match=message) as info:
        ft.analyze(J, 1, joint_names=names)
    assert isinstance(info.value, InputError)
    assert info.value.parameter == "joint_names"


@pytest.mark.parametrize("call", [
    lambda m: ft.map(m, samples=64, tip="nonexistent_frame"),
    lambda m: ft.map(m, samples=64, joints=["zz"]),
    lambda m: ft.optimal_map(m, tip="x", samples=64),
    lambda m: ft.ftw(m, None, joints=["zz"]),
])
def test_load_options_with_a_loaded_mechanism_are_refused(call):
    # stop 37's audit: they were ignored, the result was for the whole loaded chain
    arm = ft.load("planar3r", task="planar-position")
    with pytest.raises(ft.InputError, match="apply to a source name or file, not to a "
                       "loaded Mechanism"):
        call(arm)


def test_analyze_failures_refuses_options_it_would_ignore():
    # stop 37's audit: rho_min without probabilities was silently ignored
    J = ft.load("table2-7r").jacobian()
    with pytest.raises(ft.InputError, match="rho_min is the threshold of the keep") as err:
        ft.analyze_failures(J, 1, rho_min=0.3)
    assert err.value.parameter == "rho_min"
    # a mass matrix with the locked mode stays allowed: a loop over the modes passes it
    assert ft.analyze_failures(J, 1, mass_matrix=np.eye(7)).free is None
    assert ft.analyze_failures(J, 1, rho_min=0.3, probabilities=[0.1] * 7) is not None


@pytest.mark.slow
def test_load_options_not_given_in_any_spelling_pass_and_far_poses_blame_no_floor():
    # stop 37's review: np.False_ and empty arrays counted as given; a pose 4 m out of
    # reach was blamed on the dexterity floor
    from fault_tolerance.robot.spec import check_no_load_options

    arm = ft.load("planar3r", task="planar-position")
    check_no_load_options(arm, transpose=np.False_, joints=np.array([]), tip=None,
                          package_dirs=())
    with pytest.raises(ft.InputError, match=r"load options \(transpose\)"):
        check_no_load_options(arm, transpose=np.True_)
    with pytest.raises(ft.SearchError) as err:
        ft.search(ft.load("panda"), pose=[5, 0, 0, 0, 0, 0], starts=2)
    assert "below it" not in str(err.value) and "is unreachable" in str(err.value)


def test_finest_cells_larger_than_the_workspace_name_the_cell():
    with pytest.raises(ft.InputError, match="cells of 7 m are larger than the workspace") as e:
        ft.optimal_map(ft.load("planar3r", task="planar-position"), cell=7.0, samples=2000)
    assert e.value.parameter == "cell"


def test_an_explicit_task_applies_to_a_loaded_mechanism():
    """ft.map and ft.optimal_map: task=None keeps a Mechanism's own task, and any task given
    is applied, "spatial" too (it was taken for the default and dropped, audit 38)."""
    position = ft.load("table2-7r", task="position")
    assert ft.map(position, samples=64, chunk_size=64).m == 3
    assert ft.map(position, samples=64, chunk_size=64, task="spatial").m == 6
    planar = ft.load("planar4r", task="planar-position")
    with pytest.raises(ft.InputError, match="the task is 'planar-position'"):
        ft.optimal_map(planar, orientation=[0.0], cell=20.0, samples=64)
    # the planar task takes the angle: the next error is the cell, not the task
    with pytest.raises(ft.InputError, match="cells of 20 m are larger than the workspace"):
        ft.optimal_map(planar, task="planar", orientation=[0.0], cell=20.0, samples=64)
