"""The runs of a traced curve inside the joint limits: maximal arcs, ends on the limits.

A joint crosses a limit where its signed distance inside the limits
(:func:`fault_tolerance.manifolds.torus.limit_offset`) changes sign; each crossing is
located on the curve by :func:`fault_tolerance.manifolds.events.locate`, so a run's ends
are exact to rounding, not to the station spacing.
"""

from __future__ import annotations

import itertools

import numpy as np

from fault_tolerance.manifolds import events
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.ranges import run_ranges
from fault_tolerance.manifolds.result import CriticalPoint, JointRange, Run
from fault_tolerance.manifolds.stations import Stations
from fault_tolerance.manifolds.torus import TWO_PI, inside_limits, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets

#: The located critical points of many curves as arrays (as
#: :func:`fault_tolerance.manifolds.component.build_components` has them): (curve, segment
#: k, joint, arc, q (E, n) on the stations' sheet, unit tangent (E, n)).
Turns = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]

#: A point of a segment where a joint's insideness is known: (q (n,), tangent (n,), arc,
#: inside).
Node = tuple[np.ndarray, np.ndarray, float, bool]


def limit_runs(
    mech: Mechanism, targets: TaskTargets, curves: list[Curve],
    critical: list[tuple[CriticalPoint, ...]], lower: np.ndarray, upper: np.ndarray,
    periodic: np.ndarray, whole: list[tuple[JointRange, ...]], turns: Turns,
    every: np.ndarray, stations: Stations,
) -> list[tuple[Run, ...]]:
    """The maximal arcs of each curve inside the joint limits, ends located on the limits.

    Between two stations a joint is monotone except at its critical points (``turns``,
    the points where it turns back), which split the segment into monotone pieces. On a
    piece, the joint crosses a limit once where its insideness differs at the two ends;
    where it does not, it crosses none, or two: the whole interval of a narrow range in
    one step (from below it to above it), or on the circle the whole narrow arc outside a
    wide one. Such a piece is split where the joint is halfway between the two limits
    (:func:`_double_crossings`), and each crossing is located on its piece.

    Args:
        mech: the arm; ``targets`` one row per curve.
        targets: the task targets of the curves.
        curves: the traced curves.
        critical: each curve's critical points.
        lower: (n,) the lower limits (rad, m).
        upper: (n,) the upper limits.
        periodic: (n,) the coordinates on the circle.
        whole: each curve's :func:`~fault_tolerance.manifolds.ranges.joint_ranges` over all
            of it (a curve inside the limits throughout is one run with those ranges).
        turns: the curves' critical points (:data:`Turns`).
        every: the stations' :func:`~fault_tolerance.manifolds.torus.inside_limits`,
            concatenated over the curves (K, n).
        stations: the curves' :class:`~fault_tolerance.manifolds.stations.Stations`.
    """
    cut = stations.offsets
    inside_j = [every[cut[i]:cut[i + 1]] for i in range(len(curves))]
    limits = (lower, upper, periodic)
    narrow = narrow_sweep(lower, upper, periodic)
    turning = _turning(turns, every, cut, limits, narrow,
                       stations.points if np.isfinite(narrow).any() else None)
    found = _crossings(mech, targets, curves, turning, inside_j, limits, narrow)
    out: list[tuple[Run, ...]] = []
    for i, cv in enumerate(curves):
        inside = np.asarray(inside_j[i].all(axis=1))
        if not found[i] and inside.all():
            out.append((Run(None, None, None, None, cv.length, whole[i]),))
        elif not found[i] and not inside.any():
            out.append(())
        else:
            out.append(_runs_from_crossings(cv, critical[i], inside_j[i], found[i], periodic))
    return out


def narrow_sweep(lower: np.ndarray, upper: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """(n,) the least monotone sweep of each joint that can cross two of its limits.

    The width of its limits (a joint monotone over less crosses at most one); on the circle
    also the width of the arc outside them; inf for a joint with fewer than two limits.
    """
    with np.errstate(invalid="ignore"):
        width = np.asarray(upper, float) - np.asarray(lower, float)
        out = np.where(np.isfinite(width), width, np.inf)
        circle = periodic & np.isfinite(width) & (width < TWO_PI)
        out[circle] = np.minimum(width[circle], TWO_PI - width[circle])
        out[periodic & ~circle] = np.inf
    return out


def _sweep(xa: float, xb: float, periodic: bool) -> tuple[float, float]:
    """(s0 <= s1): the values a joint sweeps, monotone from xa to xb.

    On the circle, on xa's sheet, the shorter way round.
    """
    xe = xa + ((xb - xa + np.pi) % TWO_PI - np.pi) if periodic else xb
    return (xa, xe) if xa <= xe else (xe, xa)


def _double_crossings(xa: float, xb: float, lo: float, hi: float, periodic: bool
                      ) -> tuple[float, float] | None:
    """Where a joint monotone from xa to xb crosses two of its limits [lo, hi]: (v, W).

    v is halfway between the two limits it crosses (the split point of the piece), and
    the interval [v, v + W] has v as its only end in the sweep (the event whose zero is v:
    ``limit_offset`` with those limits). None: it crosses fewer than two.
    """
    s0, s1 = _sweep(xa, xb, periodic)
    if periodic:
        hits = sorted(x + TWO_PI * m for x in (lo, hi)
                      for m in range(int(np.floor((s0 - x) / TWO_PI)),
                                     int(np.ceil((s1 - x) / TWO_PI)) + 1)
                      if s0 < x + TWO_PI * m < s1)
    else:
        hits = [x for x in (lo, hi) if s0 < x < s1]
    if len(hits) < 2:
        return None
    v = 0.5 * (hits[0] + hits[1])
    # beyond the sweep, and (on the circle) its other end v + W - 2 pi below it
    return v, (s1 - v) + (0.5 * (TWO_PI - (s1 - s0)) if periodic else 1.0)


def _turning(turns: Turns, every: np.ndarray, cut: np.ndarray,
             limits: tuple[np.ndarray, np.ndarray, np.ndarray], narrow: np.ndarray,
             stations: np.ndarray | None) -> dict[tuple[int, int, int], list[Node]]:
    """The critical points that may change a segment's crossings, by (curve, segment, joint).

    Those whose joint's insideness differs from that at one of their segment's stations
    (``every``: the stations' insideness, the curves' rows from ``cut``), or whose joint
    lies a ``narrow`` sweep or more from its value at one of them (``stations``, the
    stations concatenated; None: no joint has a narrow sweep): two crossings on a piece are
    possible there. The others add no crossing. Each as a :data:`Node`, in arc order.
    """
    c, k, j, arc, q, t = turns
    out: dict[tuple[int, int, int], list[Node]] = {}
    if not c.size:
        return out
    lower, upper, periodic = limits
    inside = inside_limits(q, lower, upper, periodic)[np.arange(c.size), j]
    row = cut[c] + k
    keep = (inside != every[row, j]) | (inside != every[row + 1, j])
    if stations is not None:
        x = q[np.arange(c.size), j]
        for at in (row, row + 1):  # on the stations' sheet: the joint's travel as it is
            keep |= np.abs(x - stations[at, j]) >= narrow[j]
    for x in np.flatnonzero(keep).tolist():
        out.setdefault((int(c[x]), int(k[x]), int(j[x])), []).append(
            (q[x], t[x], float(arc[x]), bool(inside[x])))
    for v in out.values():
        v.sort(key=lambda z: z[2])
    return out


def _crossings(mech: Mechanism, targets: TaskTargets, curves: list[Curve],
               turning: dict[tuple[int, int, int], list[Node]], inside_j: list[np.ndarray],
               limits: tuple[np.ndarray, np.ndarray, np.ndarray], narrow: np.ndarray
               ) -> list[list[tuple]]:
    """Every limit crossing of each curve: (arc, segment k, joint, side, point (n,)), by arc.

    The monotone pieces of segment k for joint j run between its stations and the
    ``turning`` points of joint j on it (:func:`_turning`); a piece whose ends differ in
    joint j's insideness holds one crossing, located on it by :func:`events.locate`; a
    piece that sweeps ``narrow`` or more is first split where it crosses two
    (:func:`_split_doubles`).
    """
    lower, upper, periodic = limits
    wide = bool(np.isfinite(narrow).any())
    segments: dict[tuple[int, int, int], list[Node]] = {}
    for i, cv in enumerate(curves):
        ks, js = np.nonzero(inside_j[i][:-1] != inside_j[i][1:])
        pairs = set(zip(ks.tolist(), js.tolist()))
        if wide:  # the stations are on the curve's continuous sheet
            kw, jw = np.nonzero(np.abs(cv.points[1:] - cv.points[:-1]) >= narrow)
            pairs |= set(zip(kw.tolist(), jw.tolist()))
        for k, j in sorted(pairs):
            if (i, k, j) not in turning:
                segments[(i, k, j)] = _ends(cv, k, j, inside_j[i])
    for (i, k, j), points in turning.items():
        a, b = _ends(curves[i], k, j, inside_j[i])
        segments[(i, k, j)] = [a, *points, b]
    if wide:
        _split_doubles(mech, targets, segments, limits)
    pieces: list[tuple] = []  # (curve, k, j, start node, end node)
    for (i, k, j), nodes in segments.items():
        for a, b in itertools.pairwise(nodes):
            if a[3] != b[3]:
                pieces.append((i, k, j, a, b))
    found: list[list[tuple]] = [[] for _ in curves]
    if not pieces:
        return found
    c = np.array([pc[0] for pc in pieces])
    j = np.array([pc[2] for pc in pieces])
    A = np.array([pc[3][0] for pc in pieces])
    loc = events.locate(mech, targets.take(c), A, np.array([pc[4][0] for pc in pieces]),
                        np.array([pc[3][1] for pc in pieces]),
                        np.array([pc[4][1] for pc in pieces]),
                        events.limit_distance(j, lower, upper, periodic))
    arc = np.array([pc[3][2] for pc in pieces]) + np.linalg.norm(loc.q - A, axis=1)
    at = wrap(loc.q, periodic)[np.arange(c.size), j]
    side = np.where(_gap(at, lower[j], periodic[j]) <= _gap(at, upper[j], periodic[j]),
                    "lower", "upper")
    for e, pc in enumerate(pieces):
        found[pc[0]].append((float(arc[e]), pc[1], int(j[e]), str(side[e]), loc.q[e]))
    for f in found:
        f.sort(key=lambda x: x[0])
    return found


def _gap(at: np.ndarray, limit: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """|at - limit|, on the circle where ``periodic`` (a limit outside [-pi, pi) included)."""
    with np.errstate(invalid="ignore"):
        d = at - limit
        return np.abs(np.where(periodic, (d + np.pi) % (2 * np.pi) - np.pi, d))


def _ends(curve: Curve, k: int, j: int, inside: np.ndarray) -> list[Node]:
    """Segment k's two stations as :data:`Node` s of joint j (``inside``: the curve's)."""
    P, T, S = curve.points, curve.tangents, curve.arc
    return [(P[k], T[k], float(S[k]), bool(inside[k, j])),
            (P[k + 1], T[k + 1], float(S[k + 1]), bool(inside[k + 1, j]))]


def _split_doubles(mech: Mechanism, targets: TaskTargets,
                   segments: dict[tuple[int, int, int], list[Node]],
                   limits: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """Split, in place, each monotone piece of ``segments`` that crosses two limits.

    At the point halfway between the two in the joint (:func:`_double_crossings`), located
    by :func:`events.locate` on the piece: each half holds one crossing. Rare (a narrow
    range, or a narrow arc outside a wide one, swept within one step): one point at a time.
    """
    lower, upper, periodic = limits
    for (i, _, j), nodes in segments.items():
        out = [nodes[0]]
        for a, b in itertools.pairwise(nodes):
            split = None if a[3] != b[3] else _double_crossings(
                float(a[0][j]), float(b[0][j]), float(lower[j]), float(upper[j]),
                bool(periodic[j]))
            if split is not None:
                lo, hi = lower.copy(), upper.copy()
                lo[j], hi[j] = split[0], split[0] + split[1]
                loc = events.locate(mech, targets.take([i]), a[0][None], b[0][None],
                                    a[1][None], b[1][None],
                                    events.limit_distance(np.array([j]), lo, hi, periodic))
                if loc.converged[0]:
                    q = loc.q[0]
                    out.append((q, loc.tangent[0], a[2] + float(np.linalg.norm(q - a[0])),
                                bool(inside_limits(q, lower, upper, periodic)[j])))
            out.append(b)
        nodes[:] = out


def _runs_from_crossings(
    curve: Curve, critical: tuple[CriticalPoint, ...], inside_j: np.ndarray,
    crossings: list, periodic: np.ndarray,
) -> tuple[Run, ...]:
    """Walk the segments (cyclically for a closed curve) and cut runs at the crossings.

    Each crossing flips its joint's insideness; a run starts where every joint comes
    inside and ends where one leaves. The state is taken afresh from the stations at every
    segment, so a crossing that was not found cannot carry over.
    """
    runs: list[tuple[tuple, tuple]] = []
    total = curve.length
    P, S = curve.points, curve.arc
    start: tuple | None = None  # (arc, joint, side, point) where the current run started
    first_open = bool(inside_j[0].all())  # a run was already inside at station 0
    if first_open:
        start = (0.0, None, None, P[0])
    by_station: dict[int, list] = {}
    for c in crossings:
        by_station.setdefault(int(c[1]), []).append(c)
    for kk in range(inside_j.shape[0] - 1):
        state = inside_j[kk].copy()
        now = bool(state.all())
        if now and start is None:  # the stations disagree with the crossings so far
            start = (float(S[kk]), None, None, P[kk])
        elif not now and start is not None:
            runs.append((start, (float(S[kk]), None, None, P[kk])))
            start = None
        for arc, _, jj, sd, q in by_station.get(kk, ()):
            state[jj] = not state[jj]
            was, now = now, bool(state.all())
            if was and not now and start is not None:
                runs.append((start, (arc, int(jj), str(sd), q)))
                start = None
            elif now and not was:
                start = (arc, int(jj), str(sd), q)
    if start is not None and not inside_j[-1].all():  # the last stations disagree too
        runs.append((start, (total, None, None, P[-1])))
        start = None
    if start is not None:
        if curve.closed and first_open and runs:
            # the run through the start of a closed curve: join its two halves
            head = runs.pop(0)
            runs.append((start, (head[1][0] + total, *head[1][1:])))
        else:
            runs.append((start, (total, None, None, P[-1])))
    out = []
    for (a, ja, sa, qa), (b, jb, sb, qb) in runs:
        out.append(Run(start=float(a), end=float(b - total if b > total else b),
                       start_limit=None if ja is None else (ja, sa),
                       end_limit=None if jb is None else (jb, sb),
                       length=float(b - a), ranges=run_ranges(curve, critical, periodic,
                                                               a, b, qa, qb)))
    return tuple(out)


__all__ = ["Turns", "limit_runs"]
