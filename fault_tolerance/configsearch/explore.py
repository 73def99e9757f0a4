"""A global screen before the local refinements: differential evolution on a scalar merit.

For several lexicographic levels the basin of the optimum can be tiny (for the paper's 8R
arm, about 1e-4 of the joint space: plain multi-start rarely lands in it). The merit

    M(q) = sum_f worst_f(q) / bound_f      (f over the optimized levels)

rewards configurations that are good at every level at once; a vectorized differential
evolution (all Jacobians of a population at once through
:func:`fault_tolerance.worst_case`, the one batch kernel) finds its high region, and the
best distinct members of the final population become the first starts of the local
lexicographic refinement.
"""

from __future__ import annotations

import time
from math import comb
from typing import Any

import numpy as np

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
                                    run=k)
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

    Returns:
        ``(candidates, evaluations)``: up to :data:`CANDIDATES` distinct configurations
        (k, n), best first, and the number of configurations evaluated.
    """
    from scipy.optimize import differential_evolution

    merit = _Merit(mech, levels, deadline)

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
    return _distinct(res, space), merit.count


class _Merit:
    """-M(q) of a (n, P) population (scipy's vectorized layout); counts the evaluations.

    Members are evaluated in batches of bounded memory (C(n, f) minors each), with a deadline
    check between batches: past it, the rest keep merit 0 (the worst).
    """

    def __init__(self, mech: Mechanism, levels: tuple[int, ...], deadline: float | None):
        n = mech.n
        self.mech, self.levels, self.deadline = mech, levels, deadline
        self.scale = {f: bound(n, mech.r, f) for f in levels}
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
            for f in self.levels:
                total[start : start + chunk] += worst[:, f - 1] / self.scale[f]
        return -total


def _distinct(res: Any, space: JointBox) -> np.ndarray:
    """The best member and up to :data:`CANDIDATES` - 1 others, each 0.1 from the earlier."""
    pop = np.asarray(getattr(res, "population", np.atleast_2d(res.x)), dtype=float)
    energies = np.asarray(getattr(res, "population_energies", [res.fun]), dtype=float)
    order = np.argsort(energies)
    chosen: list[np.ndarray] = [np.asarray(res.x, dtype=float)]
    for i in order:
        if len(chosen) >= CANDIDATES:
            break
        cand = pop[i]
        if all(np.max(np.abs(space.difference(cand, c))) > 0.1 for c in chosen):
            chosen.append(cand)
    return np.array(chosen)
