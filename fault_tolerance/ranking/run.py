"""``ft.rank``: the candidate robots of one optimal Jacobian, measured on the map engine.

:func:`rank` is the keyword API; :func:`run_rank` resolves the source and the candidates,
plans the work (:class:`~.task.RankPlan`: a grid of tasks (candidate block, sample block)),
executes :func:`~.task.rank_task` on the engine, reduces the partials of each candidate in
sample-block order (:class:`RankReduction`) and assembles the
:class:`~.result.RankResult`, so the result is the same for any number of workers and any
backend (the candidate block size only groups work).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.validate import check_max_failures
from fault_tolerance.engine.budget import check_work
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError
from fault_tolerance.ranking.candidates import (
    CandidateSet,
    check_candidate_count,
    make_candidates,
)
from fault_tolerance.ranking.estimate import rank_estimate
from fault_tolerance.ranking.groups import ranking_of, twin_invariant
from fault_tolerance.ranking.measures import finalize, measure_names, merge
from fault_tolerance.ranking.pareto import pareto_front
from fault_tolerance.ranking.result import RankResult
from fault_tolerance.ranking.settings import DEFAULT_PARETO, DEFAULT_SCORE, RankSettings
from fault_tolerance.ranking.source import RankSource, resolve_source
from fault_tolerance.ranking.task import RankPlan, rank_task
from fault_tolerance.sampling.points import CHUNK_SIZE, chunk_size_of

__all__ = ["DEFAULT_PARETO", "DEFAULT_SCORE", "RankReduction", "rank", "rank_task", "run_rank"]


def check_block(value: Any, parameter: str) -> int:
    """A block size (samples or candidates per task): a whole number >= 1, as an int.

    Raises:
        InputError: anything else (bools and fractions included), naming ``parameter``.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or value < 1:
        raise InputError(f"{parameter} must be a whole number >= 1 (per task; it does not "
                         f"have to divide the total), got {value!r}", parameter=parameter)
    return int(value)


def rank(
    source: Any,
    *,
    orders: Any = "all",
    signs: bool = False,
    samples: int = 2000,
    max_failures: int = 1,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    dedupe: bool = True,
    tip_length: float = 0.0,
    score: str = DEFAULT_SCORE,
    pareto: tuple[str, str] = DEFAULT_PARETO,
    sample_block: int = CHUNK_SIZE,
    candidate_block: int | None = None,
    progress: Progress | None = None,
    time_limit: float | None = None,
    max_work: float | None = None,
    exclude_failures: Any = (),
) -> RankResult:
    """Rank the robots that realize the column orders of one optimal Jacobian.

    The keyword layer of :func:`run_rank`: the arguments become its option values.

    Args:
        source: the Jacobian (see :func:`~.source.resolve_source`: an array, a design, an int
            n, a design JSON path, a Jacobian CSV, a built-in name or a serial arm).
        orders: ``"all"`` (n! orders), a number of seeded random orders (identity first),
            or an explicit (C, n) array of 0-based column orders.
        signs: also the column sign patterns (provably equivalent; removed by ``dedupe``).
        samples: joint-space samples per candidate (scrambled Sobol in [-pi, pi]^n, the same
            for every candidate and the same as a map with this seed).
        max_failures: K, the worst-case rho levels measured (f = 1..K).
        seed: the seed of the samples, of the random orders and of an int source's design.
        workers: run on a local Dask cluster with this many worker processes.
        scheduler: address of an existing Dask scheduler.
        dedupe: remove candidates provably equivalent to an earlier one.
        tip_length: tip offset along the last axis of every realized arm (length unit).
        score: the measure the ranking sorts by (descending).
        pareto: the two measures of the Pareto front (maximized): a pair, or one string
            ``"a,b"``.
        sample_block: samples per task, a whole number >= 1 (the map's chunk size, so
            samples match a map; at most ``samples`` is used).
        candidate_block: candidates per task, a whole number >= 1 (default from the sample
            block size; does not change the result).
        progress: called as ``progress(configurations_done, configurations,
            unit="configurations", candidates=candidates_done)`` after each task
            (:mod:`fault_tolerance.engine.progress`; configurations = candidates x samples).
        time_limit: seconds; no new candidate block is started then, and the result holds
            the candidates measured so far (the first ones, same indices; ``timed_out``).
        max_work: CPU seconds of estimated work allowed without a time limit (default
            :data:`~fault_tolerance.engine.budget.MAX_WORK`; see :mod:`.estimate`).
        exclude_failures: the joints that cannot fail, ``joint1`` .. ``joint<n>``: jointC
            is the joint turning about column C of the Jacobian, in every candidate (the
            name it has in the candidate's DH table, :meth:`~.result.RankResult.table`).

    Returns:
        A :class:`~.result.RankResult`.

    Raises:
        InputError: bad arguments (unknown measure, samples < 1, K > n - 6, ...).
        ProblemTooLarge: too many candidates, or the estimated work is above ``max_work``
            (and no ``time_limit``).
    """
    settings = RankSettings(orders=orders, signs=signs, samples=samples,
                            max_failures=max_failures, seed=seed, dedupe=dedupe,
                            tip_length=tip_length, score=score, pareto=pareto,
                            exclude_failures=exclude_failures)
    block = min(check_block(sample_block, "sample_block"), settings.samples)
    engine = EngineOptions(workers, scheduler, block, time_limit, max_work)
    return run_rank(source, settings, engine=engine, candidate_block=candidate_block,
                    progress=progress)


def run_rank(source: Any, settings: RankSettings | None = None, *,
             engine: EngineOptions | None = None, candidate_block: int | None = None,
             progress: Progress | None = None) -> RankResult:
    """The ranking of a source over option values (see :func:`rank` for each).

    ``engine.chunk_size`` is the sample block (samples per task).

    Raises:
        InputError: K > n - 6, or a source that is not an optimal line Jacobian.
    """
    settings = settings or RankSettings()
    engine = engine or EngineOptions()
    if candidate_block is not None:
        check_block(candidate_block, "candidate_block")
    report = check_progress(progress)
    K = settings.max_failures
    src = resolve_source(source, design_failures=K, seed=settings.seed)
    r = src.n - 6  # the candidates are line Jacobians, m = 6
    check_max_failures(K, src.n, most=r, most_why=f"n - m = {r}: more failures leave every "
                       "candidate rho = 0")
    check_candidate_count(src.n, settings.orders, settings.signs)  # counted, not generated
    if engine.time_limit is None:
        estimate = rank_estimate(rank_task, src.jacobian, settings, engine.chunk_size)
        check_work(estimate, engine.max_work, parameter="orders", also="fewer samples",
                   what=f"ranking {estimate.count:,} candidates x {settings.samples:,} samples")
    cannot_fail = settings.cannot_fail(src.n)
    cands = make_candidates(src.jacobian, settings.orders, signs=settings.signs,
                            seed=settings.seed, dedupe=settings.dedupe)
    plan = RankPlan.of(src.jacobian, cands.orders, cands.signs, samples=settings.samples,
                       sample_block=engine.chunk_size, seed=settings.seed, max_failures=K,
                       tip_length=settings.tip_length, parallelism=engine.parallelism,
                       candidate_block=candidate_block, cannot_fail=cannot_fail)
    reduction = RankReduction(plan, report)
    engine.run(functools.partial(rank_task, plan),
               range(plan.candidate_blocks * plan.sample_blocks),
               progress=reduction.tick, consume=reduction.consume)
    if not reduction.measures:  # the time limit passed before the first candidate block
        raise InputError(
            f"the time limit (time_limit={engine.time_limit:g} s) ran out before the first "
            f"{plan.candidate_block} candidates were measured; give a longer one, or fewer "
            "samples", parameter="time_limit")
    return reduction.result(src, cands, settings)


@dataclass
class RankReduction:
    """The partials of each candidate merged in sample-block order, and the progress.

    Tasks are candidate-block major: a block's sample blocks arrive consecutively and are
    merged as they arrive (the same sums in the same order, the same k smallest), so only k
    values per quantity wait, not k per sample block.
    """

    plan: RankPlan
    report: Any
    measures: list[np.ndarray] = field(default_factory=list)
    design_rho: list[np.ndarray] = field(default_factory=list)
    design_error: list[np.ndarray] = field(default_factory=list)
    pending: Any = None
    blocks: int = 0
    configurations: int = 0
    candidates: int = 0
    finished: dict[int, int] = field(default_factory=dict)

    def consume(self, _pos: int, res: Any) -> None:
        """Merge one task's partial (called in task order)."""
        if self.blocks == 0:
            self.pending = res
        else:
            self.pending = (merge([self.pending[0], res[0]]), *self.pending[1:])
        self.blocks += 1
        if self.blocks == self.plan.sample_blocks:
            part, rho, err = self.pending
            self.measures.append(finalize(part))
            self.design_rho.append(rho)
            self.design_error.append(err)
            self.blocks = 0

    def tick(self, done: int, total: int, **info: Any) -> None:
        """Report the configurations and candidates of the finished chunk ``info["chunk"]``.

        ``done`` and ``total`` count chunks; configurations are reported instead.
        """
        chunk = info["chunk"]
        plan = self.plan
        cb, sb = divmod(chunk, plan.sample_blocks)
        size = plan.block_size(cb)
        self.configurations += size * chunk_size_of(sb, plan.sample_block, plan.samples)
        self.finished[cb] = self.finished.get(cb, 0) + 1
        if self.finished[cb] == plan.sample_blocks:
            self.candidates += size
            del self.finished[cb]
        self.report(self.configurations, plan.candidates * plan.samples,
                    unit="configurations", candidates=self.candidates)

    def result(self, src: RankSource, cands: CandidateSet, settings: RankSettings
               ) -> RankResult:
        """The :class:`~.result.RankResult`: measures, ranking by the score, Pareto front."""
        K, names = settings.max_failures, measure_names(settings.max_failures)
        M = np.concatenate(self.measures)
        C = len(M)  # all candidates, or the first ones the time limit left
        twins = None if cands.twins is None else \
            np.where(cands.twins[:C] < C, cands.twins[:C], -1)  # a twin past C was not measured
        cands = CandidateSet(cands.orders[:C], cands.signs[:C], cands.generated,
                             cands.duplicates[:C], twins)
        col = {nm: i for i, nm in enumerate(names)}
        grouped = twin_invariant(settings.score)
        ranking, ranks = ranking_of(M[:, col[settings.score]], cands.twins, grouped)
        x, y = settings.pareto
        return RankResult(
            source=src.name, jacobian=src.jacobian, orders=cands.orders, signs=cands.signs,
            measure_names=names, measures=M, design_rho=np.concatenate(self.design_rho),
            design_error=np.concatenate(self.design_error), score_name=settings.score,
            pareto_axes=(x, y), ranking=ranking,
            pareto=pareto_front(M[:, col[x]], M[:, col[y]]), duplicates=cands.duplicates,
            generated=cands.generated, samples=settings.samples, seed=int(settings.seed),
            max_failures=K, bounds=np.array([bound(src.n, src.n - 6, f) for f in range(1, K + 1)]),
            tip_length=float(settings.tip_length),
            requested=self.plan.candidates, timed_out=self.plan.candidates > C,
            twins=cands.twins, ranks=ranks, grouped=grouped,
            cannot_fail=tuple(f"joint{c + 1}" for c in settings.cannot_fail(src.n)),
            sample_block=int(self.plan.sample_block),
        )
