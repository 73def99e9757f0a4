"""The batch kernel's factorization: Householder QR of each J^T, configurations last.

One factorization gives everything the kernel reads: an orthonormal null-space basis N
(rho_i^2 = |N_i|^2 and P_N = N N^T, eqs. 3-5, with no cancellation as rho -> 0), the
pivots that decide the scale-free rank test, and the m x m factor that sigma_min(J) is
computed from. The work is vectorized over the configurations (the last axis); the
loops are over the m rows only.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch.scratch import scratch
from fault_tolerance.core.numerics import RANK_RTOL
from fault_tolerance.core.validate import check_stack

#: Row norms outside (TINY_ROW, HUGE_ROW) are reduced equilibrated: the reflections square
#: entries, and a row of norm above ~1e154 (or below ~1e-154) would overflow (underflow).
TINY_ROW, HUGE_ROW = 1e-140, 1e140
_TINY = float(np.finfo(float).tiny)


@functools.lru_cache(maxsize=16)
def _strict_lower(m: int) -> np.ndarray:
    """(m, m, 1): 1 below the diagonal, 0 elsewhere (read only)."""
    mask = np.tril(np.ones((m, m)), -1)[:, :, None]
    mask.flags.writeable = False
    return mask


@dataclass(frozen=True, eq=False)
class Factor:
    """Householder factorization of a stack of Jacobians, batch last.

    J_b^T = H_0 ... H_{m-1} [R_b; 0] (Householder QR without pivoting, which is backward
    stable column by column, so the rows of J need no equilibration), hence
    J_b = M_b U_b^T with M_b = R_b^T lower triangular and [U_b N_b] orthogonal:
    sigma(J_b) = sigma(M_b) and P_N = N_b N_b^T.

    Attributes:
        null: (n, r, B) orthonormal basis N of each null space (r = n - m); columns of a
            singular member are meaningless.
        lower: (m, m, B) the factor M = R^T (task units; the signs of its diagonal are
            those of the reflections), or None (``factor(lower=False)``).
        pivots: (m, B) |M_kk| / row_norms_k: distance of each equilibrated row from the
            span of the previous ones, in [0, 1].
        row_norms: (m, B) Euclidean norms of the rows of J (1 for non-finite members).
        singular: (B,) the scale-free rank test (non-finite members are singular).
        range: (n, m, B) the orthonormal U of J = M U^T (the first m columns of the
            orthogonal factor), or None (``factor(range_basis=False)``, the default).
    """

    null: np.ndarray
    lower: np.ndarray | None
    pivots: np.ndarray
    row_norms: np.ndarray
    singular: np.ndarray
    range: np.ndarray | None = None


def singular_mask(jacobians: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """True for the members of a (B, m, n) stack that are numerically rank-deficient.

    Scale-free: each row is divided by its norm first (a row of zeros is singular), and
    the rank test is sigma_min < rtol * sigma_max of the equilibrated matrix. Decided
    from the pivots of the equilibrated rows (see :func:`factor`); only members in the
    narrow band the pivots cannot decide get an SVD.
    """
    arr = check_stack(jacobians, redundant=False)
    if arr.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return factor(arr, rtol, lower=False).singular


def svd_singular(eq: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """The reference rule on (B, m, n) equilibrated members: s_min <= rtol * s_max.

    (:func:`factor` uses it in the band its pivots cannot decide; the numpy-SVD reference
    :mod:`fault_tolerance.batch.reference` for every member.)
    """
    s = np.linalg.svd(eq, compute_uv=False)
    return s[:, -1] <= rtol * np.maximum(s[:, 0], np.finfo(float).tiny)


def members(A: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The members ``idx`` of an (m, n, B) stack as a (k, m, n) array."""
    return np.ascontiguousarray(np.moveaxis(A[:, :, idx], -1, 0))


def factor(arr: np.ndarray, rtol: float = RANK_RTOL, lower: bool = True) -> Factor:
    """:class:`Factor` of a (B, m, n) stack, no SVD.

    ``lower=False`` skips the factor M (``Factor.lower`` is then None; only sigma_min
    needs it). The singular test is the one of :func:`singular_mask`: with unit rows
    E = L U^T (L = M scaled to unit rows), sigma_min(E) <= min(pivots) and
    sigma_min(E) >= prod(pivots) / sigma_max^(m-1), and 1 <= sigma_max(E) <= sqrt(m), so
    the pivots decide the test except in a narrow band, where the members get the SVD of E.
    """
    return factor_batch_last(np.moveaxis(np.asarray(arr, dtype=float), 0, -1), rtol, lower)


def _reduce_rows(
    W: np.ndarray, nr: np.ndarray, plain: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Prepare the work copy ``W`` (m, n, B) in place: (special members, norms of W's rows).

    For blocks with a member that is not ``plain`` (its row norms not all in
    (TINY_ROW, HUGE_ROW)). Members
    with a non-finite entry are bad; they, and members with a zero row, are special and
    replaced by the identity rows. Members with finite rows of extreme norm are
    equilibrated, so the reflections cannot overflow or underflow. ``nr`` (the norms of
    the rows of J, (m, B)) is completed in place for those members.
    """
    m, n, B = W.shape
    suspect = np.flatnonzero(~plain)
    eff = nr.copy()
    bad = np.zeros(B, dtype=bool)
    bad[suspect] = ~np.isfinite(W[:, :, suspect]).all(axis=(0, 1))
    odd = suspect[~bad[suspect]]
    if odd.size:  # finite rows of extreme norm: norms after scaling by max |entry|
        sub = W[:, :, odd]
        scale = np.abs(sub).max(axis=1)
        unit = sub / np.where(scale > 0.0, scale, 1.0)[:, None]
        un = np.sqrt(np.einsum("ijb,ijb->ib", unit, unit))
        nr[:, odd] = scale * un
        W[:, :, odd] = unit / np.where(un > 0.0, un, 1.0)[:, None]  # zero rows stay 0
        eff[:, odd] = 1.0
    nr[:, bad] = 1.0
    special = bad | (nr == 0.0).any(axis=0)
    W[:, :, special] = np.eye(m, n)[:, :, None]
    eff[:, special] = 1.0
    return special, eff


def _null_basis(W: np.ndarray, tau: np.ndarray, range_columns: bool = False) -> np.ndarray:
    """N = H_0 ... H_{m-1} [0; I_r] (n, r, B): the last r columns of the orthogonal factor.

    ``W`` holds the Householder vectors (row k, joints k..n-1), ``tau`` (m, B) their
    coefficients. r = 1 (a 7-joint arm in 6-D) works on (n, B) vectors.
    ``range_columns`` gives the first m columns instead: U (n, m, B).
    """
    m, n, B = W.shape
    r, start = (m, 0) if range_columns else (n - m, m)
    if r == 1 and start == m:
        N = np.zeros((n, B))
        N[m] = 1.0
        for k in range(m - 1, -1, -1):
            v, Nk = W[k, k:], N[k:]
            s = np.einsum("jb,jb->b", v, Nk)
            s *= tau[k]
            Nk -= v * s
        return N[:, None]
    N = np.zeros((n, r, B))
    N[start + np.arange(r), np.arange(r)] = 1.0
    for k in range(m - 1, -1, -1):
        v, Nk = W[k, k:], N[k:]
        s = np.einsum("jb,jcb->cb", v, Nk)
        s *= tau[k]
        Nk -= np.einsum("jb,cb->jcb", v, s)
    return N


def factor_batch_last(A: np.ndarray, rtol: float = RANK_RTOL, lower: bool = True,
                      range_basis: bool = False) -> Factor:
    """:func:`factor` of an (m, n, B) stack (any strides; ``A`` is not modified).

    ``range_basis`` also forms U (:attr:`Factor.range`), which :mod:`.deletion` reads.

    The reflections run on a private C-contiguous copy (a per-thread work array, see
    :func:`fault_tolerance.batch.scratch.scratch`; ``A`` is read once): einsum's summation
    order, hence the rounding, depends on the strides, and a member's result must not
    depend on the layout or the chunk it came in. Row k of J is column k of J^T;
    reflection k acts on joints k..n-1. The null-space basis N gives rho -> 0 accurately
    from |N_i|^2 (1 - |q_i|^2 of a range basis would cancel).
    """
    m, n, B = A.shape
    if n < m:  # rank <= n < m: every member is rank-deficient
        with np.errstate(over="ignore", invalid="ignore"):
            nr = np.sqrt(np.einsum("ijb,ijb->ib", A, A))
        return Factor(null=np.zeros((n, 0, B)), lower=np.zeros((m, m, B)) if lower else None,
                      pivots=np.zeros((m, B)), row_norms=nr, singular=np.ones(B, dtype=bool))
    W = scratch("householder", (m, n, B))
    np.copyto(W, A)
    with np.errstate(over="ignore", invalid="ignore"):
        nr = np.sqrt(np.einsum("ijb,ijb->ib", W, W))
        # NaN, infinite, zero and extreme rows all fail this (NaN compares False)
        plain = (nr.min(axis=0) > TINY_ROW) & (nr.max(axis=0) < HUGE_ROW)
    if plain.all():
        special, eff = np.zeros(B, dtype=bool), nr
    else:
        special, eff = _reduce_rows(W, nr, plain)
    piv = np.empty((m, B))
    tau = np.empty((m, B))
    a = np.empty((m, B))  # sign(x0) |x| = -R_kk
    t = np.empty(B)
    outer = scratch("outer", (m - 1, n, B))
    for k in range(m):
        x = W[k, k:]  # row k of J from joint k on, after the reflections 0..k-1
        nx = np.sqrt(np.einsum("jb,jb->b", x, x), out=piv[k])
        x0 = x[0]
        ak = np.copysign(nx, x0, out=a[k])
        x0 += ak  # x is now v = x + sign(x0) |x| e_0 (no cancellation)
        # t = v^T v / 2 = |x| (|x| + |x0|); H = I - v v^T / t. t is below the smallest
        # normal only for a zero x (|x| < 1e-154 with rows above 1e-140: a singular member)
        np.multiply(ak, x0, out=t)
        np.maximum(t, _TINY, out=t)
        np.divide(1.0, t, out=tau[k])
        if k < m - 1:
            Y = W[k + 1 :, k:]
            w = np.einsum("jb,ijb->ib", x, Y)
            w *= tau[k]
            T = outer[: m - k - 1, : n - k]
            np.multiply(x[None], w[:, None], out=T)
            Y -= T
    N = _null_basis(W, tau)
    d = piv / eff
    M = None
    if lower:  # M = R^T: R_ki = W[i, k] below the diagonal, R_kk = -a_k
        M = np.multiply(W[:, :m], _strict_lower(m), out=np.empty((m, m, B)))
        M[np.arange(m), np.arange(m)] = -a
        if not plain.all():  # equilibrated members: J = diag(nr / eff) R^T U^T
            M *= (nr / eff)[:, None, :]
    return Factor(null=N, lower=M, pivots=d, row_norms=nr,
                  singular=_rank_test(A, d, nr, special, rtol),
                  range=_null_basis(W, tau, range_columns=True) if range_basis else None)


def _rank_test(A: np.ndarray, d: np.ndarray, nr: np.ndarray, special: np.ndarray,
               rtol: float) -> np.ndarray:
    """(B,) the singular test of :func:`factor` from the pivots ``d`` (m, B) of an (m, n, B) A.

    Decided by the pivots except in the narrow band between their two bounds, where the
    members get :func:`svd_singular` of their equilibrated rows (row norms ``nr``).
    ``special`` members (non-finite, a zero row) are singular.
    """
    m = d.shape[0]
    sure = d.min(axis=0) <= rtol
    regular = np.prod(d, axis=0) > rtol * float(m) ** (m / 2.0)
    singular = special | sure
    band = np.flatnonzero(~singular & ~regular)
    if band.size:
        sub = members(A, band)
        eq = sub / np.where(nr[:, band] == 0.0, 1.0, nr[:, band]).T[:, :, None]
        singular[band] = svd_singular(eq, rtol)
    return singular


def projector_diagonal(fac: Factor) -> np.ndarray:
    """(n, B) diagonal of P_N = N N^T: rho_i^2 = |N_i|^2 (no cancellation as rho -> 0)."""
    N = fac.null
    if N.shape[1] == 1:
        return np.square(N[:, 0])
    return np.einsum("icb,icb->ib", N, N)


def projector_batch(fac: Factor, diag: np.ndarray) -> np.ndarray:
    """(n, n, B) P_N = N N^T, its diagonal the exact copy ``diag`` of :func:`projector_diagonal`."""
    N = fac.null
    n = N.shape[0]
    P = np.einsum("icb,jcb->ijb", N, N)
    P[np.arange(n), np.arange(n)] = diag
    return P


__all__ = ["Factor", "factor", "factor_batch_last", "members", "projector_batch",
           "projector_diagonal", "singular_mask", "svd_singular"]
