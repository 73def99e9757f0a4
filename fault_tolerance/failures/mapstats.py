"""The failure models over a map's samples: exact, mergeable partial statistics per chunk.

For every regular sample of a chunk (the map's kernel decides which are singular) this
reduces, depending on the failure mode and the probabilities:

- ``free_worst``: the worst free-swinging index over the single failures, min_i
  w(J_free,i) / w(J) (needs the inertia matrix at each sample: one ``crba`` per sample);
- ``expected_locked`` / ``expected_free``: the expected rho given one failure,
  sum_i P({i}) rho_i / sum_i P({i}) with P({i}) = p_i prod_{j != i} (1 - p_j).

Each series is kept as a histogram on [0, 1] (values above 1, possible for free-swinging
rho, fall in the last bin; min and max are exact) with its count, sum and sum of squares,
combined in chunk order like the map's own statistics, so the result is the same for any
backend and number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..analysis import ZERO_TOL
from ..errors import InputError
from .free_swinging import free_swinging_rho
from .probabilities import check_probabilities, set_probabilities

#: Histogram bins on [0, 1] (the map's resolution).
BINS = 1000
#: Quantiles reported per series.
QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)
#: Series names and what they are.
SERIES = {
    "free_worst": "worst free-swinging rho over single failures",
    "expected_locked": "expected locked rho given one failure (weighted by P({i}))",
    "expected_free": "expected free-swinging rho given one failure (weighted by P({i}))",
}


def single_failure_weights(probabilities: Any, n: int, joint_names: Any = None) -> np.ndarray:
    """(n,) P({i}) / sum_j P({j}): the law of the failed joint given exactly one failure.

    Raises:
        InputError: bad probabilities, or P(exactly one failure) = 0.
    """
    p = check_probabilities(probabilities, n, joint_names)
    P = set_probabilities(p, np.arange(n).reshape(n, 1))
    total = P.sum()
    if not total > 0:
        raise InputError("the probability of exactly one failure is 0 for these failure "
                         "probabilities, so the expected rho given one failure is undefined")
    return P / total


def series_names(failure_mode: str, probabilities: Any) -> tuple[str, ...]:
    """The series that a mode (``locked``, ``free``, ``both``) and probabilities ask for."""
    names = []
    if failure_mode in ("free", "both"):
        names.append("free_worst")
    if probabilities is not None:
        if failure_mode in ("locked", "both"):
            names.append("expected_locked")
        if failure_mode in ("free", "both"):
            names.append("expected_free")
    return tuple(names)


@dataclass(frozen=True, eq=False)
class SeriesStats:
    """Partial statistics of one per-sample quantity (a chunk or a merge)."""

    count: int
    hist: np.ndarray
    min: float
    max: float
    sum: float
    sq: float

    @classmethod
    def of(cls, values: np.ndarray) -> SeriesStats:
        """The statistics of a (B,) array of finite values."""
        bins = np.clip((values * BINS).astype(np.int64), 0, BINS - 1)
        return cls(
            count=int(values.size), hist=np.bincount(bins, minlength=BINS).astype(np.int64),
            min=float(values.min()) if values.size else float("nan"),
            max=float(values.max()) if values.size else float("nan"),
            sum=float(values.sum()), sq=float(values @ values),
        )

    def merge(self, other: SeriesStats) -> SeriesStats:
        """Both sets (``self`` first)."""
        return SeriesStats(self.count + other.count, self.hist + other.hist,
                           float(np.fmin(self.min, other.min)),
                           float(np.fmax(self.max, other.max)),
                           self.sum + other.sum, self.sq + other.sq)


@dataclass(frozen=True, eq=False)
class FailureMapStats:
    """The failure-model partial statistics of a chunk (or a merge).

    Attributes:
        series: (name, :class:`SeriesStats`) pairs, names from :data:`SERIES`.
        free_critical: (n,) samples where the joint's free-swinging failure gives rho = 0
            (zeros when the free model is off).
        free_worst_counts: (n,) samples where the joint is the free-swinging worst case.
    """

    series: tuple[tuple[str, SeriesStats], ...]
    free_critical: np.ndarray
    free_worst_counts: np.ndarray

    def merge(self, other: FailureMapStats) -> FailureMapStats:
        """Both sets (``self`` first)."""
        theirs = dict(other.series)
        return FailureMapStats(
            series=tuple((k, s.merge(theirs[k])) for k, s in self.series),
            free_critical=self.free_critical + other.free_critical,
            free_worst_counts=self.free_worst_counts + other.free_worst_counts,
        )


def chunk_failure_stats(mech: Any, qs: np.ndarray, wc: Any, failure_mode: str,
                        probabilities: Any, length_scale: float = 1.0) -> FailureMapStats:
    """The failure-model statistics of one chunk.

    Args:
        mech: the mechanism.
        qs: (B, n) the chunk's configurations.
        wc: the chunk's :class:`~fault_tolerance.kernel.WorstCase` (its ``singular`` and
            ``rho1`` are used).
        failure_mode: ``"locked"``, ``"free"`` or ``"both"``.
        probabilities: (n,) failure probabilities or ``None``.
        length_scale: metres per radian of prismatic columns (J S and S M S).
    """
    n = mech.n
    ok = ~np.asarray(wc.singular, dtype=bool)
    names = series_names(failure_mode, probabilities)
    weights = None if probabilities is None else single_failure_weights(probabilities, n)
    out: dict[str, np.ndarray] = {}
    critical = np.zeros(n, dtype=np.int64)
    worst_counts = np.zeros(n, dtype=np.int64)
    if "expected_locked" in names:
        out["expected_locked"] = np.asarray(wc.rho1)[ok] @ weights
    if failure_mode in ("free", "both"):
        good = qs[ok]
        scale = np.where([t == "prismatic" for t in mech.joint_types], float(length_scale), 1.0)
        Js = mech.jacobians(good) * scale if len(good) else np.zeros((0, mech.m, n))
        Ms = mech.mass_matrices(good) * np.outer(scale, scale) if len(good) else (
            np.zeros((0, n, n)))
        rho = free_swinging_rho(Js, Ms, 1) if len(good) else np.zeros((0, n))
        rho = np.nan_to_num(rho, nan=0.0)  # the map's singular test already removed singular J
        out["free_worst"] = rho.min(axis=1) if len(good) else np.zeros(0)
        critical = (rho < ZERO_TOL).sum(axis=0).astype(np.int64)
        if len(good):
            worst_counts = np.bincount(rho.argmin(axis=1), minlength=n).astype(np.int64)
        if "expected_free" in names:
            out["expected_free"] = rho @ weights
    return FailureMapStats(
        series=tuple((k, SeriesStats.of(out[k])) for k in names),
        free_critical=critical, free_worst_counts=worst_counts,
    )


@dataclass(frozen=True, eq=False)
class SeriesSummary:
    """Distribution of one series over the regular samples."""

    name: str
    histogram: np.ndarray
    count: int
    min: float
    max: float
    mean: float
    std: float
    quantiles: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready dictionary (with the histogram)."""
        return {
            "description": SERIES[self.name], "count": self.count, "min": self.min,
            "max": self.max, "mean": self.mean, "std": self.std,
            "quantiles": {str(q): float(v) for q, v in zip(QUANTILES, self.quantiles,
                                                           strict=True)},
            "histogram": self.histogram.tolist(),
        }


@dataclass(frozen=True, eq=False)
class FailureMapSummary:
    """The failure models over a map: the series distributions and the free criticality.

    Attributes:
        failure_mode: ``"locked"``, ``"free"`` or ``"both"``.
        probabilities: (n,) or ``None``.
        joint_names: the joints.
        series: one :class:`SeriesSummary` per series.
        free_critical_fraction: (n,) fraction of regular samples where the joint's
            free-swinging failure gives rho = 0 (``None`` without the free model).
        free_worst_fraction: (n,) fraction where it is the free-swinging worst case.
    """

    failure_mode: str
    probabilities: np.ndarray | None
    joint_names: tuple[str, ...]
    series: tuple[SeriesSummary, ...]
    free_critical_fraction: np.ndarray | None
    free_worst_fraction: np.ndarray | None

    def get(self, name: str) -> SeriesSummary:
        """The series called ``name``."""
        for s in self.series:
            if s.name == name:
                return s
        raise InputError(f"no series {name!r}; mapped: {', '.join(s.name for s in self.series)}")

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the map's ``failure_models``)."""
        out = {s.name: s.to_dict() for s in self.series}
        if self.free_critical_fraction is not None:
            out["free_critical_fraction"] = dict(zip(
                self.joint_names, map(float, self.free_critical_fraction), strict=True))
            out["free_worst_fraction"] = dict(zip(
                self.joint_names, map(float, self.free_worst_fraction), strict=True))
        return out


def _quantiles(hist: np.ndarray, lo: float, hi: float) -> np.ndarray:
    total = hist.sum()
    if total == 0:
        return np.full(len(QUANTILES), np.nan)
    cum = np.concatenate([[0], np.cumsum(hist)]) / total
    out = np.interp(np.array(QUANTILES), cum, np.linspace(0.0, 1.0, BINS + 1))
    return np.clip(out, lo, hi)


def summarize(stats: FailureMapStats, failure_mode: str, probabilities: Any,
              joint_names: tuple[str, ...], regular: int) -> FailureMapSummary:
    """The :class:`FailureMapSummary` of the merged statistics."""
    series = []
    for name, s in stats.series:
        mean = s.sum / s.count if s.count else float("nan")
        var = max(s.sq / s.count - mean * mean, 0.0) if s.count else float("nan")
        series.append(SeriesSummary(
            name=name, histogram=s.hist, count=s.count, min=s.min, max=s.max,
            mean=float(mean), std=float(np.sqrt(var)), quantiles=_quantiles(s.hist, s.min, s.max),
        ))
    free = failure_mode in ("free", "both")
    R = max(int(regular), 1)
    return FailureMapSummary(
        failure_mode=failure_mode,
        probabilities=None if probabilities is None else np.asarray(probabilities, float),
        joint_names=tuple(joint_names), series=tuple(series),
        free_critical_fraction=stats.free_critical / R if free else None,
        free_worst_fraction=stats.free_worst_counts / R if free else None,
    )
