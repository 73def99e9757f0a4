"""The one joint-box rule: where every sampler and optimizer of the package may put a joint.

* A joint with finite limits is **bounded**: sampled within [lower, upper], and optimizers
  keep it there (``wrap`` clips it).
* A revolute (or continuous) joint without finite limits is **periodic**: sampled in
  [-pi, pi), and angles wrap to [-pi, pi).
* A prismatic joint without finite limits is sampled within
  :data:`UNLIMITED_PRISMATIC_RANGE` (1 m) of its nominal position q0 and is not bounded:
  a search starts there and its optimizer may move the joint anywhere; a map's statistics
  are over that stroke (its result records the box in ``lower``/``upper``). Give the joint
  limits (a DH table's ``lower``/``upper`` columns, a URDF ``<limit>``) for another stroke.

``limits=False`` (``search --no-limits``) ignores every joint limit: each revolute joint is
periodic and each prismatic joint follows the unlimited rule. search, map, rank and the
commands built on them all use :func:`joint_box`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

#: Joint types that turn: periodic when they have no finite limits.
REVOLUTE = ("revolute", "continuous")
#: Half-width (metres) of the sampled stroke of a prismatic joint without limits, around q0.
UNLIMITED_PRISMATIC_RANGE = 1.0


class JointModel(Protocol):
    """What :func:`joint_box` reads of a mechanism (a :class:`~fault_tolerance.Mechanism`)."""

    @property
    def joint_types(self) -> Sequence[str]:
        """Per joint: ``"revolute"``, ``"continuous"``, ``"prismatic"``, ..."""

    @property
    def lower(self) -> np.ndarray:
        """(n,) lower joint limits, ``-inf`` where unlimited."""

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper joint limits, ``+inf`` where unlimited."""

    @property
    def q0(self) -> np.ndarray:
        """(n,) nominal configuration."""


def periodic_joints(joint_types: Sequence[str], lower: Any, upper: Any) -> np.ndarray:
    """(n,) True for the revolute joints without finite limits (the periodic ones)."""
    rot = np.array([t in REVOLUTE for t in joint_types], dtype=bool)
    return rot & ~(np.isfinite(lower) & np.isfinite(upper))


TWO_PI = 2.0 * np.pi


def wrap_angles(q: Any, periodic: np.ndarray) -> np.ndarray:
    """A copy of q, shape (..., n), with the ``periodic`` coordinates wrapped to [-pi, pi)."""
    out = np.array(q, dtype=float, copy=True)
    out[..., periodic] = (out[..., periodic] + np.pi) % TWO_PI - np.pi
    return out


def angle_difference(a: Any, b: Any, periodic: np.ndarray) -> np.ndarray:
    """A - b, shape (..., n), the ``periodic`` coordinates the shorter way round ([-pi, pi])."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if periodic.all():
        d -= TWO_PI * np.rint(d * (1.0 / TWO_PI))
    elif periodic.any():
        d[..., periodic] -= TWO_PI * np.rint(d[..., periodic] * (1.0 / TWO_PI))
    return d


@dataclass(frozen=True, eq=False)
class JointBox:
    """The box a sampler draws from and the bounds an optimizer respects.

    Attributes:
        lower: (n,) lower sampling bound (the joint limit; -pi for periodic joints,
            q0 - 1 m for unlimited prismatic ones), rad or m.
        upper: (n,) upper sampling bound (likewise), rad or m.
        bounded: (n,) True where ``lower <= q <= upper`` is enforced (clipped).
        periodic: (n,) True for revolute joints without limits (wrapped to [-pi, pi)).
    """

    lower: np.ndarray
    upper: np.ndarray
    bounded: np.ndarray
    periodic: np.ndarray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.lower.size)

    def scale(self, u: np.ndarray) -> np.ndarray:
        """Points u in [0, 1)^n, shape (..., n), mapped into the box: lower + u (upper - lower)."""
        return self.lower + np.asarray(u, dtype=float) * (self.upper - self.lower)

    def scipy_bounds(self) -> list[tuple[float | None, float | None]]:
        """Bounds for scipy.optimize: (lo, hi) for bounded joints, (None, None) otherwise."""
        return [
            (float(lo), float(hi)) if b else (None, None)
            for lo, hi, b in zip(self.lower, self.upper, self.bounded)
        ]

    def wrap(self, q: np.ndarray) -> np.ndarray:
        """A copy of q, shape (..., n): periodic joints wrapped to [-pi, pi), bounded clipped."""
        out = wrap_angles(q, self.periodic)
        b = self.bounded
        out[..., b] = np.clip(out[..., b], self.lower[b], self.upper[b])
        return out

    def difference(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """A - b, shape (..., n), with the periodic joints' differences wrapped to [-pi, pi]."""
        return angle_difference(a, b, self.periodic)

    def at_limits(self, q: np.ndarray, tol: float = 1e-6) -> np.ndarray:
        """(n,) True where a bounded joint sits within ``tol`` of a limit."""
        near = (np.abs(q - self.lower) <= tol) | (np.abs(q - self.upper) <= tol)
        return self.bounded & near


def trajectory_on_limits(q: np.ndarray, joint_types: Sequence[str], lower: Any, upper: Any
                         ) -> np.ndarray:
    """A joint trajectory (K, n) moved by whole turns per joint onto the limits' sheet.

    Each revolute joint's column is shifted by the one 2 pi k that puts its first finite
    value where :func:`canonical_angles` puts it, so a continuous trajectory stays continuous
    (no jump of 2 pi where a per-row choice would switch equivalents) and one inside the
    limits reads inside them (the Panda's joint 6 at 3.44, not -2.84). NaN rows stay NaN.
    """
    out = np.array(q, dtype=float, copy=True)
    finite = np.isfinite(out).all(axis=1)
    if not finite.any():
        return out
    first = out[int(np.argmax(finite))]
    shift = canonical_angles(first, joint_types, lower, upper) - first
    return out + np.where(np.isfinite(shift), shift, 0.0)


def canonical_angles(q: Any, joint_types: Sequence[str], lower: Any, upper: Any) -> np.ndarray:
    """The same configuration with each revolute angle as the equivalent nearest to 0.

    A revolute joint at q is at the same pose at q + 2 pi k; among the equivalents inside
    [lower, upper] (a joint whose limits span more than 2 pi, such as a UR5's +-2 pi, has
    several) this picks the one of least magnitude (4.893 rad becomes -1.390), also for an
    angle given outside its limits (a trace on the torus brings a limited joint back 2 pi
    away: -2.576 becomes 3.707 for the Panda's joint 6). Unlimited revolute joints land in
    [-pi, pi]; prismatic joints and angles with no equivalent inside their limits are kept.
    Shape (..., n).
    """
    out = np.array(q, dtype=float, copy=True)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    two_pi = TWO_PI
    for j, kind in enumerate(joint_types):
        if kind not in REVOLUTE:
            continue
        x = out[..., j]
        near = x - two_pi * np.round(x / two_pi)  # in [-pi, pi]
        best = np.full_like(x, np.inf)
        for k in (0.0, 1.0, -1.0):  # the equivalents around 0, least magnitude first
            c = near + k * two_pi
            ok = (c >= lo[j] - 1e-12) & (c <= hi[j] + 1e-12) & (np.abs(c) < np.abs(best))
            best = np.where(ok, c, best)
        out[..., j] = np.where(np.isfinite(best), best, x)
    return out


def joint_box(mech: JointModel, limits: bool = True) -> JointBox:
    """The joint box of a mechanism (the rule of the module docstring).

    Args:
        mech: the mechanism (its ``lower``/``upper`` limits, ``joint_types``, ``q0``).
        limits: False ignores every joint limit (``--no-limits``): revolute joints become
            periodic, prismatic joints unlimited.
    """
    lower = np.array(mech.lower, dtype=float)
    upper = np.array(mech.upper, dtype=float)
    finite = np.isfinite(lower) & np.isfinite(upper) & bool(limits)
    rot = np.array([t in REVOLUTE for t in mech.joint_types], dtype=bool)
    periodic = rot & ~finite
    slider = ~rot & ~finite
    q0 = np.asarray(mech.q0, dtype=float)
    lower[periodic], upper[periodic] = -np.pi, np.pi
    lower[slider] = q0[slider] - UNLIMITED_PRISMATIC_RANGE
    upper[slider] = q0[slider] + UNLIMITED_PRISMATIC_RANGE
    return JointBox(lower=lower, upper=upper, bounded=finite, periodic=periodic)


def torus_box(mech: JointModel) -> JointBox:
    """The box of the self-motion manifolds: every revolute joint on the whole circle.

    A manifold of a task point lives on the torus of the revolute joints whatever their
    limits (the limits select part of it afterwards), so every revolute joint is periodic
    here; a prismatic joint keeps its limits (q0 +- 1 m without them) and is not bounded.
    """
    lower = np.array(mech.lower, dtype=float)
    upper = np.array(mech.upper, dtype=float)
    rot = np.array([t in REVOLUTE for t in mech.joint_types], dtype=bool)
    q0 = np.asarray(mech.q0, dtype=float)
    finite = np.isfinite(lower) & np.isfinite(upper)
    lower = np.where(rot, -np.pi, np.where(finite, lower, q0 - UNLIMITED_PRISMATIC_RANGE))
    upper = np.where(rot, np.pi, np.where(finite, upper, q0 + UNLIMITED_PRISMATIC_RANGE))
    return JointBox(lower=lower, upper=upper, bounded=np.zeros(rot.size, dtype=bool),
                    periodic=rot)


def revolute_box(n: int) -> JointBox:
    """The box of n periodic revolute joints, [-pi, pi)^n (rank's realized arms)."""
    return JointBox(lower=np.full(n, -np.pi), upper=np.full(n, np.pi),
                    bounded=np.zeros(n, dtype=bool), periodic=np.ones(n, dtype=bool))


__all__ = [
    "REVOLUTE", "TWO_PI", "UNLIMITED_PRISMATIC_RANGE", "JointBox", "JointModel",
    "angle_difference", "canonical_angles", "joint_box", "periodic_joints", "revolute_box",
    "torus_box", "wrap_angles",
]
