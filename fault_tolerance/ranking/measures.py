"""Global measures of one candidate robot over joint-space samples, as exact partial reductions.

Per configuration q (one row of a sample block), with J = J(q) the (m, n) tip Jacobian
(Pinocchio, tip point, world axes), J_-i the Jacobian without column i (joint i locked) and
rho_F the relative manipulability w(J_-F) / w(J) of eq. (3) for a set F of failed joints:

======================  ====================================================================
quantity                value at one configuration
======================  ====================================================================
``pre_w``               w(J)^(1/m), w(J) = sqrt(det(J J^T)) (geometric mean of the singular
                        values: a length-like dexterity)
``pre_smin``            sigma_min(J)
``post_w``              min_i w(J_-i)^(1/m) = (w(J) min_i rho_i)^(1/m) (the worst single
                        failure's dexterity; 0 where J is singular)
``post_smin``           min_i sigma_min(J_-i) (from the eigenvalues of J J^T - c_i c_i^T)
``rho<f>``              min over f-subsets F of rho_F (the kernel's worst case; NaN where J
                        is singular, and left out of its statistics)
======================  ====================================================================

For each quantity the candidate's measures are its mean and its 5 % quantile over the
samples (``<quantity>_mean``, ``<quantity>_q05``; the quantile is numpy's default, linear
interpolation between order statistics), and ``singular_fraction`` is the fraction of
samples where J is numerically rank-deficient (:func:`fault_tolerance.singular_mask`).
w and rho do not depend on the tip point or the world frame (they change J by a matrix of
determinant 1); sigma_min does (a tip further from the axes has larger linear rows).

A sample block reduces to a :class:`Partial`: float sums (added in block order), counts, and
the k smallest values of each quantity, k = floor(0.05 (S - 1)) + 2 for S samples in all.
The 5 % quantile of all S values needs only the order statistics floor(h) and floor(h) + 1,
h = 0.05 (V - 1), V <= S, and the k smallest of a union are among the k smallest of its
parts, so the merged quantile is exact and does not depend on how samples are blocked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch.kernel import worst_case_jacobians

#: The quantile reported next to each mean.
QUANTILE = 0.05
#: The per-configuration quantities before the worst-case rho levels.
BASE_QUANTITIES = ("pre_w", "pre_smin", "post_w", "post_smin")


def quantity_names(max_failures: int) -> tuple[str, ...]:
    """Quantity names: the dexterities, then ``rho1`` .. ``rho<K>``."""
    return BASE_QUANTITIES + tuple(f"rho{f}" for f in range(1, max_failures + 1))


def measure_names(max_failures: int) -> tuple[str, ...]:
    """Column names of the measures: ``<quantity>_mean``, ``<quantity>_q05``, singular."""
    out = []
    for q in quantity_names(max_failures):
        out += [f"{q}_mean", f"{q}_q05"]
    return tuple(out) + ("singular_fraction",)


def keep_count(samples: int) -> int:
    """k, the number of smallest values a partial keeps for the exact 5 % quantile."""
    return int(np.floor(QUANTILE * (max(int(samples), 1) - 1))) + 2


def sample_quantities(jacobians: np.ndarray, max_failures: int,
                      cannot_fail: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Per-configuration quantities of a (B, m, n) stack of Jacobians.

    ``cannot_fail``: columns of joints that cannot fail (left out of every failure: the
    post-failure minima and the worst cases are over the other joints and subsets).

    Returns:
        (values, singular): values (B, Q) in the order of :func:`quantity_names` (NaN in the
        rho columns where singular), singular (B,) bool.
    """
    Js = np.asarray(jacobians, dtype=float)
    B, m, _n = Js.shape
    wc = worst_case_jacobians(Js, max_failures, exclude=cannot_fail)
    w = wc.manipulability
    sing = wc.singular
    min_rho1 = np.where(sing, 0.0, np.nan_to_num(wc.worst[:, 0], nan=0.0))
    G = Js @ Js.transpose(0, 2, 1)
    Gi = G[:, None] - np.einsum("bmi,bki->bimk", Js, Js)
    lam = np.linalg.eigvalsh(Gi)[..., 0]
    if cannot_fail:
        lam = np.delete(lam, list(cannot_fail), axis=1)
    values = np.empty((B, len(BASE_QUANTITIES) + max_failures))
    values[:, 0] = np.maximum(w, 0.0) ** (1.0 / m)
    values[:, 1] = wc.sigma_min
    values[:, 2] = np.maximum(w * min_rho1, 0.0) ** (1.0 / m)
    values[:, 3] = np.sqrt(np.maximum(lam, 0.0)).min(axis=1)
    values[:, 4:] = wc.worst
    return values, sing


@dataclass(frozen=True, eq=False)
class Partial:
    """Partial reduction of the quantities of C candidates over one block of samples.

    Attributes:
        count: (C, Q) number of values (non-NaN) per quantity.
        total: (C, Q) sum of the values.
        smallest: (C, Q, k) the k smallest values, ascending, +inf padded.
        singular: (C,) number of singular samples.
        samples: number of samples in the block.
    """

    count: np.ndarray
    total: np.ndarray
    smallest: np.ndarray
    singular: np.ndarray
    samples: int


def reduce_block(values: np.ndarray, singular: np.ndarray, k: int) -> Partial:
    """The :class:`Partial` of C candidates' values (C, B, Q) and singular flags (C, B)."""
    valid = ~np.isnan(values)
    filled = np.where(valid, values, np.inf)
    kk = min(k, values.shape[1])
    low = np.sort(filled, axis=1)[:, :kk].transpose(0, 2, 1)
    if kk < k:
        pad = np.full(low.shape[:2] + (k - kk,), np.inf)
        low = np.concatenate([low, pad], axis=2)
    return Partial(
        count=valid.sum(axis=1),
        total=np.where(valid, values, 0.0).sum(axis=1),
        smallest=low,
        singular=singular.sum(axis=1),
        samples=int(values.shape[1]),
    )


def merge(parts: list[Partial]) -> Partial:
    """Merge the partials of consecutive sample blocks of the same candidates (in order)."""
    total = parts[0].total.copy()
    count = parts[0].count.copy()
    singular = parts[0].singular.copy()
    for p in parts[1:]:
        total += p.total
        count += p.count
        singular += p.singular
    k = parts[0].smallest.shape[2]
    low = np.sort(np.concatenate([p.smallest for p in parts], axis=2), axis=2)[..., :k]
    return Partial(count, total, low, singular, sum(p.samples for p in parts))


def finalize(part: Partial) -> np.ndarray:
    """The measures (C, 2 Q + 1) of a merged partial, columns as :func:`measure_names`."""
    C, Q = part.count.shape
    out = np.empty((C, 2 * Q + 1))
    with np.errstate(invalid="ignore", divide="ignore"):
        out[:, 0 : 2 * Q : 2] = np.where(part.count > 0, part.total / part.count, np.nan)
    h = QUANTILE * (part.count - 1)
    lo = np.floor(h).astype(np.int64)
    k = part.smallest.shape[2]
    lo_c = np.clip(lo, 0, k - 1)
    hi_c = np.clip(lo + 1, 0, k - 1)
    x0 = np.take_along_axis(part.smallest, lo_c[..., None], axis=2)[..., 0]
    x1 = np.take_along_axis(part.smallest, hi_c[..., None], axis=2)[..., 0]
    x1 = np.where(lo + 1 < part.count, x1, x0)
    with np.errstate(invalid="ignore"):  # inf - inf where a quantity has no value
        q = x0 + (h - lo) * (x1 - x0)
    out[:, 1 : 2 * Q : 2] = np.where(part.count > 0, q, np.nan)
    out[:, -1] = part.singular / max(part.samples, 1)
    return out


__all__ = [
    "BASE_QUANTITIES",
    "QUANTILE",
    "Partial",
    "finalize",
    "keep_count",
    "measure_names",
    "merge",
    "quantity_names",
    "reduce_block",
    "sample_quantities",
]
