"""Points of interest between two stations of a traced curve, located to rounding.

Between stations p_k and p_(k+1) of a curve, the curve is parametrized by the chord: q(s)
is the corrector's point on the hyperplane through p_k + s d (d the unit chord, normal d),
s in [0, |p_(k+1) - p_k|], so that q(0) = p_k and q(end) = p_(k+1) exactly. A scalar g(q)
that changes sign over the segment has a zero there, found by regula falsi on s
(Anderson and Bjorck's variant: :func:`shrink`) from g at the two stations themselves,
vectorized over every event of every curve at once; a critical point's first position is
the zero of the slope of the cubic Hermite interpolant of its joint through the two
stations (values and slopes, :func:`hermite_zero`), about 0.6 fewer iterations per
point. Each new point's corrector starts from the bracket end nearer in s, moved along its
tangent onto the new hyperplane (:func:`predicted`): the steps of s shrink fast, so one
Newton step or none is left, where a start on the chord sits off the curve by the chord's
sag every time.

- a critical point of joint i: g = t_i, the i-th component of the unit tangent (rho_i = |t_i|
  on a one-dimensional manifold: joint i turns back there);
- a joint limit: g = the signed distance of joint j inside its limits;
- a singular point: g = det [J; t^T], which changes sign where J loses rank.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.core.invariant import InternalError
from fault_tolerance.manifolds.continuation import (
    CORRECTOR_TOL,
    MAX_CORRECTIONS,
    correct,
    tangents,
)
from fault_tolerance.manifolds.torus import limit_offset
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, compiled_task, target_rows, task_residuals

#: The first iterations of a critical point that take the Hermite cubic's zero
#: (:func:`hermite_zero`); later ones are regula falsi.
HERMITE_STEPS = 1
#: Regula falsi iterations at most.
MAX_ITERATIONS = 60
#: Stop when the bracket in s (joint units) is this narrow.
S_TOL = 1e-13
#: A bracket end's tangent must have at least this component along the chord to predict
#: from (else the corrector starts on the chord).
MIN_ALONG = 0.5


@dataclass(frozen=True, eq=False)
class Located:
    """Zeros of g on B segments.

    Attributes:
        q: (B, n) the located points (on the manifold to the corrector's tolerance).
        tangent: (B, n) the unit tangent there (oriented along the curve).
        value: (B,) |g| at the located point (the certificate).
        s: (B,) the position along the chord from the segment's first station.
        converged: (B,) the corrector converged at the located point.
    """

    q: np.ndarray
    tangent: np.ndarray
    value: np.ndarray
    s: np.ndarray
    converged: np.ndarray


Scalar = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""g(q (B, n), J (B, m, n), t (B, n), rows (B,)) -> (B,): the function whose zero is sought."""


def locate(
    mech: Mechanism,
    targets: TaskTargets,
    a: np.ndarray,
    b: np.ndarray,
    ta: np.ndarray,
    tb: np.ndarray,
    g: Scalar,
) -> Located:
    """The zero of g on each segment [a, b] (B, n) of a curve, tangents ``ta``, ``tb`` there.

    ``a`` and ``b`` are stations of the curve (on the manifold, their unit tangents
    oriented along it): g is evaluated there as it is, and must have opposite signs (or a
    zero) at a and b; ``targets`` has B rows.
    """
    task = compiled_task(mech)
    if task is not None and isinstance(g, Event):
        return _locate_compiled(task, targets, a, b, ta, tb, g)
    B = a.shape[0]
    chord = b - a
    length = np.linalg.norm(chord, axis=1)
    d = chord / np.where(length > 0, length, 1.0)[:, None]
    lo, hi = np.zeros(B), length.copy()
    ends = [a.copy(), ta.copy(), b.copy(), tb.copy()]  # the bracket's points and tangents
    g_lo, g_hi = _at_station(mech, targets, a, ta, g), _at_station(mech, targets, b, tb, g)
    pick_hi = np.abs(g_hi) < np.abs(g_lo)
    q, t = np.where(pick_hi[:, None], b, a), np.where(pick_hi[:, None], tb, ta)
    ok, gv, s = np.ones(B, dtype=bool), np.where(pick_hi, g_hi, g_lo), np.where(pick_hi, hi, lo)
    side = np.zeros(B, dtype=int)  # which end was replaced last (Anderson-Bjorck)
    joints = g.joints if isinstance(g, Event) and g.kind == 0 else None  # Hermite's
    active = (np.sign(g_lo) * np.sign(g_hi) < 0) & (hi - lo > S_TOL)
    for it in range(MAX_ITERATIONS):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        gl, gh = g_lo[idx], g_hi[idx]
        sm = np.clip((lo[idx] * gh - hi[idx] * gl) / (gh - gl), lo[idx], hi[idx])
        if joints is not None and it < HERMITE_STEPS:
            sm = _hermite_step(sm, idx, d, ends, lo, hi, joints)
        near = (sm - lo[idx] <= hi[idx] - sm)[:, None]
        start = predicted(a[idx], d[idx], sm, np.where(near, ends[0][idx], ends[2][idx]),
                          np.where(near, ends[1][idx], ends[3][idx]),
                          np.where(near[:, 0], lo[idx], hi[idx]))
        qm, tm, okm, gm = _at_rows(mech, targets, a, d, ta, g, idx, sm, start)
        q[idx], t[idx], ok[idx], gv[idx], s[idx] = qm, tm, okm, gm, sm
        left = np.sign(gm) == np.sign(gl)
        # the zero is in [sm, hi] where g(sm) has the sign of g(lo)
        li, ri = idx[left], idx[~left]
        g_hi[li] *= np.where(side[li] == 1, shrink(gm[left], gl[left]), 1.0)
        lo[li], g_lo[li], side[li] = sm[left], gm[left], 1
        ends[0][li], ends[1][li] = qm[left], tm[left]
        g_lo[ri] *= np.where(side[ri] == -1, shrink(gm[~left], gh[~left]), 1.0)
        hi[ri], g_hi[ri], side[ri] = sm[~left], gm[~left], -1
        ends[2][ri], ends[3][ri] = qm[~left], tm[~left]
        active[idx] = (gm != 0) & (hi[idx] - lo[idx] > S_TOL) & (np.abs(gm) > 1e-15)
    return Located(q=q, tangent=t, value=np.abs(gv), s=s, converged=ok)


def hermite_slope(c: np.ndarray, m0: np.ndarray, m1: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(B, A): the slope of a cubic Hermite interpolant is m0 + B u + A u^2 on u in [0, 1].

    ``c`` the secant slope (the values' difference over the interval), ``m0`` and ``m1``
    the slopes at its ends, all in the same parameter.
    """
    return 6.0 * c - 4.0 * m0 - 2.0 * m1, 3.0 * (m0 + m1) - 6.0 * c


def hermite_zero(lo: np.ndarray, hi: np.ndarray, q0: np.ndarray, q1: np.ndarray,
                 m0: np.ndarray, m1: np.ndarray) -> np.ndarray:
    """Where the cubic Hermite interpolant of one joint on [lo, hi] turns back: s (B,).

    The cubic takes the values q0, q1 and the slopes dq/ds m0, m1 at lo and hi; its slope
    is a quadratic in u = (s - lo) / (hi - lo) with the values m0 at 0 and m1 at 1, so of
    opposite signs it has exactly one zero in [0, 1], taken from the stable form of the
    quadratic formula. NaN where m0 and m1 do not have opposite signs.
    """
    with np.errstate(all="ignore"):
        Bq, A = hermite_slope((q1 - q0) / (hi - lo), m0, m1)
        r = np.sqrt(np.maximum(Bq * Bq - 4.0 * A * m0, 0.0))
        qq = -0.5 * (Bq + np.copysign(r, Bq))
        u1, u2 = qq / A, m0 / qq
        u = np.where((u2 >= 0.0) & (u2 <= 1.0), u2, u1)
        u = np.where((u >= 0.0) & (u <= 1.0) & (m0 * m1 < 0.0), u, np.nan)
        return lo + u * (hi - lo)


def _hermite_step(sm: np.ndarray, idx: np.ndarray, d: np.ndarray, ends: list[np.ndarray],
                  lo: np.ndarray, hi: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """The next chord position of critical-point rows ``idx``: :func:`hermite_zero`.

    The bracket ends are points of the curve with their unit tangents t, so the slopes in
    the chord's parameter are t_j / (d . t); where an end's tangent runs within 60 degrees of
    the hyperplane (|d . t| < :data:`MIN_ALONG`) or the zero is not found, the regula falsi
    position ``sm`` stays.
    """
    j = joints[idx]
    rows = np.arange(idx.size)
    t0, t1 = ends[1][idx], ends[3][idx]
    a0 = np.einsum("bi,bi->b", d[idx], t0)
    a1 = np.einsum("bi,bi->b", d[idx], t1)
    ok = (np.abs(a0) >= MIN_ALONG) & (np.abs(a1) >= MIN_ALONG)
    with np.errstate(all="ignore"):
        s = hermite_zero(lo[idx], hi[idx], ends[0][idx, j], ends[2][idx, j],
                         t0[rows, j] / a0, t1[rows, j] / a1)
    return np.where(ok & np.isfinite(s), s, sm)


def shrink(g_new: np.ndarray, g_old: np.ndarray) -> np.ndarray:
    """Anderson and Bjorck's factor for the kept end's g when the same end moves twice.

    1 - g_new / g_old (g_old the value at the end g_new replaces: same sign), or 1/2
    where that is not positive; the Illinois variant takes 1/2 always. Order about 1.7
    against Illinois' 1.44 (N. Anderson and A. Bjorck, "A new high order method of regula
    falsi type for computing a root of an equation", BIT 13, 1973).
    """
    with np.errstate(all="ignore"):  # a tiny g_old: m = -inf, then 1/2
        m = 1.0 - g_new / g_old
    return np.where(m > 0, m, 0.5)


def _at_station(mech: Mechanism, targets: TaskTargets, q: np.ndarray, t: np.ndarray,
                g: Scalar) -> np.ndarray:
    """G (B,) at stations q (B, n) with their tangents t (J(q) only where g reads it)."""
    B, n = q.shape
    if isinstance(g, Event) and g.kind != 1:
        J = np.zeros((B, n - 1, n))
    else:
        _, J = task_residuals(mech, q, targets)
    return g(q, J, t, np.arange(B))


def _at_rows(
    mech: Mechanism, targets: TaskTargets, a: np.ndarray, d: np.ndarray, ta: np.ndarray,
    g: Scalar, idx: np.ndarray, s: np.ndarray, start: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The corrected point, tangent, convergence and g at chord position s of rows idx.

    The corrector starts from ``start`` (B, n) on the hyperplane through a + s d.
    """
    anchor = a[idx] + s[:, None] * d[idx]
    q, J, ok, _, _ = correct(mech, targets.take(idx), start, d[idx], anchor)
    t, _ = tangents(J, ta[idx])
    return q, t, ok, g(q, J, t, idx)


def at_rows(mech: Mechanism, targets: TaskTargets, a: np.ndarray, d: np.ndarray,
            ta: np.ndarray, g: Scalar, s: np.ndarray, start: np.ndarray
            ) -> tuple[np.ndarray, ...]:
    """(q, t, converged, g) (B, n), (B, n), (B,), (B,) at chord position s of B segments.

    Segment b starts at a[b] (tangent ``ta[b]``) along the unit chord d[b]; the corrector
    starts from ``start`` on the hyperplane through a + s d (:func:`predicted`), and the
    tangent is oriented like ``ta``. ``targets`` has B rows.
    """
    return _at_rows(mech, targets, a, d, ta, g, np.arange(a.shape[0]), s, start)


def predicted(a: np.ndarray, d: np.ndarray, s: np.ndarray, qe: np.ndarray, te: np.ndarray,
              se: np.ndarray) -> np.ndarray:
    """The corrector's start (B, n) on the hyperplane through a + s d (normal d, unit).

    From the corrected point ``qe`` (B, n) at chord position ``se`` (B,) along its unit
    tangent ``te`` (B, n) to the hyperplane, then projected onto it exactly; the chord's
    point a + s d where the tangent runs within 60 degrees of the hyperplane
    (|d . te| < :data:`MIN_ALONG`). The corrected point does not depend on the start
    beyond the corrector's tolerance; its Newton steps do.
    """
    anchor = a + s[:, None] * d
    along = np.einsum("bi,bi->b", d, te)
    ok = np.abs(along) >= MIN_ALONG
    step = np.where(ok, (s - se) / np.where(ok, along, 1.0), 0.0)
    x = qe + step[:, None] * te
    x -= np.einsum("bi,bi->b", d, x - anchor)[:, None] * d
    return np.where(ok[:, None], x, anchor)


@dataclass(frozen=True, eq=False)
class Event:
    """A :data:`Scalar` that the compiled locator knows by number.

    Attributes:
        kind: 0 the tangent's component of joint ``joints[row]``; 1 det [J; t^T]; 2 the
            signed distance of joint ``joints[row]`` inside its limits.
        joints: (B,) the joint of each row (kinds 0 and 2).
        lower: (n,) lower limits (kind 2), rad or m.
        upper: (n,) upper limits (kind 2).
        periodic: (n,) the coordinates on the circle (kind 2).
    """

    kind: int
    joints: np.ndarray
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    periodic: np.ndarray | None = None

    def __call__(self, q: np.ndarray, J: np.ndarray, t: np.ndarray,
                 rows: np.ndarray) -> np.ndarray:
        """G (B,) at q (B, n), J (B, m, n), t (B, n) of the events ``rows`` (B,)."""
        if self.kind == 0:
            return t[np.arange(t.shape[0]), self.joints[rows]]
        if self.kind == 1:
            return np.linalg.det(np.concatenate([J, t[:, None, :]], axis=1))
        if self.lower is None or self.upper is None or self.periodic is None:
            raise InternalError("a limit event without its limits")
        off = limit_offset(q, self.lower, self.upper, self.periodic)
        return off[np.arange(q.shape[0]), self.joints[rows]]


def tangent_component(joints: np.ndarray) -> Event:
    """G = t_j for joint ``joints[row]`` (a critical point of that joint)."""
    return Event(0, np.asarray(joints, dtype=np.int64))


def augmented_determinant() -> Event:
    """G = det [J; t^T] (zero where J loses rank)."""
    return Event(1, np.zeros(0, dtype=np.int64))


def limit_distance(joints: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   periodic: np.ndarray) -> Event:
    """G = the signed distance of joint ``joints[row]`` inside its limits (``limit_offset``)."""
    return Event(2, np.asarray(joints, dtype=np.int64), lower, upper, periodic)


def _locate_compiled(task: tuple, targets: TaskTargets, a: np.ndarray, b: np.ndarray,
                     ta: np.ndarray, tb: np.ndarray, g: Event) -> Located:
    """:func:`locate` by the compiled locator, event by event."""
    B, n = a.shape
    joints = g.joints if g.kind != 1 else np.zeros(B, dtype=np.int64)
    lower = np.zeros(n) if g.lower is None else g.lower
    upper = np.zeros(n) if g.upper is None else g.upper
    periodic = np.zeros(n, dtype=bool) if g.periodic is None else g.periodic
    out = (np.empty((B, n)), np.empty((B, n)), np.empty(B), np.empty(B),
           np.empty(B, dtype=bool))
    if B:
        compiled.event_kernels().locate_batch(
            task, *target_rows(targets, B), compiled._arg(a), compiled._arg(b),
            compiled._arg(ta), compiled._arg(tb), int(g.kind), compiled._arg(joints, np.int64),
            compiled._arg(lower), compiled._arg(upper), compiled._arg(periodic, np.bool_),
            _SETTINGS, *out)
    return Located(q=out[0], tangent=out[1], value=out[2], s=out[3], converged=out[4])


#: The constants of the compiled locator, in the order of
#: :func:`fault_tolerance.batch.numba_events.locate_batch`.
_SETTINGS = (CORRECTOR_TOL, float(MAX_CORRECTIONS), float(MAX_ITERATIONS), S_TOL,
             MIN_ALONG, float(HERMITE_STEPS))
