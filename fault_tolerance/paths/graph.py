"""The global planner: dynamic programming (Viterbi) over the nodes of every station.

A plan picks one node per station. An edge joins node a of station k to node b of station
k + 1 when both are inside the joint limits, no joint moves by more than ``max_step``
between them (on the circle for revolute joints), and b lies on the component that a's
pseudoinverse step to station k + 1 lands on (continuity: the motion from a to b stays on
one branch of the moving manifold, :func:`fault_tolerance.paths.tolerance.successors`).

Because the tolerance of event (i, k) depends on the configuration at station k alone, a
plan's (weighted) count of tolerated events is the sum of its nodes' scores
(score = sum_i w_i T_i), and its worst-case rho along the path is the minimum of its
nodes' rho. :func:`best_plan` maximizes (count, minimum rho) lexicographically, which
the Viterbi recursion computes exactly (the best prefix of a node stays best under every
extension); :func:`bottleneck` is the largest minimum rho any plan reaches (the
``min-rho`` objective maximizes it first, then the count among the plans that reach it).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.paths.nodes import Nodes
from fault_tolerance.sampling.box import angle_difference

#: Scores this close count as equal (sums of probabilities are not exact).
SCORE_TOL = 1e-9


class DisconnectedPath(InputError):
    """No plan connects two stations within the joint step.

    Attributes:
        station: the first station no node of which can be reached.
    """

    def __init__(self, station: int, max_step: float, reason: str, outside: bool = False):
        """The station, the joint step, and why (no node inside the limits, or no edge).

        ``outside``: the station has no configuration inside the limits at all, which no
        step size or station count changes (audit 38: station 0 was "not reached from
        station -1", with advice that could not help).
        """
        if outside:
            where = "the path starts" if station == 0 else f"station {station} lies"
            super().__init__(
                f"{where} where no configuration reaching the target is inside the joint "
                f"limits (station {station}: {reason}); move the path into the workspace "
                "they allow, or widen them (limits=...)")
        else:
            super().__init__(
                f"no plan reaches station {station} from station {station - 1} with joint "
                f"steps <= {max_step:g} rad: {reason}; allow larger steps (max_step) or use "
                "more stations", parameter="max_step")
        self.station = station


def edges(nodes: Nodes, succ: np.ndarray, k: int, max_step: float, periodic: np.ndarray,
          allowed: np.ndarray) -> np.ndarray:
    """(Na, Nb) the edges from the nodes of station k to those of station k + 1."""
    A, B = nodes.at(k), nodes.at(k + 1)
    d = angle_difference(nodes.q[B][None, :, :], nodes.q[A][:, None, :], periodic)
    ok = np.abs(d).max(axis=2) <= max_step
    ok &= succ[A][:, None] == nodes.component[B][None, :]
    ok &= allowed[A][:, None] & allowed[B][None, :]
    return ok


def best_plan(nodes: Nodes, succ: np.ndarray, score: np.ndarray, max_step: float,
              periodic: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """The node of each station (K + 1,) of the plan with the largest (score sum, min rho).

    Args:
        nodes: the nodes.
        succ: (N,) the component each node's pseudoinverse step lands on.
        score: (N,) each node's (weighted) count of tolerated events.
        max_step: the largest joint step between stations.
        periodic: (n,) the joints on the circle.
        allowed: (N,) the nodes a plan may use.

    Raises:
        DisconnectedPath: some station cannot be reached.
    """
    stations = nodes.bounds.size - 1
    S = np.where(allowed, score, -np.inf)
    R = np.where(allowed, nodes.worst, -np.inf)
    back = np.full(len(nodes), -1)
    first = nodes.at(0)
    if not allowed[first].any():
        raise DisconnectedPath(0, max_step, "none of its nodes is inside them", outside=True)
    for k in range(stations - 1):
        A, B = nodes.at(k), nodes.at(k + 1)
        E = edges(nodes, succ, k, max_step, periodic, allowed & np.isfinite(S))
        SA = np.where(E, S[A][:, None], -np.inf)
        smax = SA.max(axis=0) if SA.size else np.full(B.stop - B.start, -np.inf)
        tie = E & (smax[None, :] - SCORE_TOL <= SA)
        RA = np.where(tie, R[A][:, None], -np.inf)
        best = np.argmax(RA, axis=0) if RA.size else np.zeros(0, dtype=int)
        reach = np.isfinite(smax)
        if not reach.any():
            if not allowed[B].any():
                raise DisconnectedPath(k + 1, max_step, "none of its nodes is inside them",
                                       outside=True)
            raise DisconnectedPath(k + 1, max_step,
                                   "the joints would have to move further in one step")
        b = np.arange(B.start, B.stop)
        S[b] = np.where(reach, smax + score[b], -np.inf)
        R[b] = np.where(reach, np.minimum(RA[best, np.arange(b.size)], nodes.worst[b]), -np.inf)
        back[b] = np.where(reach, best + A.start, -1)
    last = nodes.at(stations - 1)
    i = last.start + _lexmax(S[last], R[last])
    plan = [i]
    for _ in range(stations - 1):
        i = back[i]
        plan.append(i)
    return np.array(plan[::-1])


def _lexmax(S: np.ndarray, R: np.ndarray) -> int:
    """Index of the largest (S, R) lexicographically."""
    top = S.max()
    return int(np.argmax(np.where(top - SCORE_TOL <= S, R, -np.inf)))


def bottleneck(nodes: Nodes, succ: np.ndarray, max_step: float, periodic: np.ndarray,
               allowed: np.ndarray) -> float:
    """The largest minimum worst-case rho along any plan (Viterbi with min and max)."""
    stations = nodes.bounds.size - 1
    V = np.where(allowed, nodes.worst, -np.inf)
    for k in range(stations - 1):
        A, B = nodes.at(k), nodes.at(k + 1)
        E = edges(nodes, succ, k, max_step, periodic, allowed & np.isfinite(V))
        best = np.where(E, V[A][:, None], -np.inf).max(axis=0) if E.size else np.zeros(0)
        V[B] = np.minimum(best, np.where(allowed[B], nodes.worst[B], -np.inf))
    return float(V[nodes.at(stations - 1)].max())


__all__ = ["DisconnectedPath", "best_plan", "bottleneck", "edges"]
