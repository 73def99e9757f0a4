"""Inverse kinematics on the kernel's lanes: many (seed, target) rows in lockstep, compiled.

The damped least-squares iteration of :func:`fault_tolerance.batch.numba_trace._ik_rows`
(:func:`fault_tolerance.manifolds.ik.solve_ik`), decision for decision, with its
arithmetic moved onto :data:`~fault_tolerance.batch.numba_kernel.LANES` rows at a time.
Each lane holds one row. One pass evaluates every lane's candidate: the residual's
Jacobian from the fused kernel's chain (:func:`.numba_chain.chain_block`, cos and sin on
the lanes), the task's rows (:func:`_task_lanes`); then each lane decides as the one-row
loop does (accept or reject, the damping, stop), and the accepted candidates, the systems
J J^T + damp I, their Cholesky solves and the next candidates are loops with the lanes
innermost. A row that stops (converged, stagnated, damped out, at the iteration limit)
gives its lane to the next row, so the lanes stay full until the rows run out; the last
few rows (``tail`` lanes or fewer, the seeds that converge slowly or not at all) continue
one row at a time from their state, where a pass's fixed cost would exceed theirs.

The one-row code evaluates the residual with the scalar chain of :mod:`.numba_task`
(libm's cos and sin) and solves by LU: the two differ by rounding (the same rows converge;
tests/manifolds/test_compiled.py). A system whose Cholesky factorization breaks down (a
pivot that is not positive: J J^T singular to rounding in a Newton step) marks its row;
the caller solves it again from its seed with the one-row code (least squares where
singular).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_chain import chain_block
from fault_tolerance.batch.numba_kernel import _JIT, LANES
from fault_tolerance.batch.numba_task import _inverse_left_jacobian, _log3


@njit(**_JIT)
def _rotations(R, tip, TR, nb, Rt, T):
    """Rt = R tip (the tip frames) and T = Rt TR^T (against the targets), (3, 3, L) each."""
    for i in range(3):
        for j in range(3):
            for b in range(nb):
                Rt[i, j, b] = ((R[i, 0, b] * tip[0, j] + R[i, 1, b] * tip[1, j])
                               + R[i, 2, b] * tip[2, j])
    for i in range(3):
        for j in range(3):
            for b in range(nb):
                T[i, j, b] = ((Rt[i, 0, b] * TR[j, 0, b] + Rt[i, 1, b] * TR[j, 1, b])
                              + Rt[i, 2, b] * TR[j, 2, b])


@njit(**_JIT)
def _logs(T, nb, phi, Jl, s):
    """Phi (3, L) = log3 of each lane's T and Jl (3, 3, L) its inverse left Jacobian.

    One lane at a time (:func:`.numba_task._log3`: atan2 and the branch near pi); ``s`` =
    (3 x 3, 3, 3 x 3) work arrays.
    """
    M, ph, J = s
    for b in range(nb):
        for i in range(3):
            for j in range(3):
                M[i, j] = T[i, j, b]
        _log3(M, ph)
        _inverse_left_jacobian(ph, J)
        for i in range(3):
            phi[i, b] = ph[i]
            for j in range(3):
                Jl[i, j, b] = J[i, j]


@njit(**_JIT)
def _task_lanes(kind, tip, R, p, W, tg, nb, e, w):
    """E (m, L) = f(q) - x of each lane; the orientation rows of W turned by Jl^-1.

    ``tg`` = the lanes' targets (positions (3, L), rotations (3, 3, L), planar angles
    (L,)); ``w`` the work of :func:`_lanes`. The arithmetic of :func:`.numba_task.residual`
    after its forward pass.
    """
    TP, TR, TA = tg
    Rt, T, phi, Jl, B3, s = w[0], w[1], w[2], w[3], w[4], w[5]
    n = W.shape[1]
    if kind == 1 or kind == 4:  # position, planar-position
        for r in range(e.shape[0]):
            for b in range(nb):
                e[r, b] = p[r, b] - TP[r, b]
        return
    _rotations(R, tip, TR, nb, Rt, T)
    if kind == 3:  # planar: x, y and the wrapped angle about z
        for b in range(nb):
            e[0, b], e[1, b] = p[0, b] - TP[0, b], p[1, b] - TP[1, b]
            angle = math.atan2(Rt[1, 0, b], Rt[0, 0, b]) - TA[b]
            e[2, b] = (angle + np.pi) % (2.0 * np.pi) - np.pi
        return
    _logs(T, nb, phi, Jl, s)
    rot = 3 if kind == 0 else 0
    for i in range(3):
        for j in range(n):
            for b in range(nb):
                B3[i, j, b] = ((Jl[i, 0, b] * W[rot, j, b] + Jl[i, 1, b] * W[rot + 1, j, b])
                               + Jl[i, 2, b] * W[rot + 2, j, b])
    for i in range(3):
        for j in range(n):
            for b in range(nb):
                W[rot + i, j, b] = B3[i, j, b]
        for b in range(nb):
            if kind == 0:
                e[i, b] = p[i, b] - TP[i, b]
            e[rot + i, b] = phi[i, b]


@njit(**_JIT)
def _norms(e, nb, out):
    """Out[b] = |e[:, b]| for the first nb lanes."""
    for b in range(nb):
        out[b] = 0.0
    for r in range(e.shape[0]):
        for b in range(nb):
            out[b] += e[r, b] * e[r, b]
    for b in range(nb):
        out[b] = math.sqrt(out[b])


@njit(**_JIT)
def _system(J, damp, nb, A):
    """The lower triangle of A = J J^T + damp I + 1e-14 tr(.) I of every lane (m, m, L)."""
    m, n = J.shape[0], J.shape[1]
    for i in range(m):
        for j in range(i + 1):
            for b in range(nb):
                A[i, j, b] = 0.0
            for k in range(n):
                for b in range(nb):
                    A[i, j, b] += J[i, k, b] * J[j, k, b]
    for b in range(nb):
        tr = 0.0
        for i in range(m):
            A[i, i, b] += damp[b]
            tr += A[i, i, b]
        for i in range(m):
            A[i, i, b] += 1e-14 * tr


@njit(**_JIT)
def _steps(J, e, damp, Q, nb, A, y, cand, ok):
    """Cand (L, n) = Q - J^T (J J^T + damp I + 1e-14 tr I)^-1 e of every lane, by Cholesky.

    ``ok[b]`` False where a pivot is not positive (the system singular to rounding).
    A (m, m, L) holds the factor, y (m, L) the solution.
    """
    m, n = J.shape[0], J.shape[1]
    _system(J, damp, nb, A)
    for b in range(nb):
        ok[b] = True
    for j in range(m):  # A = L L^T in the lower triangle
        for k in range(j):
            for b in range(nb):
                A[j, j, b] -= A[j, k, b] * A[j, k, b]
        for b in range(nb):
            d = A[j, j, b]
            ok[b] = ok[b] and d > 0.0
            A[j, j, b] = math.sqrt(d) if d > 0.0 else 1.0
        for i in range(j + 1, m):
            for k in range(j):
                for b in range(nb):
                    A[i, j, b] -= A[i, k, b] * A[j, k, b]
            for b in range(nb):
                A[i, j, b] /= A[j, j, b]
    for i in range(m):  # L y = e
        for b in range(nb):
            y[i, b] = e[i, b]
        for k in range(i):
            for b in range(nb):
                y[i, b] -= A[i, k, b] * y[k, b]
        for b in range(nb):
            y[i, b] /= A[i, i, b]
    for i in range(m - 1, -1, -1):  # L^T x = y
        for k in range(i + 1, m):
            for b in range(nb):
                y[i, b] -= A[k, i, b] * y[k, b]
        for b in range(nb):
            y[i, b] /= A[i, i, b]
    for j in range(n):
        for b in range(nb):
            s = 0.0
            for i in range(m):
                s += J[i, j, b] * y[i, b]
            cand[b, j] = Q[b, j] - s


@njit(**_JIT)
def _lanes(n, m, k):
    """The lane arrays of :func:`ik_lanes`: (chain work, task and step work, state).

    The state, every array with one entry per lane: ((next evaluations, points, steps'
    candidates) (L, n); (Jacobians of the evaluations, of the points (m, n, L), target
    rotations (3, 3, L)); (residuals of the evaluations, of the points (m, L), target
    positions (3, L)); (|e| at the points, damping, damping used, |e| of the evaluations,
    target angles) (L,); (row, iterations, fresh, accepted) (L,) int64; the steps' ok (L,)).
    """
    L = LANES
    chain = (np.empty((m, n, L)), np.empty((3, 3, L)), np.empty((3, L)), np.empty((k, 3, L)),
             np.empty((k, 3, L)), np.empty((3, 3, L)), np.empty((2, L)), np.empty((n, L)))
    work = (np.empty((3, 3, L)), np.empty((3, 3, L)), np.empty((3, L)), np.empty((3, 3, L)),
            np.empty((3, n, L)), (np.empty((3, 3)), np.empty(3), np.empty((3, 3))),
            np.empty((m, m, L)), np.empty((m, L)))
    st = ((np.empty((L, n)), np.empty((L, n)), np.empty((L, n))),
          (chain[0], np.empty((m, n, L)), np.empty((3, 3, L))),
          (np.empty((m, L)), np.empty((m, L)), np.empty((3, L))),
          (np.empty(L), np.empty(L), np.empty(L), np.empty(L), np.empty(L)),
          (np.empty(L, np.int64), np.zeros(L, np.int64), np.empty(L, np.int64),
           np.zeros(L, np.int64)),
          np.empty(L, np.bool_))
    return chain, work, st


@njit(**_JIT)
def ik_lanes(task, tps, tRs, tangs, q, tol, max_iter, newton_zone, stall, err, rest, start,
             tail):
    """Damped least squares from every row of q on the lanes (in place; see the module).

    ``stall`` = (relative reduction, floor) as :func:`.numba_trace._ik_rows`; ``err`` (B,)
    receives the final residual norms of the rows done here. The rows left for the one-row
    code are marked in ``rest`` (B,) with their state in ``start`` = (damping, iterations
    done) (B,) each: 1 a row whose system broke down (q keeps its seed, start 1e-2 and 0),
    2 a row still running when no more rows were waiting and ``tail`` or fewer lanes were
    in use (a lane's fixed cost then exceeds a row's: q holds its point). Returns the
    largest number of iterations a row used here.
    """
    plan, tip, kind, rows = task
    B, n = q.shape
    chain, work, st = _lanes(n, rows.shape[0], max(plan[7].shape[0], 1))
    W, R, p, ax, org, T3, cs, qb = chain
    Qc = st[0][0]
    tg = (st[2][2], st[1][2], st[3][4])
    targets = (tps, tRs, tangs)
    scale = np.ones(n)
    nxt, nb, most = 0, 0, 0
    while nb < LANES and nxt < B:
        _load(nb, nxt, q, targets, st)
        nb, nxt = nb + 1, nxt + 1
    while nb:
        chain_block(plan, Qc, 0, nb, rows, scale, W, R, p, ax, org, T3, cs, qb)
        _task_lanes(kind, tip, R, p, W, tg, nb, st[2][0], work)
        _norms(st[2][0], nb, st[3][3])
        nb, nxt, most = _decide(nb, nxt, most, q, targets, st, err, (tol, max_iter, newton_zone,
                                                                     stall[0], stall[1]))
        _blend(nb, st)
        if nxt == B and nb <= tail:
            _hand_off(nb, q, st, rest, start)
            break
        _steps(st[1][1], st[2][1], st[3][2], st[0][1], nb, work[6], work[7], st[0][2], st[5])
        nb, nxt = _take_steps(nb, nxt, q, targets, st, rest, start)
    return most


@njit(**_JIT)
def _hand_off(nb, q, st, rest, start):
    """The rows still on the lanes, marked 2 with their point and state for the one-row code.

    After :func:`_decide` a running lane has counted the iteration it is about to take; the
    one-row loop counts it again as it takes it.
    """
    Qx = st[0][1]
    lam = st[3][1]
    slot, it, fresh = st[4][0], st[4][1], st[4][2]
    for b in range(nb):
        row = slot[b]
        rest[row] = 2
        if fresh[b]:  # loaded and not evaluated: from its seed
            start[0][row], start[1][row] = 1e-2, 0
            continue
        for j in range(q.shape[1]):
            q[row, j] = Qx[b, j]
        start[0][row], start[1][row] = lam[b], it[b] - 1


@njit(**_JIT)
def _decide(nb, nxt, most, q, targets, st, err, rule):
    """Each lane's decision on its evaluation, as the one-row loop's; rows that stop leave.

    ``rule`` = (tol, max_iter, newton_zone, stall fraction, stall floor). Sets each lane's
    ``accepted`` (its evaluation becomes its point in :func:`_blend`) and the damping of
    its next step. Returns (lanes in use, next row, most iterations).
    """
    tol, max_iter, newton_zone, stall, floor = rule
    Qc, Qx = st[0][0], st[0][1]
    xn, lam, damp, en = st[3][0], st[3][1], st[3][2], st[3][3]
    slot, it, fresh, acc = st[4]
    b = 0
    while b < nb:
        stop = False
        acc[b] = 0
        if fresh[b]:
            fresh[b] = 0
            acc[b] = 1
            xn[b], lam[b], it[b] = en[b], 1e-2, 0
        elif en[b] < xn[b]:
            stop = en[b] > floor and xn[b] - en[b] <= stall * xn[b]
            acc[b] = 1
            xn[b], lam[b] = en[b], max(lam[b] / 3.0, 1e-9)
        else:
            lam[b] *= 4.0
        if stop or not (xn[b] > tol and lam[b] < 1e8 and it[b] < max_iter):
            row = slot[b]
            done = Qc if acc[b] else Qx
            for j in range(q.shape[1]):
                q[row, j] = done[b, j]
            err[row] = xn[b]
            most = max(most, it[b])
            nb, nxt, b = _free(b, nb, nxt, q, targets, st)
            continue
        it[b] += 1
        damp[b] = 0.0 if xn[b] < newton_zone else lam[b]
        b += 1
    return nb, nxt, most


@njit(**_JIT)
def _blend(nb, st):
    """The accepted lanes' evaluations become their points: q, Jacobian and residual."""
    Qc, Qx = st[0][0], st[0][1]
    W, Jx = st[1][0], st[1][1]
    ec, ex = st[2][0], st[2][1]
    acc = st[4][3]
    for j in range(Qc.shape[1]):
        for b in range(nb):
            if acc[b]:
                Qx[b, j] = Qc[b, j]
    for i in range(W.shape[0]):
        for j in range(W.shape[1]):
            for b in range(nb):
                Jx[i, j, b] = W[i, j, b] if acc[b] else Jx[i, j, b]
        for b in range(nb):
            ex[i, b] = ec[i, b] if acc[b] else ex[i, b]


@njit(**_JIT)
def _load(b, row, q, targets, st):
    """Row ``row``'s seed and target into lane b, its seed evaluated in the next pass."""
    tps, tRs, tangs = targets
    Qc, TR, TP, TA = st[0][0], st[1][2], st[2][2], st[3][4]
    slot, fresh, acc = st[4][0], st[4][2], st[4][3]
    for j in range(q.shape[1]):
        Qc[b, j] = q[row, j]
    for i in range(3):
        TP[i, b] = tps[row, i]
        for j in range(3):
            TR[i, j, b] = tRs[row, i, j]
    TA[b] = tangs[row]
    slot[b], fresh[b], acc[b] = row, 1, 0


@njit(**_JIT)
def _move(src, dst, st):
    """Lane src's whole state into lane dst."""
    for a in st[0]:
        for j in range(a.shape[1]):
            a[dst, j] = a[src, j]
    for a in st[1]:
        for i in range(a.shape[0]):
            for j in range(a.shape[1]):
                a[i, j, dst] = a[i, j, src]
    for a in st[2]:
        for i in range(a.shape[0]):
            a[i, dst] = a[i, src]
    for a in st[3]:
        a[dst] = a[src]
    for a in st[4]:
        a[dst] = a[src]
    st[5][dst] = st[5][src]


@njit(**_JIT)
def _free(b, nb, nxt, q, targets, st):
    """Lane b's row is done: the next row takes the lane, or the last lane moves into it.

    Returns (lanes in use, next row, the lane to decide next): a new row is decided after
    its first evaluation (the next lane follows), a moved lane at b is still to decide.
    """
    if nxt < q.shape[0]:
        _load(b, nxt, q, targets, st)
        return nb, nxt + 1, b + 1
    nb -= 1
    if b < nb:
        _move(nb, b, st)
    return nb, nxt, b


@njit(**_JIT)
def _take_steps(nb, nxt, q, targets, st, rest, start):
    """The steps' candidates become the lanes' next evaluations.

    A fresh lane keeps its seed; a lane whose system broke down marks its row 1 in ``rest``
    (from its seed: ``start`` 1e-2 and 0) and frees the lane. Returns (lanes in use, next
    row).
    """
    Qc, cand = st[0][0], st[0][2]
    slot, fresh = st[4][0], st[4][2]
    ok = st[5]
    b = 0
    while b < nb:
        if fresh[b]:
            b += 1
        elif not ok[b]:
            rest[slot[b]] = 1
            start[0][slot[b]], start[1][slot[b]] = 1e-2, 0
            nb, nxt, b = _free(b, nb, nxt, q, targets, st)
        else:
            for j in range(Qc.shape[1]):
                Qc[b, j] = cand[b, j]
            b += 1
    return nb, nxt
