"""The batch kernel compiled with numba: Householder factor -> rho -> worst case, w, sigma_min.

The arithmetic of :mod:`fault_tolerance.batch.factor`, :mod:`fault_tolerance.batch.kernel`
and :mod:`fault_tolerance.batch.sigma_min`, written as loops over a block of
:data:`LANES` configurations on the innermost axis (every loop over the configurations is
a straight elementwise loop, which LLVM turns into SIMD instructions) and threaded over
groups of blocks (``prange``; the compiled code releases the GIL). Only the members the
numpy kernel decides in its plain path are decided here: a member with a row norm outside
(TINY_ROW, HUGE_ROW), in the rank test's band, singular, or with a sigma_min the
certificate leaves undecided after the last squaring is flagged, and
:mod:`fault_tolerance.batch.compiled` hands the flagged members to the numpy kernel.

This module imports numba; only :mod:`fault_tolerance.batch.compiled` imports it, when the
compiled kernel is first used (numba's own import costs ~0.2 s).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fault_tolerance.batch.factor import HUGE_ROW, TINY_ROW
from fault_tolerance.batch.numba_deletion import deletions_block
from fault_tolerance.batch.numba_reflect import basis, reflect
from fault_tolerance.batch.numba_sigma import _JIT, LANES, MS, sigma_queued
from fault_tolerance.core.numerics import MINOR_EPS, RANK_RTOL, TIE_TOL

_TINY = float(np.finfo(float).tiny)


@njit(**_JIT)
def _clip_rho(v: float) -> float:
    """Rho of a minor: :func:`fault_tolerance.core.numerics.rho_from_minors` of one value.

    A select, not a branch (the loops over the lanes that call it vectorize).
    """
    root = np.sqrt(min(v, 1.0))
    return 0.0 if v < MINOR_EPS else root


@njit(**_JIT)
def _householder(W, nb, nr, piv, tau, a, acc):
    """Householder QR of the block's J^T in place (W (m, n, L)); False where not plain.

    The arithmetic of :func:`fault_tolerance.batch.factor.factor_batch_last` for members
    whose row norms ``nr`` are in (TINY_ROW, HUGE_ROW); the others are replaced by the
    identity rows (their results are discarded) and reported in the returned (L,) mask.
    """
    m, n, _ = W.shape
    plain = np.ones(W.shape[2], dtype=np.bool_)
    for i in range(m):
        for b in range(nb):
            acc[b] = 0.0
        for j in range(n):
            for b in range(nb):
                acc[b] += W[i, j, b] * W[i, j, b]
        for b in range(nb):
            nr[i, b] = np.sqrt(acc[b])
            if not (nr[i, b] > TINY_ROW and nr[i, b] < HUGE_ROW):
                plain[b] = False
    for b in range(nb):
        if not plain[b]:
            for i in range(m):
                nr[i, b] = 1.0
                for j in range(n):
                    W[i, j, b] = 1.0 if i == j else 0.0
    for k in range(m):
        for b in range(nb):
            acc[b] = 0.0
        for j in range(k, n):
            for b in range(nb):
                acc[b] += W[k, j, b] * W[k, j, b]
        for b in range(nb):
            nx = np.sqrt(acc[b])
            piv[k, b] = nx
            ak = np.copysign(nx, W[k, k, b])
            a[k, b] = ak
            x0 = W[k, k, b] + ak
            W[k, k, b] = x0
            t = max(ak * x0, _TINY)
            tau[k, b] = 1.0 / t
        for i in range(k + 1, m):
            reflect(W, k, W[i], nb, tau, acc)
    return plain


@njit(**_JIT)
def _rank_and_w(nb, nr, piv, plain, rtol, flag, w_out):
    """The pivots' rank decision (members not surely regular are flagged) and w = prod(pivots)."""
    m = nr.shape[0]
    limit = rtol * float(m) ** (m / 2.0)
    for b in range(nb):
        least = np.inf
        prod = 1.0
        w = 1.0
        for k in range(m):
            d = piv[k, b] / nr[k, b]
            least = min(least, d)
            prod *= d
            w *= nr[k, b] * d
        w_out[b] = w
        if not plain[b] or least <= rtol or not prod > limit:
            flag[b] = True


@njit(**_JIT)
def _singles(N, nb, diag, rr, best, at, worst, which, rho1):
    """The rho of every single failure (diag = |N_i|^2) and the worst of them (f = 1).

    Every loop over the lanes is branch-free (a select), so it vectorizes.
    """
    r, n, _ = N.shape
    for b in range(nb):
        best[b] = np.inf
        at[b] = 0
    for i in range(n):
        for b in range(nb):
            diag[i, b] = 0.0
        for c in range(r):
            for b in range(nb):
                diag[i, b] += N[c, i, b] * N[c, i, b]
        for b in range(nb):
            v = _clip_rho(diag[i, b])
            rr[i, b] = v
            best[b] = min(v, best[b])
    for i in range(n - 1, -1, -1):  # the first within TIE_TOL of the smallest (first_worst)
        for b in range(nb):
            at[b] = i if rr[i, b] <= best[b] + TIE_TOL else at[b]
    for b in range(nb):
        worst[b, 0] = best[b]
        which[b, 0] = at[b]
        for i in range(n):
            rho1[b, i] = rr[i, b]


@njit(**_JIT)
def _levels(N, nb, K, sub2, sub3, diag, P, worst, which, rho1, rr, best, at):
    """The rho of every single failure, and the worst rho and its subset for f = 1..K <= 3.

    The subset named is the first within ``TIE_TOL`` of the smallest
    (:func:`fault_tolerance.core.numerics.first_worst`, two passes over the level's values),
    so ties that rounding breaks name the joints :func:`ft.analyze` names, even where
    near-ties form a chain longer than ``TIE_TOL``.
    """
    r, n, _ = N.shape
    _singles(N, nb, diag, rr, best, at, worst, which, rho1)
    if K < 2:
        return
    for i in range(n):
        P[i, i, :nb] = diag[i, :nb]
        for j in range(i + 1, n):
            for b in range(nb):
                P[i, j, b] = 0.0
            for c in range(r):
                for b in range(nb):
                    P[i, j, b] += N[c, i, b] * N[c, j, b]
            for b in range(nb):
                P[j, i, b] = P[i, j, b]
    vals = np.empty(max(sub2.shape[0], sub3.shape[0], 1))
    for f in range(2, K + 1):
        if f > r:
            for b in range(nb):
                worst[b, f - 1] = 0.0
                which[b, f - 1] = 0
            continue
        for b in range(nb):
            best = np.inf
            C = sub2.shape[0] if f == 2 else sub3.shape[0]
            if f == 2:
                for s in range(C):
                    i, j = sub2[s, 0], sub2[s, 1]
                    v = _clip_rho(P[i, i, b] * P[j, j, b] - P[i, j, b] ** 2)
                    vals[s] = v
                    best = min(v, best)
            else:
                for s in range(C):
                    i, j, k = sub3[s, 0], sub3[s, 1], sub3[s, 2]
                    ea, eb, ec = P[i, i, b], P[j, j, b], P[k, k, b]
                    x, y, z = P[i, j, b], P[i, k, b], P[j, k, b]
                    v = _clip_rho(ea * (eb * ec - z * z) + x * (y * z - x * ec)
                                  + y * (x * z - eb * y))
                    vals[s] = v
                    best = min(v, best)
            at = 0
            for s in range(C):  # the first within TIE_TOL of the smallest (first_worst)
                if vals[s] <= best + TIE_TOL:
                    at = s
                    break
            worst[b, f - 1] = best
            which[b, f - 1] = at


@njit(**_JIT)
def _work(m, n, K):
    """The per-thread work arrays of one group of blocks (allocated once per group).

    The sigma_min arrays are (MS, MS, L) for any m <= MS, zero-padded (see
    :mod:`fault_tolerance.batch.numba_sigma`).
    """
    L = LANES
    f64 = np.float64
    return (np.empty((m, L)), np.empty((m, L)), np.empty((m, L)), np.empty((m, L)),
            np.empty(L), np.empty((max(n - m, 1), n, L)), np.empty((n, L)),
            np.empty((n, n, L)) if K >= 2 else np.empty((1, 1, L)),
            np.zeros((MS, MS, L), f64), np.zeros((MS, MS, L)), np.zeros((MS, MS, L)),
            np.zeros((MS, MS, L)), np.empty(L), np.empty(L), np.empty(L, np.bool_),
            np.zeros((MS, L)), np.zeros((MS, L)), np.empty(L, np.int64), np.empty((6, L)),
            np.empty(L, np.int64), np.empty((n, L)), np.empty(L), np.empty(L, np.int64))


@njit(**_JIT)
def kernel_block(W, nb, lo, K, sv, sub2, sub3, work, worst, which, rho1, sigma, w, flag,
                 post, dwork, queue):
    """Every output of members lo .. lo + nb - 1 from their Jacobians in W (m, n, L), in place.

    ``post`` (B, n) with rows: also sigma_min(J_-i) of every deleted column
    (:mod:`.numba_deletion`, with the work ``dwork``). sigma_min's undecided members wait
    in ``queue`` (:func:`~fault_tolerance.batch.numba_sigma.sigma_queued`): after the last
    block, :func:`~fault_tolerance.batch.numba_sigma.sigma_drain` decides them.
    """
    nr, piv, tau, a, acc, N, diag, P, X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb = work[:20]
    rr, best, at = work[20:]
    m = W.shape[0]
    hi = lo + nb  # the block's rows of the outputs, as views: no index arithmetic in loops
    fl, wb = flag[lo:hi], w[lo:hi]
    plain = _householder(W, nb, nr, piv, tau, a, acc)
    _rank_and_w(nb, nr, piv, plain, RANK_RTOL, fl, wb)
    basis(W, nb, tau, N, m, acc)
    _levels(N, nb, K, sub2, sub3, diag, P, worst[lo:hi], which[lo:hi], rho1[lo:hi], rr, best,
            at)
    if sv:
        sigma_queued(W, a, nb, lo, flag, sigma, work[8:20], queue)
    if post.shape[0]:
        deletions_block(W, a, tau, diag, nb, fl, post[lo:hi], dwork,
                        (X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb), acc)


@njit(**_JIT)
def stack_block(J, lo, nb, W):
    """Members lo .. lo + nb - 1 of a (B, m, n) stack into the work array W (m, n, L)."""
    _, m, n = J.shape
    Jb = J[lo:lo + nb]
    for b in range(nb):
        for i in range(m):
            for j in range(n):
                W[i, j, b] = Jb[b, i, j]
