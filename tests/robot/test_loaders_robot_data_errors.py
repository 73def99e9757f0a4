"""example-robot-data entries that are not arms, or that this Pinocchio cannot load, say so."""

from __future__ import annotations

import pytest

import fault_tolerance as ft

pytest.importorskip("example_robot_data")


def test_a_model_without_joints_says_it_is_not_an_arm() -> None:
    # hector (a quadrotor): the message said to choose another --tip, which cannot help
    with pytest.raises(ft.InputError, match="has no 1-DoF joint at all"):
        ft.load("hector")
