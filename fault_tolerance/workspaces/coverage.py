"""A_i inside Theta_i(x) for r >= 2 without sampling the manifold: bounded climbs of q_i.

A climb of q_i along the self-motion manifold of x within the physical limits, from a
configuration with q_i = c, that ends at v passes every value between c and v: [c, v] lies
in Theta_i(x). The climbs are the manifold engine's bounded maximization
(:func:`fault_tolerance.manifolds.extremes.joint_extremes`: projected gradient steps, then
Newton on the KKT system), from a few solutions with joint i locked at c (locked inverse
kinematics, :mod:`fault_tolerance.workspaces.reach`): up from c = a_i, down from c = b_i, and,
for a joint still open, both ways from interior lock values. A_i lies in Theta_i(x) when
the union of the climbed intervals covers it. A climb that stops at a local extreme proves
nothing, so the test is conservative: a "covered" answer is certain (up to rounding), a
"not covered" one may miss a path.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.extremes import joint_extremes
from fault_tolerance.manifolds.torus import difference
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import task_targets
from fault_tolerance.workspaces.circle import TWO_PI
from fault_tolerance.workspaces.reach import REACH_STARTS, locked_boxes, solve_in_boxes

#: Ascents per (point, joint, end): from this many distinct end solutions.
ASCENTS = 4
#: A value this close to the other end reaches it.
REACH_SLACK = 1e-9


def _end_solutions(mech: Mechanism, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   physical: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(q (n, 2, P, S, n), converged (n, 2, P, S)): solutions with joint i locked at its ends.

    Every joint is tested at every point, whatever the other joints' answers (each joint's
    post-failure flag is its own test), in one batch of the n x 2 x P locked problems.
    """
    P, n = len(points), mech.n
    S = REACH_STARTS
    values = np.concatenate([np.full((P, 1), c) for i in range(n)
                             for c in (lower[i], upper[i])])
    joint = np.repeat(np.arange(n), 2 * P)
    lo = np.tile(physical[:, 0], (2 * n * P, 1))
    hi = np.tile(physical[:, 1], (2 * n * P, 1))
    rows = np.arange(2 * n * P)
    lo[rows, joint] = hi[rows, joint] = values[:, 0]
    q, ok = solve_in_boxes(mech, np.tile(points, (2 * n, 1)), lo, hi, S, seed)
    return q.reshape(n, 2, P, S, n), ok.reshape(n, 2, P, S)


def _distinct_starts(q: np.ndarray, ok: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Up to ASCENTS converged solutions (S, n), ok (S,), that are not repeats."""
    chosen: list[np.ndarray] = []
    for s in np.flatnonzero(ok):
        if all(np.linalg.norm(difference(q[s], c, periodic)) > 1e-3 for c in chosen):
            chosen.append(q[s])
        if len(chosen) == ASCENTS:
            break
    return np.array(chosen).reshape(-1, q.shape[-1])


def _climb(mech: Mechanism, points: np.ndarray, starts: np.ndarray, owner: np.ndarray,
           joint: np.ndarray, direction: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
           ) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) of the interval each climb passes: from the start's q_i to where it ends."""
    start = starts[np.arange(len(starts)), joint]
    if not len(starts):
        return start, start
    ex = joint_extremes(mech, task_targets(mech, points[owner]), starts, joint, direction,
                        *bounds)
    end = np.where(ex.residual <= 1e-9, ex.value, start)
    return np.minimum(start, end), np.maximum(start, end)


def _covers(intervals: list[tuple[float, float]], a: float, b: float) -> bool:
    """True when the union of the closed intervals covers [a, b]."""
    reach = a
    for lo, hi in sorted(intervals):
        if lo > reach + REACH_SLACK:
            break
        reach = max(reach, hi)
    return reach >= b - REACH_SLACK


class _Coverage:
    """The climbed intervals of each (point, joint) pair, and which pairs they cover."""

    def __init__(self, lower: np.ndarray, upper: np.ndarray) -> None:
        self.lower, self.upper = lower, upper
        self.intervals: dict[tuple[int, int], list[tuple[float, float]]] = {}

    def add(self, owner: np.ndarray, joint: np.ndarray, low: np.ndarray,
            high: np.ndarray) -> None:
        for p, i, lo, hi in zip(owner, joint, low, high):
            self.intervals.setdefault((int(p), int(i)), []).append((float(lo), float(hi)))

    def covered(self, p: int, i: int) -> bool:
        return _covers(self.intervals.get((p, i), []), self.lower[i], self.upper[i])


def _round(mech: Mechanism, points: np.ndarray, pairs: list[tuple[int, int]],
           solutions: dict, both: bool, periodic: np.ndarray,
           bounds: tuple[np.ndarray, np.ndarray], cov: _Coverage) -> None:
    """Climb from the solutions of every pair: ``solutions[(p, i)]`` -> [(q, ok, dir)]."""
    starts, owner, joints, dirs = [], [], [], []
    for p, i in pairs:
        for q, ok, d in solutions[(p, i)]:
            st = _distinct_starts(q, ok, periodic)
            for dd in ((1.0, -1.0) if both else (d,)):
                starts.append(st)
                owner += [p] * len(st)
                joints += [i] * len(st)
                dirs += [dd] * len(st)
    if owner:
        S = np.concatenate(starts)
        low, high = _climb(mech, points, S, np.array(owner), np.array(joints),
                           np.array(dirs), bounds)
        cov.add(np.array(owner), np.array(joints), low, high)


def ends_and_coverage(mech: Mechanism, points: np.ndarray, lower: np.ndarray,
                      upper: np.ndarray, physical: np.ndarray, todo: np.ndarray,
                      seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(ends reachable (P, n), A_i inside Theta_i(x) (P, n)) at the points (P, k).

    Args:
        mech: the arm (r >= 1).
        points: task points.
        lower: (n,) the lower artificial limits.
        upper: (n,) the upper artificial limits.
        physical: (n, 2) the physical limits (a revolute joint with a turn: unbounded).
        todo: (P,) the points to test (the others: no end, no coverage). Each joint is
            tested on its own: a joint with an unreachable end is not covered, and the
            other joints are tested all the same.
        seed: seed of the inverse-kinematics starts.
    """
    idx = np.flatnonzero(todo)
    q, ok = _end_solutions(mech, points[idx], lower, upper, physical, seed)
    ends = np.zeros((len(points), mech.n), dtype=bool)
    ends[idx] = np.all(np.any(ok, axis=3), axis=1).T
    width = upper - lower
    covered = ends & (width <= 0)[None, :]  # a standby joint: its one value
    periodic = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    turn = periodic & (physical[:, 1] - physical[:, 0] >= TWO_PI - 1e-12)
    bounds = (np.where(turn, -np.inf, physical[:, 0]), np.where(turn, np.inf, physical[:, 1]))
    cov = _Coverage(lower, upper)
    pairs = [(int(p), i) for p, i in zip(*np.nonzero(ends & (width > 0)[None, :]))]
    pos = {int(p): k for k, p in enumerate(idx)}
    sols = {(p, i): [(q[i, 0, pos[p]], ok[i, 0, pos[p]], 1.0),
                     (q[i, 1, pos[p]], ok[i, 1, pos[p]], -1.0)] for p, i in pairs}
    _round(mech, points, pairs, sols, False, periodic, bounds, cov)
    for fractions in INTERIOR:
        pairs = [(p, i) for p, i in pairs if not cov.covered(p, i)]
        if not pairs:
            break
        sols = _interior_solutions(mech, points, pairs, fractions, lower, upper, physical,
                                   seed)
        _round(mech, points, pairs, sols, True, periodic, bounds, cov)
    for (p, i) in cov.intervals:
        covered[p, i] = cov.covered(p, i)
    return ends, covered


#: Interior lock values (fractions of A_i) of the later rounds, for the joints still open.
INTERIOR = ((0.5,),)


def _interior_solutions(mech: Mechanism, points: np.ndarray, pairs: list[tuple[int, int]],
                        fractions: tuple[float, ...], lower: np.ndarray, upper: np.ndarray,
                        physical: np.ndarray, seed: int) -> dict:
    """Solutions with joint i locked at interior values of A_i: (p, i) -> [(q, ok, 0)]."""
    rows = [(p, i, f) for p, i in pairs for f in fractions]
    los, his = [], []
    for _, i, f in rows:
        lo, hi = locked_boxes(physical, (i,), np.array([[(1 - f) * lower[i] + f * upper[i]]]))
        los.append(lo)
        his.append(hi)
    q, ok = solve_in_boxes(mech, points[[p for p, _, _ in rows]], np.concatenate(los),
                           np.concatenate(his), REACH_STARTS, seed)
    out: dict = {}
    for k, (p, i, _) in enumerate(rows):
        out.setdefault((p, i), []).append((q[k], ok[k], 0.0))
    return out


__all__ = ["ASCENTS", "INTERIOR", "ends_and_coverage"]
