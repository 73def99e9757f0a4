"""sigma_min(J) of a batch from the kernel's m x m factor, certified without an SVD.

J = M U^T with M = R^T lower triangular and U orthonormal columns (the Householder
factor :class:`fault_tolerance.batch.factor.Factor`), so sigma_min(J) = sigma_min(M) =
1 / sqrt(lambda_max(X^T X)) with X = M^-1. The largest eigenvalue of that m x m matrix
is found by batched squarings and certified by the Kato-Temple inequality; the few
members the certificate leaves undecided get ``eigvalsh``.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.batch.factor import Factor, members
from fault_tolerance.batch.scratch import scratch
from fault_tolerance.core.invariant import present


def _lower_inverse(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Inverses X of a (m, m, B) stack of lower-triangular matrices, and ||X||_F^2 (B,).

    Forward substitution, row by row; only the lower triangle of ``M`` is read. X is a
    :func:`fault_tolerance.batch.scratch.scratch` array (valid until the next call in this
    thread).
    """
    m, _, B = M.shape
    X = scratch("inverse", M.shape)
    t = np.zeros(B)
    for i in range(m):
        inv = 1.0 / M[i, i]
        X[i, i] = inv
        X[i, i + 1 :] = 0.0  # the products below read the first rows whole
        if i:
            X[i, :i] = -np.einsum("kb,kjb->jb", M[i, :i], X[:i, :i]) * inv
        t += np.einsum("jb,jb->b", X[i, : i + 1], X[i, : i + 1])
    return X, t


def _gram_lower(X: np.ndarray) -> np.ndarray:
    """X^T X of a (m, m, B) stack of lower-triangular matrices, as a (B, m, m) C array.

    Only the nonzero products are formed (W_ij = sum_{k >= max(i, j)} X_ki X_kj: 56 of
    216 for m = 6), each column of W written straight into the batch-first result that the
    batched squarings of :func:`_lambda_max_unit` need.
    """
    m, _, B = X.shape
    W = scratch("gram", (B, m, m))
    for j in range(m):
        w = np.einsum("kib,kb->ib", X[j:, : j + 1], X[j:, j])  # W[i, j] for i <= j
        W[:, : j + 1, j] = w.T
        W[:, j, :j] = w[:j].T
    return W


#: Squarings of A in :func:`_lambda_max_unit`: all members get the first number, the
#: members the certificate leaves undecided are squared on to the second (A0^16, then
#: A0^128). On 20,480 random Panda configurations 17.5 % go on, and 0.28 % (second eigenvalue
#: above ~0.9 of the first) fall back on ``eigvalsh``. Against seven squarings for all
#: members (the trace bound alone): 14 % less time for sigma_min, and a certificate 40
#: times tighter.
SQUARINGS = (4, 7)
#: Relative width of the certified interval on lambda_max in :func:`_lambda_max_unit`
#: (sigma_min is then accurate to half of it). Above the rounding margins of
#: :func:`_temple` (~1e-14), which a tighter width would send to ``eigvalsh``.
CERTIFY = 1e-12
_EPS = float(np.finfo(float).eps)


def _temple(A0: np.ndarray, A: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh quotients theta (B,) of A0 and whether each is certified to CERTIFY.

    x is the column of A = A0^p (computed) with the largest diagonal, theta = x^T A0 x /
    x^T x <= mu_1 and eps^2 = |A0 x - theta x|^2 / |x|^2. The trace bounds the second
    eigenvalue: mu_2^p <= tr(A) - mu_1^p <= tr(A) - theta^p = beta^p (A0 is positive
    semidefinite), and the Kato-Temple inequality then gives mu_1 <= theta + eps^2 /
    (theta - beta) when theta > beta. Margins cover the rounding of the squarings (a
    relative p m^2 eps in tr(A)) and of eps^2 (formed as |A0 x|^2 / |x|^2 - theta^2).
    """
    B, m, _ = A.shape
    k = np.argmax(np.einsum("bii->bi", A), axis=1)
    x = A[np.arange(B), k]  # a row = a column (symmetric)
    y = np.einsum("bij,bj->bi", A0, x)
    xx = np.einsum("bi,bi->b", x, x)
    theta = np.einsum("bi,bi->b", x, y) / xx
    with np.errstate(invalid="ignore", over="ignore", under="ignore"):
        eps2 = np.maximum(np.einsum("bi,bi->b", y, y) / xx - theta * theta, 0.0)
        eps2 += 8.0 * m * _EPS * theta * theta
        tr = np.einsum("bii->b", A)
        beta = (np.maximum(tr - theta**p, 0.0) + 4.0 * p * m * m * _EPS * tr) ** (1.0 / p)
        ok = (theta > beta) & (eps2 <= CERTIFY * theta * (theta - beta))
    return theta, ok


def _lambda_max_unit(A0: np.ndarray) -> np.ndarray:
    """Largest eigenvalues (B,) of a (B, m, m) C stack of trace-1 PSD matrices.

    ``A0`` (symmetric positive semidefinite, trace 1) is not modified. Certified, no
    LAPACK call for most members: A0 is squared :data:`SQUARINGS` times (A = A0^16) and
    the Rayleigh quotient of a column of A is certified by :func:`_temple` (relative
    error below CERTIFY; the accuracy against ``eigvalsh``: benchmarks/README.md); the
    members it cannot
    certify are squared on (A0^128) and certified again, and the last few (a second
    eigenvalue close to the first) get ``eigvalsh``. A0 has trace 1 (entries <= 1), so its
    powers neither overflow nor lose the dominant eigenvalue (>= m^-128) to underflow.
    """
    first, second = SQUARINGS
    A = np.matmul(A0, A0, out=scratch("power", A0.shape))
    spare = scratch("spare", A0.shape)
    for _ in range(first - 1):  # two buffers, reused: no fresh pages per squaring
        np.matmul(A, A, out=spare)
        A, spare = spare, A
    theta, ok = _temple(A0, A, 2**first)
    todo = np.flatnonzero(~ok)
    if todo.size:
        sub, sub0 = A[todo], A0[todo]
        for _ in range(second - first):
            sub = np.matmul(sub, sub)
        again, ok = _temple(sub0, sub, 2**second)
        theta[todo] = again
        todo = todo[~ok]
    if todo.size:
        theta[todo] = np.linalg.eigvalsh(A0[todo])[:, -1]
    return theta


def _lambda_max(W: np.ndarray) -> np.ndarray:
    """Largest eigenvalues (B,) of a (B, m, m) stack of symmetric positive definite matrices.

    :func:`_lambda_max_unit` of W / tr(W) (the traces must be finite and positive).
    """
    t = np.trace(W, axis1=1, axis2=2)
    return t * _lambda_max_unit(np.ascontiguousarray(W / t[:, None, None]))


def sigma_min(fac: Factor, A: np.ndarray) -> np.ndarray:
    """Smallest singular values (B,) of J (task units) of the regular members.

    J = M U^T with M = ``fac.lower`` lower triangular, so sigma_min(J) = sigma_min(M)
    = 1 / sqrt(lambda_max(W)), W = X^T X with X = M^-1: the largest eigenvalue of a
    symmetric m x m matrix (:func:`_lambda_max_unit` of W / tr(W), relative accuracy
    ~ eps), with M^-1 by forward substitution (componentwise backward stable, so the row
    scaling of J does not matter; relative accuracy ~ eps cond(J), like an SVD of J).
    ``A`` is the (m, n, B) stack of Jacobians, for the SVD of the few members whose X
    over- or underflows. Singular members get NaN here (the caller takes their SVD).
    """
    lower = present(fac.lower, "sigma_min is given the factor of factor(lower=True)")
    return sigma_min_lower(lower, fac.singular, A)


def sigma_min_lower(M: np.ndarray, sing: np.ndarray, A: np.ndarray) -> np.ndarray:
    """:func:`sigma_min` of the matrices A = M U^T (m, k, B) from their (m, m, B) lower M.

    ``sing`` (B,) marks members to skip (NaN); members whose M^-1 over- or underflows, or
    that the certificate cannot decide to a positive value, get the SVD of their ``A``.
    """
    m, _, _B = M.shape
    if sing.any():
        M = M.copy()
        M[:, :, sing] = np.eye(m)[:, :, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        X, t = _lower_inverse(M)  # t = tr(W) = ||X||_F^2
        fine = np.isfinite(t) & (t >= np.finfo(float).tiny)
        scale = 1.0 / np.sqrt(np.where(fine, t, 1.0))
        for i in range(m):  # X / sqrt(t), the lower triangle: W / t has trace 1
            X[i, : i + 1] *= scale
    A0 = _gram_lower(X)
    if not fine.all():  # over- or underflow of X: placeholders here, the SVD below
        A0[~fine] = np.eye(m) / m
    with np.errstate(all="ignore"):
        lam = t * _lambda_max_unit(A0)
        out = 1.0 / np.sqrt(lam)
    rest = np.flatnonzero(~(fine & np.isfinite(out) & (lam > 0.0)) & ~sing)
    if rest.size:
        out[rest] = np.linalg.svd(members(A, rest), compute_uv=False)[:, -1]
    out[sing] = np.nan
    return out


def all_above(J: np.ndarray, floor2: np.ndarray | float) -> bool:
    """True when sigma_min(J_b)^2 > floor2 (a number, or (B,)) for every member of J (B, m, n).

    One Cholesky factorization of the batch's J J^T - floor2 I (positive definite exactly
    then): a sixth of the SVDs' cost; False where some member is at or below its floor (or
    close), for the caller to decide member by member.
    """
    A = J @ np.swapaxes(J, 1, 2)
    m = A.shape[1]
    A[:, np.arange(m), np.arange(m)] -= np.asarray(floor2, dtype=float).reshape(-1, 1)
    try:
        np.linalg.cholesky(A)
    except np.linalg.LinAlgError:
        return False
    return True


__all__ = ["CERTIFY", "SQUARINGS", "all_above", "sigma_min", "sigma_min_lower"]
