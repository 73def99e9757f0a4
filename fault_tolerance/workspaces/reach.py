"""Is a task point reachable inside a box of joint values? Bounded, locked inverse kinematics.

A joint box lower <= q <= upper per (point, box) row: the artificial limits A (is x in
W(A)?), or the physical limits with some joints locked (lower = upper = the lock value: is
x in W_i(c)?). From scrambled-Sobol starts inside the box, damped least squares moves the
free joints, each step clipped to the box (:func:`fault_tolerance.manifolds.ik.solve_ik`);
x is reachable when some start converges. A miss is not a proof of unreachability (a
start may stall on the box), so a test built on this is conservative.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.ik import solve_ik
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import task_targets
from fault_tolerance.sampling.seeds import stream
from fault_tolerance.sampling.sobol import sobol

#: Starts per (point, box) row, iterations, and the residual of a reached point.
REACH_STARTS, REACH_ITERATIONS, REACH_TOL = 12, 60, 1e-9
#: Rows solved at once.
REACH_BLOCK = 4096


def solve_in_boxes(mech: Mechanism, points: np.ndarray, lower: np.ndarray,
                   upper: np.ndarray, starts: int = REACH_STARTS,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(q (B, S, n), converged (B, S)): from S starts per row, point b with q in box b.

    Joints whose box (lower[b], upper[b], (B, n)) has zero width are locked at that value;
    a box of width >= 2 pi on a revolute joint leaves it free on the whole circle.
    """
    B, n = lower.shape
    lo, hi = lower.astype(float), upper.astype(float)
    span = np.where(np.isfinite(hi - lo), hi - lo, 2 * np.pi)
    start_lo = np.where(np.isfinite(lo), lo, -np.pi)
    u = sobol(n, starts, stream(seed, "ftw.reach"))  # (S, n), the same starts for every row
    q = np.empty((B * starts, n))
    ok = np.zeros(B * starts, dtype=bool)
    rows = np.repeat(np.arange(B), starts)
    for k in range(0, rows.size, REACH_BLOCK):
        r = rows[k: k + REACH_BLOCK]
        q0 = start_lo[r] + u[np.arange(k, k + r.size) % starts] * span[r]
        wide = span[r] >= 2 * np.pi
        sol = solve_ik(mech, q0, task_targets(mech, points[r]), tol=REACH_TOL,
                       max_iter=REACH_ITERATIONS, free=span[r] > 0,
                       lower=np.where(wide, -np.inf, lo[r]), upper=np.where(wide, np.inf, hi[r]))
        q[k: k + r.size], ok[k: k + r.size] = sol.q, sol.converged
    return q.reshape(B, starts, n), ok.reshape(B, starts)


def reachable_in_boxes(mech: Mechanism, points: np.ndarray, lower: np.ndarray,
                       upper: np.ndarray, starts: int = REACH_STARTS,
                       seed: int = 0) -> np.ndarray:
    """(B,) True where point b (B, k) is reached with lower[b] <= q <= upper[b] (B, n)."""
    return np.asarray(solve_in_boxes(mech, points, lower, upper, starts, seed)[1].any(axis=1))


def reachable(mech: Mechanism, points: np.ndarray, lower: np.ndarray, upper: np.ndarray,
              starts: int = REACH_STARTS, seed: int = 0) -> np.ndarray:
    """(P,) True where each point is reached inside one box lower <= q <= upper (n,)."""
    P = len(points)
    return reachable_in_boxes(mech, points, np.tile(lower, (P, 1)), np.tile(upper, (P, 1)),
                              starts, seed)


def locked_boxes(physical: np.ndarray, joints: tuple[int, ...],
                 values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper), each (L, n): the physical box with ``joints`` locked at ``values``."""
    L = values.shape[0]
    lo = np.tile(physical[:, 0], (L, 1))
    hi = np.tile(physical[:, 1], (L, 1))
    for c, j in enumerate(joints):
        lo[:, j] = hi[:, j] = values[:, c]
    return lo, hi


__all__ = ["REACH_STARTS", "locked_boxes", "reachable", "reachable_in_boxes", "solve_in_boxes"]
