"""sigma_min(J_-i) for every deleted column i, from one factorization and m rotations each.

J^T = Q [R; 0] (the kernel's Householder factor, :func:`fault_tolerance.batch.factor.
factor_batch_last`), Q = [U N] orthogonal. Deleting column i of J deletes row i of J^T,
the QR row deletion of Golub and Van Loan (Matrix Computations, 4th ed., sec. 6.5.3):
with q the i-th row of Q, plane rotations G with G^T q = +-e_1 turn [R; 0] into an upper
Hessenberg H, and J_-i^T = Q_1 H[1:] with Q_1 orthogonal, so sigma(J_-i) = sigma(H[1:]),
an m x m upper triangular matrix. The rotations that fold the null part of q (N_i) into
one entry act on zero rows of [R; 0]: q reduces to (U_i, |N_i|) = (U_i, rho_i), and the
update is m rotations of an (m + 1) x m matrix, O(m^2) per (configuration, joint).
sigma_min of each H[1:] is then the kernel's certified one
(:func:`fault_tolerance.batch.sigma_min.sigma_min_lower`).

Only orthogonal transformations: the result is as accurate as an SVD of J_-i (an absolute
error of ~eps ||J||), where the eigenvalues of the Gram matrix J J^T - c_i c_i^T that this
replaces lose eps ||J||^2 / sigma (6e-12 at sigma = 7.6e-5 on the eq. (11) arm).
Guarded fallback: members whose J is singular (the factor means nothing there) get the
smallest eigenvalue of that Gram matrix, as before; non-finite members get NaN.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.batch.factor import factor_batch_last, projector_diagonal
from fault_tolerance.batch.sigma_min import sigma_min_lower


def _gram_fallback(J: np.ndarray) -> np.ndarray:
    """(B, n) sqrt(lambda_min(J J^T - c_i c_i^T)) of a (B, m, n) stack (singular members)."""
    G = J @ J.transpose(0, 2, 1)
    Gi = G[:, None] - np.einsum("bmi,bki->bimk", J, J)
    out = np.full(J.shape[0:1] + J.shape[2:], np.nan)
    fin = np.isfinite(J).all(axis=(1, 2))
    if fin.any():
        out[fin] = np.sqrt(np.maximum(np.linalg.eigvalsh(Gi[fin])[..., 0], 0.0))
    return out


def _deleted_factors(fac, m: int, n: int, B: int) -> np.ndarray:
    """(m, m, B n) lower factors L_bi = H[1:]^T of J_-i (member b, joint i: index b n + i)."""
    R = np.swapaxes(fac.lower, 0, 1)  # (m, m, B): R = M^T, upper triangular
    T = np.zeros((m + 1, m, B, n))
    T[:m] = R[:, :, :, None]
    q = np.empty((m + 1, B, n))
    q[:m] = np.moveaxis(fac.range, 0, -1)  # U_i: (m, B, n)
    q[m] = np.sqrt(projector_diagonal(fac)).T  # rho_i = |N_i|
    for k in range(m - 1, -1, -1):  # rotate q_(k+1) into q_k, rows k, k + 1 of T alike
        a, b = q[k], q[k + 1]
        r = np.hypot(a, b)
        safe = r > 0.0
        c = np.where(safe, a / np.where(safe, r, 1.0), 1.0)
        s = np.where(safe, b / np.where(safe, r, 1.0), 0.0)
        q[k] = r
        top, low = T[k], T[k + 1]
        T[k], T[k + 1] = c * top + s * low, c * low - s * top
    # H[1:] = T[1:] (upper triangular); its transpose is the lower factor
    return np.swapaxes(T[1:], 0, 1).reshape(m, m, B * n)


def deleted_sigma_min(jacobians: np.ndarray) -> np.ndarray:
    """sigma_min(J_-i) (B, n) of a (B, m, n) stack, J_-i = J without column i (task units).

    Members whose J is singular get the Gram-eigenvalue value (the guarded fallback), and
    non-finite members NaN. A J_-i of rank < m gives 0 to rounding.
    """
    J = np.asarray(jacobians, dtype=float)
    B, m, n = J.shape
    out = np.full((B, n), np.nan)
    if B == 0:
        return out
    fac = factor_batch_last(np.moveaxis(J, 0, -1), lower=True, range_basis=True)
    ok = ~fac.singular
    if ok.any():
        L = _deleted_factors(fac, m, n, B)
        skip = np.repeat(~ok, n)
        out[:] = sigma_min_lower(L, skip, L).reshape(B, n)
    bad = np.flatnonzero(~ok)
    if bad.size:
        out[bad] = _gram_fallback(J[bad])
    return out


__all__ = ["deleted_sigma_min"]
