"""Recovery from one chosen failure: the remaining joints' motion to the end of the path.

Joint i locks at its planned value at station k. The arm that is left is built as its
own mechanism by Pinocchio's ``buildReducedModel``
(:func:`fault_tolerance.robot.reduced.locked_mechanism`); for r = 1 it is square, and
its motion from the planned configuration is the continuation of its inverse kinematics
along the path (:func:`fault_tolerance.paths.follow.advance` on the reduced model), to the
last station or to the station where it becomes impossible (a limit, the boundary of its
workspace, a singular configuration; the reason is reported).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.paths.follow import REASONS, Limits, advance, all_columns
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.paths.result import Recovery
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.reduced import locked_mechanism


def recover(mech: Mechanism, path: TaskPath, q: np.ndarray, qdot: np.ndarray, joint: int,
            station: int, limits: Limits, margin: float = 0.0) -> Recovery:
    """The locked arm's motion after joint ``joint`` locks at station ``station``.

    Args:
        mech: the mechanism.
        path: the task path.
        q: (n,) the planned configuration at the station.
        qdot: (n,) the planned joint speeds there (per unit s).
        joint: the locked joint (column index).
        station: the station.
        limits: the limits of all n joints.
        margin: the floor on sigma_min of the reduced Jacobian (0: none).
    """
    K, n = path.stations - 1, mech.n
    reduced = locked_mechanism(mech, joint, float(q[joint]))
    keep = np.array([c for c in range(n) if c != joint])
    lim = Limits(limits.lower[keep], limits.upper[keep], limits.periodic[keep])
    traj = np.full((K + 1, n), np.nan)
    traj[:, joint] = q[joint]
    qr = np.asarray(q, dtype=float)[keep][None, :]
    traj[station, keep] = qr[0]
    k, reason, limit_joint, s = station, 0, -1, 1.0
    cols = all_columns(n - 1, 1)
    while k < K:
        step = advance(reduced, path, qr, np.array([k]), cols, lim, square=True,
                       margin=margin)
        if step.reason[0]:
            reason = int(step.reason[0])
            limit_joint = int(keep[step.joint[0]]) if step.joint[0] >= 0 else -1
            s = float((k + step.u[0]) / K)
            break
        qr, k = step.q, k + 1
        traj[k, keep] = qr[0]
    _, _, J = reduced.tip_kinematics(traj[station, keep][None])
    xdot = path.velocity()[station]
    try:
        rec = np.linalg.solve(J[0], xdot)
    except np.linalg.LinAlgError:
        rec = np.full(n - 1, np.nan)
    qdot_rec = np.zeros(n)
    qdot_rec[keep] = rec
    _, _, Jf = mech.tip_kinematics(np.asarray(q, dtype=float)[None])
    return Recovery(joint=int(joint), station=int(station), value=float(q[joint]), q=traj,
                    reached=int(k), reason=REASONS[reason], limit_joint=limit_joint,
                    s=s if reason else 1.0, qdot_planned=np.asarray(qdot, dtype=float),
                    qdot_recovery=qdot_rec, tip_jump=-Jf[0][:, joint] * qdot[joint])


__all__ = ["recover"]
