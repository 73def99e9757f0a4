"""The baselines a plan is compared with: tracking the path from one good start.

Both start from the same configuration (the best single configuration of the first
station: the largest worst-case rho on its self-motion manifold inside the limits, as
``search --pose`` would find) and move station by station:

- **pseudoinverse**: q' = J^+ x' (the minimum-norm Newton step of
  :func:`fault_tolerance.paths.follow.advance`, no null-space motion);
- **gradient**: the same, plus at every later station a null-space step up the gradient of the
  worst-case rho, dq_N = P_N grad rho_worst (P_N = I - J^+ J, the gradient from
  :func:`fault_tolerance.rho_gradient` of the joint whose failure is the worst), scaled by
  ``gain`` and capped at half the joint step; backtracking halves it (up to three times)
  until the worst-case rho increases, else no null-space step is taken. This is the local
  policy that planning is compared with: it maximizes the index where the robot is, not
  the events it will tolerate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.paths.follow import REASONS, Limits, advance, all_columns, newton
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.robot.gradients import rho_gradient
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case

#: Backtracking halvings of a null-space step.
BACKTRACK = 3


@dataclass(frozen=True, eq=False)
class Tracked:
    """A configuration sequence along the path.

    Attributes:
        q: (K + 1, n) the configuration at each station (NaN after a stop).
        reached: the last station reached (K: the whole path).
        reason: why tracking stopped (``""`` if it did not: ``"limit"``, ``"singular"``...).
    """

    q: np.ndarray
    reached: int
    reason: str


def _null_step(mech: Mechanism, path: TaskPath, q: np.ndarray, k: int, limits: Limits,
               gain: float, cap: float) -> np.ndarray:
    """The configuration moved along the null space up the worst-case rho gradient."""
    rho, grad = rho_gradient(mech, q, 1)
    if not np.all(np.isfinite(grad[int(np.argmin(rho))])):
        return q
    g = grad[int(np.argmin(rho))]
    J = mech.tip_kinematics(q[None])[2][0]  # the task's own derivative: stay on the path
    d = g - np.linalg.pinv(J) @ (J @ g)
    size = np.abs(d).max()
    if not size > 0:
        return q
    d *= gain if gain * size <= cap else cap / size
    trials = q + d[None, :] * 0.5 ** np.arange(BACKTRACK + 1)[:, None]
    cols = all_columns(mech.n, trials.shape[0])
    qc, ok, _ = newton(mech, trials, path.at(np.full(trials.shape[0], k),
                                             np.zeros(trials.shape[0])), cols, False)
    ok &= limits.inside(qc).all(axis=1)
    wc = worst_case(mech, np.vstack([q[None], qc]), max_failures=1).worst[:, 0]
    better = np.flatnonzero(ok & (np.nan_to_num(wc[1:], nan=-1.0) > wc[0]))
    return qc[better[0]] if better.size else q


def track(mech: Mechanism, path: TaskPath, q0: np.ndarray, limits: Limits,
          gradient: bool = False, gain: float = 1.0, max_step: float = 0.2) -> Tracked:
    """Track the path from q0 (on station 0) with the pseudoinverse.

    With ``gradient``, a null-space step up the worst-case rho at every station
    (``gain`` rad^2 times the projected gradient, capped at max_step / 2).
    """
    K = path.stations - 1
    Q = np.full((K + 1, mech.n), np.nan)
    q = np.asarray(q0, dtype=float)
    for k in range(K + 1):
        if gradient and k > 0:  # station 0 is the common start
            q = _null_step(mech, path, q, k, limits, gain, 0.5 * max_step)
        Q[k] = q
        if k == K:
            break
        step = advance(mech, path, q[None], np.array([k]), all_columns(mech.n, 1), limits,
                       square=False)
        if step.reason[0]:
            return Tracked(Q, k, REASONS[step.reason[0]])
        q = step.q[0]
    return Tracked(Q, K, "")


__all__ = ["Tracked", "track"]
