"""The planar tasks of a planar arm: ``planar-position`` and ``planar``.

``planar-position`` (m = 2) keeps rows x, y of the linear Jacobian, ``planar`` (m = 3) rows
x, y and the rotation about z. They are meaningful only when every joint moves the tip in
the x-y plane of the reference frame: revolute axes parallel to z, prismatic directions in
the plane. On any other arm the planar angle atan2(R_yx, R_xx) is not the integral of the z
rotation row (its derivative differs as soon as the tool's z axis tilts), so self-motions,
paths and maps built on it would follow the wrong manifold. :func:`check_planar_axes` tests
that at the nominal configuration (a serial chain of parallel axes stays parallel).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.errors import InputError

#: Relative tolerance on the out-of-plane Jacobian entries.
PLANAR_TOL = 1e-9


def out_of_plane_joints(J6: np.ndarray, joint_types: tuple[str, ...]) -> list[int]:
    """Columns of a 6-row Jacobian [linear; angular] that do not move the tip in the x-y plane.

    Args:
        J6: (6, n) frame Jacobian, rows [vx, vy, vz, wx, wy, wz].
        joint_types: per column ``"revolute"``, ``"continuous"`` or ``"prismatic"``.

    Returns:
        Indices of the columns with a z velocity or an x/y rotation, or a revolute column
        whose rotation is not about z. An all-zero column (a joint that moves nothing: a
        zero axis, which the loaders refuse as a model error, or a joint off the chain) is
        not out of the plane.
    """
    J6 = np.asarray(J6, dtype=float)
    scale = max(float(np.abs(J6).max()), 1.0)
    bad = []
    for i, kind in enumerate(joint_types):
        col = J6[:, i]
        if not np.any(col):
            continue
        off = max(abs(col[2]), abs(col[3]), abs(col[4]))
        no_turn = kind in ("revolute", "continuous") and abs(col[5]) < 0.5
        if off > PLANAR_TOL * scale or no_turn:
            bad.append(i)
    return bad


def check_planar_axes(mech: Any) -> None:
    """Raise unless every joint of a serial arm moves its tip in the x-y plane at q0.

    Raises:
        InputError: names the joints whose axis is not parallel to z (or whose prismatic
            direction leaves the plane), and the tasks to use instead.
    """
    import pinocchio as pin

    full = mech.configuration(None)
    J6 = pin.computeFrameJacobian(
        mech.model, mech.data, full, mech.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    )[:, mech.v_indices]
    bad = out_of_plane_joints(J6, mech.joint_types)
    if bad:
        names = ", ".join(mech.joint_names[i] for i in bad)
        raise InputError(
            f"the {mech.task} task needs a planar arm (every joint axis parallel to the "
            f"base z axis, the tip moving in the x-y plane); not planar: {names}; use the "
            "position or spatial task"
        )
