"""The tolerance of every node: which joints may lock there with the path still finished.

T_i(k, q) is True when event (i, k) from configuration q at station k is tolerated
(:mod:`fault_tolerance.paths.events`). It depends on q alone, not on the plan before or
after, and it satisfies a recursion: the locked arm steps from station k to k + 1 and lands
at q', a point of station k + 1's manifold with the same value of joint i, so

    T_i(k, q) = (the step k -> k + 1 succeeds) and T_i(k + 1, q').

So every node needs one step of its own (all nodes and joints in one batch), and the
stations are then resolved backwards from the last one: q' is looked up among the nodes of
station k + 1 (it lies on the segment between its nearest node and the nearer of that
node's neighbours along the component; when both are known, of one value, and the nearest
is within one node spacing, T_i(k + 1, q') is that value), and where the lookup cannot
decide (q' between nodes of different values, at the end of a run inside the limits, or
off the sampled components) the locked arm is followed further, one station at a time,
until a lookup decides or the path ends. The continuation is thus computed once per node
and reused by every node whose locked arm passes near it; the result equals the full
continuation (:func:`~fault_tolerance.paths.events.follow_events`) except where two
changes of T_i lie within one node spacing on a component (tests/paths/test_paths.py compares
both).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fault_tolerance.paths.events import start_checks
from fault_tolerance.paths.follow import Limits, advance, all_columns, locked_columns
from fault_tolerance.paths.nodes import Nodes
from fault_tolerance.paths.path import TaskPath
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.sampling.box import angle_difference

#: Rows times nodes times joints of one lookup block (bounded memory).
_BLOCK = 1 << 22


def nearest_nodes(nodes: Nodes, q: np.ndarray, k: int, periodic: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(index, distance) of the node of station k nearest to each row of q (P, n)."""
    sl = nodes.at(k)
    Q = nodes.q[sl]
    if not Q.shape[0]:
        return np.full(q.shape[0], -1), np.full(q.shape[0], np.inf)
    idx, dist = np.empty(q.shape[0], dtype=int), np.empty(q.shape[0])
    step = max(1, _BLOCK // (Q.shape[0] * q.shape[1]))
    for lo in range(0, q.shape[0], step):
        d = angle_difference(q[lo:lo + step, None, :], Q[None], periodic)
        d2 = np.einsum("pmn,pmn->pm", d, d)
        i = np.argmin(d2, axis=1)
        idx[lo:lo + step] = i + sl.start
        dist[lo:lo + step] = np.sqrt(d2[np.arange(i.size), i])
    return idx, dist


def lookup(nodes: Nodes, T: np.ndarray, q: np.ndarray, k: int, joint: np.ndarray,
           periodic: np.ndarray) -> np.ndarray:
    """T_joint(k, q) of each row from the nodes of station k: 1, 0 or -1 (undecided).

    q lies on the segment between its nearest node and the nearer of that node's two
    neighbours; the lookup decides when both are inside the limits, of one value, and
    the nearest is within one node spacing.
    """
    idx, dist = nearest_nodes(nodes, q, k, periodic)
    out = np.full(q.shape[0], -1)
    have = np.flatnonzero((idx >= 0) & (dist <= nodes.spacing))
    i, j = idx[have], joint[have]
    p, x = nodes.prev[i], nodes.next[i]
    dp = np.linalg.norm(angle_difference(q[have], nodes.q[np.maximum(p, 0)], periodic), axis=1)
    dx = np.linalg.norm(angle_difference(q[have], nodes.q[np.maximum(x, 0)], periodic), axis=1)
    other = np.where((x < 0) | ((p >= 0) & (dp <= dx)), p, x)
    ok = (other >= 0) & nodes.inside[i] & nodes.inside[np.maximum(other, 0)]
    v, w = T[i, j], T[np.maximum(other, 0), j]
    ok &= v == w
    out[have[ok]] = v[ok]
    return out


def _resolve(mech: Mechanism, path: TaskPath, nodes: Nodes, T: np.ndarray, q: np.ndarray,
             k: int, joint: np.ndarray, limits: Limits, margin: float) -> np.ndarray:
    """T_joint(k, q) of configurations q (P, n) at station k: lookups, else continuation.

    An undecided row is followed to the next station and looked up there, until a lookup
    decides, its locked arm fails, or it reaches the last station.
    """
    K = path.stations - 1
    out = np.zeros(q.shape[0], dtype=bool)
    rows = np.arange(q.shape[0])
    q = q.copy()
    while rows.size:
        if k == K:  # they arrived: the last station's tests were those of each step
            out[rows] = True
            break
        v = lookup(nodes, T, q[rows], k, joint[rows], limits.periodic)
        out[rows[v == 1]] = True
        rows = rows[v < 0]
        if not rows.size:
            break
        step = advance(mech, path, q[rows], np.full(rows.size, k),
                       locked_columns(mech.n, joint[rows]), limits, square=True,
                       margin=margin)
        q[rows] = step.q
        rows = rows[step.reason == 0]  # the rows whose locked arm failed stay False
        k += 1
    return out


def _first_steps(mech: Mechanism, path: TaskPath, q: np.ndarray, k: np.ndarray,
                 joint: np.ndarray, limits: Limits, margin: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each event's start tests and its locked arm's step to the next station.

    Returns:
        (tolerated at the last station (E,), the rows whose step arrived (R,), where they
        arrived (R, n)).
    """
    K = path.stations - 1
    code = start_checks(mech, path, q, k, joint, limits, margin)
    go = np.flatnonzero((code == 0) & (k < K))
    step = advance(mech, path, q[go], k[go], locked_columns(mech.n, joint[go]), limits,
                   square=True, margin=margin)
    arrived = step.reason == 0
    return (code == 0) & (k == K), go[arrived], step.q[arrived]


def node_tolerance(mech: Mechanism, path: TaskPath, nodes: Nodes, limits: Limits,
                   margin: float = 0.0, tick: Callable[[int], None] | None = None
                   ) -> np.ndarray:
    """(N, n) T_i at every node inside the limits (False outside them).

    ``tick(done)``: called with the stations finished (from the last one backwards), for
    progress.
    """
    K, n = path.stations - 1, mech.n
    tick = tick or _no_tick
    node = np.repeat(np.flatnonzero(nodes.inside), n)
    joint = np.tile(np.arange(n), node.size // n)
    st = nodes.station[node]
    last, go, landed = _first_steps(mech, path, nodes.q[node], st, joint, limits, margin)
    T = np.zeros((len(nodes), n), dtype=bool)
    T[node[last], joint[last]] = True
    tick(1)
    for k in range(K - 1, -1, -1):  # backwards: station k + 1 is known when k is looked up
        mine = st[go] == k
        r = go[mine]
        T[node[r], joint[r]] = _resolve(mech, path, nodes, T, landed[mine], k + 1, joint[r],
                                        limits, margin)
        tick(K + 1 - k)
    return T


def _no_tick(done: int) -> None:
    """No progress report."""


def point_tolerance(mech: Mechanism, path: TaskPath, nodes: Nodes, T: np.ndarray,
                    q: np.ndarray, k: np.ndarray, limits: Limits, margin: float = 0.0
                    ) -> np.ndarray:
    """(P, n) T_i of configurations q (P, n) at stations k (P,), from the nodes' T."""
    n = mech.n
    row = np.repeat(np.arange(q.shape[0]), n)
    joint = np.tile(np.arange(n), q.shape[0])
    st = np.asarray(k, dtype=int)[row]
    last, go, landed = _first_steps(mech, path, q[row], st, joint, limits, margin)
    out = np.zeros((q.shape[0], n), dtype=bool)
    out[row[last], joint[last]] = True
    for s in np.unique(st[go]):
        mine = st[go] == s
        r = go[mine]
        out[row[r], joint[r]] = _resolve(mech, path, nodes, T, landed[mine], int(s) + 1,
                                         joint[r], limits, margin)
    return out


def successors(mech: Mechanism, path: TaskPath, nodes: Nodes, limits: Limits,
               tick: Callable[[int], None] | None = None) -> np.ndarray:
    """(N,) the component each node's pseudoinverse step to the next station lands on.

    -1 where the step fails, at the last station, and outside the limits. An edge of the
    plan's graph joins a node to nodes of that component only (continuity). ``tick(done)``:
    the stations finished, for progress.
    """
    K = path.stations - 1
    tick = tick or _no_tick
    out = np.full(len(nodes), -1)
    go = np.flatnonzero(nodes.inside & (nodes.station < K))
    step = advance(mech, path, nodes.q[go], nodes.station[go], all_columns(mech.n, go.size),
                   limits, square=False)
    arrived = step.reason == 0
    go, q = go[arrived], step.q[arrived]
    st = nodes.station[go]
    for k in range(K):
        mine = st == k
        idx, dist = nearest_nodes(nodes, q[mine], k + 1, limits.periodic)
        ok = (idx >= 0) & (dist <= 2.0 * nodes.spacing)
        out[go[mine][ok]] = nodes.component[idx[ok]]
        tick(k + 1)
    tick(K + 1)
    return out


__all__ = ["lookup", "nearest_nodes", "node_tolerance", "point_tolerance", "successors"]
