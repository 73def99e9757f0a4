"""Neighbour seeding of a grid's r >= 2 optima: each target restarted from its neighbours'.

Neighbouring cells have nearby self-motion manifolds, so a neighbour's optimum, moved onto
a cell's target by inverse kinematics, is a start near the same peak. After a grid's (or
an adaptive level's) targets are optimized, every target whose neighbour (a cell among the
3^d - 1 around it on the lattice, the same roll about a tool axis) is better by more than
:data:`SEED_TOL` is polished again from those neighbours' optimal configurations
(:func:`~.optimum.seeded_targets`), and kept where it improves; the next round restarts from
the targets that improved, until none does or :data:`SEED_ROUNDS` rounds are done. Values
only rise (a max over more starts). Each round is a set of tasks carrying their starts
(:class:`~.chunk.OptimalPlan` ``starts``), run on the engine like the grid's, so the result is
the same in process and on Dask workers.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fault_tolerance.mapping.optimal.lattice import cell_lookup
from fault_tolerance.mapping.optimal.optimum import TargetOptima

__all__ = ["SEED_NEIGHBOURS", "SEED_ROUNDS", "SEED_TOL", "neighbour_starts", "neighbour_table",
           "seed_from_neighbours"]

#: Most rounds of neighbour seeding per grid.
SEED_ROUNDS = 8
#: Most neighbours a target is seeded from per round (the best ones).
SEED_NEIGHBOURS = 4
#: A neighbour seeds a target only when better by more than this (and a seeded value is
#: kept only when it improves by more), so the rounds end.
SEED_TOL = 1e-9


def neighbour_table(index: np.ndarray) -> np.ndarray:
    """(V, 3^d - 1) the cell of each neighbour of each integer cell of ``index`` (-1: none)."""
    V, d = index.shape
    offs = np.stack(np.meshgrid(*[np.arange(-1, 2)] * d, indexing="ij"), -1).reshape(-1, d)
    offs = offs[np.any(offs != 0, axis=1)]
    find = cell_lookup(index)
    return np.stack([find(index + o) for o in offs], axis=1).reshape(V, len(offs))


def neighbour_starts(table: np.ndarray, per: int, value: np.ndarray, q: np.ndarray,
                     reach: np.ndarray, active: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(targets (R,), starts (R, S, n) NaN-padded) of the targets to seed.

    The reachable targets with a better ``active`` neighbour, and those neighbours'
    configurations (NaN where a neighbour is not one).

    Target c * per + j is roll j of cell c; its neighbours are roll j of the table's cells.
    """
    T = len(value)
    cell, roll = np.divmod(np.arange(T), per)
    nb = np.where(table[cell] >= 0, table[cell] * per + roll[:, None], -1)  # (T, S)
    mine = np.nan_to_num(value, nan=-np.inf)
    ok = (nb >= 0) & reach[:, None]
    i, j = np.nonzero(ok)
    worse = ~(active[nb[i, j]] & (mine[nb[i, j]] > mine[i] + SEED_TOL))
    ok[i[worse], j[worse]] = False
    rows = np.flatnonzero(ok.any(axis=1))
    score = np.where(ok[rows], mine[np.maximum(nb[rows], 0)], -np.inf)
    top = np.argsort(-score, axis=1, kind="stable")[:, :SEED_NEIGHBOURS]  # the best ones
    pick = nb[rows][np.arange(len(rows))[:, None], top]
    keep = np.take_along_axis(ok[rows], top, axis=1)
    starts = np.where(keep[:, :, None], q[np.maximum(pick, 0)], np.nan)
    return rows, starts


def seed_from_neighbours(run: Callable[[np.ndarray, np.ndarray], TargetOptima],
                         table: np.ndarray, per: int, value: np.ndarray, q: np.ndarray,
                         reach: np.ndarray, rounds: int = SEED_ROUNDS) -> int:
    """Neighbour seeding in place of ``value`` (T,) and ``q`` (T, n); the rounds run.

    ``run(targets, starts)`` polishes the targets from their starts (:func:`neighbour_starts`)
    and returns their :class:`~.optimum.TargetOptima` (a prefix of them if a time limit
    stopped it, and then no further round runs).
    """
    active = ~np.isnan(value)
    for done in range(rounds):
        rows, starts = neighbour_starts(table, per, value, q, reach, active)
        if not rows.size:
            return done
        got = run(rows, starts)
        k = len(got.value)
        better = got.value > np.nan_to_num(value[rows[:k]], nan=-np.inf) + SEED_TOL
        up = rows[:k][better]
        value[up], q[up] = got.value[better], got.q[better]
        active = np.zeros(len(value), bool)
        active[up] = True
        if k < len(rows):
            return done + 1
    return rounds
