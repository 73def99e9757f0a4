"""Householder reflections applied on a block of lanes (the compiled kernel's factor).

One reflection H_k = I - tau_k v_k v_k^T applied to (n, L) lanes (:func:`reflect`: the
Householder factor's row updates and every basis column), and columns of the orthogonal
factor H_0 ... H_{m-1} (:func:`basis`: the null-space basis N, the range basis U).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT


@njit(**_JIT)
def reflect(W, k, X, nb, tau, acc):
    """X <- H_k X for the (n, L) lanes X: x -= v (tau v^T x), v the k-th reflection in W."""
    n = W.shape[1]
    for b in range(nb):
        acc[b] = 0.0
    for j in range(k, n):
        for b in range(nb):
            acc[b] += W[k, j, b] * X[j, b]
    for b in range(nb):
        acc[b] *= tau[k, b]
    for j in range(k, n):
        for b in range(nb):
            X[j, b] -= W[k, j, b] * acc[b]


@njit(**_JIT)
def basis(W, nb, tau, E, start, acc):
    """E = H_0 ... H_{m-1} [e_start, e_start+1, ...] (c, n, L): columns of the orthogonal factor.

    Column c is E[c] (n, L), C-contiguous (a strided view would make every load a gather).

    ``start = m`` gives the null-space basis N (as the numpy kernel), ``start = 0`` U.
    """
    m, n, _ = W.shape
    for c in range(E.shape[0]):
        for j in range(n):
            for b in range(nb):
                E[c, j, b] = 1.0 if j == start + c else 0.0
    for k in range(m - 1, -1, -1):
        for c in range(E.shape[0]):
            reflect(W, k, E[c], nb, tau, acc)
