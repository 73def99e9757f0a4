"""The per-level results: the worst case for f failures, and rho for every f-subset.

:class:`LevelSummary` is the worst case alone (search and design levels extend it);
:class:`SubsetLevel` holds rho for every f-subset (the locked :class:`FailureLevel` and the
free-swinging ``FreeLevel``). Each writes its JSON form with the one level serializer,
:func:`fault_tolerance.core.schema.level_dict`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.numerics import TIE_TOL
from fault_tolerance.core.schema import level_dict


@dataclass(frozen=True)
class LevelSummary:
    """The worst case for f failures, as search and design results report it.

    Attributes:
        f: number of failed joints.
        worst: worst-case rho.
        worst_joints: the joints of the worst-case subset.
        bound: sqrt(C(r, f) / C(n, f)) (eq. 9).
    """

    f: int
    worst: float
    worst_joints: tuple[str, ...]
    bound: float

    @property
    def gap(self) -> float:
        """The gap bound - worst: how far the worst case is from the bound (9)."""
        return self.bound - self.worst

    def to_dict(self) -> dict:
        """JSON-ready dictionary: f, worst, worst_joints, bound, gap (:func:`level_dict`)."""
        return level_dict(self.f, self.worst, self.worst_joints, self.bound)


@dataclass(frozen=True, eq=False)
class SubsetLevel:
    """Fields and accessors shared by the per-level results holding rho for every f-subset.

    The subclasses are the locked :class:`FailureLevel` and the free-swinging ``FreeLevel``.

    Attributes:
        f: number of failed joints.
        subsets: (C(n, f), f) failed column indices, lexicographic.
        rho: (C(n, f),) the index of each subset.
        joint_names: the joint names of the Jacobian columns.
        worst: min rho; ``worst_subset`` (column indices) attains it.
        worst_subset: the subset of the worst case.
        best: max rho.
        mean: mean rho over the subsets.
        bound: the bound (9) sqrt(C(r, f) / C(n, f)).
    """

    f: int
    subsets: np.ndarray
    rho: np.ndarray
    joint_names: tuple[str, ...]
    worst: float
    worst_subset: tuple[int, ...]
    best: float
    mean: float
    bound: float

    @property
    def worst_joints(self) -> tuple[str, ...]:
        """Names of the joints of the worst-case subset."""
        return tuple(self.joint_names[i] for i in self.worst_subset)

    @property
    def gap(self) -> float:
        """Bound - worst: how far the worst case is from the bound (9)."""
        return self.bound - self.worst

    def order(self) -> np.ndarray:
        """Indices into :attr:`subsets` sorted worst first (stable).

        The sets tied with the worst (rho within ``core.numerics.TIE_TOL``) come first in
        lexicographic order, as the worst case names them (stop 37's review: the table led
        with the set rounding made smallest, beside a headline naming the first).
        """
        rho = np.asarray(self.rho)
        if not rho.size:
            return np.zeros(0, dtype=int)
        low = float(rho.min())
        return np.argsort(np.where(rho <= low + TIE_TOL, low, rho), kind="stable")

    def names(self, k: int) -> tuple[str, ...]:
        """Joint names of subset number ``k``."""
        return tuple(self.joint_names[i] for i in self.subsets[k])

    def summary_dict(self) -> dict:
        """The keys every level starts with (f, worst, worst_joints, bound, gap), best, mean."""
        return level_dict(self.f, self.worst, self.worst_joints, self.bound, best=self.best,
                          mean=self.mean)

    def indices(self) -> list[dict]:
        """The ``indices`` entries: ``{"joints": [...], "rho": rho}`` per subset, in order.

        Built from whole-array conversions (one object array of names gathered by the
        subsets, ``tolist``), not a numpy lookup per subset.
        """
        names = np.array(self.joint_names, dtype=object)[self.subsets].tolist()
        return [{"joints": j, "rho": r} for j, r in zip(names, self.rho.tolist())]


@dataclass(frozen=True, eq=False)
class FailureLevel(SubsetLevel):
    """The analysis of all combinations of f failed joints.

    Attributes:
        f: number of failed joints.
        subsets: (C(n, f), f) failed column indices, lexicographic.
        rho: (C(n, f),) relative manipulability index of each subset.
        joint_names: the joint names of the Jacobian columns.
        worst: min rho; ``worst_subset`` / ``worst_joints`` name the subset.
        best: max rho (bounded below by eq. 10).
        mean: the mean rho (eq. 27).
        bound: sqrt(C(r, f) / C(n, f)) (eq. 9; also the lower bound (10) on ``best``).
        sum_squares: sum of rho^2, equal to C(r, f) by eq. (8).
        expected_sum_squares: C(r, f).
        mean_speed_ratio: worst^(1/m), the paper's "speed retained" (Section VI): the
            geometric mean over the m task directions of the ratios of the singular values
            of the worst reduced Jacobian to those of J (the volume of the velocity
            ellipsoid, as a length). It is not the speed in every direction: the worst
            direction keeps :attr:`min_speed_ratio`.
        min_singular_value: smallest singular value of the worst-case reduced Jacobian.
        min_speed_ratio: ``min_singular_value`` / sigma_min(J): the speed the worst task
            direction keeps after the worst failure, relative to the worst direction
            before (0 when the failure loses full motion).
        equally_fault_tolerant: all rho within ``tolerance`` of the bound (eq. 13); always
            False for f > r, where every rho is 0.
        tolerance: the tolerance used for ``equally_fault_tolerant``.
        worst_ties: how many subsets tie with the worst (rho within 1e-12 of it,
            ``core.numerics.TIE_TOL``); ``worst_subset`` is the first of them in
            lexicographic order.
    """

    sum_squares: float
    expected_sum_squares: int
    mean_speed_ratio: float
    min_singular_value: float
    min_speed_ratio: float
    equally_fault_tolerant: bool
    tolerance: float
    worst_ties: int = 1

    @property
    def speed_retained(self) -> float:
        """Deprecated alias of :attr:`mean_speed_ratio` (worst^(1/m)), kept for one version."""
        return self.mean_speed_ratio

    def to_dict(self, indices: bool = True) -> dict:
        """JSON-ready dictionary (the ``failures`` entries of ``analyze --json``).

        ``indices=False`` leaves out the per-subset ``indices`` list (streamed
        separately by :func:`fault_tolerance.io.documents.write_json`).
        """
        out = {
            **self.summary_dict(),
            "sum_squares": self.sum_squares,
            "expected_sum_squares": self.expected_sum_squares,
            "mean_speed_ratio": self.mean_speed_ratio,
            "min_speed_ratio": self.min_speed_ratio,
            "speed_retained": self.mean_speed_ratio,  # deprecated alias (schema.md)
            "min_singular_value": self.min_singular_value,
            "equally_fault_tolerant": self.equally_fault_tolerant,
            "worst_ties": self.worst_ties,
        }
        if indices:
            out["indices"] = self.indices()
        return out


__all__ = ["FailureLevel", "LevelSummary", "SubsetLevel"]
