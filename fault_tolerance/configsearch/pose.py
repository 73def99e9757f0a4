"""Holding the tip at a pose: the self-motion manifold as an equality constraint.

The pose error is e(q) = log6(T_target^-1 T(q)) (6,) for the spatial task, or the position
error p(q) - p_target (3,) for the position task. Starts are projected onto e = 0 by damped
Gauss-Newton steps (Levenberg-Marquardt, joint limits respected), the optimizer keeps e = 0
as an equality constraint, and the result is projected once more.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.errors import InputError, SearchError, rename_parameter
from fault_tolerance.robot.gradients import pose_error_jacobian
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, target_numbers, task_targets
from fault_tolerance.sampling.box import JointBox

#: Pose error (m and rad) below which a configuration holds the pose.
POSE_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class PoseTarget:
    """A tip pose to hold.

    Attributes:
        placement: the target tip placement ``pin.SE3`` in the base frame.
        values: (x, y, z, roll, pitch, yaw) (m, rad), or (x, y, z) for the position task.
        position_only: True for the position task (orientation free).
    """

    placement: Any
    values: np.ndarray
    position_only: bool

    @property
    def dim(self) -> int:
        """Number of constrained coordinates (6 or 3)."""
        return 3 if self.position_only else 6


def pose_target(mech: Mechanism, pose: Any) -> PoseTarget:
    """Build the pose target from a target's numbers or a ``pin.SE3``.

    The numbers are read by the one target parser of the self-motion commands,
    :func:`fault_tolerance.robot.task.task_targets` (its forms,
    :data:`~fault_tolerance.robot.task.TARGET_FORMS`): a pose as 6 numbers x, y, z (m),
    roll, pitch, yaw (rad; R = Rz(yaw) Ry(pitch) Rx(roll), ``pin.rpy``), 7 numbers x, y, z,
    qx, qy, qz, qw or a 4x4 matrix (16 numbers) for the spatial task; 3 numbers x, y, z for
    the position task (which holds no orientation: 6 numbers there are refused, as
    ``self_motion`` refuses them).

    Args:
        mech: the mechanism (its task decides what is held: spatial -> the full pose,
            position -> the tip point).
        pose: one target in a form of the task (above, base frame), or a ``pin.SE3``.

    Returns:
        The target; its ``values`` are x, y, z, roll, pitch, yaw (m, rad) for the spatial
        task (the given numbers of the 6-number form, else converted), x, y, z for the
        position task.

    Raises:
        InputError: a task other than spatial / position, or numbers that are no target of
            the task (the wrong count, naming the accepted forms; not finite; not a rotation;
            more than one target), with ``parameter="pose"``.
    """
    import pinocchio as pin

    if not mech.has_kinematics:
        raise InputError(f"pose needs a kinematic model; {mech.name} has a constant Jacobian",
                         parameter="pose")
    if mech.task not in ("spatial", "position"):
        raise InputError(
            f"pose works with the spatial or position task, not task={mech.task!r}",
            parameter="pose",
        )
    position_only = mech.task == "position"
    if isinstance(pose, pin.SE3):
        placement = pin.SE3(pose)
        values = np.concatenate([placement.translation, pin.rpy.matrixToRpy(placement.rotation)])
        return PoseTarget(placement, values[:3] if position_only else values, position_only)
    targets = _one_target(mech, pose)
    placement = pin.SE3(targets.rotations[0].copy(), targets.positions[0].copy())
    given = targets.values[0]
    if position_only or given.size == 6:
        values = given.copy()
    else:  # the quaternion and matrix forms, as x, y, z, roll, pitch, yaw
        values = target_numbers("spatial", targets.positions, targets.rotations,
                                targets.angles)[0]
    return PoseTarget(placement, values, position_only)


def _one_target(mech: Mechanism, pose: Any) -> TaskTargets:
    """``pose`` parsed by :func:`task_targets` as one target; its errors name ``pose``."""
    try:
        targets = task_targets(mech, pose)
    except InputError as e:
        if e.parameter != "target":
            raise
        raise InputError(rename_parameter(str(e), "target", "pose"), parameter="pose") from e
    if len(targets) != 1:
        raise InputError(f"pose is one target (a search holds one pose), got {len(targets)} "
                         "targets", parameter="pose")
    return targets


class PoseConstraint:
    """e(q) and de/dq for a pose target, cached on the last q."""

    def __init__(self, mech: Mechanism, target: PoseTarget):
        """Bind a mechanism and a target."""
        self.mech = mech
        self.target = target
        self._q: np.ndarray | None = None
        self._value: tuple[np.ndarray, np.ndarray] | None = None

    def __call__(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(e (k,), de (k, n)) at q."""
        q = np.asarray(q, dtype=float)
        if self._q is not None and np.array_equal(self._q, q):
            return self._value  # type: ignore[return-value]
        if self.target.position_only:
            p = self.mech.tip_pose(q).translation
            e = np.array(p - self.target.placement.translation)
            de = self.mech.jacobian(q)[:3]
        else:
            e, de = pose_error_jacobian(self.mech, q, self.target.placement)
        self._q, self._value = q.copy(), (e, de)
        return e, de

    def errors(self, q: np.ndarray) -> tuple[float, float]:
        """(position error in m, orientation error in rad) at q; orientation 0 if free."""
        import pinocchio as pin

        T = self.mech.tip_pose(q)
        dp = float(np.linalg.norm(T.translation - self.target.placement.translation))
        if self.target.position_only:
            return dp, 0.0
        R = self.target.placement.rotation.T @ T.rotation
        return dp, float(np.linalg.norm(pin.log3(R)))


def project(
    constraint: PoseConstraint,
    space: JointBox,
    q: np.ndarray,
    tol: float = 1e-12,
    max_iter: int = 100,
) -> tuple[np.ndarray, float]:
    """Move q onto the pose by damped Gauss-Newton steps within the joint limits.

    Args:
        constraint: the pose constraint.
        space: joint bounds (steps are clipped into them) and periodic joints.
        q: (n,) start.
        tol: stop when |e| <= tol.
        max_iter: iteration limit.

    Returns:
        ``(q, |e|)``: the projected configuration and its remaining error norm.
    """
    q = space.wrap(q)
    e, de = constraint(q)
    err = float(np.linalg.norm(e))
    lam = 1e-3
    b = space.bounded
    for _ in range(max_iter):
        if err <= tol:
            break
        step = _damped_step(de, e, lam)
        # a joint held at a limit by the step (it would leave the box) stops moving, and the
        # others take its share: otherwise clipping stalls the projection short of the pose
        out = b & (((q <= space.lower) & (step < 0)) | ((q >= space.upper) & (step > 0)))
        if out.any():
            step = _damped_step(de * ~out, e, lam)
        cand = space.wrap(q + step)
        e2, de2 = constraint(cand)
        err2 = float(np.linalg.norm(e2))
        if err2 < err:
            q, e, de, err = cand, e2, de2, err2
            lam = max(lam * 0.1, 1e-12)
        else:
            lam *= 10.0
            if lam > 1e6:
                break
    return q, err


def _damped_step(de: np.ndarray, e: np.ndarray, lam: float) -> np.ndarray:
    """The damped Gauss-Newton step -de^T (de de^T + lam I)^-1 e."""
    A = de @ de.T
    return -de.T @ np.linalg.solve(A + lam * np.eye(A.shape[0]), e)


def unreachable(target: PoseTarget, position_error: float, orientation_error: float, tried: int):
    """The SearchError for a pose that no start could reach."""
    v = " ".join(f"{x:g}" for x in target.values)
    return SearchError(
        f"pose ({v}) is unreachable within the joint limits: the closest the tip came from "
        f"{tried} starts is {position_error:.3g} m and {orientation_error:.3g} rad away "
        f"(need <= {POSE_TOL:g})"
    )
