"""The robots of a comparison: names as ``ft.load`` takes them, and arm spellings.

A multi-arm robot of example-robot-data loads as one chain to a default tip; an arm of it is
a tip frame and the arm's joints. :data:`ARMS` spells the ones a comparison needs, e.g.
``pr2-left-arm``: the PR2's left arm from the shoulder pan to the wrist roll (7 joints,
the torso lift left out, held at its nominal value) to ``l_gripper_tool_frame``.
"""

from __future__ import annotations

from fault_tolerance.errors import InputError
from fault_tolerance.robot.spec import RobotSpec

__all__ = ["ARMS", "robot_of"]

_PR2 = ("shoulder_pan", "shoulder_lift", "upper_arm_roll", "elbow_flex", "forearm_roll",
        "wrist_flex", "wrist_roll")

#: Arm spellings -> the spec that loads the arm.
ARMS: dict[str, RobotSpec] = {
    f"pr2-{side}-arm": RobotSpec("pr2", tip=f"{s}_gripper_tool_frame",
                                 joints=tuple(f"{s}_{j}_joint" for j in _PR2))
    for side, s in (("left", "l"), ("right", "r"))
}


def robot_of(name: str, task: str = "spatial") -> RobotSpec:
    """The :class:`RobotSpec` of a robot name, file or arm spelling of :data:`ARMS`.

    Raises:
        InputError: an empty name.
    """
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"a robot must be a name or a file, got {name!r}", parameter="robots")
    if name in ARMS:
        spec = ARMS[name]
        return RobotSpec(spec.source, tip=spec.tip, joints=spec.joints, task=task)
    return RobotSpec.of(name, task=task)
