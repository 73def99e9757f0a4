"""Exact, order-independent partial reductions of one chunk's per-configuration measures.

A chunk's :class:`WorstCase` is reduced to a :class:`JointStats`: counts and histograms
with fixed bin edges (integers: exact in any order), minima and maxima (exact in any
order) and float sums, which the caller adds in chunk order (the engine's ``consume``),
so a map is bitwise identical for any backend and any number of workers.

Singular configurations (:func:`fault_tolerance.singular_mask`) are counted in
``singular`` and left out of every other statistic (their rho is undefined).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from math import comb

import numpy as np

from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.core.quantiles import fine_histogram

#: Bins of the worst-case rho histogram on [0, 1] (the CDF of ``--plot`` and the JSON;
#: the quantiles come from the fine histogram ``rho_fine``, certified).
RHO_BINS = 1000
#: Edges of the log10 histograms of sigma_min(J) and w(J): 0.1 decade from 1e-12 to 1e4
#: (values outside fall in the first or last bin; min and max are kept exactly).
LOG_EDGES = np.round(np.linspace(-12.0, 4.0, 161), 10)


def rho_edges() -> np.ndarray:
    """The (RHO_BINS + 1,) bin edges of the rho histograms: 0, 1/RHO_BINS, ..., 1."""
    return np.linspace(0.0, 1.0, RHO_BINS + 1)


def _add(a, b):
    return a + b


#: How each field of :class:`JointStats` combines across chunks.
_RULES = {"min": np.fmin, "max": np.fmax}


@dataclass(frozen=True, eq=False)
class JointStats:
    """Joint-space partial statistics of a set of configurations (one chunk or a merge).

    K is the number of failure levels, n the number of joints; "regular" means not
    singular. Fields ending in ``_min``/``_max`` combine by min/max, all others by sum.

    Attributes:
        samples: configurations.
        singular: singular configurations.
        rho_hist: (K, RHO_BINS) histogram of the worst-case rho per f (regular samples).
        rho_fine: (K, :data:`~fault_tolerance.core.quantiles.BINS`) its fine histogram with
            exact bin edges (the certified quantiles).
        rho_min: (K,) smallest worst-case rho (NaN if no regular sample).
        rho_max: (K,) largest worst-case rho.
        rho_sum: (K,) sum of the worst-case rho.
        rho_sq: (K,) sum of its squares.
        worst_counts: (sum_f C(n, f),) how often each f-subset is the worst, the subsets
            of f = 1, 2, ... concatenated in :func:`fault_tolerance.subsets` order.
        critical: (n,) how often each joint is critical (rho = 0 when it fails alone).
        sig_hist: (len(LOG_EDGES) - 1,) histogram of log10 sigma_min(J).
        sig_min, sig_max, sig_sum, sig_sq: sigma_min(J) extremes and sums.
        w_hist, w_min, w_max, w_sum, w_sq: the same for w(J).
        rho_sig: (K,) sum of worst-case rho times sigma_min (for the correlation).
        rho_w: (K,) sum of worst-case rho times w.
        at_levels: (K,) samples whose worst-case rho is >= the level given per f (the
            threshold times bound (9); exact, not bin-resolved).
        post_max: (K,) the largest worst post-failure manipulability rho w(J) per f.
    """

    samples: int
    singular: int
    rho_hist: np.ndarray
    rho_fine: np.ndarray
    rho_min: np.ndarray
    rho_max: np.ndarray
    rho_sum: np.ndarray
    rho_sq: np.ndarray
    worst_counts: np.ndarray
    critical: np.ndarray
    sig_hist: np.ndarray
    sig_min: float
    sig_max: float
    sig_sum: float
    sig_sq: float
    w_hist: np.ndarray
    w_min: float
    w_max: float
    w_sum: float
    w_sq: float
    rho_sig: np.ndarray
    rho_w: np.ndarray
    at_levels: np.ndarray
    post_max: np.ndarray

    @property
    def regular(self) -> int:
        """Number of regular (non-singular) configurations."""
        return int(self.samples - self.singular)

    def merge(self, other: JointStats) -> JointStats:
        """The statistics of both sets (``self`` first: float sums in that order)."""
        out = {}
        for f in fields(self):
            rule = _RULES.get(f.name.rsplit("_", 1)[-1], _add)
            out[f.name] = rule(getattr(self, f.name), getattr(other, f.name))
        return JointStats(**out)


def _log_hist(values: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        logs = np.log10(values)
    idx = np.searchsorted(LOG_EDGES, logs, side="right") - 1
    idx = np.clip(idx, 0, LOG_EDGES.size - 2)
    return np.bincount(idx, minlength=LOG_EDGES.size - 1).astype(np.int64)


def _extreme(fn, values: np.ndarray) -> float:
    return float(fn(values)) if values.size else float("nan")


def joint_stats(wc, n: int, levels: np.ndarray | None = None) -> JointStats:
    """Reduce a chunk's :class:`~fault_tolerance.batch.kernel.WorstCase` (n joints).

    ``levels`` (K,): count the samples whose worst-case rho per f is at least that value
    (default: 0, every regular sample).
    """
    K = int(wc.max_failures)
    ok = ~np.asarray(wc.singular, dtype=bool)
    worst = np.asarray(wc.worst)[ok]  # (R, K)
    which = np.asarray(wc.worst_subset)[ok]
    sig = np.asarray(wc.sigma_min)[ok]
    w = np.asarray(wc.manipulability)[ok]
    bins = np.clip((worst * RHO_BINS).astype(np.int64), 0, RHO_BINS - 1)
    hist = np.stack([np.bincount(bins[:, k], minlength=RHO_BINS) for k in range(K)])
    counts = [np.bincount(which[:, k], minlength=comb(n, k + 1)) for k in range(K)]
    rho1 = np.asarray(wc.rho1)[ok]
    return JointStats(
        samples=int(ok.size),
        singular=int((~ok).sum()),
        rho_hist=hist.astype(np.int64),
        rho_fine=np.stack([fine_histogram(worst[:, k]) for k in range(K)]),
        rho_min=worst.min(axis=0) if worst.size else np.full(K, np.nan),
        rho_max=worst.max(axis=0) if worst.size else np.full(K, np.nan),
        rho_sum=worst.sum(axis=0),
        rho_sq=(worst * worst).sum(axis=0),
        worst_counts=np.concatenate(counts).astype(np.int64),
        critical=(rho1 < ZERO_TOL).sum(axis=0).astype(np.int64),
        sig_hist=_log_hist(sig),
        sig_min=_extreme(np.min, sig),
        sig_max=_extreme(np.max, sig),
        sig_sum=float(sig.sum()),
        sig_sq=float((sig * sig).sum()),
        w_hist=_log_hist(w),
        w_min=_extreme(np.min, w),
        w_max=_extreme(np.max, w),
        w_sum=float(w.sum()),
        w_sq=float((w * w).sum()),
        # numpy reductions, not BLAS (a threaded gemv sums in an order that depends on
        # the thread count, and Dask workers run BLAS single-threaded)
        rho_sig=np.sum(worst * sig[:, None], axis=0),
        rho_w=np.sum(worst * w[:, None], axis=0),
        at_levels=(worst >= (np.zeros(K) if levels is None else np.asarray(levels))[None, :]
                   ).sum(axis=0).astype(np.int64),
        post_max=(worst * w[:, None]).max(axis=0) if worst.size else np.full(K, np.nan),
    )


def correlation(n: int, sx: float, sxx: float, sy: float, syy: float, sxy: float) -> float:
    """Pearson correlation from sums (NaN when a variance is zero or n < 2)."""
    if n < 2:
        return float("nan")
    vx = sxx - sx * sx / n
    vy = syy - sy * sy / n
    if vx <= 0 or vy <= 0:
        return float("nan")
    return float((sxy - sx * sy / n) / np.sqrt(vx * vy))
