"""URDF robots: a Pinocchio model, its geometry, and the 1-DoF joint chain to the tip frame.

The analyzed joints are the 1-DoF joints (revolute, continuous, prismatic) that support
the tip frame; joints not on that chain (fingers, the other arm, the head, mimic joints)
and any floating base are held fixed at the nominal configuration.
"""

from __future__ import annotations

import fnmatch
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import FrameNotFound, InputError, JointNotFound, ModelError

#: Conventional end-effector frame names, tried in order (shell patterns) for the default tip.
TIP_PATTERNS = (
    "*hand_tcp", "tool0", "*_tcp", "tcp", "ee_link", "*end_effector*", "*ee_link",
    "link_eef", "*_eef", "left_gripper", "*gripper", "*flange", "*tool*",
)


def _joint_kind(joint: Any) -> str | None:
    """'revolute', 'continuous', 'prismatic' for a 1-DoF joint model, else None."""
    name = joint.shortname()
    if joint.nv != 1 or "Mimic" in name:
        return None
    if "RUB" in name:
        return "continuous"
    if name.startswith("JointModelP"):
        return "prismatic"
    if name.startswith("JointModelR"):
        return "revolute"
    return None


def one_dof_joints(model: Any) -> list[str]:
    """Names of the 1-DoF joints of a model (the joints that can be analyzed)."""
    return [model.names[j] for j in range(1, model.njoints) if _joint_kind(model.joints[j])]


def default_tip(model: Any) -> str:
    """The default tip frame: a conventional end-effector name, else the deepest body frame."""
    import pinocchio as pin

    bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    others = [f.name for f in model.frames if f.type != pin.FrameType.BODY]
    for names in (bodies, others):
        for pattern in TIP_PATTERNS:
            hits = [n for n in names if fnmatch.fnmatch(n, pattern)]
            if hits:
                return hits[0]
    best, depth = None, -1
    for f in model.frames:
        if f.type != pin.FrameType.BODY:
            continue
        k = sum(1 for j in model.supports[f.parentJoint] if _joint_kind(model.joints[j]))
        if k >= depth:
            best, depth = f.name, k
    if best is None:
        raise ModelError("the model has no body frame to use as the tip; give tip=FRAME")
    return best


def chain_joints(model: Any, tip: str) -> list[int]:
    """Joint ids of the 1-DoF joints that support frame ``tip``, root first."""
    from ..mechanism import frame_index

    fid = frame_index(model, tip)
    return [j for j in model.supports[model.frames[fid].parentJoint] if
            j > 0 and _joint_kind(model.joints[j])]


def mechanism_from_model(
    model: Any,
    *,
    name: str,
    source: str,
    tip: str | None,
    joints: Sequence[str] | None,
    task: str,
    base_q: np.ndarray,
    visual_model: Any = None,
    collision_model: Any = None,
    package_dirs: Sequence[str] = (),
    urdf_path: str | None = None,
    default: str | None = None,
) -> Any:
    """Build a :class:`Mechanism` from a Pinocchio model: pick the tip and the joints."""
    from ..mechanism import Mechanism

    frames = [f.name for f in model.frames]
    tip_name = tip or default or default_tip(model)
    # getFrameId returns nframes for a missing frame, and using that id segfaults: check first.
    if not model.existFrame(tip_name):
        raise FrameNotFound(tip_name, frames)
    valid = one_dof_joints(model)
    if joints:
        ids = []
        for j in joints:
            if j not in valid:
                raise JointNotFound(j, valid)
            ids.append(model.getJointId(j))
        if len(set(ids)) != len(ids):
            raise InputError(f"joints lists a joint twice: {', '.join(joints)}",
                             parameter="joints")
    else:
        ids = chain_joints(model, tip_name)
        if not ids:
            raise InputError(
                f"no 1-DoF joint supports the tip frame {tip_name!r}; choose another tip=FRAME "
                "or give joints=NAMES"
            )
    kinds = tuple(_joint_kind(model.joints[j]) for j in ids)
    _check_axes(model, ids, base_q)
    lower = np.full(len(ids), -np.inf)
    upper = np.full(len(ids), np.inf)
    q0 = np.zeros(len(ids))
    for k, j in enumerate(ids):
        jm = model.joints[j]
        if kinds[k] == "continuous":
            c, s = base_q[jm.idx_q : jm.idx_q + 2]
            q0[k] = np.arctan2(s, c)
            continue
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        # Pinocchio's "no limit" is +-max double; URDF files without limits give 0, 0.
        if lo >= hi and not lo == hi == 0:
            raise ModelError(
                f"joint {model.names[j]!r} has lower limit {lo:g} >= upper limit {hi:g}; "
                "a joint needs lower < upper (or no limits)"
            )
        if np.isfinite(lo) and np.isfinite(hi) and lo < hi and max(abs(lo), abs(hi)) < 1e300:
            lower[k], upper[k] = lo, hi
        q0[k] = np.clip(base_q[jm.idx_q], lower[k], upper[k])
    base = np.array(base_q, dtype=float, copy=True)
    return Mechanism(
        name=name,
        source=source,
        joint_names=tuple(model.names[j] for j in ids),
        joint_types=kinds,
        q0=q0,
        lower=lower,
        upper=upper,
        task=task,
        model=model,
        visual_model=visual_model,
        collision_model=collision_model,
        tip_frame=tip_name,
        joint_ids=tuple(ids),
        base_q=base,
        package_dirs=tuple(package_dirs),
        urdf_path=urdf_path,
    )


def _check_axes(model: Any, ids: Sequence[int], q: np.ndarray) -> None:
    """Raise ModelError for an analyzed joint whose axis is zero (it cannot move anything)."""
    import pinocchio as pin

    data = model.createData()
    for j in ids:
        J = np.asarray(pin.computeJointJacobian(model, data, q, int(j))).reshape(6, model.nv)
        if not np.linalg.norm(J[:, model.joints[j].idx_v]) > 0:
            raise ModelError(f"joint {model.names[j]!r} has a zero axis (axis xyz='0 0 0'); "
                             "give it a unit axis")


def _parse_quietly(func: Any, *args: Any) -> tuple[Any, str]:
    """Call ``func`` while capturing what the C++ parser prints on file descriptor 2."""
    with tempfile.TemporaryFile(mode="w+b") as capture:
        saved = os.dup(2)
        os.dup2(capture.fileno(), 2)
        try:
            result = func(*args)
            error = None
        except (ValueError, RuntimeError) as e:
            result, error = None, e
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        printed = capture.read().decode("utf-8", "replace")
    if error is not None:
        reason = " ".join(line.strip() for line in printed.splitlines() if line.strip())
        raise ModelError(f"{reason or error}") from error
    return result, printed


def load_urdf(
    path: str | Path,
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
    package_dirs: Sequence[str] = (),
) -> Any:
    """Load a URDF file (fixed base) into a :class:`Mechanism`, with its visual geometry.

    Missing meshes do not prevent the analysis: the visual model is then ``None``.
    """
    import pinocchio as pin

    p = Path(path)
    if not p.is_file():
        raise InputError(f"URDF file not found: {str(p)!r}")
    try:
        model, _ = _parse_quietly(pin.buildModelFromUrdf, str(p))
    except ModelError as e:
        raise ModelError(f"{str(p)!r} is not a valid URDF model: {e}") from e
    dirs = [str(d) for d in package_dirs] or [str(p.parent), str(p.parent.parent)]
    visual = collision = None
    try:
        (visual, collision), _ = _parse_quietly(_geometry, model, str(p), dirs)
    except ModelError:
        visual = collision = None
    base_q = pin.neutral(model)
    return mechanism_from_model(
        model,
        name=model.name or p.stem,
        source="urdf",
        tip=tip,
        joints=joints,
        task=task,
        base_q=base_q,
        visual_model=visual,
        collision_model=collision,
        package_dirs=dirs,
        urdf_path=str(p),
    )


def _geometry(model: Any, path: str, dirs: list[str]) -> tuple[Any, Any]:
    import pinocchio as pin

    visual = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL, package_dirs=dirs)
    collision = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, package_dirs=dirs)
    return visual, collision
