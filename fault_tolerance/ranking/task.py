"""One task of ``rank``: a candidate block on a sample block (:class:`RankPlan`, :func:`rank_task`).

A task realizes its candidates as DH arms (:func:`fault_tolerance.design.dh_tables`, all of the
block at once), evaluates them as one batched chain with the placements of their Pinocchio
models (:class:`~.arms.ArmBatch`), checks the design point (sample block 0 only), draws its
sample block from (seed, block) alone with the map's sampler, runs the kernel and returns a
:class:`~.measures.Partial` per candidate.
"""

from __future__ import annotations

import math
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.core.analysis import null_spaces_batch, rho_from_null_space
from fault_tolerance.core.subsets import failable_rows, subsets
from fault_tolerance.design.realize import DHTables, dh_tables
from fault_tolerance.ranking.arms import ArmBatch
from fault_tolerance.ranking.measures import (
    keep_count,
    quantity_names,
    reduce_block,
    sample_quantities,
)
from fault_tolerance.sampling.box import revolute_box
from fault_tolerance.sampling.points import chunk_configurations

__all__ = ["EVAL_CONFIGURATIONS", "TASK_CONFIGURATIONS", "RankPlan", "rank_task"]

#: Target configurations per task (candidate block size x sample block size).
TASK_CONFIGURATIONS = 2**14
#: Configurations evaluated at once inside a task (arms x samples; per-configuration values
#: do not depend on it); larger blocks are slower (memory traffic: benchmarks/README.md).
EVAL_CONFIGURATIONS = 2**12


@dataclass(frozen=True, eq=False)
class RankPlan:
    """Everything a rank task needs besides its index (plain arrays and numbers, picklable).

    Attributes:
        jacobian: (6, n) the line Jacobian.
        orders, signs: (C, n) int8 column orders and signs of the candidates.
        tip_length: the arms' tip offset.
        samples: samples per candidate.
        sample_block: samples per task (the map's chunk size, so samples match a map).
        candidate_block: candidates per task.
        seed: the seed of the samples.
        max_failures: K.
        token: names this run's candidate blocks in the arms cache (None: not cached).
        cannot_fail: the 0-based columns of J whose joints cannot fail (the same joints in
            every candidate, at the arm position of that column in its order, and named
            ``joint<c + 1>`` in every DH table; see docs/rank.md).
        compiled: the samples go through the compiled kernel (decided once for the whole
            run, by its C x S configurations: :func:`fault_tolerance.batch.compiled.
            compiled_for`), so every task and worker computes the same bits.
    """

    jacobian: np.ndarray
    orders: np.ndarray
    signs: np.ndarray
    tip_length: float
    samples: int
    sample_block: int
    candidate_block: int
    seed: int
    max_failures: int
    token: str | None = None
    cannot_fail: tuple[int, ...] = ()
    compiled: bool = False

    @classmethod
    def of(cls, jacobian: np.ndarray, orders: np.ndarray, signs: np.ndarray, *, samples: int,
           sample_block: int, seed: int, max_failures: int, tip_length: float = 0.0,
           parallelism: int = 1, candidate_block: int | None = None,
           cannot_fail: tuple[int, ...] = ()) -> RankPlan:
        """The plan of C candidates, with a fresh token for the arms cache.

        Sample blocks of ``min(sample_block, samples)``; candidate blocks of about
        :data:`TASK_CONFIGURATIONS` configurations per task, at least four tasks per worker
        (``parallelism``) when the candidates allow (the block size does not change results).
        """
        C, S = len(orders), int(samples)
        B = max(1, min(int(sample_block), S))
        if candidate_block is None:
            candidate_block = max(1, min(TASK_CONFIGURATIONS // B,
                                         math.ceil(C / (4 * int(parallelism)))))
        return cls(jacobian=jacobian, orders=np.asarray(orders).astype(np.int8),
                   signs=np.asarray(signs).astype(np.int8), tip_length=float(tip_length),
                   samples=S, sample_block=B, candidate_block=int(candidate_block),
                   seed=int(seed), max_failures=int(max_failures), token=uuid.uuid4().hex,
                   cannot_fail=tuple(int(i) for i in cannot_fail),
                   compiled=compiled.compiled_for(C * S, int(max_failures), jacobian.shape[0],
                                                  tuple(cannot_fail)))

    @property
    def candidates(self) -> int:
        """C, the candidates."""
        return int(self.orders.shape[0])

    @property
    def sample_blocks(self) -> int:
        """Sample blocks per candidate."""
        return math.ceil(self.samples / self.sample_block)

    @property
    def candidate_blocks(self) -> int:
        """Candidate blocks."""
        return math.ceil(self.candidates / self.candidate_block)

    @property
    def keep(self) -> int:
        """The k smallest values kept per quantity for the exact quantiles."""
        return keep_count(self.samples)

    def block_size(self, cb: int) -> int:
        """Candidates in candidate block ``cb``."""
        return min(self.candidate_block, self.candidates - cb * self.candidate_block)


def _design_check(
    arms: ArmBatch, tables: DHTables, J: np.ndarray, signs: np.ndarray, max_failures: int,
    cannot_fail: tuple[int, ...] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """Worst rho per f of each arm at q = 0 and max |rho_arm - rho_J| over all subsets.

    Returns:
        (worst (C, K), error (C,)): the arms' worst rho per f = 1..K (over the subsets
        without a joint realizing a column of ``cannot_fail``) and, per arm, the largest
        difference from rho
        of the designed columns in the arm's order (signs applied) over every subset of
        f <= K joints.
    """
    n = J.shape[1]
    J_arm = arms.jacobians(np.zeros((1, n)))[:, 0]
    J_des = np.take_along_axis((J[None] * signs[:, None, :]), tables.orders[:, None, :], axis=2)
    N_arm, N_des = null_spaces_batch(J_arm), null_spaces_batch(J_des)
    worst = np.empty((len(arms), max_failures))
    err = np.zeros(len(arms))
    for f in range(1, max_failures + 1):
        r_arm = rho_from_null_space(N_arm, f)
        err = np.maximum(err, np.max(np.abs(r_arm - rho_from_null_space(N_des, f)), axis=1))
        if not cannot_fail:
            worst[:, f - 1] = np.min(r_arm, axis=1)
            continue
        for i, positions in enumerate(_arm_positions(tables.orders, cannot_fail)):
            rows = failable_rows(subsets(n, f), positions)
            worst[i, f - 1] = np.min(r_arm[i] if rows is None else r_arm[i, rows])
    return worst, err


def _arm_positions(orders: np.ndarray, columns: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Per arm, the sorted 0-based arm positions of the joints realizing ``columns``."""
    inverse = np.argsort(orders, axis=1)  # inverse[i, c]: the position of column c
    return [tuple(sorted(int(inverse[i, c]) for c in columns)) for i in range(len(orders))]


#: (key, (tables, arms)) of the last candidate block realized in this process: the sample
#: blocks of a candidate block are consecutive tasks, so in process each block is realized
#: once. One tuple, replaced whole (safe when tasks run in threads).
_LAST_BLOCK: list[Any] = [None]


def _block_arms(plan: RankPlan, cb: int, lo: int, hi: int, signs: np.ndarray):
    """The DH tables and :class:`~.arms.ArmBatch` of candidates lo..hi (cached by block)."""
    key = (plan.token, cb)  # a plan without a token is not cached
    entry = _LAST_BLOCK[0]
    if entry is None or entry[0] != key or key[0] is None:
        tables = dh_tables(plan.jacobian, plan.orders[lo:hi], signs=signs,
                           tip_length=plan.tip_length)
        entry = (key, (tables, ArmBatch.from_tables(tables)))
        _LAST_BLOCK[0] = entry
    return entry[1]


def _evaluate(arms: ArmBatch, qs: np.ndarray, K: int, cannot_fail: tuple[int, ...] = (),
              fast: bool = False, orders: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(values (C, B, Q), singular (C, B)) of every arm at every sample, in cache-sized steps.

    ``cannot_fail``: columns of J (the arms' ``orders`` say which joint realizes each); with
    it, each arm's Jacobian columns are put in column order first (every measure is a
    function of the set of columns), so the same columns are left out of every arm.
    """
    C, B = len(arms), qs.shape[0]
    if cannot_fail and orders is None:
        raise ValueError("cannot_fail names columns of J: give the arms' orders")
    values = np.empty((C, B, len(quantity_names(K))))
    singular = np.empty((C, B), dtype=bool)
    step = max(1, EVAL_CONFIGURATIONS // B)  # arms per evaluation, to stay in cache
    for a in range(0, C, step):
        Js = arms[a : a + step].jacobians(qs)
        if cannot_fail:  # arm position k realizes column order[k]: back to column order
            assert orders is not None
            inverse = np.argsort(orders[a : a + step], axis=1)
            Js = np.take_along_axis(Js, inverse[:, None, None, :], axis=3)
        v, s = sample_quantities(Js.reshape(-1, *Js.shape[2:]), K, cannot_fail, compiled=fast)
        values[a : a + step] = v.reshape(-1, B, v.shape[1])
        singular[a : a + step] = s.reshape(-1, B)
    return values, singular


def rank_task(plan: RankPlan, chunk: int) -> tuple[Any, np.ndarray | None, np.ndarray | None]:
    """One task: candidate block and sample block ``divmod(chunk, plan.sample_blocks)``.

    The block's candidates are realized together (:func:`fault_tolerance.design.dh_tables`) and
    evaluated as one batched chain (:class:`~.arms.ArmBatch`, the placements of their
    Pinocchio models); each candidate's values depend only on its own arm and the samples,
    not on the block it is in.

    Args:
        plan: the :class:`RankPlan`.
        chunk: the task index.

    Returns:
        (partial, design_rho, design_error): the :class:`~.measures.Partial` of the block's
        candidates; design-point worst rho (Cb, K) and errors (Cb,) on sample block 0,
        None on the others.
    """
    cb, sb = divmod(int(chunk), plan.sample_blocks)
    lo = cb * plan.candidate_block
    hi = min(lo + plan.candidate_block, plan.candidates)
    box = revolute_box(plan.orders.shape[1])
    qs = chunk_configurations(box.lower, box.upper, plan.seed, sb, plan.sample_block,
                              plan.samples)
    signs = plan.signs[lo:hi].astype(float)
    tables, arms = _block_arms(plan, cb, lo, hi, signs)
    values, singular = _evaluate(arms, qs, plan.max_failures, plan.cannot_fail, plan.compiled,
                                 orders=tables.orders)
    part = reduce_block(values, singular, plan.keep)
    if sb == 0:
        d_rho, d_err = _design_check(arms, tables, plan.jacobian, signs, plan.max_failures,
                                     plan.cannot_fail)
        return part, d_rho, d_err
    return part, None, None
