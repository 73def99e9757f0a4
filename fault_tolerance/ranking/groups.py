"""Reversed pairs rank together: no sampling noise decides between two identical robots.

A candidate and its reversed arm (:func:`~fault_tolerance.ranking.candidates.reversed_twins`)
have the same distributions of w(J) and of every rho, so under a measure built from them
(``pre_w``, ``post_w``, ``rho<f>``, ``singular_fraction``) their two values are two estimates
of one number: the pair is ranked as one group, by the mean of its two values, its members
next to each other with one rank. Under a sigma_min measure (``pre_smin``, ``post_smin``),
which depends on where the tip is, the two are different robots and rank on their own.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ranking_of", "twin_invariant"]


def twin_invariant(measure: str) -> bool:
    """True for a measure with the same distribution on a candidate and its reversed arm."""
    return "smin" not in measure


def ranking_of(score: np.ndarray, twins: np.ndarray | None, grouped: bool
               ) -> tuple[np.ndarray, np.ndarray]:
    """(ranking, ranks): candidate indices best first, and each candidate's 1-based rank.

    Without grouping the ranking sorts ``score`` descending (NaN last, ties by index) and
    ranks are 1..C. With ``grouped`` (and ``twins``), each reversed pair is one group scored
    by the mean of its two values (a lone candidate by its own), groups sorted the same way,
    members in index order, both members sharing the group's rank.
    """
    score = np.nan_to_num(np.asarray(score, dtype=float), nan=-np.inf)
    C = score.size
    if not grouped or twins is None:
        ranking = np.lexsort((np.arange(C), -score))
        ranks = np.empty(C, dtype=np.int64)
        ranks[ranking] = np.arange(1, C + 1)
        return ranking, ranks
    twins = np.asarray(twins, dtype=np.int64)
    lead = np.where(twins >= 0, np.minimum(np.arange(C), twins), np.arange(C))
    with np.errstate(invalid="ignore"):
        pair = np.where(twins >= 0, 0.5 * (score + score[np.maximum(twins, 0)]), score)
    heads = np.flatnonzero(lead == np.arange(C))
    order = heads[np.lexsort((heads, -pair[heads]))]
    ordered: list[int] = []
    ranks = np.empty(C, dtype=np.int64)
    for r, h in enumerate(order, start=1):
        members = sorted({int(h), int(twins[h])} - {-1}) if twins[h] >= 0 else [int(h)]
        ordered.extend(members)
        ranks[members] = r
    return np.array(ordered, dtype=np.int64), ranks
