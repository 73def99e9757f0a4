"""The lexicographic max-min driver on toy problems with known optima (fault_tolerance.optimize).

The configuration search and the null-space design run on this driver; their own tests
(test_search*, test_design*) check it on robots and frames. Here every rule is checked where
the answer is known in closed form: the floors of the lower levels, the never-worse guard,
pruning against the incumbent, the deadline and the lexicographic selection.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from fault_tolerance.optimize import (
    Deadline,
    DeadlineReached,
    Problem,
    better,
    maximize,
    refine,
    select,
    solve_level,
)
from fault_tolerance.optimize.level import TIMED_OUT, epigraph

TOL = 1e-4


class Toy(Problem):
    """Level 0: 1 - x0^2 (best at x0 = 0, any x1); level 1: min(x1, 2 - x1 - x0), x in [-3, 3]^2.

    Level 0 keeps 1 - x0^2 >= 1 - TOL/2, so |x0| <= sqrt(TOL/2) and level 1 peaks at
    x0 = -sqrt(TOL/2), x1 = (2 + sqrt(TOL/2)) / 2. Without the floor level 1 would reach
    2.5 at x0 = -3.
    """

    def __init__(self):
        self.calls = {0: 0, 1: 0}

    @property
    def depth(self):
        return 2

    def values(self, x):
        return (1.0 - x[0] ** 2, min(x[1], 2.0 - x[1] - x[0]))

    def merit(self, x, level):
        self.calls[level] += 1
        if level == 0:
            return np.array([1.0 - x[0] ** 2]), np.array([[-2.0 * x[0], 0.0]])
        return np.array([x[1], 2.0 - x[1] - x[0]]), np.array([[0.0, 1.0], [-1.0, -1.0]])

    def merit_floor(self, level, value):
        return self.lower(level, value)

    def lower(self, level, value):
        return value - TOL / 2

    def bounds(self):
        return [(-3.0, 3.0), (-3.0, 3.0)]


X0_STAR = -np.sqrt(TOL / 2)
TOY_OPTIMUM = (1.0 - TOL / 2, (2.0 - X0_STAR) / 2)


def test_toy_reaches_its_lexicographic_optimum_with_the_floor_active():
    run = maximize(Toy(), [np.array([0.4, -1.0])])
    best = run.best
    assert best is not None and best.statuses == (0, 0) and best.reached == 2
    assert best.values == pytest.approx(TOY_OPTIMUM, abs=1e-8)
    assert best.x == pytest.approx([X0_STAR, TOY_OPTIMUM[1]], abs=1e-6)
    # the floor of level 0 is active: kept, and not a bit more than the tolerance given up
    assert best.values[0] >= 1.0 - TOL / 2 - 1e-9
    assert run.rows.shape == (1, 2) and run.rows[0] == pytest.approx(best.values)


def test_without_the_floor_level_one_runs_away():
    # the same level-1 solve without the floor of level 0: the bound x0 = -3 decides
    out = solve_level(Toy(), np.array([0.0, 1.0]), 1, {})
    assert out.values[1] == pytest.approx(2.5, abs=1e-8)
    held = solve_level(Toy(), np.array([0.0, 1.0]), 1, {0: 1.0})
    assert held.values == pytest.approx(TOY_OPTIMUM, abs=1e-8)


def test_epigraph_jacobians_match_finite_differences():
    problem = Toy()
    objective, cons = epigraph(problem, 1, {0: 0.9}, np.zeros(2))
    assert [c["type"] for c in cons] == ["ineq"]
    z = np.array([0.3, -0.7, 0.2])
    fd = np.array([(cons[0]["fun"](z + e) - cons[0]["fun"](z - e)) / 2e-6
                   for e in 1e-6 * np.eye(3)]).T
    assert np.allclose(cons[0]["jac"](z), fd, atol=1e-8)
    assert objective(z) == (-0.2, pytest.approx([0.0, 0.0, -1.0]))


class Bumpy(Toy):
    """Toy with a bimodal level 0: 1 - (x0^2 - 1)^2 + 0.1 x0 (local maxima near x0 = +-1).

    The maximum near x0 = 1 is higher (about 0.1) than the one near -1 (about -0.1).
    """

    def values(self, x):
        return (1.0 - (x[0] ** 2 - 1.0) ** 2 + 0.1 * x[0], min(x[1], 2.0 - x[1] - x[0]))

    def merit(self, x, level):
        if level == 0:
            self.calls[0] += 1
            v = 1.0 - (x[0] ** 2 - 1.0) ** 2 + 0.1 * x[0]
            return np.array([v]), np.array([[-4.0 * x[0] * (x[0] ** 2 - 1.0) + 0.1, 0.0]])
        return super().merit(x, level)


def test_a_start_that_cannot_beat_the_incumbent_is_pruned():
    problem = Bumpy()
    good = refine(problem, np.array([0.9, 0.0]))
    assert good.values[0] == pytest.approx(1.0 + 0.1 * 1.0125, abs=2e-3) and not good.pruned
    calls = problem.calls[1]
    bad = refine(problem, np.array([-0.9, 0.0]), incumbent=good.values)
    assert bad.pruned and bad.reached == 1 and len(bad.statuses) == 1
    assert bad.values[0] < problem.lower(0, good.values[0])
    assert problem.calls[1] == calls  # level 1 was not solved
    # the driver refines both (worse first: no incumbent yet) and chooses the better
    run = maximize(Bumpy(), [np.array([-0.9, 0.0]), np.array([0.9, 0.0])])
    assert run.chosen == 1 and run.best.values[0] == pytest.approx(good.values[0], abs=1e-9)
    run = maximize(Bumpy(), [np.array([0.9, 0.0]), np.array([-0.9, 0.0])])
    assert run.chosen == 0 and run.records[1].reached == 1  # the second start was pruned


class BadRetraction(Toy):
    """Toy whose retraction throws the end 0.5 away in x0 (a worse point for level 0)."""

    def __init__(self, start_feasible=True):
        super().__init__()
        self.start_feasible = start_feasible

    def retract(self, x):
        return x + np.array([0.5, 0.0])

    def feasible(self, x):
        return self.start_feasible or abs(x[0]) > 0.05


def test_never_worse_guard_returns_the_start():
    start = np.array([0.03, 0.5])
    out = solve_level(BadRetraction(), start, 0, {})
    assert out.converged and out.reverted
    assert np.array_equal(out.x, start) and out.values == Toy().values(start)
    # a start that breaks a side constraint is not protected: the (worse) end stands
    out = solve_level(BadRetraction(start_feasible=False), start, 0, {})
    assert not out.reverted and out.values[0] < Toy().values(start)[0]
    # an end that breaks the floor of a lower level is reverted too (level 1 would rise)
    out = solve_level(BadRetraction(), np.array([0.0, 0.5]), 1, {0: 1.0})
    assert out.reverted and out.values[0] == 1.0


class Slow(Toy):
    """Toy whose merit sleeps 2 ms per call (wall time, not CPU)."""

    def merit(self, x, level):
        time.sleep(0.002)
        return super().merit(x, level)


def test_the_deadline_stops_the_run_with_the_best_so_far():
    deadline = Deadline.after(0.05)
    starts = (np.array([0.5, -1.0]) + 0.001 * k for k in range(1000))
    t = time.perf_counter()
    run = maximize(Slow(), starts, deadline)
    assert time.perf_counter() - t < 0.05 + 0.2  # the solve in progress ends at its next call
    assert run.timed_out and 1 <= run.starts < 1000 and len(run.records) >= 1
    assert run.rows.shape == (run.starts, 2)


def test_a_passed_deadline_stops_a_solve_at_its_first_call():
    out = solve_level(Slow(), np.array([0.5, -1.0]), 0, {}, Deadline.after(1e-9))
    assert out.timed_out and out.status == TIMED_OUT and not out.converged
    assert np.array_equal(out.x, [0.5, -1.0])


class Costly(Toy):
    """Toy whose refinement steps take (it says) an hour: starts are taken as they are."""

    def evaluation_cost(self, x):
        return 3600.0


def test_no_time_for_a_refinement_takes_the_start_as_it_is():
    starts = [np.array([0.5, 0.0]), np.array([0.1, 0.0])]
    run = maximize(Costly(), starts, Deadline.after(60.0))
    assert run.timed_out and run.starts == 1 and run.best.reached == 0
    assert run.best.values == Toy().values(starts[0])
    assert maximize(Costly(), starts).best.reached == 2  # no limit: refined


class Picky(Toy):
    """Toy that skips starts with x1 > 2 (prepare) and refuses ends with x1 < 0.9 (accept)."""

    def prepare(self, x):
        return None if x[1] > 2 else x

    def accept(self, x):
        return x[1] >= 0.9


def test_skipped_and_refused_starts_leave_no_record():
    reports = []
    run = maximize(Picky(), [np.array([0.0, 2.5]), np.array([0.2, 0.0])],
                   observe=reports.append)
    assert run.starts == 2 and len(run.records) == 1 and run.records[0].start == 1
    assert np.isnan(run.rows[0]).all() and run.rows[1] == pytest.approx(TOY_OPTIMUM, abs=1e-8)
    assert [(r.done, r.recorded, r.improved) for r in reports] == [(1, False, False),
                                                                   (2, True, True)]


def test_select_is_lexicographic_with_a_tolerance():
    def floor(tol):
        return lambda g, best: best - tol

    values = [(0.50, 0.01), (0.49995, 0.09), (0.47, 0.2)]
    assert select(values, floor(1e-4)) == 1  # within the tolerance at level 0, better at 1
    assert select(values, floor(1e-6)) == 0  # outside it: level 0 decides
    assert select([(0.3,), (0.4,)], floor(1e-4)) == 1
    assert select([(0.4, 0.1), (0.4, 0.1)], floor(0.0)) == 0  # ties: the first
    assert select([(np.nan, np.nan), (0.2, 0.1)], floor(1e-4)) == 1  # NaN never wins
    assert better((0.49995, 0.09), (0.50, 0.01), floor(1e-4))
    assert not better((0.50, 0.01), (0.49995, 0.09), floor(1e-4))
    assert not better((0.5, 0.1), (0.5, 0.1), floor(1e-4)) and better((0.1,), None, floor(0))


def test_deadline():
    free = Deadline.after(None)
    assert not free.limited and free.at is None and free.remaining() == np.inf
    assert not free.passed() and not free.grace_passed() and free.share(0.5) is free
    free.check()
    d = Deadline(start=time.perf_counter() - 10.0, seconds=4.0)
    assert d.passed() and d.grace_passed() and d.remaining() < -5.9
    assert d.share(0.5).at == pytest.approx(d.start + 2.0)
    with pytest.raises(DeadlineReached):
        d.check()
    soon = Deadline.after(3600.0)
    assert soon.limited and not soon.passed() and 3599 < soon.remaining() <= 3600


class Unreachable(Toy):
    """Toy whose every start is skipped (as a pose no start can hold)."""

    def prepare(self, x):
        return None


def test_without_any_record_the_run_gives_up_after_a_second_time_limit():
    d = Deadline(start=time.perf_counter() - 2.5, seconds=1.0)  # passed, and the grace too
    run = maximize(Unreachable(), (np.zeros(2) for _ in range(10**9)), d)
    assert run.timed_out and run.best is None and run.starts == 0
    d = Deadline(start=time.perf_counter() - 1.5, seconds=1.0)  # passed, within the grace
    run = maximize(Unreachable(), (np.zeros(2) for _ in range(5)), d)
    assert run.starts == 5 and run.best is None  # still looking for a first record
