"""Results of ``plan_path``: the plan, the baselines, their event tables, the front, a recovery.

Every array is indexed by station (K + 1 rows) and joint (n columns); speeds are per unit
of the path parameter s (the path takes unit time: divide by T for a path of T seconds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.paths.follow import REASONS
from fault_tolerance.paths.path import TaskPath


@dataclass(frozen=True, eq=False)
class EventTable:
    """Every failure event (i, k) of one motion: joint i locks at station k.

    Attributes:
        tolerated: (K + 1, n) the locked arm finishes the path.
        reached: (K + 1, n) the last station the locked arm reaches (K where tolerated;
            -1 where the motion never reached station k).
        reason: (K + 1, n) why it stops: ``""``, ``"boundary"`` (it leaves the post-failure
            workspace: the reduced Jacobian becomes singular), ``"singular"`` (it passes
            a singular configuration), ``"limit"``, ``"margin"`` (sigma_min of the reduced
            Jacobian below the margin) or ``"not reached"`` (the motion stopped earlier).
        limit_joint: (K + 1, n) the joint at its limit (reason ``"limit"``), else -1.
        s: (K + 1, n) the path parameter where the locked arm stops (1 where tolerated).
        tip_jump: (K + 1, n) |dx| of the position rows of dx = -j_i qdot_i: the tip
            velocity error at the instant of the failure (m per unit s; 0 for tasks
            without positions).
        tip_jump_angular: (K + 1, n) the same for the rotation rows (rad per unit s).
        speed_jump: (K + 1, n) max_j |qdot_recovery - qdot_planned|_j, the joint-speed
            jump recovery needs (the locked joint's own speed drops to 0), rad per unit
            s; NaN where the reduced Jacobian is singular.
    """

    tolerated: np.ndarray
    reached: np.ndarray
    reason: np.ndarray
    limit_joint: np.ndarray
    s: np.ndarray
    tip_jump: np.ndarray
    tip_jump_angular: np.ndarray
    speed_jump: np.ndarray

    def fraction(self, weights: np.ndarray | None = None) -> float:
        """The tolerated fraction of the n (K + 1) events (weighted per joint if given)."""
        w = np.ones(self.tolerated.shape[1]) if weights is None else np.asarray(weights)
        total = float(w.sum()) * self.tolerated.shape[0]
        return float((self.tolerated * w).sum() / total) if total > 0 else 0.0


@dataclass(frozen=True, eq=False)
class Motion:
    """One way of following the path: the plan or a baseline, with its events.

    Attributes:
        method: ``"plan"``, ``"pseudoinverse"`` or ``"gradient"``.
        q: (K + 1, n) the configuration at each station (NaN after a stop).
        reached: the last station reached (K: the whole path).
        stopped: why the motion stopped before the end (``""``: it did not).
        qdot: (K + 1, n) the planned joint speeds (rad per unit s): the stations' central
            differences corrected to J qdot = dx/ds (least norm), NaN past ``reached``.
        worst: (K + 1,) the worst-case rho of one failure at each station.
        rho1: (K + 1, n) rho of each single failure at each station.
        sigma_min: (K + 1,) sigma_min(J) at each station.
        events: the :class:`EventTable`.
        largest_step: the largest joint step between two stations (rad, m).
    """

    method: str
    q: np.ndarray
    reached: int
    stopped: str
    qdot: np.ndarray
    worst: np.ndarray
    rho1: np.ndarray
    sigma_min: np.ndarray
    events: EventTable
    largest_step: float

    @property
    def min_rho(self) -> float:
        """The smallest worst-case rho along the stations reached."""
        w = self.worst[: self.reached + 1]
        return float(np.nanmin(w)) if w.size else float("nan")

    def worst_events(self, names: tuple[str, ...], count: int = 5) -> list[dict]:
        """The untolerated events that fail soonest after they start (up to ``count``).

        Events at stations the motion never reached (reason "not reached") are not events
        that failed and are left out.
        """
        k, i = np.nonzero(~self.events.tolerated & (self.events.reached >= 0))
        if not k.size:
            return []
        left = self.events.reached[k, i] - k
        order = np.lexsort((k, left))[:count]
        return [_event_dict(self.events, int(k[o]), int(i[o]), names) for o in order]


def _event_dict(ev: EventTable, k: int, i: int, names: tuple[str, ...]) -> dict:
    """One event as JSON-ready values."""
    lj = int(ev.limit_joint[k, i])
    return {"station": k, "joint": names[i], "tolerated": bool(ev.tolerated[k, i]),
            "reached": int(ev.reached[k, i]), "reason": str(ev.reason[k, i]),
            "limit_joint": names[lj] if lj >= 0 else None, "s": float(ev.s[k, i]),
            "tip_jump": float(ev.tip_jump[k, i]),
            "tip_jump_angular": float(ev.tip_jump_angular[k, i]),
            "speed_jump": _num(ev.speed_jump[k, i])}


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


@dataclass(frozen=True, eq=False)
class FrontPoint:
    """One point of the front between tolerated events and the minimum worst-case rho.

    Attributes:
        floor: the floor on rho the plan was restricted to (every station's rho >= floor).
        tolerated: the plan's tolerated fraction (exact, from its event table).
        min_rho: the plan's smallest worst-case rho along the path.
        q: (K + 1, n) the plan.
    """

    floor: float
    tolerated: float
    min_rho: float
    q: np.ndarray


@dataclass(frozen=True, eq=False)
class Recovery:
    """The motion of the remaining joints after one chosen failure event.

    Attributes:
        joint: the locked joint (column index).
        station: the station where it locks.
        value: its locked value (rad or m).
        q: (K + 1, n) the configuration at every station from ``station`` on that the
            locked arm reached (NaN elsewhere; column ``joint`` is ``value``).
        reached: the last station reached (K: the path is finished).
        reason: why it stopped (``""``: it did not), as in :class:`EventTable`.
        limit_joint: the joint at its limit, or -1.
        s: the path parameter where it stopped.
        qdot_planned: (n,) the planned joint speeds at the station.
        qdot_recovery: (n,) the locked arm's joint speeds there (0 for the locked joint).
        tip_jump: (m,) dx = -j_i qdot_i, the tip velocity error at the failure.
    """

    joint: int
    station: int
    value: float
    q: np.ndarray
    reached: int
    reason: str
    limit_joint: int
    s: float
    qdot_planned: np.ndarray
    qdot_recovery: np.ndarray
    tip_jump: np.ndarray

    @property
    def finished(self) -> bool:
        """The remaining joints finish the path."""
        return self.reason == ""


def reason_names(codes: np.ndarray) -> np.ndarray:
    """The reason names of an array of :data:`REASONS` codes."""
    return np.array(REASONS, dtype=object)[np.asarray(codes, dtype=int)]


@dataclass(frozen=True, eq=False)
class PathPlan:
    """A fault-tolerant plan along a task path, with its baselines.

    Attributes:
        mechanism: the mechanism's name.
        joint_names: the joints, in column order.
        path: the :class:`~fault_tolerance.paths.path.TaskPath`.
        objective: ``"tolerated"``, ``"min-rho"`` or ``"tradeoff"``.
        max_step: the largest joint step between stations (rad, m).
        margin: the floor on sigma_min of the reduced Jacobian (0: none).
        limits: ``"physical"``, ``"none"`` or ``"given"``.
        lower: (n,) the joint limits every motion respects.
        upper: (n,) upper limits.
        probabilities: (n,) the joints' failure probabilities, or None.
        plan: the planned :class:`Motion`.
        baselines: the pseudoinverse and gradient :class:`Motion` (same start).
        front: the tradeoff front (objective ``"tradeoff"``; else empty).
        recovery: the :class:`Recovery` of the chosen event, or None.
        nodes: the number of manifold samples the planner chose from.
        predicted: the plan's tolerated count the planner predicted from its nodes.
        timings: seconds per stage (manifolds, tolerance, plan, baselines, events).
        length_scale: metres per radian of the prismatic columns (rho depends on it where
            revolute and prismatic joints mix).
    """

    mechanism: str
    joint_names: tuple[str, ...]
    path: TaskPath
    objective: str
    max_step: float
    margin: float
    limits: str
    lower: np.ndarray
    upper: np.ndarray
    probabilities: np.ndarray | None
    plan: Motion
    baselines: tuple[Motion, ...]
    front: tuple[FrontPoint, ...]
    recovery: Recovery | None
    nodes: int
    predicted: float
    timings: dict
    length_scale: float = 1.0

    @property
    def motions(self) -> tuple[Motion, ...]:
        """The plan, then the baselines."""
        return (self.plan, *self.baselines)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def to_document(self) -> dict:
        """The ``path --json`` document (``fault-tolerance/path/1``, docs/schema.md)."""
        from fault_tolerance.paths.output import to_document

        return to_document(self)

    def write(self, path: str) -> tuple:
        """Write the trajectory table to ``path`` and the event table beside it.

        ``.parquet``, ``.csv`` or ``.npz``; the events go to the stem + ``.events`` +
        suffix. Returns both paths.
        """
        from fault_tolerance.paths.output import write_tables

        return write_tables(self, path)

    def weighted_fraction(self, motion: Motion) -> float | None:
        """The probability-weighted tolerated fraction (None without probabilities)."""
        if self.probabilities is None:
            return None
        return motion.events.fraction(self.probabilities)


__all__ = ["EventTable", "FrontPoint", "Motion", "PathPlan", "Recovery", "reason_names"]
