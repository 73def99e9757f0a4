"""The work estimate of a ranking: candidates x (samples x a measured configuration + dedupe).

Counted before any candidate is generated (:func:`~.candidates.check_candidate_count`):
with ``dedupe`` the sign patterns of an order are one robot, so at most the order count is
measured; the equivalence keys of every generated candidate are computed either way.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from fault_tolerance.engine.budget import Estimate, pilot_cost
from fault_tolerance.ranking.candidates import make_candidates, order_count
from fault_tolerance.ranking.settings import RankSettings
from fault_tolerance.ranking.task import RankPlan

#: Orders whose dedupe keys the estimate times.
KEY_PILOT = 32


def pilot_plan(jacobian: np.ndarray, samples: int, sample_block: int, max_failures: int,
               tip_length: float) -> RankPlan:
    """A rank plan of one candidate (the source's own order) and ``samples`` samples."""
    n = jacobian.shape[1]
    return RankPlan.of(jacobian, np.arange(n)[None], np.ones((1, n)), samples=samples,
                       sample_block=sample_block, seed=0, max_failures=max_failures,
                       tip_length=tip_length)


def _run_pilot(task: Callable[[RankPlan, int], Any], plan: RankPlan) -> None:
    for chunk in range(plan.sample_blocks):
        task(plan, chunk)


def rank_estimate(task: Callable[[RankPlan, int], Any], jacobian: np.ndarray,
                  settings: RankSettings, sample_block: int) -> Estimate:
    """The estimated work of ranking ``jacobian``'s candidates, in candidates.

    Args:
        task: the rank task, ``task(plan, chunk)`` (timed on one candidate).
        jacobian: (6, n) the cleaned line Jacobian.
        settings: the ranking's orders, signs, dedupe, samples, K and tip length.
        sample_block: samples per task.

    Returns:
        count = the candidates measured (at most), cost = CPU seconds per candidate.
    """
    n = jacobian.shape[1]
    count = order_count(n, settings.orders)
    generated = count * (2 ** (n - 1) if settings.signs else 1)
    measured = count if settings.dedupe else generated
    samples, K = settings.samples, settings.max_failures
    per_config = pilot_cost(
        lambda size: _run_pilot(task, pilot_plan(jacobian, size, sample_block, K,
                                                 settings.tip_length)),
        samples, group=samples)
    per_key = 0.0
    if settings.dedupe:
        rng = np.random.default_rng(0)
        pilot = np.array([rng.permutation(n) for _ in range(KEY_PILOT)])
        per_key = pilot_cost(lambda size: make_candidates(jacobian, pilot[:size]),
                             KEY_PILOT, sizes=(KEY_PILOT // 4, KEY_PILOT))
    return Estimate(measured, samples * per_config + per_key * generated / measured,
                    "candidates")


__all__ = ["KEY_PILOT", "pilot_plan", "rank_estimate"]
