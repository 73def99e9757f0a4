"""The frozen result of a map: joint-space statistics per f and the workspace voxel table."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import subsets
from fault_tolerance.core.quantiles import CertifiedQuantiles, certified_quantiles
from fault_tolerance.core.schema import document, level_dict, schema_name
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.failures.zero_sets import StructuralLevel, StructuralZeros
from fault_tolerance.mapping.reductions import (
    LOG_EDGES,
    JointStats,
    correlation,
    rho_edges,
)
from fault_tolerance.mapping.voxels import VoxelStats, voxel_centers

SCHEMA = schema_name("map")
#: A voxel with fewer regular samples than this is under-sampled (its best rho_1 is the
#: maximum of too few draws; at 10 the chance that an 11th beats it is 1 in 11).
MIN_VOXEL_SAMPLES = 10
#: Warn when more than this fraction of the voxels is under-sampled (the voxels along the
#: workspace boundary are always thin; issue 25's Panda map had 15.5 % below 10 samples).
WARN_UNDERSAMPLED = 0.1
#: Bootstrap replicates of the workspace fractions, and the interval's coverage.
BOOTSTRAP, COVERAGE = 1000, 0.95
#: Quantiles reported per failure level.
QUANTILES = (0.01, 0.05, 0.25, 0.5, 0.75, 0.95, 0.99)


@dataclass(frozen=True, eq=False)
class MapLevel:
    """Distribution of the worst-case rho over the samples for f failed joints.

    Attributes:
        f: number of failed joints.
        bound: the bound (9) on the worst-case rho for this f.
        histogram: (RHO_BINS,) counts of the worst-case rho on :func:`rho_edges`.
        worst: the smallest worst-case rho over the regular samples.
        best: the largest.
        mean: the mean.
        std: the standard deviation.
        quantiles: values at :data:`QUANTILES` (estimates inside ``quantile_bounds``).
        subsets: (C(n, f), f) joint indices of each f-subset.
        worst_fraction: (C(n, f),) fraction of the regular samples where that subset is
            the worst.
        corr_sigma_min: Pearson correlation of the worst-case rho with sigma_min(J).
        corr_manipulability: Pearson correlation with w(J).
        fraction_at_threshold: fraction of the regular samples whose worst-case rho is at
            least the map's threshold times the bound (exact).
        quantile_bounds: the certified intervals that hold the exact (numpy.quantile)
            quantiles (:mod:`fault_tolerance.core.quantiles`).
        zero_sets: the level's structural zero sets
            (:mod:`fault_tolerance.failures.zero_sets`), or None when not tested.
        best_post_failure: the largest worst post-failure manipulability rho w(J) over the
            samples (task units).
    """

    f: int
    bound: float
    histogram: np.ndarray
    worst: float
    best: float
    mean: float
    std: float
    quantiles: np.ndarray
    subsets: np.ndarray
    worst_fraction: np.ndarray
    corr_sigma_min: float
    corr_manipulability: float
    fraction_at_threshold: float
    quantile_bounds: CertifiedQuantiles | None = None
    zero_sets: StructuralLevel | None = None
    best_post_failure: float = float("nan")

    @property
    def structurally_zero(self) -> bool:
        """Some f-subset has rho = 0 at every configuration.

        The worst case is then 0 at every sample and "which subset is the worst" is a tie
        among the zero sets.
        """
        return self.bound == 0 or (self.zero_sets is not None and len(self.zero_sets.zero) > 0)

    def cdf(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, F(x)): the empirical CDF at the histogram edges, F(0) = 0, F(1) = 1."""
        total = max(int(self.histogram.sum()), 1)
        return rho_edges(), np.concatenate([[0.0], np.cumsum(self.histogram) / total])

    def fraction_at_least(self, value: float) -> float:
        """Fraction of the regular samples whose worst-case rho is >= ``value`` (bin-resolved)."""
        total = int(self.histogram.sum())
        if total == 0:
            return float("nan")
        first = int(np.ceil(value * self.histogram.size - 1e-9))
        return float(self.histogram[max(first, 0):].sum() / total)

    def to_dict(self, joint_names: Sequence[str]) -> dict:
        """The JSON level (:func:`~fault_tolerance.core.schema.level_dict`).

        ``worst_joints`` is the subset most often the worst over the samples. On a level
        with structural zero sets (every level f > r, bound 0) no subset is "the worst":
        ``worst_joints``, ``worst_fraction`` and (with bound 0) the at-bound fraction are
        null, ``structural_zero`` is true and ``zero_sets`` names the minimal sets.
        """
        zero = self.structurally_zero
        top = int(np.argmax(self.worst_fraction)) if self.worst_fraction.sum() else 0
        names = None if zero else [joint_names[int(i)] for i in self.subsets[top]]
        return level_dict(
            self.f, self.worst, names, self.bound, best=self.best, mean=self.mean, std=self.std,
            quantiles={str(q): float(v) for q, v in zip(QUANTILES, self.quantiles)},
            quantile_bounds=None if self.quantile_bounds is None
            else self.quantile_bounds.to_dict(),
            fraction_at_bound_threshold=None if self.bound == 0 else self.fraction_at_threshold,
            structural_zero=zero, best_post_failure=self.best_post_failure,
            zero_sets=None if self.zero_sets is None else self.zero_sets.to_dict(joint_names),
            worst_fraction=None if zero else {
                ",".join(joint_names[int(i)] for i in s): float(v)
                for s, v in zip(self.subsets, self.worst_fraction)},
            corr_sigma_min=self.corr_sigma_min, corr_manipulability=self.corr_manipulability,
            histogram=self.histogram.tolist(),
        )


@dataclass(frozen=True, eq=False)
class Distribution:
    """Summary of sigma_min(J) or w(J) over the regular samples (task units).

    Attributes:
        histogram: counts on the log10 bin edges :data:`LOG_EDGES`.
        min, max, mean, std: exact extremes and moments.
    """

    histogram: np.ndarray
    min: float
    max: float
    mean: float
    std: float

    def to_dict(self) -> dict:
        """Plain values (the histogram with its log10 edges)."""
        return {"min": self.min, "max": self.max, "mean": self.mean, "std": self.std,
                "log10_edges": LOG_EDGES.tolist(), "histogram": self.histogram.tolist()}


@dataclass(frozen=True, eq=False)
class WorkspaceMap:
    """The voxel table of the tip positions.

    Attributes:
        size: voxel edge, metres.
        dims: 3 (cubic voxels, x y z) or 2 (squares in x y, planar task).
        centers: (V, dims) voxel centres, metres.
        count: (V,) samples per voxel.
        regular: (V,) regular samples per voxel.
        best: (V,) best worst-case rho_1 (the most fault-tolerant way to be there).
        mean: (V,) mean worst-case rho_1 of the regular samples.
        best_floor: (V,) best worst-case rho_1 among samples with w(J) >= the floor.
    """

    size: float
    dims: int
    centers: np.ndarray
    count: np.ndarray
    regular: np.ndarray
    best: np.ndarray
    mean: np.ndarray
    best_floor: np.ndarray

    @classmethod
    def from_stats(cls, stats: VoxelStats, size: float, dims: int) -> WorkspaceMap:
        """Final table of merged :class:`VoxelStats`."""
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(stats.regular > 0, stats.rho_sum / stats.regular, np.nan)
        return cls(size=float(size), dims=int(dims), centers=voxel_centers(stats.keys, size, dims),
                   count=stats.count, regular=stats.regular, best=stats.best, mean=mean,
                   best_floor=stats.best_floor)

    def fraction_at_least(self, value: float, floor: bool = False) -> float:
        """Fraction of the non-empty voxels (= of the sampled volume) with best rho_1 >= value."""
        vals = self.best_floor if floor else self.best
        if vals.size == 0:
            return float("nan")
        return float(np.sum(np.nan_to_num(vals, nan=-1.0) >= value) / vals.size)

    @property
    def undersampled_fraction(self) -> float:
        """Fraction of the voxels with fewer than :data:`MIN_VOXEL_SAMPLES` regular samples."""
        return float(np.mean(self.regular < MIN_VOXEL_SAMPLES)) if self.regular.size else \
            float("nan")

    def fraction_interval(self, value: float, floor: bool = False, seed: int = 0
                          ) -> tuple[float, float]:
        """A :data:`COVERAGE` bootstrap interval of :meth:`fraction_at_least` (voxels resampled).

        It covers the spread over the voxels, not the bias of under-sampled voxels (whose
        best can only rise with more samples): see :attr:`undersampled_fraction`.
        """
        from fault_tolerance.sampling.seeds import generator

        vals = self.best_floor if floor else self.best
        if vals.size == 0:
            return float("nan"), float("nan")
        hit = np.nan_to_num(vals, nan=-1.0) >= value
        rng = generator(seed, "map.bootstrap")
        # resampling N voxels of a 0/1 vector with replacement counts its ones as
        # Binomial(N, mean): the bootstrap's distribution exactly, without the (BOOTSTRAP, N)
        # draws (0.1 s per interval for 8,000 voxels, two per map)
        means = rng.binomial(hit.size, float(hit.mean()), BOOTSTRAP) / hit.size
        tail = 100 * (1 - COVERAGE) / 2
        lo, hi = np.percentile(means, [tail, 100 - tail])
        return float(lo), float(hi)


@dataclass(frozen=True, eq=False)
class MapResult:
    """Global fault tolerance of a robot over sampled joint space and its workspace.

    Attributes:
        robot: robot name.
        task: task space.
        tip: the tip frame of the analyzed chain (None for a constant Jacobian).
        cannot_fail: the joints that cannot fail (left out of every failed set).
        joint_names: analyzed joints.
        n, m: joints and task dimension.
        samples: configurations sampled.
        seed: sampling seed.
        chunk_size: configurations per chunk (with the seed, fixes the samples).
        lower, upper: (n,) the sampled joint box.
        length_scale: metres per radian of prismatic columns.
        singular_fraction: fraction of singular samples (left out of the statistics).
        levels: one :class:`MapLevel` per f = 1..K.
        critical_fraction: (n,) fraction of regular samples where the joint is critical.
        sigma_min: :class:`Distribution` of sigma_min(J).
        manipulability: :class:`Distribution` of w(J).
        floor: the dexterity floor on w(J) used for ``workspace.best_floor``.
        floor_rule: how the floor was chosen.
        threshold: the fraction of bound (9) of the workspace summary.
        workspace: the :class:`WorkspaceMap`.
        stats: the merged raw :class:`JointStats`.
        failure_models: the free-swinging / failure-probability distributions
            (:class:`~fault_tolerance.failures.mapstats.FailureMapSummary`), or ``None``.
        structural: the structural zero sets of every level
            (:class:`~fault_tolerance.failures.zero_sets.StructuralZeros`), or ``None``.
        requested: the configurations asked for (``samples`` unless the time limit stopped
            the map: then ``samples`` is the finished prefix, the same configurations and
            statistics as a map of that many samples).
        timed_out: the time limit stopped the map before ``requested`` configurations.
    """

    robot: str
    task: str
    joint_names: tuple[str, ...]
    n: int
    m: int
    samples: int
    seed: int
    chunk_size: int
    lower: np.ndarray
    upper: np.ndarray
    length_scale: float
    singular_fraction: float
    levels: tuple[MapLevel, ...]
    critical_fraction: np.ndarray
    sigma_min: Distribution
    manipulability: Distribution
    floor: float
    floor_rule: str
    threshold: float
    workspace: WorkspaceMap
    stats: JointStats
    failure_models: Any = None
    structural: StructuralZeros | None = None
    requested: int | None = None
    timed_out: bool = False
    tip: str | None = None
    cannot_fail: tuple[str, ...] = ()

    @property
    def max_failures(self) -> int:
        """K, the largest number of failed joints mapped."""
        return len(self.levels)

    @property
    def critical_joints(self) -> tuple[str, ...]:
        """Joints whose failure alone leaves rho = 0 at every configuration (structural).

        From the structural test (:mod:`fault_tolerance.failures.zero_sets`), not from the
        samples: a sample's rho below 1e-7 is a near-singular posture, not a property of
        the robot (``critical_fraction`` counts those). Without the test: the joints
        critical in every regular sample. A joint that cannot fail (:attr:`cannot_fail`)
        is never critical.
        """
        if self.structural is not None:
            return tuple(j for j in self.structural.critical_joints()
                         if j not in self.cannot_fail)
        return tuple(j for j, c in zip(self.joint_names, self.critical_fraction)
                     if c >= 1 and j not in self.cannot_fail)

    @property
    def workspace_fraction(self) -> float:
        """Fraction of the sampled workspace where best rho_1 >= threshold * bound (9)."""
        return self.workspace.fraction_at_least(self.threshold * self.levels[0].bound)

    @property
    def workspace_fraction_floor(self) -> float:
        """The same, counting only samples above the dexterity floor."""
        return self.workspace.fraction_at_least(self.threshold * self.levels[0].bound, True)

    def workspace_intervals(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Bootstrap intervals of :attr:`workspace_fraction` and of the floor's fraction."""
        value = self.threshold * self.levels[0].bound
        return (self.workspace.fraction_interval(value, False, self.seed),
                self.workspace.fraction_interval(value, True, self.seed))

    @property
    def warnings(self) -> tuple[str, ...]:
        """What the statistics cannot be trusted for (under-sampled voxels)."""
        ws = self.workspace
        under = ws.undersampled_fraction
        if not ws.count.size or not under > WARN_UNDERSAMPLED:
            return ()
        return (f"{100 * under:.1f} % of the {ws.count.size:,} voxels have fewer than "
                f"{MIN_VOXEL_SAMPLES} regular samples: their best rho_1 is the maximum of too "
                "few draws and the workspace fraction is biased low; raise --samples or "
                "--voxel, or use --optimize for the per-point optimum",)

    def names(self, idx: Any) -> list[str]:
        """Joint names of a subset of joint indices."""
        return [self.joint_names[int(i)] for i in np.atleast_1d(idx)]

    def tables(self) -> dict[str, dict[str, np.ndarray]]:
        """The tables of ``map --out``: ``{"voxels": columns}`` (see :mod:`.output`)."""
        from fault_tolerance.mapping.output import voxel_columns

        return {"voxels": voxel_columns(self)}

    def write(self, path: str | os.PathLike) -> Path:
        """Write the voxel table and the statistics to a .parquet or .npz file (``--out``)."""
        from fault_tolerance.mapping.output import write

        return write(self, path)

    def to_document(self) -> dict:
        """The ``map --json`` document: :meth:`to_dict` headed by ``schema`` and ``version``."""
        return document("map", self.to_dict())

    def to_dict(self) -> dict:
        """The statistics as plain values (the body of ``fault-tolerance/map/1``; no voxels)."""
        levels = [lvl.to_dict(self.joint_names) for lvl in self.levels]
        intervals = self.workspace_intervals()
        return {
            "robot": self.robot,
            "task": self.task,
            "tip": self.tip,
            "joints": list(self.joint_names),
            "excluded_joints": list(self.cannot_fail),
            "n": self.n,
            "m": self.m,
            "samples": self.samples,
            "requested": self.samples if self.requested is None else self.requested,
            "timed_out": self.timed_out,
            "seed": self.seed,
            "chunk_size": self.chunk_size,
            "lower": self.lower.tolist(),
            "upper": self.upper.tolist(),
            "length_scale": self.length_scale,
            "singular_fraction": self.singular_fraction,
            "critical_joints": list(self.critical_joints),
            "structural_zeros": None if self.structural is None else self.structural.to_dict(),
            "critical_fraction": {j: float(c) for j, c in zip(self.joint_names,
                                                              self.critical_fraction)},
            "max_failures": len(levels),
            "failures": levels,
            "sigma_min": self.sigma_min.to_dict(),
            "manipulability": self.manipulability.to_dict(),
            "workspace": {
                "voxel": self.workspace.size,
                "dims": self.workspace.dims,
                "cells": int(self.workspace.count.size),
                "floor": self.floor,
                "floor_rule": self.floor_rule,
                "threshold": self.threshold,
                "fraction_best_at_threshold": self.workspace_fraction,
                "fraction_best_floor_at_threshold": self.workspace_fraction_floor,
                "fraction_interval": list(intervals[0]),
                "fraction_floor_interval": list(intervals[1]),
                "interval_coverage": COVERAGE,
                "min_voxel_samples": MIN_VOXEL_SAMPLES,
                "undersampled_fraction": self.workspace.undersampled_fraction,
            },
            "warnings": list(self.warnings),
            "failure_mode": FailureMode.LOCKED.value if self.failure_models is None
            else FailureMode.parse(self.failure_models.failure_mode).value,
            "probabilities": None if self.failure_models is None
            or self.failure_models.probabilities is None
            else [float(v) for v in self.failure_models.probabilities],
            "failure_models": None if self.failure_models is None
            else self.failure_models.to_dict(),
        }


def _distribution(hist, n, lo, hi, s, sq) -> Distribution:
    mean = s / n if n else float("nan")
    var = max(sq / n - mean * mean, 0.0) if n else float("nan")
    return Distribution(histogram=hist, min=lo, max=hi, mean=mean, std=float(np.sqrt(var)))


def build_levels(stats: JointStats, n: int, bounds: np.ndarray,
                 structural: StructuralZeros | None = None) -> tuple[MapLevel, ...]:
    """The :class:`MapLevel` of each f from the merged statistics (and the zero sets)."""
    R = stats.regular
    levels = []
    offset = 0
    for k, bnd in enumerate(bounds):
        f = k + 1
        subs = subsets(n, f)
        counts = stats.worst_counts[offset: offset + len(subs)]
        offset += len(subs)
        mean = stats.rho_sum[k] / R if R else float("nan")
        var = max(stats.rho_sq[k] / R - mean * mean, 0.0) if R else float("nan")
        lo, hi = float(stats.rho_min[k]), float(stats.rho_max[k])
        cq = certified_quantiles(stats.rho_fine[k], np.array(QUANTILES), lo, hi)
        levels.append(MapLevel(
            f=f, bound=float(bnd), histogram=stats.rho_hist[k], worst=lo, best=hi,
            mean=float(mean), std=float(np.sqrt(var)),
            quantiles=cq.estimate, quantile_bounds=cq,
            subsets=np.array(subs), worst_fraction=counts / max(R, 1),
            corr_sigma_min=correlation(R, stats.rho_sum[k], stats.rho_sq[k], stats.sig_sum,
                                       stats.sig_sq, stats.rho_sig[k]),
            corr_manipulability=correlation(R, stats.rho_sum[k], stats.rho_sq[k], stats.w_sum,
                                            stats.w_sq, stats.rho_w[k]),
            fraction_at_threshold=float(stats.at_levels[k] / R) if R else float("nan"),
            zero_sets=None if structural is None else structural.level(f),
            best_post_failure=float(stats.post_max[k]),
        ))
    return tuple(levels)


def distributions(stats: JointStats) -> tuple[Distribution, Distribution]:
    """(sigma_min, w) summaries of the merged statistics."""
    R = stats.regular
    return (
        _distribution(stats.sig_hist, R, stats.sig_min, stats.sig_max, stats.sig_sum,
                      stats.sig_sq),
        _distribution(stats.w_hist, R, stats.w_min, stats.w_max, stats.w_sum, stats.w_sq),
    )
