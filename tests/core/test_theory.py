"""Theory checks: bounds (9)-(10), Theorems 1-4, eqs. (20)-(22), Section II-B, Section VI."""

from __future__ import annotations

import itertools
from fractions import Fraction
from math import comb

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.theory import (
    dimension_count,
    effective_count,
    equal_fault_tolerance,
    integrality,
    optimum,
    spatial_integrality_candidates,
    theory,
)
from fault_tolerance.design.null_space import (
    equal_norm_frame,
    equal_null_vector,
    harmonic_frame,
    icosahedral_frame,
)
from fault_tolerance.design.synthesis import (
    _project,
    _residual_jacobian,
    _residuals,
    complement_basis,
    line_residuals,
    synthesize,
)
from fault_tolerance.errors import DesignError


def clebsch_null_space() -> np.ndarray:
    """16 x 10 N whose projector is (5 I - S)/8, S the Seidel matrix of the Clebsch graph."""
    verts = list(itertools.product([0, 1], repeat=4))
    A = np.array([[int(sum(a != b for a, b in zip(u, v)) in (1, 4)) for v in verts]
                  for u in verts])
    S = np.ones((16, 16)) - np.eye(16) - 2 * A
    w, V = np.linalg.eigh((5 * np.eye(16) - S) / 8)
    return V[:, w > 0.5]


def test_bounds_per_level_are_eq_9():
    rep = theory(8, 6, 2)
    assert [lvl.bound for lvl in rep.levels] == pytest.approx([0.5, 1 / np.sqrt(28)])
    for n, m, K in [(7, 6, 1), (9, 6, 3), (10, 6, 4)]:
        for lvl in theory(n, m, K).levels:
            assert lvl.bound == pytest.approx(np.sqrt(comb(n - m, lvl.f) / comb(n, lvl.f)))
            assert lvl.bound == ft.bound(n, n - m, lvl.f)


def test_bounds_hold_on_random_jacobians():
    rng = np.random.default_rng(4)
    for _ in range(20):
        n = int(rng.integers(7, 11))
        rep = ft.analyze(rng.standard_normal((6, n)), max_failures=min(n - 6, 3))
        for lvl, th in zip(rep.levels, theory(n, 6, len(rep.levels)).levels):
            assert lvl.worst <= th.bound + 1e-12  # (9)
            assert lvl.best >= th.bound - 1e-12  # (10)


def test_integrality_leaves_1_3_6_10():
    # Section IV: of the divisors of 180, q of eq. (22) is an integer only for r = 1, 3, 6, 10.
    assert spatial_integrality_candidates(500) == [1, 3, 6, 10]
    for r in range(1, 60):
        q22 = (r - 6) * np.sqrt((r + 5) / (6 * r))
        c = integrality(r + 6, 6)
        assert float(c.q_squared) == pytest.approx(q22**2)
        if c.integer:  # the signed q of eq. (22)
            assert c.q == pytest.approx(q22)


def test_parity_removes_r3_and_keeps_6_and_10():
    c3, c6, c10 = integrality(9, 6), integrality(12, 6), integrality(16, 6)
    assert (c3.q, c3.integer, c3.parity) == (-2, True, False)  # Section IV: q = -2
    assert (c6.q, c6.parity) == (0, True)
    assert (c10.q, c10.parity) == (2, True)
    assert integrality(13, 6).q_squared == Fraction(2, 7)


@pytest.mark.parametrize(
    "n, m, f, expected, word",
    [
        (7, 6, 1, True, "Section III"),
        (8, 6, 2, False, "Theorem 2"),
        (3, 1, 2, True, "Theorems 2, 3"),
        (5, 1, 4, True, "m = 1"),
        (9, 6, 3, False, "Theorem 3"),
        (9, 6, 2, False, "parity"),
        (12, 6, 2, False, "Theorem 4"),
        (16, 6, 2, False, "Theorem 4"),
        (13, 6, 2, False, "(20)-(22)"),
        (7, 6, 2, False, "f = 2 > r = 1"),
        (6, 3, 2, True, "icosahedron"),
        (10, 3, 2, False, "(20)-(22)"),
        (10, 5, 2, None, "open"),
    ],
)
def test_equal_fault_tolerance(n, m, f, expected, word):
    possible, reason = equal_fault_tolerance(n, m, f)
    assert possible is expected
    assert word in reason


def test_n6_m3_is_decided_by_the_task():
    assert equal_fault_tolerance(6, 3, 2, "position")[0] is True
    assert equal_fault_tolerance(6, 3, 2, "orientation")[0] is True
    possible, reason = equal_fault_tolerance(6, 3, 2, "planar")
    assert possible is False and "planar" in reason
    assert theory(6, 3, 2).level(2).optimum == pytest.approx(1 / np.sqrt(5))
    assert theory(6, 3, 2, task="planar").level(2).optimum is None


def test_icosahedral_frame_is_equally_fault_tolerant_to_pairs():
    N = icosahedral_frame()
    assert np.allclose(N.T @ N, np.eye(3), atol=1e-12)
    rho2 = ft.rho_from_null_space(N, 2)
    assert rho2 == pytest.approx(np.full(15, ft.bound(6, 3, 2)), abs=1e-12)
    # an orientation arm (unit axes): J = sqrt(2) U^T has unit columns and null space N
    U = complement_basis(N)
    assert ft.rho_from_null_space(U, 2) == pytest.approx(np.full(15, 1 / np.sqrt(5)))
    J = U.T * np.sqrt(2.0)
    assert np.allclose(np.linalg.norm(J, axis=0), 1.0)
    assert np.allclose(J @ N, 0, atol=1e-12)
    rep = ft.analyze(J, max_failures=2)
    assert rep.levels[1].worst == pytest.approx(theory(6, 3, 2).level(2).bound)


def test_no_planar_revolute_jacobian_has_the_icosahedral_null_space():
    # The yaw row of a planar revolute Jacobian is +-1 per column and lies in the row space
    # span(U); six equiangular lines in R^3 are unique up to rotation, so checking every sign
    # pattern s (up to a global sign) of U a = s decides it: no solution.
    U = complement_basis(icosahedral_frame())
    residuals = []
    for signs in itertools.product([1.0, -1.0], repeat=5):
        s = np.r_[1.0, signs]
        a, *_ = np.linalg.lstsq(U, s, rcond=None)
        residuals.append(np.linalg.norm(U @ a - s))
    assert min(residuals) > 0.5
    # the angle of the argument: cos = (1/sqrt(5) - 1/3) * 3/2
    assert (1 / np.sqrt(5) - 1 / 3) * 1.5 == pytest.approx(0.1708, abs=1e-4)


def test_design_n6_m3_reaches_the_bound():
    d = ft.design_robot(6, 3, 2, starts=4, seed=0)
    assert d.levels[1].worst == pytest.approx(d.levels[1].bound, abs=1e-6)


def test_no_spatial_arm_is_equally_fault_tolerant_to_two_failures():
    # Theorem 4 for every r: nothing is left possible or undecided for m = 6.
    for r in range(2, 40):
        assert equal_fault_tolerance(r + 6, 6, 2)[0] is False


def test_eq_20_on_the_clebsch_projector():
    # The r = 10 case that integrality and parity leave: the Clebsch graph gives a projector of
    # the form (16) with q = -2 in eq. (20); every pair rho equals the bound (9).
    N = clebsch_null_space()
    n, r = N.shape
    P = N @ N.T
    a = r / n
    b = np.sqrt(r * (n - r) / (n - 1)) / n
    assert np.allclose(np.diag(P), a)
    off = P[~np.eye(n, dtype=bool)]
    assert np.allclose(np.abs(off), b)
    D = np.diag(np.sign(P[0]) * np.r_[1.0, np.ones(n - 1)])
    D[0, 0] = 1.0
    Q = D @ P @ D  # first row a, b, b, ...
    assert np.allclose(Q[0, 1:], b)
    for j in range(1, n):
        col = np.delete(Q[:, j], j)
        q = int(np.sum(col > 0)) - int(np.sum(col < 0)) - 1
        assert q == pytest.approx((1 - 2 * a) / b)  # eq. (21): -2
    assert ft.rho_from_null_space(N, 2) == pytest.approx(np.full(comb(16, 2), ft.bound(16, 10, 2)))


def test_clebsch_null_space_has_no_full_rank_line_jacobian_found():
    res = synthesize(clebsch_null_space(), starts=2, seed=0)
    assert not res.success
    assert "singular" in res.message


def test_theorem_4_r10_every_line_jacobian_of_the_clebsch_null_space_is_singular():
    # The evidence behind keeping Theorem 4 for r = 10: projecting random starts onto the line
    # conditions (|d_i| = 1, d_i . m_i = 0, J N = 0) always ends at a J whose moment rows lie in
    # the row space of its direction rows: rank [D; M] = rank D = 3.
    N = clebsch_null_space()
    U = complement_basis(N)
    rng = np.random.default_rng(1)
    for _ in range(4):
        Q, _ = np.linalg.qr(rng.standard_normal((6, 6)))
        A = _project(np.sqrt(16 / 3) * Q, U, False, iterations=200)
        assert np.max(np.abs(_residuals(A, U, False))) < 1e-10
        J = A @ U.T
        assert np.allclose(line_residuals(J), 0, atol=1e-10)
        assert np.allclose(J @ N, 0, atol=1e-10)
        assert np.linalg.matrix_rank(J[:3], tol=1e-8) == 3
        assert np.linalg.matrix_rank(J, tol=1e-8) == 3
    reason = equal_fault_tolerance(16, 6, 2)[1]
    assert "Clebsch" in reason and "rank [D; M] = 3" in reason


def test_effective_count_17_minus_2r():
    for r in range(1, 14):
        gauge, eff = effective_count(6 + r, 6)
        assert (gauge, eff) == (7, 17 - 2 * r)
        rep = theory(6 + r, 6, 1)
        assert rep.free_parameters == 24 - 2 * r and rep.free_parameters_effective == 17 - 2 * r
        assert any("effective" in w for w in rep.warnings) == (r > 8 and 24 - 2 * r >= 0)
    assert "the paper's count" in theory(9, 6, 1).summary()[0]


def test_special_null_space_beyond_the_effective_count():
    # r = 9 has 17 - 18 = -1 effective parameters, yet the harmonic frame is realizable.
    res = synthesize(harmonic_frame(15, 9), starts=4, seed=0)
    assert res.success
    assert np.allclose(line_residuals(res.jacobian), 0, atol=1e-8)
    assert np.linalg.matrix_rank(res.jacobian) == 6


def test_dimension_counts_section_2b():
    assert dimension_count(7, 6) == (22, 7, 8)
    assert dimension_count(8, 6) == (20, 5, 6)
    for r in range(1, 20):
        free, ortho, ind = dimension_count(6 + r, 6)
        assert (free, ortho, ind) == (24 - 2 * r, 9 - 2 * r, 10 - 2 * r)
    assert dimension_count(5, 3, "planar")[0] == 6 - 2
    rep = theory(19, 6, 1)
    assert rep.free_parameters == -2
    assert any("negative" in w for w in rep.warnings)
    assert not theory(8, 6, 2).warnings


def test_orthogonal_count_is_10_minus_2r_at_a_solution():
    # One of the 15 conditions of J J^T diagonal is implied by the lines (sum_i d_i.m_i =
    # tr(D M^T)), so the solution set near a feasible orthogonal J has dimension 10 - 2r.
    N = equal_null_vector(7)
    res = synthesize(N, orthogonal=True, seed=0, starts=1)
    assert res.success
    U = complement_basis(N)
    A = res.jacobian @ U
    S = A @ A.T
    iu = np.triu_indices(6, 1)
    assert np.allclose(S[iu], 0, atol=1e-9)
    rows = [_residual_jacobian(A, U, False)]
    g = np.zeros((15, 6, 6))
    for c, (i, j) in enumerate(zip(*iu)):
        g[c, i] += A[j]
        g[c, j] += A[i]
    rows.append(g.reshape(15, 36))
    rank = np.linalg.matrix_rank(np.vstack(rows), tol=1e-8)
    assert 36 - rank == 10 - 2 * 1
    assert np.allclose(line_residuals(res.jacobian), 0, atol=1e-10)


def test_speed_retained_section_6():
    assert theory(7, 6, 1).levels[0].speed_optimum == pytest.approx(0.8503, abs=5e-5)
    lv = theory(8, 6, 2).levels
    assert lv[0].speed_optimum == pytest.approx(0.8909, abs=5e-5)
    assert lv[1].speed_optimum == pytest.approx(0.6763, abs=5e-5)
    assert lv[1].speed_bound == pytest.approx((1 / np.sqrt(28)) ** (1 / 6))


def test_known_optima():
    assert optimum(8, 6, 2) == pytest.approx(2 * np.sin(np.pi / 8) / 8)
    assert optimum(9, 6, 2) is None
    assert optimum(4, 1, 3) == pytest.approx(ft.bound(4, 3, 3))
    assert optimum(7, 6, 2) == 0.0


def test_report_dict_and_summary():
    rep = theory(8, 6, 2)
    d = rep.to_dict()
    assert d["free_parameters"] == 20 and d["levels"][1]["equal_possible"] is False
    assert any("Theorem 2" in line for line in rep.summary())
    assert rep.level(2).optimum == pytest.approx(0.0957, abs=1e-4)
    with pytest.raises(DesignError):
        rep.level(3)


@pytest.mark.parametrize("args", [(6, 6, 1), (7, 6, 0), (7, 0, 1), (7, 6, 1, "nope"),
                                  (7, 6, 1, "planar")])
def test_bad_input(args):
    with pytest.raises(DesignError):
        theory(*args)


@pytest.mark.slow  # three multi-start syntheses of 14-15 lines
def test_generic_realizability_ends_at_r_8_not_12():
    # Random equal-norm null spaces: realizable at n = 14 (17 - 2r = 1), not at n = 15
    # (17 - 2r = -1) although the paper's count 24 - 2r = 6 is positive; the special harmonic
    # frames behave the other way round (n = 15 realizable, n = 14 not).
    rng = np.random.default_rng(0)
    assert synthesize(equal_norm_frame(rng.standard_normal((14, 8))), starts=3, seed=0).success
    res = synthesize(equal_norm_frame(rng.standard_normal((15, 9))), starts=3, seed=0)
    assert not res.success and "17 - 2r" in res.message and "not realizable" in res.message
    assert not synthesize(harmonic_frame(14, 8), starts=3, seed=0).success
