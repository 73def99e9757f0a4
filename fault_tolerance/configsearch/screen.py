"""Screened starts: evaluate a large sample with the batch kernel, refine the best first.

Only a few percent of random starts end in the basin of the best optimum (6 of 500 for the
Panda), so refining every Sobol point spends most of the time in basins that cannot win.
:func:`screen` streams a large scrambled Sobol sample (seeded) through
:func:`fault_tolerance.robot.worst_case.worst_case` in chunks (bounded memory) and keeps, per
configuration, a merit (the worst-case objective of level 1, or, for several optimized
levels, their worst cases lexicographically with the level tolerance:
:func:`~fault_tolerance.configsearch.objective.lexicographic_merit`), w(J), sigma_min(J) and
the kernel's singular flag.

A raw sample value says little about the height of the basin it sits in, so
:func:`climb` then improves the best ``top`` configurations that satisfy the dexterity
floor by a batched stochastic hill climb (each round, ``proposals`` Gaussian steps per
configuration with a step that shrinks from 0.3 to 0.03 rad, all evaluated in one kernel
call; a step is kept when it improves the merit and stays above the floor). The search
then refines the climbed configurations with the local solver, best merit first. On the
Panda this raises the share of refined starts that reach the optimum from about 3 % to
about 10 % of the first 60.

:class:`ScreenedStarts` does this in two stages so that an easy robot is not kept waiting:
the first half of the sample is screened and its best :data:`CLIMB_TOP` [0] climbed, and
the best :data:`STAGE1_STARTS` of them refined first; only when the search gets past them
is the second half screened and the
best :data:`CLIMB_TOP` [1] of the whole sample climbed for longer (Baxter's optimum, next
to a singularity, needs the larger climb: 3 of 3 seeds against 1 of 3 with one small
stage; 16 rather than 12 rounds rescue seed 12, the one miss in 20 with 12).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import CHUNK_SIZE
from fault_tolerance.configsearch.objective import LEVEL_TOL, Objective, RhoObjective
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.engine.budget import timed_slices
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import JointBox
from fault_tolerance.sampling.points import box_points
from fault_tolerance.sampling.seeds import generator

#: Default number of screened configurations (two stages of half each).
DEFAULT_SCREEN = 16384
#: Configurations improved by :func:`climb` in the first and the second stage.
CLIMB_TOP = (128, 512)
#: Starts refined from stage 1 before stage 2 is screened.
STAGE1_STARTS = 25
#: Starts closer than this (max over joints, rad or m) to an earlier start are skipped.
DISTINCT = 0.05
#: Proposals per configuration and round of :func:`climb`.
CLIMB_PROPOSALS = 8
#: Rounds of :func:`climb` in the first and the second stage.
CLIMB_ROUNDS = (8, 16)


@dataclass(frozen=True, eq=False)
class Screen:
    """The screened sample of a search.

    Attributes:
        q: (B, n) configurations.
        merit: (B,) ranking value (higher is better; -inf where singular).
        manipulability: (B,) w(J).
        sigma_min: (B,) sigma_min(J).
        singular: (B,) the kernel's scale-free singular flag.
        max_rho1: (n,) the largest single-failure rho of each joint over the sample.
        seconds: time spent screening.
    """

    q: np.ndarray
    merit: np.ndarray
    manipulability: np.ndarray
    sigma_min: np.ndarray
    singular: np.ndarray
    max_rho1: np.ndarray
    seconds: float

    def __len__(self) -> int:
        """Number of screened configurations."""
        return int(self.merit.shape[0])

    def ranked(self, floor: DexterityFloor | None = None) -> np.ndarray:
        """Indices of the non-singular configurations above the floor, best merit first."""
        ok = ~self.singular & np.isfinite(self.merit)
        if floor is not None and floor.active:
            ok &= floor.satisfied(self.manipulability, self.sigma_min)
        idx = np.flatnonzero(ok)
        return idx[np.argsort(-self.merit[idx], kind="stable")]


def _chunk(mech: Mechanism, levels: tuple[int, ...], chunk_size: int = CHUNK_SIZE) -> int:
    """Configurations per kernel call: bounded memory and deadline checks for large n."""
    subsets = sum(comb(mech.n, f) for f in range(1, (max(levels) if levels else 1) + 1))
    return max(1, min(int(chunk_size), 2_000_000 // max(1, subsets)))


def screen(
    mech: Mechanism,
    space: JointBox,
    count: int,
    seed: int,
    levels: tuple[int, ...],
    objective: Objective | None = None,
    chunk_size: int = CHUNK_SIZE,
    deadline: float | None = None,
    start: int = 0,
    tolerance: float = LEVEL_TOL,
) -> Screen:
    """Screen ``count`` scrambled Sobol configurations with the batch kernel.

    Args:
        mech: the mechanism.
        space: the sampling box.
        count: number of configurations (>= 1).
        seed: seed of the ``"search.screen"`` stream (:mod:`fault_tolerance.sampling.seeds`).
        levels: the optimized levels f.
        objective: the :class:`~fault_tolerance.configsearch.objective.Objective` whose
            :meth:`~fault_tolerance.configsearch.objective.Objective.screen_merit` ranks
            the sample (default: the worst-case rho).
        chunk_size: configurations per kernel call.
        deadline: ``time.perf_counter()`` value after which screening stops early (at
            least one chunk is always screened; chunks sized to fit it, see
            :func:`~fault_tolerance.engine.budget.timed_slices`).
        start: index of the first point in the stream (stage 2 continues stage 1's
            sequence, so the two stages together are one Sobol set).
        tolerance: the lexicographic tolerance on rho of the merit (several levels).

    Returns:
        A :class:`Screen` (possibly shorter than ``count`` when the deadline passed).
    """
    t0 = time.perf_counter()
    objective = objective or RhoObjective()
    qs = box_points(space, int(count), int(seed), "search.screen", start=int(start))
    K = max(levels) if levels else 1
    chunk_size = _chunk(mech, levels, chunk_size)
    parts: list[tuple[np.ndarray, ...]] = []
    max_rho1 = np.zeros(mech.n)
    for i, stop in timed_slices(len(qs), int(chunk_size), deadline):
        chunk = qs[i:stop]
        wc = worst_case(mech, chunk, max_failures=K, chunk_size=chunk_size)
        merit = objective.screen_merit(wc, levels, tolerance)
        if np.any(~wc.singular):
            np.maximum(max_rho1, np.nanmax(wc.rho1[~wc.singular], axis=0), out=max_rho1)
        parts.append((chunk, merit, wc.manipulability, wc.sigma_min, wc.singular))
    cols = [np.concatenate([p[k] for p in parts]) for k in range(5)]
    return Screen(
        q=cols[0], merit=cols[1], manipulability=cols[2], sigma_min=cols[3],
        singular=cols[4].astype(bool), max_rho1=max_rho1, seconds=time.perf_counter() - t0,
    )


def climb(
    mech: Mechanism,
    space: JointBox,
    q: np.ndarray,
    merit: np.ndarray,
    seed: int,
    levels: tuple[int, ...],
    objective: Objective | None = None,
    floor: DexterityFloor | None = None,
    proposals: int = CLIMB_PROPOSALS,
    rounds: int = CLIMB_ROUNDS[0],
    deadline: float | None = None,
    stage: int = 0,
    tolerance: float = LEVEL_TOL,
) -> tuple[np.ndarray, np.ndarray]:
    """Batched stochastic hill climb of configurations on the screening merit.

    Args:
        mech: the mechanism.
        space: the search space (steps are wrapped / clipped into it).
        q: (M, n) configurations.
        merit: (M,) their merit.
        seed: seed of the ``"search.climb"`` stream.
        levels: the optimized levels.
        objective: the objective whose screening merit is climbed (default: worst-case rho).
        floor: steps below this dexterity floor are refused.
        proposals: Gaussian steps per configuration and round.
        rounds: rounds (the step shrinks geometrically from 0.3 to 0.03 rad).
        deadline: ``time.perf_counter()`` value after which the climb stops.
        stage: the screening stage (index of the stream: each stage climbs anew).
        tolerance: the lexicographic tolerance on rho of the merit (several levels).

    Returns:
        ``(q, merit)``: the climbed configurations and merits (never worse than given).
    """
    rng = generator(seed, "search.climb", stage)
    objective = objective or RhoObjective()
    Q = np.array(q, dtype=float, copy=True)
    v = np.array(merit, dtype=float, copy=True)
    M, n = Q.shape
    if M == 0:
        return Q, v
    K = max(levels) if levels else 1
    width = np.minimum(space.upper - space.lower, 2.0 * np.pi)
    for r in range(int(rounds)):
        if deadline is not None and time.perf_counter() > deadline:
            break
        step = 0.3 * (0.1 ** (r / max(int(rounds) - 1, 1)))
        C = Q[:, None, :] + step * (width / (2.0 * np.pi)) * rng.standard_normal(
            (M, int(proposals), n)
        )
        C = space.wrap(C.reshape(-1, n))
        flat = np.full(C.shape[0], -np.inf)
        step_chunk = _chunk(mech, levels)
        for i in range(0, C.shape[0], step_chunk):
            if deadline is not None and time.perf_counter() > deadline:
                break  # the rest keep -inf (never accepted)
            wc = worst_case(mech, C[i : i + step_chunk], max_failures=K)
            part = objective.screen_merit(wc, levels, tolerance)
            if floor is not None and floor.active:
                part = np.where(floor.satisfied(wc.manipulability, wc.sigma_min), part, -np.inf)
            flat[i : i + step_chunk] = part
        vc = flat.reshape(M, int(proposals))
        j = np.argmax(vc, axis=1)
        best = vc[np.arange(M), j]
        better = best > v
        Q[better] = C.reshape(M, int(proposals), n)[np.arange(M), j][better]
        v[better] = best[better]
    return Q, v


def _join(a: Screen, b: Screen) -> Screen:
    """Two screens as one (the first one's rows first)."""
    return Screen(
        q=np.vstack([a.q, b.q]), merit=np.concatenate([a.merit, b.merit]),
        manipulability=np.concatenate([a.manipulability, b.manipulability]),
        sigma_min=np.concatenate([a.sigma_min, b.sigma_min]),
        singular=np.concatenate([a.singular, b.singular]),
        max_rho1=np.maximum(a.max_rho1, b.max_rho1), seconds=a.seconds + b.seconds,
    )


class ScreenedStarts:
    """The start configurations of a screened search, produced lazily in two stages.

    The first stage (half the sample) is screened on construction, so that the default
    dexterity floor (from its median w(J)) is known; ``floor_of(screen)`` returns it.
    Iterating yields the best climbed configuration of stage 1, then ``head`` (the
    nominal configuration and any extra starts), stage 1's next climbed ones up to
    :data:`STAGE1_STARTS`, then (screened only when reached) stage 2's climbed ones, the
    rest of stage 1's and the rest of the pool in merit order; at most ``count`` in all,
    skipping any start within :data:`DISTINCT` of an earlier one (climbed configurations
    often end on the same point).
    """

    def __init__(
        self,
        mech: Mechanism,
        space: JointBox,
        total: int,
        seed: int,
        levels: tuple[int, ...],
        objective: Objective,
        floor_of: Callable[[Screen], DexterityFloor],
        count: int,
        deadline: float | None = None,
        tolerance: float = LEVEL_TOL,
    ):
        """Screen stage 1 and climb its best configurations."""
        self.mech, self.space, self.seed = mech, space, int(seed)
        self.levels, self.objective, self.deadline = levels, objective, deadline
        self.tolerance = float(tolerance)
        self.count = int(count)
        self.first = max(1, int(total) // 2)
        self.rest = int(total) - self.first
        self.screen = screen(mech, space, self.first, seed, levels, objective, deadline=deadline,
                             tolerance=self.tolerance)
        self.floor = floor_of(self.screen)
        self.head: list[np.ndarray] = []
        self.used: set[int] = set()
        self.stage1 = self._climbed(CLIMB_TOP[0], CLIMB_ROUNDS[0], 0)

    def _climbed(self, top: int, rounds: int, stage: int) -> np.ndarray:
        ranked = [i for i in self.screen.ranked(self.floor) if i not in self.used][:top]
        self.used.update(ranked)
        idx = np.array(ranked, dtype=int)
        if idx.size == 0:
            return np.zeros((0, self.mech.n))
        q, merit = climb(self.mech, self.space, self.screen.q[idx], self.screen.merit[idx],
                         self.seed, self.levels, self.objective, self.floor,
                         rounds=rounds, deadline=self.deadline, stage=stage,
                         tolerance=self.tolerance)
        return q[np.argsort(-merit, kind="stable")]

    def __len__(self) -> int:
        """The number of starts that will be yielded at most."""
        return self.count

    def __iter__(self) -> Iterator[np.ndarray]:
        """Start configurations in order (see the class docstring)."""
        given = 0

        seen: list[np.ndarray] = []

        def distinct(q: np.ndarray) -> bool:
            if not seen:
                return True
            d = np.abs(self.space.difference(np.asarray(seen), q))
            return bool(np.min(np.max(d, axis=1)) > DISTINCT)

        def more(rows: Any) -> Iterator[np.ndarray]:
            nonlocal given
            for q in rows:
                if given >= self.count:
                    return
                q = np.asarray(q, dtype=float)
                if not distinct(q):
                    continue
                seen.append(q)
                given += 1
                yield q

        yield from more(self.stage1[:1])
        yield from more(self.head)
        yield from more(self.stage1[1:STAGE1_STARTS])
        if given >= self.count:
            return
        if self.rest > 0:
            second = screen(self.mech, self.space, self.rest, self.seed, self.levels,
                            self.objective, deadline=self.deadline, start=self.first,
                            tolerance=self.tolerance)
            self.screen = _join(self.screen, second)
        self.used.clear()  # stage 2 climbs the best of the whole sample, longer
        yield from more(self._climbed(CLIMB_TOP[1], CLIMB_ROUNDS[1], 1))
        yield from more(self.stage1[STAGE1_STARTS:])
        remaining = [i for i in self.screen.ranked(self.floor) if i not in self.used]
        yield from more(self.screen.q[remaining])
