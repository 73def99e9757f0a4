"""Every number of Roberts, Yu & Maciejewski (IEEE T-RO 2008) that the analysis reproduces."""

from math import comb, pi, sin, sqrt
from typing import NamedTuple

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.design.null_space import half_circle
from fault_tolerance.ranking.source import resolve_source
from fault_tolerance.robot.loaders.builtin import builtin_robots
from tests.oracles import all_rho_by_deletion

INV_SQRT7 = 1 / sqrt(7)
PAIR_OPT_8 = 2 * sin(pi / 8) / 8  # Theorem 5 for n = 8: 0.0957


def report(name, K=None):
    mech = ft.load(name)
    return ft.analyze(mech.jacobian(), max_failures=K, joint_names=mech.joint_names)


@pytest.mark.parametrize("name", ["table2-7r", "eq11-jacobian", "table1-gsp7"])
def test_7dof_designs_are_optimal_for_one_failure(name):
    rep = report(name)
    assert (rep.n, rep.m, rep.r) == (7, 6, 1)
    rho = rep.level(1).rho
    assert np.all(np.abs(rho - INV_SQRT7) < 2e-3), rho
    assert rep.level(1).bound == pytest.approx(INV_SQRT7, abs=1e-15)
    assert rep.level(1).equally_fault_tolerant
    assert "equally fault tolerant to 1 failure" in rep.verdict()


def test_table2_values_within_table_rounding():
    rho = report("table2-7r").level(1).rho
    # The table has three decimals; its worst case is 0.3775, the optimum 0.37796.
    assert rho.min() >= 0.3775 and rho.max() <= 0.3784


@pytest.mark.parametrize("name", ["table4-8r", "eq26-jacobian", "table3-gsp8"])
def test_8dof_designs_are_optimal_for_two_failures(name):
    rep = report(name, K=2)
    assert (rep.n, rep.r) == (8, 2)
    lvl1, lvl2 = rep.level(1), rep.level(2)
    assert np.all(np.abs(lvl1.rho - 0.5) < 2e-3)
    assert lvl2.worst == pytest.approx(PAIR_OPT_8, abs=1e-3)
    assert lvl2.bound == pytest.approx(1 / sqrt(28), abs=1e-12)  # 0.1890 of eq. (9)
    assert not lvl2.equally_fault_tolerant  # Theorem 2: impossible for an 8-DOF spatial arm


def test_eq26_worst_pair_and_speed():
    rep = report("eq26-jacobian", K=2)
    assert rep.level(2).worst == pytest.approx(0.0955, abs=5e-4)
    # Section VI: 85.03 %, 89.09 %, 67.63 % retained speed for the optimal values (theory),
    # and the printed designs' speeds within their rounding.
    assert ft.theory(7, 6, 1).level(1).speed_optimum == pytest.approx(0.8503, abs=5e-5)
    assert rep.level(1).mean_speed_ratio == pytest.approx(0.8909, abs=5e-4)
    assert rep.level(2).mean_speed_ratio == pytest.approx(0.6763, abs=2e-3)
    assert report("table2-7r").level(1).mean_speed_ratio == pytest.approx(0.8503, abs=5e-4)


def test_eq12_symmetric_null_space():
    rep = report("eq12-jacobian", K=2)
    N12 = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1], [1, 0], [0, 1], [-1, 0], [0, -1]])
    np.testing.assert_allclose(rep.projector, N12 @ N12.T, atol=1e-12)
    np.testing.assert_allclose(rep.level(1).rho, 0.5, atol=1e-12)
    lvl2 = rep.level(2)
    for k, (i, j) in enumerate(lvl2.subsets):
        if (i - j) % 2 == 0:  # two failed struts of the same parity
            assert lvl2.rho[k] == pytest.approx(0.0, abs=1e-12)
        else:
            assert lvl2.rho[k] == pytest.approx(0.25, abs=1e-12)
    assert lvl2.worst == 0.0


@pytest.mark.parametrize("name", ["table2-7r", "table4-8r", "table1-gsp7", "table3-gsp8",
                                  "eq11-jacobian", "eq26-jacobian", "eq12-jacobian"])
def test_sum_of_squares_identity_eq8(name):
    mech = ft.load(name)
    J = mech.jacobian()
    r = mech.n - mech.m
    rep = ft.analyze(J, max_failures=mech.n)
    for lvl in rep.levels:
        assert lvl.sum_squares == pytest.approx(comb(r, lvl.f), abs=1e-9)
        assert lvl.worst <= lvl.bound + 1e-12 <= lvl.best + 2e-12  # eqs. (9) and (10)
        assert lvl.mean <= lvl.bound + 1e-12  # the mean (27) is bounded by (9) too
        np.testing.assert_allclose(lvl.rho**2, all_rho_by_deletion(J, lvl.f) ** 2, atol=1e-12)


#: Half a unit of the paper's third decimal: every printed number is within H of its value.
H = 5e-4

class Misprint(NamedTuple):
    """An entry where the paper contradicts itself: a strut table against its equation."""

    table: str  # the strut table (rows n_i, r_i)
    equation: str  # the Jacobian equation, stored as J^T
    row: int  # the strut (row of J^T)
    col: int  # 0-2: direction, 3-5: moment
    printed: float  # the equation's entry as printed
    wrong: str  # the built-in file holding the misprint, and its row as printed
    row_printed: str
    row_consistent: str  # that row with the digit that makes table and equation agree


MISPRINTS = {
    # eq. (11) prints d_2x = -0.175, Table I n_2x = -0.172; -0.172 satisfies d . m = 0.
    "eq11": Misprint("table1-gsp7", "eq11-jacobian", 1, 0, -0.175, "eq11-jacobian",
                     "-0.175,-0.827,-0.536,0.870,0.023,-0.314",
                     "-0.172,-0.827,-0.536,0.870,0.023,-0.314"),
    # Table III prints r_8x = 0.294, which gives m_8z = 0.2742; eq. (26) prints 0.277, which
    # r_8x = 0.297 gives (and which eq. (25)'s null space confirms).
    "table3": Misprint("table3-gsp8", "eq26-jacobian", 7, 5, 0.277, "table3-gsp8",
                       "0.163,0.978,-0.131,0.294,0.082,0.986",
                       "0.163,0.978,-0.131,0.297,0.082,0.986"),
}


def strut_lines(struts: np.ndarray) -> np.ndarray:
    """Rows [n_i, r_i x n_i] (Pluecker lines) of a printed strut table, shape (n, 6)."""
    return np.hstack([struts[:, :3], np.cross(struts[:, 3:], struts[:, :3])])


def rounding_bound(struts: np.ndarray) -> np.ndarray:
    """How far the equation's printed J^T may be from strut_lines(struts), entry by entry.

    Both are printed to three decimals: each printed number is within H = 5e-4 of its exact
    value. A direction is printed twice (once in each), so two printings of one value differ
    by at most 2H. A moment m_k = r_i n_j - r_j n_i computed from printed r', n' (r = r' + e,
    |e| <= H) is off by at most H (|r_i'| + |n_j'| + |r_j'| + |n_i'|) + 2 H^2 (each product
    ab - a'b' = a' e_b + b' e_a + e_a e_b), and the equation's printed moment by H more.
    """
    a = np.abs(struts)
    out = np.empty_like(struts)
    out[:, :3] = 2 * H
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        out[:, 3 + k] = H * (a[:, 3 + i] + a[:, j] + a[:, 3 + j] + a[:, i]) + 2 * H * H + H
    return out


@pytest.mark.parametrize("key", sorted(MISPRINTS))
def test_strut_tables_match_their_equations_except_one_misprint_each(key):
    """Table I gives eq. (11) and Table III gives eq. (26) (rows [n_i, r_i x n_i]) within the
    three-decimal rounding bound, except at one entry each, where the paper contradicts
    itself by more than rounding can explain (docs/analyze.md, "The paper, reproduced")."""
    mis = MISPRINTS[key]
    struts = ft.load(mis.table).struts  # the table as printed
    eq = ft.load(mis.equation).jacobian().T  # the equation as printed, J^T
    assert eq[mis.row, mis.col] == mis.printed
    excess = np.abs(strut_lines(struts) - eq) / rounding_bound(struts)
    assert np.argwhere(excess > 1).tolist() == [[mis.row, mis.col]]
    assert excess[mis.row, mis.col] > 2  # 3.0 (eq. 11: 0.003 / 0.001), 2.25 (0.0028 / 0.00126)
    excess[mis.row, mis.col] = 0
    assert excess.max() < 0.6  # every other entry well inside the bound (0.58, 0.59)


def test_eq11_misprint_breaks_the_line_condition():
    # Column 2 of eq. (11) as printed has d . m = -0.0030, over twice what rounding allows
    # (|d'.m' - d.m| <= H (sum |d_i'| + sum |m_i'|) + 3 H^2); Table I's -0.172 satisfies it.
    J = ft.load("eq11-jacobian").jacobian()
    fixed = J.copy()
    fixed[0, 1] = -0.172
    for M, worst_ratio in ((J, 2.16), (fixed, 0.38)):
        d, m = M[:3], M[3:]
        ratio = np.abs((d * m).sum(0)) / (H * (np.abs(d).sum(0) + np.abs(m).sum(0)) + 3 * H * H)
        assert ratio.max() == pytest.approx(worst_ratio, abs=5e-3)
    assert int(np.argmax(np.abs((J[:3] * J[3:]).sum(0)))) == 1


def test_eq26_printed_moment_is_the_consistent_one():
    # Eq. (26) realizes Theorem 5's null space, eq. (25) (half_circle(8), exact): J N = 0 up
    # to the rounding of J, |(J N)_ij| <= H sum_k |N_kj| = 1.26e-3. The printed 0.277 passes
    # (6.8e-4); the 0.274 of Table III's r_8 x n_8 fails (1.59e-3).
    N = half_circle(8)
    limit = H * np.abs(N).sum(axis=0).max()
    assert limit == pytest.approx(1.257e-3, abs=1e-6)
    J = ft.load("eq26-jacobian").jacobian()
    residual = np.abs(J @ N).max()
    assert residual == pytest.approx(6.77e-4, abs=5e-6) and residual < limit
    J[5, 7] = 0.274
    residual = np.abs(J @ N).max()
    assert residual == pytest.approx(1.59e-3, abs=5e-6) and residual > limit


def corrected_copy(tmp_path, key):
    """The built-in CSV holding a misprint, with its one digit corrected, in tmp_path."""
    mis = MISPRINTS[key]
    text = builtin_robots()[mis.wrong].read_text(encoding="utf-8")
    assert text.count(mis.row_printed) == 1
    path = tmp_path / f"{mis.wrong}-corrected.csv"
    path.write_text(text.replace(mis.row_printed, mis.row_consistent), encoding="utf-8")
    return path


def test_corrected_copies_agree_and_move_the_worst_rho(tmp_path):
    # docs/analyze.md: eq. (11)'s worst rho 0.3772 is 0.3777 with -0.172; Table III's worst
    # pair 0.0952 is 0.0955 (as eq. (26) and Table IV) with r_8x = 0.297.
    eq11_path, table3_path = corrected_copy(tmp_path, "eq11"), corrected_copy(tmp_path, "table3")
    t1, t3 = ft.load("table1-gsp7").struts, ft.load(str(table3_path)).struts
    eq11, eq26 = ft.load(str(eq11_path)).jacobian().T, ft.load("eq26-jacobian").jacobian().T
    assert np.all(np.abs(eq11 - strut_lines(t1)) <= rounding_bound(t1))  # no entry left out
    assert np.all(np.abs(eq26 - strut_lines(t3)) <= rounding_bound(t3))
    assert report("eq11-jacobian").level(1).worst == pytest.approx(0.3772, abs=5e-5)
    assert report(str(eq11_path)).level(1).worst == pytest.approx(0.3777, abs=5e-5)
    assert report("table3-gsp8", K=2).level(2).worst == pytest.approx(0.0952, abs=5e-5)
    fixed3 = report(str(table3_path), K=2).level(2).worst
    assert fixed3 == pytest.approx(0.0955, abs=5e-5)
    assert fixed3 == pytest.approx(report("eq26-jacobian", K=2).level(2).worst, abs=3e-5)
    # docs/rank.md: rank cleans eq. (11) to exact lines: rho_1 0.376986 as printed, 0.377638
    # corrected (the rest of the way to 1/sqrt(7) = 0.377964 is the rounding).
    for source, worst in (("eq11-jacobian", 0.376986), (str(eq11_path), 0.377638)):
        rep = ft.analyze(resolve_source(source).jacobian)
        assert rep.level(1).worst == pytest.approx(worst, abs=5e-7)


def test_paper_jacobians_are_orthogonal_gsps():
    for name, cond in (("eq11-jacobian", 1.191), ("eq26-jacobian", 1.060)):
        J = ft.load(name).jacobian()
        JJt = J @ J.T
        off = JJt - np.diag(np.diag(JJt))
        assert np.abs(off).max() < 1e-2
        assert np.linalg.cond(J) == pytest.approx(cond, abs=1e-3)


def test_theorem5_null_space_worst_pair():
    # Theorem 5's null space (ft.design's half_circle, eq. 24) is eq. (25) as printed, and its
    # worst pair is the paper's 0.0957, which is also what the theory reports as the optimum.
    N = half_circle(8)
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(N, [[0.5, 0], [0.462, 0.191], [0.354, 0.354], [0.191, 0.462],
                                   [0, 0.5], [-0.191, 0.462], [-0.354, 0.354], [-0.462, 0.191]],
                               atol=5e-4)  # eq. (25)
    worst = ft.rho_from_null_space(N, 2).min()
    assert worst == pytest.approx(0.0957, abs=5e-5)
    assert ft.theory(8, 6, 2).level(2).optimum == pytest.approx(worst, abs=1e-12)
