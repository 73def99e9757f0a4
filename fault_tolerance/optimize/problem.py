"""What a caller of the lexicographic max-min driver supplies: a :class:`Problem`.

Levels k = 0..L-1 are maximized in turn. Level k has a value v_k(x) (higher is better; the
driver compares and selects on these) and a smooth merit: the pieces m_k(x) (C_k,) whose
minimum it maximizes in epigraph form, with their Jacobian (C_k, d). The value v_g a lower
level reached becomes its merit floor c_g = :meth:`Problem.merit_floor` (the tolerance
taken off), kept as the constraints m_g(x) >= c_g while level k is solved;
:meth:`Problem.lower` is the same tolerance in value terms, the line a start must reach
(against the best found) to be refined further. Extra smooth constraints (a dexterity
floor, a held pose, orthonormal columns), the variable bounds and a retraction back onto
the feasible set after each solve (wrapping periodic joints, an equal-norm frame, a pose
projection) complete the problem.

The configuration search (:mod:`fault_tolerance.configsearch.problem`) and the null-space
design (:mod:`fault_tolerance.design.null_space`) implement it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

__all__ = ["Problem", "Smooth", "SolverOptions"]

#: A smooth vector function at x: values (k,) and Jacobian (k, d).
Smooth = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class SolverOptions:
    """SLSQP settings of one level solve.

    Attributes:
        max_iter: iteration limit.
        ftol: convergence tolerance on the objective -t (normalized merit units); keep it
            above the rounding level of the merits (about 1e-13 for sums of C(n, f) minors):
            below it SLSQP cannot meet its own test and ends on a failed line search.
    """

    max_iter: int = 200
    ftol: float = 1e-10


class Problem(ABC):
    """A lexicographic max-min problem over variables x (d,).

    Subclasses implement :attr:`depth`, :meth:`values`, :meth:`merit`, :meth:`merit_floor`
    and :meth:`lower`; the other methods have neutral defaults.

    Attributes:
        options: the SLSQP settings of every level.
        first_level: levels below it are not optimized (they hold by construction or by the
            equality constraints); the driver starts there.
    """

    options: SolverOptions = SolverOptions()
    first_level: int = 0

    @property
    @abstractmethod
    def depth(self) -> int:
        """L, the number of levels."""

    @abstractmethod
    def values(self, x: np.ndarray) -> tuple[float, ...]:
        """The value of every level at x, (L,), higher is better."""

    @abstractmethod
    def merit(self, x: np.ndarray, level: int) -> Smooth:
        """The smooth pieces of ``level`` at x whose minimum is maximized: (C,), (C, d)."""

    def merit_values(self, x: np.ndarray, level: int) -> np.ndarray:
        """The values of :meth:`merit` alone (override when they are cheaper alone)."""
        return self.merit(x, level)[0]

    @abstractmethod
    def merit_floor(self, level: int, value: float) -> float:
        """The merit floor c that ``level`` keeps after reaching ``value`` (tolerance off)."""

    @abstractmethod
    def lower(self, level: int, value: float) -> float:
        """``value`` of ``level`` lowered by the tolerance (in value terms).

        A start whose lower level is below ``lower(g, best_g)`` of the best result so far
        is not refined further.
        """

    def selection_floor(self, level: int, best: float) -> float:
        """Results at or above this at ``level`` stay candidates (default :meth:`lower`)."""
        return self.lower(level, best)

    def bounds(self) -> list[tuple[float | None, float | None]] | None:
        """Bounds on x for SLSQP ((lo, hi) per variable, None for a free side), or None."""
        return None

    def inequality(self, x: np.ndarray) -> Smooth | None:
        """Extra constraints g(x) >= 0 kept at every level, with their Jacobian, or None."""
        return None

    def equality(self, x: np.ndarray) -> Smooth | None:
        """Constraints e(x) = 0 kept at every level, with their Jacobian, or None."""
        return None

    def equality_values(self, x: np.ndarray) -> np.ndarray:
        """The values of :meth:`equality` alone (override when they are cheaper alone)."""
        out = self.equality(x)
        return np.zeros(0) if out is None else out[0]

    def retract(self, x: np.ndarray) -> np.ndarray:
        """Map a solver's x back onto the feasible set (default: unchanged)."""
        return x

    def feasible(self, x: np.ndarray) -> bool:
        """True when x meets the side constraints (the never-worse guard checks it)."""
        return True

    def prepare(self, x: np.ndarray) -> np.ndarray | None:
        """A start as the first level sees it, or None to skip the start (default: as is)."""
        return x

    def accept(self, x: np.ndarray) -> bool:
        """True when a refined x may be a result."""
        return True

    def quick(self, x: np.ndarray) -> tuple[tuple[float, ...], bool]:
        """(values, acceptable) at x without refining it (when no time is left for that)."""
        return self.values(x), self.accept(x)

    def evaluation_cost(self, x: np.ndarray) -> float:
        """Rough seconds one refinement step needs; less time left takes a start as it is."""
        return 0.0
