"""Robots of example-robot-data, loaded with ``example_robot_data.load(name)``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import ModelError

#: Default tip frames (the analyzed chain ends there); other robots use
#: :func:`fault_tolerance.loaders.urdf.default_tip`.
DEFAULT_TIPS: dict[str, str] = {
    "panda": "panda_hand_tcp",
    "panda_collision": "panda_hand_tcp",
    "baxter": "left_gripper",
    "xarm7": "link_eef",
    "ur3": "tool0",
    "ur5": "tool0",
    "ur10": "tool0",
    "kinova": "j2s6s200_end_effector",
    "talos_arm": "gripper_left_base_link",
    "z1": "gripperStator",
}


def robot_data_names() -> list[str]:
    """The robot names example-robot-data can load (empty if it is not installed)."""
    try:
        from example_robot_data.robots_loader import ROBOTS
    except ImportError:
        return []
    return sorted(ROBOTS)


def load_robot_data(
    name: str,
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
) -> Any:
    """Load an example-robot-data robot into a :class:`Mechanism`.

    The nominal configuration is the robot's reference posture (``robot.q0``); a floating
    base stays at it.
    """
    import example_robot_data

    from .urdf import mechanism_from_model

    try:
        robot = example_robot_data.load(name)
    except Exception as e:  # the loaders raise assorted errors (missing files, SRDF, ...)
        raise ModelError(f"example-robot-data could not load {name!r}: {e}") from e
    model = robot.model
    default = DEFAULT_TIPS.get(name)
    if default is not None and not model.existFrame(default):
        default = None
    return mechanism_from_model(
        model,
        name=name,
        source="example-robot-data",
        tip=tip,
        joints=joints,
        task=task,
        base_q=np.array(robot.q0, dtype=float),
        visual_model=robot.visual_model,
        collision_model=robot.collision_model,
        urdf_path=getattr(robot, "urdf", None),
        default=default,
    )
