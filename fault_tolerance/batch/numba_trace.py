"""The manifold engine's inner loops compiled: corrector, tangents, curve tracing, IK.

The arithmetic of :func:`fault_tolerance.manifolds.continuation.correct`, ``tangents``,
``null_tangents`` and ``trace`` and of :func:`fault_tolerance.manifolds.ik.solve_ik`, one
row (a curve, a seed) at a time, on the compiled residual of :mod:`.numba_task`: the numpy
versions step many rows at once with thousands of small numpy calls per curve, these take
every decision of a row in compiled code. The IK's rows run many at a time on the
kernel's lanes (:mod:`.numba_ik`), this module's one-row loop taking the rows whose
system is singular there. The same algorithm, constant by constant (the
constants are passed in from the numpy modules), so the curves agree with the numpy
engine's to rounding (tests/manifolds/test_compiled.py).

``task`` bundles the residual's constants: (plan, tip rotation, task number, task rows);
``target`` a row's target: (position (3,), rotation (3, 3), planar angle).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, types
from numba.extending import overload

from fault_tolerance.batch.numba_ik import ik_lanes
from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.batch.numba_task import copy2, lu_solve, residual, work

#: Compiled without numba's runtime (no reference counting, no allocation): the rows'
#: loops, which otherwise spend about half their time counting references to the work
#: arrays (measured: NRT_incref/NRT_decref 56 % of a traced curve's samples).
_FREE = {**_JIT, "_nrt": False}

#: Why a traced curve stopped, by number (``trace_curve``'s ``reason``).
REASONS = ("", "closed", "length", "stuck", "steps")


@njit(inline="always", **_JIT)
def _res(task, target, q, e, J, w):
    plan, tip, kind, rows = task
    tp, tR, tang = target
    residual(plan, tip, kind, rows, q, tp, tR, tang, e, J, w)


@njit(**_JIT)
def _norm(x):
    s = 0.0
    for v in x:
        s += v * v
    return math.sqrt(s)


def singular(A, b, x, flag):
    """Where :func:`_solve` met an exactly singular A: the least-squares x, or a flag.

    ``flag`` None (code with numba's runtime): x = lstsq(A, b), numpy's answer. ``flag`` an
    int64 array (code compiled without the runtime, ``_FREE``, which cannot allocate):
    flag[0] = 1, and the caller runs the row again with ``flag`` None.
    """


@overload(singular, jit_options=_JIT)
def _singular(A, b, x, flag):
    if isinstance(flag, types.NoneType):
        def lstsq(A, b, x, flag):
            x[:] = np.linalg.lstsq(A, b)[0]
        return lstsq

    def flagged(A, b, x, flag):
        flag[0] = 1
    return flagged


def note(flag, redo, b):
    """Move a raised :func:`singular` flag to redo[b] (nothing for a None flag)."""


@overload(note, jit_options=_JIT)
def _note(flag, redo, b):
    if isinstance(flag, types.NoneType):
        def nothing(flag, redo, b):
            pass
        return nothing

    def move(flag, redo, b):
        if flag[0] != 0:
            redo[b] = 1
            flag[0] = 0
    return move


def flagged(flag):
    """A :func:`singular` flag was raised (never for None)."""


@overload(flagged, jit_options=_JIT)
def _flagged(flag):
    if isinstance(flag, types.NoneType):
        return lambda flag: False
    return lambda flag: flag[0] != 0


@njit(**_JIT)
def _solve(A, b, x, M, y, flag):
    """Solve A x = b (least squares where A is singular: :func:`singular`); the sign of det(A).

    M (n, n) and y (n,) are work space.
    """
    sign = lu_solve(A, b, x, M, y)
    if sign == 0.0:
        singular(A, b, x, flag)
    return sign


@njit(inline="always", **_JIT)
def _system(J, last, A):
    """A = [J; last^T] (element by element)."""
    m, n = J.shape
    for j in range(n):
        for i in range(m):
            A[i, j] = J[i, j]
        A[m, j] = last[j]


@njit(inline="always", **_JIT)
def correct1(task, target, qp, normal, anchor, tol, iterations, q, J, w, flag):
    """Newton on [f(q) - x; normal^T (q - anchor)] = 0 from qp; q and J(q) in place.

    Returns (converged, first correction, contraction) as ``continuation.correct``.
    """
    n = q.shape[0]
    m = J.shape[0]
    for i in range(n):
        q[i] = qp[i]
    M, y, A, rhs, dq, e = w[9], w[10], w[11], w[12], w[13], w[14]
    first = second = 0.0
    converged = False
    for k in range(iterations + 1):
        _res(task, target, q, e, J, w)
        plane = 0.0
        for i in range(n):
            plane += normal[i] * (q[i] - anchor[i])
        if _norm(e) <= tol and abs(plane) <= tol:
            converged = True
            break
        if k == iterations:
            break
        _system(J, normal, A)
        for i in range(m):
            rhs[i] = -e[i]
        rhs[m] = -plane
        _solve(A, rhs, dq, M, y, flag)
        size = _norm(dq)
        if k == 0:
            first = size
        elif k == 1:
            second = size
        for i in range(n):
            q[i] += dq[i]
    contraction = second / first if first > 0 else 0.0
    return converged, first, contraction


@njit(inline="always", **_JIT)
def tangent1(J, ref, t, w, flag):
    """The unit null vector t of J with t_old^T y = 1 (``continuation.tangents``); sign det.

    The sign of det [J; t^T] is that of det [J; t_old^T], from the same factorization:
    t_old = (t_old^T t) t + J^T c with t_old^T t = 1 / |y| > 0.
    """
    n = J.shape[1]
    M, yy, A, rhs, y = w[9], w[10], w[11], w[12], w[13]
    _system(J, ref, A)
    for i in range(n):
        rhs[i] = 0.0
    rhs[n - 1] = 1.0
    sign = _solve(A, rhs, y, M, yy, flag)
    size = _norm(y)
    for i in range(n):
        t[i] = y[i] / size
    return sign


@njit(**_JIT)
def null_tangent1(J, t, w):
    """The unit null vector of a full-rank J with det [J; t^T] > 0 (``null_tangents``)."""
    m, n = J.shape
    M, yy, A, rhs, y = w[9], w[10], w[11], w[12], w[13]
    vt = np.linalg.svd(J)[2]
    t[:] = vt[n - 1]
    A[:m] = J
    A[m] = t
    rhs[:] = 0.0
    if lu_solve(A, rhs, y, M, yy) < 0:
        t[:] = -t


@njit(**_JIT)
def difference(a, b, periodic, out):
    """A - b with the periodic coordinates the shorter way round (``torus.difference``)."""
    for i in range(a.shape[0]):
        d = a[i] - b[i]
        if periodic[i]:
            d -= 2.0 * np.pi * np.rint(d * (1.0 / (2.0 * np.pi)))
        out[i] = d


@njit(**_JIT)
def _correct_rows(task, tps, tRs, tangs, qp, normal, anchor, tol, iterations, q, J, ok,
                  first, contraction, w, rows, flag, redo):
    """:func:`correct1` of ``rows``.

    ``flag`` (1,) int64 or None (:func:`singular`): a row that raised it is marked in
    ``redo`` (then run again with None).
    """
    for b in rows:
        ok[b], first[b], contraction[b] = correct1(
            task, (tps[b], tRs[b], tangs[b]), qp[b], normal[b], anchor[b], tol, iterations,
            q[b], J[b], w, flag)
        note(flag, redo, b)


_correct_free = njit(**_FREE)(_correct_rows.py_func)


@njit(**_JIT)
def correct_batch(task, tps, tRs, tangs, qp, normal, anchor, tol, iterations, q, J, ok,
                  first, contraction):
    """:func:`correct1` of every row (targets by row)."""
    w = work(task, qp.shape[1])
    redo = np.zeros(qp.shape[0], dtype=np.int64)
    args = (task, tps, tRs, tangs, qp, normal, anchor, tol, iterations, q, J, ok, first,
            contraction, w)
    _correct_free(*args, np.arange(qp.shape[0]), np.zeros(1, dtype=np.int64), redo)
    _correct_rows(*args, np.flatnonzero(redo), None, redo)


@njit(**_JIT)
def _tangent_rows(J, ref, t, sign, w, rows, flag, redo):
    """:func:`tangent1` of ``rows`` (``flag``, ``redo`` as :func:`_correct_rows`)."""
    for b in rows:
        sign[b] = tangent1(J[b], ref[b], t[b], w, flag)
        note(flag, redo, b)


_tangent_free = njit(**_FREE)(_tangent_rows.py_func)


@njit(**_JIT)
def tangents_batch(task, J, ref, t, sign):
    """:func:`tangent1` of every row."""
    w = work(task, J.shape[2])
    redo = np.zeros(J.shape[0], dtype=np.int64)
    _tangent_free(J, ref, t, sign, w, np.arange(J.shape[0]), np.zeros(1, dtype=np.int64), redo)
    _tangent_rows(J, ref, t, sign, w, np.flatnonzero(redo), None, redo)


@njit(**_FREE)
def _residual_rows(task, tps, tRs, tangs, qs, e, J, w):
    for b in range(qs.shape[0]):
        _res(task, (tps[b], tRs[b], tangs[b]), qs[b], e[b], J[b], w)


@njit(**_JIT)
def residual_batch(task, tps, tRs, tangs, qs, e, J):
    """The residual and its Jacobian of every row (targets by row)."""
    _residual_rows(task, tps, tRs, tangs, qs, e, J, work(task, qs.shape[1]))


@njit(**_JIT)
def _ik_rows(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall, err, w, J, rows,
             start):
    """Damped least squares from ``rows`` of q (least squares where a system is singular).

    ``stall`` = (relative reduction, floor): a row stops after an accepted step that reduced
    its residual norm by less than that fraction while above the floor (stagnation).
    ``start`` = (damping (B,), iterations done (B,)) of each row as it starts (1e-2 and 0
    from a seed; a row continued from the lanes' state, :func:`.numba_ik.ik_lanes`).
    Returns the largest number of iterations a row used.
    """
    n = q.shape[1]
    e, e2, J2, x, cand, A, M, y = w[14], w[15], w[16], w[17], w[18], w[19], w[20], w[21]
    m = e.shape[0]
    most = 0
    for b in rows:
        target = (tps[b], tRs[b], tangs[b])
        _res(task, target, q[b], e, J, w)
        err[b] = _norm(e)
        lam, it = start[0][b], start[1][b]
        while err[b] > tol and lam < 1e8 and it < max_iter:
            it += 1
            _ik_system(J, 0.0 if err[b] < newton_zone else lam, A)
            _solve(A, e, x, M, y, None)
            for j in range(n):
                s = 0.0
                for i in range(m):
                    s += J[i, j] * x[i]
                cand[j] = q[b, j] - s
            _res(task, target, cand, e2, J2, w)
            e2n = _norm(e2)
            if e2n < err[b]:
                stuck = e2n > stall[1] and err[b] - e2n <= stall[0] * err[b]
                for j in range(n):
                    q[b, j] = cand[j]
                for i in range(m):
                    e[i] = e2[i]
                copy2(J2, J)
                err[b] = e2n
                lam = max(lam / 3.0, 1e-9)
                if stuck:
                    break
            else:
                lam *= 4.0
        most = max(most, it)
    return most


@njit(**_JIT)
def ik_batch(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall, err, tail):
    """Damped least squares from every row of q (in place; ``manifolds.ik.solve_ik``).

    The rows run on the kernel's lanes (:func:`.numba_ik.ik_lanes`) until ``tail`` or fewer
    are left, which continue one row at a time (:func:`_ik_rows`) from the lanes' state,
    as does from its seed a row whose system broke down on the lanes (least squares where
    singular). ``stall`` as :func:`_ik_rows`; ``err`` (B,) receives the final residual
    norms. Returns the largest number of iterations a row used.
    """
    B, n = q.shape
    marks = np.zeros(B, dtype=np.int64)
    start = (np.full(B, 1e-2), np.zeros(B, dtype=np.int64))
    most = ik_lanes(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall, err, marks,
                    start, tail)
    rest = np.flatnonzero(marks)
    if rest.size:
        w = work(task, n)
        J = np.empty(w[16].shape)
        most = max(most, _ik_rows(task, tps, tRs, tangs, q, tol, max_iter, newton_zone,
                                  stall, err, w, J, rest, start))
    return most


@njit(**_JIT)
def _ik_system(J, damp, A):
    """A = J J^T + damp I, plus 1e-14 tr(A) I (defined at singular configurations)."""
    m, n = J.shape
    for i in range(m):
        for j in range(m):
            s = 0.0
            for k in range(n):
                s += J[i, k] * J[j, k]
            A[i, j] = s
        A[i, i] += damp
    tr = 0.0
    for i in range(m):
        tr += A[i, i]
    for i in range(m):
        A[i, i] += 1e-14 * tr
