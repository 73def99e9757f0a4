"""One analysis under both failure models (locked, free-swinging) and failure probabilities.

:func:`analyze_failures` wraps :func:`fault_tolerance.analyze` (the locked-joint report,
unchanged) and adds the free-swinging levels and the probability summaries that were asked
for.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report, analyze, bound
from fault_tolerance.core.invariant import present
from fault_tolerance.core.levels import SubsetLevel
from fault_tolerance.core.numerics import EQUAL_TOL, TIE_TOL, ZERO_TOL, first_worst
from fault_tolerance.core.schema import document, level_dict
from fault_tolerance.core.subsets import failable_subsets
from fault_tolerance.errors import InputError
from fault_tolerance.failures.free_swinging import check_inertia, free_swinging_rho
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.failures.probabilities import ProbabilityReport, failure_probabilities
from fault_tolerance.io.documents import mechanism_fields
from fault_tolerance.robot.evaluate import with_optima

#: Failure models: locked joints (the paper), free-swinging joints, or both side by side.
FAILURE_MODES = FailureMode.names()


@dataclass(frozen=True, eq=False)
class FreeLevel(SubsetLevel):
    """Free-swinging index w(J_free) / w(J) of every combination of f failed joints.

    Attributes:
        f: number of failed joints.
        subsets: (C(n, f), f) failed column indices, lexicographic (as the locked level).
        rho: (C(n, f),) free-swinging index of each subset (not bounded by 1).
        joint_names: the joint names of the Jacobian columns.
        worst: min rho; ``worst_subset`` / ``worst_joints`` name the subset.
        best: max rho.
        mean: mean rho over the subsets.
        bound: the locked-joint bound (9), for reference (it does not bound free rho; the
            JSON level has ``bound`` and ``gap`` null and this value as ``locked_bound``).
        m: the task dimension.
        worst_ties: how many subsets tie with the worst (within 1e-12,
            ``core.numerics.TIE_TOL``); ``worst_subset`` is the first of them.
    """

    m: int
    worst_ties: int = 1

    def summary_dict(self) -> dict:
        """The level keys with ``bound`` and ``gap`` null (bound (9) does not bound free rho).

        The locked bound (9) is kept, for reference, as ``locked_bound``.
        """
        return level_dict(self.f, self.worst, self.worst_joints, None, locked_bound=self.bound,
                          best=self.best, mean=self.mean)

    @property
    def mean_speed_ratio(self) -> float:
        """worst^(1/m): the geometric mean of the singular-value ratios (as Section VI)."""
        return float(self.worst ** (1.0 / self.m))

    @property
    def speed_retained(self) -> float:
        """Deprecated alias of :attr:`mean_speed_ratio`, kept for one version."""
        return self.mean_speed_ratio

    def to_dict(self, indices: bool = True) -> dict:
        """JSON-ready dictionary, keys as the locked-joint levels.

        ``sum_squares`` is plain sum(rho^2): the identity (8) does not hold here.
        ``indices=False`` leaves out the per-subset list (streamed separately).
        """
        out = {
            **self.summary_dict(),
            "sum_squares": float(np.sum(self.rho ** 2)),
            "mean_speed_ratio": self.mean_speed_ratio,
            "speed_retained": self.mean_speed_ratio,  # deprecated alias (schema.md)
            "worst_ties": self.worst_ties,
        }
        if indices:
            out["indices"] = self.indices()
        return out


def free_levels(
    J: Any, M: Any, max_failures: int, joint_names: Sequence[str],
    exclude: tuple[int, ...] = (),
) -> tuple[FreeLevel, ...]:
    """The free-swinging levels f = 1..K of a full-rank (m, n) Jacobian and inertia M.

    ``exclude``: columns of joints that cannot fail (each level holds the other subsets).
    """
    Ja, Ma = check_inertia(J, M)
    m, n = Ja.shape
    names = tuple(joint_names)
    out = []
    for f in range(1, int(max_failures) + 1):
        idx = failable_subsets(n, f, exclude)[0]
        rho = free_swinging_rho(Ja, Ma, f, idx)
        k = int(first_worst(rho))
        out.append(
            FreeLevel(
                f=f, subsets=idx, rho=rho, joint_names=names, worst=float(rho.min()),
                worst_subset=tuple(int(i) for i in idx[k]), best=float(rho.max()),
                mean=float(rho.mean()), bound=bound(n, n - m, f), m=m,
                worst_ties=int(np.count_nonzero(rho <= rho.min() + TIE_TOL)),
            )
        )
    return tuple(out)


@dataclass(frozen=True, eq=False)
class FailureReport:
    """The analysis of one Jacobian under the chosen failure model(s).

    Attributes:
        failure_mode: the :class:`~fault_tolerance.failures.model.FailureMode` (a string
            given is parsed).
        locked: the locked-joint :class:`~fault_tolerance.core.analysis.Report` (always computed:
            it holds w(J), N and the checks).
        free: the free-swinging levels f = 1..K (``None`` for ``"locked"``).
        mass_matrix: the (n, n) joint-space inertia matrix used (``None`` for ``"locked"``).
        locked_probabilities: the probability summary of the locked rho (``None`` without
            probabilities or in mode ``"free"``).
        free_probabilities: the same for the free-swinging index.
        structural_joints: joints whose free-swinging rho is 0 at every configuration of
            the mechanism (:mod:`fault_tolerance.failures.structural`; empty when unknown,
            e.g. for a bare Jacobian).
        structural_reason: one sentence on why.
    """

    failure_mode: FailureMode
    locked: Report
    free: tuple[FreeLevel, ...] | None = None
    mass_matrix: np.ndarray | None = None
    locked_probabilities: ProbabilityReport | None = None
    free_probabilities: ProbabilityReport | None = None
    structural_joints: tuple[str, ...] = ()
    structural_reason: str = ""

    def __post_init__(self) -> None:
        """Parse the failure mode."""
        object.__setattr__(self, "failure_mode", FailureMode.parse(self.failure_mode))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joint names."""
        return self.locked.joint_names

    @property
    def free_critical_joints(self) -> tuple[str, ...]:
        """Joints whose free-swinging failure alone leaves rho = 0."""
        if not self.free:
            return ()
        first = self.free[0]
        return tuple(self.joint_names[int(s[0])] for s, v in zip(first.subsets, first.rho)
                     if v <= ZERO_TOL)

    @property
    def probabilities(self) -> np.ndarray | None:
        """The (n,) failure probabilities, if given."""
        rep = self.locked_probabilities or self.free_probabilities
        return None if rep is None else rep.probabilities

    @property
    def json_levels(self) -> tuple[SubsetLevel, ...]:
        """The levels listed under ``failures`` in :meth:`to_dict`, in order.

        The free-swinging levels in mode free, else the locked ones: what
        :func:`fault_tolerance.io.documents.write_json` streams the ``indices`` of.
        """
        if self.failure_mode is FailureMode.FREE and self.free is not None:
            return self.free
        return self.locked.levels

    def to_document(self, mechanism: Any = None, q: Any = None, indices: bool = True) -> dict:
        """The ``analyze --json`` document, header included (docs/schema.md).

        Args:
            mechanism: the analyzed :class:`~fault_tolerance.Mechanism`; its ``robot``,
                ``source``, ``task`` and ``tip`` head the body (left out without one).
            q: (n,) the analyzed configuration, radians / metres (left out when None).
            indices: False leaves out the levels' ``indices`` lists, which
                :func:`~fault_tolerance.io.documents.write_json` then streams from
                :attr:`json_levels`.
        """
        head = mechanism_fields(mechanism)
        if q is not None:
            head["q"] = [float(v) for v in np.asarray(q, dtype=float).ravel()]
        me = self
        if mechanism is not None:  # rho depends on it where revolute and prismatic mix
            head["length_scale"] = float(mechanism.length_scale)
            if not self.locked.optima:  # the task is known now: the levels' proven optima
                me = dataclasses.replace(self, locked=with_optima(self.locked, mechanism.task))
        return document("analyze", {**head, **me.to_dict(indices)})

    def to_dict(self, indices: bool = True) -> dict:
        """JSON-ready dictionary with the ``analyze --json`` keys.

        ``failures`` holds the locked levels (modes locked and both) or the free-swinging
        levels (mode free); added are ``failure_mode``, ``free_swinging`` (mode both) and
        ``probabilities`` (``None`` when not given).
        """
        out = self.locked.to_dict(indices)
        out["failure_mode"] = self.failure_mode.value
        free: dict[str, Any] | None = None
        if self.free is not None:
            free = {
                "critical_joints": list(self.free_critical_joints),
                "structural_critical_joints": list(self.structural_joints),
                "failures": [lvl.to_dict() for lvl in self.free],
            }
            listed = [lvl.to_dict(indices) for lvl in self.free]
        if self.failure_mode is FailureMode.FREE:
            free = present(free, "the free mode evaluates the free-swinging levels")
            out["failures"] = listed
            out["critical_joints"] = free["critical_joints"]
            out["structural_critical_joints"] = free["structural_critical_joints"]
            out["locked_critical_joints"] = list(self.locked.critical_joints)
            out["verdict"] = self.free_verdict()
        elif self.failure_mode is FailureMode.BOTH:
            out["free_swinging"] = free
        probs: dict[str, Any] | None = None
        if self.probabilities is not None:
            probs = {"p": [float(v) for v in self.probabilities]}
            if self.locked_probabilities is not None:
                probs["locked"] = self.locked_probabilities.to_dict()
            if self.free_probabilities is not None:
                probs["free"] = self.free_probabilities.to_dict()
        out["probabilities"] = probs
        return out

    def free_verdict(self) -> str:
        """One line on the free-swinging failures: critical joints or the worst cases."""
        if not self.free:
            return ""
        critical = self.free_critical_joints
        if critical:
            return "free-swinging critical joint" + ("s" if len(critical) > 1 else "") + ": " + (
                ", ".join(critical)
            )
        lvl = self.free[0]
        return (
            f"worst free-swinging rho = {lvl.worst:.4f} at {', '.join(lvl.worst_joints)} "
            f"(locked bound {lvl.bound:.4f})"
        )


def analyze_failures(
    J: Any,
    max_failures: int | None = None,
    joint_names: Sequence[str] | None = None,
    tolerance: float = EQUAL_TOL,
    hint: str = "",
    mass_matrix: Any = None,
    failure_mode: str | FailureMode = FailureMode.LOCKED,
    probabilities: Any = None,
    rho_min: float | Sequence[float] | None = None,
) -> FailureReport:
    """Analyze every combination of up to K failed joints, locked and/or free-swinging.

    Args:
        J: full-rank (m, n) Jacobian with m < n.
        max_failures: K; default min(r, 3) (as :func:`fault_tolerance.analyze`).
        joint_names: column names (default ``q1..qn``).
        tolerance: tolerance on rho for equal fault tolerance (locked levels).
        hint: appended to the singular-configuration error message.
        mass_matrix: (n, n) joint-space inertia matrix of the analyzed joints (kg m^2),
            needed for ``"free"`` and ``"both"``; see ``Mechanism.mass_matrix``.
        failure_mode: a :class:`~fault_tolerance.failures.model.FailureMode` or its name
            (one of :data:`FAILURE_MODES`).
        probabilities: optional (n,) independent failure probabilities p_i in [0, 1].
        rho_min: threshold for the probability of keeping rho >= rho_min (one number, one
            per level, or ``None`` for a fraction of each level's bound; see
            :mod:`fault_tolerance.failures.probabilities`).

    Returns:
        A :class:`FailureReport`; ``report.locked`` equals ``analyze(J, ...)``.

    Raises:
        InputError: an unknown mode, a missing or wrong-shaped mass matrix, bad
            probabilities.
    """
    FailureMode.parse(failure_mode)
    locked = analyze(J, max_failures=max_failures, joint_names=joint_names,
                     tolerance=tolerance, hint=hint)
    return failure_report(locked, mass_matrix=mass_matrix, failure_mode=failure_mode,
                          probabilities=probabilities, rho_min=rho_min)


def failure_report(
    locked: Report,
    mass_matrix: Any = None,
    failure_mode: str | FailureMode = FailureMode.LOCKED,
    probabilities: Any = None,
    rho_min: float | Sequence[float] | None = None,
) -> FailureReport:
    """Extend a locked-joint :class:`~fault_tolerance.core.analysis.Report` with the other models.

    Same arguments as :func:`analyze_failures`, for a report that is already computed
    (the free-swinging levels use its Jacobian and its K).
    """
    mode = FailureMode.parse(failure_mode)
    if rho_min is not None and probabilities is None:  # stop 37's audit: silently ignored
        raise InputError("rho_min is the threshold of the keep probability, which needs "
                         "probabilities (one p_i per joint); give them or leave rho_min out",
                         parameter="rho_min")
    free = None
    M = None
    if mode.free:
        if mass_matrix is None:
            raise InputError(
                f"failure mode {mode.value!r} needs the joint-space inertia matrix "
                "(mass_matrix)"
            )
        _, M = check_inertia(locked.jacobian, mass_matrix)
        cannot = tuple(locked.joint_names.index(j) for j in locked.excluded)
        free = free_levels(locked.jacobian, M, len(locked.levels), locked.joint_names, cannot)
    locked_p = free_p = None
    if probabilities is not None:
        if mode.locked:
            locked_p = failure_probabilities(locked.levels, probabilities,
                                             locked.joint_names, rho_min)
        if free is not None:
            free_p = failure_probabilities(free, probabilities, locked.joint_names, rho_min)
    return FailureReport(
        failure_mode=mode, locked=locked, free=free, mass_matrix=M,
        locked_probabilities=locked_p, free_probabilities=free_p,
    )
