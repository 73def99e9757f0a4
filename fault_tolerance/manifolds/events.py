"""Points of interest between two stations of a traced curve, located to rounding.

Between stations p_k and p_(k+1) of a curve, the curve is parametrized by the chord: q(s)
is the corrector's point on the hyperplane through p_k + s d (d the unit chord, normal d),
s in [0, |p_(k+1) - p_k|], so that q(0) = p_k and q(end) = p_(k+1) exactly. A scalar g(q)
that changes sign over the segment has a zero there, found by the Illinois variant of
regula falsi on s, vectorized over every event of every curve at once:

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
from fault_tolerance.robot.task import TaskTargets, compiled_task, target_rows

#: Illinois iterations at most.
MAX_ITERATIONS = 60
#: Stop when the bracket in s (joint units) is this narrow.
S_TOL = 1e-13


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
    g: Scalar,
) -> Located:
    """The zero of g on each segment [a, b] (B, n) of a curve, with tangent ``ta`` at a.

    ``g`` must have opposite signs (or a zero) at a and b; ``targets`` has B rows.
    """
    task = compiled_task(mech)
    if task is not None and isinstance(g, Event):
        return _locate_compiled(task, targets, a, b, ta, g)
    B = a.shape[0]
    rows = np.arange(B)
    chord = b - a
    length = np.linalg.norm(chord, axis=1)
    d = chord / np.where(length > 0, length, 1.0)[:, None]

    def at(s: np.ndarray) -> tuple[np.ndarray, ...]:
        qp = a + s[:, None] * d
        q, J, ok, _, _ = correct(mech, targets, qp, d)
        t, _ = tangents(J, ta)
        return q, t, ok, g(q, J, t, rows)

    lo, hi = np.zeros(B), length.copy()
    q_lo, t_lo, ok_lo, g_lo = at(lo)
    q_hi, t_hi, ok_hi, g_hi = at(hi)
    q, t, ok, gv, s = q_lo.copy(), t_lo.copy(), ok_lo.copy(), g_lo.copy(), lo.copy()
    pick_hi = np.abs(g_hi) < np.abs(g_lo)
    q[pick_hi], t[pick_hi], ok[pick_hi], gv[pick_hi], s[pick_hi] = \
        q_hi[pick_hi], t_hi[pick_hi], ok_hi[pick_hi], g_hi[pick_hi], hi[pick_hi]
    side = np.zeros(B, dtype=int)  # which end was kept twice (Illinois)
    active = (np.sign(g_lo) * np.sign(g_hi) < 0) & (hi - lo > S_TOL)
    for _ in range(MAX_ITERATIONS):
        idx = np.flatnonzero(active)
        if not idx.size:
            break
        gl, gh = g_lo[idx], g_hi[idx]
        sm = (lo[idx] * gh - hi[idx] * gl) / (gh - gl)
        sm = np.clip(sm, lo[idx], hi[idx])
        qm, tm, okm, gm = _at_rows(mech, targets, a, d, ta, g, idx, sm)
        q[idx], t[idx], ok[idx], gv[idx], s[idx] = qm, tm, okm, gm, sm
        left = np.sign(gm) == np.sign(gl)
        # the zero is in [sm, hi] where g(sm) has the sign of g(lo)
        li, ri = idx[left], idx[~left]
        lo[li], g_lo[li] = sm[left], gm[left]
        g_hi[li] = np.where(side[li] == 1, 0.5 * g_hi[li], g_hi[li])
        side[li] = 1
        hi[ri], g_hi[ri] = sm[~left], gm[~left]
        g_lo[ri] = np.where(side[ri] == -1, 0.5 * g_lo[ri], g_lo[ri])
        side[ri] = -1
        active[idx] = (gm != 0) & (hi[idx] - lo[idx] > S_TOL) & (np.abs(gm) > 1e-15)
    return Located(q=q, tangent=t, value=np.abs(gv), s=s, converged=ok)


def _at_rows(
    mech: Mechanism, targets: TaskTargets, a: np.ndarray, d: np.ndarray, ta: np.ndarray,
    g: Scalar, idx: np.ndarray, s: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """The corrected point, tangent, convergence and g at chord position s of rows idx."""
    qp = a[idx] + s[:, None] * d[idx]
    q, J, ok, _, _ = correct(mech, targets.take(idx), qp, d[idx])
    t, _ = tangents(J, ta[idx])
    return q, t, ok, g(q, J, t, idx)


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
                     ta: np.ndarray, g: Event) -> Located:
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
            compiled._arg(ta), int(g.kind), compiled._arg(joints, np.int64),
            compiled._arg(lower), compiled._arg(upper), compiled._arg(periodic, np.bool_),
            _SETTINGS, *out)
    return Located(q=out[0], tangent=out[1], value=out[2], s=out[3], converged=out[4])


#: The constants of the compiled locator, in the order of
#: :func:`fault_tolerance.batch.numba_events.locate_batch`.
_SETTINGS = (CORRECTOR_TOL, float(MAX_CORRECTIONS), float(MAX_ITERATIONS), S_TOL)
