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

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fault_tolerance.batch.factor import (
    factor_batch_last,
    members,
    projector_batch,
    projector_diagonal,
)
from fault_tolerance.batch.factor import singular_mask as _singular_mask
from fault_tolerance.batch.scratch import BLOCK as _BLOCK
from fault_tolerance.batch.sigma_min import sigma_min
from fault_tolerance.core import minors as minor_ops
from fault_tolerance.core import validate
from fault_tolerance.core.analysis import bound
from fault_tolerance.core.invariant import present
from fault_tolerance.core.minors import minor_slices
from fault_tolerance.core.numerics import RANK_RTOL, TIE_TOL, first_worst, rho_from_minors
from fault_tolerance.core.subsets import failable_subsets
from fault_tolerance.core.validate import (
    check_failable,
    check_max_failures,
    check_problem_size,
    check_rtol,
    check_stack,
)
from fault_tolerance.errors import NotRedundantError

#: Default number of configurations per chunk.
CHUNK_SIZE = 4096


def _worst_minor(P: np.ndarray, f: int, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest rho over the (C, f) subsets ``idx`` of a (n, n, B) stack, and its row in ``idx``.

    The smallest is exact; its row is the first within ``TIE_TOL`` of it
    (:func:`fault_tolerance.core.numerics.first_worst` over all of ``idx``), so ties that
    rounding breaks name the first subset, as :func:`fault_tolerance.analyze` does, whatever
    the slicing of :func:`fault_tolerance.core.minors.minor_slices`: each slice keeps its
    smallest, its own first within ``TIE_TOL`` of that and the value there; a member whose
    global smallest is lower than that value by more than ``TIE_TOL`` (near-ties in a chain
    across slices) has that slice scanned again.
    """
    parts = []
    for s, minors in minor_slices(P, idx):
        rho = rho_from_minors(minors)
        arg = first_worst(rho, axis=0)
        parts.append((s, rho.shape[0], arg, np.min(rho, axis=0),
                      np.take_along_axis(rho, arg[None], axis=0)[0]))
    present(parts or None, "idx has a subset: one slice at least")
    if len(parts) == 1:
        return parts[0][3], parts[0][2]
    best = np.minimum.reduce([part[3] for part in parts])
    at = np.full(best.shape, -1, dtype=np.int64)
    for s, count, arg, low, there in parts:
        first = (at < 0) & (low <= best + TIE_TOL)  # this slice holds the first of them
        at = np.where(first & (there <= best + TIE_TOL), arg + s, at)
        again = np.flatnonzero(first & (there > best + TIE_TOL))
        if again.size:
            at.reshape(-1)[again] = s + _first_within(P, idx[s:s + count], again,
                                                      best.reshape(-1)[again])
    return best, at


def _first_within(P: np.ndarray, idx: np.ndarray, members: np.ndarray,
                  best: np.ndarray) -> np.ndarray:
    """The first row of ``idx`` whose rho is within ``TIE_TOL`` of ``best``, per member.

    ``members`` index the flattened batch axes of P (n, n, B...); ``best`` (len(members),).
    """
    n = P.shape[0]
    sub = P.reshape(n, n, -1)[:, :, members]
    rho = rho_from_minors(minor_ops.minors(sub, idx))
    return np.argmax(rho <= best + TIE_TOL, axis=0)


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


def check_levels(n: int, m: int, max_failures: Any, exclude: tuple[int, ...] = ()) -> int:
    """K = ``max_failures`` for (m, n) Jacobians, checked; the kernel's (and reference's) rule.

    ``exclude``: the checked columns that cannot fail (K may not exceed the others).

    Raises:
        NotRedundantError: n <= m.
        InputError: K not a whole number in 1..n (1..n - len(exclude)).
        ProblemTooLarge: more subsets than :func:`~fault_tolerance.core.validate.
            check_problem_size` allows (levels above r = n - m are 0 without work).
    """
    if n <= m:
        raise NotRedundantError(n, m)
    K = check_max_failures(max_failures, n)
    check_failable(K, n, exclude)
    check_problem_size(n, m, min(K, n - m))
    return K


def check_columns(exclude: Any, n: int) -> tuple[int, ...]:
    """The columns that cannot fail as a sorted tuple of indices in 0..n-1 (names ``q1..qn``)."""
    from fault_tolerance.core.validate import check_exclude

    return check_exclude(exclude, [f"q{i + 1}" for i in range(n)]) if exclude else ()


def level_bounds(n: int, m: int, K: int) -> np.ndarray:
    """(K,) the bound (9) sqrt(C(r, f) / C(n, f)) for f = 1..K, r = n - m."""
    return np.array([bound(n, n - m, f) for f in range(1, K + 1)])


def empty_worst_case(n: int, m: int, K: int) -> WorstCase:
    """The :class:`WorstCase` of no configurations."""
    e = np.zeros((0, K))
    return WorstCase(K, e, e.astype(np.int64), np.zeros((0, n)), np.zeros(0), np.zeros(0),
                     np.zeros(0, dtype=bool), level_bounds(n, m, K))


def _block_size(n: int, K: int) -> int:
    """Members per block of the kernel for n joints and K levels.

    Cache-sized (the (m, n, B) temporaries of a block stay in L2), fewer when the
    (n, n, B) projectors of a block would exceed the temporaries' budget.
    """
    return _BLOCK if K == 1 else min(_BLOCK, max(2, validate.SUBSET_SLICE_BYTES // (16 * n * n)))


def worst_case_jacobians(
    jacobians: Any, max_failures: int = 1, singular_values: bool = True, exclude: Any = ()
) -> WorstCase:
    """:class:`WorstCase` of a (B, m, n) stack of Jacobians (one chunk, no chunking).

    No per-configuration SVD for rho: a batched Householder QR of J^T gives an
    orthonormal null-space basis N (:func:`fault_tolerance.batch.factor.factor`), rho^2
    are the principal minors of P = N N^T (:func:`fault_tolerance.core.minors.minors`),
    w(J) is the product of the pivots and the row norms. Singular members
    (:func:`singular_mask`) get NaN and -1 without affecting the others.
    ``singular_values=False`` skips sigma_min(J) (:func:`fault_tolerance.batch.sigma_min.
    sigma_min`: the m x m factor's inverse, four to seven batched squarings and
    ``eigvalsh`` for the 0.3 % it cannot certify) and leaves it NaN.
    :func:`fault_tolerance.batch.reference.worst_case_reference` is the same contract
    computed the plain way (an SVD per configuration and column deletion).
    ``exclude``: column indices of joints that cannot fail: the worst cases are over the
    subsets without them (``worst_subset`` still indexes the full lexicographic order;
    ``rho1`` still has every column).
    """
    arr = check_stack(jacobians)
    return worst_case_batch_last(np.moveaxis(arr, 0, -1), max_failures, singular_values,
                                 exclude)


def _singular_members(A: np.ndarray, bad: np.ndarray, sigma: np.ndarray, w: np.ndarray,
                      singular_values: bool) -> None:
    """Set sigma_min and w (B,) of the singular members ``bad`` of an (m, n, B) stack.

    The factor of a singular member is meaningless: with ``singular_values`` both come
    from the SVD of J itself (NaN for a non-finite member); without, w from the pivots is
    ~0 for a rank-deficient member and is NaN for a non-finite one.
    """
    sub = members(A, bad)
    fin = np.isfinite(sub).all(axis=(1, 2))
    if singular_values:
        s = np.full((bad.size, A.shape[0]), np.nan)
        if fin.any():
            s[fin] = np.linalg.svd(sub[fin], compute_uv=False)
        sigma[bad] = s[:, -1]
        w[bad] = np.prod(s, axis=-1)
    else:
        w[bad[~fin]] = np.nan


def worst_case_batch_last(
    A: np.ndarray, max_failures: int = 1, singular_values: bool = True, exclude: Any = ()
) -> WorstCase:
    """:func:`worst_case_jacobians` of an (m, n, B) stack (any strides; not modified).

    The layout of :meth:`fault_tolerance.Mechanism.jacobians` with ``batch_last=True``:
    the kernel works with the configurations on the last axis, so this skips a
    transposing copy. ``exclude``: the columns that cannot fail (as
    :func:`worst_case_jacobians`).
    """
    m, n, B = A.shape
    exclude = check_columns(exclude, n)
    K = check_levels(n, m, max_failures, exclude)
    if B == 0:
        return empty_worst_case(n, m, K)
    block = _block_size(n, K)
    if block < B:
        return concatenate([worst_case_batch_last(A[:, :, i : i + block], K, singular_values,
                                                  exclude) for i in range(0, B, block)])
    if B == 1:
        # numpy's einsum takes another summation path for a batch of one; evaluate a
        # batch of two so that a row's result never depends on the chunk it is in
        two = worst_case_batch_last(np.concatenate([A, A], axis=-1), K, singular_values,
                                    exclude)
        return replace(two, **{k: getattr(two, k)[:1] for k in (
            "worst", "worst_subset", "rho1", "sigma_min", "manipulability", "singular")})
    fac = factor_batch_last(A, lower=singular_values)
    singular = fac.singular
    diag = projector_diagonal(fac)
    rho1 = np.ascontiguousarray(rho_from_minors(diag).T)  # (B, n): argmin over contiguous rows
    P = projector_batch(fac, diag) if K >= 2 else None
    worst, which = _levels(rho1, P, n, m, K, exclude)
    worst[singular] = np.nan
    which[singular] = -1
    rho1[singular] = np.nan
    with np.errstate(over="ignore"):
        w = np.prod(fac.row_norms * fac.pivots, axis=0)
    sigma = sigma_min(fac, A) if singular_values else np.full(B, np.nan)
    if singular.any():
        _singular_members(A, np.flatnonzero(singular), sigma, w, singular_values)
    return WorstCase(
        max_failures=K,
        worst=worst,
        worst_subset=which,
        rho1=rho1,
        sigma_min=sigma,
        manipulability=w,
        singular=singular,
        bounds=level_bounds(n, m, K),
    )


def _levels(rho1: np.ndarray, P: np.ndarray | None, n: int, m: int, K: int,
            exclude: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(B, K) worst rho and the full-order index of the worst subset, per level f = 1..K.

    Over the failable subsets (:func:`~fault_tolerance.core.subsets.failable_subsets`);
    a level f > n - m is 0 at its first failable subset.
    """
    B = rho1.shape[0]
    worst = np.empty((B, K))
    which = np.empty((B, K), dtype=np.int64)
    for f in range(1, K + 1):
        idx, rows = failable_subsets(n, f, exclude)
        if f > n - m:  # more failures than redundancy: every subset has rho = 0
            worst[:, f - 1], which[:, f - 1] = 0.0, 0 if rows is None else rows[0]
            continue
        if f == 1:
            cols = rho1 if rows is None else rho1[:, rows]
            at = first_worst(cols, axis=1)
            worst[:, 0] = np.min(cols, axis=1)
        else:
            P = present(P, "the caller builds the projector stack when K >= 2")
            worst[:, f - 1], at = _worst_minor(P, f, idx)
        which[:, f - 1] = at if rows is None else rows[at]
    return worst, which


def worst_batch_last(A: np.ndarray, f: int, exclude: tuple[int, ...] = ()) -> np.ndarray:
    """Worst-case rho (B,) over the f-subsets of an (m, n, B) stack; NaN where singular.

    The values of ``worst_case_batch_last(A, f).worst[:, f - 1]``, bit for bit, without
    the rest: no other level, no argmin (the minimum of the minors is taken first and
    clipped after, which commutes: the clip is monotone), no w(J), no sigma_min. This is
    :func:`fault_tolerance.worst_case_batch`; the caller has validated ``A``, ``f`` and
    ``exclude`` (sorted columns that cannot fail).
    """
    m, n, B = A.shape
    block = _block_size(n, f)
    if block < B:
        return np.concatenate([worst_batch_last(A[:, :, i : i + block], f, exclude)
                               for i in range(0, B, block)])
    if B == 1:  # as in worst_case_batch_last: a batch of two
        return worst_batch_last(np.concatenate([A, A], axis=-1), f, exclude)[:1]
    if B == 0:
        return np.zeros(0)
    fac = factor_batch_last(A, lower=False)
    if f > n - m:
        worst = np.zeros(B)
    else:
        diag = projector_diagonal(fac)
        idx, rows = failable_subsets(n, f, exclude)
        if f == 1:
            least = (diag if rows is None else diag[rows]).min(axis=0)
        else:
            P = projector_batch(fac, diag)
            least = np.min([minors.min(axis=0) for _, minors in minor_slices(P, idx)], axis=0)
        worst = rho_from_minors(least)
    worst[fac.singular] = np.nan
    return worst


def worst_case_batch(jacobians: Any, f: int = 1, exclude: Any = ()) -> np.ndarray:
    """Worst-case rho over all f-subsets for each Jacobian of a (B, m, n) stack, shape (B,).

    Vectorized over configurations and subsets (no Python loop over either), without a
    per-configuration SVD (:func:`fault_tolerance.batch.kernel.worst_batch_last`: the worst
    values of :func:`fault_tolerance.batch.kernel.worst_case_jacobians`, bit for bit).
    Jacobians that lose rank (the scale-free :func:`fault_tolerance.singular_mask`) or
    have non-finite entries get NaN, since rho is undefined there; the others are not
    affected. ``exclude``: column indices of joints that cannot fail (the worst case is
    over the f-subsets without them).
    """
    arr = check_stack(jacobians)
    K = check_max_failures(f, arr.shape[2], parameter="f")
    exclude = check_columns(exclude, arr.shape[2])
    check_failable(K, arr.shape[2], exclude, parameter="f")
    check_problem_size(arr.shape[2], arr.shape[1], K, parameter="f")
    return worst_batch_last(np.moveaxis(arr, 0, -1), K, exclude)


def concatenate(parts: list[WorstCase]) -> WorstCase:
    """Join the :class:`WorstCase` of consecutive chunks (one chunk: itself, not a copy)."""
    first = parts[0]
    if len(parts) == 1:
        return first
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


def singular_mask(jacobians: Any, rtol: float = RANK_RTOL) -> np.ndarray:
    """True for the members of a (B, m, n) stack that are numerically rank-deficient.

    Scale-free: each row is divided by its norm first (a row of zeros is singular), and
    the rank test is sigma_min <= ``rtol`` * sigma_max of the equilibrated matrix
    (:func:`fault_tolerance.batch.factor.singular_mask`).

    Args:
        jacobians: a (B, m, n) stack of real Jacobians.
        rtol: the relative rank tolerance, a finite real number in (0, 1) (default
            :data:`~fault_tolerance.core.numerics.RANK_RTOL`).

    Returns:
        (B,) bool.

    Raises:
        InputError: ``rtol`` not in (0, 1), or not a (B, m, n) stack of real numbers.
    """
    return _singular_mask(jacobians, check_rtol(rtol))


__all__ = [
    "WorstCase",
    "check_columns",
    "check_levels",
    "concatenate",
    "empty_worst_case",
    "level_bounds",
    "singular_mask",
    "worst_batch_last",
    "worst_case_batch",
    "worst_case_batch_last",
    "worst_case_jacobians",
]
