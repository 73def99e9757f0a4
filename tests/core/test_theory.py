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
    half_circle,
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


# Theorem 4, r = 6 (n = 12, m = 6), checked without the verdict's text: equal fault tolerance
# to two failures fixes the projector P = N N^T up to signs, and no projector of that form
# exists.


def equal_projector_constants(n: int, r: int) -> tuple[float, float]:
    """(diagonal, |off-diagonal|) of P when every rho_i and rho_ij is at the bound (9).

    rho_F^2 = det P_FF (the principal minor), so rho_i^2 = P_ii and rho_ij^2 = P_ii P_jj -
    P_ij^2: equal fault tolerance to one and two failures (Theorem 1) gives P_ii = bound_1^2
    and P_ij^2 = bound_1^4 - bound_2^2 (eq. 15).
    """
    a = ft.bound(n, r, 1) ** 2
    return a, float(np.sqrt(a**2 - ft.bound(n, r, 2) ** 2))


def test_rho_is_the_principal_minor_of_the_projector():
    # the identity behind equal_projector_constants, on the library's rho
    N = np.linalg.qr(np.random.default_rng(3).standard_normal((12, 6)))[0]
    P = N @ N.T
    pairs = list(itertools.combinations(range(12), 2))
    minors = [np.linalg.det(P[np.ix_(s, s)]) for s in pairs]
    assert ft.rho_from_null_space(N, 1) ** 2 == pytest.approx(np.diag(P), abs=1e-14)
    assert ft.rho_from_null_space(N, 2) ** 2 == pytest.approx(minors, abs=1e-14)


def test_theorem_4_r6_would_need_a_conference_matrix_of_order_12():
    a, c = equal_projector_constants(12, 6)
    assert a == pytest.approx(1 / 2, abs=1e-15)
    assert ft.bound(12, 6, 2) ** 2 == pytest.approx(15 / 66, abs=1e-15)
    assert c**2 == pytest.approx(1 / 4 - 15 / 66, abs=1e-15)
    assert c**2 == pytest.approx(1 / 44, abs=1e-15)  # c = 1/(2 sqrt(11))
    # P = I/2 + c S (S symmetric, zero diagonal, +-1 off it) gives P^2 - P = c^2 S^2 - I/4,
    # so P is a projector exactly when S^2 = 11 I: S is a symmetric conference matrix.
    rng = np.random.default_rng(0)
    for _ in range(3):
        S = np.triu(rng.choice([-1.0, 1.0], (12, 12)), 1)
        S += S.T
        P = np.eye(12) / 2 + c * S
        np.testing.assert_allclose(P @ P - P, (S @ S - 11 * np.eye(12)) / 44, atol=1e-14)
    assert equal_fault_tolerance(12, 6, 2)[0] is False


def test_the_same_constants_give_the_icosahedral_conference_matrix_at_n6():
    # The control: n = 6, r = 3, where the library says equal fault tolerance is possible;
    # its icosahedral frame has P = I/2 + S/(2 sqrt(5)) with S a conference matrix of order 6.
    a, c = equal_projector_constants(6, 3)
    assert (a, c**2) == pytest.approx((1 / 2, 1 / 20), abs=1e-15)
    P = icosahedral_frame() @ icosahedral_frame().T
    S = (P - a * np.eye(6)) / c
    np.testing.assert_allclose(np.abs(S), 1 - np.eye(6), atol=1e-12)
    np.testing.assert_allclose(S @ S, 5 * np.eye(6), atol=1e-12)
    assert equal_fault_tolerance(6, 3, 2)[0] is True


def normalized_three_rows(n: int) -> tuple[int, int]:
    """(second rows, completions to three rows) of a normalized symmetric conference matrix.

    Conjugating S by a diagonal +-1 matrix keeps it symmetric with S^2 = (n - 1) I, so its
    first row (and column) can be taken as 0, 1, ..., 1. Every second row (1, 0, +-1, ...)
    orthogonal to the first is enumerated, and for each every third row (1, S_23, 0, +-1, ...)
    orthogonal to both (S^2 = (n - 1) I makes distinct rows orthogonal).
    """
    row1 = np.r_[0.0, np.ones(n - 1)]
    signs2 = np.array(list(itertools.product([1.0, -1.0], repeat=n - 2)))
    rows2 = np.hstack([np.ones((len(signs2), 1)), np.zeros((len(signs2), 1)), signs2])
    rows2 = rows2[rows2 @ row1 == 0]
    signs3 = np.array(list(itertools.product([1.0, -1.0], repeat=n - 3)))
    completions = 0
    for row2 in rows2:
        rows3 = np.hstack([np.ones((len(signs3), 1)), np.full((len(signs3), 1), row2[2]),
                           np.zeros((len(signs3), 1)), signs3])
        completions += int(np.sum((rows3 @ row1 == 0) & (rows3 @ row2 == 0)))
    return len(rows2), completions


def test_no_conference_matrix_of_order_12_exists_exhaustively():
    # Order 12: the 252 = C(10, 5) second rows (n1 = n2 = 5 signs each way) have no third row.
    assert normalized_three_rows(12) == (252, 0)
    # the search is not vacuous: orders 6 and 10 (conference matrices exist) have completions,
    # order 8 (none exists, 8 = 0 mod 4 like 12) has none
    assert normalized_three_rows(6)[1] > 0 and normalized_three_rows(10)[1] > 0
    assert normalized_three_rows(8)[1] == 0


def test_no_conference_matrix_of_order_12_by_counting():
    # Rows 1-3 normalized as above, S_23 = s. Count the 9 columns k >= 4 by (S_2k, S_3k):
    # x_{++}, x_{+-}, x_{-+}, x_{--}. Row 2 . row 1 = 0, row 3 . row 1 = 0, row 2 . row 3 = 0
    # and the total give a linear system whose solution is not integral for either s.
    M = np.array([[1, 1, 1, 1], [1, 1, -1, -1], [1, -1, 1, -1], [1, -1, -1, 1]], dtype=float)
    for n, integral in ((12, False), (10, True), (6, True)):
        for s in (1, -1):
            x = np.linalg.solve(M, [n - 3, -s, -s, -1])
            assert np.allclose(x, np.round(x)) is integral
    # s = 1 is the paper's choice (N_23 = a): the five columns with S_2k = -1 split 5/2, 5/2,
    # the paper's n3 = n4 = 5/2
    assert np.linalg.solve(M, [9, -1, -1, -1]) == pytest.approx([3 / 2, 5 / 2, 5 / 2, 5 / 2])
    assert np.linalg.solve(M, [9, 1, 1, -1]) == pytest.approx([5 / 2, 5 / 2, 5 / 2, 3 / 2])


def test_theorem_4_r6_proof_constants_a9_a10():
    # The appendix's row structure of N^T (A1) = the Cholesky factor of P's leading block
    # (N^T upper triangular, first row and N_22 made positive by sign changes).
    a, c = equal_projector_constants(12, 6)
    P3 = np.array([[a, c, c], [c, a, c], [c, c, a]])  # S_12 = S_13 = 1; S_23 = 1 (N_23 = a)
    Nt = np.linalg.cholesky(P3).T  # columns 1-3 of N^T, upper triangular
    sqrt11 = np.sqrt(11)
    assert Nt[0, 0] == pytest.approx(1 / np.sqrt(2), abs=1e-15)
    assert Nt[1, 1] == pytest.approx(np.sqrt(5 / 11), abs=1e-15)  # N_22
    assert Nt[0, 1] == pytest.approx(1 / np.sqrt(22), abs=1e-15)  # N_12 (and every N_1k)
    # (A9): 1/22 + sqrt(5/11) N_2k = +-1/(2 sqrt(11)) for the columns k >= 3
    col = {(s2, s3): np.linalg.solve(Nt.T, c * np.array([1.0, s2, s3]))
           for s2 in (1, -1) for s3 in (1, -1)}
    a9, b9 = col[1, 1][1], col[-1, 1][1]
    assert (a9, b9) == pytest.approx(((sqrt11 - 1) / np.sqrt(220), (-sqrt11 - 1) / np.sqrt(220)))
    assert Nt[1, 2] == pytest.approx(a9)
    # row 1 . row 2 = 0 with n1 + n2 = 10: n1 = n2 = 5
    n12 = np.linalg.solve([[a9, b9], [1, 1]], [-Nt[1, 1], 10])
    assert n12 == pytest.approx([5, 5])
    assert Nt[2, 2] == pytest.approx(np.sqrt(2 / 5 + 1 / (10 * sqrt11)))  # N_33
    alpha, beta = col[1, 1][2], col[1, -1][2]  # N_3k, k = 4..7 (N_2k = a)
    gamma, delta = col[-1, 1][2], col[-1, -1][2]  # N_3k, k = 8..12 (N_2k = b)
    assert gamma == pytest.approx(np.sqrt((44 - sqrt11) / 770)) and delta == pytest.approx(-gamma)
    # (A10): row 3 . row 1 = 0, row 3 . row 2 = 0, n1 + n2 = 4, n3 + n4 = 5
    A10 = np.array([[alpha, beta, gamma, delta], [a9 * alpha, a9 * beta, b9 * gamma, b9 * delta],
                    [1, 1, 0, 0], [0, 0, 1, 1]])
    counts = np.linalg.solve(A10, [-Nt[2, 2], -a9 * Nt[2, 2], 4, 5])
    assert counts[2:] == pytest.approx([5 / 2, 5 / 2])  # n3 = n4 = 5/2: not integers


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
    # Theorem 5: the paper's 0.0957, reached by the half circle of eq. (24) (built by
    # ft.design, not by the closed form optimum returns)
    assert optimum(8, 6, 2) == pytest.approx(0.0957, abs=5e-5)
    assert optimum(8, 6, 2) == pytest.approx(ft.rho_from_null_space(half_circle(8), 2).min(),
                                             abs=1e-12)
    assert optimum(4, 2, 2) == pytest.approx(0.3536, abs=5e-5)  # planar4r, docs/theory.md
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
