"""The multi-start lexicographic max-min driver.

Each start is refined level by level (:func:`refine`): level k is solved by
:func:`~fault_tolerance.optimize.level.solve_level` while every lower level g keeps the floor
``problem.merit_floor(g, v_g)`` of the value v_g that this start reached, and a start whose lower
level is already below ``problem.lower(g, best_g)`` of the best result so far (the
incumbent) is not refined further (pruned: it cannot win). :func:`maximize` runs the starts
in order and keeps the acceptable ends as records; the result is chosen by the one
lexicographic rule (:func:`~fault_tolerance.optimize.selection.select` with
``problem.selection_floor``).

With a time limit the driver stops once the deadline has passed and a record is in hand
(the best found so far). Without one yet, it takes starts as they are (no refinement)
until one is acceptable or a second ``time_limit`` has passed. Starts are consumed lazily,
so an iterator that does expensive work for later starts (a second screening stage) only
does it when the driver gets there.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.deadline import Deadline
from fault_tolerance.optimize.level import solve_level
from fault_tolerance.optimize.problem import Problem
from fault_tolerance.optimize.selection import better, select

__all__ = ["MultiStart", "Record", "Refined", "StartReport", "maximize", "refine"]


@dataclass(frozen=True, eq=False)
class Refined:
    """One start refined through the levels.

    Attributes:
        x: (d,) the end.
        values: the level values at ``x`` (L,).
        reached: levels below this index hold optimized values (L when none was skipped).
        statuses: SLSQP's exit status of each level solved (0 = converged; see
            :class:`~fault_tolerance.optimize.level.LevelOutcome`).
        pruned: the start stopped early because it could not beat the incumbent.
        timed_out: the deadline stopped a level solve.
    """

    x: np.ndarray
    values: tuple[float, ...]
    reached: int
    statuses: tuple[int, ...]
    pruned: bool
    timed_out: bool

    @property
    def converged(self) -> bool:
        """Every level solve reported convergence."""
        return all(s == 0 for s in self.statuses)


@dataclass(frozen=True, eq=False)
class Record:
    """An acceptable end: a candidate result.

    Attributes:
        values: level values (L,).
        x: (d,) the end.
        start: index of its start.
        reached: as :attr:`Refined.reached` (0 when taken as is).
        statuses: as :attr:`Refined.statuses` (empty when taken as is).
    """

    values: tuple[float, ...]
    x: np.ndarray
    start: int
    reached: int
    statuses: tuple[int, ...] = ()


@dataclass(frozen=True)
class StartReport:
    """What the driver tells its observer after each start.

    Attributes:
        done: starts finished so far.
        start: the index of this start.
        best: the incumbent's values (None before the first record).
        recorded: this start gave a record.
        improved: this start's record is the new incumbent.
    """

    done: int
    start: int
    best: tuple[float, ...] | None
    recorded: bool
    improved: bool


@dataclass(frozen=True, eq=False)
class MultiStart:
    """The outcome of :func:`maximize`.

    Attributes:
        records: the acceptable ends, in start order.
        rows: (starts, L) level values reached from each start tried (NaN where skipped).
        starts: starts finished.
        timed_out: the deadline ended the run (or stopped a solve).
        chosen: index into ``records`` of the lexicographic choice (None without records).
    """

    records: tuple[Record, ...]
    rows: np.ndarray
    starts: int
    timed_out: bool
    chosen: int | None

    @property
    def best(self) -> Record | None:
        """The chosen record (None when no start gave one)."""
        return None if self.chosen is None else self.records[self.chosen]


def refine(
    problem: Problem,
    x: np.ndarray,
    deadline: Deadline | None = None,
    incumbent: tuple[float, ...] | None = None,
) -> Refined:
    """Refine one start through the levels (see the module docstring).

    Args:
        problem: the problem.
        x: (d,) the prepared start.
        deadline: stop at the deadline (the level being solved ends with its last iterate).
        incumbent: the best values so far, for pruning (None: no pruning).

    Returns:
        A :class:`Refined`.
    """
    values = problem.values(x)
    floors: dict[int, float] = {}
    statuses: list[int] = []
    pruned, timed_out = False, False
    reached = problem.depth
    for level in range(problem.first_level, problem.depth):
        if incumbent is not None and any(
                values[g] < problem.lower(g, incumbent[g]) for g in floors):
            pruned, reached = True, level
            break
        out = solve_level(problem, x, level, floors, deadline)
        x, values = out.x, out.values
        statuses.append(out.status)
        floors[level] = values[level]
        if out.timed_out:
            timed_out, reached = True, level + 1
            break
    return Refined(x=x, values=tuple(values), reached=reached, statuses=tuple(statuses),
                   pruned=pruned, timed_out=timed_out)


def maximize(
    problem: Problem,
    starts: Iterable[np.ndarray],
    deadline: Deadline | None = None,
    observe: Callable[[StartReport], None] | None = None,
) -> MultiStart:
    """Refine the starts in order and choose the lexicographic best (module docstring).

    Args:
        problem: the problem.
        starts: the start points (d,), consumed lazily.
        deadline: the time limit of the whole run (None: none).
        observe: called with a :class:`StartReport` after each start.

    Returns:
        A :class:`MultiStart`.
    """
    run = _Run(problem, deadline or Deadline.after(None), observe)
    for k, x0 in enumerate(starts):
        if run.deadline.passed() and (run.records or run.deadline.grace_passed()):
            run.timed_out = True
            break
        if run.step(k, np.asarray(x0, dtype=float)):
            break
    records = tuple(run.records)
    chosen = select([r.values for r in records], problem.selection_floor) if records else None
    rows = np.array(run.rows, dtype=float).reshape(-1, problem.depth)
    return MultiStart(records=records, rows=rows, starts=run.done, timed_out=run.timed_out,
                      chosen=chosen)


class _Run:
    """The state of one :func:`maximize` run."""

    def __init__(self, problem: Problem, deadline: Deadline,
                 observe: Callable[[StartReport], None] | None):
        self.problem, self.deadline, self.observe = problem, deadline, observe
        self.records: list[Record] = []
        self.rows: list[tuple[float, ...]] = []
        self.best: tuple[float, ...] | None = None
        self.done = 0
        self.timed_out = False
        self.cost: float | None = None  # rough seconds of one refinement step

    def step(self, k: int, x0: np.ndarray) -> bool:
        """Run start k; True when the driver stops after it."""
        self.rows.append((np.nan,) * self.problem.depth)
        x = self.problem.prepare(x0)
        if x is None:
            self._finish(k, None)
            return False
        if self.deadline.limited and self.cost is None:
            self.cost = self.problem.evaluation_cost(x)
        if self.deadline.remaining() < (self.cost or 0.0):
            # no time left for one refinement step: take this start as it is
            values, ok = self.problem.quick(x)
            self.timed_out = True
            self._finish(k, Record(tuple(values), x, k, 0) if ok else None)
            return bool(self.records) or self.deadline.grace_passed()
        out = refine(self.problem, x, self.deadline, self.best)
        self.timed_out = self.timed_out or out.timed_out
        record = (Record(out.values, out.x, k, out.reached, out.statuses)
                  if self.problem.accept(out.x) else None)
        self._finish(k, record)
        return self.timed_out and record is not None

    def _finish(self, k: int, record: Record | None) -> None:
        self.done += 1
        improved = False
        if record is not None:
            self.records.append(record)
            self.rows[k] = record.values
            improved = better(record.values, self.best, self.problem.selection_floor)
            if improved:
                self.best = record.values
        if self.observe is not None:
            self.observe(StartReport(done=self.done, start=k, best=self.best,
                                     recorded=record is not None, improved=improved))
