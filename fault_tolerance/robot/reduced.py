"""A serial arm with one joint locked: Pinocchio's ``buildReducedModel``, kinematics only.

When joint i of an arm locks at the value v, the arm that is left is the same chain with
joint i welded at v: :func:`locked_mechanism` builds it as its own
:class:`~fault_tolerance.robot.mechanism.Mechanism` (the reduced Pinocchio model, the
other joints in their column order, the same tip frame and task), so that everything that
works on a mechanism (Jacobians, tip kinematics, the task residual) works on the locked
arm. Its Jacobian is the original one without column i, at configurations with q_i = v
(tests/paths/test_paths.py checks it); no geometry is reduced (kinematics only).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.robot.mechanism import Mechanism


def locked_mechanism(mech: Mechanism, joint: int, value: float) -> Mechanism:
    """The arm left when joint ``joint`` (a column index) locks at ``value`` (rad or m).

    Raises:
        InputError: a mechanism without a kinematic model, or a joint index out of range.
    """
    import pinocchio as pin

    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has no kinematic model to reduce")
    if not 0 <= int(joint) < mech.n:
        raise InputError(f"joint index {joint} is out of range 0..{mech.n - 1}",
                         parameter="joint")
    j = int(joint)
    q = np.array(mech.q0, dtype=float)
    q[j] = float(value)
    full = mech.configuration(q)
    locked_id = mech.joint_ids[j]
    model = pin.buildReducedModel(mech.model, [locked_id], full)
    keep = [c for c in range(mech.n) if c != j]
    names = tuple(mech.joint_names[c] for c in keep)
    model_names = [mech.model.names[mech.joint_ids[c]] for c in keep]
    ids = tuple(int(model.getJointId(name)) for name in model_names)
    lo = mech.model.joints[locked_id].idx_q
    base = np.delete(np.array(mech.base_q, dtype=float),
                     np.arange(lo, lo + mech.model.joints[locked_id].nq))
    return Mechanism(
        name=f"{mech.name} ({mech.joint_names[j]} locked at {float(value):.6g})",
        source=mech.source,
        joint_names=names,
        joint_types=tuple(mech.joint_types[c] for c in keep),
        q0=np.delete(np.array(mech.q0, dtype=float), j),
        lower=np.delete(np.array(mech.lower, dtype=float), j),
        upper=np.delete(np.array(mech.upper, dtype=float), j),
        task=mech.task,
        model=model,
        tip_frame=mech.tip_frame,
        joint_ids=ids,
        base_q=base,
        length_scale=mech.length_scale,
    )


__all__ = ["locked_mechanism"]
