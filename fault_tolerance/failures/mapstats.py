"""The failure models over a map's samples: exact, mergeable partial statistics per chunk.

For every regular sample of a chunk (the map's kernel decides which are singular) this
reduces, depending on the failure mode and the probabilities:

- ``free_worst``: the worst free-swinging index over the single failures, min_i
  w(J_free,i) / w(J) (needs the inertia matrix at each sample: one ``crba`` per sample);
- ``free_worst_kept``: the same over the joints that are not structurally free-critical
  (:mod:`fault_tolerance.failures.structural`: a free last joint leaves rho = 0 at every
  configuration of a spatial arm, so ``free_worst`` is 0 there);
- ``expected_locked`` / ``expected_free``: the expected rho given one failure,
  sum_i P({i}) rho_i / sum_i P({i}) with P({i}) = p_i prod_{j != i} (1 - p_j);
- ``keep_locked`` / ``keep_free``: the probability that the robot keeps rho >= rho_min
  over the mission, P(no failure) + sum over the sets S of up to K failures with
  rho(S) >= rho_min(|S|) and rho(S) > 0 of P(S) (more than K failures count as lost), as
  ``analyze --rho-min`` (:mod:`fault_tolerance.failures.probabilities`) at each sample.

Per voxel of the tip position the same series keep their sum and maximum
(:class:`VoxelSeries`), written by ``map --out`` as columns ``mean_<series>`` and
``best_<series>``.

Each series is kept as a histogram on [0, 1] (values above 1, possible for free-swinging
rho, fall in the last bin; min and max are exact; the CDF of the JSON), a fine histogram
with exact bin edges for the certified quantiles (:mod:`fault_tolerance.core.quantiles`),
its count, sum and sum of squares, combined in chunk order like the map's own statistics,
so the result is the same for any backend and number of workers.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.numerics import ZERO_TOL, first_worst
from fault_tolerance.core.quantiles import CertifiedQuantiles, certified_quantiles, fine_histogram
from fault_tolerance.core.subsets import subsets
from fault_tolerance.core.validate import bounded_slices
from fault_tolerance.errors import InputError
from fault_tolerance.failures.free_swinging import free_swinging_rho
from fault_tolerance.failures.model import FailureMode, FailureModel
from fault_tolerance.failures.probabilities import set_probabilities, single_failure_weights

#: Histogram bins on [0, 1] (the map's resolution).
BINS = 1000
#: Quantiles reported per series.
QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)
#: Series names and what they are.
SERIES = {
    "free_worst": "worst free-swinging rho over single failures",
    "free_worst_kept": "worst free-swinging rho over the single failures of the joints that "
                       "are not free-critical at every configuration",
    "expected_locked": "expected locked rho given one failure (weighted by P({i}))",
    "expected_free": "expected free-swinging rho given one failure (weighted by P({i}))",
    "keep_locked": "probability of keeping locked rho >= rho_min over the mission",
    "keep_free": "probability of keeping free-swinging rho >= rho_min over the mission",
}


def series_names(mode: FailureMode, probabilities: Any) -> tuple[str, ...]:
    """The series that a :class:`FailureMode` and probabilities (or None) ask for."""
    mode = FailureMode.parse(mode)
    names = ["free_worst", "free_worst_kept"] if mode.free else []
    if probabilities is not None:
        names += [name for name, wanted in (
            ("expected_locked", mode.locked), ("expected_free", mode.free),
            ("keep_locked", mode.locked), ("keep_free", mode.free)) if wanted]
    return tuple(names)


@dataclass(frozen=True, eq=False)
class SeriesStats:
    """Partial statistics of one per-sample quantity (a chunk or a merge).

    ``hist``: counts on [0, 1] in :data:`BINS` bins; ``fine``: the
    :func:`~fault_tolerance.core.quantiles.fine_histogram` of the certified quantiles.
    """

    count: int
    hist: np.ndarray
    min: float
    max: float
    sum: float
    sq: float
    fine: np.ndarray

    @classmethod
    def of(cls, values: np.ndarray) -> SeriesStats:
        """The statistics of a (B,) array of finite values."""
        bins = np.clip((values * BINS).astype(np.int64), 0, BINS - 1)
        return cls(
            count=int(values.size), hist=np.bincount(bins, minlength=BINS).astype(np.int64),
            min=float(values.min()) if values.size else float("nan"),
            max=float(values.max()) if values.size else float("nan"),
            sum=float(values.sum()), sq=float(values @ values), fine=fine_histogram(values),
        )

    def merge(self, other: SeriesStats) -> SeriesStats:
        """Both sets (``self`` first)."""
        return SeriesStats(self.count + other.count, self.hist + other.hist,
                           float(np.fmin(self.min, other.min)),
                           float(np.fmax(self.max, other.max)),
                           self.sum + other.sum, self.sq + other.sq, self.fine + other.fine)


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
    voxels: VoxelSeries | None = None

    def merge(self, other: FailureMapStats) -> FailureMapStats:
        """Both sets (``self`` first)."""
        theirs = dict(other.series)
        return FailureMapStats(
            series=tuple((k, s.merge(theirs[k])) for k, s in self.series),
            free_critical=self.free_critical + other.free_critical,
            free_worst_counts=self.free_worst_counts + other.free_worst_counts,
            # both parts of one map have voxel series, or neither
            voxels=None if self.voxels is None or other.voxels is None
            else self.voxels.merge(other.voxels),
        )


@dataclass(frozen=True, eq=False)
class VoxelSeries:
    """Per voxel (packed keys, ascending): count, sum and max of each series.

    Attributes:
        keys: (V,) voxel keys (:func:`fault_tolerance.mapping.voxels.voxel_keys`).
        count: (V,) regular samples.
        sums: (S, V) per series, the sum over the voxel's regular samples.
        best: (S, V) per series, the maximum.
    """

    keys: np.ndarray
    count: np.ndarray
    sums: np.ndarray
    best: np.ndarray

    @classmethod
    def of(cls, keys: np.ndarray, values: np.ndarray) -> VoxelSeries:
        """Bin (S, B) series values of B samples with voxel ``keys`` (B,)."""
        uniq, inv = np.unique(keys, return_inverse=True)
        V = uniq.size
        sums = np.zeros((values.shape[0], V))
        best = np.full((values.shape[0], V), -np.inf)
        for k, row in enumerate(values):  # S <= 5 series
            np.add.at(sums[k], inv, row)
            np.maximum.at(best[k], inv, row)
        return cls(uniq, np.bincount(inv, minlength=V).astype(np.int64), sums, best)

    def merge(self, other: VoxelSeries) -> VoxelSeries:
        """Union of two tables (``self`` first: sums are added in that order)."""
        keys = np.concatenate([self.keys, other.keys])
        uniq, inv = np.unique(keys, return_inverse=True)
        V = uniq.size
        count = np.zeros(V, dtype=np.int64)
        np.add.at(count, inv, np.concatenate([self.count, other.count]))
        sums = np.zeros((self.sums.shape[0], V))
        best = np.full((self.sums.shape[0], V), -np.inf)
        for k in range(self.sums.shape[0]):
            np.add.at(sums[k], inv, np.concatenate([self.sums[k], other.sums[k]]))
            np.maximum.at(best[k], inv, np.concatenate([self.best[k], other.best[k]]))
        return VoxelSeries(uniq, count, sums, best)

    def columns(self, names: tuple[str, ...], keys: np.ndarray) -> dict[str, np.ndarray]:
        """``mean_<name>`` and ``best_<name>`` aligned to the voxel ``keys`` (NaN if empty)."""
        pos = np.searchsorted(self.keys, keys)
        pos = np.clip(pos, 0, max(self.keys.size - 1, 0))
        hit = (self.keys.size > 0) & (self.keys[pos] == keys) if self.keys.size else (
            np.zeros(keys.size, dtype=bool))
        out = {}
        for k, name in enumerate(names):
            with np.errstate(invalid="ignore", divide="ignore"):
                mean = self.sums[k][pos] / self.count[pos] if self.keys.size else keys * 0.0
            out[f"mean_{name}"] = np.where(hit, mean, np.nan)
            out[f"best_{name}"] = np.where(hit, self.best[k][pos] if self.keys.size else 0.0,
                                           np.nan)
        return out


def keep_probability(rho_levels: list[np.ndarray], idx_levels: list[np.ndarray],
                     p: np.ndarray, thresholds: Any) -> np.ndarray:
    """Per sample, P(no failure) + sum of P(S) over the kept sets S of up to K failures.

    Args:
        rho_levels: per level f = 1..K, (B, C(n, f)) rho of each subset.
        idx_levels: per level, the (C, f) subsets.
        p: (n,) failure probabilities.
        thresholds: per level, rho_min(f).

    Returns:
        (B,) probabilities (the ``keep_probability`` of
        :func:`fault_tolerance.failures.failure_probabilities` at each sample).
    """
    B = rho_levels[0].shape[0] if rho_levels else 0
    keep = np.full(B, float(np.prod(1.0 - p)))
    for rho, idx, t in zip(rho_levels, idx_levels, thresholds, strict=True):
        P = set_probabilities(p, idx)
        keep = keep + ((rho >= t) & (rho > ZERO_TOL)) @ P
    return keep


def locked_rho_levels(Js: np.ndarray, K: int) -> list[np.ndarray]:
    """Per level f = 1..K, (B, C(n, f)) locked rho of every subset (principal minors of P_N).

    :func:`~fault_tolerance.core.analysis.rho_from_null_space` of the SVD null spaces (its
    minors are taken in bounded slices of subsets).
    """
    from fault_tolerance.core.analysis import null_spaces_batch, rho_from_null_space

    B, _m, n = Js.shape
    if not B:
        return [np.zeros((0, len(subsets(n, f)))) for f in range(1, K + 1)]
    N = null_spaces_batch(Js)
    return [rho_from_null_space(N, f) for f in range(1, K + 1)]


def chunk_failure_stats(mech: Any, qs: np.ndarray, wc: Any, model: FailureModel,
                        max_failures: int = 1, voxel_keys: np.ndarray | None = None,
                        free_excluded: tuple[int, ...] = (),
                        cannot_fail: tuple[int, ...] = ()) -> FailureMapStats:
    """The failure-model statistics of one chunk.

    Args:
        mech: the mechanism (prismatic columns in its length scale: J S and S M S).
        qs: (B, n) the chunk's configurations.
        wc: the chunk's :class:`~fault_tolerance.batch.kernel.WorstCase` (its ``singular`` and
            ``rho1`` are used).
        model: the :class:`~fault_tolerance.failures.model.FailureModel` (mode,
            probabilities, and the keep-probability threshold rho_min per level, default
            :data:`~fault_tolerance.failures.probabilities.RHO_MIN_FRACTION` x the bound (9)).
        max_failures: K, the largest failure sets counted in the keep probability.
        voxel_keys: (B,) voxel keys of the samples' tips, to bin the series per voxel.
        free_excluded: joints left out of ``free_worst_kept`` (structurally 0 when free).
        cannot_fail: joints that cannot fail (``exclude_failures``), left out of every free
            series and count, as ``analyze`` leaves them out.
    """
    n = mech.n
    ok = ~np.asarray(wc.singular, dtype=bool)
    names = series_names(model.mode, model.probabilities)
    weights = (None if model.probabilities is None
               else single_failure_weights(model.probabilities, n))
    out: dict[str, np.ndarray] = {}
    critical = np.zeros(n, dtype=np.int64)
    worst_counts = np.zeros(n, dtype=np.int64)
    if "expected_locked" in names:
        out["expected_locked"] = np.asarray(wc.rho1)[ok] @ weights
    if model.mode.free:
        rho = _free_single(mech, qs[ok])
        critical, worst_counts = _free_series(out, rho, free_excluded, cannot_fail)
        if "expected_free" in names:
            out["expected_free"] = rho @ weights
    if model.probabilities is not None:
        _keep_series(out, names, mech, qs[ok], np.asarray(wc.rho1)[ok], model,
                     int(max_failures))
    voxels = None
    if voxel_keys is not None:
        values = np.array([out[k] for k in names]).reshape(len(names), -1)
        voxels = VoxelSeries.of(np.asarray(voxel_keys)[ok], values)
    return FailureMapStats(
        series=tuple((k, SeriesStats.of(out[k])) for k in names),
        free_critical=critical, free_worst_counts=worst_counts, voxels=voxels,
    )


def _free_single(mech: Any, good: np.ndarray) -> np.ndarray:
    """(B, n) free-swinging rho of each single failure at the regular samples ``good``."""
    n = mech.n
    if not len(good):
        return np.zeros((0, n))
    rho = free_swinging_rho(mech.jacobians(good), mech.mass_matrices(good), 1)
    return np.nan_to_num(rho, nan=0.0)  # the map's singular test already removed singular J


def _free_series(out: dict, rho: np.ndarray, free_excluded: tuple[int, ...],
                 cannot_fail: tuple[int, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Add ``free_worst`` and ``free_worst_kept``; the per-joint critical and worst counts.

    The joints that cannot fail take no part (their counts stay 0); ``free_worst_kept``
    also leaves out ``free_excluded``.
    """
    n = rho.shape[1]
    allowed = np.setdiff1d(np.arange(n), np.asarray(cannot_fail, dtype=int))
    allowed = allowed if allowed.size else np.arange(n)
    out["free_worst"] = rho[:, allowed].min(axis=1) if len(rho) else np.zeros(0)
    kept = np.setdiff1d(allowed, np.asarray(free_excluded, dtype=int))
    kept = kept if kept.size else allowed
    out["free_worst_kept"] = rho[:, kept].min(axis=1) if len(rho) else np.zeros(0)
    critical = np.zeros(n, dtype=np.int64)
    critical[allowed] = (rho[:, allowed] < ZERO_TOL).sum(axis=0)
    worst = (np.bincount(allowed[first_worst(rho[:, allowed], axis=1)],
                         minlength=n).astype(np.int64)
             if len(rho) else np.zeros(n, dtype=np.int64))
    return critical, worst


def _keep_series(out: dict, names: tuple[str, ...], mech: Any, good: np.ndarray,
                 rho1: np.ndarray, model: FailureModel, K: int) -> None:
    """Add ``keep_locked`` / ``keep_free`` (the per-sample keep probability) to ``out``.

    ``good``: the regular samples, ``rho1`` their kernel rho_1. The samples are taken in
    slices whose (samples, C(n, f)) rho of every subset stay within
    :data:`~fault_tolerance.core.validate.SUBSET_SLICE_BYTES` (each sample's value is its own).
    """
    n = mech.n
    per_sample = 8 * 4 * sum(len(subsets(n, f)) for f in range(1, K + 1))
    thresholds = model.thresholds(mech, K)
    parts = []
    for sl in bounded_slices(max(len(good), 1), per_sample):  # one slice (maybe empty)
        part: dict = {}
        _keep_slice(part, names, mech, good[sl], rho1[sl], model.probabilities, thresholds, K)
        parts.append(part)
    for key in parts[0]:
        out[key] = parts[0][key] if len(parts) == 1 else np.concatenate(
            [part[key] for part in parts])


def _keep_slice(out: dict, names: tuple[str, ...], mech: Any, good: np.ndarray,
                rho1: np.ndarray, probabilities: Any, thresholds: tuple[float, ...],
                K: int) -> None:
    """:func:`_keep_series` of the samples ``good`` (their kernel rho_1 is ``rho1``)."""
    p = np.asarray(probabilities, dtype=float)
    n = mech.n
    idx = [subsets(n, f) for f in range(1, K + 1)]
    Js = mech.jacobians(good) if len(good) else np.zeros((0, mech.m, n))
    if "keep_locked" in names:
        levels = locked_rho_levels(Js, K)
        levels[0] = rho1  # the kernel's rho_1, as the other series
        out["keep_locked"] = keep_probability(levels, idx, p, thresholds)
    if "keep_free" in names:
        if len(good):
            Ms = mech.mass_matrices(good)
            levels = [np.nan_to_num(free_swinging_rho(Js, Ms, f, i), nan=0.0)
                      for f, i in enumerate(idx, start=1)]
        else:
            levels = [np.zeros((0, len(i))) for i in idx]
        out["keep_free"] = keep_probability(levels, idx, p, thresholds)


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
    quantile_bounds: CertifiedQuantiles | None = None

    def to_dict(self) -> dict:
        """JSON-ready dictionary (with the histogram and the certified quantile bounds)."""
        return {
            "description": SERIES[self.name], "count": self.count, "min": self.min,
            "max": self.max, "mean": self.mean, "std": self.std,
            "quantiles": {str(q): float(v) for q, v in zip(QUANTILES, self.quantiles,
                                                           strict=True)},
            "quantile_bounds": None if self.quantile_bounds is None
            else self.quantile_bounds.to_dict(),
            "histogram": self.histogram.tolist(),
        }


@dataclass(frozen=True, eq=False)
class FailureMapSummary:
    """The failure models over a map: the series distributions and the free criticality.

    Attributes:
        failure_mode: the :class:`~fault_tolerance.failures.model.FailureMode`.
        probabilities: (n,) or ``None``.
        joint_names: the joints.
        series: one :class:`SeriesSummary` per series.
        free_critical_fraction: (n,) fraction of regular samples where the joint's
            free-swinging failure gives rho = 0 (``None`` without the free model).
        free_worst_fraction: (n,) fraction where it is the free-swinging worst case.
        rho_min: per level f = 1..K, the threshold of the keep series (with probabilities).
        voxels: the per-voxel sums and maxima of the series (``map --out`` columns).
        free_excluded_joints: the joints left out of ``free_worst_kept``.
    """

    failure_mode: FailureMode
    probabilities: np.ndarray | None
    joint_names: tuple[str, ...]
    series: tuple[SeriesSummary, ...]
    free_critical_fraction: np.ndarray | None
    free_worst_fraction: np.ndarray | None
    rho_min: tuple[float, ...] | None = None
    voxels: VoxelSeries | None = None
    free_excluded_joints: tuple[str, ...] = ()

    def get(self, name: str) -> SeriesSummary:
        """The series called ``name``."""
        for s in self.series:
            if s.name == name:
                return s
        raise InputError(f"no series {name!r}; mapped: {', '.join(s.name for s in self.series)}")

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the map's ``failure_models``)."""
        out: dict[str, Any] = {s.name: s.to_dict() for s in self.series}
        if self.rho_min is not None:
            out["rho_min"] = list(self.rho_min)
        if self.free_critical_fraction is not None and self.free_worst_fraction is not None:
            out["free_excluded_joints"] = list(self.free_excluded_joints)
            out["free_critical_fraction"] = dict(zip(
                self.joint_names, map(float, self.free_critical_fraction), strict=True))
            out["free_worst_fraction"] = dict(zip(
                self.joint_names, map(float, self.free_worst_fraction), strict=True))
        return out


def summarize(stats: FailureMapStats, model: FailureModel, joint_names: tuple[str, ...],
              regular: int, thresholds: tuple[float, ...] | None = None,
              free_excluded: tuple[int, ...] = ()) -> FailureMapSummary:
    """The :class:`FailureMapSummary` of the merged statistics.

    Args:
        stats: the merged :class:`FailureMapStats`.
        model: the failure model mapped.
        joint_names: the n joints.
        regular: the regular samples (the fractions' denominator).
        thresholds: the keep-probability threshold per level (with probabilities).
        free_excluded: the joints left out of ``free_worst_kept``.
    """
    series = []
    for name, s in stats.series:
        mean = s.sum / s.count if s.count else float("nan")
        var = max(s.sq / s.count - mean * mean, 0.0) if s.count else float("nan")
        cq = certified_quantiles(s.fine, np.array(QUANTILES), s.min, s.max)
        series.append(SeriesSummary(
            name=name, histogram=s.hist, count=s.count, min=s.min, max=s.max,
            mean=float(mean), std=float(np.sqrt(var)), quantiles=cq.estimate,
            quantile_bounds=cq,
        ))
    free = model.mode.free
    p = model.probabilities
    R = max(int(regular), 1)
    return FailureMapSummary(
        failure_mode=model.mode,
        probabilities=None if p is None else np.asarray(p, float),
        joint_names=tuple(joint_names), series=tuple(series),
        free_critical_fraction=stats.free_critical / R if free else None,
        free_worst_fraction=stats.free_worst_counts / R if free else None,
        rho_min=None if p is None else thresholds, voxels=stats.voxels,
        free_excluded_joints=tuple(joint_names[i] for i in free_excluded),
    )
