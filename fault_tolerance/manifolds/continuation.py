"""One-dimensional self-motion manifolds (r = 1) by predictor-corrector continuation.

For a task with m = n - 1 coordinates, the configurations reaching a regular target form
closed curves on the torus of the revolute joints. Their tangent is the null vector of
the task Jacobian J, and rho_i = |t_i| for the unit tangent t (rho_i^2 is the diagonal of
P_N = t t^T), so the zeros of t_i are where joint i turns back: the critical points.

Many curves are traced at once, vectorized over curves (each with its own step):

- predictor: q_p = q + h t;
- corrector: Newton on the square system [f(q) - x; t^T (q - q_p)] = 0 (pseudo-arclength),
  with the Jacobian at each iterate, to a residual of :data:`CORRECTOR_TOL`;
- tangent: y solves [J; t_old^T] y = e_n (so t_old^T y = 1: the orientation is carried by
  continuity without a sign test), t = y / |y|; the sign of det [J; t^T] is recorded at
  every station: it changes only across a point where J loses rank (a bifurcation), which
  is reported instead of being stepped over silently;
- step control: a step is taken only if the corrector converges in at most
  :data:`MAX_CORRECTIONS` iterations, its first correction is at most a fraction of h, it
  contracts, and the tangent turns by at most :data:`MAX_TURN`; the next step grows or
  shrinks with how easy this one was (Allgower and Georg, Numerical Continuation Methods,
  1990, ch. 6);
- closure: the curve is closed when it crosses the hyperplane through its start normal to
  its start tangent, going the same way, and the corrector on that section lands on the
  start itself (to :data:`CLOSURE_TOL`, wider at an ill-conditioned start), a test on the
  torus that needs no distance guess.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.batch.sigma_min import all_above
from fault_tolerance.manifolds.torus import difference
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import (
    TaskTargets,
    compiled_residuals,
    compiled_task,
    target_rows,
    task_residuals,
)

#: Residual norm (metres and radians) every traced point satisfies.
CORRECTOR_TOL = 1e-12
#: Newton iterations of a corrector before the step is refused.
MAX_CORRECTIONS = 6
#: Largest turn of the tangent in one step (rad).
MAX_TURN = 0.3
#: The turn of the tangent a step aims at, as a fraction of MAX_TURN (the next step grows
#: or shrinks by how far this one's turn was from it).
STEP_TURN = 0.7
#: Largest first correction relative to the step.
MAX_FIRST_CORRECTION = 0.3
#: Default largest step (joint units: rad, m).
DEFAULT_STEP = 0.25
#: Smallest step before a curve is given up as stuck (a singular point).
MIN_STEP = 1e-7
#: A step over which det [J; t^T] changes sign is refused (the curve would jump to a nearby
#: branch) until the step is this fraction of the largest: then the change is a singular
#: point on the curve, crossed and reported.
FLIP_STEP = 1e-4
#: Distance (joint units) within which a section crossing confirms closure.
CLOSURE_TOL = 1e-8
#: ... widened at an ill-conditioned start to this many times the corrector's joint-space
#: accuracy there, CORRECTOR_TOL / sigma_min(J) (a near-singular iiwa14 pose, sigma_min
#: ~3e-6: the start and its corrected copy 1e-8 to 1e-7 apart, so its curves went round
#: 2, 8 or 25 times before closing by chance, or not at all): :func:`closure_tolerances`.
CLOSURE_MARGIN = 10.0
#: Arc length (joint units) after which an unclosed curve stops.
MAX_LENGTH = 200.0


@dataclass(frozen=True, eq=False)
class Curve:
    """One traced curve (points in joint units, revolute joints not wrapped).

    Attributes:
        points: (K, n) stations along the curve, continuous (unwrapped) coordinates.
        tangents: (K, n) unit tangents (oriented along the direction of travel).
        arc: (K,) arc length of each station from the start (joint units).
        orientation: (K,) sign of det [J; t^T] at each station.
        closed: the curve returned to its start (then the last station is the start).
        reason: why tracing stopped: ``"closed"``, ``"length"`` (MAX_LENGTH reached),
            ``"stuck"`` (the step fell below MIN_STEP: a singular point), ``"steps"``.
        rejected: steps refused and retried with a smaller h.
        residuals: (K,) |f(q) - x| at each station, where the tracer kept them (the
            compiled one: the corrector's last residual), else None.
    """

    points: np.ndarray
    tangents: np.ndarray
    arc: np.ndarray
    orientation: np.ndarray
    closed: bool
    reason: str
    rejected: int
    residuals: np.ndarray | None = None

    @property
    def length(self) -> float:
        """Arc length in joint space (rad, m)."""
        return float(self.arc[-1]) if self.arc.size else 0.0


def correct(
    mech: Mechanism,
    targets: TaskTargets,
    qp: np.ndarray,
    normal: np.ndarray,
    anchor: np.ndarray | None = None,
    tol: float = CORRECTOR_TOL,
    iterations: int = MAX_CORRECTIONS,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Newton on [f(q) - x; normal^T (q - anchor)] = 0 from q_p, batched over B rows.

    Args:
        mech: the mechanism (r = 1 on its task).
        targets: B targets (one per row).
        qp: (B, n) starting points.
        normal: (B, n) normals of the section hyperplanes.
        anchor: (B, n) points on the hyperplanes (default ``qp``).
        tol: residual norm to reach.
        iterations: Newton iterations allowed.

    Returns:
        (q (B, n), J (B, m, n) at q, converged (B,), first correction (B,), contraction
        (B,): the ratio of the second to the first correction, 0 if one was enough).

    Compiled row by row (:func:`fault_tolerance.batch.numba_trace.correct1`) when the
    engine is (:func:`fault_tolerance.robot.task.compiled_task`); the same iteration.
    """
    task = compiled_task(mech)
    if task is not None:
        return _correct_compiled(task, targets, qp, normal, anchor, tol, iterations)
    q = np.array(qp, dtype=float, copy=True)
    anchor = q.copy() if anchor is None else anchor
    B, n = q.shape
    first = np.zeros(B)
    second = np.zeros(B)
    converged = np.zeros(B, dtype=bool)
    J = np.zeros((B, n - 1, n))
    active = np.arange(B)
    for k in range(iterations + 1):
        e, Ja = task_residuals(mech, q[active], targets.take(active))
        J[active] = Ja
        plane = np.einsum("bi,bi->b", normal[active], q[active] - anchor[active])
        done = (np.linalg.norm(e, axis=1) <= tol) & (np.abs(plane) <= tol)
        converged[active[done]] = True
        active, e, Ja, plane = active[~done], e[~done], Ja[~done], plane[~done]
        if not active.size or k == iterations:
            break
        A = np.concatenate([Ja, normal[active, None, :]], axis=1)
        rhs = -np.concatenate([e, plane[:, None]], axis=1)
        try:
            dq = np.linalg.solve(A, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            dq = _lstsq(A, rhs)
        size = np.linalg.norm(dq, axis=1)
        if k == 0:
            first[active] = size
        elif k == 1:
            second[active] = size
        q[active] += dq
    with np.errstate(invalid="ignore", divide="ignore"):
        contraction = np.where(first > 0, second / np.where(first > 0, first, 1.0), 0.0)
    return q, J, converged, first, contraction


def _correct_compiled(task: tuple, targets: TaskTargets, qp: np.ndarray, normal: np.ndarray,
                      anchor: np.ndarray | None, tol: float, iterations: int
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`correct` by the compiled corrector."""
    qp = compiled._arg(qp)
    B, n = qp.shape
    out = (np.empty((B, n)), np.empty((B, task[3].shape[0], n)), np.empty(B, dtype=bool),
           np.empty(B), np.empty(B))
    if B:
        compiled.trace_kernels()[0].correct_batch(
            task, *target_rows(targets, B), qp, compiled._arg(normal),
            qp.copy() if anchor is None else compiled._arg(anchor), float(tol),
            int(iterations), *out)
    return out


def _lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares solutions of a (B, n, n) stack that contains singular members."""
    return np.stack([np.linalg.lstsq(a, v, rcond=None)[0] for a, v in zip(A, b)])


def tangents(J: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit null vectors of (B, n - 1, n) Jacobians oriented like ``reference`` (B, n).

    Returns:
        (t (B, n), sign of det [J; t^T] (B,)). Where J has lost rank, t is the least-squares
        solution (a direction in the larger null space) and the sign may be 0.
    """
    B, _m, n = J.shape
    task = _engine_task(B, n)
    if task is not None:
        t, sign = np.empty((B, n)), np.empty(B)
        compiled.trace_kernels()[0].tangents_batch(task, compiled._arg(J),
                                                   compiled._arg(reference), t, sign)
        return t, sign
    A = np.concatenate([J, reference[:, None, :]], axis=1)
    rhs = np.zeros((B, n))
    rhs[:, -1] = 1.0
    # det [J; t^T] has the sign of det [J; reference^T]: reference = (reference . t) t + J^T c
    # with reference . t = 1 / |y| > 0
    sign = np.sign(np.linalg.det(A))
    try:
        y = np.linalg.solve(A, rhs[..., None])[..., 0]
    except np.linalg.LinAlgError:
        y = _lstsq(A, rhs)
    return y / np.linalg.norm(y, axis=1, keepdims=True), sign


def _engine_task(B: int, n: int) -> tuple | None:
    """A compiled task whose work arrays fit n joints (tangents need no robot), or None."""
    if not (B and compiled.engine_compiled()):
        return None
    plan = (np.zeros((1, 3)), np.zeros((0, 3, 3)), np.zeros(0, dtype=np.bool_),
            np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 3)),
            np.zeros(0, dtype=np.bool_), np.zeros(0, dtype=np.int64), n)
    return (plan, np.eye(3), 1, np.arange(n - 1, dtype=np.int64))


def null_tangents(J: np.ndarray) -> np.ndarray:
    """Unit null vectors (B, n) of full-rank (B, n - 1, n) Jacobians with det [J; t^T] > 0.

    That is the generalized cross product of J's rows, normalized.
    """
    _, _, vt = np.linalg.svd(J, full_matrices=True)
    t = vt[:, -1]
    A = np.concatenate([J, t[:, None, :]], axis=1)
    sign = np.sign(np.linalg.det(A))
    sign[sign == 0] = 1.0
    return t * sign[:, None]


class _Buffer:
    """Stations of many curves, appended step by step, split per curve at the end."""

    def __init__(self) -> None:
        self.ids: list[np.ndarray] = []
        self.q: list[np.ndarray] = []
        self.t: list[np.ndarray] = []
        self.s: list[np.ndarray] = []
        self.o: list[np.ndarray] = []

    def add(self, ids: np.ndarray, q: np.ndarray, t: np.ndarray, s: np.ndarray,
            o: np.ndarray) -> None:
        self.ids.append(ids)
        self.q.append(q.copy())
        self.t.append(t.copy())
        self.s.append(s.copy())
        self.o.append(o.copy())

    def split(self, count: int) -> list[tuple[np.ndarray, ...]]:
        ids = np.concatenate(self.ids)
        order = np.argsort(ids, kind="stable")
        bounds = np.searchsorted(ids[order], np.arange(count + 1))
        cols = [np.concatenate(x)[order] for x in (self.q, self.t, self.s, self.o)]
        return [tuple(c[bounds[i]:bounds[i + 1]] for c in cols) for i in range(count)]


@dataclass(eq=False)
class _Trace:
    """The state of C curves being traced (every array has C rows)."""

    starts: np.ndarray
    t0: np.ndarray
    o0: np.ndarray
    closure: np.ndarray  # closure_tolerances at the starts
    q: np.ndarray
    t: np.ndarray
    o: np.ndarray
    h: np.ndarray
    s: np.ndarray
    rejected: np.ndarray
    steps: np.ndarray
    reason: np.ndarray
    g_prev: np.ndarray  # t0 . (q - q0) on the torus: the section through the start
    left: np.ndarray  # the curve has left the start's neighbourhood
    buf: _Buffer


def closure_tolerances(J: np.ndarray) -> np.ndarray:
    """(C,) the distance within which closure is confirmed, from J (C, m, n) at the starts.

    :data:`CLOSURE_TOL`, or :data:`CLOSURE_MARGIN` times CORRECTOR_TOL / sigma_min(J) where
    that is larger (sigma_min(J) below 1e-3; the corrector's square system [J; t^T] has the
    singular values of J and 1).

    :func:`fault_tolerance.batch.sigma_min.all_above` certifies the common case for all at
    once; the singular values only where it fails.
    """
    floor = CLOSURE_MARGIN * CORRECTOR_TOL / CLOSURE_TOL
    if all_above(J, floor**2):
        return np.full(J.shape[0], CLOSURE_TOL)
    s = np.linalg.svd(J, compute_uv=False)[:, -1]
    return np.maximum(CLOSURE_TOL, CLOSURE_MARGIN * CORRECTOR_TOL / np.maximum(s, 1e-300))


def _begin(mech: Mechanism, targets: TaskTargets, starts: np.ndarray, step: float) -> _Trace:
    """The state at the starts: tangents oriented by det [J; t^T] > 0, a first small step."""
    C = starts.shape[0]
    _, J0 = task_residuals(mech, starts, targets)
    t0 = null_tangents(J0)
    _, o0 = tangents(J0, t0)
    st = _Trace(starts=starts, t0=t0, o0=o0, closure=closure_tolerances(J0), q=starts.copy(),
                t=t0.copy(), o=o0.copy(), h=np.full(C, min(step, 0.05)), s=np.zeros(C),
                rejected=np.zeros(C, dtype=int),
                steps=np.zeros(C, dtype=int), reason=np.array([""] * C, dtype=object),
                g_prev=np.zeros(C), left=np.zeros(C, dtype=bool), buf=_Buffer())
    st.buf.add(np.arange(C), st.q, st.t, st.s, o0)
    return st


def _advance(mech: Mechanism, targets: TaskTargets, st: _Trace, a: np.ndarray,
             periodic: np.ndarray, step: float) -> None:
    """One predictor-corrector step of the active curves ``a``: accept or halve each."""
    qp = st.q[a] + st.h[a, None] * st.t[a]
    qc, Jc, ok, first, contraction = correct(mech, targets.take(a), qp, st.t[a])
    tc, oc = tangents(Jc, st.t[a])
    turn = np.arccos(np.clip(np.einsum("bi,bi->b", tc, st.t[a]), -1.0, 1.0))
    good = ok & (first <= MAX_FIRST_CORRECTION * st.h[a]) & (contraction <= 0.5) & \
        (turn <= MAX_TURN) & ((oc == st.o[a]) | (st.h[a] <= FLIP_STEP * step))
    bad = a[~good]
    st.h[bad] *= 0.5
    st.rejected[bad] += 1
    st.reason[bad[st.h[bad] < MIN_STEP]] = "stuck"
    acc = a[good]
    _accept(mech, targets, st, acc, qc[good], tc[good], oc[good], turn[good], periodic, step)
    # grow or shrink the next step with how easy this one was
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.maximum.reduce([
            np.sqrt(first[good] / (0.1 * st.h[acc])),
            np.sqrt(contraction[good] / 0.1),
            turn[good] / (STEP_TURN * MAX_TURN),
        ])
    factor = np.clip(1.0 / np.where(ratio > 0, ratio, 0.5), 0.5, 2.0)
    st.h[acc] = np.minimum(st.h[acc] * factor, step)


def _accept(mech: Mechanism, targets: TaskTargets, st: _Trace, acc: np.ndarray,
            qa: np.ndarray, ta: np.ndarray, oa: np.ndarray, turn: np.ndarray,
            periodic: np.ndarray, step: float) -> None:
    """Take the accepted steps of curves ``acc``; a step over the start's section closes.

    The arc grows by the chord times 1 + turn^2 / 24 (``turn``: the angle between the
    tangents at its ends), the arc of a circle over its chord: the chord alone is short by
    about turn^2 / 24 of the step (0.1 % over a component at the default step).
    """
    q_prev = st.q[acc]
    d0 = difference(qa, st.starts[acc], periodic)
    g = np.einsum("bi,bi->b", st.t0[acc], d0)
    dist = np.linalg.norm(d0, axis=1)
    st.left[acc] |= dist > 4.0 * st.h[acc]
    crossing = st.left[acc] & (st.g_prev[acc] < 0) & (g >= 0) & \
        (np.einsum("bi,bi->b", ta, st.t0[acc]) > 0) & (dist <= 2.0 * step + 4.0 * st.h[acc])
    if crossing.any():
        confirmed = _confirm_closure(mech, targets, acc[crossing], q_prev[crossing],
                                     st.starts, st.t0, st.closure, periodic)
        closing = np.zeros(acc.size, dtype=bool)
        closing[np.flatnonzero(crossing)[confirmed]] = True
        cid = acc[closing]
        # the last station is the start itself, on the sheet of the previous station
        qa[closing] = q_prev[closing] - difference(q_prev[closing], st.starts[cid], periodic)
        ta[closing], oa[closing] = st.t0[cid], st.o0[cid]
        st.reason[cid] = "closed"
    st.s[acc] += np.linalg.norm(qa - q_prev, axis=1) * (1.0 + turn * turn / 24.0)
    st.q[acc], st.t[acc], st.o[acc], st.g_prev[acc] = qa, ta, oa, g
    st.steps[acc] += 1
    st.buf.add(acc, qa, ta, st.s[acc], oa)


def trace(
    mech: Mechanism,
    targets: TaskTargets,
    starts: np.ndarray,
    periodic: np.ndarray,
    step: float = DEFAULT_STEP,
    max_length: float = MAX_LENGTH,
    max_steps: int = 100_000,
) -> list[Curve]:
    """Trace the closed curve through each start (C, n) on the manifold of its target.

    Args:
        mech: the mechanism (its task has m = n - 1 rows).
        targets: C targets, one per start (row c of ``starts`` reaches target c).
        starts: (C, n) configurations on the manifolds (residual <= CORRECTOR_TOL).
        periodic: (n,) True for the coordinates on the circle (revolute joints).
        step: the largest step (joint units).
        max_length: arc length after which a curve that has not closed stops.
        max_steps: accepted steps per curve at most.

    Returns:
        One :class:`Curve` per start, in order.
    """
    starts = np.asarray(starts, dtype=float)
    task = compiled_task(mech)
    if task is not None:
        return trace_with(task, targets, starts, periodic, step, max_length, max_steps)
    C = starts.shape[0]
    st = _begin(mech, targets, starts, step)
    active = np.arange(C)
    while active.size:
        _advance(mech, targets, st, active, periodic, step)
        st.reason[active[(st.s[active] >= max_length) & (st.reason[active] == "")]] = "length"
        st.reason[active[(st.steps[active] >= max_steps) & (st.reason[active] == "")]] = "steps"
        active = np.flatnonzero(st.reason == "")
    reason, rejected, buf = st.reason, st.rejected, st.buf
    out = []
    for c, (pts, tans, arc, orient) in enumerate(buf.split(C)):
        out.append(Curve(points=pts, tangents=tans, arc=arc, orientation=orient,
                         closed=reason[c] == "closed", reason=str(reason[c]),
                         rejected=int(rejected[c])))
    return out




#: The constants of the compiled trace, in the order of
#: :func:`fault_tolerance.batch.numba_curve.trace_curve` (the last, CLOSURE_TOL, replaced
#: per curve by :func:`closure_tolerances`).
_LIMITS = (CORRECTOR_TOL, float(MAX_CORRECTIONS), MAX_TURN, MAX_FIRST_CORRECTION, MIN_STEP,
           FLIP_STEP, STEP_TURN, CLOSURE_TOL)


def trace_with(task: tuple, targets: TaskTargets, starts: np.ndarray, periodic: np.ndarray,
               step: float = DEFAULT_STEP, max_length: float = MAX_LENGTH,
               max_steps: int = 100_000) -> list[Curve]:
    """:func:`trace` by the compiled tracer, one curve at a time.

    ``task``: :func:`fault_tolerance.robot.task.compiled_task` of the mechanism (made once
    by a caller that traces many curves).
    """
    from fault_tolerance.batch.numba_trace import REASONS

    curve = compiled.trace_kernels()[1].trace_curve
    C, n = starts.shape
    tp, tR, ta = target_rows(targets, C)
    per = compiled._arg(periodic, np.bool_)
    closure = closure_tolerances(compiled_residuals(task, starts, targets)[1])
    out = []
    for c in range(C):
        buf, reason, rejected = curve(task, (tp[c], tR[c], float(ta[c])),
                                      compiled._arg(starts[c]), per,
                                      float(step), float(max_length), int(max_steps),
                                      _LIMITS[:-1] + (float(closure[c]),))
        out.append(Curve(points=buf[:, :n].copy(), tangents=buf[:, n:2 * n].copy(),
                         arc=buf[:, 2 * n].copy(), orientation=buf[:, 2 * n + 1].copy(),
                         closed=reason == 1, reason=REASONS[reason], rejected=int(rejected),
                         residuals=buf[:, 2 * n + 2].copy()))
    return out


def _confirm_closure(
    mech: Mechanism, targets: TaskTargets, ids: np.ndarray, q_prev: np.ndarray,
    starts: np.ndarray, t0: np.ndarray, tolerance: np.ndarray, periodic: np.ndarray,
) -> np.ndarray:
    """Indices into ``ids`` of the curves whose last step crossed their start's section.

    Only a crossing at the start itself counts: the corrector on the section
    t0^T (q - q0) = 0 from the previous station ``q_prev`` (B, n) must land on q0 (moved
    onto the sheet of the previous station: the same 2 pi shifts) to the curve's
    ``tolerance`` (:func:`closure_tolerances`).
    """
    q0 = q_prev - difference(q_prev, starts[ids], periodic)
    qc, _, ok, _, _ = correct(mech, targets.take(ids), q_prev, t0[ids], anchor=q0)
    near = np.linalg.norm(qc - q0, axis=1) <= tolerance[ids]
    return np.flatnonzero(ok & near)
