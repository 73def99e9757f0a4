"""The result of a design: null space, Jacobian, realizations, and their verification."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.analysis import Report
from fault_tolerance.core.levels import LevelSummary
from fault_tolerance.core.schema import document
from fault_tolerance.core.theory import TheoryReport
from fault_tolerance.design.null_space import NullSpaceResult
from fault_tolerance.design.realize import DHTable
from fault_tolerance.design.synthesis import Synthesis
from fault_tolerance.design.zero_levels import ZeroLevel


@dataclass(frozen=True)
class DesignLevel(LevelSummary):
    """The designed worst case for f failures.

    Attributes:
        f: number of failed joints.
        worst: worst-case rho of the designed Jacobian (from :func:`..analysis.analyze`).
        worst_joints: the joints of the worst case.
        bound: the bound (9).
        optimum: the proven optimum of this level (None when not known; see
            :func:`..theory.optimum`).
        mean_speed_ratio: worst^(1/m), the paper's "speed retained" (Section VI): the
            geometric mean of the singular-value ratios of the worst reduced Jacobian.
        zero_subsets: how many f-joint failures have rho = 0 (lose full motion).
        min_speed_ratio: sigma_min of the worst reduced Jacobian over sigma_min(J) (the
            worst direction's speed ratio) of the designed Jacobian J (for m = 6 its line
            Jacobian, which the strut table realizes). rho is the same for every
            realization; this ratio is not: the DH arm's, at its tip frame, differs.
        worst_ties: how many subsets share the worst rho to 1e-12 (an optimal design
            equalizes many); ``worst_joints`` names the first of them.
    """

    optimum: float | None
    mean_speed_ratio: float
    zero_subsets: int = 0
    min_speed_ratio: float = float("nan")
    worst_ties: int = 1

    @property
    def speed_retained(self) -> float:
        """Deprecated alias of :attr:`mean_speed_ratio`, kept for one version."""
        return self.mean_speed_ratio

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            **super().to_dict(),
            "optimum": self.optimum,
            "mean_speed_ratio": self.mean_speed_ratio,
            "min_speed_ratio": self.min_speed_ratio,
            "speed_retained": self.mean_speed_ratio,  # deprecated alias (schema.md)
            "zero_subsets": self.zero_subsets,
            "worst_ties": self.worst_ties,
        }


@dataclass(frozen=True, eq=False)
class Design:
    """An optimally fault-tolerant design and its checks.

    Attributes:
        n, m, r: joints, task dimension, degree of redundancy; max_failures: K.
        levels: one :class:`DesignLevel` per f = 1..K.
        null_space: how N was found (:class:`.null_space.NullSpaceResult`).
        theory: the theory checks (:class:`..theory.TheoryReport`).
        jacobian: (m, n) designed Jacobian with J N = 0: for m = 6 columns are lines
            [d_i; m_i] (paper layout); otherwise the orthonormal complement of N.
        synthesis: the line synthesis (m = 6), else None.
        analysis: :func:`..analysis.analyze` of ``jacobian`` (levels 1..K).
        dh: the serial-arm realization (m = 6), else None.
        struts: (n, 6) strut table [n_i, r_i] (m = 6), else None.
        dh_check: max |rho(reloaded DH arm at q = 0) - rho(design)| over levels 1..K, or None.
        success: every requested part was found.
        message: what failed and why, or a summary.
        zero_level: the diagnosis of the first level whose worst rho is 0 (why it cannot be
            raised, :mod:`.zero_levels`), or None.
        warnings: messages about the design (a level at 0, ...).
        seed: the random seed of the null-space multi-start and of the line synthesis.
    """

    n: int
    m: int
    r: int
    max_failures: int
    levels: tuple[DesignLevel, ...]
    null_space: NullSpaceResult
    theory: TheoryReport
    jacobian: np.ndarray
    synthesis: Synthesis | None
    analysis: Report
    dh: DHTable | None
    struts: np.ndarray | None
    dh_check: float | None
    success: bool
    message: str
    zero_level: ZeroLevel | None = None
    warnings: tuple[str, ...] = ()
    seed: int | None = None

    @property
    def condition_number(self) -> float:
        """Condition number (numpy cond) of the designed Jacobian."""
        return float(np.linalg.cond(self.jacobian))

    @property
    def orthogonal(self) -> bool:
        """J J^T is diagonal (to 1e-9 relative)."""
        S = self.jacobian @ self.jacobian.T
        off = S - np.diag(np.diag(S))
        return bool(np.max(np.abs(off)) <= 1e-9 * np.max(np.abs(S)))

    def to_document(self, written: Sequence[str] = ()) -> dict:
        """The ``design --json`` document, header included (docs/schema.md).

        ``written``: the files the command wrote (the ``written`` key).
        """
        return document("design", {**self.to_dict(), "written": list(written)})

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the body of ``design --json``; see docs/schema.md)."""
        return {
            "n": self.n,
            "m": self.m,
            "r": self.r,
            "joints": list(self.analysis.joint_names),
            "max_failures": self.max_failures,
            "failures": [lvl.to_dict() for lvl in self.levels],
            "critical_joints": list(self.analysis.critical_joints),
            "success": self.success,
            "message": self.message,
            "timed_out": self.null_space.timed_out,
            "method": self.null_space.method,
            "seed": self.seed,
            "null_space": self.null_space.matrix.tolist(),
            "jacobian": self.jacobian.tolist(),
            "jacobian_layout": "columns [direction; moment]" if self.m == 6 else "complement",
            "condition_number": self.condition_number,
            "orthogonal": self.orthogonal,
            "theory": self.theory.to_dict(),
            "dh": None if self.dh is None else self.dh.to_dict(),
            "struts": None if self.struts is None else self.struts.tolist(),
            "dh_check": self.dh_check,
            "zero_level": None if self.zero_level is None else self.zero_level.to_dict(),
            "warnings": list(self.warnings),
        }
