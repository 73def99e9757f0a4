"""The batch kernel's contract computed the plain way: the test oracle and benchmark baseline.

:func:`worst_case_reference` returns the :class:`~fault_tolerance.batch.kernel.WorstCase`
of :func:`~fault_tolerance.batch.kernel.worst_case_jacobians` from numpy's SVD and the
definition of rho (eq. 2 of Roberts et al. 2008), with none of the kernel's machinery
(no Householder factor, no principal minors, no certified sigma_min):

- singular: the scale-free rule on the SVD of the row-equilibrated J (s_min <= RANK_RTOL
  s_max; a zero row or a non-finite entry is singular);
- sigma_min(J) and w(J) = prod(s) from the SVD of J;
- rho_F = w(J_-F) / w(J) by deleting the columns F (an SVD of each reduced Jacobian),
  exactly 0 for f > r, then the kernel's rule for reporting rho
  (:func:`~fault_tolerance.core.numerics.rho_from_minors` of rho^2);
- the worst subset is the first smallest in lexicographic order.

One to two orders of magnitude slower than the kernel (an SVD per subset and
configuration; ``benchmarks/bench_kernel.py`` prints the ratios) and, as every float64
method, accurate to about eps cond(J); more accurate than the kernel's minors for a small
rho of f >= 2 (a minor's rounding of ~1e-16 is ~1e-16 / 2 rho in rho).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.batch.factor import svd_singular
from fault_tolerance.batch.kernel import (
    WorstCase,
    check_columns,
    check_levels,
    empty_worst_case,
    level_bounds,
)
from fault_tolerance.core.numerics import first_worst, rho_from_minors
from fault_tolerance.core.subsets import subsets
from fault_tolerance.core.validate import bounded_slices, check_stack


def reference_singular(jacobians: np.ndarray) -> np.ndarray:
    """(B,) True where a (B, m, n) member is rank-deficient by the scale-free SVD rule."""
    finite = np.isfinite(jacobians).all(axis=(1, 2))
    norms = np.linalg.norm(np.where(finite[:, None, None], jacobians, 1.0), axis=2)
    fine = finite & (norms > 0.0).all(axis=1)
    singular = ~fine
    if fine.any():
        eq = jacobians[fine] / norms[fine][:, :, None]
        singular[fine] = svd_singular(eq)
    return singular


def deletion_rho(jacobians: np.ndarray, w: np.ndarray, f: int) -> np.ndarray:
    """(B, C(n, f)) rho of every f-subset by column deletion, w(J_-F) / w(J), clipped.

    ``jacobians`` are finite (B, m, n), ``w`` their (B,) w(J) > 0; exactly 0 for f > n - m.
    """
    B, m, n = jacobians.shape
    idx = subsets(n, f)
    if f > n - m:
        return np.zeros((B, idx.shape[0]))
    kept = np.ones((idx.shape[0], n), dtype=bool)
    kept[np.arange(idx.shape[0])[:, None], idx] = False
    cols = np.nonzero(kept)[1].reshape(idx.shape[0], n - f)  # (C, n - f), ascending
    out = np.empty((B, idx.shape[0]))
    for sl in bounded_slices(idx.shape[0], 8 * B * m * (n - f) * 3):
        reduced = np.moveaxis(jacobians[:, :, cols[sl]], 2, 0)  # (c, B, m, n - f)
        ratio = np.prod(np.linalg.svd(reduced, compute_uv=False), axis=-1) / w
        out[:, sl] = rho_from_minors(np.square(ratio)).T
    return out


def worst_case_reference(
    jacobians: Any, max_failures: int = 1, singular_values: bool = True, exclude: Any = ()
) -> WorstCase:
    """:class:`WorstCase` of a (B, m, n) stack the plain way (module docstring).

    The contract of :func:`~fault_tolerance.batch.kernel.worst_case_jacobians`: worst
    (B, K) and worst_subset (B, K) per level, rho1 (B, n), sigma_min, manipulability and
    singular (B,), bounds (K,); NaN and -1 where singular, sigma_min NaN with
    ``singular_values=False``. w(J) of a finite singular member is the product of its
    singular values (the kernel's too when ``singular_values``; without, the kernel's is
    the product of its pivots, also ~0). ``exclude``: columns that cannot fail; a subset
    holding one is passed over by the argmin (set to +inf), nothing else changes.

    Raises:
        InputError, NotRedundantError, ProblemTooLarge: as the kernel.
    """
    arr = check_stack(jacobians)
    B, m, n = arr.shape
    exclude = check_columns(exclude, n)
    K = check_levels(n, m, max_failures, exclude)
    if B == 0:
        return empty_worst_case(n, m, K)
    finite = np.isfinite(arr).all(axis=(1, 2))
    s = np.full((B, m), np.nan)
    s[finite] = np.linalg.svd(arr[finite], compute_uv=False)
    w = np.prod(s, axis=1)
    singular = reference_singular(arr)
    ok = ~singular
    worst = np.full((B, K), np.nan)
    which = np.full((B, K), -1, dtype=np.int64)
    rho1 = np.full((B, n), np.nan)
    for f in range(1, K + 1):
        rho = deletion_rho(arr[ok], w[ok], f)
        if f == 1:
            rho1[ok] = rho
        if exclude:
            cannot = np.asarray(np.isin(subsets(n, f), exclude).any(axis=1))
            rho = np.where(cannot[None, :], np.inf, rho)
        which[ok, f - 1] = first_worst(rho, axis=1)
        worst[ok, f - 1] = np.min(rho, axis=1)
    return WorstCase(
        max_failures=K,
        worst=worst,
        worst_subset=which,
        rho1=rho1,
        sigma_min=s[:, -1] if singular_values else np.full(B, np.nan),
        manipulability=w,
        singular=singular,
        bounds=level_bounds(n, m, K),
    )


__all__ = ["deletion_rho", "reference_singular", "worst_case_reference"]
