"""``rank --exclude-failures``: jointC is the joint about column C of J, as in the DH tables."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.analysis import analyze
from fault_tolerance.ranking import rank
from fault_tolerance.ranking.settings import RankSettings
from fault_tolerance.ranking.task import _arm_positions

SAMPLES = 64


@pytest.mark.slow
def test_excluded_columns_reproduce_with_map_of_the_written_table():
    res = rank("eq11-jacobian", orders=4, samples=SAMPLES, exclude_failures=["joint1"])
    assert res.cannot_fail == ("joint1",)
    rho1 = res.column("rho1_mean")
    moved = 0
    for c in range(len(res)):
        mech = res.table(c).mechanism()
        # the table names its joints by column: joint1 is the joint about column 1 of J
        assert mech.joint_names == tuple(f"joint{k + 1}" for k in res.orders[c])
        same = ft.map(mech, samples=SAMPLES, exclude_failures=["joint1"]).levels[0].mean
        assert rho1[c] == pytest.approx(same, rel=1e-12, abs=0)
        first = mech.joint_names[0]  # the arm's first joint: the old, positional meaning
        if first != "joint1":
            other = ft.map(mech, samples=SAMPLES, exclude_failures=[first]).levels[0].mean
            assert abs(rho1[c] - other) > 1e-4  # the two namings give different numbers
            moved += 1
    assert moved >= 2


def test_design_point_worst_is_that_of_the_excluded_columns_in_every_candidate():
    # the design check at q = 0 only (one sample): every candidate leaves out the same column
    res = rank("eq26-jacobian", orders=3, samples=1, max_failures=2,
               exclude_failures=["joint3", "joint5"])
    J = res.jacobian
    names = [f"joint{k + 1}" for k in range(J.shape[1])]
    want = analyze(J, 2, names, exclude=["joint3", "joint5"])
    for f in (1, 2):
        assert res.design_rho[:, f - 1] == pytest.approx(want.level(f).worst, abs=1e-9)
    report = res.design_report()  # the best candidate at q = 0, the same exclusion
    worst = report.level(2).worst_joints
    assert "joint3" not in worst and "joint5" not in worst
    assert report.level(2).worst == pytest.approx(want.level(2).worst, abs=1e-9)


def test_arm_positions_invert_the_order():
    orders = np.array([[0, 1, 2, 3], [3, 0, 2, 1]])
    assert _arm_positions(orders, (0, 3)) == [(0, 3), (0, 1)]
    assert _arm_positions(orders, (1,)) == [(1,), (3,)]


def test_cannot_fail_names_columns():
    assert RankSettings(exclude_failures=("joint2", "joint7")).cannot_fail(7) == (1, 6)
    with pytest.raises(ft.FaultToleranceError, match="unknown joint 'joint8'"):
        RankSettings(exclude_failures=("joint8",)).cannot_fail(7)


@pytest.mark.slow
def test_cli_json_names_agree_with_the_tables(run_cli, tmp_path):
    d = tmp_path / "ex"
    code, out, err = run_cli("rank", "eq11-jacobian", "--orders", "5", "--samples", str(SAMPLES),
                             "--exclude-failures", "joint1", "--top", "1", "--dh-out-dir",
                             str(d), "--json", "--no-progress")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["excluded_joints"] == ["joint1"]
    (table,) = sorted(d.glob("rank01-cand*.csv"))
    mech = ft.load(str(table))
    assert list(mech.joint_names) == doc["joints"]  # one naming in the document and the file
    assert "joint1" not in doc["failures"][0]["worst_joints"]
    code, out, err = run_cli("map", str(table), "--samples", str(SAMPLES), "--exclude-failures",
                             ",".join(doc["excluded_joints"]), "--json", "--no-progress")
    assert code == 0, err
    mapped = json.loads(out)
    assert mapped["excluded_joints"] == ["joint1"]
    assert mapped["failures"][0]["mean"] == pytest.approx(doc["top"][0]["rho1_mean"],
                                                          rel=1e-12, abs=0)
