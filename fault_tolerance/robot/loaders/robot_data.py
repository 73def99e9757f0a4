"""Robots of example-robot-data, loaded with ``example_robot_data.load(name)``."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fault_tolerance.errors import ModelError

#: Default tip frames (the analyzed chain ends there); other robots use
#: :func:`fault_tolerance.robot.loaders.urdf.default_tip`.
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


def robot_data_available() -> bool:
    """Whether ``example_robot_data`` (PyPI example-robot-data-loaders) can be imported."""
    from importlib.util import find_spec

    try:
        return find_spec("example_robot_data") is not None
    except (ImportError, ValueError):  # a None entry in sys.modules, or a broken package
        return False


def _kinematics_only(name: str) -> tuple[Any, np.ndarray, str] | None:
    """(model, reference posture, URDF path) of a robot without loading its meshes.

    Follows ``example_robot_data.RobotLoader`` (URDF, optional free flyer, SRDF reference
    posture) for the loaders that do not customize it; None for the others (they are loaded
    in full).
    """
    from os.path import join

    import pinocchio as pin
    from example_robot_data import robots_loader as rl

    loader = rl.ROBOTS[name]
    if loader.sdf_filename or not loader.urdf_filename:
        return None
    if any("__init__" in vars(c) for c in loader.__mro__ if c not in (rl.RobotLoader, object)):
        return None
    rel = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    urdf = join(loader.model_path or rl.getModelPath(rel), rel)
    if loader.free_flyer:
        model = pin.buildModelFromUrdf(urdf, pin.JointModelFreeFlyer())
        model.upperPositionLimit[:7] = 1  # as RobotLoader.addFreeFlyerJointLimits
        model.lowerPositionLimit[:7] = -1
    else:
        model = pin.buildModelFromUrdf(urdf)
    if loader.srdf_filename:
        srdf = join(loader.model_path or rl.getModelPath(rel), loader.path, loader.srdf_subpath,
                    loader.srdf_filename)
        q0 = rl.readParamsFromSrdf(model, srdf, False, loader.has_rotor_parameters,
                                   loader.ref_posture)
    else:
        q0 = pin.neutral(model)
    return model, np.array(q0, dtype=float), urdf


def load_robot_data(
    name: str,
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
    geometry: bool = True,
) -> Any:
    """Load an example-robot-data robot into a :class:`Mechanism`.

    The nominal configuration is the robot's reference posture (``robot.q0``); a floating
    base stays at it. With ``geometry=False`` the meshes are not loaded (the kinematics and
    every number are the same; the viewer needs the geometry).
    """
    import example_robot_data

    from fault_tolerance.robot.loaders.urdf import mechanism_from_model

    kinematic = None
    if not geometry:
        try:
            kinematic = _kinematics_only(name)
        except Exception:  # an example-robot-data layout this does not know: load in full
            kinematic = None
    urdf: str | None
    if kinematic is not None:
        model, q0, urdf = kinematic
        visual = collision = None
    else:
        try:
            robot = example_robot_data.load(name)
        except Exception as e:  # the loaders raise assorted errors (missing files, SRDF, ...)
            import pinocchio as pin

            raise ModelError(f"example-robot-data could not load {name!r} with pinocchio "
                             f"{pin.__version__}: {e}") from e
        model, q0, urdf = robot.model, robot.q0, getattr(robot, "urdf", None)
        visual, collision = robot.visual_model, robot.collision_model
    return mechanism_from_model(
        model,
        name=name,
        source="example-robot-data",
        tip=tip,
        joints=joints,
        task=task,
        base_q=np.array(q0, dtype=float),
        visual_model=visual,
        collision_model=collision,
        urdf_path=urdf,
        default=DEFAULT_TIPS.get(name),
    )
