"""Design: optimal null spaces, line Jacobians, DH and strut realizations, round trips."""

from __future__ import annotations

import dataclasses
from math import comb

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
from fault_tolerance.batch.threads import single_threaded_blas
from fault_tolerance.design import (
    design_null_space,
    design_robot,
    dh_from_jacobian,
    half_circle,
    harmonic_frame,
    optimal_null_space,
    struts_from_jacobian,
    synthesize,
    synthesize_jacobian,
)
from fault_tolerance.design.null_space import (
    NullSpaceProblem,
    equal_null_vector,
    minors_and_gradients,
    numerical_null_space,
)
from fault_tolerance.design.realize import lines_from_jacobian, parse_order
from fault_tolerance.design.synthesis import (
    _epigraph,
    _residual_jacobian,
    _residuals,
    complement_basis,
    line_residuals,
)
from fault_tolerance.errors import DesignError
from fault_tolerance.optimize.level import epigraph
from fault_tolerance.robot.loaders.struts import format_strut_table
from tests.oracles import rx, rz, tr

PAPER_COND_EQ11 = 1.191
PAPER_COND_EQ26 = 1.060


# --------------------------------------------------------------------------- null spaces
def _is_stiefel(N):
    return np.allclose(N.T @ N, np.eye(N.shape[1]), atol=1e-12)


def test_r1_equal_null_vector():
    N = optimal_null_space(7, 1)
    assert _is_stiefel(N)
    assert np.allclose(np.abs(N), 1 / np.sqrt(7))
    assert ft.rho_from_null_space(N, 1) == pytest.approx(np.full(7, 1 / np.sqrt(7)))


@pytest.mark.parametrize("n", range(4, 13))
def test_theorem_5_half_circle(n):
    N = half_circle(n)
    assert _is_stiefel(N)
    assert np.allclose(np.linalg.norm(N, axis=1), np.sqrt(2 / n))
    assert ft.rho_from_null_space(N, 2).min() == pytest.approx(2 / n * np.sin(np.pi / n))


def test_eq_25():
    paper = np.array([[0.500, 0.000], [0.462, 0.191], [0.354, 0.354], [0.191, 0.462],
                      [0.000, 0.500], [-0.191, 0.462], [-0.354, 0.354], [-0.462, 0.191]])
    assert np.allclose(optimal_null_space(8, 2, max_failures=2), paper, atol=5e-4)


@pytest.mark.parametrize("n, r", [(7, 3), (9, 4), (10, 5), (12, 7), (5, 2)])
def test_harmonic_frame_is_optimal_for_one_failure(n, r):
    N = harmonic_frame(n, r)
    assert _is_stiefel(N)
    assert ft.rho_from_null_space(N, 1).min() == pytest.approx(ft.bound(n, r, 1))


def test_numerical_n8_r2_reaches_theorem_5():
    res = numerical_null_space(8, 2, 2, seed=0, starts=4)
    assert _is_stiefel(res.matrix)
    assert res.worst[0] == pytest.approx(0.5, abs=1e-9)
    assert abs(res.worst[1] - 2 * np.sin(np.pi / 8) / 8) < 1e-6
    assert res.worst[1] <= ft.bound(8, 2, 2)
    assert res.method == "numerical"


@pytest.mark.parametrize("n, r, K", [(6, 3, 3), (7, 3, 3), (7, 4, 2), (8, 3, 2), (5, 2, 2)])
def test_numerical_never_exceeds_bound(n, r, K):
    res = numerical_null_space(n, r, K, seed=1, starts=3)
    assert _is_stiefel(res.matrix)
    for f in range(1, K + 1):
        rho = ft.rho_from_null_space(res.matrix, f)
        assert rho.min() <= ft.bound(n, r, f) + 1e-12
        assert np.sum(rho**2) == pytest.approx(comb(r, f))  # eq. (8)
    assert res.worst[0] == pytest.approx(ft.bound(n, r, 1), abs=1e-9)  # level 1 exact


def test_numerical_reaches_the_bound_when_an_etf_exists():
    # 6 lines through the icosahedron's vertices: equiangular and tight, so m = 3, n = 6 is
    # equally fault tolerant to two failures and the max-min finds it.
    res = numerical_null_space(6, 3, 2, seed=0, starts=3)
    assert res.worst[1] == pytest.approx(ft.bound(6, 3, 2), abs=1e-7)


@pytest.mark.slow
def test_n9_k3_reproducible_and_stable():
    a = numerical_null_space(9, 3, 3, seed=5, starts=4)
    b = numerical_null_space(9, 3, 3, seed=5, starts=4)
    assert np.array_equal(a.matrix, b.matrix)
    c = numerical_null_space(9, 3, 3, seed=6, starts=4)
    assert np.allclose(a.worst, c.worst, atol=1e-6)
    assert a.worst[1] == pytest.approx(0.24097070, abs=1e-7)
    assert np.all(a.worst <= a.bounds + 1e-12)
    assert a.start_values.shape == (4, 3)


def test_design_null_space_methods_and_errors():
    assert design_null_space(8, 2, 2).method == "theorem 5"
    assert design_null_space(7, 1).method == "equal null vector"
    assert design_null_space(9, 3, 1).method == "harmonic frame"
    with pytest.raises(DesignError, match="no closed form"):
        design_null_space(9, 3, 2, method="closed-form")
    with pytest.raises(DesignError, match="unknown method"):
        design_null_space(9, 3, 2, method="magic")
    for args in [(8, 2, 3), (8, 2, 0), (3, 3, 1), (8, 0, 1)]:
        with pytest.raises(DesignError):
            optimal_null_space(*args)


def test_minor_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    N = rng.standard_normal((7, 3))
    for f in (1, 2, 3):
        idx = ft.subsets(7, f)
        vals, grad = minors_and_gradients(N, idx)
        eps = 1e-6
        for i, j in [(0, 0), (3, 1), (6, 2)]:
            E = np.zeros_like(N)
            E[i, j] = eps
            fd = (minors_and_gradients(N + E, idx)[0] - minors_and_gradients(N - E, idx)[0])
            assert np.allclose(fd / (2 * eps), grad[:, i, j], atol=1e-7)


def test_level_constraint_jacobians_match_finite_differences():
    rng = np.random.default_rng(1)
    n, r = 7, 3
    N0 = rng.standard_normal(n * r)
    # level 3 (index 2, the top level: rho = |det N_S|) with level 2 held at 0.5
    _, cons = epigraph(NullSpaceProblem(n, r, 3), 2, {1: 0.5}, N0)
    assert [c["type"] for c in cons] == ["ineq", "eq"]
    x = np.concatenate([N0, [0.3]])
    for con in cons:
        J = con["jac"](x)
        fd = np.array([(con["fun"](x + e) - con["fun"](x - e)) / 2e-6
                       for e in 1e-6 * np.eye(x.size)]).T
        assert np.allclose(J, fd, atol=1e-6)


# --------------------------------------------------------------------------- synthesis
def _check_lines(J, N):
    assert np.max(np.abs(J @ N)) < 1e-10
    assert np.max(np.abs(line_residuals(J))) < 1e-10


def test_synthesis_residual_jacobian_matches_finite_differences():
    rng = np.random.default_rng(2)
    U = complement_basis(half_circle(8))
    A = rng.standard_normal((6, 6))
    for orth in (False, True):
        J = _residual_jacobian(A, U, orth)
        fd = np.array([(_residuals(A + e.reshape(6, 6), U, orth)
                        - _residuals(A - e.reshape(6, 6), U, orth)) / 2e-6
                       for e in 1e-6 * np.eye(36)]).T
        assert np.allclose(J, fd, atol=1e-6)


@pytest.mark.slow
def test_eq11_null_space_condition_no_worse_than_paper():
    J11 = ft.load("eq11-jacobian", transpose=True).matrix
    assert np.linalg.cond(J11) == pytest.approx(1.19096, abs=1e-5)
    N = ft.null_space(J11)  # the paper's null vector (rounded), not ours
    N = np.sign(N) / np.sqrt(7)
    for orth in (False, True):
        res = synthesize(N, orthogonal=orth, seed=0, starts=2)
        assert res.success
        _check_lines(res.jacobian, N)
        assert res.condition_number <= PAPER_COND_EQ11
        if orth:
            S = res.jacobian @ res.jacobian.T
            assert np.allclose(S - np.diag(np.diag(S)), 0, atol=1e-9)
        rho = ft.analyze(res.jacobian).levels[0].rho
        assert rho == pytest.approx(np.full(7, 1 / np.sqrt(7)), abs=1e-12)


@pytest.mark.slow
def test_eq26_null_space_condition_no_worse_than_paper():
    J26 = ft.load("eq26-jacobian", transpose=True).matrix
    assert np.linalg.cond(J26) == pytest.approx(1.06014, abs=1e-5)
    N = half_circle(8)
    # 4 starts reach cond 1.0 for seed 0 (3 reach 1.07 > 1.060: the check bites); the CLI test
    # test_design_8_k2_dh_and_struts_confirmed runs the default 8.
    res = synthesize(N, orthogonal=True, seed=0, starts=4)
    assert res.success and res.orthogonal
    _check_lines(res.jacobian, N)
    assert res.condition_number <= PAPER_COND_EQ26
    S = res.jacobian @ res.jacobian.T
    assert np.allclose(S - np.diag(np.diag(S)), 0, atol=1e-9)
    rep = ft.analyze(res.jacobian, max_failures=2)
    assert rep.levels[1].worst == pytest.approx(2 * np.sin(np.pi / 8) / 8, abs=1e-12)


def test_signed_row_permutation_of_n_reaches_the_same_jacobians():
    # Why rows of N are not searched: J feasible for N <=> J S P^T feasible for P S N, same cond.
    N = half_circle(8)
    J = synthesize_jacobian(N, starts=1)
    rng = np.random.default_rng(3)
    P = np.eye(8)[rng.permutation(8)]
    S = np.diag(rng.choice([-1.0, 1.0], 8))
    J2 = J @ S @ P.T
    _check_lines(J2, P @ S @ N)
    assert np.linalg.cond(J2) == pytest.approx(np.linalg.cond(J))


def test_epigraph_improves_condition():
    N = equal_null_vector(7)
    U = complement_basis(N)
    rng = np.random.default_rng(0)
    from fault_tolerance.design.synthesis import _project

    A = _project(np.sqrt(14 / 6) * np.linalg.qr(rng.standard_normal((6, 6)))[0], U, False)
    with single_threaded_blas():
        A2 = _project(_epigraph(A, U, False, 200), U, False)
    assert np.linalg.cond(A2) < np.linalg.cond(A)
    assert np.max(np.abs(_residuals(A2, U, False))) < 1e-12


@pytest.mark.slow
def test_impossible_orthogonal_request_fails_with_reason():
    N = numerical_null_space(13, 7, 1, seed=0, starts=1).matrix  # generic equal-norm frame
    res = synthesize(N, orthogonal=True, seed=0, starts=2)
    assert not res.success
    assert "10 - 2r" in res.message and "-4" in res.message
    with pytest.raises(DesignError, match="no full-rank orthogonal"):
        synthesize_jacobian(N, orthogonal=True, starts=2)


@pytest.mark.parametrize("bad", [np.ones((8, 3)), np.ones((7,)), np.zeros((7, 1))])
def test_synthesis_bad_input(bad):
    with pytest.raises(DesignError):
        synthesize(bad)


# --------------------------------------------------------------------------- realizations
def _dh_frames(table):
    """Oracle: numpy product of standard DH matrices from the base; frames 0..n."""
    T = table.base.copy()
    frames = [T.copy()]
    for k in range(table.n):
        T = T @ rz(table.theta[k]) @ tr(0, 0, table.d[k])
        T = T @ tr(table.a[k], 0, 0) @ rx(table.alpha[k])
        frames.append(T.copy())
    return frames


def _assert_axes_are_lines(table, J):
    d, m = lines_from_jacobian(J)
    frames = _dh_frames(table)
    for k, c in enumerate(table.order):
        z, o = frames[k][:3, 2], frames[k][:3, 3]
        assert np.allclose(z, d[c], atol=1e-12)
        assert np.allclose(np.cross(o, z), m[c], atol=1e-12)  # o on the line: o x d = m


def _line_jacobian(dirs, points):
    d = np.array(dirs, float)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.vstack([d.T, np.cross(np.array(points, float), d).T])


def test_dh_handles_parallel_intersecting_and_coincident_axes():
    J = _line_jacobian(
        [[0, 0, 1], [0, 0, 1], [1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, -1], [1, 1, 1]],
        [[0.3, -0.2, 0], [1, 0.5, 0.2], [0, 0.5, 0.2], [0, 0.5, 0.2], [0, 2.0, 0.2],
         [0.4, 0.1, 3], [0.2, -1, 0.5]],
    )
    # axes 1-2 parallel, 2-3 intersecting, 3-4 intersecting, 4-5 coincident, 5-6 skew ...
    table = dh_from_jacobian(J, tip_length=0.25)
    _assert_axes_are_lines(table, J)
    assert table.a[3] == pytest.approx(0.0, abs=1e-12)  # coincident axes 4 and 5
    assert table.a[1] == pytest.approx(0.0, abs=1e-12)  # axes 2, 3 intersect
    assert abs(table.alpha[0]) == pytest.approx(0.0, abs=1e-12)
    assert abs(table.alpha[4]) == pytest.approx(np.pi / 2, abs=1e-12)
    assert table.theta[0] == 0.0 and table.d[0] == pytest.approx(0.0, abs=1e-12)
    assert table.d[-1] == 0.25


def test_dh_first_axis_on_base_z_needs_no_rotation():
    J = _line_jacobian([[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 0, 1], [0, 1, 1], [1, 1, 0],
                        [1, 2, 3]], [[0, 0, 0], [0, 0, 1], [1, 0, 1], [0, 1, 0], [2, 0, 0],
                                     [0, 0, -1], [1, 1, 1]])
    table = dh_from_jacobian(J)
    assert np.allclose(table.base[:3, 2], [0, 0, 1])
    _assert_axes_are_lines(table, J)


def _rho_all(N, K):
    return [ft.rho_from_null_space(N, f) for f in range(1, K + 1)]


@pytest.mark.parametrize(
    "n, K, order", [(7, 1, None), (8, 2, None), (8, 2, [0, 2, 4, 6, 1, 3, 5, 7]), (9, 3, None)]
)
def test_dh_round_trip_through_the_loader_and_pinocchio(tmp_path, n, K, order):
    N = design_null_space(n, n - 6, K, starts=1).matrix  # any designed N: the round trip is exact
    J = synthesize_jacobian(N, starts=1)
    table = dh_from_jacobian(J, order=order, tip_length=0.1)
    _assert_axes_are_lines(table, J)
    path = tmp_path / "arm.csv"
    path.write_text(table.to_csv(name="arm"))
    mech = ft.load(str(path))
    assert mech.joint_names == table.joint_names
    # Pinocchio WORLD Jacobian at q = 0 = twists at the origin [p x z; z] = designed lines
    Jw = mech.jacobian(mech.q0, reference="world")
    assert np.allclose(Jw[[3, 4, 5, 0, 1, 2]], J[:, list(table.order)], atol=1e-9)
    rep = ft.analyze(mech.jacobian(mech.q0), max_failures=K)
    for lvl, want in zip(rep.levels, _rho_all(N[list(table.order)], K)):
        assert np.max(np.abs(lvl.rho - want)) < 1e-9


def test_strut_table_reproduces_tables_1_and_3():
    for eq, table in (("eq11-jacobian", "table1-gsp7"), ("eq26-jacobian", "table3-gsp8")):
        J = ft.load(eq, transpose=True).matrix
        ours = struts_from_jacobian(J, tol=5e-3)
        paper = ft.load(table).struts
        assert np.max(np.abs(ours - paper)) < 3.5e-3  # the paper prints three decimals


def test_strut_round_trip(tmp_path):
    J = synthesize_jacobian(half_circle(8), starts=1)
    st = struts_from_jacobian(J)
    assert np.allclose(np.linalg.norm(st[:, :3], axis=1), 1)
    assert np.allclose(np.sum(st[:, :3] * st[:, 3:], axis=1), 0, atol=1e-12)  # closest point
    path = tmp_path / "gsp.csv"
    path.write_text(format_strut_table(st, name="gsp"))
    mech = ft.load(str(path))
    assert np.allclose(mech.matrix, J, atol=1e-12)


def test_realization_errors():
    J = synthesize_jacobian(equal_null_vector(7), starts=1)
    with pytest.raises(DesignError, match="not a line"):
        dh_from_jacobian(J * 1.1)
    bad = J.copy()
    bad[3:, 0] += bad[:3, 0]
    with pytest.raises(DesignError, match="direction . moment"):
        struts_from_jacobian(bad)
    with pytest.raises(DesignError, match="permutation"):
        dh_from_jacobian(J, order=[0, 0, 1, 2, 3, 4, 5])
    with pytest.raises(DesignError):
        dh_from_jacobian(J[:3])
    with pytest.raises(DesignError):
        parse_order("1,2,x", 7)
    assert parse_order("2,1,3", 3) == (1, 0, 2)


# --------------------------------------------------------------------------- the whole design
@pytest.mark.slow
def test_design_n8_k2():
    d = design_robot(8, max_failures=2)
    assert d.success
    assert [lv.worst for lv in d.levels] == pytest.approx([0.5, 2 * np.sin(np.pi / 8) / 8])
    assert [lv.bound for lv in d.levels] == pytest.approx([0.5, 1 / np.sqrt(28)])
    assert d.dh_check < 1e-9
    assert d.condition_number <= PAPER_COND_EQ26
    out = d.to_dict()
    for key in ("n", "m", "r", "max_failures", "failures", "null_space", "jacobian",
                "condition_number"):
        assert key in out
    assert set(out["failures"][0]) >= {"f", "worst", "bound"}
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.n = 3


def test_design_task_dim_3_gives_null_space_only():
    d = design_robot(6, m=3, max_failures=2, starts=3)
    assert d.synthesis is None and d.dh is None and d.struts is None
    assert d.levels[1].worst == pytest.approx(ft.bound(6, 3, 2), abs=1e-7)


@pytest.mark.parametrize("kw", [dict(n=6), dict(n=8, max_failures=3), dict(n=8, max_failures=0),
                                dict(n=4, m=3, max_failures=2), dict(n=7, m=0)])
def test_design_bad_input(kw):
    with pytest.raises(DesignError):
        design_robot(**kw)


def test_design_reports_failure():
    d = design_robot(13, max_failures=1, orthogonal=True, method="numerical", starts=1,
                     synthesis_starts=1)
    assert not d.success
    assert "dimension count" in d.message
    assert d.dh is None


# --------------------------------------------------------------------------- properties
_unit = st.one_of(
    st.sampled_from([(0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 0, -1), (1, 1, 0), (1, 2, 3)]),
    st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: np.linalg.norm(v) > 0.2),
)
_point = st.one_of(
    st.sampled_from([(0, 0, 0), (1, 0, 0), (0, 0.5, 0.2)]),
    st.tuples(*[st.floats(-2, 2, allow_nan=False)] * 3),
)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(_unit, _point), min_size=2, max_size=9), st.randoms())
def test_dh_oracle_reproduces_any_lines(lines, rnd):
    J = _line_jacobian([d for d, _ in lines], [p for _, p in lines])
    order = list(range(len(lines)))
    rnd.shuffle(order)
    table = dh_from_jacobian(J, order=order)
    d, m = lines_from_jacobian(J)
    frames = _dh_frames(table)
    # Nearly parallel (not parallel) successive axes have ill-conditioned common normals (the
    # error grows like eps / sine^2); such inputs are skipped, exact parallels are kept.
    z = table.directions
    sines = np.linalg.norm(np.cross(z[:-1], z[1:]), axis=1)
    assume(np.all((sines < 1e-12) | (sines > 1e-3)))
    tol = 1e-9 * max(1.0, float(np.abs(np.r_[table.a, table.d]).max()))
    for k, c in enumerate(table.order):
        z, o = frames[k][:3, 2], frames[k][:3, 3]
        assert np.allclose(z, d[c], atol=1e-9)
        assert np.allclose(np.cross(o, z), m[c], atol=tol)
    assert np.allclose(table.frames[:-1], np.array(frames[:-1]), atol=tol)


@settings(max_examples=30, deadline=None)
@given(st.integers(3, 12), st.integers(1, 11), st.integers(0, 1000))
def test_equal_norm_frames_and_invariances(n, r, seed):
    if r >= n:
        r = n - 1
    N = harmonic_frame(n, r)
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((r, r)))
    P = np.eye(n)[rng.permutation(n)]
    S = np.diag(rng.choice([-1.0, 1.0], n))
    M = P @ S @ N @ Q  # the same rho up to the permutation
    for f in range(1, min(r, 3) + 1):
        a = np.sort(ft.rho_from_null_space(N, f))
        b = np.sort(ft.rho_from_null_space(M, f))
        assert np.allclose(a, b, atol=1e-12)
        assert a.min() <= ft.bound(n, r, f) + 1e-12
