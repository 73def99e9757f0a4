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

from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import RANK_RTOL, bound, null_spaces_batch, rho_from_null_space
from .errors import InputError

#: Default number of configurations per chunk.
CHUNK_SIZE = 4096


def singular_mask(jacobians: np.ndarray, rtol: float = RANK_RTOL) -> np.ndarray:
    """True for the members of a (B, m, n) stack that are numerically rank-deficient.

    Scale-free: each row is divided by its norm first (a row of zeros is singular), and
    the rank test is sigma_min < rtol * sigma_max of the equilibrated matrix.
    """
    arr = np.asarray(jacobians, dtype=float)
    norms = np.sqrt(np.einsum("bij,bij->bi", arr, arr))
    zero_row = np.any(norms == 0.0, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        eq = arr / np.where(norms == 0.0, 1.0, norms)[..., None]
    s = np.linalg.svd(eq, compute_uv=False)
    bad = ~np.all(np.isfinite(arr), axis=(-1, -2))
    return zero_row | bad | (s[:, -1] <= rtol * np.maximum(s[:, 0], np.finfo(float).tiny))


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
    """

    max_failures: int
    worst: np.ndarray
    worst_subset: np.ndarray
    rho1: np.ndarray
    sigma_min: np.ndarray
    manipulability: np.ndarray
    singular: np.ndarray
    bounds: np.ndarray

    def __len__(self) -> int:
        """Number of configurations."""
        return int(self.singular.shape[0])


def worst_case_jacobians(jacobians: Any, max_failures: int = 1) -> WorstCase:
    """:class:`WorstCase` of a (B, m, n) stack of Jacobians (one chunk, no chunking)."""
    arr = np.asarray(jacobians, dtype=float)
    if arr.ndim != 3:
        raise InputError(f"expected a (B, m, n) stack of Jacobians, got shape {arr.shape}")
    B, m, n = arr.shape
    K = int(max_failures)
    singular = singular_mask(arr)
    safe = np.where(singular[:, None, None], np.eye(m, n), arr)
    N, s = null_spaces_batch(safe, return_singular_values=True)
    worst = np.empty((B, K))
    which = np.empty((B, K), dtype=np.int64)
    rho1 = None
    for f in range(1, K + 1):
        rho = rho_from_null_space(N, f)
        if f == 1:
            rho1 = rho.copy()
        which[:, f - 1] = np.argmin(rho, axis=-1)
        worst[:, f - 1] = np.take_along_axis(rho, which[:, f - 1 : f], axis=-1)[:, 0]
    if rho1 is None:
        rho1 = rho_from_null_space(N, 1)
    worst[singular] = np.nan
    which[singular] = -1
    rho1[singular] = np.nan
    s_true = np.linalg.svd(arr, compute_uv=False) if singular.any() else s
    return WorstCase(
        max_failures=K,
        worst=worst,
        worst_subset=which,
        rho1=rho1,
        sigma_min=s_true[:, -1].copy(),
        manipulability=np.prod(s_true, axis=-1),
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
    )


def worst_case(
    mech: Any, qs: Any, max_failures: int = 1, chunk_size: int = CHUNK_SIZE
) -> WorstCase:
    """Worst-case rho per f <= ``max_failures`` for each configuration of ``qs``.

    Args:
        mech: a :class:`fault_tolerance.Mechanism`.
        qs: (B, n) configurations (radians or metres), or (n,) for one.
        max_failures: K >= 1.
        chunk_size: configurations per chunk (memory is O(chunk_size * C(n, K))).

    Returns:
        A :class:`WorstCase` with B rows, independent of ``chunk_size``.
    """
    if int(max_failures) != max_failures or max_failures < 1:
        raise InputError(f"max_failures must be an integer >= 1, got {max_failures!r}")
    if mech.r < 1:
        from .errors import NotRedundantError

        raise NotRedundantError(mech.n, mech.m)
    arr = np.atleast_2d(np.asarray(qs, dtype=float))
    if int(max_failures) > mech.n:
        raise InputError(f"max_failures must be <= n = {mech.n}, got {max_failures}")
    chunk = max(1, int(chunk_size))
    parts = [
        worst_case_jacobians(mech.jacobians(arr[i : i + chunk]), int(max_failures))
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
