"""The most fault-tolerant configuration along a traced one-dimensional self-motion.

The worst-case rho for f failures varies along a component; its stations sample it at the
trace's resolution. :func:`best_along` takes the best stations (inside the limits, above a
dexterity floor if one is given) and refines each by golden-section search on the arc
around it (the curve between two stations is parametrized as in
:mod:`fault_tolerance.manifolds.events`: corrector points on hyperplanes along the chord),
so the maximum is located to rounding rather than to the station spacing. It is the same
objective ``search --pose`` maximizes at one task point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.manifolds.result import Component
from fault_tolerance.manifolds.torus import inside_limits
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import angle_difference

#: Stations refined per component (the best ones, at least this far apart in arc).
CANDIDATES, SPACING = 4, 0.5
#: Golden-section iterations (the bracket shrinks by 0.618 each).
ITERATIONS = 40


@dataclass(frozen=True, eq=False)
class Best:
    """The best worst-case rho along a component.

    Attributes:
        value: the worst-case rho for f failures there.
        q: (n,) the configuration (continuous coordinates of the component's stations).
        manipulability: w(J) there.
        station: the station it was refined from.
    """

    value: float
    q: np.ndarray
    manipulability: float
    station: int


def _point(mech: Mechanism, target: TaskTargets, a: np.ndarray, d: np.ndarray,
           s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, ok) at chord positions s along directions d from points a (B rows)."""
    q, _, ok, _, _ = correct(mech, target.take(np.zeros(len(s), dtype=int)),
                             a + s[:, None] * d, d)
    return q, ok


def best_along(
    mech: Mechanism, target: TaskTargets, comp: Component, f: int = 1,
    lower: np.ndarray | None = None, upper: np.ndarray | None = None,
    periodic: np.ndarray | None = None, min_manipulability: float = 0.0,
    near: np.ndarray | None = None,
) -> Best | None:
    """The refined maximum of the worst-case rho_f along a traced component (r = 1).

    Args:
        mech: the mechanism.
        target: the component's target (one row).
        comp: a traced component (``comp.arc`` finite).
        f: number of failures.
        lower: (n,) lower joint limits the configuration must respect (None: none).
        upper: (n,) upper joint limits.
        periodic: (n,) the joints on the circle (for the limits and the chord).
        min_manipulability: a dexterity floor on w(J) (0: none).
        near: refine from the station nearest this configuration (n,) instead of the best
            stations: the local maximum next to a given configuration.

    Returns:
        The :class:`Best`, or None when no station is admissible.
    """
    periodic = np.ones(comp.points.shape[1], dtype=bool) if periodic is None else periodic
    picks = _stations(comp, f, lower, upper, periodic, min_manipulability, near)
    if not picks:
        return None
    P = comp.points
    K = P.shape[0]
    a = P[[max(k - 1, 0) for k in picks]]  # stations are wrapped: chords the short way round
    d = angle_difference(P[[min(k + 1, K - 1) for k in picks]], a, periodic)
    length = np.linalg.norm(d, axis=1)
    d = d / np.where(length > 0, length, 1.0)[:, None]

    def value_rows(rows: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(admissible worst-case rho or -1, q) at chord positions s of brackets rows."""
        q, good = _point(mech, target, a[rows], d[rows], s)
        wc = worst_case(mech, q, max_failures=f)
        v = np.nan_to_num(wc.worst[:, f - 1], nan=-1.0)
        adm = good & (wc.manipulability >= min_manipulability)
        if lower is not None and upper is not None:
            adm &= inside_limits(q, lower, upper, periodic).all(axis=1)
        return np.where(adm, v, -1.0), q

    best_v, best_q = _golden(value_rows, length)
    i = int(np.argmax(best_v))
    k = picks[i]
    station = float(np.nan_to_num(comp.worst[k, f - 1], nan=-1.0))
    q = best_q[i] if best_v[i] >= station else P[k]  # never below its station
    wc = worst_case(mech, q[None], max_failures=f)
    return Best(float(max(best_v[i], station)), q.copy(), float(wc.manipulability[0]), k)


def _stations(comp: Component, f: int, lower: np.ndarray | None, upper: np.ndarray | None,
              periodic: np.ndarray, min_manipulability: float,
              near: np.ndarray | None) -> list[int]:
    """The stations to refine: the best admissible ones, SPACING apart in arc.

    With ``near``: only the station nearest that configuration.
    """
    P = comp.points
    val = np.nan_to_num(comp.worst[:, f - 1], nan=-1.0)
    ok = comp.manipulability >= min_manipulability
    if lower is not None and upper is not None:
        ok &= inside_limits(P, lower, upper, periodic).all(axis=1)
    if not ok.any():
        return []
    if near is not None:
        return [int(np.argmin(np.linalg.norm(angle_difference(P, near, periodic), axis=1)))]
    picks: list[int] = []
    for k in np.argsort(-np.where(ok, val, -np.inf)):
        if not ok[k] or len(picks) == CANDIDATES:
            break
        if all(abs(comp.arc[k] - comp.arc[p]) >= SPACING for p in picks):
            picks.append(int(k))
    return picks


def _golden(value_rows, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The best admissible (value, q) of each bracket [0, length] of ``value_rows``.

    A coarse look first (the objective may stop at a limit or the floor inside the
    bracket), then golden-section search around the best admissible point; the best
    admissible evaluation is kept (a maximum on a limit is approached from inside).
    """
    B = length.size
    grid = np.linspace(0.0, 1.0, 17)
    fv, qv = value_rows(np.repeat(np.arange(B), grid.size), (length[:, None] * grid).ravel())
    fv, qv = fv.reshape(B, -1), qv.reshape(B, grid.size, -1)
    i = np.argmax(fv, axis=1)
    best_v, best_q = fv[np.arange(B), i], qv[np.arange(B), i]
    step = length / (grid.size - 1)
    x0, x3 = np.maximum(i * step - step, 0.0), np.minimum(i * step + step, length)
    g = 0.5 * (np.sqrt(5.0) - 1.0)
    x1, x2 = x3 - g * (x3 - x0), x0 + g * (x3 - x0)
    rows = np.arange(B)
    (f1, q1), (f2, q2) = value_rows(rows, x1), value_rows(rows, x2)
    for fx, qx in ((f1, q1), (f2, q2)):
        up = fx > best_v
        best_v, best_q = np.where(up, fx, best_v), np.where(up[:, None], qx, best_q)
    for _ in range(ITERATIONS):
        left = f1 > f2  # the maximum is in [x0, x2]
        x3, x0 = np.where(left, x2, x3), np.where(left, x0, x1)
        nx1 = np.where(left, x3 - g * (x3 - x0), x2)
        nx2 = np.where(left, x1, x0 + g * (x3 - x0))
        fn, qn = value_rows(rows, np.where(left, nx1, nx2))
        up = fn > best_v
        best_v, best_q = np.where(up, fn, best_v), np.where(up[:, None], qn, best_q)
        f1, f2 = np.where(left, fn, f2), np.where(left, f1, fn)
        x1, x2 = nx1, nx2
    return best_v, best_q
