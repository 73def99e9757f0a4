"""A serial chain vectorized over configurations, built from a Pinocchio model.

:class:`Chain` is what :meth:`Mechanism.jacobians` and :meth:`Mechanism.tip_positions`
evaluate: the kinematic chain from the world to the tip frame, read from the ``pin.Model``
itself (``model.supports``, ``model.jointPlacements``, the joints' motion subspaces
``data.joints[j].S`` and the tip frame's placement), never from a second parser. Joints of
the chain that are not analyzed (fixed joints are already merged into the frame
placements by Pinocchio; a floating base, a spherical joint or a 1-DoF joint left out of
the analysis) are held at ``base_q``: their placement ``data.liMi`` at ``base_q`` is merged
into a constant transform. What remains is one constant SE(3) before each analyzed joint,
its axis (a revolute joint about any axis, continuous joints included, or a prismatic
joint), and a constant SE(3) to the tip frame.

The forward pass keeps the configurations on the last axis, (3, 3, B) rotations and
(3, B) positions, so that every step is an elementwise numpy operation on long
contiguous rows (no per-configuration Python loop, no BLAS call).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

#: Pinocchio joint model names whose motion depends on another joint (not vectorized).
_UNSUPPORTED = ("Mimic", "Composite")


@dataclass(frozen=True, eq=False)
class Chain:
    """The analyzed joints of a serial chain as constant transforms and axes.

    Attributes:
        rotations: (k, 3, 3) rotation of the constant transform before each chain joint.
        translations: (k, 3) translation of that transform.
        axes: (k, 3) joint axis in the joint frame (unit vector).
        revolute: (k,) True for a revolute (or continuous) joint, False for prismatic.
        columns: (k,) Jacobian column of each chain joint.
        tip_rotation: (3, 3) rotation of the transform from the last joint to the tip frame.
        tip_translation: (3,) its translation.
        n: number of Jacobian columns (analyzed joints off the chain give zero columns).
    """

    rotations: np.ndarray
    translations: np.ndarray
    axes: np.ndarray
    revolute: np.ndarray
    columns: np.ndarray
    tip_rotation: np.ndarray
    tip_translation: np.ndarray
    n: int

    def forward(self, qs: np.ndarray, jacobian: bool = True) -> tuple[np.ndarray, ...]:
        """Tip placement and, optionally, the joint axes and origins in the world frame.

        Args:
            qs: (B, n) analyzed joint values (radians or metres), already validated.
            jacobian: also return the world axes and origins of the chain joints.

        Returns:
            (R_tip (3, 3, B), p_tip (3, B)) and, with ``jacobian``, the world axes
            (k, 3, B) and joint origins (k, 3, B).
        """
        B = qs.shape[0]
        R = np.zeros((3, 3, B))
        for i in range(3):
            R[i, i] = 1.0
        p = np.zeros((3, B))
        k = len(self.columns)
        axes = np.empty((k, 3, B)) if jacobian else None
        origins = np.empty((k, 3, B)) if jacobian else None
        qT = np.ascontiguousarray(qs.T)
        # cos and sin of every revolute joint angle in two calls, not two per joint
        cos, sin = np.cos(qT), np.sin(qT)
        for i in range(k):
            p = p + np.einsum("ijb,j->ib", R, self.translations[i])
            R = np.einsum("ijb,jk->ikb", R, self.rotations[i])
            a = np.einsum("ijb,j->ib", R, self.axes[i])
            col = self.columns[i]
            if jacobian:
                axes[i] = a
                origins[i] = p
            if self.revolute[i]:
                R = _rotate(R, self.axes[i], cos[col], sin[col])
            else:
                p = p + a * qT[col]
        p = p + np.einsum("ijb,j->ib", R, self.tip_translation)
        R = np.einsum("ijb,jk->ikb", R, self.tip_rotation)
        if jacobian:
            return R, p, axes, origins
        return R, p

    def jacobians(
        self, qs: np.ndarray, rows: np.ndarray, reference: str, tips: bool = False
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Task Jacobians (B, m, n) at the tip frame, rows ``rows`` of [linear; angular].

        Args:
            qs: (B, n) validated configurations.
            rows: indices into the 6 rows [v; omega] of the frame Jacobian.
            reference: ``"local_world_aligned"``, ``"world"`` or ``"local"`` (as Pinocchio).
            tips: also return the (B, 3) tip positions of the same forward pass.
        """
        B = qs.shape[0]
        R, p, axes, origins = self.forward(qs)
        rev = self.revolute
        if reference == "world":
            lever = -origins
        else:
            lever = p[None] - origins
        if rev.all():  # the common case: no mixing of revolute and prismatic columns
            lin, ang = cross3(axes, lever), axes
        else:
            lin = np.where(rev[:, None, None], cross3(axes, lever), axes)
            ang = np.where(rev[:, None, None], axes, 0.0)
        if reference == "local":
            lin = np.einsum("jib,kjb->kib", R, lin)
            ang = np.einsum("jib,kjb->kib", R, ang)
        # each task row written once, straight into the (B, m, n) result
        J = np.zeros((B, len(rows), self.n)) if len(self.columns) < self.n else np.empty(
            (B, len(rows), self.n))
        for r, src in enumerate(rows):
            part = lin[:, src] if src < 3 else ang[:, src - 3]  # (k, B)
            J[:, r, self.columns] = part.T
        return (J, np.ascontiguousarray(p.T)) if tips else J


def cross3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross products along axis 1 of (k, 3, ...) stacks (np.cross copies both inputs)."""
    out = np.empty_like(u)
    np.subtract(u[:, 1] * v[:, 2], u[:, 2] * v[:, 1], out=out[:, 0])
    np.subtract(u[:, 2] * v[:, 0], u[:, 0] * v[:, 2], out=out[:, 1])
    np.subtract(u[:, 0] * v[:, 1], u[:, 1] * v[:, 0], out=out[:, 2])
    return out


def _rotate(R: np.ndarray, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """R @ Rot(axis, q) for (3, 3, B) rotations, a constant unit axis, c = cos q, s = sin q.

    ``R`` is the forward pass's own intermediate: it may be overwritten.
    """
    nz = np.flatnonzero(np.abs(axis) > 0)
    if len(nz) == 1 and abs(abs(axis[nz[0]]) - 1.0) == 0.0:
        # an axis along x, y or z: two columns change, by a plane rotation (in place)
        i = int(nz[0])
        a, b = (i + 1) % 3, (i + 2) % 3
        s = s * np.sign(axis[i])
        ra = R[:, a] * c + R[:, b] * s
        R[:, b] = R[:, b] * c - R[:, a] * s
        R[:, a] = ra
        return R
    K = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    RK = np.einsum("ijb,jk->ikb", R, K)
    RK2 = np.einsum("ijb,jk->ikb", RK, K)
    return R + RK * s + RK2 * (1.0 - c)


def build_chain(
    model: Any, frame_id: int, joint_ids: tuple[int, ...], base_q: np.ndarray
) -> Chain | None:
    """The :class:`Chain` from the world to frame ``frame_id``, or None if not vectorizable.

    Args:
        model: the ``pin.Model``.
        frame_id: the tip frame.
        joint_ids: Pinocchio ids of the analyzed joints, in Jacobian column order.
        base_q: (nq,) configuration of the joints that are not analyzed.

    Returns:
        None when a joint of the chain is a mimic or composite joint, or an analyzed joint
        is neither a pure rotation nor a pure translation (the caller then loops over
        Pinocchio).
    """
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(base_q, dtype=float))
    frame = model.frames[frame_id]
    columns = {int(j): c for c, j in enumerate(joint_ids)}
    T = pin.SE3.Identity()
    rots, trans, axes, rev, cols = [], [], [], [], []
    for j in list(model.supports[frame.parentJoint])[1:]:
        j = int(j)
        name = model.joints[j].shortname()
        if any(word in name for word in _UNSUPPORTED):
            return None
        if j not in columns:
            T = T * data.liMi[j]
            continue
        S = np.asarray(data.joints[j].S, dtype=float).reshape(6)
        lin, ang = S[:3], S[3:]
        if np.linalg.norm(lin) == 0.0 and abs(np.linalg.norm(ang) - 1.0) < 1e-12:
            axis, is_rev = ang, True
        elif np.linalg.norm(ang) == 0.0 and abs(np.linalg.norm(lin) - 1.0) < 1e-12:
            axis, is_rev = lin, False
        else:
            return None
        pre = T * model.jointPlacements[j]
        rots.append(np.array(pre.rotation))
        trans.append(np.array(pre.translation))
        axes.append(axis.copy())
        rev.append(is_rev)
        cols.append(columns[j])
        T = pin.SE3.Identity()
    tip = T * frame.placement
    k = len(cols)
    return Chain(
        rotations=np.array(rots).reshape(k, 3, 3),
        translations=np.array(trans).reshape(k, 3),
        axes=np.array(axes).reshape(k, 3),
        revolute=np.array(rev, dtype=bool).reshape(k),
        columns=np.array(cols, dtype=int).reshape(k),
        tip_rotation=np.array(tip.rotation),
        tip_translation=np.array(tip.translation),
        n=len(joint_ids),
    )
