"""Certified quantiles of a stream of nonnegative values, in bounded memory.

The values are counted in a fixed histogram whose bins are exact in floating point: each
octave [2^(e-1), 2^e) is split into :data:`SUBDIVISIONS` equal parts (a bin's width is at
most 1/SUBDIVISIONS of its lower edge, 0.2 %), from 2^:data:`E_MIN` (about 8.7e-19) to
2^:data:`E_MAX` (1024), with one bin below (zero and anything smaller) and one above. The
bin of a value is read from its binary exponent and mantissa (:func:`numpy.frexp`), so
binning is exact: no value falls on the wrong side of an edge. Counts are integers, so
histograms of chunks merge exactly in any order.

From the histogram and the exact minimum and maximum, :func:`certified_quantiles` gives,
for each probability q, an interval that certainly contains ``numpy.quantile(values, q)``
(numpy's default linear rule: the order statistics x_(k) and x_(k+1), k = floor((N-1) q),
lie in known bins) and an estimate inside it. :func:`format_certified` prints a value with
only the digits its interval supports: the shortest decimal inside the interval.

This replaces fixed bins on [0, 1], which resolve only 1e-3 and bias small values (issue 25:
a free-swinging q05 of 2.3e-5 came out as 5.9e-5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "BINS", "E_MAX", "E_MIN", "SUBDIVISIONS", "CertifiedQuantiles", "bin_edges",
    "certified_quantiles", "fine_bins", "fine_histogram", "format_certified",
]

#: Bins per octave (a bin's relative width is at most 1 / SUBDIVISIONS).
SUBDIVISIONS = 512
#: The histogram covers [2^E_MIN, 2^E_MAX); below and above are one bin each.
E_MIN, E_MAX = -60, 10
#: Number of bins: underflow, the octaves, overflow.
BINS = (E_MAX - E_MIN) * SUBDIVISIONS + 2


def fine_bins(values: np.ndarray) -> np.ndarray:
    """The bin index of each value (any shape): 0 below 2^E_MIN, BINS - 1 from 2^E_MAX."""
    x = np.asarray(values, dtype=float)
    mant, expo = np.frexp(np.where(np.isfinite(x) & (x > 0), x, 0.0))  # x = mant 2^expo
    sub = np.floor((2.0 * mant - 1.0) * SUBDIVISIONS).astype(np.int64)  # mant in [0.5, 1)
    idx = (expo.astype(np.int64) - 1 - E_MIN) * SUBDIVISIONS + np.clip(sub, 0,
                                                                      SUBDIVISIONS - 1) + 1
    idx = np.where(x >= 2.0 ** E_MAX, BINS - 1, idx)
    return np.where(x < 2.0 ** E_MIN, 0, idx)


def fine_histogram(values: np.ndarray) -> np.ndarray:
    """(BINS,) int64 counts of the values (NaN values are the caller's to drop)."""
    return np.bincount(fine_bins(np.ravel(values)), minlength=BINS).astype(np.int64)


def bin_edges(idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) edges of bins ``idx``; the outer bins reach 0 and +inf."""
    idx = np.asarray(idx, dtype=np.int64)
    inner = np.clip(idx - 1, 0, BINS - 3)
    expo, sub = inner // SUBDIVISIONS + E_MIN, inner % SUBDIVISIONS
    lo = np.ldexp(1.0 + sub / SUBDIVISIONS, expo)
    hi = np.ldexp(1.0 + (sub + 1) / SUBDIVISIONS, expo)
    lo = np.where(idx == 0, 0.0, np.where(idx == BINS - 1, 2.0 ** E_MAX, lo))
    hi = np.where(idx == 0, 2.0 ** E_MIN, np.where(idx == BINS - 1, np.inf, hi))
    return lo, hi


@dataclass(frozen=True, eq=False)
class CertifiedQuantiles:
    """Quantiles with intervals that contain the exact (numpy.quantile) values.

    Attributes:
        probabilities: (Q,) the probabilities q.
        estimate: (Q,) a value inside each interval (uniform within a bin).
        lower: (Q,) certified lower ends.
        upper: (Q,) certified upper ends.
    """

    probabilities: np.ndarray
    estimate: np.ndarray
    lower: np.ndarray
    upper: np.ndarray

    def formatted(self) -> list[str]:
        """Each estimate with only the digits its interval supports."""
        return [format_certified(v, lo, hi) for v, lo, hi in
                zip(self.estimate, self.lower, self.upper)]

    def to_dict(self) -> dict:
        """``{"q": [lower, upper]}`` (JSON-ready)."""
        return {f"{q:g}": [float(lo), float(hi)] for q, lo, hi in
                zip(self.probabilities, self.lower, self.upper)}


def _order_statistics(hist: np.ndarray, ranks: np.ndarray, lo: float, hi: float
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(estimate, lower, upper) of the order statistics x_(rank) (0-based) of the histogram."""
    cum = np.cumsum(hist)
    b = np.searchsorted(cum, ranks, side="right")  # the bin holding x_(rank)
    left, right = bin_edges(b)
    before = cum[b] - hist[b]
    frac = (ranks - before + 0.5) / hist[b]
    width = np.where(np.isfinite(right), right - left, 0.0)
    lower, upper = np.maximum(left, lo), np.minimum(right, hi)
    estimate = np.clip(np.where(b == 0, lower, left + frac * width), lower, upper)
    N = int(cum[-1])
    first, last = ranks == 0, ranks == N - 1  # the extremes are known exactly
    estimate, lower, upper = (np.where(first, lo, np.where(last, hi, a))
                              for a in (estimate, lower, upper))
    return estimate, lower, upper


def certified_quantiles(hist: np.ndarray, probabilities: np.ndarray, lo: float,
                        hi: float) -> CertifiedQuantiles:
    """Certified quantiles of the values counted in ``hist`` (exact min ``lo``, max ``hi``).

    The intervals contain ``numpy.quantile(values, q)`` (method ``"linear"``); NaN for an
    empty histogram.
    """
    q = np.asarray(probabilities, dtype=float)
    N = int(np.sum(hist))
    if N == 0:
        nan = np.full(q.shape, np.nan)
        return CertifiedQuantiles(q, nan, nan, nan)
    h = (N - 1) * q
    k = np.floor(h).astype(np.int64)
    g = h - k
    e0, l0, u0 = _order_statistics(hist, k, lo, hi)
    e1, l1, u1 = _order_statistics(hist, np.minimum(k + 1, N - 1), lo, hi)
    lower = l0 + g * (l1 - l0)  # x_(k) + g (x_(k+1) - x_(k)) is increasing in both
    upper = u0 + g * (u1 - u0)
    estimate = np.clip(e0 + g * (e1 - e0), lower, upper)
    return CertifiedQuantiles(q, estimate, lower, upper)


def format_certified(value: float, lower: float, upper: float, most: int = 8) -> str:
    """The shortest decimal of ``value`` (up to ``most`` significant digits) in [lower, upper].

    An exact value (lower == upper) is printed with 4 significant digits, an interval
    that holds 0 as "0", NaN as "nan".
    """
    if not np.isfinite(value):
        return "nan"
    if lower == upper:
        return f"{value:.4g}"
    if lower <= 0.0 <= upper:
        return "0"
    for digits in range(1, most + 1):
        text = f"{value:.{digits}g}"
        if lower <= float(text) <= upper:
            return text
    return f"{value:.{most}g}"
