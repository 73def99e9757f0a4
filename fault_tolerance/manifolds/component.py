"""From a traced curve to a :class:`Component`: critical points, joint ranges, limit runs.

The extremes of joint i over a one-dimensional component are at its critical points, where
the tangent's i-th component (rho_i) vanishes; each is located between the two stations
where t_i changes sign (:mod:`fault_tolerance.manifolds.events`), so a range is exact to
rounding, not to the station spacing. The runs inside the joint limits end where a joint
crosses its limit, located the same way.
"""

from __future__ import annotations

import itertools

import numpy as np

from fault_tolerance.manifolds import events
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.levels import best_level
from fault_tolerance.manifolds.result import (
    Component,
    CriticalPoint,
    JointRange,
    Run,
    SingularPoint,
    best_station,
)
from fault_tolerance.manifolds.torus import TWO_PI, inside_limits, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals
from fault_tolerance.robot.worst_case import engine_worst_case


def _sign_changes(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(station k, column j) where column j of (K, n) values changes sign from k to k + 1."""
    a, b = values[:-1], values[1:]
    k, j = np.nonzero((np.sign(a) * np.sign(b) < 0) | ((a == 0) & (b != 0)))
    return k, j


def _events(curves: list[Curve], changes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(curve, station k, column j) of every change ``changes(index, curve)`` of every curve."""
    cs, ks, js = [], [], []
    for c, curve in enumerate(curves):
        k, j = changes(c, curve)
        cs.append(np.full(k.size, c))
        ks.append(k)
        js.append(j)
    return np.concatenate(cs).astype(int), np.concatenate(ks).astype(int), \
        np.concatenate(js).astype(int)


def _locate_all(mech: Mechanism, targets: TaskTargets, curves: list[Curve], c: np.ndarray,
                k: np.ndarray, g: events.Scalar
                ) -> tuple[events.Located, np.ndarray, np.ndarray]:
    """Locate the zero of g on segment k of curve c for every event at once.

    Returns (the located points, their arc, the tangents (E, n) at each segment's first
    station).
    """
    n = curves[0].points.shape[1]
    offsets = np.cumsum([0, *(cv.points.shape[0] for cv in curves)])
    P = np.concatenate([cv.points for cv in curves]) if c.size else np.zeros((0, n))
    T = np.concatenate([cv.tangents for cv in curves]) if c.size else np.zeros((0, n))
    S = np.concatenate([cv.arc for cv in curves]) if c.size else np.zeros(0)
    row = offsets[c] + k
    loc = events.locate(mech, targets.take(c), P[row], P[row + 1], T[row], T[row + 1], g)
    return loc, S[row] + np.linalg.norm(loc.q - P[row], axis=1), T[row]


def critical_points(
    mech: Mechanism, targets: TaskTargets, curves: list[Curve], periodic: np.ndarray
) -> list[tuple[CriticalPoint, ...]]:
    """Every critical point of every joint along each curve (rho_i = 0), in arc order.

    ``targets`` has one row per curve.
    """
    return _critical(mech, targets, curves, periodic)[0]


#: The located critical points of many curves as arrays, for :func:`limit_runs`: (curve,
#: segment k, joint, arc, q (E, n) on the stations' sheet, unit tangent (E, n)).
Turns = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _critical(mech: Mechanism, targets: TaskTargets, curves: list[Curve], periodic: np.ndarray
              ) -> tuple[list[tuple[CriticalPoint, ...]], Turns]:
    """:func:`critical_points`, and the same points as :data:`Turns`."""
    c, k, j = _events(curves, lambda _, cv: _sign_changes(cv.tangents))
    out: list[list[CriticalPoint]] = [[] for _ in curves]
    n = curves[0].points.shape[1] if curves else 0
    if not c.size:
        return [tuple(x) for x in out], (c, k, j, np.zeros(0), np.zeros((0, n)),
                                         np.zeros((0, n)))
    loc, arc, ta = _locate_all(mech, targets, curves, c, k, events.tangent_component(j))
    up = ta[np.arange(c.size), j] > 0
    qw = wrap(loc.q, periodic)
    rho = np.abs(loc.tangent[np.arange(c.size), j]).tolist()
    value = loc.q[np.arange(c.size), j].tolist()
    cl, jl, al, ul = c.tolist(), j.tolist(), arc.tolist(), up.tolist()
    for e in np.argsort(arc, kind="stable").tolist():
        out[cl[e]].append(CriticalPoint(
            joint=jl[e], q=qw[e].copy(), arc=al[e], rho=rho[e], value=value[e],
            kind="max" if ul[e] else "min"))
    return [tuple(x) for x in out], (c, k, j, arc, loc.q, loc.tangent)


def singular_points(mech: Mechanism, targets: TaskTargets, curves: list[Curve],
                    periodic: np.ndarray) -> list[tuple[SingularPoint, ...]]:
    """Where det [J; t^T] changes sign along each curve: J loses rank there."""
    def flips(_: int, cv: Curve) -> tuple[np.ndarray, np.ndarray]:
        kk = np.flatnonzero(cv.orientation[:-1] * cv.orientation[1:] < 0)
        return kk, np.zeros(kk.size, dtype=int)

    c, k, _ = _events(curves, flips)
    out: list[list[SingularPoint]] = [[] for _ in curves]
    if c.size:
        loc, arc, _ = _locate_all(mech, targets, curves, c, k, events.augmented_determinant())
        _, J = task_residuals(mech, loc.q, targets.take(c))
        smin = np.linalg.svd(J, compute_uv=False)[:, -1]
        for e in range(c.size):
            out[c[e]].append(SingularPoint(q=wrap(loc.q[e], periodic), arc=float(arc[e]),
                                           sigma_min=float(smin[e])))
    return [tuple(x) for x in out]


def _range(joint: int, values: np.ndarray, periodic: bool, winds: bool) -> JointRange:
    """The range of one joint from its continuous values along a curve (extremes included).

    ``winds``: the joint turns fully around along the curve (a closed curve whose end is
    2 pi k, k != 0, from its start in that joint).
    """
    return _span(joint, float(values.min()), float(values.max()), periodic, winds)


def _span(joint: int, lo: float, hi: float, periodic: bool, winds: bool) -> JointRange:
    """:func:`_range` from the extremes lo <= hi of the joint's continuous values."""
    if periodic and (winds or hi - lo >= TWO_PI - 1e-12):
        return JointRange(joint, -np.pi, np.pi, True)
    if periodic:
        start = (lo + np.pi) % TWO_PI - np.pi
        return JointRange(joint, start, start + (hi - lo))
    return JointRange(joint, lo, hi)


def joint_ranges(curve: Curve, critical: tuple[CriticalPoint, ...], periodic: np.ndarray,
                 within: tuple[float, float] | None = None,
                 extra: np.ndarray | None = None) -> tuple[JointRange, ...]:
    """The range of each joint over the curve, or over the arc interval ``within``.

    The station values are completed by the critical values in the interval (the true
    extremes) and by ``extra`` (B, n) points (a run's end points).
    """
    P, arc = curve.points, curve.arc
    if within is None:
        return _whole_ranges(curve, critical, periodic, extra)
    mask = (arc >= within[0]) & (arc <= within[1])
    out = []
    for j in range(P.shape[1]):
        vals = [P[mask, j]]
        crit = [c.value for c in critical if c.joint == j and
                (within is None or within[0] <= c.arc <= within[1])]
        if crit:
            vals.append(np.array(crit))
        if extra is not None:
            vals.append(extra[:, j])
        v = np.concatenate(vals)
        if periodic[j] and within is not None:
            # values on one sheet: continuous along the run, by unwrapping around its median
            ref = float(np.median(P[mask, j])) if mask.any() else float(v[0])
            v = ref + ((v - ref + np.pi) % TWO_PI - np.pi)
        winds = curve.closed and within is None and abs(P[-1, j] - P[0, j]) > np.pi
        out.append(_range(j, v, bool(periodic[j]), winds))
    return tuple(out)


def _whole_ranges(curve: Curve, critical: tuple[CriticalPoint, ...], periodic: np.ndarray,
                  extra: np.ndarray | None) -> tuple[JointRange, ...]:
    """:func:`joint_ranges` over the whole curve: the extremes of every joint at once."""
    P = curve.points
    V = P if extra is None else np.concatenate([P, extra])
    lo, hi = V.min(axis=0).tolist(), V.max(axis=0).tolist()
    for c in critical:  # a Python loop: ufunc.at costs more on a few dozen values
        lo[c.joint] = min(lo[c.joint], c.value)
        hi[c.joint] = max(hi[c.joint], c.value)
    winds = (curve.closed & (np.abs(P[-1] - P[0]) > np.pi)).tolist()
    return tuple(_span(j, a, b, p, w) for j, (a, b, p, w) in
                 enumerate(zip(lo, hi, periodic.tolist(), winds)))


def limit_runs(
    mech: Mechanism, targets: TaskTargets, curves: list[Curve],
    critical: list[tuple[CriticalPoint, ...]], lower: np.ndarray, upper: np.ndarray,
    periodic: np.ndarray, whole: list[tuple[JointRange, ...]] | None = None,
    turns: Turns | None = None, every: np.ndarray | None = None,
) -> list[tuple[Run, ...]]:
    """The maximal arcs of each curve inside the joint limits, ends located on the limits.

    A joint crosses a limit between two stations where its insideness differs, and also
    between two stations where it does not, when the joint turns back in between beyond
    the limit (a short excursion out, or in): its critical points there split the segment
    into pieces on which the joint is monotone, and each crossing is located on its piece.
    ``whole``: each curve's :func:`joint_ranges` over all of it, where the caller has them
    (a curve inside the limits throughout is one run with those ranges); ``turns``: the
    critical points as :func:`_critical` gives them (else located again); ``every``: the
    stations' :func:`inside_limits`, concatenated (else evaluated).
    """
    if turns is None:
        turns = _critical(mech, targets, curves, periodic)[1]
    cut = np.cumsum([0, *(cv.points.shape[0] for cv in curves)])
    if every is None:
        every = inside_limits(np.concatenate([cv.points for cv in curves]), lower, upper,
                              periodic)
    inside_j = [every[cut[i]:cut[i + 1]] for i in range(len(curves))]
    turning = _turning(turns, every, cut, (lower, upper, periodic))
    found = _crossings(mech, targets, curves, turning, inside_j, (lower, upper, periodic))
    out: list[tuple[Run, ...]] = []
    for i, cv in enumerate(curves):
        inside = np.asarray(inside_j[i].all(axis=1))
        if not found[i] and inside.all():
            out.append((Run(None, None, None, None, cv.length,
                            joint_ranges(cv, critical[i], periodic) if whole is None
                            else whole[i]),))
        elif not found[i] and not inside.any():
            out.append(())
        else:
            out.append(_runs_from_crossings(cv, critical[i], inside_j[i], found[i], periodic))
    return out


def _turning(turns: Turns, every: np.ndarray, cut: np.ndarray,
             limits: tuple[np.ndarray, np.ndarray, np.ndarray]
             ) -> dict[tuple[int, int, int], list]:
    """The critical points that change a segment's crossings, by (curve, segment k, joint).

    Those whose joint's insideness differs from that at one of their segment's stations
    (``every``: the stations' insideness, the curves' rows from ``cut``); the others add no
    crossing. Each as (arc, q, tangent, inside), in arc order.
    """
    c, k, j, arc, q, t = turns
    out: dict[tuple[int, int, int], list] = {}
    if not c.size:
        return out
    inside = inside_limits(q, *limits)[np.arange(c.size), j]
    row = cut[c] + k
    for x in np.flatnonzero((inside != every[row, j]) | (inside != every[row + 1, j])).tolist():
        out.setdefault((int(c[x]), int(k[x]), int(j[x])), []).append(
            (float(arc[x]), q[x], t[x], bool(inside[x])))
    for v in out.values():
        v.sort(key=lambda z: z[0])
    return out


def _crossings(mech: Mechanism, targets: TaskTargets, curves: list[Curve],
               turning: dict[tuple[int, int, int], list], inside_j: list[np.ndarray],
               limits: tuple[np.ndarray, np.ndarray, np.ndarray]) -> list[list[tuple]]:
    """Every limit crossing of each curve: (arc, segment k, joint, side, point (n,)), by arc.

    The pieces of segment k for joint j run between its stations and the ``turning``
    points of joint j on it (:func:`_turning`); a piece whose ends differ in joint j's
    insideness holds one crossing, located on it by :func:`events.locate`.
    """
    lower, upper, periodic = limits
    pieces: list[tuple] = []  # (curve, k, j, (point, tangent, arc) at both ends)
    for i, cv in enumerate(curves):
        P, T, S = cv.points, cv.tangents, cv.arc
        ks, js = np.nonzero(inside_j[i][:-1] != inside_j[i][1:])
        for k, j in zip(ks.tolist(), js.tolist()):
            if (i, k, j) not in turning:
                pieces.append((i, k, j, (P[k], T[k], S[k]), (P[k + 1], T[k + 1], S[k + 1])))
    for (i, k, j), points in turning.items():
        P, T, S = curves[i].points, curves[i].tangents, curves[i].arc
        nodes = [(P[k], T[k], S[k], bool(inside_j[i][k, j]))]
        nodes += [(q, t, arc, inside) for arc, q, t, inside in points]
        nodes.append((P[k + 1], T[k + 1], S[k + 1], bool(inside_j[i][k + 1, j])))
        for a, b in itertools.pairwise(nodes):
            if a[3] != b[3]:
                pieces.append((i, k, j, (a[0], a[1], a[2]), (b[0], b[1], b[2])))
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
    side = np.where(np.abs(at - lower[j]) <= np.abs(at - upper[j]), "lower", "upper")
    for e, pc in enumerate(pieces):
        found[pc[0]].append((float(arc[e]), pc[1], int(j[e]), str(side[e]), loc.q[e]))
    for f in found:
        f.sort(key=lambda x: x[0])
    return found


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
                       length=float(b - a), ranges=_run_ranges(curve, critical, periodic,
                                                               a, b, qa, qb)))
    return tuple(out)


def _run_ranges(curve: Curve, critical: tuple[CriticalPoint, ...], periodic: np.ndarray,
                a: float, b: float, qa: np.ndarray, qb: np.ndarray) -> tuple[JointRange, ...]:
    """The joint ranges over the arc [a, b] of a curve, from stations, critical points, ends.

    b > length: the run passes through the start of a closed curve; the part past the
    start is moved by the curve's winding (points[-1] - points[0], a multiple of 2 pi per
    revolute joint) so that the run is continuous on one sheet.
    """
    P, arc, total = curve.points, curve.arc, curve.length
    shift = P[-1] - P[0]
    parts = [P[(arc >= a) & (arc <= min(b, total))], qa[None]]
    crit = [(c.joint, c.value) for c in critical if a <= c.arc <= b]
    end = qb
    if b > total:
        parts.append(P[arc <= b - total] + shift)
        crit += [(c.joint, c.value + shift[c.joint]) for c in critical if c.arc <= b - total]
        end = qb + shift if np.linalg.norm(qb - P[0]) < np.linalg.norm(qb - P[-1]) else qb
    parts.append(end[None])
    pts = np.concatenate(parts)
    out = []
    for j in range(P.shape[1]):
        v = np.concatenate([pts[:, j], [val for jj, val in crit if jj == j]])
        out.append(_range(j, v, bool(periodic[j]), False))
    return tuple(out)


def _residuals(mech: Mechanism, targets: TaskTargets, curves: list[Curve], pts: np.ndarray,
               owner: np.ndarray) -> np.ndarray:
    """|f(q) - x| at every station ``pts`` (the curves' stations, concatenated).

    The tracer's own where every curve kept them (the same residual at the same points),
    else evaluated.
    """
    kept = [cv.residuals for cv in curves if cv.residuals is not None]
    if len(kept) == len(curves):
        return np.concatenate(kept)
    e, _ = task_residuals(mech, pts, targets.take(owner))
    return np.linalg.norm(e, axis=1)


def build_components(
    mech: Mechanism, targets: TaskTargets, curves: list[Curve], lower: np.ndarray,
    upper: np.ndarray, periodic: np.ndarray, max_failures: int, seeds: list[int],
) -> list[Component]:
    """The :class:`Component` of each traced curve; ``targets`` has one row per curve.

    Every event of every curve is located in one vectorized pass, and the kernel runs once
    over all stations: their worst cases, and the best level per f (:func:`best_level`) with
    the worst subset at its station.
    """
    if not curves:
        return []
    critical, turns = _critical(mech, targets, curves, periodic)
    singular = singular_points(mech, targets, curves, periodic)
    ranges = [joint_ranges(cv, critical[i], periodic) for i, cv in enumerate(curves)]
    sizes = [cv.points.shape[0] for cv in curves]
    owner = np.repeat(np.arange(len(curves)), sizes)
    pts = np.concatenate([cv.points for cv in curves])
    every = inside_limits(pts, lower, upper, periodic)
    runs = limit_runs(mech, targets, curves, critical, lower, upper, periodic, ranges, turns,
                      every)
    wrapped = wrap(pts, periodic)
    wc = engine_worst_case(mech, wrapped, max_failures=max_failures)
    res = _residuals(mech, targets, curves, pts, owner)
    cut = np.cumsum([0, *sizes])
    inside = np.asarray(every.all(axis=1))
    out = []
    for i, cv in enumerate(curves):
        sl = slice(cut[i], cut[i + 1])
        points, worst = wrapped[sl], wc.worst[sl]
        best = [best_station(worst, f) for f in range(1, max_failures + 1)]
        out.append(Component(
            points=points, arc=cv.arc.copy(), closed=cv.closed, reason=cv.reason,
            rho=np.abs(cv.tangents) if mech.column_scale is None else wc.rho1[sl],
            worst=worst, sigma_min=wc.sigma_min[sl], manipulability=wc.manipulability[sl],
            ranges=ranges[i], critical=critical[i],
            singular=singular[i], runs=runs[i], seeds=seeds[i],
            residual=float(res[sl].max()),
            best_levels=tuple(best_level(
                mech, f, worst, points, cv.arc, k, int(wc.worst_subset[cut[i] + k, f - 1]),
                bool(inside[cut[i] + k])) for f, k in enumerate(best, start=1))))
    return out
