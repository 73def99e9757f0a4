"""Revolute angles in the documents: on the limits' sheet, not wrapped to [-pi, pi) (audit 38:
the Panda's joint 6 was reported at -2.84, outside its limits [-0.0175, 3.7525])."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.manifolds.result import JointRange, Sheet
from fault_tolerance.sampling.box import trajectory_on_limits

PANDA6 = (-0.0175, 3.7525)


def test_sheet_moves_angles_and_ranges_inside_the_limits():
    sheet = Sheet(np.array([-np.inf, PANDA6[0], -1.0]), np.array([np.inf, PANDA6[1], 1.0]),
                  np.array([True, True, False]))
    q = sheet.q(np.array([[3.0, -2.8391, 0.5], [-3.0, 1.0, 2.0]]))
    np.testing.assert_allclose(q, [[3.0, -2.8391 + 2 * np.pi, 0.5], [-3.0, 1.0, 2.0]])
    r = sheet.range(JointRange(1, -2.906076397296578, -2.5306853071795863))
    assert (r.lower, r.upper) == pytest.approx((3.3771089098830083, 3.7525))
    assert sheet.range(JointRange(2, -0.5, 0.5)) == JointRange(2, -0.5, 0.5)  # prismatic
    full = JointRange(1, -np.pi, np.pi, full=True)
    assert sheet.range(full) is full


def test_a_trajectory_moves_by_one_turn_per_joint():
    """One shift per joint keeps a trajectory continuous, also one crossing +-pi."""
    q = np.array([[-2.9, 3.1], [-2.8, -3.1], [np.nan, np.nan]])  # joint 2 crosses pi
    out = trajectory_on_limits(q, ["revolute", "revolute"], [-0.0175, -np.inf],
                               [3.7525, np.inf])
    np.testing.assert_allclose(out[:2], [[-2.9 + 2 * np.pi, 3.1], [-2.8 + 2 * np.pi, -3.1]])
    assert np.isnan(out[2]).all()


@pytest.mark.slow
def test_a_panda_path_reads_inside_its_limits(panda):
    """The planned trajectory the user commands: every station inside the Panda's limits."""
    x0 = [0.137495, -0.181002, 0.104985, -2.962251, 0.242824, -2.486511]
    x1 = [0.137495, -0.161002, 0.104985, -2.962251, 0.242824, -2.486511]
    res = ft.plan_path(panda, ft.line_path(panda, x0, x1, 6), seeds=16)
    plan = res.motions[0]
    q = plan.q[: plan.reached + 1]
    assert all(panda.outside_limits(row) == () for row in q)
    assert (q[:, 5] > 3.0).all()  # joint 6 on its sheet, not near -2.8


@pytest.mark.slow
def test_a_panda_self_motion_document_reads_inside_its_limits(panda):
    """The JSON and the station table of smm: what is inside the limits reads inside them."""
    x = [0.137495, -0.181002, 0.104985, -2.962251, 0.242824, -2.486511]
    sm = ft.self_motion(panda, x)
    doc = sm.to_dict()
    for lv in doc["failures_within_limits"]:
        assert panda.outside_limits(lv["q"]) == ()
    lo, hi = panda.lower, panda.upper
    for j, entry in enumerate(doc["joint_ranges"]):
        for r in entry["within_limits"]:
            assert lo[j] - 1e-9 <= r["lower"] <= r["upper"] <= hi[j] + 1e-9, entry
    table = sm.station_columns()
    inside = table["inside_limits"]
    q = np.column_stack([table[f"q_{n}"] for n in panda.joint_names])[inside]
    assert inside.any() and ((q >= lo - 1e-9) & (q <= hi + 1e-9)).all()
