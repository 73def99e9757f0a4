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
contiguous rows (no per-configuration Python loop, no BLAS call). The constant rotations
are carried along as one constant product (:class:`ChainPlan`), so a chain whose fixed
rotations are multiples of 90 degrees (most URDFs) costs two column updates per joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal, overload

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.core.trig import cos_sin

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

    @cached_property
    def plan(self) -> ChainPlan:
        """The forward pass with the constant rotations carried along (:class:`ChainPlan`)."""
        return _plan(self)

    @cached_property
    def arrays(self) -> tuple:
        """:attr:`plan` as the arrays of the compiled forward pass (:func:`plan_arrays`)."""
        return plan_arrays(self)
    @overload
    def forward(
        self, qs: np.ndarray, jacobian: Literal[True] = ..., rotation: bool = ...
    ) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]: ...

    @overload
    def forward(
        self, qs: np.ndarray, jacobian: Literal[False], rotation: bool = ...
    ) -> tuple[np.ndarray | None, np.ndarray]: ...

    def forward(
        self, qs: np.ndarray, jacobian: bool = True, rotation: bool = True
    ) -> (
        tuple[np.ndarray | None, np.ndarray, np.ndarray, np.ndarray]
        | tuple[np.ndarray | None, np.ndarray]
    ):
        """Tip placement and, optionally, the joint axes and origins in the world frame.

        Args:
            qs: (B, n) analyzed joint values (radians or metres), already validated.
            jacobian: also return the world axes and origins of the chain joints.
            rotation: compute the tip rotation (else it is returned as None).

        Returns:
            (R_tip (3, 3, B) or None, p_tip (3, B)) and, with ``jacobian``, the world axes
            (k, 3, B) and joint origins (k, 3, B).
        """
        plan = self.plan
        B = qs.shape[0]
        # the world rotation of the current link is R D, with D the constant product of the
        # fixed rotations met since R was last updated (ChainPlan): R is (3, 3, B)
        R = np.zeros((3, 3, B))
        for i in range(3):
            R[i, i] = 1.0
        p = np.zeros((3, B))
        k = len(self.columns)
        axes = np.empty((k, 3, B)) if jacobian else None
        origins = np.empty((k, 3, B)) if jacobian else None
        qT = np.ascontiguousarray(qs.T)
        cos, sin = cos_sin(qT)
        axis = np.empty((3, B))
        for i, step in enumerate(plan.steps):
            _add_columns(p, R, step.offset)
            if step.fold is not None:
                R = np.einsum("ijb,jk->ikb", R, step.fold)
            col = self.columns[i]
            if step.principal is not None:
                kk, sign = step.principal
                a = axes[i] if axes is not None else axis
                np.multiply(R[:, kk], sign, out=a)
            else:
                a = np.einsum("ijb,j->ib", R, step.axis)
                if axes is not None:
                    axes[i] = a
            if origins is not None:
                origins[i] = p
            if not self.revolute[i]:
                p = p + a * qT[col]
            elif step.principal is not None:
                # a rotation about +-e_k: two columns of R change, by a plane rotation
                kk, sign = step.principal
                u, v = (kk + 1) % 3, (kk + 2) % 3
                s = sin[col] if sign > 0 else -sin[col]
                c = cos[col]
                ru = R[:, u] * c
                ru += R[:, v] * s
                R[:, v] *= c
                R[:, v] -= R[:, u] * s
                R[:, u] = ru
            else:
                R = _rotate(R, step.axis, cos[col], sin[col])
        _add_columns(p, R, plan.tip_offset)
        Rt = np.einsum("ijb,jk->ikb", R, plan.tip_rotation) if rotation else None
        if axes is not None and origins is not None:
            return Rt, p, axes, origins
        return Rt, p

    def jacobians(
        self, qs: np.ndarray, rows: np.ndarray, reference: str, tips: bool = False,
        batch_last: bool = False,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Task Jacobians (B, m, n) at the tip frame, rows ``rows`` of [linear; angular].

        Args:
            qs: (B, n) validated configurations.
            rows: indices into the 6 rows [v; omega] of the frame Jacobian.
            reference: ``"local_world_aligned"``, ``"world"`` or ``"local"`` (as Pinocchio).
            tips: also return the (B, 3) tip positions of the same forward pass.
            batch_last: return the Jacobians as an (m, n, B) array (the kernel's layout)
                instead of (B, m, n).
        """
        R, p, axes, origins = self.forward(qs, rotation=reference == "local")
        J = self._assemble(R, p, axes, origins, rows, reference, batch_last)
        return (J, np.ascontiguousarray(p.T)) if tips else J


    def pose_jacobians(
        self, qs: np.ndarray, rows: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip rotations (3, 3, B), positions (3, B) and task Jacobians (m, n, B), one pass.

        The Jacobians are those of :meth:`jacobians` with ``reference="local_world_aligned"``
        and ``batch_last=True`` (the tip point, world axes).
        """
        R, p, axes, origins = self.forward(qs, rotation=True)
        R = present(R, "forward(rotation=True) returns the rotations")
        return R, p, self._assemble(R, p, axes, origins, rows, "local_world_aligned", True)

    def _assemble(
        self, R: np.ndarray | None, p: np.ndarray, axes: np.ndarray, origins: np.ndarray,
        rows: np.ndarray, reference: str, batch_last: bool,
    ) -> np.ndarray:
        """The task Jacobian rows from a forward pass (``origins`` is overwritten)."""
        B = p.shape[1]
        rev = self.revolute
        if reference == "world":
            lever = np.negative(origins, out=origins)
        else:
            lever = np.subtract(p[None], origins, out=origins)
        if rev.all():  # the common case: no mixing of revolute and prismatic columns
            lin, ang = cross3(axes, lever), axes
        else:
            lin = np.where(rev[:, None, None], cross3(axes, lever), axes)
            ang = np.where(rev[:, None, None], axes, 0.0)
        if reference == "local":
            R = present(R, "forward(rotation=True) for the local frame")
            lin = np.einsum("jib,kjb->kib", R, lin)
            ang = np.einsum("jib,kjb->kib", R, ang)
        # each task row written once, straight into the result
        k = len(self.columns)
        cols = slice(0, k) if np.array_equal(self.columns, np.arange(k)) else self.columns
        shape = (len(rows), self.n, B) if batch_last else (B, len(rows), self.n)
        J = np.zeros(shape) if k < self.n else np.empty(shape)
        for r, src in enumerate(rows):
            part = lin[:, src] if src < 3 else ang[:, src - 3]  # (k, B)
            if batch_last:
                J[r, cols] = part
            else:
                J[:, r, cols] = part.T
        return J


@dataclass(frozen=True, eq=False)
class PlanStep:
    """One chain joint of a :class:`ChainPlan` (constants only).

    Attributes:
        offset: the joint's constant translation in the axes of R, as (index, value)
            pairs of its nonzero components (p += sum value * R[:, index]).
        fold: None, or the constant rotation D folded into R (R <- R D) before this joint,
            because D does not map its axis onto a coordinate axis.
        principal: (k, sign) when the joint axis in the axes of R is sign * e_k (then the
            world axis is a column of R and a rotation turns two columns), else None.
        axis: the joint axis in the axes of R (unit vector).
    """

    offset: tuple[tuple[int, float], ...]
    fold: np.ndarray | None
    principal: tuple[int, float] | None
    axis: np.ndarray


@dataclass(frozen=True, eq=False)
class ChainPlan:
    """The forward pass of a :class:`Chain` with its constant rotations carried along.

    The world rotation of link i is R_i D_i, with R_i the running (3, 3, B) product and
    D_i a constant. A constant rotation C before a joint updates only D (D <- D C); a
    rotation G about the joint axis a updates R, as R D G = (R Rot(D a, q)) D, which is a
    plane rotation of two columns of R when D a is a coordinate axis (URDF joints are
    mostly such: rotations by multiples of 90 degrees), and the world axis R D a is then a
    column of R. D is folded into R (one 3 x 3 product per configuration) only before a
    joint whose axis it does not map onto a coordinate axis (a DH twist, say).

    Attributes:
        steps: one :class:`PlanStep` per chain joint.
        tip_offset: the tip frame's translation, as :attr:`PlanStep.offset`.
        tip_rotation: D times the tip frame's constant rotation.
    """

    steps: tuple[PlanStep, ...]
    tip_offset: tuple[tuple[int, float], ...]
    tip_rotation: np.ndarray


#: Components of a constant unit vector (an axis, a rotation folded into another) below
#: this are rounding of a multiple of 90 degrees (cos(pi / 2) = 6e-17): they are taken as
#: 0 (an error below 1e-14 in the Jacobian entries, whose tolerance is 1e-12).
_AXIS_TOL = 1e-14


def _principal(u: np.ndarray) -> tuple[int, float] | None:
    """(k, sign) if the unit vector ``u`` is sign * e_k to :data:`_AXIS_TOL`, else None."""
    k = int(np.argmax(np.abs(u)))
    rest = np.abs(np.delete(u, k))
    if abs(abs(u[k]) - 1.0) <= _AXIS_TOL and np.all(rest <= _AXIS_TOL):
        return k, float(np.sign(u[k]))
    return None


def _sparse(v: np.ndarray) -> tuple[tuple[int, float], ...]:
    """The nonzero components of a constant translation, relative to its norm."""
    size = float(np.max(np.abs(v)))
    return tuple((j, float(v[j])) for j in range(3) if abs(v[j]) > _AXIS_TOL * size)


def _plan(chain: Chain) -> ChainPlan:
    """The :class:`ChainPlan` of a chain."""
    D = np.eye(3)
    steps = []
    for i in range(len(chain.columns)):
        offset = _sparse(D @ chain.translations[i])
        D = D @ chain.rotations[i]
        axis = D @ chain.axes[i]
        principal = _principal(axis)
        fold = None
        if principal is None:
            fold, D = D, np.eye(3)
            axis = chain.axes[i]
            principal = _principal(axis)
        steps.append(PlanStep(offset, fold, principal, np.array(axis)))
    return ChainPlan(tuple(steps), _sparse(D @ chain.tip_translation), D @ chain.tip_rotation)


def _add_columns(p: np.ndarray, R: np.ndarray, offset: tuple[tuple[int, float], ...]) -> None:
    """Add R v to p in place, for a constant v given by its nonzero components."""
    for j, value in offset:
        p += R[:, j] * value


def cross3(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Cross products along axis 1 of (k, 3, ...) stacks (np.cross copies both inputs)."""
    out = np.empty_like(u)
    np.subtract(u[:, 1] * v[:, 2], u[:, 2] * v[:, 1], out=out[:, 0])
    np.subtract(u[:, 2] * v[:, 0], u[:, 0] * v[:, 2], out=out[:, 1])
    np.subtract(u[:, 0] * v[:, 1], u[:, 1] * v[:, 0], out=out[:, 2])
    return out


def _rotate(R: np.ndarray, axis: np.ndarray, c: np.ndarray, s: np.ndarray) -> np.ndarray:
    """R @ Rot(axis, q) for (3, 3, B) rotations, a constant unit axis, c = cos q, s = sin q."""
    K = np.array(
        [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
    )
    RK = np.einsum("ijb,jk->ikb", R, K)
    RK2 = np.einsum("ijb,jk->ikb", RK, K)
    return R + RK * s + RK2 * (1.0 - c)


def build_chain(
    model: Any, frame_id: int, joint_ids: tuple[int, ...], base_q: np.ndarray,
    data: Any = None,
) -> Chain | None:
    """The :class:`Chain` from the world to frame ``frame_id``, or None if not vectorizable.

    Args:
        model: the ``pin.Model``.
        frame_id: the tip frame.
        joint_ids: Pinocchio ids of the analyzed joints, in Jacobian column order.
        base_q: (nq,) configuration of the joints that are not analyzed.
        data: a ``pin.Data`` of the model to work in (default: a new one).

    Returns:
        None when a joint of the chain is a mimic or composite joint, or an analyzed joint
        is neither a pure rotation nor a pure translation (the caller then loops over
        Pinocchio).
    """
    import pinocchio as pin

    data = model.createData() if data is None else data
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


def plan_arrays(chain: Chain) -> tuple:
    """The :class:`ChainPlan` of ``chain`` as the plain arrays of the compiled forward pass.

    Returns:
        (offsets (k + 1, 3): each joint's constant translation in the axes of R, then the
        tip's; folds (k, 3, 3) and has_fold (k,); principal (k,) the coordinate axis k of a
        joint axis sign * e_k, else -1, with signs (k,); axes (k, 3) the joint axes in the
        axes of R; revolute (k,); columns (k,); n), read by
        :func:`fault_tolerance.batch.numba_chain.chain_block`.
    """
    plan = chain.plan
    k = len(plan.steps)
    offsets = np.zeros((k + 1, 3))
    folds = np.zeros((k, 3, 3))
    has_fold = np.zeros(k, dtype=np.bool_)
    principal = np.full(k, -1, dtype=np.int64)
    signs = np.ones(k)
    for i, step in enumerate(plan.steps):
        for j, value in step.offset:
            offsets[i, j] = value
        if step.fold is not None:
            folds[i], has_fold[i] = step.fold, True
        if step.principal is not None:
            principal[i], signs[i] = step.principal
    for j, value in plan.tip_offset:
        offsets[k, j] = value
    axes = np.array([step.axis for step in plan.steps], dtype=float).reshape(k, 3)
    return (offsets, folds, has_fold, principal, signs, axes,
            np.ascontiguousarray(chain.revolute, dtype=np.bool_),
            np.ascontiguousarray(chain.columns, dtype=np.int64), int(chain.n))
