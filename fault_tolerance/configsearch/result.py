"""The result of a configuration search, and how close its null space is to the optimum."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report
from fault_tolerance.core.levels import LevelSummary
from fault_tolerance.core.schema import document, level_dict
from fault_tolerance.io.documents import mechanism_fields


@dataclass(frozen=True, eq=False)
class NullSpaceShape:
    """How the rows of the null-space matrix N compare with an optimal arrangement.

    Optimal fault tolerance to one failure needs rows of equal norm sqrt(r / n); for
    r = 2 the rows seen as points on the upper half circle should be spread at the angles
    pi k / n (eq. 23, Theorem 5), i.e. consecutive gaps of pi / n.

    Attributes:
        r: degree of redundancy.
        row_norms: (n,) |N_i|.
        ideal_norm: sqrt(r / n) (1/sqrt(n) for r = 1).
        norm_spread: max_i | |N_i| - ideal_norm |.
        angles: r = 2 only: (n,) angle of each row folded into [0, pi), radians, relative
            to the row with the smallest angle; else None.
        gaps: r = 2 only: (n,) consecutive gaps of the sorted angles (cyclic, summing to pi).
        ideal_gap: pi / n for r = 2, else None.
        gap_spread: r = 2 only: max | gap - pi / n |, radians.
    """

    r: int
    row_norms: np.ndarray
    ideal_norm: float
    norm_spread: float
    angles: np.ndarray | None = None
    gaps: np.ndarray | None = None
    ideal_gap: float | None = None
    gap_spread: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        out: dict[str, Any] = {
            "r": self.r,
            "row_norms": self.row_norms.tolist(),
            "ideal_norm": self.ideal_norm,
            "norm_spread": self.norm_spread,
        }
        if self.angles is not None:
            out.update(
                angles=self.angles.tolist(),
                gaps=self.gaps.tolist() if self.gaps is not None else None,
                ideal_gap=self.ideal_gap,
                gap_spread=self.gap_spread,
            )
        return out

    def describe(self) -> str:
        """One line for the human output."""
        text = (
            f"null-space rows: |N_i| within {self.norm_spread:.2e} of sqrt(r/n) = "
            f"{self.ideal_norm:.4f}"
        )
        if self.gap_spread is not None and self.ideal_gap is not None:
            text += (
                f"; row angles on the half circle: gaps within {self.gap_spread:.3f} rad of "
                f"pi/n = {self.ideal_gap:.4f} (eq. 23)"
            )
        return text


def null_space_shape(N: np.ndarray) -> NullSpaceShape:
    """Compare an (n, r) orthonormal null-space matrix with the optimal shape."""
    N = np.asarray(N, dtype=float)
    n, r = N.shape
    norms = np.linalg.norm(N, axis=1)
    ideal = float(np.sqrt(r / n))
    shape = NullSpaceShape(
        r=r, row_norms=norms, ideal_norm=ideal, norm_spread=float(np.max(np.abs(norms - ideal)))
    )
    if r != 2:
        return shape
    phi = np.mod(np.arctan2(N[:, 1], N[:, 0]), np.pi)
    rel = np.mod(phi - phi.min(), np.pi)
    srt = np.sort(rel)
    gaps = np.diff(np.append(srt, np.pi))
    ideal_gap = float(np.pi / n)
    return NullSpaceShape(
        r=r,
        row_norms=norms,
        ideal_norm=ideal,
        norm_spread=shape.norm_spread,
        angles=rel,
        gaps=gaps,
        ideal_gap=ideal_gap,
        gap_spread=float(np.max(np.abs(gaps - ideal_gap))),
    )


@dataclass(frozen=True)
class LevelResult(LevelSummary):
    """The worst case for f failures at the found configuration.

    Attributes:
        f: number of failed joints.
        worst: worst-case rho.
        worst_joints: the joints of the worst-case subset.
        bound: sqrt(C(r, f) / C(n, f)) (eq. 9).
        optimized: True if the search maximized this level (f <= r and f <= K, below the
            first level with a structural zero set).
        structural_zero: some f-subset has rho = 0 at every configuration (every subset
            when f > r): the worst case is 0 wherever the arm is.
        zero_sets: the level's structural zero sets as JSON (counts, minimal sets by name),
            or None.
        worst_ties: how many subsets share the worst rho to 1e-12 (an optimum often
            equalizes several: the active set); ``worst_joints`` names the first of them.
    """

    optimized: bool
    structural_zero: bool = False
    zero_sets: dict | None = None
    worst_ties: int = 1

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {**super().to_dict(), "optimized": self.optimized,
                "structural_zero": self.structural_zero, "zero_sets": self.zero_sets,
                "worst_ties": self.worst_ties}


@dataclass(frozen=True)
class Dexterity:
    """How well conditioned the found configuration is (reported next to rho).

    Attributes:
        sigma_min: smallest singular value of J (task units).
        manipulability: w(J) = sqrt(det(J J^T)) (task units).
        condition: sigma_max / sigma_min of J (inf where singular).
        singular: the kernel's scale-free rank test (:func:`fault_tolerance.singular_mask`).
        post_failure: per f = 1..K, the worst post-failure manipulability rho_f w(J).
    """

    sigma_min: float
    manipulability: float
    condition: float
    singular: bool
    post_failure: tuple[float, ...]

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "sigma_min": self.sigma_min,
            "manipulability": self.manipulability,
            "condition": self.condition,
            "singular": self.singular,
            "post_failure": list(self.post_failure),
        }


@dataclass(frozen=True, eq=False)
class Unconstrained:
    """The optimum of the same search without a dexterity floor (the paper's problem).

    Reported next to a result whose floor the default rule chose, so that the price of the
    floor is visible: the worst-case rho it gives up and the dexterity it buys. It comes
    from a short search (``starts`` refined starts, the floored result among them), so its
    values are a lower bound on the unfloored optimum, never below the floored result.

    Attributes:
        q: (n,) the best configuration found without a floor.
        worst: per optimized level, its worst-case rho.
        dexterity: its :class:`Dexterity` (sigma_min, w, condition number, post-failure w).
        starts: refined starts of the short search (0: the floored result itself).
    """

    q: np.ndarray
    worst: tuple[float, ...]
    dexterity: Dexterity
    starts: int = 0

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``unconstrained`` object of ``search --json``)."""
        return {"q": self.q.tolist(), "worst": list(self.worst), **self.dexterity.to_dict(),
                "starts": int(self.starts), "lower_bound": True}


@dataclass(frozen=True, eq=False)
class FreeSearch:
    """The free-swinging side of a search with ``failure_mode`` free or both.

    Attributes:
        failure_mode: ``"free"`` or ``"both"``.
        excluded_joints: joints left out of the free-swinging worst case because their
            free-swinging rho is 0 at every configuration (see
            :mod:`fault_tolerance.failures.structural`).
        reason: one sentence on why (empty when none is left out).
        levels: per optimized level, the free-swinging analysis at ``q``: ``f``,
            ``worst`` (over the subsets without an excluded joint), ``worst_joints``,
            ``worst_all`` (over every subset, 0 with an excluded joint) and ``bound``.
        objective: per optimized level, the value that was maximized (``worst`` for
            ``"free"``, min(locked worst, free worst) for ``"both"``).
        report: the :class:`~fault_tolerance.failures.FailureReport` (mode both) at ``q``.
    """

    failure_mode: str
    excluded_joints: tuple[str, ...]
    reason: str
    levels: tuple[dict, ...]
    objective: tuple[float, ...]
    report: Any = None

    @staticmethod
    def _level_dict(lvl: dict) -> dict:
        """A free-swinging level: ``bound`` and ``gap`` null (bound (9) does not bound it).

        The locked bound (9) is kept, for reference, as ``locked_bound``.
        """
        return level_dict(lvl["f"], lvl["worst"], lvl["worst_joints"], None,
                          worst_all=lvl["worst_all"], locked_bound=lvl["bound"])

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``free_swinging`` object of ``search --json``)."""
        return {
            "failure_mode": self.failure_mode,
            "excluded_joints": list(self.excluded_joints),
            "reason": self.reason,
            "failures": [self._level_dict(lvl) for lvl in self.levels],
            "objective": list(self.objective),
        }


@dataclass(frozen=True, eq=False)
class SearchResult:
    """The best configuration a search found, lexicographically (level 1 first).

    Attributes:
        robot: the mechanism name.
        joint_names: joint names (n,).
        q: (n,) the configuration, radians / metres.
        levels: one :class:`LevelResult` per f = 1..K.
        report: the full analysis (:func:`fault_tolerance.analyze`) at ``q``.
        null_space: how close N is to the optimal shape.
        at_limits: joints that sit at a joint limit.
        fault_tolerant: False when some single failure leaves rho = 0 at the result.
        always_critical_joints: joints whose failure gave rho = 0 in every configuration the
            search evaluated (the robot cannot be fault tolerant to them anywhere); compare
            :attr:`critical_joints`, rho = 0 at ``q``.
        message: a one-line verdict.
        evaluations: configurations evaluated (Jacobian + Hessian).
        starts: starts completed.
        requested_starts: starts requested.
        seconds: wall time.
        seed: the seed.
        timed_out: the time limit stopped the search early.
        level_tolerance: the lexicographic tolerance on rho of the lower levels.
        pose: the held pose (x, y, z, roll, pitch, yaw) (m, rad), (x, y, z) for the
            position task, or None.
        pose_error: max(position error m, orientation error rad), None without a pose.
        pose_errors: (position error m, orientation error rad), None without a pose.
        start_values: (starts, K') worst-case rho reached from each start (NaN where a
            start was skipped); K' optimized levels.
        history: (seconds, evaluations, start, values) each time the best improved.
        dexterity: sigma_min(J), w(J), condition number, singular flag at ``q``.
        floor: the dexterity floor the search kept (a
            :class:`~fault_tolerance.configsearch.floor.DexterityFloor`).
        objective: ``"rho"``, ``"post-failure"`` or ``"robust"``.
        robust: the sampled worst case over the joint perturbation box (a
            :class:`~fault_tolerance.configsearch.robust.Robustness`), None if radius 0.
        screened: configurations screened with the batch kernel (0 = Sobol starts).
        length_scale: metres per radian of the prismatic columns.
        warnings: warnings about the result (mixed revolute/prismatic units).
        excluded_joints: the joints that cannot fail (``exclude_failures``), left out of
            every worst case.
        expected_rho: the expected rho given one failure at ``q`` (objective
            ``"expected"``), else None.
        probabilities: (n,) the failure probabilities of the expected objective, or None.
        failure_mode: ``"locked"`` (the paper), ``"free"`` or ``"both"``: the failure model
            of the maximized worst case.
        free: the free-swinging side (:class:`FreeSearch`), None in mode locked.
        unconstrained: the optimum without a floor (:class:`Unconstrained`) when the
            default rule chose the floor, else None.
    """

    robot: str
    joint_names: tuple[str, ...]
    q: np.ndarray
    levels: tuple[LevelResult, ...]
    report: Report
    null_space: NullSpaceShape
    at_limits: tuple[str, ...]
    fault_tolerant: bool
    always_critical_joints: tuple[str, ...]
    message: str
    evaluations: int
    starts: int
    requested_starts: int
    seconds: float
    seed: int
    timed_out: bool
    level_tolerance: float
    pose: np.ndarray | None = None
    pose_error: float | None = None
    pose_errors: tuple[float, float] | None = None
    start_values: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    history: tuple[tuple[float, int, int, tuple[float, ...]], ...] = ()
    dexterity: Dexterity | None = None
    floor: Any = None
    objective: str = "rho"
    robust: Any = None
    screened: int = 0
    length_scale: float = 1.0
    warnings: tuple[str, ...] = ()
    expected_rho: float | None = None
    probabilities: np.ndarray | None = None
    failure_mode: str = "locked"
    free: FreeSearch | None = None
    unconstrained: Unconstrained | None = None
    excluded_joints: tuple[str, ...] = ()

    def level(self, f: int) -> LevelResult:
        """The :class:`LevelResult` for f failures."""
        for lvl in self.levels:
            if lvl.f == f:
                return lvl
        raise KeyError(f)

    @property
    def critical_joints(self) -> tuple[str, ...]:
        """Joints whose failure alone leaves rho = 0 at :attr:`q` (as in every command)."""
        return self.report.critical_joints

    @property
    def worst(self) -> tuple[float, ...]:
        """Worst-case rho per level, f = 1..K."""
        return tuple(lvl.worst for lvl in self.levels)

    def configuration(self) -> dict[str, float]:
        """The configuration per joint name."""
        return {name: float(v) for name, v in zip(self.joint_names, self.q)}

    def to_document(self, mechanism: Any = None) -> dict:
        """The ``search --json`` document, header included (docs/schema.md).

        ``mechanism``: the searched :class:`~fault_tolerance.Mechanism`; its ``robot``,
        ``source``, ``task`` and ``tip`` head the body (left out without one).
        """
        return document("search", {**mechanism_fields(mechanism), **self.to_dict()})

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the body of ``search --json``; see docs/schema.md)."""
        out: dict[str, Any] = {
            "robot": self.robot,
            "joints": list(self.joint_names),
            "q": self.q.tolist(),
            "configuration": self.configuration(),
            "max_failures": len(self.levels),
            "failures": [lvl.to_dict() for lvl in self.levels],
            "null_space": self.report.null_space.tolist(),
            "null_space_shape": self.null_space.to_dict(),
            "at_limits": list(self.at_limits),
            "fault_tolerant": self.fault_tolerant,
            "critical_joints": list(self.critical_joints),
            "always_critical_joints": list(self.always_critical_joints),
            "message": self.message,
            "evaluations": self.evaluations,
            "starts": self.starts,
            "requested_starts": self.requested_starts,
            "seconds": self.seconds,
            "seed": self.seed,
            "timed_out": self.timed_out,
            "level_tolerance": self.level_tolerance,
            "objective": self.objective,
            "screened": self.screened,
            "length_scale": self.length_scale,
            "warnings": list(self.warnings),
            "expected_rho": self.expected_rho,
            "probabilities": None if self.probabilities is None
            else [float(v) for v in self.probabilities],
            "failure_mode": self.failure_mode,
            "excluded_joints": list(self.excluded_joints),
            "free_swinging": None if self.free is None else self.free.to_dict(),
            "unconstrained": None if self.unconstrained is None
            else self.unconstrained.to_dict(),
        }
        if self.dexterity is not None:
            out.update(self.dexterity.to_dict())
        if self.floor is not None:
            out["floor"] = self.floor.to_dict()
        if self.robust is not None:
            out["robust"] = self.robust.to_dict()
        if self.pose is not None:
            out["pose"] = self.pose.tolist()
            out["pose_error"] = self.pose_error
            if self.pose_errors is not None:
                out["pose_error_position"] = self.pose_errors[0]
                out["pose_error_orientation"] = self.pose_errors[1]
        return out
