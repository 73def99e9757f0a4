"""From a traced curve to a :class:`Component`: critical points, joint ranges, limit runs.

The extremes of joint i over a one-dimensional component are at its critical points, where
the tangent's i-th component (rho_i) vanishes; each is located between the two stations
where t_i changes sign (:mod:`fault_tolerance.manifolds.events`), so a range is exact to
rounding, not to the station spacing. The runs inside the joint limits end where a joint
crosses its limit, located the same way.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds import events
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.dips import dip_candidates, split_points
from fault_tolerance.manifolds.levels import curve_levels
from fault_tolerance.manifolds.ranges import joint_ranges
from fault_tolerance.manifolds.result import Component, CriticalPoint, SingularPoint
from fault_tolerance.manifolds.runs import Turns, limit_runs
from fault_tolerance.manifolds.stations import Stations
from fault_tolerance.manifolds.torus import inside_limits, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals
from fault_tolerance.robot.worst_case import engine_worst_case

#: A joint whose tangent component stays within this at every station of a traced curve
#: does not move along it (rho_i = 0 all along): its sign changes there are rounding, not
#: critical points.
STATIONARY_TOL = 1e-10
#: A joint whose values along a traced curve stay within this (rad, m) does not move along
#: it either: at a singular point on the curve (a target where two branches of the
#: self-motion cross) the tangent is not defined, so a joint held constant by the branch
#: shows tangent components far above STATIONARY_TOL there, and its spurious sign changes
#: were reported as critical points with rho_i up to 0.7 (planar 3R, target (1, 0)).
STATIONARY_SPAN = 1e-8


def stationary_joints(curve: Curve) -> np.ndarray:
    """(n,) True for the joints that do not move along ``curve``.

    Their tangent components stay within :data:`STATIONARY_TOL`, or their (continuous)
    values within :data:`STATIONARY_SPAN`.
    """
    P = curve.points
    return (np.abs(curve.tangents).max(axis=0) <= STATIONARY_TOL) | (
        P.max(axis=0) - P.min(axis=0) <= STATIONARY_SPAN)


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


def _segments(st: Stations, c: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, ...]:
    """(a, b, ta, tb, arc at a) of segment k of curve c (stations k and k + 1), per event."""
    row = st.offsets[c] + k
    P, T = st.points, st.tangents
    return P[row], P[row + 1], T[row], T[row + 1], st.arc[row]


def _locate(mech: Mechanism, targets: TaskTargets, c: np.ndarray,
            ends: tuple[np.ndarray, ...], g: events.Scalar
            ) -> tuple[events.Located, np.ndarray]:
    """Locate the zero of g on each piece ``ends`` (a, b, ta, tb, arc at a) of curve c.

    Every event at once; returns (the located points, their arc).
    """
    a, b, ta, tb, base = ends
    loc = events.locate(mech, targets.take(c), a, b, ta, tb, g)
    return loc, base + np.linalg.norm(loc.q - a, axis=1)


def critical_points(
    mech: Mechanism, targets: TaskTargets, curves: list[Curve], periodic: np.ndarray
) -> list[tuple[CriticalPoint, ...]]:
    """Every critical point of every joint along each curve (rho_i = 0), in arc order.

    ``targets`` has one row per curve.
    """
    if not curves:
        return []
    still = np.array([stationary_joints(cv) for cv in curves])
    return _critical(mech, targets, curves, Stations.of(curves), still, periodic)[0]


def _critical(mech: Mechanism, targets: TaskTargets, curves: list[Curve], st: Stations,
              still: np.ndarray, periodic: np.ndarray
              ) -> tuple[list[tuple[CriticalPoint, ...]], Turns]:
    """:func:`critical_points` (``st``: the curves' stations), and the same as :data:`Turns`.

    One critical point between two stations where t_j changes sign; two where it keeps its
    sign but dips through zero in between (:mod:`.dips`: the segment split there). None of
    a joint that does not move (``still`` (C, n): :func:`stationary_joints` per curve).
    """
    def moving(i: int, cv: Curve) -> tuple[np.ndarray, np.ndarray]:
        kk, jj = _sign_changes(cv.tangents)
        keep = ~still[i][jj]
        return kk[keep], jj[keep]

    c, k, j = _events(curves, moving)
    out: list[list[CriticalPoint]] = [[] for _ in curves]
    n = st.points.shape[1]
    A, B, TA, TB, base = _segments(st, c, k)
    r2, j2, u2 = dip_candidates(st)
    owner = st.owner
    r2, j2, u2 = (x[~still[owner[r2], j2]] for x in (r2, j2, u2))
    if r2.size:
        keep, qm, tm, am = split_points(mech, targets, st, owner, r2, j2, u2)
        r2, j2 = r2[keep], j2[keep]
        c2, k2 = owner[r2], r2 - st.offsets[owner[r2]]
        P, T = st.points, st.tangents
        c, k, j = np.r_[c, c2, c2], np.r_[k, k2, k2], np.r_[j, j2, j2]
        A, B = np.concatenate([A, P[r2], qm]), np.concatenate([B, qm, P[r2 + 1]])
        TA, TB = np.concatenate([TA, T[r2], tm]), np.concatenate([TB, tm, T[r2 + 1]])
        base = np.r_[base, st.arc[r2], am]
    if not c.size:
        return [tuple(x) for x in out], (c, k, j, np.zeros(0), np.zeros((0, n)),
                                         np.zeros((0, n)))
    loc, arc = _locate(mech, targets, c, (A, B, TA, TB, base), events.tangent_component(j))
    up = TA[np.arange(c.size), j] > 0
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
                    periodic: np.ndarray, stations: Stations | None = None
                    ) -> list[tuple[SingularPoint, ...]]:
    """Where det [J; t^T] changes sign along each curve: J loses rank there.

    ``stations``: the curves' :class:`Stations`, where the caller has them.
    """
    def flips(_: int, cv: Curve) -> tuple[np.ndarray, np.ndarray]:
        kk = np.flatnonzero(cv.orientation[:-1] * cv.orientation[1:] < 0)
        return kk, np.zeros(kk.size, dtype=int)

    c, k, _ = _events(curves, flips)
    out: list[list[SingularPoint]] = [[] for _ in curves]
    if c.size:
        st = Stations.of(curves) if stations is None else stations
        loc, arc = _locate(mech, targets, c, _segments(st, c, k),
                           events.augmented_determinant())
        _, J = task_residuals(mech, loc.q, targets.take(c))
        smin = np.linalg.svd(J, compute_uv=False)[:, -1]
        for e in range(c.size):
            out[c[e]].append(SingularPoint(q=wrap(loc.q[e], periodic), arc=float(arc[e]),
                                           sigma_min=float(smin[e])))
    return [tuple(x) for x in out]


def _residuals(mech: Mechanism, targets: TaskTargets, curves: list[Curve], st: Stations
               ) -> np.ndarray:
    """|f(q) - x| at every station of the curves (``st``), concatenated.

    The tracer's own where every curve kept them (the same residual at the same points),
    else evaluated.
    """
    kept = [cv.residuals for cv in curves if cv.residuals is not None]
    if len(kept) == len(curves):
        return np.concatenate(kept)
    e, _ = task_residuals(mech, st.points, targets.take(st.owner))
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
    st = Stations.of(curves)
    still = np.array([stationary_joints(cv) for cv in curves])  # (C, n)
    critical, turns = _critical(mech, targets, curves, st, still, periodic)
    singular = singular_points(mech, targets, curves, periodic, st)
    ranges = [joint_ranges(cv, critical[i], periodic) for i, cv in enumerate(curves)]
    every = inside_limits(st.points, lower, upper, periodic)
    runs = limit_runs(mech, targets, curves, critical, lower, upper, periodic, ranges, turns,
                      every, st)
    wrapped = wrap(st.points, periodic)
    wc = engine_worst_case(mech, wrapped, max_failures=max_failures)
    res = _residuals(mech, targets, curves, st)
    inside = np.asarray(every.all(axis=1))
    out = []
    for i, cv in enumerate(curves):
        sl = st.of_curve(i)
        points, worst = wrapped[sl], wc.worst[sl]
        best, within = curve_levels(mech, max_failures, worst, points, cv.arc,
                                    wc.worst_subset[sl], inside[sl])
        out.append(Component(
            points=points, arc=cv.arc.copy(), closed=cv.closed, reason=cv.reason,
            rho=np.abs(cv.tangents) if mech.column_scale is None else wc.rho1[sl],
            worst=worst, sigma_min=wc.sigma_min[sl], manipulability=wc.manipulability[sl],
            ranges=ranges[i], critical=critical[i],
            singular=singular[i], runs=runs[i], seeds=seeds[i],
            stationary=tuple(np.flatnonzero(still[i]).tolist()),
            residual=float(res[sl].max()),
            best_levels=best, best_levels_within=within))
    return out
