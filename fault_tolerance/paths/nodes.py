"""The planner's nodes: each station's self-motion manifold resampled along its arc length.

A traced component (r = 1: a curve of the manifold, :mod:`fault_tolerance.manifolds`)
has stations at the continuation's variable spacing. The nodes are placed at equal arc
length ``spacing`` apart along every component (all the way round a closed one) and put
on the manifold exactly: the corrector's point on the hyperplane through the chord between
the two component stations around it (as :mod:`fault_tolerance.manifolds.events`), so
every node reaches its station's target to the corrector's tolerance. Each node knows its
neighbours along its component (cyclic on a closed one), which is what the event lookup
of :mod:`fault_tolerance.paths.tolerance` needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.manifolds.result import SelfMotion
from fault_tolerance.manifolds.torus import wrap
from fault_tolerance.paths.follow import Limits
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import angle_difference


@dataclass(frozen=True, eq=False)
class Nodes:
    """Samples of every station's self-motion manifold.

    Attributes:
        q: (N, n) configurations (revolute joints on the circle wrapped to [-pi, pi)).
        station: (N,) the station of each node (nodes are sorted by station).
        component: (N,) a component number, unique over all stations.
        prev: (N,) the previous node along its component (-1 at an open end).
        next: (N,) the next node along its component (-1 at an open end).
        inside: (N,) inside the joint limits (every sampled node; a given start may not be).
        worst: (N,) the worst-case rho of one failure.
        sigma_min: (N,) sigma_min(J).
        spacing: the arc length between neighbouring nodes (at most; joint units).
        bounds: (K + 2,) node range of each station: ``bounds[k]:bounds[k + 1]``.
    """

    q: np.ndarray
    station: np.ndarray
    component: np.ndarray
    prev: np.ndarray
    next: np.ndarray
    inside: np.ndarray
    worst: np.ndarray
    sigma_min: np.ndarray
    spacing: float
    bounds: np.ndarray

    def __len__(self) -> int:
        """Number of nodes."""
        return int(self.q.shape[0])

    def at(self, k: int) -> slice:
        """The nodes of station k."""
        return slice(int(self.bounds[k]), int(self.bounds[k + 1]))


def _positions(length: float, closed: bool, spacing: float) -> np.ndarray:
    """Arc positions of the nodes of one component."""
    count = max(int(np.ceil(length / spacing)), 1)
    if closed:
        return np.arange(count) * (length / count)
    return np.linspace(0.0, length, count + 1)


def sample_nodes(
    mech: Mechanism, path: TaskPath, manifolds: tuple[SelfMotion, ...], spacing: float,
    limits: Limits,
) -> Nodes:
    """Nodes every ``spacing`` (arc length, joint units) along every component of every station.

    Args:
        mech: the mechanism.
        path: the task path (one manifold per station).
        manifolds: the stations' self-motion manifolds (traced, r = 1).
        spacing: the largest arc length between neighbouring nodes.
        limits: the joint limits: only nodes inside them are kept (a node next to a
            limit has no neighbour on that side).
    """
    periodic = limits.periodic
    a_pts, chords, frac, station, comp, prev, nxt = [], [], [], [], [], [], []
    count, cid = 0, 0
    for k, sm in enumerate(manifolds):
        for c in sm.components:
            pos = _positions(c.length, c.closed, spacing)
            i = np.clip(np.searchsorted(c.arc, pos, side="right") - 1, 0, c.arc.size - 2)
            da = c.arc[i + 1] - c.arc[i]
            frac.append(np.where(da > 0, (pos - c.arc[i]) / np.where(da > 0, da, 1.0), 0.0))
            a_pts.append(c.points[i])
            chords.append(angle_difference(c.points[i + 1], c.points[i], periodic))
            idx = count + np.arange(pos.size)
            p, x = idx - 1, idx + 1
            if c.closed:
                p[0], x[-1] = idx[-1], idx[0]
            else:
                p[0], x[-1] = -1, -1
            station.append(np.full(pos.size, k))
            comp.append(np.full(pos.size, cid))
            prev.append(p)
            nxt.append(x)
            count += pos.size
            cid += 1
    a, d = np.concatenate(a_pts), np.concatenate(chords)
    length = np.linalg.norm(d, axis=1)
    unit = d / np.where(length > 0, length, 1.0)[:, None]
    st = np.concatenate(station)
    q, _, ok, _, _ = correct(mech, path.targets.take(st), a + (np.concatenate(frac) * length)
                             [:, None] * unit, unit)
    q = wrap(np.where(ok[:, None], q, a), periodic)  # a component station if it fails
    keep = np.asarray(limits.inside(q).all(axis=1))  # only nodes inside the limits, re-linked
    index = np.cumsum(keep) - 1

    def linked(links: np.ndarray) -> np.ndarray:
        links = links[keep]
        good = links >= 0
        good[good] &= keep[links[good]]
        return np.where(good, index[np.maximum(links, 0)], -1)

    q, st = q[keep], st[keep]
    wc = worst_case(mech, q, max_failures=1)
    return Nodes(q=q, station=st, component=np.concatenate(comp)[keep],
                 prev=linked(np.concatenate(prev)), next=linked(np.concatenate(nxt)),
                 inside=np.ones(q.shape[0], dtype=bool),
                 worst=np.nan_to_num(wc.worst[:, 0], nan=0.0), sigma_min=wc.sigma_min,
                 spacing=float(spacing), bounds=np.searchsorted(st, np.arange(path.stations + 1)))


def with_start(nodes: Nodes, mech: Mechanism, q: np.ndarray, periodic: np.ndarray) -> Nodes:
    """The nodes with a given configuration q (n,) of station 0 added as its first node.

    It belongs to the component of its nearest node (it has no neighbours along it).
    """
    sl = nodes.at(0)
    d = np.linalg.norm(angle_difference(nodes.q[sl], q, periodic), axis=1)
    comp = nodes.component[sl][int(np.argmin(d))] if d.size else -1
    wc = worst_case(mech, q[None], max_failures=1)

    def shifted(links: np.ndarray) -> np.ndarray:
        return np.concatenate([[-1], np.where(links >= 0, links + 1, -1)])

    return Nodes(q=np.vstack([q[None], nodes.q]), station=np.concatenate([[0], nodes.station]),
                 component=np.concatenate([[comp], nodes.component]),
                 prev=shifted(nodes.prev), next=shifted(nodes.next),
                 inside=np.concatenate([[True], nodes.inside]),
                 worst=np.concatenate([np.nan_to_num(wc.worst[:, 0], nan=0.0), nodes.worst]),
                 sigma_min=np.concatenate([wc.sigma_min, nodes.sigma_min]),
                 spacing=nodes.spacing, bounds=np.concatenate([[0], nodes.bounds[1:] + 1]))

__all__ = ["Nodes", "sample_nodes", "with_start"]
