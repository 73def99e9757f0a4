"""Closed forms of the planar 3R arm on the planar-position task (r = 1), without joint limits.

Write the joint variables as link angles phi_i = q_i + offset_i (phi_1 absolute, phi_2 and
phi_3 relative), the tip x = rho u(theta) with u(a) = (cos a, sin a), and the links
l1, l2, l3. Locking one joint leaves a 2R arm, whose reachable set is an annulus:

- joint 1 locked at c: the elbow is fixed at l1 u(c); x is reachable iff
  |l2 - l3| <= |x - l1 u(c)| <= l2 + l3, i.e. cos(c - theta) lies in
  [(rho^2 + l1^2 - (l2 + l3)^2) / (2 rho l1), (rho^2 + l1^2 - (l2 - l3)^2) / (2 rho l1)]:
  an annulus about the locked shoulder's elbow;
- joint 2 locked at c: links 1 and 2 are one link of length d12 = |l1 + l2 u(c)|, and x is
  reachable iff |d12 - l3| <= rho <= d12 + l3: an annulus about the base, i.e. cos c in
  [(|rho - l3|^2 - l1^2 - l2^2) / (2 l1 l2), ((rho + l3)^2 - l1^2 - l2^2) / (2 l1 l2)];
- joint 3 locked at c: links 2 and 3 are one link of length d23 = |l2 + l3 u(c)|, and
  cos c in [((rho - l1)^2 - l2^2 - l3^2) / (2 l2 l3), ((rho + l1)^2 - l2^2 - l3^2) / (2 l2 l3)].

So Theta_i(x), the lock values of joint i that leave x reachable, is a cosine band
(:mod:`fault_tolerance.workspaces.circle`), and A_i inside Theta_i(x) is a test on the extremes of
cos over the arc A_i.

The pre-failure workspace W(A) uses the rotation by phi_1: f(phi) = R(phi_1) g(phi_2, phi_3)
with g = l1 + l2 u(phi_2) + l3 u(phi_2 + phi_3), so x is in W(A) iff theta - phi_1 is in
Psi(rho), the angles of g over A_2 x A_3 at radius rho, for some phi_1 in A_1. The ends of
Psi(rho) are where g is singular (phi_3 = 0 or pi) or on a face of the box A_2 x A_3, each a
closed form; a point is tested by the closed-form inverse kinematics of the 2R (l2, l3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.workspaces.circle import (
    TWO_PI,
    arc_in_band,
    band_breaks,
    cos_extremes,
    on_arc,
    partition,
)

#: Largest tip error (m) of the closed form against the mechanism's kinematics.
FK_TOL = 1e-9
#: Configurations the closed form is checked against.
FK_CHECKS = 8


@dataclass(frozen=True)
class Arcs:
    """Artificial limits as arcs of link angles: phi_i in start_i + [0, width_i]."""

    start: np.ndarray
    width: np.ndarray


@dataclass(frozen=True)
class Planar3R:
    """A planar 3R arm: link lengths (m) and the offsets phi_i = q_i + offsets_i (rad)."""

    lengths: tuple[float, float, float]
    offsets: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def reach(self) -> float:
        """l1 + l2 + l3 (m)."""
        return float(sum(self.lengths))

    def arcs(self, lower: np.ndarray, upper: np.ndarray) -> Arcs:
        """The arcs of link angles of joint limits (n,) ``lower`` and ``upper`` (joint values)."""
        width = np.minimum(np.asarray(upper, float) - np.asarray(lower, float), TWO_PI)
        return Arcs(start=np.asarray(lower, float) + np.asarray(self.offsets), width=width)

    def tip(self, q: np.ndarray) -> np.ndarray:
        """(B, 2) tip positions of joint values q (B, 3)."""
        phi = np.cumsum(np.asarray(q, float) + np.asarray(self.offsets), axis=-1)
        L = np.asarray(self.lengths)
        return np.stack([np.cos(phi) @ L, np.sin(phi) @ L], axis=-1)

    # ------------------------------------------------------------ post-failure bands
    def band(self, joint: int, rho: np.ndarray,
             theta: np.ndarray | float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(shift, lo, hi) of Theta_joint(x) = {c : lo <= cos(c - shift) <= hi} in link angles."""
        l1, l2, l3 = self.lengths
        rho = np.asarray(rho, dtype=float)
        if joint == 0:
            r = np.maximum(rho, 1e-12)
            lo = (r * r + l1 * l1 - (l2 + l3) ** 2) / (2 * r * l1)
            hi = (r * r + l1 * l1 - (l2 - l3) ** 2) / (2 * r * l1)
            return np.asarray(theta, dtype=float), lo, hi
        if joint == 1:
            lo = ((rho - l3) ** 2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
            hi = ((rho + l3) ** 2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        else:
            lo = ((rho - l1) ** 2 - l2 * l2 - l3 * l3) / (2 * l2 * l3)
            hi = ((rho + l1) ** 2 - l2 * l2 - l3 * l3) / (2 * l2 * l3)
        return np.zeros_like(rho), lo, hi

    def post(self, joint: int, arcs: Arcs, rho: np.ndarray,
             theta: np.ndarray | float = 0.0) -> np.ndarray:
        """True where A_joint lies inside Theta_joint(x): x survives every lock in A_joint."""
        shift, lo, hi = self.band(joint, rho, theta)
        return arc_in_band(arcs.start[joint], arcs.width[joint], shift, lo, hi)

    def radial(self, joint: int, arcs: Arcs) -> tuple[float, float]:
        """The radii [lo, hi] where A_joint lies in Theta_joint (joints 2 and 3: annuli)."""
        l1, l2, l3 = self.lengths
        cmin, cmax = cos_extremes(arcs.start[joint], arcs.width[joint])
        a, b, other = (l1, l2, l3) if joint == 1 else (l2, l3, l1)
        dmin = float(np.sqrt(max(a * a + b * b + 2 * a * b * cmin, 0.0)))
        dmax = float(np.sqrt(max(a * a + b * b + 2 * a * b * cmax, 0.0)))
        return max(other - dmin, dmax - other, 0.0), other + dmin

    # ------------------------------------------------------------ pre-failure workspace
    def psi_breaks(self, arcs: Arcs, rho: np.ndarray) -> np.ndarray:
        """(R, 12) angles of g at radius rho that can end Psi(rho) (NaN where none).

        phi_3 = 0 or pi (g singular), phi_2 at an end of A_2, phi_3 at an end of A_3.
        """
        l1, l2, l3 = self.lengths
        s, w = arcs.start, arcs.width
        rho = np.asarray(rho, dtype=float)[:, None]
        out = []
        with np.errstate(invalid="ignore", divide="ignore"):
            for phi3 in (0.0, np.pi):  # links 2 and 3 in line: g = l1 + b u(phi_2)
                b = l2 + l3 * np.cos(phi3)
                ok3 = bool(on_arc(phi3, s[2], w[2])) and abs(b) > 1e-15
                c = (rho * rho - l1 * l1 - b * b) / (2 * l1 * b) if ok3 else np.nan + rho
                a = np.arccos(c)
                for phi2 in (a, -a):
                    g = l1 + b * np.exp(1j * phi2)
                    out.append(np.where(on_arc(phi2, s[1], w[1]), np.angle(g), np.nan))
            for end in (s[1], s[1] + w[1]):  # phi_2 at an end: a circle of radius l3
                c2 = l1 + l2 * np.exp(1j * end)
                c = (rho * rho - abs(c2) ** 2 - l3 * l3) / (2 * abs(c2) * l3)
                a = np.arccos(c) if w[1] < TWO_PI else np.nan + rho
                for beta in (np.angle(c2) + a, np.angle(c2) - a):
                    g = c2 + l3 * np.exp(1j * beta)
                    out.append(np.where(on_arc(beta - end, s[2], w[2]), np.angle(g), np.nan))
            for end in (s[2], s[2] + w[2]):  # phi_3 at an end: a circle about the base
                v = l2 + l3 * np.exp(1j * end)
                m, gamma = abs(v), np.angle(v)
                c = (rho * rho - l1 * l1 - m * m) / (2 * l1 * m)
                a = np.arccos(c) if w[2] < TWO_PI else np.nan + rho
                for t in (a, -a):
                    g = l1 + m * np.exp(1j * t)
                    out.append(np.where(on_arc(t - gamma, s[1], w[1]), np.angle(g), np.nan))
        return np.concatenate(out, axis=1)

    def in_g(self, arcs: Arcs, rho: np.ndarray, psi: np.ndarray,
             tol: float = 1e-12) -> np.ndarray:
        """True where rho u(psi) = g(phi_2, phi_3) for some (phi_2, phi_3) in A_2 x A_3."""
        l1, l2, l3 = self.lengths
        p = np.asarray(rho)[..., None] * np.exp(1j * psi) if np.ndim(rho) < np.ndim(psi) \
            else rho * np.exp(1j * psi)
        p = p - l1
        c = (np.abs(p) ** 2 - l2 * l2 - l3 * l3) / (2 * l2 * l3)
        ok = np.abs(c) <= 1.0 + tol
        phi3 = np.arccos(np.clip(c, -1.0, 1.0))
        out = np.zeros(np.shape(p), dtype=bool)
        for sign in (1.0, -1.0):
            f3 = sign * phi3
            f2 = np.angle(p) - np.arctan2(l3 * np.sin(f3), l2 + l3 * np.cos(f3))
            out |= ok & on_arc(f2, arcs.start[1], arcs.width[1], tol) & \
                on_arc(f3, arcs.start[2], arcs.width[2], tol)
        return out

    def pre(self, arcs: Arcs, rho: np.ndarray, theta: np.ndarray,
            psi: np.ndarray | None = None) -> np.ndarray:
        """(R, M) True where rho_r u(theta_rm) is in W(A) (rho (R,), theta (R, M)).

        W(A) at radius rho is Psi(rho) + A_1: each piece of Psi, moved by every angle of A_1
        (``psi``: :meth:`psi_breaks` of rho, if already known).
        """
        rho = np.asarray(rho, dtype=float)
        psi = self.psi_breaks(arcs, rho) if psi is None else psi
        part = partition(psi)
        flags = (part.width > 0) & self.in_g(arcs, rho[:, None], part.mid)
        # Psi's isolated points count too (a standby joint 2 or 3: g traces a curve)
        points = np.isfinite(psi) & self.in_g(arcs, rho[:, None], np.nan_to_num(psi, nan=0.0),
                                               1e-9)
        valid = np.concatenate([flags, points], axis=1)
        start = np.concatenate([part.start, np.nan_to_num(psi, nan=0.0)], axis=1)
        width = np.concatenate([part.width, np.zeros_like(psi)], axis=1) + arcs.width[0]
        # theta is in W(A) iff theta - phi_1 is in Psi for some phi_1 in A_1
        u = (np.asarray(theta)[..., None] - arcs.start[0] - start[:, None, :]) % TWO_PI
        return np.any((u <= width[:, None, :]) & valid[:, None, :], axis=-1)

    def pre_breaks(self, arcs: Arcs, rho: np.ndarray,
                   psi: np.ndarray | None = None) -> np.ndarray:
        """(R, 24) angles theta that can end W(A) at radius rho: Psi's ends moved by A_1's."""
        psi = self.psi_breaks(arcs, rho) if psi is None else psi
        return np.concatenate([psi + arcs.start[0], psi + arcs.start[0] + arcs.width[0]],
                              axis=1)

    def post1_breaks(self, arcs: Arcs, rho: np.ndarray) -> np.ndarray:
        """(R, 8) angles theta that can end the joint-1 condition at radius rho."""
        _, lo, hi = self.band(0, rho)
        ends = (arcs.start[0], arcs.start[0] + arcs.width[0])
        return np.concatenate([band_breaks(e, lo, hi) for e in ends], axis=-1)

    def critical_radii(self, arcs: Arcs) -> np.ndarray:
        """Radii where a candidate of Psi or of the joint-1 band appears or disappears.

        The integrands of the areas are smooth between these (up to kinks where two ends
        cross), so the radial quadrature is split there.
        """
        l1, l2, l3 = self.lengths
        s, w = arcs.start, arcs.width
        out = [0.0, self.reach, abs(l1 - l2 - l3), abs(l1 - abs(l2 - l3)), l1 + abs(l2 - l3)]
        for b in (l2 + l3, l2 - l3):
            out += [abs(l1 + b), abs(l1 - b)]
        for end in (s[1], s[1] + w[1]):
            d = abs(l1 + l2 * np.exp(1j * end))
            out += [d + l3, abs(d - l3)]
        for end in (s[2], s[2] + w[2]):
            m = abs(l2 + l3 * np.exp(1j * end))
            out += [l1 + m, abs(l1 - m)]
        for e2 in (s[1], s[1] + w[1]):
            for e3 in (s[2], s[2] + w[2]):
                out.append(abs(l1 + l2 * np.exp(1j * e2) + l3 * np.exp(1j * (e2 + e3))))
        for j in (1, 2):
            out += list(self.radial(j, arcs))
        return np.unique(np.clip(np.array(out, dtype=float), 0.0, self.reach))


def planar3r_of(mech: Any) -> Planar3R | None:
    """The closed form of a mechanism that is a planar 3R on the planar-position task, or None.

    Three revolute joints (a DH table, a URDF, any source with kinematics) whose tip, by the
    closed form with the link lengths and offsets read from the mechanism, agrees with its
    own kinematics to :data:`FK_TOL` at a few configurations.
    """
    if getattr(mech, "task", None) != "planar-position" or getattr(mech, "n", 0) != 3:
        return None
    if not getattr(mech, "has_kinematics", False):
        return None
    dh = getattr(mech, "dh", None)
    arm = _from_dh(dh) if dh is not None else _from_kinematics(mech)
    if arm is None:
        return None
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (FK_CHECKS, 3))
    err = np.abs(arm.tip(q) - mech.tip_positions(q)[:, :2]).max()
    return arm if err <= FK_TOL else None


def _from_dh(dh: dict) -> Planar3R | None:
    """The link lengths and offsets of a standard DH table of three revolute joints."""
    if len(dh["a"]) != 3 or tuple(dh["type"]) != ("R", "R", "R"):
        return None
    a = np.asarray(dh["a"], dtype=float)
    if dh.get("convention") != "standard" or np.any(np.abs(a) < 1e-12):
        return None
    flip = np.pi * (a < 0)
    offsets = np.asarray(dh["theta"], dtype=float) + flip - np.r_[0.0, flip[:2]]
    l1, l2, l3 = (float(v) for v in np.abs(a))
    o1, o2, o3 = (float(v) for v in offsets)
    return Planar3R((l1, l2, l3), (o1, o2, o3))


def _from_kinematics(mech: Any) -> Planar3R | None:
    """Link lengths and offsets from the tip and the planar Jacobian at q = 0.

    A joint turning about +z at p moves the tip x with the column (-(x - p)_y, (x - p)_x),
    so p = x - (J[1, i], -J[0, i]); the closed form needs joint 1 at the origin (the caller
    checks the whole forward kinematics, so any other geometry is refused there).
    """
    q = np.zeros(3)
    tip = mech.tip_positions(q[None])[0, :2]
    J = mech.jacobian(q)
    if J.shape != (2, 3):
        return None
    joints = tip[None, :] - np.stack([J[1], -J[0]], axis=1)
    links = np.diff(np.vstack([joints, tip]), axis=0)
    lengths = np.hypot(links[:, 0], links[:, 1])
    if np.any(lengths < 1e-12):
        return None
    heading = np.arctan2(links[:, 1], links[:, 0])
    o1, o2, o3 = (float(v) for v in np.diff(np.r_[0.0, heading]))
    l1, l2, l3 = (float(v) for v in lengths)
    return Planar3R((l1, l2, l3), (o1, o2, o3))


__all__ = ["FK_TOL", "Arcs", "Planar3R", "planar3r_of"]
