"""The probability of task completion for a set of task points (the model of docs/ftw.md).

Model: joint i fails (locks) with probability p_i, independently of the others; a failed
joint locks at a value c distributed uniformly over its artificial range A_i (at the
value itself for a standby joint, A_i = {c}); at most K joints fail. The task, a finite
set of points X, is completed when every point of X is in W(A) (before the failure) and,
after the failure of the set S of joints at the values c_S, every point is reachable with
the other joints within their physical limits. So

    P(completion) = [X in W(A)] * sum over |S| <= K of P(exactly S fails) * R(S),

with P(exactly S fails) = prod_{i in S} p_i prod_{j not in S} (1 - p_j), R({}) = 1 and
R(S) the probability over the lock values c_S that every point stays reachable:
R({i}) = |A_i cap (intersection over x in X of Theta_i(x))| / |A_i|. More than K
failures count as not completed, so the sum is a lower bound when K < n.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from fault_tolerance.manifolds.result import JointRange
from fault_tolerance.workspaces.circle import band_breaks, in_band, on_arc, partition
from fault_tolerance.workspaces.planar3r import Arcs, Planar3R


def failure_sets(p: np.ndarray, max_failures: int) -> list[tuple[tuple[int, ...], float]]:
    """((S, P(exactly the joints S fail)), ...) for every S with |S| <= K, {} first."""
    n = p.size
    out = []
    for k in range(min(max_failures, n) + 1):
        for S in itertools.combinations(range(n), k):
            mask = np.zeros(n, dtype=bool)
            mask[list(S)] = True
            out.append((S, float(np.prod(np.where(mask, p, 1.0 - p)))))
    return out


def band_lock_fraction(start: float, width: float, shift: np.ndarray, lo: np.ndarray,
                       hi: np.ndarray) -> float:
    """The share of the arc (start, width) inside every band (P,) lo <= cos(c - shift) <= hi."""
    shift = np.broadcast_to(shift, np.shape(lo))
    if width <= 0:
        return float(np.all(in_band(start, shift, lo, hi)))
    breaks = np.r_[band_breaks(shift, lo, hi).ravel(), start, start + width][None]
    part = partition(breaks)
    mid = part.mid[0]
    ok = on_arc(mid, start, width) & np.all(
        in_band(mid[None, :], shift[:, None], lo[:, None], hi[:, None]), axis=0)
    return float(min(1.0, part.measure(ok[None])[0] / width))


def closed_lock_fractions(arm: Planar3R, arcs: Arcs, points: np.ndarray) -> np.ndarray:
    """(3,) R({i}) of each joint of a planar 3R for the task points (P, 2)."""
    rho, theta = np.hypot(points[:, 0], points[:, 1]), np.arctan2(points[:, 1], points[:, 0])
    out = np.empty(3)
    for j in range(3):
        shift, lo, hi = arm.band(j, rho, theta)
        out[j] = band_lock_fraction(float(arcs.start[j]), float(arcs.width[j]), shift, lo, hi)
    return out


def range_lock_fraction(ranges: Sequence[tuple[JointRange, ...]], lower: float, upper: float,
                        periodic: bool) -> float:
    """The share of [lower, upper] inside Theta(x) for every point (ranges per point)."""
    width = upper - lower
    if not ranges or any(not r for r in ranges):
        return 0.0
    if width <= 0:
        return float(all(any(g.contains(lower, periodic, 1e-12) for g in r) for r in ranges))
    ends = [v for r in ranges for g in r for v in (g.lower, g.upper)]
    if periodic:
        part = partition(np.r_[ends, lower, upper][None])
        mid, size = part.mid[0], part.width[0]
        inside = on_arc(mid, lower, width)
    else:
        cuts = np.unique(np.clip(np.r_[ends, lower, upper], lower, upper))
        mid, size = 0.5 * (cuts[:-1] + cuts[1:]), np.diff(cuts)
        inside = np.ones(mid.size, dtype=bool)
    for r in ranges:
        inside &= np.array([any(g.contains(m, periodic) for g in r) for m in mid])
    return float(min(1.0, np.sum(size[inside]) / width))


__all__ = ["band_lock_fraction", "closed_lock_fractions",
           "failure_sets", "range_lock_fraction"]
