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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from fault_tolerance.manifolds.continuation import correct
from fault_tolerance.manifolds.result import Component, SelfMotion
from fault_tolerance.manifolds.torus import inside_limits, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_targets
from fault_tolerance.robot.worst_case import engine_worst_case
from fault_tolerance.sampling.box import angle_difference

#: Stations refined per component (local maxima of the stations' values first, then the
#: best others, at least this far apart in arc). Stop 37's audit: the 4 best stations alone
#: missed a sharp peak between two stations of a lower local maximum (a unit planar 3R cell
#: 0.5314 against 0.5773); the 4 best local maxima find it, at the same cost (8 candidates
#: cost a Panda per-point map ~12 % more CPU and changed none of its 172 cells).
CANDIDATES, SPACING = 4, 0.5
#: Golden-section iterations (the bracket shrinks by 0.618 each).
ITERATIONS = 40
#: Refined maxima of one component within this of its best are ties (a symmetric arm's
#: component holds several equal maxima): the smallest configuration is taken (wrapped,
#: rounded to 1e-6, lexicographic), so that the choice does not depend on which stations
#: the trace happened to place nearest each.
TIE = 1e-12


class Along(Protocol):
    """What the search reads of a component: its stations and their values.

    A :class:`~fault_tolerance.manifolds.result.Component` is one; so is any object with
    ``points`` (K, n) wrapped stations, ``arc`` (K,), ``worst`` (K, f) worst-case rho per f
    and ``manipulability`` (K,) w(J) there.
    """

    @property
    def points(self) -> np.ndarray:
        """(K, n) the stations, wrapped."""

    @property
    def arc(self) -> np.ndarray:
        """(K,) arc length of each station (joint units)."""

    @property
    def worst(self) -> np.ndarray:
        """(K, f) worst-case rho per number of failures at each station."""

    @property
    def manipulability(self) -> np.ndarray:
        """(K,) w(J) at each station."""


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


def _point(mech: Mechanism, targets: TaskTargets, a: np.ndarray, d: np.ndarray,
           s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(q, ok) at chord positions s along directions d from points a (row b: target b)."""
    q, _, ok, _, _ = correct(mech, targets, a + s[:, None] * d, d)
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
    return best_along_many(mech, target, [comp], np.zeros(1, dtype=int), f, lower, upper,
                           periodic, min_manipulability, near)[0]


def best_along_many(
    mech: Mechanism, targets: TaskTargets, comps: Sequence[Along], owner: np.ndarray,
    f: int = 1, lower: np.ndarray | None = None, upper: np.ndarray | None = None,
    periodic: np.ndarray | None = None, min_manipulability: float = 0.0,
    near: np.ndarray | None = None,
) -> list[Best | None]:
    """:func:`best_along` of many components at once (one golden-section search for all).

    Component c lies on the self-motion of target ``owner[c]`` (a row of ``targets``);
    the other arguments are those of :func:`best_along`, shared by every component.
    Returns one :class:`Best` (or None) per component.
    """
    if not comps:
        return []
    n = comps[0].points.shape[1]
    periodic = np.ones(n, dtype=bool) if periodic is None else periodic
    which, picks = [], []
    for c, comp in enumerate(comps):
        mine = _stations(comp, f, lower, upper, periodic, min_manipulability, near)
        which += [c] * len(mine)
        picks += mine
    out: list[Best | None] = [None] * len(comps)
    if not picks:
        return out
    which_a = np.array(which)
    a, d, length = _chords(comps, which_a, np.array(picks), periodic)
    rows_target = targets.take(np.asarray(owner, dtype=int)[which_a])

    def value_rows(rows: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(admissible worst-case rho or -1, q) at chord positions s of brackets rows."""
        q, good = _point(mech, rows_target.take(rows), a[rows], d[rows], s)
        wc = engine_worst_case(mech, q, max_failures=f)
        v = np.nan_to_num(wc.worst[:, f - 1], nan=-1.0)
        adm = good & (wc.manipulability >= min_manipulability)
        if lower is not None and upper is not None:
            adm &= inside_limits(q, lower, upper, periodic).all(axis=1)
        return np.where(adm, v, -1.0), q

    best_v, best_q = _golden(value_rows, length)
    return _choose(mech, comps, which_a, picks, best_v, best_q, f, out, periodic)


def refined_bests(mech: Mechanism, motions: Sequence[SelfMotion], f: int = 1,
                  within_limits: bool = True) -> list[tuple[int, Best] | None]:
    """Per target, the refined most fault-tolerant configuration of its self-motion (r = 1).

    The component whose refined maximum of the worst-case rho_f (:func:`best_along`; inside
    the joint limits of the self-motion's runs with ``within_limits``) is the largest, as
    (component index, :class:`Best`); None for a target without an admissible station.
    Every component of every target in one golden-section search.
    """
    comps = [c for sm in motions for c in sm.components]
    owner = np.array([b for b, sm in enumerate(motions) for _ in sm.components], dtype=int)
    out: list[tuple[int, Best] | None] = [None] * len(motions)
    if not comps:
        return out
    first = motions[0]
    lim = (first.lower, first.upper) if within_limits else (None, None)
    bests = best_along_many(mech, task_targets(mech, np.array([sm.target for sm in motions])),
                            comps, owner, f, lim[0], lim[1], first.periodic)
    index = [i for sm in motions for i in range(len(sm.components))]
    for c, b in enumerate(owner.tolist()):
        best = bests[c]
        if best is not None and (out[b] is None or best.value > out[b][1].value):
            out[b] = (index[c], best)
    return out


def _chords(comps: Sequence[Along], which: np.ndarray, picks: np.ndarray,
            periodic: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(start a, unit direction d, length) of the chord around each picked station."""
    a, b = [], []
    for c, k in zip(which, picks):
        P = comps[c].points
        a.append(P[max(k - 1, 0)])  # stations are wrapped: chords the short way round
        b.append(P[min(k + 1, P.shape[0] - 1)])
    A = np.array(a)
    d = angle_difference(np.array(b), A, periodic)
    length = np.linalg.norm(d, axis=1)
    return A, d / np.where(length > 0, length, 1.0)[:, None], length


def _choose(mech: Mechanism, comps: Sequence[Along], which: np.ndarray, picks: list[int],
            best_v: np.ndarray, best_q: np.ndarray, f: int, out: list[Best | None],
            periodic: np.ndarray) -> list[Best | None]:
    """The best refined pick of each component (never below its station; ties: :data:`TIE`)."""
    qs, meta = [], []
    for c in np.unique(which):
        rows = np.flatnonzero(which == c)
        tied = rows[best_v[rows] >= best_v[rows].max() - TIE]
        i = min(tied.tolist(), key=lambda r: np.round(wrap(best_q[r], periodic), 6).tolist())
        k = picks[i]
        station = float(np.nan_to_num(comps[c].worst[k, f - 1], nan=-1.0))
        q = best_q[i] if best_v[i] >= station else comps[c].points[k]
        qs.append(q)
        meta.append((int(c), float(max(best_v[i], station)), k))
    w = engine_worst_case(mech, np.array(qs), max_failures=f).manipulability
    for (c, value, k), q, wq in zip(meta, qs, w):
        out[c] = Best(value, np.array(q, dtype=float), float(wq), k)
    return out


def _stations(comp: Along, f: int, lower: np.ndarray | None, upper: np.ndarray | None,
              periodic: np.ndarray, min_manipulability: float,
              near: np.ndarray | None) -> list[int]:
    """The stations to refine: admissible local maxima, then the best others, SPACING apart.

    Each chord spans a pick's two neighbours, so a peak between two stations is bracketed
    when one of them is a local maximum of the stations' values.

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
    adm = np.where(ok, val, -np.inf)
    edge = np.full(1, -np.inf)
    if getattr(comp, "closed", False) and adm.size > 2:  # the last station is the first
        ring = adm[:-1]
        peak = np.append(ok[:-1] & (ring >= np.roll(ring, 1)) & (ring >= np.roll(ring, -1)),
                         False)
    else:
        peak = ok & (adm >= np.concatenate([edge, adm[:-1]])) & (
            adm >= np.concatenate([adm[1:], edge]))
    order = np.lexsort((-adm, ~peak))  # the local maxima first, each group best first
    picks: list[int] = []
    for k in order:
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
