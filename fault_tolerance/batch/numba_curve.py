"""One closed curve of a self-motion manifold traced in compiled code, station by station.

The predictor-corrector of :func:`fault_tolerance.manifolds.continuation.trace` for one
curve (that function steps all curves together; each curve's decisions depend on that curve
alone, so a curve at a time gives the same stations): predictor q + h t, the corrector on
the hyperplane normal to t, the tangent by continuity, the step control and the closure
test on the section through the start. ``limits`` carries the numpy module's constants in
its order: (CORRECTOR_TOL, MAX_CORRECTIONS, MAX_TURN, MAX_FIRST_CORRECTION, MIN_STEP,
FLIP_STEP, STEP_TURN, CLOSURE_TOL).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.batch.numba_task import work
from fault_tolerance.batch.numba_trace import (
    _FREE,
    _norm,
    _res,
    correct1,
    difference,
    flagged,
    null_tangent1,
    tangent1,
)


@njit(**_JIT)
def _record(buf, count, q, t, s, o, res):
    """Write a station into row ``count`` of the (capacity, 2 n + 3) buffer."""
    n = q.shape[0]
    for i in range(n):
        buf[count, i] = q[i]
        buf[count, n + i] = t[i]
    buf[count, 2 * n] = s
    buf[count, 2 * n + 1] = o
    buf[count, 2 * n + 2] = res


@njit(**_JIT)
def _closes(task, target, q_prev, start, t0, periodic, limits, q0, qc, J, w, flag):
    """The corrector on the start's section from q_prev lands on the start (on q_prev's sheet)."""
    tol, iters, _, _, _, _, _, closure = limits
    d = w[22]
    difference(q_prev, start, periodic, d)
    for i in range(d.shape[0]):
        q0[i] = q_prev[i] - d[i]
    ok, _, _ = correct1(task, target, q_prev, t0, q0, tol, int(iters), qc, J, w, flag)
    for i in range(d.shape[0]):
        d[i] = qc[i] - q0[i]
    return ok and _norm(d) <= closure


@njit(**_JIT)
def _dot(a, b):
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


#: Rows of the vector state of :func:`_steps`: the station q, its tangent t, the start's
#: tangent t0, then work vectors.
_Q, _T, _T0, _TC, _QP, _QC, _QA, _Q0, _D0, _QZ = range(10)
#: Entries of the scalar state: step h, arc s, rejected, steps, reason, g_prev, left,
#: orientation o, the start's orientation o0.
_H, _S, _REJ, _STEPS, _REASON, _GPREV, _LEFT, _O, _O0 = range(9)


@njit(**_JIT)
def _steps(task, target, start, periodic, step, max_length, max_steps, limits, w, J, v, sc,
           buf, count, flag):
    """Steps of the curve from the state (v, sc) until it stops or ``buf`` is full.

    Returns the number of stations in ``buf``; ``flag`` as
    :func:`fault_tolerance.batch.numba_trace.singular` (set: stop, run it again with None).
    """
    tol, iters, max_turn, max_first, min_step, flip_step, step_turn, _ = limits
    n = start.shape[0]
    q, t, t0, tc, qp, qc, qa, q0, d0, qz = (v[_Q], v[_T], v[_T0], v[_TC], v[_QP], v[_QC],
                                            v[_QA], v[_Q0], v[_D0], v[_QZ])
    h, s, o, o0 = sc[_H], sc[_S], sc[_O], sc[_O0]
    rejected, steps, reason = int(sc[_REJ]), int(sc[_STEPS]), int(sc[_REASON])
    g_prev, left = sc[_GPREV], sc[_LEFT] != 0.0
    while reason == 0 and count < buf.shape[0] and not flagged(flag):
        for i in range(n):
            qp[i] = q[i] + h * t[i]
        ok, first, contraction = correct1(task, target, qp, t, qp, tol, int(iters), qc, J, w,
                                          flag)
        res = _norm(w[14])  # the corrector's residual at qc
        oc = tangent1(J, t, tc, w, flag)
        turn = math.acos(min(max(_dot(tc, t), -1.0), 1.0))
        if not (ok and first <= max_first * h and contraction <= 0.5 and turn <= max_turn
                and (oc == o or h <= flip_step * step)):
            h *= 0.5
            rejected += 1
            if h < min_step:
                reason = 3
            continue
        difference(qc, start, periodic, d0)
        g, dist = _dot(t0, d0), _norm(d0)
        left = left or dist > 4.0 * h
        for i in range(n):
            qa[i] = qc[i]
        oa = oc
        if (left and g_prev < 0 and g >= 0 and _dot(tc, t0) > 0
                and dist <= 2.0 * step + 4.0 * h
                and _closes(task, target, q, start, t0, periodic, limits, q0, qz, J, w, flag)):
            for i in range(n):
                qa[i], tc[i] = q0[i], t0[i]
            oa, reason = o0, 1
            _res(task, target, qa, w[14], J, w)
            res = _norm(w[14])
        arc = 0.0
        for i in range(n):
            arc += (qa[i] - q[i]) ** 2
            q[i], t[i] = qa[i], tc[i]
        s += math.sqrt(arc) * (1.0 + turn * turn / 24.0)  # the arc over the chord
        o, g_prev = oa, g
        steps += 1
        _record(buf, count, q, t, s, o, res)
        count += 1
        ratio = max(math.sqrt(first / (0.1 * h)), math.sqrt(contraction / 0.1),
                    turn / (step_turn * max_turn))
        h = min(h * min(max(1.0 / (ratio if ratio > 0 else 0.5), 0.5), 2.0), step)
        if reason == 0 and s >= max_length:
            reason = 2
        if reason == 0 and steps >= max_steps:
            reason = 4
    sc[_H], sc[_S], sc[_O], sc[_REJ], sc[_STEPS], sc[_REASON] = h, s, o, rejected, steps, reason
    sc[_GPREV], sc[_LEFT] = g_prev, 1.0 if left else 0.0
    return count


_steps_free = njit(**_FREE)(_steps.py_func)


@njit(**_JIT)
def _begin(task, target, start, step, w, J, v, sc, buf):
    """The state at the start (tangent with det [J; t^T] > 0, a first small step)."""
    e = np.empty(J.shape[0])
    _res(task, target, start, e, J, w)
    null_tangent1(J, v[_T0], w)
    o0 = tangent1(J, v[_T0], v[_QP], w, None)
    v[_Q] = start
    v[_T] = v[_T0]
    sc[:] = 0.0
    sc[_H], sc[_O], sc[_O0] = min(step, 0.05), o0, o0
    _record(buf, 0, v[_Q], v[_T], 0.0, o0, _norm(e))


@njit(**_JIT)
def _room(buf, count):
    """``buf``, or a copy twice as long when its ``count`` rows fill it."""
    if count < buf.shape[0]:
        return buf
    bigger = np.empty((2 * buf.shape[0], buf.shape[1]))
    bigger[:count] = buf
    return bigger


@njit(**_JIT)
def trace_curve(task, target, start, periodic, step, max_length, max_steps, limits):
    """The stations of the curve through ``start``: (buffer (K, 2 n + 3), reason, rejected).

    Each buffer row is (q (n), t (n), arc, orientation, residual norm at q); ``reason`` indexes
    :data:`fault_tolerance.batch.numba_trace.REASONS`. The steps run without numba's
    runtime; a curve that meets an exactly singular system is traced again with it.
    """
    n = start.shape[0]
    w = work(task, n)
    J = np.empty((task[3].shape[0], n))
    v, sc = np.empty((10, n)), np.empty(9)
    buf = np.empty((256, 2 * n + 3))
    flag = np.zeros(1, dtype=np.int64)
    _begin(task, target, start, step, w, J, v, sc, buf)
    count = 1
    while sc[_REASON] == 0 and flag[0] == 0:
        buf = _room(buf, count)
        count = _steps_free(task, target, start, periodic, step, max_length, max_steps,
                            limits, w, J, v, sc, buf, count, flag)
    if flag[0]:
        _begin(task, target, start, step, w, J, v, sc, buf)
        count = 1
        while sc[_REASON] == 0:
            buf = _room(buf, count)
            count = _steps(task, target, start, periodic, step, max_length, max_steps,
                           limits, w, J, v, sc, buf, count, None)
    return buf[:count].copy(), int(sc[_REASON]), int(sc[_REJ])
