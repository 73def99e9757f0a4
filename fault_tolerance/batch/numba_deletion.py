"""sigma_min(J_-i) of every deleted column in the compiled kernel (rank's post_smin).

The QR row deletion of :mod:`fault_tolerance.batch.deletion` on a block of configurations:
from the block's Householder factor J^T = [U N] [R; 0] (U by the reflections, as the null
basis), for each joint i the m plane rotations driven by (U_i, rho_i) that turn [R; 0] into
an upper Hessenberg H, and the certified sigma_min (:func:`~fault_tolerance.batch.
numba_sigma.sigma_block`) of the m x m triangular H[1:]. Members whose sigma_min the
certificate leaves undecided are flagged (the numpy kernel and
:func:`~fault_tolerance.batch.deletion.deleted_sigma_min` redo them).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_reflect import basis
from fault_tolerance.batch.numba_sigma import _JIT, LANES, sigma_block


@njit(**_JIT)
def deletion_work(m, n):
    """(U, T, q, W2, a2, flags, sigmas) of one thread group."""
    L = LANES
    return (np.empty((m, n, L)), np.empty((m + 1, m, L)), np.empty((m + 1, L)),
            np.zeros((m, m, L)), np.empty((m, L)), np.empty(L, np.bool_), np.empty(L))


@njit(**_JIT)
def _delete_row(W, a, U, diag, i, nb, T, q, W2, a2):
    """The lower factor of J_-i (joint i deleted) into W2 (below the diagonal) and -a2."""
    m = W.shape[0]
    for k in range(m):  # T = [R; 0], R = M^T: R_kj = W[j, k] (j > k), R_kk = -a_k
        for j in range(m):
            for b in range(nb):
                T[k, j, b] = W[j, k, b] if j > k else (-a[k, b] if j == k else 0.0)
        for b in range(nb):
            q[k, b] = U[k, i, b]
    for j in range(m):
        for b in range(nb):
            T[m, j, b] = 0.0
    for b in range(nb):
        q[m, b] = math.sqrt(diag[i, b])  # rho_i = |N_i|
    for k in range(m - 1, -1, -1):
        for b in range(nb):
            r = math.sqrt(q[k, b] * q[k, b] + q[k + 1, b] * q[k + 1, b])
            c = q[k, b] / r if r > 0.0 else 1.0
            s = q[k + 1, b] / r if r > 0.0 else 0.0
            q[k, b] = r
            for j in range(m):
                top, low = T[k, j, b], T[k + 1, j, b]
                T[k, j, b] = c * top + s * low
                T[k + 1, j, b] = c * low - s * top
    for r in range(m):  # L = H[1:]^T: L_rc = T[1 + c, r]
        for c in range(r):
            for b in range(nb):
                W2[r, c, b] = T[1 + c, r, b]
        for b in range(nb):
            a2[r, b] = -T[1 + r, r, b]


@njit(**_JIT)
def deletions_block(W, a, tau, diag, nb, flag, post, dwork, swork, acc):
    """post[b, i] = sigma_min(J_-i) of the block's members (views); undecided ones flagged."""
    U, T, q, W2, a2, fl, sig = dwork
    X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb = swork
    n = U.shape[1]
    basis(W, nb, tau, U, 0, acc)
    for i in range(n):
        _delete_row(W, a, U, diag, i, nb, T, q, W2, a2)
        for b in range(nb):
            fl[b] = flag[b]
        sigma_block(W2, a2, nb, fl, sig, X, A0, A, S, tr, theta, ok, x, y, lane, tw, kb)
        for b in range(nb):
            post[b, i] = sig[b]
            if fl[b]:
                flag[b] = True
