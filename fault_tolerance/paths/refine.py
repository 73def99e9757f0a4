"""The local refinement of a chosen plan: slide each station along its manifold component.

The dynamic programme picks nodes, spaced ``spacing`` apart along the components. Each
station's configuration may then slide along its component towards either neighbouring
node (fractions 3/4, 1/2 and 1/4 of the way, then half of those in the next round):
a candidate is taken when it is inside the limits, within the joint step of both
neighbouring stations, tolerates at least the (weighted) events the station tolerated,
and has a larger worst-case rho (the plan's minimum and its sum both grow). Even and odd
stations alternate, so that each candidate is checked against fixed neighbours.

For the ``min-rho`` objective (``rho_first``) rho is the objective and the tolerated events
are not: a candidate need not keep them, and the sweep runs :data:`RHO_ROUNDS` rounds (stop
37's audit: held to the node plan's events, the min-rho plan's minimum ended 0.016 below a
plan of another objective on the same nodes).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.paths.follow import Limits
from fault_tolerance.paths.nodes import Nodes
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.paths.tolerance import point_tolerance
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import angle_difference, wrap_angles

#: Fractions of the way to a neighbouring node tried in the first round.
FRACTIONS = (0.75, 0.5, 0.25)
#: Rounds (each halves the fractions) of the even-odd sweep.
ROUNDS = 2
#: Rounds of the sweep where rho comes first (the min-rho objective).
RHO_ROUNDS = 5


def _candidates(mech: Mechanism, path: TaskPath, nodes: Nodes, plan: np.ndarray,
                q: np.ndarray, ks: np.ndarray, scale: float, periodic: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(configurations (C, n), their stations (C,), converged (C,)) around stations ks."""
    rows, dirs = [], []
    for k in ks:
        for nb in (nodes.prev[plan[k]], nodes.next[plan[k]]):
            if nb >= 0:
                rows.append(k)
                dirs.append(angle_difference(nodes.q[nb], q[k], periodic))
    if not rows:
        return np.zeros((0, mech.n)), np.zeros(0, dtype=int), np.zeros(0, dtype=bool)
    f = np.array(FRACTIONS) * scale
    st = np.repeat(np.array(rows), f.size)
    d = np.repeat(np.array(dirs), f.size, axis=0)
    frac = np.tile(f, len(rows))
    length = np.linalg.norm(d, axis=1)
    unit = d / np.where(length > 0, length, 1.0)[:, None]
    qc, _, ok, _, _ = correct(mech, path.targets.take(st), q[st] + frac[:, None] * d, unit)
    return wrap_angles(qc, periodic), st, ok


def refine(mech: Mechanism, path: TaskPath, nodes: Nodes, T: np.ndarray, plan: np.ndarray,
           weights: np.ndarray, max_step: float, limits: Limits, margin: float = 0.0,
           floor: float = -np.inf, rho_first: bool = False
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The refined plan: (q (K + 1, n), tolerance (K + 1, n), worst-case rho (K + 1,)).

    ``floor``: candidates must keep rho >= floor (the tradeoff front's level);
    ``rho_first``: candidates need not keep the tolerated events (the min-rho objective).
    """
    K = path.stations - 1
    q, tol, rho = nodes.q[plan].copy(), T[plan].copy(), nodes.worst[plan].copy()
    periodic = limits.periodic
    for rnd in range(RHO_ROUNDS if rho_first else ROUNDS):
        for parity in (0, 1):
            ks = np.arange(parity, K + 1, 2)
            cq, st, ok = _candidates(mech, path, nodes, plan, q, ks, 0.5 ** rnd, periodic)
            if not st.size:
                continue
            ok &= limits.inside(cq).all(axis=1)
            for nb in (st - 1, st + 1):
                has = (nb >= 0) & (nb <= K)
                step = np.abs(angle_difference(cq[has], q[nb[has]], periodic)).max(axis=1)
                ok[has] &= step <= max_step
            if not ok.any():
                continue
            cq, st = cq[ok], st[ok]
            cr = np.nan_to_num(worst_case(mech, cq, max_failures=1).worst[:, 0], nan=-1.0)
            better = (cr > rho[st]) & (cr >= floor)
            cq, st, cr = cq[better], st[better], cr[better]
            if not st.size:
                continue
            ct = point_tolerance(mech, path, nodes, T, cq, st, limits, margin)
            keep = np.full(st.size, True) if rho_first else (
                (ct * weights).sum(axis=1) >= (tol[st] * weights).sum(axis=1) - 1e-12)
            for c in np.flatnonzero(keep)[np.argsort(-cr[keep])]:
                k = st[c]
                if cr[c] > rho[k]:  # the best candidate of each station wins
                    q[k], tol[k], rho[k] = cq[c], ct[c], cr[c]
    return q, tol, rho


__all__ = ["refine"]
