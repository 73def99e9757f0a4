"""The configuration search as a lexicographic max-min problem for the driver.

:class:`SearchProblem` supplies :func:`fault_tolerance.optimize.maximize` with what is
particular to a search over joint angles q: the level values and merits of the
:class:`~fault_tolerance.configsearch.objective.Objective` (from one cached
:class:`~fault_tolerance.configsearch.evaluator.Evaluator` evaluation), the joint limits as
bounds, the dexterity floor (log w(J) >= log W, sigma_min(J) / S >= 1) as inequality
constraints, a held pose as the equality e(q) = 0, and the retraction (periodic joints
wrapped, or the pose projection). Starts that cannot hold the pose are skipped (the closest
one is remembered for the error), and a refined configuration is a result only when the
batch kernel finds it non-singular and it keeps the floor.
"""

from __future__ import annotations

import time

import numpy as np

from fault_tolerance.batch.kernel import singular_mask
from fault_tolerance.configsearch.evaluator import Evaluator
from fault_tolerance.configsearch.floor import DexterityFloor
from fault_tolerance.configsearch.objective import Objective
from fault_tolerance.configsearch.pose import POSE_TOL, PoseConstraint, project
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.optimize.problem import Problem, Smooth, SolverOptions
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import JointBox

__all__ = ["FTOL", "MAX_ITER", "SearchProblem"]

#: Iteration limit of one SLSQP solve.
MAX_ITER = 200
#: SLSQP convergence tolerance (on the normalized objective t).
FTOL = 1e-10


class SearchProblem(Problem):
    """Maximize an objective lexicographically over the configurations of a mechanism.

    Attributes:
        evaluator: the evaluation at q (cached) of every level's subsets.
        objective: what is maximized.
        space: joint bounds and periodic joints.
        tolerance: the lexicographic tolerance (the objective applies it).
        floor: the dexterity floor (inactive: none).
        pose: the held pose, or None.
        hurry: a time limit is set: singular starts are skipped without refining them.
        closest: (position m, orientation rad) error of the start that came closest to
            the pose, of those that could not hold it.
    """

    options = SolverOptions(max_iter=MAX_ITER, ftol=FTOL)

    def __init__(self, evaluator: Evaluator, objective: Objective, space: JointBox,
                 tolerance: float, floor: DexterityFloor, pose: PoseConstraint | None = None,
                 hurry: bool = False):
        """Bind the parts of a search (see the class attributes)."""
        self.evaluator, self.objective, self.space = evaluator, objective, space
        self.tolerance, self.floor, self.pose, self.hurry = float(tolerance), floor, pose, hurry
        self.levels = evaluator.levels
        self.closest = (np.inf, np.inf)

    @property
    def depth(self) -> int:
        """The optimized levels."""
        return len(self.levels)

    def values(self, x: np.ndarray) -> tuple[float, ...]:
        """The objective's value per optimized level at q."""
        return self.objective.values(self.evaluator, self.evaluator(x))

    def merit(self, x: np.ndarray, level: int) -> Smooth:
        """The objective's smooth pieces of a level at q, with their gradients (C, n)."""
        return self.objective.merit(self.evaluator, self.evaluator(x), self.levels[level])

    def merit_floor(self, level: int, value: float) -> float:
        """The merit floor of a level that reached ``value`` (tolerance off)."""
        low = self.objective.lower(value, self.tolerance)
        return self.objective.merit_floor(self.evaluator, self.levels[level], low)

    def lower(self, level: int, value: float) -> float:
        """``value`` lowered by the objective's tolerance rule."""
        return self.objective.lower(value, self.tolerance)

    def selection_floor(self, level: int, best: float) -> float:
        """The objective's selection rule."""
        return self.objective.selection_floor(best, self.tolerance)

    def bounds(self) -> list[tuple[float | None, float | None]]:
        """The joint limits (None for periodic and unlimited joints)."""
        return self.space.scipy_bounds()

    def inequality(self, x: np.ndarray) -> Smooth | None:
        """The dexterity floor constraints (None when the floor is inactive)."""
        return self.floor.constraints(self.evaluator(x)) if self.floor.active else None

    def equality(self, x: np.ndarray) -> Smooth | None:
        """The pose error e(q) and de/dq (None without a pose)."""
        return None if self.pose is None else self.pose(x)

    def retract(self, x: np.ndarray) -> np.ndarray:
        """Periodic joints wrapped, limits clipped; projected onto the pose when held."""
        if self.pose is not None:
            return project(self.pose, self.space, x)[0]
        return self.space.wrap(x)

    def feasible(self, x: np.ndarray) -> bool:
        """Above the dexterity floor (to 1e-9 relative) and on the pose (to POSE_TOL)."""
        if self.pose is not None and max(self.pose.errors(x)) > POSE_TOL:
            return False
        if not self.floor.active:
            return True
        ev = self.evaluator(x)
        return bool(self.floor.satisfied(np.exp(ev.log_w), ev.sigma_min, slack=1e-9))

    def _holds_pose(self, q: np.ndarray) -> bool:
        """True on the pose (or without one); else remember how close q came."""
        if self.pose is None:
            return True
        errs = self.pose.errors(q)
        if max(errs) <= POSE_TOL:
            return True
        self.closest = min(self.closest, errs, key=max)
        return False

    def prepare(self, x: np.ndarray) -> np.ndarray | None:
        """The start projected onto the pose (None if it cannot be held), or wrapped.

        With a time limit a singular start is skipped (None) rather than refined.
        """
        if self.pose is not None:
            q = project(self.pose, self.space, x)[0]
            return q if self._holds_pose(q) else None
        if self.hurry and singular_mask(self.evaluator.mech.jacobian(x)[None])[0]:
            return None
        return self.space.wrap(x)

    def accept(self, x: np.ndarray) -> bool:
        """On the pose, non-singular (the kernel's rule) and above the floor (1e-6)."""
        if not self._holds_pose(x):
            return False
        if singular_mask(self.evaluator.mech.jacobian(x)[None])[0]:
            return False
        ev = self.evaluator(x)
        return bool(self.floor.satisfied(np.exp(ev.log_w), ev.sigma_min, slack=1e-6))

    def quick(self, x: np.ndarray) -> tuple[tuple[float, ...], bool]:
        """Values and acceptability from one kernel call, without gradients.

        The kernel gives the locked worst-case rho; the other objectives and failure
        modes take one evaluation.
        """
        wc = worst_case(self.evaluator.mech, np.asarray(x)[None], max_failures=max(self.levels))
        ok = not bool(wc.singular[0]) and bool(
            self.floor.satisfied(wc.manipulability, wc.sigma_min, slack=1e-6)[0])
        if self.objective.kernel and self.evaluator.failure_mode is FailureMode.LOCKED:
            return tuple(float(np.nan_to_num(wc.worst[0, f - 1], nan=0.0))
                         for f in self.levels), ok
        return self.values(x), ok

    def evaluation_cost(self, x: np.ndarray) -> float:
        """Rough wall time of one evaluation with gradients: (n + 1) kernel evaluations."""
        t = time.perf_counter()
        worst_case(self.evaluator.mech, np.asarray(x)[None], max_failures=max(self.levels),
                   singular_values=False)
        return (self.evaluator.mech.n + 1) * (time.perf_counter() - t)
