"""sigma_min of the compiled kernel: the certified squarings of :mod:`.sigma_min`, compiled.

The arithmetic of :func:`fault_tolerance.batch.sigma_min.sigma_min` (X = M^-1 by forward
substitution, A0 = X^T X / ||X||_F^2, the squarings of :data:`~fault_tolerance.batch.
sigma_min.SQUARINGS`, the Kato-Temple certificate) on a block of configurations; the
members the first certificate leaves undecided are packed to the front of the lanes and
squared on. Cheaper than the numpy arithmetic in two ways: the squarings compute the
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
def _temple(A0, A, m, cnt, p, theta, ok, x, y, tw, kb):
    """:func:`fault_tolerance.batch.sigma_min._temple` on the first ``cnt`` lanes.

    A = A0^(2^p); ``tw`` (6, L) and ``kb`` (L,) are work space.
    """
    best, xx, xy, yy, tr, beta = tw[0], tw[1], tw[2], tw[3], tw[4], tw[5]
    for b in range(cnt):
        best[b] = A[0, 0, b]
        kb[b] = 0
    for k in range(1, MS):
        for b in range(cnt):
            if A[k, k, b] > best[b]:
                best[b] = A[k, k, b]
                kb[b] = k
    for i in range(MS):
        for b in range(cnt):
            x[i, b] = A[kb[b], i, b]
    for b in range(cnt):
        sxx, sxy, syy, st = 0.0, 0.0, 0.0, 0.0
        for i in range(MS):
            yi = 0.0
            for j in range(MS):
                yi += A0[i, j, b] * x[j, b]
            sxx += x[i, b] * x[i, b]
            sxy += x[i, b] * yi
            syy += yi * yi
            st += A[i, i, b]
        xx[b], xy[b], yy[b], tr[b] = sxx, sxy, syy, st
        theta[b] = sxy / sxx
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
        ok[b] = th > beta[b] and eps2 <= CERTIFY * th * (th - beta[b])


@njit(**_JIT)
def _pack(A, A0, c, keep):
    """Move lane c of A and A0 to lane ``keep`` (keep < c)."""
    for i in range(MS):
        for j in range(MS):
            A[i, j, keep] = A[i, j, c]
            A0[i, j, keep] = A0[i, j, c]


@njit(**_JIT)
def sigma_block(W, a, nb, flag, sigma, X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb):
    """sigma_min (task units) of the block's unflagged members, certified; else flagged.

    ``W`` and ``a`` hold the Householder factor (M = R^T: W below the diagonal, -a on it);
    X, A0, A, S are (MS, MS, L) work arrays whose padding is zero.
    """
    m = W.shape[0]
    _inverse(W, a, m, nb, flag, X, tr, S)
    _unit_gram(X, m, nb, flag, A0, tr, theta)
    cnt = 0
    for b in range(nb):
        if not flag[b]:
            lane[cnt] = b
            if cnt != b:
                for i in range(MS):
                    for j in range(MS):
                        A0[i, j, cnt] = A0[i, j, b]
            cnt += 1
    first, last = SQUARINGS
    _square(A0, A, cnt)
    for p in range(2, last + 1):
        _square(A, S, cnt)
        A, S = S, A
        if p != first and p != last:
            continue
        _temple(A0, A, m, cnt, p, theta, ok, x, y, tw, kb)
        keep = 0
        for c in range(cnt):
            b = lane[c]
            if ok[c]:
                sigma[b] = 1.0 / np.sqrt(tr[b] * theta[c])
            else:
                lane[keep] = b
                if keep != c:
                    _pack(A, A0, c, keep)
                keep += 1
        cnt = keep
        if cnt == 0:
            return
    for c in range(cnt):
        flag[lane[c]] = True
