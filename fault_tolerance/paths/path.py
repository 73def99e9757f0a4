"""Task paths: a sequence of task targets x(s_0), ..., x(s_K) and the path between them.

A path is given by its stations (the targets the plan must reach, in a form of
:data:`fault_tolerance.robot.task.TARGET_FORMS`) and the path parameter s_k = k / K in
[0, 1]: the path is traversed in unit time at one station per 1/K, so every speed of this
package (planned joint speeds, tip velocity jumps) is per unit of s; multiply by 1/T for a
path executed in T seconds. Between two stations the path is the straight segment in
position and the shortest rotation (the geodesic of SO(3), or the wrapped planar angle)
in orientation, so that a follower can stop anywhere on it (:meth:`TaskPath.at`).

Generated paths: :func:`line_path` (a straight line from A to B, stations evenly spaced)
and :func:`arc_path` (the circular arc through three positions, the orientation turning
from the first target's to the last one's).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_mechanism, short_int
from fault_tolerance.errors import InputError, ProblemTooLarge
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, exp3, log3, target_numbers, task_targets

#: Most stations of a generated path (:func:`line_path`, :func:`arc_path`): about 0.2 GB
#: while it is generated (10^9 stations took 7.45 GiB in one array before the refusal).
MAX_STATIONS = 1_000_000
#: Tasks whose targets have a position part (rows of the task Jacobian).
POSITION_ROWS = {"spatial": slice(0, 3), "position": slice(0, 3), "planar": slice(0, 2),
                 "planar-position": slice(0, 2)}
#: Tasks whose targets have an orientation part (rows of the task Jacobian).
ROTATION_ROWS = {"spatial": slice(3, 6), "orientation": slice(0, 3), "planar": slice(2, 3)}


def _wrapped(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


#: Tasks whose targets have a rotation matrix (the others leave it the identity).
_ROTATING = ("spatial", "orientation")


def _between(tg: TaskTargets, i: np.ndarray, j: np.ndarray, u: np.ndarray,
             phi: np.ndarray | None = None) -> TaskTargets:
    """Targets a fraction u (B,) of the way from target rows i to rows j (B,) of ``tg``.

    ``phi`` (B, 3): the world-frame rotation increments from i to j, if known. The
    ``values`` are interpolated linearly (angles of a pose as numbers: they name the
    target; the rotation itself is on the geodesic).
    """
    pos = tg.positions[i] + u[:, None] * (tg.positions[j] - tg.positions[i])
    rot = tg.rotations[i]
    if tg.task in _ROTATING:
        if phi is None:
            phi = log3(tg.rotations[j] @ np.swapaxes(rot, 1, 2))
        rot = exp3(u[:, None] * phi) @ rot
    ang = tg.angles[i]
    if tg.task == "planar":
        ang = ang + u * _wrapped(tg.angles[j] - ang)
    vals = tg.values[i] + u[:, None] * (tg.values[j] - tg.values[i])
    end = u >= 1.0  # exactly the station itself
    if end.any():
        pos[end], ang = tg.positions[j[end]], ang.copy()
        rot = rot.copy()
        rot[end], ang[end], vals[end] = tg.rotations[j[end]], tg.angles[j[end]], \
            tg.values[j[end]]
    return TaskTargets(tg.task, pos, rot, ang, vals)


@dataclass(frozen=True, eq=False)
class TaskPath:
    """The stations of a task path.

    Attributes:
        targets: the K + 1 station targets (:class:`~fault_tolerance.robot.task.TaskTargets`).
        kind: ``"line"``, ``"arc"``, ``"file"`` or ``"values"`` (given as an array).
        description: how the path was given (for reports).
    """

    targets: TaskTargets
    kind: str
    description: str

    @property
    def task(self) -> str:
        """The task space of the targets."""
        return self.targets.task

    @property
    def stations(self) -> int:
        """K + 1, the number of stations."""
        return len(self.targets)

    @property
    def s(self) -> np.ndarray:
        """(K + 1,) the path parameter of each station, k / K."""
        K = max(self.stations - 1, 1)
        return np.arange(self.stations) / K

    @property
    def values(self) -> np.ndarray:
        """(K + 1, k) the station targets as numbers."""
        return self.targets.values

    def at(self, k: np.ndarray, u: np.ndarray) -> TaskTargets:
        """The path's targets a fraction u (B,) of the way from station k (B,) to k + 1.

        u = 0 is station k and u = 1 station k + 1 exactly.
        """
        k = np.asarray(k, dtype=int)
        u = np.asarray(u, dtype=float)
        j = np.minimum(k + 1, self.stations - 1)
        phi = self._increments[k] if self.task in _ROTATING else None
        return _between(self.targets, k, j, u, phi)

    @cached_property
    def _increments(self) -> np.ndarray:
        """(K + 1, 3) the world-frame rotation from each station to the next (0 at the end)."""
        R = self.targets.rotations
        out = np.zeros((self.stations, 3))
        out[:-1] = log3(R[1:] @ np.swapaxes(R[:-1], 1, 2))
        return out

    def velocity(self) -> np.ndarray:
        """(K + 1, m) dx/ds at each station, in the rows of the task Jacobian.

        Positions: dp/ds (m per unit s); orientations: the angular velocity in world axes
        (rad per unit s); the planar angle: d theta / ds. At station k the velocity of the
        segment k -> k + 1 (the last station: of the segment before it).
        """
        tg, K = self.targets, self.stations - 1
        if K < 1:
            raise InputError("a path needs at least two stations", parameter="stations")
        i = np.minimum(np.arange(K + 1), K - 1)
        parts = []
        task = self.task
        if task in POSITION_ROWS:
            rows = POSITION_ROWS[task]
            parts.append((tg.positions[i + 1] - tg.positions[i])[:, rows])
        if task == "planar":
            parts.append(_wrapped(tg.angles[i + 1] - tg.angles[i])[:, None])
        elif task in ROTATION_ROWS:
            parts.append(log3(tg.rotations[i + 1] @ np.swapaxes(tg.rotations[i], 1, 2)))
        return np.concatenate(parts, axis=1) * K

    def take(self, index: Any) -> TaskPath:
        """The path of the stations ``index`` (a slice or index array)."""
        return TaskPath(self.targets.take(index), self.kind, self.description)


def _named(tg: TaskTargets) -> TaskTargets:
    """The targets with ``values`` in the first form of their task.

    Read from the positions, rotations and angles themselves
    (:func:`~fault_tolerance.robot.task.target_numbers`).
    """
    values = target_numbers(tg.task, tg.positions, tg.rotations, tg.angles)
    return TaskTargets(tg.task, tg.positions, tg.rotations, tg.angles, values)


def _check_stations(stations: Any) -> int:
    """The station count of a generated path: a whole number in 2..:data:`MAX_STATIONS`.

    Raises:
        InputError: not a whole number >= 2.
        ProblemTooLarge: more than :data:`MAX_STATIONS` (refused before any memory).
    """
    if isinstance(stations, bool) or int(stations) != stations or stations < 2:
        raise InputError(f"stations must be a whole number >= 2, got {stations!r}",
                         parameter="stations")
    if stations > MAX_STATIONS:
        raise ProblemTooLarge(
            f"stations = {short_int(stations, commas=True)} is more than the {MAX_STATIONS:,} a "
            f"path supports "
            f"(a plan samples the self-motion manifold of every station); use stations <= "
            f"{MAX_STATIONS:,}", count=int(stations),
            limit=MAX_STATIONS, parameter="stations")
    return int(stations)


def _targets(mech: Mechanism, *given: Any) -> TaskTargets:
    """The targets of several single targets (each in any form of the task), stacked."""
    parts = [task_targets(mech, v) for v in given]  # its parser checks the numbers too
    if any(len(p) != 1 for p in parts):
        raise InputError("each end of a line or an arc is one target", parameter="path")
    return _named(TaskTargets(
        mech.task, np.vstack([p.positions for p in parts]),
        np.vstack([p.rotations for p in parts]), np.concatenate([p.angles for p in parts]),
        np.zeros((len(parts), 0))))


def line_path(mech: Mechanism, start: Any, end: Any, stations: int = 51) -> TaskPath:
    """The straight path from target ``start`` to target ``end`` with ``stations`` stations.

    Positions move on the segment and orientations on the geodesic, both at constant speed
    in s. ``start`` and ``end`` take the forms of the mechanism's task
    (:data:`~fault_tolerance.robot.task.TARGET_FORMS`).

    Raises:
        InputError: ``mech`` not a Mechanism, ``stations`` not a whole number >= 2, or an
            end that is not one target of the task (not numbers: "a target must be
            numbers").
        ProblemTooLarge: more than :data:`MAX_STATIONS` stations.
    """
    check_mechanism(mech, "line_path")
    K1 = _check_stations(stations)
    ends = _targets(mech, start, end)
    u = np.linspace(0.0, 1.0, K1)
    tg = _named(_between(ends, np.zeros(K1, dtype=int), np.ones(K1, dtype=int), u))
    text = f"line from ({ends.describe(0)}) to ({ends.describe(1)}), {K1} stations"
    return TaskPath(tg, "line", text)


def _circle(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(centre, unit e1 to the first point, unit e2 in the plane, radius) through 3 points."""
    a, b = p[1] - p[0], p[2] - p[0]
    n = np.cross(a, b)
    nn = float(n @ n)
    if nn <= 1e-18 * max(float(a @ a) * float(b @ b), 1e-300):
        raise InputError("the three points of an arc are on one line (or repeated); give "
                         "three points of a circle", parameter="arc")
    centre = p[0] + (np.cross(n, a) * float(b @ b) + np.cross(b, n) * float(a @ a)) / (2 * nn)
    e1 = p[0] - centre
    radius = float(np.linalg.norm(e1))
    e1 /= radius
    e2 = np.cross(n / np.sqrt(nn), e1)
    return centre, e1, e2, radius


def arc_path(mech: Mechanism, start: Any, middle: Any, end: Any, stations: int = 51
             ) -> TaskPath:
    """The circular arc from ``start`` through ``middle`` to ``end`` (their positions).

    The orientation (spatial and planar tasks) turns from the start's to the end's along
    the geodesic at constant speed; the middle target's orientation is not used.

    Raises:
        InputError: ``mech`` not a Mechanism, ``stations`` not a whole number >= 2, a task
            without positions, a point that is not one target, or three points on a line.
        ProblemTooLarge: more than :data:`MAX_STATIONS` stations.
    """
    check_mechanism(mech, "arc_path")
    K1 = _check_stations(stations)
    if mech.task == "orientation":
        raise InputError("an arc needs positions; the orientation task has none (give "
                         "a path file)", parameter="arc")
    pts = _targets(mech, start, middle, end)
    P = pts.positions
    centre, e1, e2, radius = _circle(P)

    def angle(x: np.ndarray) -> float:
        d = x - centre
        return float(np.arctan2(d @ e2, d @ e1)) % (2 * np.pi)

    am, ae = angle(P[1]), angle(P[2])
    if am > ae:  # the middle point is passed on the way: go the other way round
        ae -= 2 * np.pi
    u = np.linspace(0.0, 1.0, K1)
    t = u * ae
    ends = pts.take(np.array([0, 2]))
    tg = _between(ends, np.zeros(K1, dtype=int), np.ones(K1, dtype=int), u)
    pos = centre + radius * (np.cos(t)[:, None] * e1 + np.sin(t)[:, None] * e2)
    text = (f"arc through ({pts.describe(0)}), ({pts.describe(1)}), ({pts.describe(2)}), "
            f"{K1} stations")
    return TaskPath(_named(TaskTargets(tg.task, pos, tg.rotations, tg.angles, tg.values)),
                    "arc", text)


def values_path(mech: Mechanism, values: Any, kind: str = "values",
                description: str | None = None) -> TaskPath:
    """The path whose stations are the rows of ``values`` (K + 1, k), K + 1 >= 2."""
    tg = task_targets(mech, values)
    if len(tg) < 2:
        raise InputError(f"a path needs at least two stations, got {len(tg)}",
                         parameter="path")
    return TaskPath(tg, kind, description or f"{len(tg)} stations")


__all__ = ["TaskPath", "arc_path", "line_path", "values_path"]
