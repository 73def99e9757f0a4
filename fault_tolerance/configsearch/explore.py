"""A global screen before the local refinements: differential evolution on a scalar merit.

For several lexicographic levels the basin of the optimum can be tiny (for the paper's 8R
arm, about 1e-4 of the joint space: plain multi-start rarely lands in it). The evolution
climbs the merit

    M(q) = sum_f worst_f(q) / bound_f      (f over the optimized levels)

which rewards configurations that are good at every level at once; a vectorized differential
evolution (all Jacobians of a population at once through
:func:`fault_tolerance.worst_case`, the one batch kernel) finds its high region. M is a
heuristic for *where* to look only: the final population is ranked lexicographically with
the level tolerance (:func:`~fault_tolerance.configsearch.objective.lexicographic_merit`,
the order of the search's final choice; ranking by M traded single-failure rho for pair
rho), and its best distinct members in that order become starts of the local
lexicographic refinement. An evolution on the lexicographic merit itself finds the 8R
arm's two-level optimum less often (12 starts, seeds 0-3: 2 of 4, against 3 of 4 on M):
its population gathers on level 1 alone before level 2 can count.
"""

from __future__ import annotations

import time
from math import comb

import numpy as np

from fault_tolerance.configsearch.objective import LEVEL_TOL, lexicographic_merit
from fault_tolerance.core.analysis import bound
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import JointBox
from fault_tolerance.sampling.seeds import generator

#: Population size multiplier of the differential evolution (population = POPSIZE * n).
POPSIZE = 15
#: Default number of generations when exploring (multi-level searches).
DEFAULT_GENERATIONS = 300
#: Independent differential evolutions per search (different seeds).
RUNS = 2
#: How many distinct members of the final population become starts.
CANDIDATES = 12


def explore(
    mech: Mechanism,
    space: JointBox,
    levels: tuple[int, ...],
    generations: int,
    seed: int,
    deadline: float | None = None,
    runs: int | None = None,
    tolerance: float = LEVEL_TOL,
) -> tuple[np.ndarray, int]:
    """:data:`RUNS` independent differential evolutions (:func:`explore_once`), joined.

    One population sometimes converges away from the optimum's basin: on the 8R arm
    with two failures, 1 seed in 20 (seed 19) of one run, while a second run with another
    seed finds it. The candidates of the runs are interleaved (best of each first).

    Returns:
        ``(candidates, evaluations)`` as :func:`explore_once`, up to ``runs`` times
        :data:`CANDIDATES` configurations.
    """
    parts, total = [], 0
    for k in range(RUNS if runs is None else int(runs)):
        if k and deadline is not None and time.perf_counter() > deadline:
            break
        found, count = explore_once(mech, space, levels, generations, int(seed), deadline,
                                    run=k, tolerance=tolerance)
        parts.append(found)
        total += count
    width = max(len(p) for p in parts)
    rows = [p[i] for i in range(width) for p in parts if i < len(p)]
    return np.array(rows), total


def explore_once(
    mech: Mechanism,
    space: JointBox,
    levels: tuple[int, ...],
    generations: int,
    seed: int,
    deadline: float | None = None,
    run: int = 0,
    tolerance: float = LEVEL_TOL,
) -> tuple[np.ndarray, int]:
    """Differential evolution on the merit M(q) within the search box.

    Args:
        mech: the mechanism.
        space: the search box (periodic joints in [-pi, pi)).
        levels: the optimized levels f.
        generations: number of generations (> 0).
        seed: seed of the ``"search.explore"`` stream (deterministic).
        deadline: ``time.perf_counter()`` value at which to stop early.
        run: which of the independent evolutions (the stream's index).
        tolerance: the lexicographic tolerance on rho of the merit.

    Returns:
        ``(candidates, evaluations)``: up to :data:`CANDIDATES` distinct configurations
        (k, n), best first, and the number of configurations evaluated.
    """
    from scipy.optimize import differential_evolution

    merit = _Merit(mech, levels, deadline, tolerance)

    def callback(intermediate_result) -> bool:
        return bool(deadline is not None and time.perf_counter() > deadline)

    res = differential_evolution(
        merit,
        list(zip(space.lower, space.upper)),
        popsize=POPSIZE,
        maxiter=int(generations),
        rng=generator(seed, "search.explore", run),
        vectorized=True,
        updating="deferred",
        polish=False,
        tol=0.0,
        init="sobol",
        strategy="randtobest1bin",
        recombination=0.9,
        callback=callback,
    )
    pop = np.asarray(getattr(res, "population", np.atleast_2d(res.x)), dtype=float)
    # one more evaluation of the final population, within the time limit (past it, members
    # not reached keep the worst merit: the evaluated ones go first)
    ranking = _Merit(mech, levels, deadline, tolerance, lexicographic=True)
    energies = ranking(pop.T)
    if not ranking.count and hasattr(res, "population_energies"):  # the limit had passed
        energies = np.asarray(res.population_energies, dtype=float)
    return _distinct(pop, energies, space), merit.count + ranking.count


class _Merit:
    """-M(q) of a (n, P) population (scipy's vectorized layout); counts the evaluations.

    Members are evaluated in batches of bounded memory (C(n, f) minors each), with a deadline
    check between batches: past it, the rest keep merit 0 (the worst). With
    ``lexicographic``, the lexicographic merit with the level tolerance instead of M.
    """

    def __init__(self, mech: Mechanism, levels: tuple[int, ...], deadline: float | None,
                 tolerance: float = LEVEL_TOL, lexicographic: bool = False):
        n = mech.n
        self.mech, self.levels, self.deadline = mech, levels, deadline
        self.tolerance, self.lexicographic = float(tolerance), bool(lexicographic)
        self.bounds = np.array([bound(n, mech.r, f) for f in levels])
        self.chunk = max(1, min(256, 200_000 // max(1, sum(comb(n, f) for f in levels))))
        self.count = 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        Q = np.atleast_2d(X.T)
        total = np.zeros(Q.shape[0])
        chunk = self.chunk
        for start in range(0, Q.shape[0], chunk):
            if self.deadline is not None and time.perf_counter() > self.deadline:
                break  # the rest keep merit 0 (the worst); the callback then stops
            part = Q[start : start + chunk]
            self.count += part.shape[0]
            worst = np.nan_to_num(
                worst_case(self.mech, part, max_failures=max(self.levels),
                           singular_values=False).worst, nan=0.0)
            worst = worst[:, [f - 1 for f in self.levels]]
            total[start : start + chunk] = (
                lexicographic_merit(worst, self.bounds, self.tolerance)
                if self.lexicographic else (worst / self.bounds).sum(axis=1))
        return -total


def _distinct(pop: np.ndarray, energies: np.ndarray, space: JointBox) -> np.ndarray:
    """Up to :data:`CANDIDATES` members (P, n), lowest energy (P,) first, each 0.1 apart."""
    order = np.argsort(energies, kind="stable")
    chosen: list[np.ndarray] = [pop[order[0]]]
    for i in order[1:]:
        if len(chosen) >= CANDIDATES:
            break
        cand = pop[i]
        if all(np.max(np.abs(space.difference(cand, c))) > 0.1 for c in chosen):
            chosen.append(cand)
    return np.array(chosen)
