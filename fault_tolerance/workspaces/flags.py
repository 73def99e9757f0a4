"""Which task points are in the FTW, and why not: by the manifold engine or by closed forms.

For each point x the flags are ``pre`` (x in W(A): some configuration inside the artificial
limits A reaches x) and ``post[:, i]`` (A_i inside Theta_i(x): wherever joint i locks in
A_i, the other joints within their physical limits still reach x). x is in the FTW iff
all of them hold.

The general path (:func:`engine_flags`) reads both from the self-motion manifolds
(:func:`fault_tolerance.manifolds.engine.self_motions`): ``pre`` iff a component has a
run inside A, Theta_i(x) the union of joint i's ranges over the manifold within the
physical limits. For r = 1 both are exact to rounding; for r >= 2 the ranges are inner
approximations (their ends are local extremes), so the FTW found is conservative (never a point
outside the true FTW, possibly missing some inside). The planar 3R's closed forms
(:func:`closed_form_flags`) are the oracle and the fast path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.manifolds.engine import DEFAULT_SEEDS, self_motions
from fault_tolerance.manifolds.result import JointRange, merge_ranges
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.workspaces.circle import TWO_PI
from fault_tolerance.workspaces.coverage import ends_and_coverage
from fault_tolerance.workspaces.limits import physical_limits
from fault_tolerance.workspaces.planar3r import Planar3R
from fault_tolerance.workspaces.reach import reachable
from fault_tolerance.workspaces.result import Conditions

#: Slack (rad, m) when testing that an artificial range lies in a range of Theta_i.
CONTAIN_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class PointFlags(Conditions):
    """The FTW conditions at P task points.

    Attributes:
        points: (P, k) the task points.
        reachable: (P,) some configuration within the physical limits reaches the point.
        pre: (P,) the point is in W(A).
        post: (P, n) A_i lies in Theta_i(x), per joint.
        cpu: CPU seconds the flags took (summed over the parts).
    """

    points: np.ndarray
    reachable: np.ndarray
    pre: np.ndarray
    post: np.ndarray
    cpu: float = 0.0

    def take(self, index: np.ndarray) -> PointFlags:
        """The flags of a subset of the points."""
        return PointFlags(self.points[index], self.reachable[index], self.pre[index],
                          self.post[index], self.cpu)


def concatenate_flags(parts: list[PointFlags]) -> PointFlags:
    """The flags of several point sets, in order."""
    points, reachable, pre, post = (np.concatenate([getattr(p, f) for p in parts])
                                    for f in ("points", "reachable", "pre", "post"))
    return PointFlags(points, reachable, pre, post, cpu=float(sum(p.cpu for p in parts)))


def holds(ranges: tuple[JointRange, ...], lower: float, upper: float, periodic: bool,
          tol: float = CONTAIN_TOL) -> bool:
    """True when [lower, upper] lies inside one of the disjoint ``ranges`` of a joint."""
    width = upper - lower
    for r in ranges:
        if r.full:
            return True
        if periodic:
            u = (lower - r.lower) % TWO_PI
            u = u - TWO_PI if u > TWO_PI - tol else u
            if u + width <= r.width + tol:
                return True
        elif r.lower - tol <= lower and upper <= r.upper + tol:
            return True
    return False


def limited(mech: Mechanism) -> bool:
    """True when some joint's physical limits cut its range (narrower than a turn)."""
    lo, hi = np.asarray(mech.lower, float), np.asarray(mech.upper, float)
    rot = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    with np.errstate(invalid="ignore"):
        cut = np.isfinite(lo) & np.isfinite(hi) & ~(rot & (hi - lo >= TWO_PI))
    return bool(cut.any() or (~rot & (np.isfinite(lo) | np.isfinite(hi))).any())


def engine_theta(
    mech: Mechanism, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
    physical: str = "physical", seeds: int = DEFAULT_SEEDS, seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, list[list[tuple[JointRange, ...]]]]:
    """(reachable (P,), in W(A) (P,), Theta_i(x) per point and joint) from the manifolds.

    Args:
        mech: the arm, its task redundant (r >= 1).
        points: (P, k) task points in the task's first target form.
        lower: (n,) the lower artificial limits A (within the physical ones).
        upper: (n,) the upper artificial limits.
        physical: ``"physical"`` (the mechanism's limits bound the joints after a
            failure) or ``"none"``.
        seeds: inverse-kinematics seeds per point.
        seed: the seed of the seeds.
    """
    if np.any(np.asarray(upper) - np.asarray(lower) <= 0):
        raise InputError("a standby joint (a zero-width artificial range) needs the planar "
                         "3R's closed forms; the manifold engine needs ranges of positive "
                         "width", parameter="artificial")
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    separate = physical == "physical" and limited(mech)
    if mech.r == 1:  # W(A) from the traced runs inside A (exact)
        sms = self_motions(mech, points, limits=np.column_stack([lower, upper]), seeds=seeds,
                           seed=seed, unreachable="empty")
        pre = np.array([any(c.runs for c in sm.components) for sm in sms], dtype=bool)
    else:  # sampled manifolds rarely enter a narrow box: inverse kinematics inside A
        sms, pre = None, reachable(mech, points, lower, upper, seed=seed)
    phys = self_motions(mech, points, limits="physical" if separate else "none", seeds=seeds,
                        seed=seed, unreachable="empty") if separate or sms is None else sms
    reach = np.array([bool(sm.components) for sm in phys], dtype=bool)
    thetas = [[sm.joint_range(i, within_limits=True) if separate else
               merge_ranges([c.ranges[i] for c in sm.components], bool(sm.periodic[i]))
               for i in range(mech.n)] for sm in phys]
    return reach | pre, pre, thetas


def engine_flags(
    mech: Mechanism, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
    physical: str = "physical", seeds: int = DEFAULT_SEEDS, seed: int = 0,
    sampled: bool = True,
) -> PointFlags:
    """The FTW conditions at ``points`` (P, k) through the manifold engine.

    The arguments are those of :func:`engine_theta`. r = 1: the traced manifolds. r >= 2:
    W(A) by inverse kinematics inside A; at the points in W(A), A_i inside Theta_i(x) is
    tried for every joint on its own, whatever the other joints' answers, by the engine's
    bounded ascents from the ends of A_i (:mod:`fault_tolerance.workspaces.coverage`, a
    "yes" is certain; a joint with an unreachable end is not inside). A point whose ends
    are all reachable and that the ascents leave open for some joint goes to the sampled
    manifolds (``sampled``: 0.7-1 s per point on the Panda); at a point with an unreachable
    end (outside the FTW whatever they say) the ascents' answers stand, which on 26 such
    Panda cells the sampled manifolds did not change once. Outside W(A) ``post`` is not
    tested (False): the post-failure parts are measured inside W(A) only.
    """
    pts = np.asarray(points, float)
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)
    if mech.r == 1:
        reach, pre, thetas = engine_theta(mech, pts, lower, upper, physical, seeds, seed)
        return PointFlags(pts, reach, pre, _holds_all(mech, thetas, lower, upper) &
                          reach[:, None])
    pre = reachable(mech, pts, lower, upper, seed=seed)
    ends, covered = ends_and_coverage(mech, pts, lower, upper, physical_limits(mech, physical),
                                      pre, seed)
    reach = pre | ends.any(axis=1)
    post = covered
    run = pre & ends.all(axis=1) & ~covered.all(axis=1) & bool(sampled)
    if run.any():
        r_reach, _, thetas = engine_theta(mech, pts[run], lower, upper, physical, seeds, seed)
        reach[run] |= r_reach
        post[run] |= _holds_all(mech, thetas, lower, upper)
    return PointFlags(pts, reach, pre, post & reach[:, None])


def _holds_all(mech: Mechanism, thetas: list, lower: np.ndarray,
               upper: np.ndarray) -> np.ndarray:
    """(P, n) A_i inside Theta_i(x) for every point's ranges."""
    periodic = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    return np.array([[holds(th[i], float(lower[i]), float(upper[i]), bool(periodic[i]))
                      for i in range(mech.n)] for th in thetas], dtype=bool).reshape(-1, mech.n)


def closed_form_flags(arm: Planar3R, lower: np.ndarray, upper: np.ndarray,
                      points: np.ndarray) -> PointFlags:
    """The FTW conditions at planar points (P, 2) of a planar 3R without physical limits."""
    arcs = arm.arcs(lower, upper)
    pts = np.asarray(points, dtype=float)
    rho, theta = np.hypot(pts[:, 0], pts[:, 1]), np.arctan2(pts[:, 1], pts[:, 0])
    L = np.sort(arm.lengths)
    reach = (rho <= arm.reach) & (rho >= max(0.0, L[2] - L[0] - L[1]))
    pre = arm.pre(arcs, rho, theta[:, None])[:, 0]
    post = np.column_stack([arm.post(0, arcs, rho, theta), arm.post(1, arcs, rho),
                            arm.post(2, arcs, rho)])
    return PointFlags(pts, reach, pre & reach, post & reach[:, None])


__all__ = ["CONTAIN_TOL", "PointFlags", "closed_form_flags", "concatenate_flags",
           "engine_flags", "engine_theta", "holds", "limited"]
