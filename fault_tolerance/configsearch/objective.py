"""What a configuration search maximizes: one small strategy object per objective.

An :class:`Objective` tells the search driver, per optimized level f, the value it compares
and selects on (:meth:`Objective.values`), the smooth pieces the epigraph solve keeps above
t (:meth:`Objective.merit`, from an :class:`~fault_tolerance.configsearch.evaluator.Evaluation`),
the merit floor that corresponds to a value (:meth:`Objective.merit_floor`) and the
lexicographic tolerance in value terms (:meth:`Objective.lower` for the floors of the lower
levels and the pruning, :meth:`Objective.selection_floor` for the choice of the result).

- ``"rho"`` (:class:`RhoObjective`, the paper's): the worst-case relative index rho_S under
  the failure mode; the optimizer sees the smooth rho_S^2 / b_f^2 (b_f the bound (9)).
- ``"robust"`` (:class:`RobustObjective`): as rho; the best refined optima are then refined
  on the sampled worst case over a perturbation box (:mod:`.robust`).
- ``"post-failure"`` (:class:`PostFailureObjective`): the worst post-failure manipulability
  w(J without the columns S) = rho_S w(J), in the task's units; the optimizer sees
  log(rho_S^2 w^2), and the lexicographic tolerance is relative.
- ``"expected"`` (:class:`ExpectedObjective`): level 1 is the expected rho given one failure
  under per-joint failure probabilities, E1 = sum_i w_i rho_i, w_i = P({i}) / sum_j P({j})
  (:mod:`fault_tolerance.failures.objectives`); the optimizer sees E1 itself (one smooth
  value, so the epigraph maximizes it); higher levels stay worst-case rho. With failure mode
  free, E1 weighs the free-swinging rho_i instead.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from fault_tolerance.batch.kernel import WorstCase
from fault_tolerance.configsearch.evaluator import Evaluation, Evaluator
from fault_tolerance.errors import InputError
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.robot.mechanism import Mechanism

__all__ = [
    "LEVEL_TOL",
    "OBJECTIVES",
    "ExpectedObjective",
    "Objective",
    "PostFailureObjective",
    "RhoObjective",
    "RobustObjective",
    "check_failure_mode",
    "lexicographic_merit",
    "make_objective",
    "objective_class",
    "objectives_for",
]

Merit = tuple[np.ndarray, np.ndarray]

#: Default lexicographic tolerance on rho: lower levels stay within it of their optimum.
LEVEL_TOL = 1e-4


def lexicographic_merit(worst: np.ndarray, bounds: Any, tolerance: float = LEVEL_TOL
                        ) -> np.ndarray:
    """One value per row whose order is lexicographic over the levels (the screens' ranking).

    Level 1 decides; two rows whose level-1 values fall in the same step of ``tolerance``
    (the value rounded down to a multiple of it) tie, and level 2 decides between them;
    and so on, the last level by its value. So a row ranked first is within ``tolerance``
    of the best level-1 value of the rows, as the search's final choice is (a sum over the
    levels is not: it trades single-failure rho for pair rho).

    Args:
        worst: (B, L) worst-case rho per row and level, each within [0, bound].
        bounds: (L,) bound (9) of each level (> 0).
        tolerance: the lexicographic tolerance on rho (> 0).

    Returns:
        (B,) merits (higher is better); one level: its value itself.
    """
    worst = np.asarray(worst, dtype=float)
    if worst.shape[1] == 1:
        return worst[:, 0].copy()
    merit = np.zeros(worst.shape[0])
    weight = 1.0
    for g, b in enumerate(np.asarray(bounds, dtype=float)):
        x = np.clip(worst[:, g], 0.0, b) / b
        if g == worst.shape[1] - 1:
            merit += weight * x
            break
        step = float(tolerance) / b
        merit += weight * np.floor(x / step) * step
        weight *= 0.5 * step  # the levels above stay below one step of this level
    return merit


class Objective:
    """The worst-case rho objective and the interface of every search objective.

    Attributes:
        name: the objective's name (``search(objective=...)``, ``--objective``).
        modes: the failure modes it works with.
        probabilities: it takes per-joint failure probabilities (and needs them).
        robust: the best optima are refined on the sampled robust worst case afterwards.
        kernel: its values are the batch kernel's locked worst-case rho (in failure mode
            locked), so a configuration can be valued without gradients.
    """

    name: ClassVar[str] = "rho"
    modes: ClassVar[tuple[FailureMode, ...]] = tuple(FailureMode)
    probabilities: ClassVar[bool] = False
    robust: ClassVar[bool] = False
    kernel: ClassVar[bool] = True

    @classmethod
    def create(cls, mech: Mechanism, probabilities: Any = None) -> Objective:
        """The objective for a mechanism (failure probabilities are refused)."""
        if probabilities is not None:
            raise InputError("failure probabilities are used by the expected objective only "
                             "(objective='expected')")
        return cls()

    def values(self, evaluator: Evaluator, ev: Evaluation) -> tuple[float, ...]:
        """The value of each optimized level at the evaluation (higher is better)."""
        return tuple(evaluator.worst(ev, f) for f in evaluator.levels)

    def screen_merit(self, wc: WorstCase, levels: tuple[int, ...],
                     tolerance: float = LEVEL_TOL) -> np.ndarray:
        """What the batch screen ranks a :class:`~fault_tolerance.WorstCase` by (B,).

        The worst-case rho of the optimized levels, lexicographically with the level
        tolerance (:func:`lexicographic_merit`; one level: its worst-case rho); -inf where
        singular.
        """
        worst = np.nan_to_num(wc.worst, nan=0.0)
        cols = [f - 1 for f in levels]
        merit = lexicographic_merit(worst[:, cols], wc.bounds[cols], tolerance)
        return np.where(wc.singular, -np.inf, merit)

    def merit(self, evaluator: Evaluator, ev: Evaluation, f: int) -> Merit:
        """The smooth pieces of level f the optimizer keeps above t, (C,), and (C, n)."""
        return evaluator.rho_merit(ev, f)

    def merit_floor(self, evaluator: Evaluator, f: int, value: float) -> float:
        """The merit of level f that corresponds to a value (rho^2 / b_f^2)."""
        return max(value, 0.0) ** 2 / evaluator.scale[f]

    def lower(self, value: float, tolerance: float) -> float:
        """The floor of a level that reached ``value``: ``tolerance / 2`` below it."""
        return value - tolerance / 2

    def selection_floor(self, best: float, tolerance: float) -> float:
        """Results down to ``tolerance`` below the best of a level stay candidates."""
        return best - tolerance

    def expected_rho(self, evaluator: Evaluator, q: np.ndarray) -> float | None:
        """The expected rho given one failure at q (the expected objective only, else None)."""
        return None

    def __repr__(self) -> str:
        """The class and the name."""
        return f"{type(self).__name__}({self.name!r})"


class RhoObjective(Objective):
    """The paper's worst-case rho, lexicographically over the levels (the default)."""


class RobustObjective(RhoObjective):
    """Worst-case rho, then the best optima refined on the sampled robust worst case."""

    name = "robust"
    modes = (FailureMode.LOCKED,)
    robust = True


class PostFailureObjective(Objective):
    """The worst post-failure manipulability rho_S w(J), task units; relative tolerance."""

    name = "post-failure"
    modes = (FailureMode.LOCKED,)
    kernel = False

    def values(self, evaluator: Evaluator, ev: Evaluation) -> tuple[float, ...]:
        """rho_f w(J) per level (0 where singular)."""
        w = ev.manipulability
        return tuple(ev.worst(f) * w for f in evaluator.levels)

    def screen_merit(self, wc: WorstCase, levels: tuple[int, ...],
                     tolerance: float = LEVEL_TOL) -> np.ndarray:
        """worst_1 * w(J) (-inf where singular): level 1 alone."""
        worst = np.nan_to_num(wc.worst, nan=0.0)
        merit = worst[:, 0] * np.nan_to_num(wc.manipulability, nan=0.0)
        return np.where(wc.singular, -np.inf, merit)

    def merit(self, evaluator: Evaluator, ev: Evaluation, f: int) -> Merit:
        """log(rho_S^2) + 2 log w and its gradient."""
        r2 = np.maximum(ev.rho2[f], 1e-300)
        values = np.log(r2) + 2.0 * ev.log_w
        return values, ev.grad[f] / r2[:, None] + 2.0 * np.asarray(ev.log_w_grad)[None, :]

    def merit_floor(self, evaluator: Evaluator, f: int, value: float) -> float:
        """2 log(value)."""
        return 2.0 * float(np.log(max(value, 1e-150)))

    def lower(self, value: float, tolerance: float) -> float:
        """``value`` lowered by the relative tolerance ``tolerance / 2``."""
        return value * (1.0 - tolerance / 2)

    def selection_floor(self, best: float, tolerance: float) -> float:
        """Only the best of a level (values in task units: no absolute tolerance)."""
        return best


class ExpectedObjective(Objective):
    """Level 1: the expected rho given one failure; higher levels: worst-case rho.

    Attributes:
        weights: (n,) the single-failure weights w_i (summing to 1).
    """

    name = "expected"
    modes = (FailureMode.LOCKED, FailureMode.FREE)
    probabilities = True
    kernel = False

    def __init__(self, weights: np.ndarray):
        """The objective for the single-failure weights (n,)."""
        self.weights = np.asarray(weights, dtype=float)

    @classmethod
    def create(cls, mech: Mechanism, probabilities: Any = None) -> Objective:
        """The objective for per-joint failure probabilities (n,) of a mechanism."""
        if probabilities is None:
            raise InputError("the expected objective needs per-joint failure probabilities "
                             "(probabilities=[p1, ..., pn])")
        from fault_tolerance.failures.mapstats import single_failure_weights

        return cls(single_failure_weights(probabilities, mech.n, mech.joint_names))

    def _expected(self, evaluator: Evaluator, ev: Evaluation) -> Merit:
        from fault_tolerance.failures.objectives import expected_from_squares

        value, grad = expected_from_squares(*evaluator.single(ev), self.weights)
        return np.array([value]), np.asarray(grad)[None, :]

    def values(self, evaluator: Evaluator, ev: Evaluation) -> tuple[float, ...]:
        """E1 at level 1, the worst-case rho above."""
        return tuple(float(self._expected(evaluator, ev)[0][0]) if f == 1
                     else evaluator.worst(ev, f) for f in evaluator.levels)

    def merit(self, evaluator: Evaluator, ev: Evaluation, f: int) -> Merit:
        """E1 (one piece) at level 1, rho_S^2 / b_f^2 above."""
        return self._expected(evaluator, ev) if f == 1 else evaluator.rho_merit(ev, f)

    def merit_floor(self, evaluator: Evaluator, f: int, value: float) -> float:
        """E1 itself at level 1, rho^2 / b_f^2 above."""
        return float(value) if f == 1 else super().merit_floor(evaluator, f, value)

    def expected_rho(self, evaluator: Evaluator, q: np.ndarray) -> float | None:
        """E1 at q."""
        return float(self._expected(evaluator, evaluator(q))[0][0])


_CLASSES: dict[str, type[Objective]] = {
    cls.name: cls
    for cls in (RhoObjective, PostFailureObjective, RobustObjective, ExpectedObjective)
}
#: The search objectives, by name (see the module docstring).
OBJECTIVES: tuple[str, ...] = tuple(_CLASSES)


def objective_class(name: Any) -> type[Objective]:
    """The :class:`Objective` class called ``name`` (one of :data:`OBJECTIVES`).

    Raises:
        InputError: an unknown name.
    """
    if name not in OBJECTIVES:
        raise InputError(f"unknown objective {name!r}; valid: {', '.join(OBJECTIVES)}",
                         parameter="objective")
    return _CLASSES[name]


def objectives_for(mode: FailureMode) -> tuple[str, ...]:
    """The names of the objectives that work with a failure mode, in :data:`OBJECTIVES` order."""
    return tuple(n for n in OBJECTIVES if mode in _CLASSES[n].modes)


def make_objective(name: Any, mech: Mechanism, probabilities: Any = None) -> Objective:
    """The objective called ``name`` for a mechanism.

    Args:
        name: one of :data:`OBJECTIVES`.
        mech: the mechanism (joint count and names for the probabilities).
        probabilities: (n,) per-joint failure probabilities: needed by ``"expected"``, refused
            by the others.

    Raises:
        InputError: an unknown name, or probabilities missing or misplaced.
    """
    return objective_class(name).create(mech, probabilities)


def check_failure_mode(objective: Objective, mode: FailureMode, mech: Mechanism) -> None:
    """Refuse an objective that does not work with the failure mode, or missing inertias.

    Raises:
        InputError: the objective does not take the mode (the message lists those that do).
        ModelError: free or both on a source without link inertias.
    """
    if mode is FailureMode.LOCKED:
        return
    if mode not in objective.modes:
        allowed = objectives_for(mode)
        raise InputError(f"failure_mode={mode.value!r} works with objective "
                         f"{' or '.join(map(repr, allowed))}, not objective={objective.name!r}",
                         parameter="failure_mode")
    mech.mass_matrix(mech.q0)  # ModelError for sources without inertias
