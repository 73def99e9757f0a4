"""``Report.condition`` and the accuracy warning of ``analyze`` near a singular configuration.

rho, w and sigma_min were printed to 16 digits near singularities where their 8th was
wrong (audit 39, N): the error grows as machine epsilon times the condition number of the
row-equilibrated Jacobian, and ``analyze`` now says so above ``ILL_CONDITIONED``.
"""

from __future__ import annotations

import numpy as np

import fault_tolerance as ft
from fault_tolerance.core.numerics import ILL_CONDITIONED

#: 1e-8 from a singular configuration of the paper's 7R arm (condition number 9.2e8).
NEAR = [1.7195253809289122, 1.546725496474727, -0.8764061157389049, 1.1876527717967125,
        -1.9426723001636215, -0.38208586105279896, -1.432047851798556]


def test_condition_is_that_of_the_row_equilibrated_jacobian():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(4, 7)) * np.array([[1e3], [1.0], [1e-2], [5.0]])
    E = J / np.linalg.norm(J, axis=1, keepdims=True)
    report = ft.analyze(J)
    assert np.isclose(report.condition, np.linalg.cond(E), rtol=1e-12)
    # scale-free: a change of units of a row does not change it
    assert np.isclose(ft.analyze(J * np.array([[1e-6], [1], [1e4], [1]])).condition,
                      report.condition, rtol=1e-10)
    assert report.to_dict()["condition"] == report.condition
    assert report.accuracy_warning() is None


def test_near_a_singularity_the_loss_of_digits_is_named():
    arm = ft.load("table2-7r")
    report = ft.analyze(arm.jacobian(np.array(NEAR)), 1)
    assert 5e8 < report.condition < 2e9 and report.condition > ILL_CONDITIONED
    text = report.accuracy_warning()
    assert text is not None and "condition number 9.2e+08" in text
    assert "relative errors up to about 2e-07" in text
    # two correct paths differ by about that much here, and by ~1e-15 where J is regular
    wc = ft.worst_case(arm, np.array([NEAR] * 2), 1)
    gap = np.max(np.abs(report.levels[0].rho / wc.rho1[0] - 1))
    assert gap < report.condition * np.finfo(float).eps * 10
    assert ft.analyze(arm.jacobian(arm.q0), 1).accuracy_warning() is None


def test_the_cli_warns_once_on_stderr(run_cli):
    q = ",".join(repr(v) for v in NEAR)
    code, out, err = run_cli("analyze", "table2-7r", "--q", q, "--json")
    assert code == 0
    assert err.count("warning: the Jacobian is ill-conditioned here (condition number "
                     "9.2e+08") == 1
    assert '"condition": 9185' in out
    code, out, err = run_cli("analyze", "table2-7r")
    assert "ill-conditioned" not in err
