"""Failure events along a path: joint i locks at station k; can the others finish the path?

Event (i, k): joint i locks at its value at station k. For a task with r = 1 the other
n - 1 joints form a square (non-redundant) arm, so from the configuration at s_k its
motion is unique: the solution of the reduced system continued along the path
(:func:`fault_tolerance.paths.follow.advance` with joint i held). The event is
**tolerated** when that continuation reaches the last station without a singular reduced
Jacobian (the boundary of the post-failure workspace, or a singular configuration inside
it), a joint limit, or (with a margin) sigma_min of the reduced Jacobian below the margin.
An event at the last station is tolerated when its start satisfies the same tests.

:func:`follow_events` runs every event of a batch at once, all rows advancing one
station per round (rows of different start stations together).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.paths.follow import (
    LIMIT,
    MARGIN,
    SINGULAR,
    Limits,
    advance,
    locked_columns,
    newton,
)
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.robot.mechanism import Mechanism

#: det of the reduced Jacobian at or below this (relative to its scale) counts as singular.
SINGULAR_DET = 1e-12


@dataclass(frozen=True, eq=False)
class EventOutcome:
    """What happened to E failure events.

    Attributes:
        tolerated: (E,) the locked arm reached the last station.
        reached: (E,) the last station it reached (K where tolerated).
        reason: (E,) 0, or the code of :data:`fault_tolerance.paths.follow.REASONS` that
            stopped it.
        joint: (E,) the joint at its limit where the reason is ``"limit"``, else -1.
        s: (E,) the path parameter where it stopped (1 where tolerated).
        q: (E, n) the configuration where it stopped (or at the last station).
        trajectory: (E, K + 1, n) the configuration at every station it reached (NaN
            elsewhere), when recorded.
    """

    tolerated: np.ndarray
    reached: np.ndarray
    reason: np.ndarray
    joint: np.ndarray
    s: np.ndarray
    q: np.ndarray
    trajectory: np.ndarray | None = None


def start_checks(mech: Mechanism, path: TaskPath, q: np.ndarray, k: np.ndarray,
                 locked: np.ndarray, limits: Limits, margin: float) -> np.ndarray:
    """(E,) 0 where an event's start passes the tests, else the reason code that fails.

    The start must be inside the limits, its reduced Jacobian regular (and sigma_min at
    least the margin).
    """
    cols = locked_columns(mech.n, locked)
    _, _, A = newton(mech, q, path.at(k, np.zeros(len(k))), cols, True)
    scale = np.abs(A).max(axis=(1, 2)) ** A.shape[1]
    det = np.abs(np.linalg.det(A))
    code = np.zeros(len(k), dtype=int)
    code[det <= SINGULAR_DET * np.maximum(scale, 1e-300)] = SINGULAR
    if margin > 0:
        smin = np.linalg.svd(A, compute_uv=False)[:, -1]
        code[(code == 0) & (smin < margin)] = MARGIN
    code[(code == 0) & ~limits.inside(q).all(axis=1)] = LIMIT
    return code


def follow_events(
    mech: Mechanism, path: TaskPath, q: np.ndarray, k: np.ndarray, locked: np.ndarray,
    limits: Limits, margin: float = 0.0, record: bool = False,
) -> EventOutcome:
    """Follow E events to the end of the path.

    Args:
        mech: the mechanism (r = 1 on the path's task).
        path: the task path (K + 1 stations).
        q: (E, n) the configurations at the events' stations (on the path).
        k: (E,) the stations where the joints lock.
        locked: (E,) the locked joints.
        limits: the joint limits the locked arm must respect.
        margin: floor on sigma_min of the reduced Jacobian (0: none).
        record: keep the configuration at every station reached.

    Returns:
        An :class:`EventOutcome`.
    """
    q = np.array(q, dtype=float, copy=True)
    k = np.asarray(k, dtype=int).copy()
    locked = np.asarray(locked, dtype=int)
    E, K = q.shape[0], path.stations - 1
    cols = locked_columns(mech.n, locked)
    reason = start_checks(mech, path, q, k, locked, limits, margin)
    joint = np.where(reason == LIMIT, np.argmax(~limits.inside(q), axis=1), -1)
    u = np.zeros(E)
    traj = None
    if record:
        traj = np.full((E, K + 1, mech.n), np.nan)
        traj[np.arange(E), k] = q
    active = np.flatnonzero((reason == 0) & (k < K))
    while active.size:
        a = active
        step = advance(mech, path, q[a], k[a], cols[a], limits, square=True, margin=margin)
        q[a] = step.q
        arrived = step.reason == 0
        k[a[arrived]] += 1
        u[a] = np.where(arrived, 0.0, step.u)
        reason[a], joint[a] = step.reason, step.joint
        if traj is not None:
            traj[a[arrived], k[a[arrived]]] = step.q[arrived]
        active = a[arrived & (k[a] < K)]
    s = np.minimum((k + u) / max(K, 1), 1.0)
    return EventOutcome(tolerated=reason == 0, reached=k, reason=reason, joint=joint, s=s,
                        q=q, trajectory=traj)


__all__ = ["EventOutcome", "follow_events", "start_checks"]
