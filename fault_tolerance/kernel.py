"""The one batch kernel: configurations -> per-configuration worst-case rho.

Search screening, ``map`` and ``rank`` all go through :func:`worst_case`. It takes a
(B, n) array of configurations, builds the Jacobians with :meth:`Mechanism.jacobians`,
and returns, per configuration, the worst rho for each f <= ``max_failures``, which
subset is the worst, the single-failure indices, sigma_min(J), w(J) and a singular flag,
in a frozen :class:`WorstCase`. Work is done in chunks of at most ``chunk_size``
configurations so memory stays bounded; the result does not depend on the chunk size.

The singularity rule (:func:`singular_mask`) is scale-free: rank is decided on the
row-equilibrated Jacobian, so a unit change of the task rows (metres vs millimetres,
metres vs radians) cannot make a configuration singular. rho itself is invariant to
row scaling (the det(D)^2 factors cancel in eq. 3).
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import MINOR_EPS, RANK_RTOL, bound, subsets
from .errors import InputError
from .mechanism import Mechanism
from .validate import SUBSET_SLICE_BYTES, check_max_failures, check_problem_size

#: Default number of configurations per chunk.
CHUNK_SIZE = 4096
#: Members per block inside :func:`worst_case_jacobians` (worst_case_batch f = 1 on 10k
#: Panda Jacobians, same-process ratio to the naive loop: 74x at 512, 81-87x at 1024,
#: 86-97x at 2048 and 96x at 4096; the (m, n, B) temporaries of a block stay in L2).
_BLOCK = 2048


def singular_mask(jacobians: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """True for the members of a (B, m, n) stack that are numerically rank-deficient.

    Scale-free: each row is divided by its norm first (a row of zeros is singular), and
    the rank test is sigma_min < rtol * sigma_max of the equilibrated matrix. Decided
    from the Gram-Schmidt pivots of the equilibrated rows (see :func:`factor`); only
    members in the narrow band the pivots cannot decide get an SVD.
    """
    arr = np.asarray(jacobians, dtype=float)
    if arr.ndim != 3:
        raise InputError(f"expected a (B, m, n) stack of Jacobians, got shape {arr.shape}")
    if arr.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    return factor(arr, rtol).singular


def _svd_singular(eq: np.ndarray, rtol: float) -> np.ndarray:
    """The reference rule on (B, m, n) equilibrated members: s_min <= rtol * s_max."""
    s = np.linalg.svd(eq, compute_uv=False)
    return s[:, -1] <= rtol * np.maximum(s[:, 0], np.finfo(float).tiny)


@dataclass(frozen=True, eq=False)
class Factor:
    """Row-equilibrated Gram-Schmidt factorization of a stack of Jacobians, batch last.

    J_b = diag(row_norms_b) L_b Q_b with Q_b (m, n) orthonormal rows and L_b lower
    triangular with unit-norm rows and diagonal ``pivots``.

    Attributes:
        q: (m, n, B) orthonormal rows (rows of a singular member are meaningless).
        lower: (m, m, B) the factor L (unit-norm rows), or None (``factor(lower=False)``).
        pivots: (m, B) diagonal of L: distance of each equilibrated row from the span of
            the previous ones, in [0, 1].
        row_norms: (m, B) Euclidean norms of the rows of J.
        singular: (B,) the scale-free rank test (non-finite members are singular).
    """

    q: np.ndarray
    lower: np.ndarray | None
    pivots: np.ndarray
    row_norms: np.ndarray
    singular: np.ndarray


def factor(arr: np.ndarray, rtol: float = RANK_RTOL, lower: bool = True) -> Factor:
    """:class:`Factor` of a (B, m, n) stack: Gram-Schmidt applied twice, no SVD.

    ``lower=False`` skips the factor L (``Factor.lower`` is then None; only sigma_min
    needs it). The singular test is the one of :func:`singular_mask`: with unit rows E = L Q,
    sigma_min(E) <= min(pivots) and sigma_min(E) >= prod(pivots) / sigma_max^(m-1), and
    1 <= sigma_max(E) <= sqrt(m), so the pivots decide the test except in a narrow band,
    where the members get the SVD of E.
    """
    return factor_batch_last(np.moveaxis(np.asarray(arr, dtype=float), 0, -1), rtol, lower)


def factor_batch_last(A: np.ndarray, rtol: float = RANK_RTOL, lower: bool = True) -> Factor:
    """:func:`factor` of an (m, n, B) stack (any strides; ``A`` is not modified).

    Every stack is reduced in C-contiguous memory: einsum's summation order, hence the
    rounding, depends on the strides, and a member's result must not depend on the layout
    or the chunk it came in. A strided ``A`` is copied once, and that private copy becomes
    Q in place; a C-contiguous ``A`` is read, and Q is a new array.
    """
    m, n, B = A.shape
    work = None if A.flags.c_contiguous else np.ascontiguousarray(A)
    src = A if work is None else work
    with np.errstate(over="ignore", invalid="ignore"):
        nr = np.sqrt(np.einsum("ijb,ijb->ib", src, src))
    # a NaN or infinite entry makes its row norm non-finite (so does an overflow), and
    # rows below ~1e-150 may underflow: check those members entry by entry
    suspect = np.flatnonzero(~(np.isfinite(nr) & (nr > 1e-140)).all(axis=0))
    bad = np.zeros(B, dtype=bool)
    if suspect.size:
        bad[suspect] = ~np.isfinite(A[:, :, suspect]).all(axis=(0, 1))
        odd = suspect[~bad[suspect]]
        if odd.size:  # finite but huge or tiny rows: norms after scaling by max |entry|
            sub = A[:, :, odd]
            scale = np.abs(sub).max(axis=1)
            unit = sub / np.where(scale > 0.0, scale, 1.0)[:, None]
            nr[:, odd] = scale * np.sqrt(np.einsum("ijb,ijb->ib", unit, unit))
        nr[:, bad] = 1.0
    zero = (nr == 0.0).any(axis=0)
    # E: the equilibrated rows, a new (m, n, B) array (the division is the layout copy),
    # then orthogonalized row by row in place
    E = np.empty((m, n, B)) if work is None else work
    with np.errstate(invalid="ignore", over="ignore"):
        np.divide(src, np.where(nr == 0.0, 1.0, nr)[:, None, :] if zero.any()
                  else nr[:, None, :], out=E)
    if bad.any() or zero.any():
        E[:, :, bad | zero] = np.eye(m, n)[:, :, None]
    Q = E
    Lw = np.zeros((m, m, B)) if lower else None
    d = np.empty((m, B))
    for i in range(m):
        v = E[i]
        if i:
            Qi = Q[:i]
            c = np.einsum("kjb,jb->kb", Qi, v)
            v -= np.einsum("kjb,kb->jb", Qi, c)
            c2 = np.einsum("kjb,jb->kb", Qi, v)
            v -= np.einsum("kjb,kb->jb", Qi, c2)
            if lower:
                Lw[i, :i] = c + c2
        di = np.sqrt(np.einsum("jb,jb->b", v, v))
        d[i] = di
        if lower:
            Lw[i, i] = di
        v *= 1.0 / np.where(di > 0.0, di, 1.0)
    sure = d.min(axis=0) <= rtol
    regular = np.prod(d, axis=0) > rtol * float(m) ** (m / 2.0)
    singular = bad | zero | sure
    band = np.flatnonzero(~singular & ~regular)
    if band.size:
        # the equilibrated rows of those members again (E now holds Q)
        sub = _members(A, band)
        eq = sub / np.where(nr[:, band] == 0.0, 1.0, nr[:, band]).T[:, :, None]
        singular[band] = _svd_singular(eq, rtol)
    return Factor(q=Q, lower=Lw, pivots=d, row_norms=nr, singular=singular)


def _members(A: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The members ``idx`` of an (m, n, B) stack as a (k, m, n) array."""
    return np.ascontiguousarray(np.moveaxis(A[:, :, idx], -1, 0))


#: Single-failure rho^2 below this are recomputed from the off-diagonal entries of P
#: (P_ii = sum_{j != i} P_ij^2 / (1 - P_ii), P being a projector), which avoids the
#: cancellation of 1 - |q_i|^2 when rho -> 0. Above it, 1 - |q_i|^2 has an absolute
#: error ~ m eps, i.e. an error below 1e-12 in rho.
_SMALL_P = 1e-6


def projector_diagonal(fac: Factor) -> np.ndarray:
    """(n, B) diagonal of P_N = I - Q^T Q (rho_i^2), accurate also where rho_i -> 0."""
    Q = fac.q
    c = np.einsum("kib,kib->ib", Q, Q)
    diag = 1.0 - c
    i, b = np.nonzero(diag < _SMALL_P)
    if i.size:
        # only the (joint, configuration) pairs concerned: P_ij = -q_i . q_j for all j
        dots = np.einsum("kjp,kp->jp", Q[:, :, b], Q[:, i, b])
        dots[i, np.arange(i.size)] = 0.0
        ci = c[i, b]
        diag[i, b] = np.einsum("jp,jp->p", dots, dots) / np.where(ci > 0.0, ci, 1.0)
    return diag


def projector_batch(fac: Factor, diag: np.ndarray) -> np.ndarray:
    """(n, n, B) P_N = I - Q^T Q with the accurate diagonal ``diag``."""
    n = fac.q.shape[1]
    P = -np.einsum("kib,kjb->ijb", fac.q, fac.q)
    P[np.arange(n), np.arange(n)] = diag
    return P


def _clip(minors: np.ndarray) -> np.ndarray:
    """Rho from principal minors: rounding noise below MINOR_EPS is 0, at most 1."""
    return np.sqrt(np.where(minors < MINOR_EPS, 0.0, np.minimum(minors, 1.0)))


def minors_batch(P: np.ndarray, f: int, idx: np.ndarray) -> np.ndarray:
    """Principal minors (C, B) of a (n, n, B) stack for the (C, f) subsets ``idx``.

    f = 1 the diagonal, f = 2 P_ii P_jj - P_ij^2, f = 3 the closed form; larger f by
    batched LU determinants.
    """
    if f == 1:
        return np.diagonal(P).T[idx[:, 0]]
    if f == 2:
        i, j = idx[:, 0], idx[:, 1]
        dg = np.diagonal(P).T
        return dg[i] * dg[j] - P[i, j] ** 2
    if f == 3:
        i, j, k = idx[:, 0], idx[:, 1], idx[:, 2]
        dg = np.diagonal(P).T
        a, b, c = dg[i], dg[j], dg[k]
        x, y, z = P[i, j], P[i, k], P[j, k]
        return a * (b * c - z * z) - x * (x * c - z * y) + y * (x * z - b * y)
    sub = P[idx[:, :, None], idx[:, None, :]]  # (C, f, f, B)
    return np.linalg.det(np.moveaxis(sub, -1, 1))  # (C, B), like the closed forms


#: Bytes of subset temporaries (the (C, B) minors, and the (C, f, f, B) submatrices for
#: f >= 4) one step of :func:`_worst_minor` may hold.
_SUBSET_BYTES = SUBSET_SLICE_BYTES


def _subset_weight(f: int) -> int:
    """Float64 temporaries per (subset, member) of :func:`minors_batch` at level f."""
    return 12 if f <= 3 else 2 * f * f + 4


def _worst_minor(P: np.ndarray, f: int, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest rho over the (C, f) subsets ``idx`` of a (n, n, B) stack, and its index.

    The subsets are evaluated in slices of at most :data:`_SUBSET_BYTES` of temporaries;
    the result (the first smallest, as ``argmin``) does not depend on the slicing.
    """
    B = P.shape[-1]
    step = max(1, _SUBSET_BYTES // (8 * B * _subset_weight(f)))
    best = at = None
    for s in range(0, idx.shape[0], step):
        rho = _clip(minors_batch(P, f, idx[s : s + step]))
        arg = np.argmin(rho, axis=0)
        val = np.take_along_axis(rho, arg[None], axis=0)[0]
        if best is None:
            best, at = val, arg
        else:
            better = val < best
            best = np.where(better, val, best)
            at = np.where(better, arg + s, at)
    return best, at


#: Per-thread reusable work arrays of :func:`_scratch`.
_SCRATCH = threading.local()
#: Largest work array :func:`_scratch` keeps (floats): the (B, 6, 6) stacks of a block.
_SCRATCH_MAX = _BLOCK * 36


def _scratch(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A float64 work array of ``shape`` (contents undefined), one buffer per name and thread.

    The sigma_min path holds four (B, m, m) temporaries per block. Allocated afresh for
    every block, they made glibc unmap and fault in their pages again each time (measured
    on 2,048 Panda Jacobians: ~960 page faults per block, a quarter of the kernel's CPU
    time, all of it system time); reused, they do not. Only for temporaries that never
    leave the kernel; arrays larger than :data:`_SCRATCH_MAX` floats are not kept.
    """
    size = math.prod(shape)
    if size > _SCRATCH_MAX:
        return np.empty(shape)
    buf = getattr(_SCRATCH, name, None)
    if buf is None or buf.size < size:
        buf = np.empty(_SCRATCH_MAX)
        setattr(_SCRATCH, name, buf)
    return buf[:size].reshape(shape)


def _lower_inverse(M: np.ndarray) -> np.ndarray:
    """Inverses of a (m, m, B) stack of lower-triangular matrices, by forward substitution.

    The result is a :func:`_scratch` array (valid until the next call in this thread).
    """
    m = M.shape[0]
    X = _scratch("inverse", M.shape)
    X.fill(0.0)
    for i in range(m):
        inv = 1.0 / M[i, i]
        X[i, i] = inv
        if i:
            X[i, :i] = -np.einsum("kb,kjb->jb", M[i, :i], X[:i, :i]) * inv
    return X


def _gram_lower(X: np.ndarray) -> np.ndarray:
    """X^T X of a (m, m, B) stack of lower-triangular matrices, as a (B, m, m) C array.

    Only the nonzero products are formed (W_ij = sum_{k >= max(i, j)} X_ki X_kj: 56 of
    216 for m = 6), each column of W written straight into the batch-first result that the
    batched squarings of :func:`_lambda_max_unit` need.
    """
    m, _, B = X.shape
    W = _scratch("gram", (B, m, m))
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
_SQUARINGS = (4, 7)
#: Relative width of the certified interval on lambda_max in :func:`_lambda_max_unit`
#: (sigma_min is then accurate to half of it). Above the rounding margins of
#: :func:`_temple` (~1e-14), which a tighter width would send to ``eigvalsh``.
_CERTIFY = 1e-12
_EPS = float(np.finfo(float).eps)


def _temple(A0: np.ndarray, A: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """Rayleigh quotients theta (B,) of A0 and whether each is certified to _CERTIFY.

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
        ok = (theta > beta) & (eps2 <= _CERTIFY * theta * (theta - beta))
    return theta, ok


def _lambda_max_unit(A0: np.ndarray) -> np.ndarray:
    """Largest eigenvalues (B,) of a (B, m, m) C stack of trace-1 PSD matrices.

    ``A0`` (symmetric positive semidefinite, trace 1) is not modified. Certified, no
    LAPACK call for most members: A0 is squared :data:`_SQUARINGS` times (A = A0^16) and
    the Rayleigh quotient of a column of A is certified by :func:`_temple` (relative
    error below _CERTIFY; measured up to 9.8e-13 against ``eigvalsh`` of the same
    matrices, on 1e5 random Panda configurations); the members it cannot
    certify are squared on (A0^128) and certified again, and the last few (a second
    eigenvalue close to the first) get ``eigvalsh``. A0 has trace 1 (entries <= 1), so its
    powers neither overflow nor lose the dominant eigenvalue (>= m^-128) to underflow.
    """
    first, second = _SQUARINGS
    A = np.matmul(A0, A0, out=_scratch("power", A0.shape))
    spare = _scratch("spare", A0.shape)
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


def _sigma_min(fac: Factor, A: np.ndarray) -> np.ndarray:
    """sigma_min(J) (task units) of the regular members, from the m x m factor.

    J = M Q with M = diag(row_norms) L lower triangular, so sigma_min(J) = sigma_min(M)
    = 1 / sqrt(lambda_max(W)), W = X^T X with X = M^-1 = L^-1 diag(1 / row_norms): the
    largest eigenvalue of a symmetric m x m matrix (:func:`_lambda_max_unit` of
    W / tr(W), relative accuracy ~ eps), with L^-1 by forward substitution (relative
    accuracy ~ eps cond(J), like an SVD of J). ``A`` is the (m, n, B) stack of Jacobians,
    for the SVD of the few members whose X over- or underflows. Singular members get NaN
    here (the caller takes their SVD).
    """
    L = fac.lower
    m, _, B = L.shape
    sing = fac.singular
    with np.errstate(divide="ignore"):
        scale = 1.0 / fac.row_norms
    if sing.any():
        L = L.copy()
        L[:, :, sing] = np.eye(m)[:, :, None]
        scale[:, sing] = 1.0
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        Li = _lower_inverse(L)
        # t = tr(W) = ||X||_F^2, then X / sqrt(t) in one pass: W / t has trace 1
        t = np.einsum("jb,jb->b", np.einsum("ijb,ijb->jb", Li, Li), scale * scale)
        fine = np.isfinite(t) & (t >= np.finfo(float).tiny)
        X = np.multiply(Li, (scale / np.sqrt(np.where(fine, t, 1.0)))[None], out=Li)
    A0 = _gram_lower(X)
    if not fine.all():  # over- or underflow of X: placeholders here, the SVD below
        A0[~fine] = np.eye(m) / m
    with np.errstate(all="ignore"):
        lam = t * _lambda_max_unit(A0)
        out = 1.0 / np.sqrt(lam)
    rest = np.flatnonzero(~(fine & np.isfinite(out) & (lam > 0.0)) & ~sing)
    if rest.size:
        out[rest] = np.linalg.svd(_members(A, rest), compute_uv=False)[:, -1]
    out[sing] = np.nan
    return out


@dataclass(frozen=True, eq=False)
class WorstCase:
    """Per-configuration fault-tolerance measures of a batch.

    Attributes:
        max_failures: K, the largest number of failed joints evaluated.
        worst: (B, K) worst-case rho for f = 1..K (column f - 1); NaN where singular.
        worst_subset: (B, K) index of the worst f-subset in the lexicographic order of
            :func:`fault_tolerance.subsets` (n, f); -1 where singular.
        rho1: (B, n) rho of each single failure; NaN where singular.
        sigma_min: (B,) smallest singular value of J (task units).
        manipulability: (B,) w(J) = sqrt(det(J J^T)) (task units).
        singular: (B,) True where J is numerically rank-deficient (:func:`singular_mask`).
        bounds: (K,) bound (9) for each f.
        tip_positions: (B, 3) tip positions (metres) from the same forward pass, when
            :func:`worst_case` was asked for them (``tip_positions=True``), else None.
    """

    max_failures: int
    worst: np.ndarray
    worst_subset: np.ndarray
    rho1: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    singular: np.ndarray
    bounds: np.ndarray
    tip_positions: np.ndarray | None = None

    def __len__(self) -> int:
        """Number of configurations."""
        return int(self.singular.shape[0])


def worst_case_jacobians(
    jacobians: Any, max_failures: int = 1, singular_values: bool = True
) -> WorstCase:
    """:class:`WorstCase` of a (B, m, n) stack of Jacobians (one chunk, no chunking).

    No per-configuration SVD for rho: rows are equilibrated and orthonormalized by
    Gram-Schmidt applied twice (:func:`factor`), rho^2 are the principal minors of
    P = I - Q^T Q (:func:`minors_batch`), w(J) is the product of the pivots and the row
    norms. Singular members (:func:`singular_mask`) get NaN and -1 without affecting the
    others. ``singular_values=False`` skips sigma_min(J) (:func:`_sigma_min`: the m x m
    factor's inverse, four to seven batched squarings and ``eigvalsh`` for the 0.3 % it
    cannot certify) and leaves it NaN.
    """
    arr = np.asarray(jacobians, dtype=float)
    if arr.ndim != 3:
        raise InputError(f"expected a (B, m, n) stack of Jacobians, got shape {arr.shape}")
    return worst_case_batch_last(np.moveaxis(arr, 0, -1), max_failures, singular_values)


def worst_case_batch_last(
    A: np.ndarray, max_failures: int = 1, singular_values: bool = True
) -> WorstCase:
    """:func:`worst_case_jacobians` of an (m, n, B) stack (any strides; not modified).

    The layout of :meth:`fault_tolerance.Mechanism.jacobians` with ``batch_last=True``:
    the kernel works with the configurations on the last axis, so this skips a
    transposing copy.
    """
    m, n, B = A.shape
    if n <= m:
        from .errors import NotRedundantError

        raise NotRedundantError(n, m)
    K = int(max_failures)
    if K != max_failures or K < 1 or K > n:
        raise InputError(f"max_failures must be an integer in 1..{n}, got {max_failures!r}",
                         parameter="max_failures")
    check_problem_size(n, m, min(K, n - m))  # levels above r = n - m are 0 without work
    if B == 0:
        e = np.zeros((0, K))
        return WorstCase(K, e, e.astype(np.int64), np.zeros((0, n)), np.zeros(0),
                         np.zeros(0), np.zeros(0, dtype=bool),
                         np.array([bound(n, n - m, f) for f in range(1, K + 1)]))
    # cache-sized blocks (the (m, n, B) temporaries of a block stay in L2), fewer members
    # when the (n, n, B) projectors of a block would exceed the temporaries' budget
    block = _BLOCK if K == 1 else min(_BLOCK, max(2, _SUBSET_BYTES // (16 * n * n)))
    if B > block:
        return concatenate([worst_case_batch_last(A[:, :, i : i + block], K, singular_values)
                            for i in range(0, B, block)])
    if B == 1:
        # numpy's einsum takes another summation path for a batch of one; evaluate a
        # batch of two so that a row's result never depends on the chunk it is in
        two = worst_case_batch_last(np.concatenate([A, A], axis=-1), K, singular_values)
        return WorstCase(K, *(getattr(two, k)[:1] for k in (
            "worst", "worst_subset", "rho1", "sigma_min", "manipulability", "singular")),
            bounds=two.bounds)
    fac = factor_batch_last(A, lower=singular_values)
    singular = fac.singular
    diag = projector_diagonal(fac)
    rho1 = _clip(diag).T
    worst = np.empty((B, K))
    which = np.empty((B, K), dtype=np.int64)
    P = projector_batch(fac, diag) if K >= 2 else None
    for f in range(1, K + 1):
        if f > n - m:  # more failures than redundancy: every subset has rho = 0
            worst[:, f - 1], which[:, f - 1] = 0.0, 0
        elif f == 1:
            which[:, 0] = np.argmin(rho1, axis=1)
            worst[:, 0] = np.take_along_axis(rho1, which[:, :1], axis=1)[:, 0]
        else:
            worst[:, f - 1], which[:, f - 1] = _worst_minor(P, f, subsets(n, f))
    worst[singular] = np.nan
    which[singular] = -1
    rho1 = rho1.copy()
    rho1[singular] = np.nan
    with np.errstate(over="ignore"):
        w = np.prod(fac.row_norms * fac.pivots, axis=0)
    sigma = _sigma_min(fac, A) if singular_values else np.full(B, np.nan)
    if singular_values and singular.any():
        # the factor of a singular member is meaningless: the SVD of J itself
        bad = np.flatnonzero(singular)
        sub = _members(A, bad)
        fin = np.isfinite(sub).all(axis=(1, 2))
        s = np.full((bad.size, m), np.nan)
        if fin.any():
            s[fin] = np.linalg.svd(sub[fin], compute_uv=False)
        sigma[bad] = s[:, -1]
        w[bad] = np.prod(s, axis=-1)
    return WorstCase(
        max_failures=K,
        worst=worst,
        worst_subset=which,
        rho1=rho1,
        sigma_min=sigma,
        manipulability=w,
        singular=singular,
        bounds=np.array([bound(n, n - m, f) for f in range(1, K + 1)]),
    )


def concatenate(parts: list[WorstCase]) -> WorstCase:
    """Join the :class:`WorstCase` of consecutive chunks."""
    first = parts[0]
    return WorstCase(
        max_failures=first.max_failures,
        worst=np.concatenate([p.worst for p in parts]),
        worst_subset=np.concatenate([p.worst_subset for p in parts]),
        rho1=np.concatenate([p.rho1 for p in parts]),
        sigma_min=np.concatenate([p.sigma_min for p in parts]),
        manipulability=np.concatenate([p.manipulability for p in parts]),
        singular=np.concatenate([p.singular for p in parts]),
        bounds=first.bounds,
        tip_positions=None if first.tip_positions is None else np.concatenate(
            [p.tip_positions for p in parts]),
    )


def _chunk(
    mech: Any, qs: np.ndarray, method: str | None, K: int, singular_values: bool, tips: bool
) -> WorstCase:
    """One chunk; every chunk's Jacobians by the same method (bit-identical rows).

    The Jacobians are built block by block, in the (m, n, B) layout of the kernel, so
    that each block arrives C-contiguous (no copy).
    """
    if qs.shape[0] > _BLOCK:
        return concatenate([_chunk(mech, qs[i : i + _BLOCK], method, K, singular_values, tips)
                            for i in range(0, qs.shape[0], _BLOCK)])
    if tips:
        J, P = mech.jacobians_and_tips(qs, method=method, batch_last=True)
        return dataclasses.replace(worst_case_batch_last(J, K, singular_values),
                                   tip_positions=P)
    return worst_case_batch_last(mech.jacobians(qs, method=method, batch_last=True), K,
                                 singular_values)


def worst_case(
    mech: Any,
    qs: Any,
    max_failures: int = 1,
    chunk_size: int = CHUNK_SIZE,
    singular_values: bool = True,
    tip_positions: bool = False,
) -> WorstCase:
    """Worst-case rho per f <= ``max_failures`` for each configuration of ``qs``.

    Args:
        mech: a :class:`fault_tolerance.Mechanism`.
        qs: (B, n) configurations (radians or metres), or (n,) for one.
        max_failures: K >= 1.
        chunk_size: configurations per chunk (memory is O(chunk_size * C(n, K))).
        singular_values: compute sigma_min(J) (else NaN; see :func:`worst_case_jacobians`).
        tip_positions: also return the tip positions, from the same forward pass (serial
            arms only).

    Returns:
        A :class:`WorstCase` with B rows, independent of ``chunk_size``.
    """
    if not isinstance(mech, Mechanism):
        raise InputError(
            f"worst_case takes a Mechanism (ft.load(...)) and configurations, got "
            f"{type(mech).__name__}; for a (B, m, n) stack of Jacobians use "
            "ft.worst_case_batch(jacobians, f)", parameter="mech")
    if mech.r < 1:
        from .errors import NotRedundantError

        raise NotRedundantError(mech.n, mech.m)
    K = check_max_failures(max_failures, mech.n)
    check_problem_size(mech.n, mech.m, min(K, mech.r))  # before any Jacobian is built
    arr = np.atleast_2d(np.asarray(qs, dtype=float))
    chunk = max(1, int(chunk_size))
    arr = mech.check_qs(arr)
    # one method for every chunk, chosen by the whole batch: rows do not depend on chunking
    method = mech.jacobian_method(arr.shape[0]) if mech.has_kinematics else None
    if tip_positions and not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has no kinematic model (no tip)")
    parts = [
        _chunk(mech, arr[i : i + chunk], method, K, singular_values, tip_positions)
        for i in range(0, max(arr.shape[0], 1), chunk)
    ]
    return concatenate(parts)


__all__ = [
    "WorstCase",
    "concatenate",
    "singular_mask",
    "worst_case",
    "worst_case_batch_last",
    "worst_case_jacobians",
]
