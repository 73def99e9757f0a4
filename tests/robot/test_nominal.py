"""The nominal configuration: inside the joint limits and regular (robot/nominal.py).

Robots nobody tuned for must analyze out of the box: the xArm7 (straight up, singular, at
its reference), the Franka modified-DH table (its q = 0 is outside joint 4's limits) and a
KUKA iiwa 14 as a DH table and as a URDF built from it. The test data are independent
oracles of each other: the Franka table's Jacobian equals example-robot-data's Panda at
panda_link7, the iiwa URDF's equals its DH table's.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.robot.nominal import (
    NOMINAL_RCOND,
    nearest_regular,
    row_scales,
    scaled_rcond,
)
from tests.helpers import DATA

FRANKA = str(DATA / "franka-mdh.csv")
IIWA_DH = str(DATA / "iiwa14-dh.csv")
IIWA_URDF = str(DATA / "iiwa14.urdf")


def _rcond(mech, q):
    return float(scaled_rcond(mech.jacobians(np.atleast_2d(q)), row_scales(mech))[0])


def test_franka_table_is_the_panda_at_link7(load_robot):
    franka = load_robot(FRANKA)
    panda7 = load_robot("panda", tip="panda_link7")
    qs = np.random.default_rng(0).uniform(franka.lower, franka.upper, (20, 7))
    np.testing.assert_allclose(franka.jacobians(qs), panda7.jacobians(qs), atol=1e-12)


def test_iiwa_urdf_is_its_dh_table(load_robot):
    urdf, dh = load_robot(IIWA_URDF), load_robot(IIWA_DH)
    assert urdf.tip_frame == "tool0" and urdf.source == "urdf"
    qs = np.random.default_rng(1).uniform(dh.lower, dh.upper, (20, 7))
    np.testing.assert_allclose(urdf.jacobians(qs), dh.jacobians(qs), atol=1e-12)
    np.testing.assert_allclose(urdf.tip_positions(qs), dh.tip_positions(qs), atol=1e-12)


@pytest.mark.parametrize("source", ["xarm7", FRANKA, IIWA_DH, IIWA_URDF])
def test_nominal_is_inside_the_limits_and_regular(load_robot, source):
    mech = load_robot(source)
    assert not mech.outside_limits(mech.q0)
    assert _rcond(mech, mech.q0) >= NOMINAL_RCOND * (1 - 1e-9)
    rep = ft.analyze_mechanism(mech)  # no singular-configuration error
    assert rep.manipulability > 0 and np.isfinite(rep.level(1).worst)


@pytest.mark.parametrize("source", ["xarm7", IIWA_DH, IIWA_URDF])
def test_a_singular_reference_moves_to_the_nearest_regular_configuration(load_robot, source):
    mech = load_robot(source)
    ref = mech.q_reference
    np.testing.assert_array_equal(ref, np.zeros(7))  # straight up: singular
    assert _rcond(mech, ref) < 1e-9
    d = float(np.linalg.norm(mech.q0 - ref))
    assert "nearest regular configuration" in mech.nominal_note and f"{d:.3g} away" in (
        mech.nominal_note)
    # nearest: no regular configuration in the ball of 0.9 d around the reference
    rng = np.random.default_rng(2)
    v = rng.standard_normal((4000, 7))
    pts = ref + v / np.linalg.norm(v, axis=1)[:, None] * 0.9 * d * rng.random((4000, 1))
    pts = np.clip(pts, mech.lower, mech.upper)
    rc = scaled_rcond(mech.jacobians(pts), row_scales(mech))
    assert rc.max() < NOMINAL_RCOND
    # and deterministic
    np.testing.assert_array_equal(nearest_regular(mech, ref), mech.q0)


def test_a_reference_outside_the_limits_is_clipped(load_robot):
    franka = load_robot(FRANKA)
    np.testing.assert_array_equal(franka.q_reference, np.zeros(7))
    assert franka.q0[3] == pytest.approx(-0.0698) and np.count_nonzero(franka.q0) == 1
    assert franka.nominal_note == "the reference configuration clipped into the joint limits " \
                                  "(joint4)"


def test_a_regular_reference_is_kept(load_robot):
    for name in ("panda", "table2-7r", "baxter"):
        mech = load_robot(name)
        np.testing.assert_array_equal(mech.q0, mech.q_reference)
        assert mech.nominal_note == ""


def test_the_nominal_depends_on_the_task(load_robot):
    spatial = load_robot("ur5")  # not redundant, but its straight reference is singular
    position = spatial.with_task("position")
    assert position.task == "position" and _rcond(position, position.q0) >= NOMINAL_RCOND * (
        1 - 1e-9)
    np.testing.assert_array_equal(position.q_reference, spatial.q_reference)


def test_analyze_out_of_the_box_says_which_configuration(run_cli):
    for source in ("xarm7", FRANKA, IIWA_URDF):
        code, out, err = run_cli("analyze", source)
        assert code == 0, err
        assert "q = [" in out and ("nearest regular" in out or "clipped" in out)
