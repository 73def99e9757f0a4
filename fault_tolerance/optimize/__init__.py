"""Lexicographic max-min optimization: one driver for the configuration search and the design.

- :class:`Deadline` (:mod:`fault_tolerance.core.deadline`): the one time limit of a run.
- :mod:`.problem`: :class:`Problem`, what a caller supplies (variables, level values, merits
  and their gradients, floors, constraints, a retraction).
- :mod:`.level`: :func:`solve_level`, one level in epigraph form by SLSQP, with the
  never-worse guard.
- :mod:`.selection`: :func:`select`, the lexicographic choice with a tolerance.
- :mod:`.lexicographic`: :func:`refine` (one start through the levels, pruned against the
  incumbent) and :func:`maximize` (the multi-start driver).

numpy and scipy only; it knows nothing of robots or null spaces.
"""

from fault_tolerance.core.deadline import Deadline, DeadlineReached
from fault_tolerance.optimize.level import LevelOutcome, solve_level
from fault_tolerance.optimize.lexicographic import (
    MultiStart,
    Record,
    Refined,
    StartReport,
    maximize,
    refine,
)
from fault_tolerance.optimize.problem import Problem, SolverOptions
from fault_tolerance.optimize.selection import better, select

__all__ = [
    "Deadline",
    "DeadlineReached",
    "LevelOutcome",
    "MultiStart",
    "Problem",
    "Record",
    "Refined",
    "SolverOptions",
    "StartReport",
    "better",
    "maximize",
    "refine",
    "select",
    "solve_level",
]
