"""ft.compare: robots compared on one absolute level (fault_tolerance/comparison)."""

from __future__ import annotations

import pytest

import fault_tolerance as ft


def test_pr2_left_arm_spelling_loads_the_arm():
    from fault_tolerance.comparison import robot_of

    mech = robot_of("pr2-left-arm").load()
    assert mech.n == 7 and mech.joint_names[0] == "l_shoulder_pan_joint"
    assert mech.joint_names[-1] == "l_wrist_roll_joint"


def test_compare_without_an_orientation_is_refused_before_any_work():
    with pytest.raises(ft.InputError, match="fixed tool orientation"):
        ft.compare(["panda", "xarm7"], orientation=None, samples=100)
