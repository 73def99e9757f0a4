"""The candidate arms of one rank task as one kinematic chain batched over arms and samples.

Every candidate is a standard DH arm of revolute joints (:func:`fault_tolerance.design.dh_tables`).
Its Pinocchio model (:meth:`fault_tolerance.DHTable.mechanism`, built by
:func:`fault_tolerance.robot.loaders.dh.build_model`) is: joint i a revolute joint about z
(``JointModelRZ``) placed by ``standard_placements(...)[0][i]`` in its parent, and the tip
frame placed by ``standard_placements(...)[1]`` in the last joint. :class:`ArmBatch` holds
those same placements for C arms and evaluates the chain that
:func:`fault_tolerance.robot.chain.build_chain` reads from such a model (one constant SE(3)
before each joint, the z axis, a constant SE(3) to the tip), for all C arms and B samples
in one vectorized pass: no Pinocchio model is built per candidate, and no Python loop runs
per candidate or per configuration. ``tests/ranking/test_rank.py`` checks the placements and the
Jacobians against a freshly built ``pin.Model`` per arm (Pinocchio's
``computeFrameJacobian``) to 1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.design.realize import DHTables
from fault_tolerance.robot.chain import cross3
from fault_tolerance.robot.loaders.dh import standard_placements


@dataclass(frozen=True, eq=False)
class ArmBatch:
    """C serial arms of n revolute z joints, as constant transforms.

    Attributes:
        rotations: (C, n, 3, 3) rotation of joint i's placement in its parent.
        translations: (C, n, 3) translation of that placement.
        tip_rotation: (C, 3, 3) rotation of the tip frame in the last joint's frame.
        tip_translation: (C, 3) its translation.
    """

    rotations: np.ndarray
    translations: np.ndarray
    tip_rotation: np.ndarray
    tip_translation: np.ndarray

    @classmethod
    def from_tables(cls, tables: DHTables) -> ArmBatch:
        """The arms of standard DH tables (the placements their Pinocchio models get)."""
        placements, tip = standard_placements(tables.alpha, tables.a, tables.theta, tables.d,
                                              tables.base)
        return cls(
            rotations=np.ascontiguousarray(placements[..., :3, :3]),
            translations=np.ascontiguousarray(placements[..., :3, 3]),
            tip_rotation=np.ascontiguousarray(tip[..., :3, :3]),
            tip_translation=np.ascontiguousarray(tip[..., :3, 3]),
        )

    def __len__(self) -> int:
        """Number of arms C."""
        return int(self.rotations.shape[0])

    def __getitem__(self, index: slice) -> ArmBatch:
        """The arms of a slice (views)."""
        return ArmBatch(self.rotations[index], self.translations[index],
                        self.tip_rotation[index], self.tip_translation[index])

    def jacobians(self, qs: np.ndarray) -> np.ndarray:
        """Spatial tip Jacobians of every arm at every configuration, shape (C, B, 6, n).

        As :meth:`fault_tolerance.Mechanism.jacobians` of each arm's model (task
        ``"spatial"``, reference ``"local_world_aligned"``: rows [v; omega] of the tip
        point in world axes, one column per joint).

        Args:
            qs: (B, n) joint angles (radians), the same for every arm.
        """
        qs = np.asarray(qs, dtype=float)
        C, n = self.translations.shape[:2]
        B = qs.shape[0]
        R = np.zeros((3, 3, C, B))
        for i in range(3):
            R[i, i] = 1.0
        p = np.zeros((3, C, B))
        axes = np.empty((n, 3, C, B))
        origins = np.empty((n, 3, C, B))
        c, s = np.cos(qs.T), np.sin(qs.T)
        for i in range(n):
            p = p + np.einsum("ijcb,cj->icb", R, self.translations[:, i])
            R = np.einsum("ijcb,cjk->ikcb", R, self.rotations[:, i])
            axes[i] = R[:, 2]
            origins[i] = p
            x = R[:, 0] * c[i] + R[:, 1] * s[i]  # R @ Rz(q_i)
            R[:, 1] = R[:, 1] * c[i] - R[:, 0] * s[i]
            R[:, 0] = x
        tip = p + np.einsum("ijcb,cj->icb", R, self.tip_translation)
        lever = tip[None] - origins
        J = np.empty((C, B, 6, n))
        J[:, :, :3] = cross3(axes, lever).transpose(2, 3, 1, 0)
        J[:, :, 3:] = axes.transpose(2, 3, 1, 0)
        return J


__all__ = ["ArmBatch"]
