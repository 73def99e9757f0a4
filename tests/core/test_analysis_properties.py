"""Property tests (hypothesis) of the identities and invariances of rho on random Jacobians."""

from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
from tests.oracles import all_rho_by_deletion


@st.composite
def jacobians(draw, max_n=9):
    m = draw(st.integers(1, 6))
    n = draw(st.integers(m + 1, max(m + 1, max_n)))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(m, n))
    # keep it well conditioned so that the oracle (determinants) is accurate
    if np.linalg.cond(J) > 1e4:
        J = J + np.eye(m, n)
    return J, rng


@settings(max_examples=60, deadline=None)
@given(jacobians())
def test_sum_of_squares_and_range(data):
    J, _ = data
    m, n = J.shape
    r = n - m
    rep = ft.analyze(J, max_failures=min(n, 4))
    for lvl in rep.levels:
        assert lvl.sum_squares == pytest.approx(comb(r, lvl.f), abs=1e-9)  # eq. (8)
        assert np.all(lvl.rho >= 0) and np.all(lvl.rho <= 1)
        assert lvl.worst <= lvl.bound + 1e-12  # eq. (9)
        assert lvl.best >= lvl.bound - 1e-12  # eq. (10)
        assert lvl.subsets.shape == (comb(n, lvl.f), lvl.f)


@settings(max_examples=60, deadline=None)
@given(jacobians())
def test_principal_minors_agree_with_column_deletion(data):
    J, _ = data
    n = J.shape[1]
    N = ft.null_space(J)
    for f in range(1, min(n, 4) + 1):
        np.testing.assert_allclose(
            ft.rho_from_null_space(N, f) ** 2, all_rho_by_deletion(J, f) ** 2, atol=1e-9
        )


@settings(max_examples=60, deadline=None)
@given(jacobians())
def test_invariance_permutation_signs_left_multiplication(data):
    J, rng = data
    m, n = J.shape
    f = int(rng.integers(1, min(n, 3) + 1))
    base = ft.analyze(J, max_failures=f).level(f)
    perm = rng.permutation(n)
    signs = rng.choice([-1.0, 1.0], size=n)
    A = rng.normal(size=(m, m)) + 3 * np.eye(m)  # invertible, a change of task frame/units
    J2 = A @ J[:, perm] * signs
    lvl2 = ft.analyze(J2, max_failures=f).level(f)
    # map subset (of permuted columns) back to original indices
    back = {tuple(sorted(perm[list(s)])): rho for s, rho in zip(lvl2.subsets, lvl2.rho)}
    for s, rho in zip(base.subsets, base.rho):
        assert back[tuple(s)] == pytest.approx(rho, abs=1e-8)
    assert lvl2.worst == pytest.approx(base.worst, abs=1e-8)


@settings(max_examples=40, deadline=None)
@given(jacobians(max_n=8), st.integers(1, 3))
def test_batch_matches_single(data, f):
    J, rng = data
    m, n = J.shape
    f = min(f, n)
    stack = np.stack([J, J[:, ::-1] * 2.0, J + 0.1 * rng.normal(size=J.shape)])
    worst = ft.worst_case_batch(stack, f)
    expected = [ft.analyze(Jk, max_failures=f).level(f).worst for Jk in stack]
    np.testing.assert_allclose(worst, expected, atol=1e-10)


def test_relative_manipulability_single_subset():
    rng = np.random.default_rng(1)
    J = rng.normal(size=(6, 8))
    from tests.oracles import rho_by_deletion

    assert ft.relative_manipulability(J, [2, 5]) == pytest.approx(rho_by_deletion(J, [2, 5]))
    assert ft.relative_manipulability(J, 3) == pytest.approx(rho_by_deletion(J, [3]))
    assert ft.relative_manipulability(J, [5, 2]) == pytest.approx(rho_by_deletion(J, [2, 5]))
    with pytest.raises(ft.InputError):
        ft.relative_manipulability(J, [1, 1])
    with pytest.raises(ft.InputError):
        ft.relative_manipulability(J, [8])


def test_more_failures_than_redundancy_gives_zero():
    rng = np.random.default_rng(2)
    J = rng.normal(size=(6, 7))
    rep = ft.analyze(J, max_failures=3)
    assert rep.level(1).worst > 0
    assert np.all(rep.level(2).rho == 0) and np.all(rep.level(3).rho == 0)
    assert rep.level(2).bound == 0 and rep.level(2).sum_squares == 0
    assert "f > r" in rep.verdict() or rep.level(1).worst < rep.level(1).bound


def test_default_failures_and_batch_singular_nan():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(3, 9))
    assert [lvl.f for lvl in ft.analyze(J).levels] == [1, 2, 3]  # min(r, 3)
    J2 = rng.normal(size=(6, 7))
    bad = J2.copy()
    bad[5] = bad[4]
    out = ft.worst_case_batch(np.stack([J2, bad]), 1)
    assert np.isfinite(out[0]) and np.isnan(out[1])


def test_singular_and_nonredundant_errors():
    J = np.zeros((6, 7))
    J[:5, :5] = np.eye(5)
    with pytest.raises(ft.SingularConfigurationError) as e:
        ft.analyze(J)
    assert e.value.rank == 5 and e.value.rows == 6
    with pytest.raises(ft.NotRedundantError):
        ft.analyze(np.eye(6))
    with pytest.raises(ft.InputError):
        ft.analyze(np.ones((6, 7)) * np.nan)
    with pytest.raises(ft.InputError):
        ft.analyze(np.random.default_rng(0).normal(size=(6, 7)), max_failures=0)


@pytest.mark.parametrize("f", [1, 2, 3, 4])
def test_adjugate_identity_also_for_singular_blocks(f):
    from fault_tolerance.core.minors import adjugate

    rng = np.random.default_rng(f)
    X = rng.normal(size=(5, f, f))
    A = X @ np.swapaxes(X, -1, -2)
    A[0] = np.outer(X[0, :, 0], X[0, :, 0])  # rank 1: det 0, adjugate still defined
    adj = adjugate(A)
    np.testing.assert_allclose(A @ adj, np.linalg.det(A)[:, None, None] * np.eye(f), atol=1e-10)


@settings(max_examples=40, deadline=None)
@given(jacobians())
def test_worst_case_names_the_first_of_its_ties(data):
    J, _ = data
    n = J.shape[1]
    for lvl in ft.analyze(J, max_failures=min(n, 3)).levels:
        tied = np.flatnonzero(lvl.rho <= lvl.rho.min() + 1e-12)
        assert lvl.worst == lvl.rho.min()
        assert lvl.worst_ties == tied.size == lvl.to_dict(indices=False)["worst_ties"]
        assert lvl.worst_subset == tuple(lvl.subsets[tied[0]])


def test_planar4r_pairs_tie_four_ways_and_the_first_is_named():
    # four of the six pairs of Theorem 5's arm have rho = sin(pi/4)/2 exactly; rounding
    # decided which one argmin named ((joint3, joint4) before the ties were counted)
    rep = ft.analyze(ft.load("planar4r", task="planar-position").jacobian(), max_failures=2)
    one, two = rep.levels
    assert one.worst_ties == 4 and one.worst_subset == (0,)
    assert two.worst_ties == 4 and two.worst_subset == (0, 1)
    assert sorted(map(tuple, two.subsets[np.abs(two.rho - two.worst) < 1e-12])) == [
        (0, 1), (0, 3), (1, 2), (2, 3)]


@settings(max_examples=40, deadline=None)
@given(jacobians(), st.integers(0, 2**32 - 1))
def test_rho_from_any_basis_of_the_null_space(data, seed):
    # stop 37's audit: a basis that was not orthonormal gave wrong rho without a word
    J, _ = data
    r = J.shape[1] - J.shape[0]
    N = ft.null_space(J)
    R = np.random.default_rng(seed).normal(size=(r, r)) + 2 * np.eye(r)
    for f in range(1, min(r, 3) + 1):
        want = all_rho_by_deletion(J, f) if f <= 2 else ft.rho_from_null_space(N, f)
        got = ft.rho_from_null_space(N @ R, f)
        assert got == pytest.approx(want, abs=1e-8)
        stacked = ft.rho_from_null_space(np.stack([N, 3.0 * N]), f)
        assert stacked == pytest.approx(np.stack([want, want]), abs=1e-8)


def test_rho_from_a_dependent_basis_is_refused():
    N = ft.null_space(ft.load("table4-8r").jacobian())
    with pytest.raises(ft.InputError, match="linearly dependent") as err:
        ft.rho_from_null_space(np.column_stack([N[:, 0], 2 * N[:, 0]]), 1)
    assert err.value.parameter == "N"


def test_the_table_order_leads_with_the_named_worst_and_scaled_bases_are_bases():
    # stop 37's review: the table led with the set rounding made smallest, beside a
    # headline naming the first tied one; a basis scaled by 1e-200 was called dependent
    rep = ft.analyze(ft.load("planar4r", task="planar-position").jacobian(), max_failures=2)
    two = rep.levels[1]
    assert tuple(two.subsets[two.order()[0]]) == two.worst_subset == (0, 1)
    assert [tuple(two.subsets[k]) for k in two.order()[:4]] == [(0, 1), (0, 3), (1, 2), (2, 3)]
    N = ft.null_space(ft.load("table4-8r").jacobian())
    for scale in (1e-200, 1e200):
        assert ft.rho_from_null_space(scale * N, 2) == pytest.approx(
            ft.rho_from_null_space(N, 2), abs=1e-12)
