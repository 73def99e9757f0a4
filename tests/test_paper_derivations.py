"""The derivations of Roberts, Yu & Maciejewski (IEEE T-RO 2008), number by number.

Theorem 1 and (A4)/(A5), eq. (14), eqs. (17)/(18), Theorem 3's eigenvalues, Section IV's
6 q^2 = r^2 - 7r - 24 + 180/r and its 18 divisors, and the strut reversals of Figs. 1, 2, 5
and 6, each against what the library computes (designs, rho, bounds, theory verdicts).
Theorem 4 for r = 6 is in tests/core/test_theory.py.
"""

from __future__ import annotations

import itertools
from fractions import Fraction
from math import comb

import numpy as np
import pytest
from numpy.polynomial import Polynomial

import fault_tolerance as ft
from fault_tolerance.core.theory import equal_fault_tolerance, integrality, theory
from fault_tolerance.design.null_space import icosahedral_frame, optimal_null_space


def equal_levels(N: np.ndarray) -> list[int]:
    """The f at which every rho of the null space N equals the bound (9), to 1e-9."""
    n, r = N.shape
    return [f for f in range(1, r + 1)
            if np.allclose(ft.rho_from_null_space(N, f), ft.bound(n, r, f), atol=1e-9)]


#: The library's optimal designs, as null spaces (built when a test asks for one).
DESIGNS = {
    "3R, m = 1": lambda: ft.null_space(ft.design_robot(3, 1, 2).jacobian),
    "5R, m = 1": lambda: ft.null_space(ft.design_robot(5, 1, 3).jacobian),
    "6, r = 3 (icosahedral)": icosahedral_frame,
    "7, r = 1": lambda: optimal_null_space(7, 1, 1),
    "8, r = 2 (Theorem 5)": lambda: optimal_null_space(8, 2, 2),
}


def test_the_designs_are_equally_fault_tolerant_where_the_paper_says():
    levels = {name: equal_levels(make()) for name, make in DESIGNS.items()}
    assert levels == {"3R, m = 1": [1, 2], "5R, m = 1": [1, 2, 3, 4],
                      "6, r = 3 (icosahedral)": [1, 2], "7, r = 1": [1],
                      "8, r = 2 (Theorem 5)": [1]}


@pytest.mark.parametrize("name", list(DESIGNS))
def test_theorem_1_a2_a4_a5_on_the_designs(name):
    # For every f at which the design is equally fault tolerant and every choice of the f
    # failed joints (put first), the QR form (A1) of N^T has |N_ff|^2 = (r-f+1)/(n-f+1) (A4),
    # rho^2 = |N_11 ... N_ff|^2 (A2), and rho^2 of the first f - 1 = rho^2 / |N_ff|^2 =
    # C(r, f-1)/C(n, f-1) (A5): equal fault tolerance to f gives it to f - 1 (Theorem 1).
    N = DESIGNS[name]()
    n, r = N.shape
    levels = equal_levels(N)
    for f in levels:
        assert f == 1 or f - 1 in levels  # Theorem 1, on the library's rho
        rho_f = dict(zip(itertools.combinations(range(n), f), ft.rho_from_null_space(N, f)))
        for failed in itertools.islice(itertools.permutations(range(n), f), 60):
            order = list(failed) + [j for j in range(n) if j not in failed]
            R = np.linalg.qr(N.T[:, order])[1]  # (A1): upper triangular, r x n
            diag2 = np.diag(R)[:f] ** 2
            assert diag2[-1] == pytest.approx((r - f + 1) / (n - f + 1), abs=1e-12)  # (A4)
            assert np.prod(diag2) == pytest.approx(rho_f[tuple(sorted(failed))] ** 2,
                                                   abs=1e-12)  # (A2)
            assert np.prod(diag2) == pytest.approx(comb(r, f) / comb(n, f), abs=1e-12)
            before = 1.0 if f == 1 else ft.bound(n, r, f - 1) ** 2  # no failure: rho = 1
            assert np.prod(diag2[:-1]) == pytest.approx(before, abs=1e-12)  # (A5)


def test_eq_14_canonical_form_for_r_2():
    # The only design equally fault tolerant to two failures with r = 2 (Theorem 2): J is
    # 1 x 3, [+-alpha +-alpha +-alpha]; in the form (14) |N_11| = sqrt(2/n), the other
    # columns [+-alpha, +-beta] with alpha = sqrt((n-2)/(n(n-1))), beta = 1/sqrt(n-1).
    J = ft.design_robot(3, 1, 2).jacobian
    assert np.allclose(np.abs(J), np.abs(J[0, 0]))
    R = np.linalg.qr(ft.null_space(J).T)[1]
    n = 3
    assert R[1, 0] == 0.0
    assert abs(R[0, 0]) == pytest.approx(np.sqrt(2 / n), abs=1e-12)
    assert np.abs(R[0, 1:]) == pytest.approx([np.sqrt((n - 2) / (n * (n - 1)))] * 2, abs=1e-12)
    assert np.abs(R[1, 1:]) == pytest.approx([1 / np.sqrt(n - 1)] * 2, abs=1e-12)
    # For n = 8 (Theorem 5's optimum) |N_11| = sqrt(2/n) still holds (equal to one failure),
    # and rho_1j = |N_11 N_2j|, but the |N_2j| are not all 1/sqrt(n - 1): the pair bound fails.
    N = optimal_null_space(8, 2, 2)
    R = np.linalg.qr(N.T)[1]
    assert abs(R[0, 0]) == pytest.approx(np.sqrt(2 / 8), abs=1e-12)
    pairs_with_1 = ft.rho_from_null_space(N, 2)[:7]  # (0, 1), ..., (0, 7)
    assert pairs_with_1 == pytest.approx(np.abs(R[0, 0] * R[1, 1:]), abs=1e-12)
    assert np.ptp(np.abs(R[1, 1:])) > 0.1
    # the pigeonhole step: n - 1 >= 3 columns [+-alpha, +-beta] make some pair rho = 0
    for n in (4, 5):
        a, b = np.sqrt((n - 2) / (n * (n - 1))), 1 / np.sqrt(n - 1)
        for signs in itertools.product([1, -1], repeat=n - 1):
            N = np.array([[np.sqrt(2 / n), 0]] + [[a, s * b] for s in signs])  # rows of N
            P = N @ N.T
            minors = [np.linalg.det(P[np.ix_(p, p)]) for p in itertools.combinations(range(n), 2)]
            assert min(minors) == pytest.approx(0.0, abs=1e-12)


def test_eq_17_18_factorization_and_n_3():
    # (17): the 3 x 3 principal minors of (16); (18): their product factorized. The
    # polynomials are homogeneous of degree 3 and 6 in (a, b), so b = 1 is an exact check.
    rng = np.random.default_rng(0)
    for a, b in rng.standard_normal((10, 2)):
        for s in (1, -1):
            M = np.array([[a, b, b], [b, a, s * b], [b, s * b, a]])
            assert np.linalg.det(M) == pytest.approx(a**3 - 3 * a * b**2 + s * 2 * b**3)
    x = Polynomial([0, 1])  # a, with b = 1
    product = (x**3 - 3 * x + 2) * (x**3 - 3 * x - 2)
    assert product == (x - 1) ** 2 * (x + 2) * (x + 1) ** 2 * (x - 2)
    assert product == (x**2 - 1) ** 2 * (x**2 - 4)
    # a = r/n, b^2 = r(n - r)/(n^2 (n - 1)), r = 2: n^2 (n - 1) (a^2 - b^2) = r^2 (n - 1) -
    # r (n - r) has the root n = 0; n^2 (n - 1) (a^2 - 4b^2) has the root n = 3
    n, r = Polynomial([0, 1]), 2
    assert (r**2 * (n - 1) - r * (n - r)).roots() == pytest.approx([0.0])
    assert (r**2 * (n - 1) - 4 * r * (n - r)).roots() == pytest.approx([3.0])
    # the library: possible at n = 3, m = 1 (a design at the bound), impossible for n > 3
    assert equal_fault_tolerance(3, 1, 2)[0] is True
    P = ft.null_space(ft.design_robot(3, 1, 2).jacobian)
    P = P @ P.T
    assert np.abs(P[~np.eye(3, dtype=bool)]) == pytest.approx([1 / 3] * 6, abs=1e-12)  # b
    assert np.diag(P) == pytest.approx([2 / 3] * 3, abs=1e-12)  # a = 2b
    assert [equal_fault_tolerance(n, n - 2, 2)[0] for n in range(4, 12)] == [False] * 8


def test_theorem_3_eigenvalues_and_r_n_minus_1():
    # (A7) P = (a - b) I + b 1 1^T: eigenvalues a - b (n - 1 times), a + (n - 1) b; (A8)
    # (a + b) I - b v v^T: a + b (n - 1 times), a - (n - 1) b. With b of eq. (22)'s sign
    # (b < 0), a - b = 1 only for r = n - 1, and then a + (n - 1) b = 0.
    for n in range(3, 13):
        for r in range(2, n):
            a, b = r / n, -np.sqrt(r * (n - r) / (n - 1)) / n
            A7 = (a - b) * np.eye(n) + b * np.ones((n, n))
            v = np.r_[-1.0, np.ones(n - 1)]
            A8 = (a + b) * np.eye(n) - b * np.outer(v, v)
            assert np.linalg.eigvalsh(A7) == pytest.approx(sorted([a - b] * (n - 1) +
                                                                   [a + (n - 1) * b]))
            assert np.linalg.eigvalsh(A8) == pytest.approx(sorted([a + b] * (n - 1) +
                                                                   [a - (n - 1) * b]))
            assert 0 < a + b < 1  # (A8) is never a projector
            assert np.isclose(a - b, 1) == (r == n - 1)
            if r == n - 1:
                assert a + (n - 1) * b == pytest.approx(0.0, abs=1e-12)
    # the library: f = 3 only with m = 1, and its m = 1 design has P of the form (A7)
    assert [equal_fault_tolerance(n, m, 3)[0] for n, m in ((5, 1), (6, 2), (9, 6), (7, 3))] \
        == [True, False, False, False]
    N = ft.null_space(ft.design_robot(5, 1, 3).jacobian)
    assert np.linalg.eigvalsh(N @ N.T) == pytest.approx([0, 1, 1, 1, 1], abs=1e-12)
    assert ft.rho_from_null_space(N, 3) == pytest.approx(np.full(10, ft.bound(5, 4, 3)))


def test_section_4_six_q_squared_and_the_18_divisors_of_180():
    # 6 q^2 = r^2 - 7r - 24 + 180/r, exactly, from the library's q^2 (eq. 22, m = 6)
    for r in range(1, 301):
        six_q2 = 6 * integrality(r + 6, 6).q_squared
        assert six_q2 == r * r - 7 * r - 24 + Fraction(180, r)
        if 180 % r:
            assert six_q2.denominator != 1  # so q is not an integer
    divisors = [r for r in range(1, 181) if 180 % r == 0]
    assert len(divisors) == 18
    assert divisors == sorted(2**i * 3**j * 5**k for i in range(3) for j in range(3)
                              for k in range(2))
    candidates = [r for r in divisors if integrality(r + 6, 6).integer]
    assert candidates == [1, 3, 6, 10]
    assert [integrality(r + 6, 6).q for r in candidates] == [-5, -2, 0, 2]  # q = -2 at r = 3
    # parity: q + r = 2 n1 - 6 is even; r = 3 fails it, r = 6 and 10 pass (Theorem 4 is left)
    assert [integrality(r + 6, 6).parity for r in (3, 6, 10)] == [False, True, True]
    assert [theory(r + 6, 6, 2).integrality.q for r in (3, 6, 10)] == [-2, 0, 2]  # theory 9


#: The struts whose n_i the figures reverse (1-based), per equation.
FIGURES = [
    ("eq11-jacobian", "table1-gsp7", "Fig. 1", [2, 4, 6, 7]),
    ("eq11-jacobian", "table1-gsp7", "Fig. 2", [2, 3, 4, 5]),
    ("eq26-jacobian", "table3-gsp8", "Fig. 5", [2, 3, 4, 5]),
    ("eq26-jacobian", "table3-gsp8", "Fig. 6", [2, 3, 6, 7, 8]),
]


@pytest.mark.parametrize("equation, table, figure, struts", FIGURES)
def test_figure_strut_reversals_leave_rho_unchanged(tmp_path, equation, table, figure,
                                                    struts):
    # Reversing n_i multiplies row i of J^T (column i of J) by -1: every rho is unchanged,
    # in the equation and in the strut table with those n_i reversed (loaded from a CSV).
    cols = [s - 1 for s in struts]
    J = ft.load(equation).jacobian()
    K = 2 if J.shape[1] == 8 else 1
    flipped = J.copy()
    flipped[:, cols] *= -1
    S = ft.load(table).struts.copy()
    S[cols, :3] *= -1
    path = tmp_path / f"{table}-{figure[-1]}.csv"
    path.write_text("nx,ny,nz,rx,ry,rz\n" + "\n".join(",".join(f"{v:.3f}" for v in row)
                                                      for row in S) + "\n", encoding="utf-8")
    reversed_table = ft.load(str(path)).jacobian()
    original_table = ft.load(table).jacobian()
    np.testing.assert_allclose(reversed_table[:, cols], -original_table[:, cols], atol=1e-15)
    for before, after in ((J, flipped), (original_table, reversed_table)):
        a, b = ft.analyze(before, max_failures=K), ft.analyze(after, max_failures=K)
        for la, lb in zip(a.levels, b.levels):
            np.testing.assert_allclose(lb.rho, la.rho, atol=1e-12)
