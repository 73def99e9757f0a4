"""A motion's measures: its event table, velocity jumps, worst-case rho and sigma_min.

The event tables of several motions (the plan and the baselines) are computed in one
batch of :func:`fault_tolerance.paths.events.follow_events` (exact: every event's locked
arm is followed to the end or to where it stops). At the failure of joint i at station k
the remaining joints keep their planned speeds for an instant, so the tip velocity jumps
by dx = -j_i qdot_i (Abdi et al., Robotica 2012), and recovery needs the reduced arm's
speeds qdot_r = J_r^-1 dx/ds instead: the jump max_j |qdot_r - qdot|_j (the locked joint's
own speed goes to 0).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import DTypeLike

from fault_tolerance.paths.events import follow_events
from fault_tolerance.paths.follow import Limits, locked_columns, take_columns
from fault_tolerance.paths.path import POSITION_ROWS, ROTATION_ROWS, TaskPath
from fault_tolerance.paths.result import EventTable, Motion, reason_names
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import angle_difference, trajectory_on_limits


def joint_speeds(mech: Mechanism, path: TaskPath, q: np.ndarray, reached: int,
                 periodic: np.ndarray) -> np.ndarray:
    """(K + 1, n) the planned joint speeds per unit s, consistent with the path: J qdot = dx/ds.

    The differences of the stations (central inside, one-sided at the ends) give the
    motion's null-space part; the least-norm correction J^+ (dx/ds - J qdot) makes them
    drive the tip at the path's velocity (stop 37's audit: forward differences alone missed
    it by up to 28 %). NaN past the last station reached.
    """
    K = q.shape[0] - 1
    out = np.full(q.shape, np.nan)
    if reached < 1:
        return out
    d = angle_difference(q[1: reached + 1], q[:reached], periodic) * K
    fd = np.empty((reached + 1, q.shape[1]))
    fd[0], fd[reached] = d[0], d[-1]
    fd[1:reached] = 0.5 * (d[:-1] + d[1:])
    _, _, J = mech.tip_kinematics(q[: reached + 1])
    miss = path.velocity()[: reached + 1] - np.einsum("kmn,kn->km", J, fd)
    out[: reached + 1] = fd + np.einsum("knm,km->kn", np.linalg.pinv(J, rcond=1e-10), miss)
    return out


def _jumps(mech: Mechanism, path: TaskPath, q: np.ndarray, qdot: np.ndarray, k: np.ndarray,
           joint: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|dx| position, |dx| rotation, joint-speed jump) of events (E,) at q (E, n)."""
    _, _, J = mech.tip_kinematics(q)
    E = q.shape[0]
    jcol = J[np.arange(E), :, joint]
    dx = -jcol * qdot[np.arange(E), joint][:, None]
    pos = POSITION_ROWS.get(mech.task)
    rot = ROTATION_ROWS.get(mech.task)
    lin = np.linalg.norm(dx[:, pos], axis=1) if pos is not None else np.zeros(E)
    ang = np.linalg.norm(dx[:, rot], axis=1) if rot is not None else np.zeros(E)
    cols = locked_columns(mech.n, joint)
    Jr = take_columns(J, cols)
    xdot = path.velocity()[k]
    jump = np.full(E, np.nan)
    ok = np.abs(np.linalg.det(Jr)) > 1e-14
    if ok.any():
        qr = np.linalg.solve(Jr[ok], xdot[ok][..., None])[..., 0]
        delta = qr - np.take_along_axis(qdot[ok], cols[ok], axis=1)
        jump[ok] = np.maximum(np.abs(delta).max(axis=1), np.abs(qdot[ok, joint[ok]]))
    return lin, ang, jump


def _grid(at: tuple[np.ndarray, np.ndarray], values: np.ndarray, shape: tuple[int, int],
          fill: Any, dtype: DTypeLike) -> np.ndarray:
    """A (K + 1, n) table with ``values`` at the (station, joint) pairs ``at``."""
    g = np.full(shape, fill, dtype=dtype)
    g[at] = values
    return g


def event_tables(mech: Mechanism, path: TaskPath, motions: list[tuple[np.ndarray, int]],
                 limits: Limits, margin: float,
                 qdots: list[np.ndarray] | None = None) -> list[EventTable]:
    """The :class:`EventTable` of each (q (K + 1, n), last station reached) motion.

    ``qdots``: each motion's :func:`joint_speeds`, when the caller has them already.
    """
    K1, n = path.stations, mech.n
    rows = [(m, k, i) for m, (_, reached) in enumerate(motions)
            for k in range(reached + 1) for i in range(n)]
    mi, kk, jj = (np.array([r[c] for r in rows], dtype=int) for c in range(3))
    Q = np.array([motions[m][0][k] for m, k in zip(mi, kk)]).reshape(-1, n)
    out = follow_events(mech, path, Q, kk, jj, limits, margin)
    if qdots is None:
        qdots = [joint_speeds(mech, path, q, reached, limits.periodic)
                 for q, reached in motions]
    qd = np.array([qdots[m][k] for m, k in zip(mi, kk)]).reshape(-1, n)
    lin, ang, jump = _jumps(mech, path, Q, qd, kk, jj)
    names = reason_names(out.reason)
    tables = []
    for m in range(len(motions)):
        sel = mi == m
        at = (kk[sel], jj[sel])
        tables.append(EventTable(
            tolerated=_grid(at, out.tolerated[sel], (K1, n), False, bool),
            reached=_grid(at, out.reached[sel], (K1, n), -1, int),
            reason=_grid(at, names[sel], (K1, n), "not reached", object),
            limit_joint=_grid(at, out.joint[sel], (K1, n), -1, int),
            s=_grid(at, out.s[sel], (K1, n), np.nan, float),
            tip_jump=_grid(at, lin[sel], (K1, n), np.nan, float),
            tip_jump_angular=_grid(at, ang[sel], (K1, n), np.nan, float),
            speed_jump=_grid(at, jump[sel], (K1, n), np.nan, float)))
    return tables


def measure(mech: Mechanism, path: TaskPath, named: list[tuple[str, np.ndarray, int, str]],
            limits: Limits, margin: float) -> list[Motion]:
    """The :class:`Motion` of each (method, q, reached, stopped) motion."""
    qdots = [joint_speeds(mech, path, q, reached, limits.periodic)
             for _, q, reached, _ in named]
    tables = event_tables(mech, path, [(q, r) for _, q, r, _ in named], limits, margin, qdots)
    out = []
    for (method, q, reached, stopped), table, qdot in zip(named, tables, qdots):
        # the joints as commanded: inside the limits on their sheet, not wrapped to [-pi, pi)
        q = trajectory_on_limits(q, mech.joint_types, limits.lower, limits.upper)
        worst = np.full(path.stations, np.nan)
        smin = np.full(path.stations, np.nan)
        rho1 = np.full((path.stations, mech.n), np.nan)
        wc = worst_case(mech, q[: reached + 1], max_failures=1)
        worst[: reached + 1], rho1[: reached + 1] = wc.worst[:, 0], wc.rho1
        smin[: reached + 1] = wc.sigma_min
        steps = np.abs(angle_difference(q[1: reached + 1], q[:reached], limits.periodic))
        out.append(Motion(method=method, q=q, reached=reached, stopped=stopped,
                          qdot=qdot, worst=worst, rho1=rho1, sigma_min=smin, events=table,
                          largest_step=float(steps.max()) if steps.size else 0.0))
    return out


__all__ = ["event_tables", "joint_speeds", "measure"]
