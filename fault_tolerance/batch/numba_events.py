"""The events of traced curves located in compiled code, and the membership of solutions.

:func:`locate_batch` is :func:`fault_tolerance.manifolds.events.locate` row by row (the
numpy version iterates Anderson and Bjorck's regula falsi on every event at once, each
event's steps depending on that event alone, so an event at a time gives the same points):
on the chord of a segment [a, b] between two stations (g at its ends from the stations
themselves; a critical point's first position from the Hermite cubic through them,
``events.hermite_zero``), the corrector's point on the hyperplane through a + s d normal
to d, started from the nearer end of the bracket, the tangent oriented like the one at a,
and g there: the tangent's component of a joint (kind 0: a critical point), det [J; t^T]
(kind 1: a singular point) or the signed distance of a joint inside its limits (kind 2, as
:func:`fault_tolerance.manifolds.torus.limit_offset`).

:func:`members` is the membership test of :mod:`fault_tolerance.manifolds.engine` for one
traced curve and many solutions of its target: the nearest station on the torus, then the
corrector on the hyperplane through the solution normal to that station's tangent.

``settings`` carries the numpy modules' constants: (CORRECTOR_TOL, MAX_CORRECTIONS,
MAX_ITERATIONS, S_TOL, MIN_ALONG, HERMITE_STEPS) for :func:`locate_batch`; (CORRECTOR_TOL,
MAX_CORRECTIONS, MEMBER_RADIUS, MEMBER_TOL) for :func:`members`.

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_curve import _dot
from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.batch.numba_task import lu_solve, work
from fault_tolerance.batch.numba_trace import (
    _FREE,
    _norm,
    _res,
    _system,
    correct1,
    difference,
    note,
    tangent1,
)

_TWO_PI = 2.0 * np.pi


@njit(**_JIT)
def limit_offset1(x, lo, hi, periodic):
    """The signed distance of one joint value x inside [lo, hi] (``torus.limit_offset``)."""
    if periodic:
        width = hi - lo
        if not (math.isfinite(width) and width < _TWO_PI):
            return np.inf
        u = (x - 0.5 * (lo + hi) + np.pi) % _TWO_PI - np.pi
        return 0.5 * width - abs(u)
    out = min(x - lo, hi - x)
    return np.inf if math.isnan(out) else out


@njit(**_JIT)
def _det(A, M, b, x, y):
    """Det(A): the sign of :func:`~.numba_task.lu_solve` times |product of its pivots|.

    M (n, n), b, x, y (n,) are work space (b is zeroed).
    """
    for i in range(b.shape[0]):
        b[i] = 0.0
    det = lu_solve(A, b, x, M, y)
    for k in range(A.shape[0]):
        det *= abs(M[k, k])
    return det


@njit(**_JIT)
def _g(kind, joint, q, J, t, lim, w):
    """The scalar of an event of ``kind`` at (q, J(q), t)."""
    lower, upper, periodic = lim
    if kind == 0:
        return t[joint]
    if kind == 1:
        A = w[11]
        _system(J, t, A)
        return _det(A, w[9], w[12], w[13], w[10])
    return limit_offset1(q[joint], lower[joint], upper[joint], periodic[joint])


@njit(**_JIT)
def predicted(a, d, s, qe, te, se, min_along, anchor, x):
    """``events.predicted`` of one row: the start x and the anchor a + s d, in place."""
    n = a.shape[0]
    along = 0.0
    for i in range(n):
        anchor[i] = a[i] + s * d[i]
        along += d[i] * te[i]
    if not abs(along) >= min_along:
        for i in range(n):
            x[i] = anchor[i]
        return
    step = (s - se) / along
    for i in range(n):
        x[i] = qe[i] + step * te[i]
    off = 0.0
    for i in range(n):
        off += d[i] * (x[i] - anchor[i])
    for i in range(n):
        x[i] -= off * d[i]


@njit(**_JIT)
def _at(task, target, a, d, ta, s, ends, kind, joint, lim, settings, q, t, J, v, w, flag):
    """Corrector point q, tangent t at chord position s; returns (converged, g).

    The corrector starts at the prediction from the bracket end nearer in s: ``ends`` =
    (lo, hi) their chord positions, v[4:8] their points and tangents (q_lo, t_lo, q_hi,
    t_hi); v[1] and v[8] are work space.
    """
    lo, hi = ends
    near_lo = s - lo <= hi - s
    qe, te, se = (v[4], v[5], lo) if near_lo else (v[6], v[7], hi)
    predicted(a, d, s, qe, te, se, settings[4], v[1], v[8])
    ok, _, _ = correct1(task, target, v[8], d, v[1], settings[0], int(settings[1]), q, J, w,
                        flag)
    tangent1(J, ta, t, w, flag)
    return ok, _g(kind, joint, q, J, t, lim, w)


@njit(**_JIT)
def _station(task, target, q, t, kind, joint, lim, J, w):
    """G at a station q with its tangent t (J(q) evaluated only for kind 1)."""
    if kind == 1:
        _res(task, target, q, w[14], J, w)
    return _g(kind, joint, q, J, t, lim, w)


@njit(**_JIT)
def _keep(src_q, src_t, dst_q, dst_t):
    for i in range(src_q.shape[0]):
        dst_q[i], dst_t[i] = src_q[i], src_t[i]


@njit(**_JIT)
def _sign(x):
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


@njit(**_JIT)
def hermite_zero1(lo, hi, q0, q1, m0, m1):
    """``events.hermite_zero`` of one row (NaN where m0 and m1 have the same sign)."""
    c = (q1 - q0) / (hi - lo)
    A = 3.0 * (m0 + m1) - 6.0 * c
    Bq = 6.0 * c - 4.0 * m0 - 2.0 * m1
    r = math.sqrt(max(Bq * Bq - 4.0 * A * m0, 0.0))
    qq = -0.5 * (Bq + math.copysign(r, Bq))
    u1, u2 = qq / A, m0 / qq
    u = u2 if 0.0 <= u2 <= 1.0 else u1
    if not (0.0 <= u <= 1.0 and m0 * m1 < 0.0):
        return np.nan
    return lo + u * (hi - lo)


@njit(**_JIT)
def _hermite_step(sm, d, v, lo, hi, joint, min_along):
    """``events._hermite_step`` of one row: the bracket's ends are v[4:8]."""
    a0 = _dot(d, v[5])
    a1 = _dot(d, v[7])
    if not (abs(a0) >= min_along and abs(a1) >= min_along):
        return sm
    s = hermite_zero1(lo, hi, v[4][joint], v[6][joint], v[5][joint] / a0, v[7][joint] / a1)
    return s if math.isfinite(s) else sm


@njit(**_JIT)
def _shrink(g_new, g_old):
    """``events.shrink`` of one row."""
    m = 1.0 - g_new / g_old
    return m if m > 0 else 0.5


@njit(**_JIT)
def locate1(task, target, a, b, ta, tb, kind, joint, lim, settings, q, t, w, J, v, flag):
    """The zero of g on [a, b] between two stations (q, t in place); (|g|, s, converged).

    J (m, n) and v (9, n) are work space.
    """
    n = a.shape[0]
    d = v[0]
    length = 0.0
    for i in range(n):
        d[i] = b[i] - a[i]
        length += d[i] * d[i]
    length = math.sqrt(length)
    scale = length if length > 0 else 1.0
    for i in range(n):
        d[i] /= scale
    lo, hi = 0.0, length
    _keep(a, ta, v[4], v[5])
    _keep(b, tb, v[6], v[7])
    g_lo = _station(task, target, a, ta, kind, joint, lim, J, w)
    g_hi = _station(task, target, b, tb, kind, joint, lim, J, w)
    ok, gv, s = True, g_lo, lo
    _keep(a, ta, q, t)
    if abs(g_hi) < abs(g_lo):
        _keep(b, tb, q, t)
        gv, s = g_hi, hi
    side = 0
    active = _sign(g_lo) * _sign(g_hi) < 0 and hi - lo > settings[3]
    for it in range(int(settings[2])):
        if not active:
            break
        sm = min(max((lo * g_hi - hi * g_lo) / (g_hi - g_lo), lo), hi)
        if kind == 0 and it < settings[5]:
            sm = _hermite_step(sm, d, v, lo, hi, joint, settings[4])
        ok, gm = _at(task, target, a, d, ta, sm, (lo, hi), kind, joint, lim, settings, q, t,
                     J, v, w, flag)
        gv, s = gm, sm
        if _sign(gm) == _sign(g_lo):  # the zero is in [sm, hi]
            if side == 1:
                g_hi *= _shrink(gm, g_lo)
            lo, g_lo, side = sm, gm, 1
            _keep(q, t, v[4], v[5])
        else:
            if side == -1:
                g_lo *= _shrink(gm, g_hi)
            hi, g_hi, side = sm, gm, -1
            _keep(q, t, v[6], v[7])
        active = gm != 0 and hi - lo > settings[3] and abs(gm) > 1e-15
    return abs(gv), s, ok


@njit(**_JIT)
def _locate_rows(task, tps, tRs, tangs, a, b, ta, tb, kind, joints, lim, settings, q, t,
                 value, s, ok, w, J, v, rows, flag, redo):
    """:func:`locate1` of ``rows`` (``flag``, ``redo`` as ``numba_trace._correct_rows``)."""
    for r in rows:
        value[r], s[r], ok[r] = locate1(task, (tps[r], tRs[r], tangs[r]), a[r], b[r], ta[r],
                                        tb[r], kind, joints[r], lim, settings, q[r], t[r], w,
                                        J, v, flag)
        note(flag, redo, r)


_locate_free = njit(**_FREE)(_locate_rows.py_func)


@njit(**_JIT)
def locate_batch(task, tps, tRs, tangs, a, b, ta, tb, kind, joints, lower, upper, periodic,
                 settings, q, t, value, s, ok):
    """:func:`locate1` of every row (targets by row; one ``kind``, ``joints`` by row)."""
    B, n = a.shape
    w = work(task, n)
    redo = np.zeros(B, dtype=np.int64)
    args = (task, tps, tRs, tangs, a, b, ta, tb, kind, joints, (lower, upper, periodic), settings,
            q, t, value, s, ok, w, np.empty((task[3].shape[0], n)), np.empty((9, n)))
    _locate_free(*args, np.arange(B), np.zeros(1, dtype=np.int64), redo)
    _locate_rows(*args, np.flatnonzero(redo), None, redo)


@njit(**_JIT)
def _member_rows(task, target, P, T, Q, periodic, settings, on, w, J, v, rows, flag, redo):
    """The membership of the solutions ``rows`` (``flag``, ``redo`` as ``_locate_rows``)."""
    K, n = P.shape
    d, p, qp, qc = v[0], v[1], v[2], v[3]
    for r in rows:
        q = Q[r]
        best, k = np.inf, 0
        for kk in range(K):
            difference(q, P[kk], periodic, d)
            dist = 0.0
            for i in range(n):
                dist += d[i] * d[i]
            if dist < best:
                best, k = dist, kk
        difference(q, P[k], periodic, d)
        on[r] = False
        if _norm(d) > settings[2]:
            continue
        sigma = 0.0
        for i in range(n):
            p[i] = q[i] - d[i]
            sigma += T[k, i] * (q[i] - p[i])
        for i in range(n):
            qp[i] = p[i] + sigma * T[k, i]
        ok, _, _ = correct1(task, target, qp, T[k], q, settings[0], int(settings[1]), qc, J, w,
                            flag)
        difference(qc, q, periodic, d)
        on[r] = ok and _norm(d) <= settings[3]
        note(flag, redo, r)


_member_free = njit(**_FREE)(_member_rows.py_func)


@njit(**_JIT)
def members(task, target, P, T, Q, periodic, settings, on):
    """On[s]: solution Q[s] lies on the curve of stations P (K, n), tangents T (K, n)."""
    S, n = Q.shape
    redo = np.zeros(S, dtype=np.int64)
    args = (task, target, P, T, Q, periodic, settings, on, work(task, n),
            np.empty((task[3].shape[0], n)), np.empty((4, n)))
    _member_free(*args, np.arange(S), np.zeros(1, dtype=np.int64), redo)
    _member_rows(*args, np.flatnonzero(redo), None, redo)
