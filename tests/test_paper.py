"""Every number of Roberts, Yu & Maciejewski (IEEE T-RO 2008) that the analysis reproduces."""

from math import comb, pi, sin, sqrt

import numpy as np
import pytest

import fault_tolerance as ft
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
    # Section VI: 85.03 %, 89.09 %, 67.63 % retained speed for the optimal values.
    assert pytest.approx(0.8503, abs=1e-4) == (INV_SQRT7) ** (1 / 6)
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


def test_table1_struts_match_eq11():
    """Table I's strut lines give eq. (11): rows [n_i, r_i x n_i] (to the tables' rounding)."""
    M_struts = ft.load("table1-gsp7").jacobian().T
    M_eq11 = ft.load("eq11-jacobian").jacobian().T
    np.testing.assert_allclose(M_struts, M_eq11, atol=1e-2)
    M3 = ft.load("table3-gsp8").jacobian().T
    M26 = ft.load("eq26-jacobian").jacobian().T
    np.testing.assert_allclose(M3, M26, atol=1e-2)


def test_paper_jacobians_are_orthogonal_gsps():
    for name, cond in (("eq11-jacobian", 1.191), ("eq26-jacobian", 1.060)):
        J = ft.load(name).jacobian()
        JJt = J @ J.T
        off = JJt - np.diag(np.diag(JJt))
        assert np.abs(off).max() < 1e-2
        assert np.linalg.cond(J) == pytest.approx(cond, abs=1e-3)


def test_theorem5_null_space_worst_pair():
    n = 8
    k = np.arange(n)
    N = np.sqrt(2 / n) * np.column_stack([np.cos(pi * k / n), np.sin(pi * k / n)])
    np.testing.assert_allclose(N.T @ N, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(N, [[0.5, 0], [0.462, 0.191], [0.354, 0.354], [0.191, 0.462],
                                   [0, 0.5], [-0.191, 0.462], [-0.354, 0.354], [-0.462, 0.191]],
                               atol=5e-4)  # eq. (25)
    rho2 = ft.rho_from_null_space(N, 2)
    assert rho2.min() == pytest.approx(PAIR_OPT_8, abs=1e-12)
    assert pytest.approx(0.0957, abs=5e-5) == PAIR_OPT_8
