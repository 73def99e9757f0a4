"""sigma_min of the compiled kernel: the certified squarings of :mod:`.sigma_min`, compiled.

The arithmetic of :func:`fault_tolerance.batch.sigma_min.sigma_min` (X = M^-1 by forward
substitution, A0 = X^T X / ||X||_F^2, the squarings of :data:`~fault_tolerance.batch.
sigma_min.SQUARINGS`, the Kato-Temple certificate) on a block of configurations; the
members the first certificate leaves undecided (17 % of random Panda configurations) are
squared on together, 64 at a time, from a per-thread queue (:func:`sigma_queued`,
:func:`sigma_drain`), or compacted row by row within the block (:func:`sigma_block`, for
rank's deletions). Cheaper than the numpy arithmetic in two ways: the squarings compute the
upper triangle only, and the matrices are zero-padded to :data:`MS` x :data:`MS` (extra
zero eigenvalues: lambda_max, the trace and every sum are unchanged) so that every loop
over the matrix indices has a constant trip count, which LLVM unrolls to vectorize the
loop over the configurations around it with the sums in registers (measured: a 6 x 6
squaring 4.5 instead of 14.7 ns per configuration). Testing the certificate after every
squaring (each member stopping at its first certified power: 3.3 squarings on average
instead of 4.5 on random Panda configurations) was measured slower, 183 against 109 ns
per configuration: the tests and the packing cost more than the squarings they save.

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fault_tolerance.batch.sigma_min import CERTIFY, SQUARINGS

#: Configurations per block (the innermost axis of every work array).
LANES = 256
#: Largest task dimension m of the compiled kernel (the padded size of its m x m matrices).
MS = 6
_TINY = float(np.finfo(float).tiny)
_EPS = float(np.finfo(float).eps)
#: Options of every compiled function: cached on disk (compiled once per installation),
#: no GIL, IEEE division (x / 0 = inf, as numpy; also what lets LLVM vectorize divisions).
_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@njit(**_JIT)
def _lower(W, a, m, nb, flag, M):
    """M (MS, MS, L) = R^T of the factor (W below the diagonal, -a on it), padded with I.

    Flagged members get M = I. Only the lower triangle is written (and read).
    """
    for i in range(MS):
        for k in range(i):
            if i < m:
                for b in range(nb):
                    M[i, k, b] = 0.0 if flag[b] else W[i, k, b]
            else:
                M[i, k, :nb] = 0.0
        if i < m:
            for b in range(nb):
                M[i, i, b] = 1.0 if flag[b] else -a[i, b]
        else:
            M[i, i, :nb] = 1.0


@njit(**_JIT)
def _inverse(W, a, m, nb, flag, X, tr, M):
    """X = M^-1 (lower triangular, zero-padded) and tr = ||X||_F^2, M = R^T of the factor.

    :func:`fault_tolerance.batch.sigma_min._lower_inverse` (the same order of the sums);
    flagged members get M = I. M (the padded factor, :func:`_lower`) is work space. Every
    loop over the matrix indices has the constant trip count MS (unrolled), inside one
    loop over the lanes (vectorized); the padding rows are set to zero after.
    """
    _lower(W, a, m, nb, flag, M)
    for b in range(nb):
        for i in range(MS):
            d = 1.0 / M[i, i, b]
            X[i, i, b] = d
            for j in range(i):
                s = 0.0
                for k in range(j, i):  # X[k, j] = 0 for k < j: the same sum
                    s += M[i, k, b] * X[k, j, b]
                X[i, j, b] = -s * d
    for i in range(m, MS):
        X[i, :, :nb] = 0.0
    for b in range(nb):
        t = 0.0
        for i in range(MS):
            s = 0.0
            for j in range(i + 1):
                s += X[i, j, b] * X[i, j, b]
            t += s
        tr[b] = t


@njit(**_JIT)
def _unit_gram(X, m, nb, flag, A0, tr, scale):
    """A0 = X^T X / tr (MS, MS, L); members whose X over- or underflows are flagged."""
    for b in range(nb):
        t = tr[b]
        if not (np.isfinite(t) and t >= _TINY):
            flag[b] = True
            tr[b] = 1.0
            for i in range(m):
                for j in range(m):
                    X[i, j, b] = 1.0 if i == j else 0.0
    for b in range(nb):
        scale[b] = 1.0 / np.sqrt(tr[b])
    for i in range(m):
        for j in range(i + 1):
            for b in range(nb):
                X[i, j, b] *= scale[b]
    for j in range(MS):
        for i in range(j + 1):
            for b in range(nb):
                s = 0.0
                for k in range(j, MS):
                    s += X[k, i, b] * X[k, j, b]
                A0[i, j, b] = s
                A0[j, i, b] = s


@njit(**_JIT)
def _square(A, S, cnt):
    """S = A A for the first ``cnt`` lanes of symmetric (MS, MS, L) matrices (upper, mirrored)."""
    for i in range(MS):
        for j in range(i, MS):
            for b in range(cnt):
                s = 0.0
                for k in range(MS):
                    s += A[i, k, b] * A[k, j, b]
                S[i, j, b] = s
                S[j, i, b] = s


@njit(**_JIT)
def _column(A, x, kb, best, cnt):
    """The column of A with the largest diagonal (the first of equals) into x (MS, L)."""
    for b in range(cnt):
        best[b] = A[0, 0, b]
        kb[b] = 0
    for k in range(1, MS):
        for b in range(cnt):
            d = A[k, k, b]
            more = d > best[b]
            best[b] = d if more else best[b]
            kb[b] = k if more else kb[b]
    for i in range(MS):  # selects, not a gather A[kb[b], i, b]
        for b in range(cnt):
            v = A[0, i, b]
            for k in range(1, MS):
                v = A[k, i, b] if kb[b] == k else v
            x[i, b] = v


@njit(**_JIT)
def _temple(A0, A, m, cnt, p, theta, ok, x, y, tw, kb):
    """:func:`fault_tolerance.batch.sigma_min._temple` on the first ``cnt`` lanes.

    A = A0^(2^p); ``tw`` (6, L) and ``kb`` (L,) are work space. Each loop over the lanes
    touches a few arrays only (LLVM vectorizes a loop only when it can check the arrays'
    overlap in a few comparisons), with the sums in the order of the numpy kernel.
    """
    best, xx, yy, tr, beta = tw[0], tw[1], tw[3], tw[4], tw[5]
    _column(A, x, kb, best, cnt)
    for i in range(MS):
        for b in range(cnt):
            yi = 0.0
            for j in range(MS):
                yi += A0[i, j, b] * x[j, b]
            y[i, b] = yi
    for b in range(cnt):
        sxx, sxy = 0.0, 0.0
        for i in range(MS):
            sxx += x[i, b] * x[i, b]
            sxy += x[i, b] * y[i, b]
        xx[b] = sxx
        theta[b] = sxy / sxx
    for b in range(cnt):
        syy, st = 0.0, 0.0
        for i in range(MS):
            syy += y[i, b] * y[i, b]
            st += A[i, i, b]
        yy[b] = syy
        tr[b] = st
    for b in range(cnt):
        best[b] = theta[b]  # theta^(2^p) below
    for _ in range(p):
        for b in range(cnt):
            best[b] *= best[b]
    margin = 4.0 * (2 ** p) * m * m * _EPS
    for b in range(cnt):
        beta[b] = max(tr[b] - best[b], 0.0) + margin * tr[b]
    for _ in range(p):
        for b in range(cnt):
            beta[b] = np.sqrt(beta[b])
    for b in range(cnt):
        th = theta[b]
        eps2 = max(yy[b] / xx[b] - th * th, 0.0) + 8.0 * m * _EPS * th * th
        ok[b] = (th > beta[b]) & (eps2 <= CERTIFY * th * (th - beta[b]))


@njit(**_JIT)
def _compact(A, A0, lane, cnt):
    """Lanes lane[0] < lane[1] < ... of A and A0 moved to lanes 0 .. cnt - 1, row by row.

    (One lane of an (MS, MS, L) array is 36 cache lines; a row of lanes is contiguous.)
    """
    for i in range(MS):
        for j in range(MS):
            for c in range(cnt):
                A[i, j, c] = A[i, j, lane[c]]
                A0[i, j, c] = A0[i, j, lane[c]]


@njit(**_JIT)
def _first_stage(W, a, nb, flag, sigma, X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb):
    """The first certificate (A0^(2^first)) of the block's unflagged members.

    Certified members get ``sigma``; returns (cnt, A, S): A holds A0^(2^first) of every
    lane, lane[0 .. cnt - 1] are the undecided members' lanes (ascending), S is the other
    buffer of the squarings. Flagged lanes are computed along (their M is I) and skipped.
    """
    m = W.shape[0]
    _inverse(W, a, m, nb, flag, X, tr, S)
    _unit_gram(X, m, nb, flag, A0, tr, theta)
    first = SQUARINGS[0]
    _square(A0, A, nb)
    for _ in range(first - 1):
        _square(A, S, nb)
        A, S = S, A
    _temple(A0, A, m, nb, first, theta, ok, x, y, tw, kb)
    keep = 0
    for b in range(nb):
        if flag[b]:
            continue
        if ok[b]:
            sigma[b] = 1.0 / np.sqrt(tr[b] * theta[b])
        else:
            lane[keep] = b
            keep += 1
    return keep, A, S


@njit(**_JIT)
def _last_stage(A0, A, S, m, cnt, theta, ok, x, y, tw, kb):
    """The squarings from A0^(2^first) (in A) to A0^(2^last) and their certificate (ok).

    The members the certificate still leaves undecided get ``eigvalsh`` of their A0, as
    in the numpy kernel (:func:`fault_tolerance.batch.sigma_min._lambda_max_unit`); ok
    stays False only where that is not a positive number.
    """
    first, last = SQUARINGS
    for _ in range(last - first):
        _square(A, S, cnt)
        A, S = S, A
    _temple(A0, A, m, cnt, last, theta, ok, x, y, tw, kb)
    for c in range(cnt):
        if not ok[c]:
            theta[c] = _eig_max(A0, m, c)
            ok[c] = np.isfinite(theta[c]) and theta[c] > 0.0


@njit(**_JIT)
def _eig_max(A0, m, c):
    """The largest eigenvalue of lane c's symmetric m x m matrix of A0 (MS, MS, L)."""
    a = np.empty((m, m))
    for i in range(m):
        for j in range(m):
            a[i, j] = A0[i, j, c]
    return np.linalg.eigvalsh(a)[m - 1]


@njit(**_JIT)
def sigma_block(W, a, nb, flag, sigma, X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb):
    """sigma_min (task units) of the block's unflagged members, certified; else flagged.

    ``W`` and ``a`` hold the Householder factor (M = R^T: W below the diagonal, -a on it);
    X, A0, A, S are (MS, MS, L) work arrays whose padding is zero. The members the first
    certificate leaves undecided are squared on in place (:func:`sigma_queued` collects
    them over blocks instead).
    """
    cnt, A, S = _first_stage(W, a, nb, flag, sigma, X, A0, A, S, tr, theta, ok, x, y, lane,
                             tw, kb)
    if cnt == 0:
        return
    _compact(A, A0, lane, cnt)
    _last_stage(A0, A, S, W.shape[0], cnt, theta, ok, x, y, tw, kb)
    for c in range(cnt):
        b = lane[c]
        if ok[c]:
            sigma[b] = 1.0 / np.sqrt(tr[b] * theta[c])
        else:
            flag[b] = True


@njit(**_JIT)
def sigma_queue():
    """The queue of :func:`sigma_queued`: (A, A0, S, tr, member index, count)."""
    L = LANES
    return (np.zeros((MS, MS, L)), np.zeros((MS, MS, L)), np.zeros((MS, MS, L)), np.empty(L),
            np.empty(L, np.int64), np.zeros(1, np.int64))


@njit(**_JIT)
def sigma_queued(W, a, nb, lo, flag, sigma, work, queue):
    """:func:`sigma_block` of members lo .. lo + nb - 1 (``flag``, ``sigma`` the whole (B,)).

    The members the first certificate leaves undecided (17 % of random Panda
    configurations) go to ``queue`` (:func:`sigma_queue`), whose full lanes are squared on
    together (:func:`sigma_drain`; the last call must be followed by one): squaring them
    in each block on its few lanes cost more than the whole first stage.
    """
    X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb = work
    cnt, A, S = _first_stage(W, a, nb, flag[lo:lo + nb], sigma[lo:lo + nb], X, A0, A, S, tr,
                             theta, ok, x, y, lane, tw, kb)
    QA, QA0, _, qtr, qidx, qn = queue
    if qn[0] + cnt > LANES:
        sigma_drain(queue, W.shape[0], flag, sigma, work)
    k = qn[0]
    for i in range(MS):  # row by row (one lane is 36 cache lines)
        for j in range(MS):
            for c in range(cnt):
                QA[i, j, k + c] = A[i, j, lane[c]]
                QA0[i, j, k + c] = A0[i, j, lane[c]]
    for c in range(cnt):
        qtr[k + c] = tr[lane[c]]
        qidx[k + c] = lo + lane[c]
    qn[0] = k + cnt


@njit(**_JIT)
def sigma_drain(queue, m, flag, sigma, work):
    """The last stage of the queued members: sigma_min certified, else flagged; queue emptied."""
    _, _, _, _, _, theta, ok, x, y, _, tw, kb = work
    QA, QA0, QS, qtr, qidx, qn = queue
    cnt = qn[0]
    if cnt == 0:
        return
    _last_stage(QA0, QA, QS, m, cnt, theta, ok, x, y, tw, kb)
    for c in range(cnt):
        if ok[c]:
            sigma[qidx[c]] = 1.0 / np.sqrt(qtr[c] * theta[c])
        else:
            flag[qidx[c]] = True
    qn[0] = 0
