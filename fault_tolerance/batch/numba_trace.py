"""The manifold engine's inner loops compiled: corrector, tangents, curve tracing, IK.

The arithmetic of :func:`fault_tolerance.manifolds.continuation.correct`, ``tangents``,
``null_tangents`` and ``trace`` and of :func:`fault_tolerance.manifolds.ik.solve_ik`, one
row (a curve, a seed) at a time, on the compiled residual of :mod:`.numba_task`: the numpy
versions step many rows at once with thousands of small numpy calls per curve, these take
every decision of a row in compiled code. The same algorithm, constant by constant (the
constants are passed in from the numpy modules), so the curves agree with the numpy
engine's to rounding (tests/manifolds/test_compiled.py).

``task`` bundles the residual's constants: (plan, tip rotation, task number, task rows);
``target`` a row's target: (position (3,), rotation (3, 3), planar angle).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT
from fault_tolerance.batch.numba_task import lu_solve, residual, work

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


@njit(**_JIT)
def _solve(A, b, x, M, y):
    """Solve A x = b (least squares where A is singular); the sign of det(A).

    M (n, n) and y (n,) are work space.
    """
    sign = lu_solve(A, b, x, M, y)
    if sign == 0.0:
        x[:] = np.linalg.lstsq(A, b)[0]
    return sign


@njit(**_JIT)
def correct1(task, target, qp, normal, anchor, tol, iterations, q, J, w):
    """Newton on [f(q) - x; normal^T (q - anchor)] = 0 from qp; q and J(q) in place.

    Returns (converged, first correction, contraction) as ``continuation.correct``.
    """
    n = q.shape[0]
    m = J.shape[0]
    q[:] = qp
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
        A[:m] = J
        A[m] = normal
        for i in range(m):
            rhs[i] = -e[i]
        rhs[m] = -plane
        _solve(A, rhs, dq, M, y)
        size = _norm(dq)
        if k == 0:
            first = size
        elif k == 1:
            second = size
        q += dq
    contraction = second / first if first > 0 else 0.0
    return converged, first, contraction


@njit(**_JIT)
def tangent1(J, ref, t, w):
    """The unit null vector t of J with t_old^T y = 1 (``continuation.tangents``); sign det."""
    m, n = J.shape
    M, yy, A, rhs, y = w[9], w[10], w[11], w[12], w[13]
    A[:m] = J
    A[m] = ref
    rhs[:] = 0.0
    rhs[n - 1] = 1.0
    _solve(A, rhs, y, M, yy)
    t[:] = y / _norm(y)
    A[m] = t
    return lu_solve(A, rhs, y, M, yy)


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
def correct_batch(task, tps, tRs, tangs, qp, normal, anchor, tol, iterations, q, J, ok,
                  first, contraction):
    """:func:`correct1` of every row (targets by row)."""
    w = work(task, qp.shape[1])
    for b in range(qp.shape[0]):
        ok[b], first[b], contraction[b] = correct1(
            task, (tps[b], tRs[b], tangs[b]), qp[b], normal[b], anchor[b], tol, iterations,
            q[b], J[b], w)


@njit(**_JIT)
def tangents_batch(task, J, ref, t, sign):
    """:func:`tangent1` of every row."""
    w = work(task, J.shape[2])
    for b in range(J.shape[0]):
        sign[b] = tangent1(J[b], ref[b], t[b], w)


@njit(**_JIT)
def residual_batch(task, tps, tRs, tangs, qs, e, J):
    """The residual and its Jacobian of every row (targets by row)."""
    w = work(task, qs.shape[1])
    for b in range(qs.shape[0]):
        _res(task, (tps[b], tRs[b], tangs[b]), qs[b], e[b], J[b], w)


@njit(**_JIT)
def ik_batch(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, err):
    """Damped least squares from every row of q (in place; ``manifolds.ik.solve_ik``).

    Returns the largest number of iterations a row used.
    """
    B, n = q.shape
    w = work(task, n)
    e, e2, J2, x, cand, A, M, y = w[14], w[15], w[16], w[17], w[18], w[19], w[20], w[21]
    J = np.empty(J2.shape)
    most = 0
    for b in range(B):
        target = (tps[b], tRs[b], tangs[b])
        _res(task, target, q[b], e, J, w)
        err[b] = _norm(e)
        lam, it = 1e-2, 0
        while err[b] > tol and lam < 1e8 and it < max_iter:
            it += 1
            _ik_system(J, 0.0 if err[b] < newton_zone else lam, A)
            _solve(A, e, x, M, y)
            for j in range(n):
                s = 0.0
                for i in range(x.shape[0]):
                    s += J[i, j] * x[i]
                cand[j] = q[b, j] - s
            _res(task, target, cand, e2, J2, w)
            e2n = _norm(e2)
            if e2n < err[b]:
                q[b], e[:], J[:, :], err[b] = cand, e2, J2, e2n
                lam = max(lam / 3.0, 1e-9)
            else:
                lam *= 4.0
        most = max(most, it)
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
