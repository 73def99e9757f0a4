"""One closed curve of a self-motion manifold traced in compiled code, station by station.

The predictor-corrector of :func:`fault_tolerance.manifolds.continuation.trace` for one
curve (that function steps all curves together; each curve's decisions depend on that curve
alone, so a curve at a time gives the same stations): predictor q + h t, the corrector on
the hyperplane normal to t, the tangent by continuity, the step control and the closure
test on the section through the start. ``limits`` carries the numpy module's constants in
its order: (CORRECTOR_TOL, MAX_CORRECTIONS, MAX_TURN, MAX_FIRST_CORRECTION, MIN_STEP,
FLIP_STEP, CLOSURE_TOL).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.batch.numba_task import work
from fault_tolerance.batch.numba_trace import (
    _norm,
    _res,
    correct1,
    difference,
    null_tangent1,
    tangent1,
)


@njit(**_JIT)
def _record(buf, count, q, t, s, o):
    """Append a station to the (capacity, 2 n + 2) buffer, doubling it when full."""
    if count == buf.shape[0]:
        bigger = np.empty((2 * buf.shape[0], buf.shape[1]))
        bigger[:count] = buf
        buf = bigger
    n = q.shape[0]
    buf[count, :n] = q
    buf[count, n:2 * n] = t
    buf[count, 2 * n] = s
    buf[count, 2 * n + 1] = o
    return buf


@njit(**_JIT)
def _closes(task, target, q_prev, start, t0, periodic, limits, q0, qc, J, w):
    """The corrector on the start's section from q_prev lands on the start (on q_prev's sheet)."""
    tol, iters, _, _, _, _, closure = limits
    d = w[22]
    difference(q_prev, start, periodic, d)
    q0[:] = q_prev - d
    ok, _, _ = correct1(task, target, q_prev, t0, q0, tol, int(iters), qc, J, w)
    return ok and _norm(qc - q0) <= closure


@njit(**_JIT)
def trace_curve(task, target, start, periodic, step, max_length, max_steps, limits):
    """The stations of the curve through ``start``: (buffer (K, 2 n + 2), reason, rejected).

    Each buffer row is (q (n), t (n), arc, orientation); ``reason`` indexes
    :data:`fault_tolerance.batch.numba_trace.REASONS`.
    """
    tol, iters, max_turn, max_first, min_step, flip_step, _ = limits
    n = start.shape[0]
    m = task[3].shape[0]
    w = work(task, n)
    J = np.empty((m, n))
    e = np.empty(m)
    _res(task, target, start, e, J, w)
    t0, tc, y, qp = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    null_tangent1(J, t0, w)
    o0 = tangent1(J, t0, y, w)
    q, t, o = start.copy(), t0.copy(), o0
    qc, qa, q0, d0, qz = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    h, s, rejected, steps, reason = min(step, 0.05), 0.0, 0, 0, 0
    g_prev, left = 0.0, False
    buf = _record(np.empty((64, 2 * n + 2)), 0, q, t, s, o)
    count = 1
    while reason == 0:
        for i in range(n):
            qp[i] = q[i] + h * t[i]
        ok, first, contraction = correct1(task, target, qp, t, qp, tol, int(iters), qc, J, w)
        oc = tangent1(J, t, tc, w)
        turn = math.acos(min(max(np.dot(tc, t), -1.0), 1.0))
        if not (ok and first <= max_first * h and contraction <= 0.5 and turn <= max_turn
                and (oc == o or h <= flip_step * step)):
            h *= 0.5
            rejected += 1
            if h < min_step:
                reason = 3
            continue
        difference(qc, start, periodic, d0)
        g, dist = np.dot(t0, d0), _norm(d0)
        left = left or dist > 4.0 * h
        qa[:], oa = qc, oc
        if (left and g_prev < 0 and g >= 0 and np.dot(tc, t0) > 0
                and dist <= 2.0 * step + 4.0 * h
                and _closes(task, target, q, start, t0, periodic, limits, q0, qz, J, w)):
            qa[:], tc[:], oa, reason = q0, t0, o0, 1
        s += _norm(qa - q)
        q[:], t[:], o, g_prev = qa, tc, oa, g
        steps += 1
        buf = _record(buf, count, q, t, s, o)
        count += 1
        ratio = max(math.sqrt(first / (0.1 * h)), math.sqrt(contraction / 0.1),
                    turn / (0.3 * max_turn))
        h = min(h * min(max(1.0 / (ratio if ratio > 0 else 0.5), 0.5), 2.0), step)
        if reason == 0 and s >= max_length:
            reason = 2
        if reason == 0 and steps >= max_steps:
            reason = 4
    return buf[:count].copy(), reason, rejected
