"""Bad arguments to the public functions raise FaultToleranceError subclasses; edge cases.

Each case was found by calling the documented API the way a script would (stop 35's
audit): before, these leaked numpy's errors, returned wrong values or let a frozen result
change under the caller.
"""

from __future__ import annotations

from math import comb

import numpy as np
import pytest

import fault_tolerance as ft


def _J(seed: int, m: int, n: int) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(m, n))


@pytest.mark.parametrize("m,n", [(1, 2), (3, 5), (6, 6), (6, 7)])
def test_manipulability_is_sqrt_det_j_jt(m: int, n: int) -> None:
    J = _J(m * n, m, n)
    assert ft.manipulability(J) == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-12)


def test_manipulability_is_zero_when_there_are_more_rows_than_columns() -> None:
    J = _J(0, 4, 3)
    assert np.linalg.det(J @ J.T) == pytest.approx(0.0, abs=1e-12)
    assert ft.manipulability(J) == 0.0


@pytest.mark.parametrize("bad", [np.ones((2, 3, 5)), np.ones(3), [[1.0, np.nan]], "abc",
                                 [[1, 2, 3], [1, 2]], np.zeros((0, 3))])
def test_manipulability_refuses_what_is_not_one_real_matrix(bad: object) -> None:
    with pytest.raises(ft.InputError):
        ft.manipulability(bad)


@pytest.mark.parametrize("function", [ft.analyze, ft.null_space, ft.projector,
                                      ft.manipulability,
                                      lambda J: ft.relative_manipulability(J, 0)])
def test_an_integer_beyond_the_float_range_is_an_input_error(function) -> None:
    # a raw OverflowError ("int too large to convert to float") escaped real_array
    with pytest.raises(ft.InputError, match="^expected a 2-D array of real numbers: int too "
                       "large to convert to float$"):
        function([[10**400, 2, 3], [0, 1, 1]])
    assert ft.manipulability([[10**300, 0, 0], [0, 1, 0]]) == pytest.approx(1e300)


def test_subsets_refuses_sizes_that_do_not_fit_before_taking_memory() -> None:
    with pytest.raises(ft.ProblemTooLarge) as err:
        ft.subsets(100, 50)
    assert "C(100, 50)" in str(err.value) and err.value.limit > 0
    for n, f in ((4, -1), (4.0, 2), (-1, 1), (True, 1)):
        with pytest.raises(ft.InputError):
            ft.subsets(n, f)
    assert ft.subsets(4, 6).shape == (0, 6)
    assert ft.subsets(np.int64(5), np.int64(2)).shape == (comb(5, 2), 2)


def test_the_report_is_its_own_and_read_only() -> None:
    J = _J(2, 3, 5)
    rep = ft.analyze(J)
    before = rep.jacobian.copy()
    J[0, 0] = 100.0  # the caller's later write
    assert np.array_equal(rep.jacobian, before)
    for arr in (rep.jacobian, rep.null_space, rep.levels[0].rho):
        with pytest.raises(ValueError):
            arr[...] = 0.5
    # a Fortran-ordered input was copied anyway; the report of a list is read-only too
    assert not ft.analyze(J.tolist()).jacobian.flags.writeable


def test_rho_from_null_space_checks_the_failed_sets() -> None:
    J = _J(3, 3, 5)
    N = ft.null_space(J)
    with pytest.raises(ft.InputError, match=r"\(C, 1\)"):
        ft.rho_from_null_space(N, 1, np.array([[0, 1]]))
    with pytest.raises(ft.InputError, match="outside 0..4"):
        ft.rho_from_null_space(N, 1, np.array([[5]]))
    with pytest.raises(ft.InputError, match="twice"):
        ft.rho_from_null_space(N, 2, np.array([[1, 1]]))
    for f in (0, -1):
        with pytest.raises(ft.InputError):
            ft.rho_from_null_space(N, f)
    with pytest.raises(ft.InputError):
        ft.rho_from_null_space(np.ones(3), 1)
    # given sets in any order are the same principal minors
    full = ft.rho_from_null_space(N, 2)
    rows = ft.subsets(5, 2)
    assert np.array_equal(ft.rho_from_null_space(N, 2, rows[::-1, ::-1]), full[::-1])


@pytest.mark.parametrize("f", [1, 2])
def test_no_failed_sets_give_no_rho(f: int) -> None:
    # a (0, f) idx (accepted by check_subsets) raised "need at least one array to
    # concatenate"; free_swinging_rho already gave an empty array
    N = ft.null_space([[1.0, 2, 3, 4], [0, 1, -1, 2]])
    none = np.zeros((0, f), int)
    rho = ft.rho_from_null_space(N, f, none)
    assert rho.shape == (0,) and rho.dtype == float
    assert ft.rho_from_null_space(np.stack([N, N]), f, none).shape == (2, 0)
    rho, grad = ft.rho_gradient(ft.load("planar4r", task="planar-position"), None, f, none)
    assert rho.shape == (0,) and grad.shape == (0, 4)
    assert ft.free_swinging_rho([[1.0, 2, 3, 4], [0, 1, -1, 2]], np.eye(4), f, none).shape == (0,)


def test_rho_gradient_checks_f_and_the_failed_sets() -> None:
    mech = ft.load("table2-7r")
    with pytest.raises(ft.InputError, match=r"\(C, 1\)"):
        ft.rho_gradient(mech, mech.q0, 1, [[0, 1]])
    with pytest.raises(ft.InputError):
        ft.rho_gradient(mech, mech.q0, 0)
    with pytest.raises(ft.InputError, match="outside"):
        ft.rho_gradient(mech, mech.q0, 1, [[9]])
    rho, _ = ft.rho_gradient(mech, mech.q0, 2, [[0, 1]])
    assert rho[0] == 0.0  # r = 1: two locked joints leave a rank-deficient Jacobian


def test_nothing_failed_keeps_everything() -> None:
    J = _J(4, 3, 5)
    assert ft.relative_manipulability(J, []) == 1.0
    mech = ft.load("planar4r", task="planar")
    assert mech.rho(mech.q0, []) == 1.0


def test_structural_zeros_checks_its_arguments() -> None:
    with pytest.raises(ft.NotRedundantError):
        ft.structural_zeros(ft.load("planar4r"), 1)  # 4 joints, spatial task
    mech = ft.load("planar4r", task="planar")
    for kw in ({"samples": 0}, {"samples": -1}, {"samples": 2.5}):
        with pytest.raises(ft.InputError, match="samples"):
            ft.structural_zeros(mech, 1, **kw)
    for K in (0, mech.n + 1):
        with pytest.raises(ft.InputError, match="max_failures"):
            ft.structural_zeros(mech, K)
    with pytest.raises(ft.InputError, match="exclude"):
        ft.structural_zeros(mech, 1, exclude=(9,))
    by_name = ft.structural_zeros(mech, 1, samples=16, exclude=(mech.joint_names[0],))
    by_index = ft.structural_zeros(mech, 1, samples=16, exclude=(0,))
    assert by_name.margin == by_index.margin
    for a, b in zip(by_name.levels, by_index.levels, strict=True):
        assert (a.total, a.minimal) == (b.total, b.minimal) and np.array_equal(a.zero, b.zero)
    assert by_name.levels[0].total == mech.n - 1


def test_structural_zeros_refuses_samples_beyond_its_memory_before_drawing_them() -> None:
    from fault_tolerance.failures.zero_sets import _check_sample_memory

    # samples=10**9 raised a raw MemoryError (29.8 GiB of configurations)
    mech = ft.load("planar4r", task="planar")
    with pytest.raises(ft.ProblemTooLarge, match=r"^samples = 1,000,000,000 would hold "
                       r"about .* GiB .*more than the 1 GiB supported; use samples <= ") as e:
        ft.structural_zeros(mech, 1, samples=10**9)
    assert e.value.parameter == "samples" and 10**5 < e.value.limit < 10**7
    _check_sample_memory(mech, 1, e.value.limit)  # the suggested count is accepted
    with pytest.raises(ft.ProblemTooLarge):
        _check_sample_memory(mech, 1, e.value.limit + 1)


def test_theory_helpers_refuse_what_the_theorems_do_not_cover() -> None:
    for args in ((7, 6, 0), (7, 6, -1), (7, 9, 1), (7.0, 6, 1), (7, 6, 1.5)):
        with pytest.raises(ft.FaultToleranceError):
            ft.equal_fault_tolerance(*args)
    for args in ((3, 6), (0, 0), (7, 0)):
        with pytest.raises(ft.FaultToleranceError):
            ft.integrality(*args)
    assert ft.integrality(7, 6).q == -5  # eq. (22): (1 - 6) sqrt(6 / 6)
    for args in ((5, 7, 2), (3, 1, -1), (3, 1, 0), (0, 0, 1), (4.0, 1, 1)):
        with pytest.raises(ft.InputError):
            ft.bound(*args)
    assert ft.bound(7, 1, 1) == pytest.approx(np.sqrt(1 / 7))
    assert ft.bound(7, 1, 2) == 0.0 and ft.bound(3, 1, 4) == 0.0


@pytest.mark.slow
def test_bad_stacks_options_and_frames_are_input_errors() -> None:
    mech = ft.load("panda")
    calls = [
        lambda: ft.worst_case_batch([[[1, 2, 3]], [[1, 2]]], 1),
        lambda: ft.worst_case_batch("abc", 1),
        lambda: ft.worst_case_batch(np.zeros((2, 0, 3)), 1),
        lambda: mech.jacobian(None, reference=["world"]),
        lambda: mech.with_length_scale("x"),
        lambda: mech.with_length_scale(-1.0),
        lambda: mech.with_length_scale(float("nan")),
        lambda: ft.worst_case(mech, np.zeros((3, mech.n)), chunk_size="a"),
        lambda: ft.worst_case(mech, np.zeros((3, mech.n)), chunk_size=0),
    ]
    for call in calls:
        with pytest.raises(ft.InputError):
            call()
    assert mech.with_length_scale(2).length_scale == 2.0


def test_no_targets_give_no_manifolds() -> None:
    mech = ft.load("planar3r", task="planar-position")
    assert ft.self_motions(mech, np.zeros((0, 2))) == ()
    with pytest.raises(ft.InputError):
        ft.self_motions(mech, np.zeros((0, 2)), limits="nonsense")
