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
    B, m, n = arr.shape
    A = np.moveaxis(arr, 0, -1).copy(order="C")  # always a copy: modified in place below
    with np.errstate(over="ignore", invalid="ignore"):
        nr = np.sqrt(np.einsum("ijb,ijb->ib", A, A))
    # a NaN or infinite entry makes its row norm non-finite (so does an overflow), and
    # rows below ~1e-150 may underflow: check those members entry by entry
    suspect = np.flatnonzero(~(np.isfinite(nr) & (nr > 1e-140)).all(axis=0))
    bad = np.zeros(B, dtype=bool)
    if suspect.size:
        bad[suspect] = ~np.isfinite(A[:, :, suspect]).all(axis=(0, 1))
        A[:, :, bad] = np.eye(m, n)[:, :, None]
        odd = suspect[~bad[suspect]]
        if odd.size:  # finite but huge or tiny rows: norms after scaling by max |entry|
            sub = A[:, :, odd]
            scale = np.abs(sub).max(axis=1)
            unit = sub / np.where(scale > 0.0, scale, 1.0)[:, None]
            nr[:, odd] = scale * np.sqrt(np.einsum("ijb,ijb->ib", unit, unit))
        nr[:, bad] = 1.0
    zero = (nr == 0.0).any(axis=0)
    E = A  # a copy of the input: equilibrated in place, then orthogonalized row by row
    E /= np.where(nr == 0.0, 1.0, nr)[:, None, :] if zero.any() else nr[:, None, :]
    if zero.any():
        E[:, :, zero] = np.eye(m, n)[:, :, None]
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
        sub = np.asarray(arr[band], dtype=float)
        eq = sub / np.where(nr[:, band] == 0.0, 1.0, nr[:, band]).T[:, :, None]
        singular[band] = _svd_singular(eq, rtol)
    return Factor(q=Q, lower=Lw, pivots=d, row_norms=nr, singular=singular)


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


def _lower_inverse(M: np.ndarray) -> np.ndarray:
    """Inverses of a (m, m, B) stack of lower-triangular matrices, by forward substitution."""
    m = M.shape[0]
    X = np.zeros_like(M)
    for i in range(m):
        inv = 1.0 / M[i, i]
        X[i, i] = inv
        if i:
            X[i, :i] = -np.einsum("kb,kjb->jb", M[i, :i], X[:i, :i]) * inv
    return X


#: Squarings of W in :func:`_lambda_max` (W^128: members whose second eigenvalue is below
#: ~0.86 of the first are certified; measured 1-3 % fall back on ``eigvalsh``).
_SQUARINGS = 7
#: Relative width of the certified interval [theta, upper] on lambda_max in
#: :func:`_lambda_max` (sigma_min is then accurate to half of it).
_CERTIFY = 4e-11


def _lambda_max(W: np.ndarray) -> np.ndarray:
    """Largest eigenvalues (B,) of a (B, m, m) stack of symmetric positive definite matrices.

    Certified, no LAPACK call for most members: with A = (W / tr W)^(2^s) (s squarings),
    the column x of A with the largest diagonal is a power-iteration vector, and

        theta = x^T W x / x^T x <= lambda_max <= tr(W) tr(A)^(1/2^s) = upper

    (a Rayleigh quotient, and lambda_max^(2^s) <= tr(W^(2^s)) for a positive
    semidefinite W). Where upper - theta <= _CERTIFY theta, theta is returned (relative
    error below _CERTIFY; measured ~2e-15 against ``eigvalsh``); the other members (second
    eigenvalue close to the first) get ``eigvalsh``. A has trace 1, so its powers neither
    overflow nor lose the dominant eigenvalue (>= 6^-128 tr for m = 6) to underflow.
    """
    t = np.trace(W, axis1=1, axis2=2)
    A0 = W / t[:, None, None]
    A = A0
    for _ in range(_SQUARINGS):
        A = A @ A
    dg = np.diagonal(A, axis1=1, axis2=2)
    upper = t * np.sum(dg, axis=1) ** (1.0 / 2**_SQUARINGS)
    x = A[np.arange(A.shape[0]), np.argmax(dg, axis=1)]  # a row = a column (symmetric)
    # with the trace-1 A0 (entries <= 1, x >= 6^-129): no under- or overflow at any scale
    theta = t * np.einsum("bi,bi->b", np.einsum("bij,bj->bi", A0, x), x) / np.einsum(
        "bi,bi->b", x, x)
    todo = np.flatnonzero(~(upper - theta <= _CERTIFY * theta))
    if todo.size:
        theta[todo] = np.linalg.eigvalsh(W[todo])[:, -1]
    return theta


def _sigma_min(fac: Factor, arr: np.ndarray) -> np.ndarray:
    """sigma_min(J) (task units) of the regular members, from the m x m factor.

    J = M Q with M = diag(row_norms) L lower triangular, so sigma_min(J) = sigma_min(M)
    = 1 / sqrt(lambda_max(W)), W = M^-T M^-1: the largest eigenvalue of a symmetric m x m
    matrix (:func:`_lambda_max`, relative accuracy ~ eps), with M^-1 by forward
    substitution (relative accuracy ~ eps cond(J), like an SVD of J). Singular members
    get NaN here (the caller takes their SVD).
    """
    M = fac.row_norms[:, None, :] * fac.lower
    m, _, B = M.shape
    if fac.singular.any():
        M[:, :, fac.singular] = np.eye(m)[:, :, None]
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        X = _lower_inverse(M)
        # (B, m, m) C-contiguous for the batched matmuls (einsum writing "bij" directly,
        # or with order="C", is 1.5-3.5x slower than this copy)
        W = np.ascontiguousarray(np.moveaxis(np.einsum("kib,kjb->ijb", X, X), -1, 0))
    fine = np.isfinite(W).all(axis=(1, 2))
    with np.errstate(all="ignore"):  # a non-finite estimate is not certified
        if fine.all():
            lam = _lambda_max(W)
        else:
            lam = np.zeros(B)
            lam[fine] = _lambda_max(W[fine])
    with np.errstate(divide="ignore"):
        out = 1.0 / np.sqrt(lam)
    # over- or underflow of M^-1 (entries beyond ~1e+-150): the SVD of J for those
    rest = np.flatnonzero(~(np.isfinite(out) & (lam > 0.0)) & ~fac.singular)
    if rest.size:
        out[rest] = np.linalg.svd(arr[rest], compute_uv=False)[:, -1]
    out[fac.singular] = np.nan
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
    factor's inverse, seven batched squarings and ``eigvalsh`` for the 1-3 % it cannot
    certify; about half the cost of the call for Panda, K = 1) and leaves it NaN.
    """
    arr = np.asarray(jacobians, dtype=float)
    if arr.ndim != 3:
        raise InputError(f"expected a (B, m, n) stack of Jacobians, got shape {arr.shape}")
    B, m, n = arr.shape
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
        return concatenate([worst_case_jacobians(arr[i : i + block], K, singular_values)
                            for i in range(0, B, block)])
    if B == 1:
        # numpy's einsum takes another summation path for a batch of one; evaluate a
        # batch of two so that a row's result never depends on the chunk it is in
        two = worst_case_jacobians(np.concatenate([arr, arr]), K, singular_values)
        return WorstCase(K, *(getattr(two, k)[:1] for k in (
            "worst", "worst_subset", "rho1", "sigma_min", "manipulability", "singular")),
            bounds=two.bounds)
    fac = factor(arr, lower=singular_values)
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
    sigma = _sigma_min(fac, arr) if singular_values else np.full(B, np.nan)
    if singular_values and singular.any():
        # the factor of a singular member is meaningless: the SVD of J itself
        bad = np.flatnonzero(singular)
        sub = arr[bad]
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
    """One chunk; every chunk's Jacobians by the same method (bit-identical rows)."""
    if method is None:
        return worst_case_jacobians(mech.jacobians(qs), K, singular_values)
    if tips:
        J, P = mech.jacobians_and_tips(qs, method=method)
        return dataclasses.replace(worst_case_jacobians(J, K, singular_values), tip_positions=P)
    return worst_case_jacobians(mech.jacobians(qs, method=method), K, singular_values)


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
    "worst_case_jacobians",
]
