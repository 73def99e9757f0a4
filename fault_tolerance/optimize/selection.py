"""The lexicographic choice with a tolerance, the one rule of every max-min result.

Among the candidates, keep those at or above the floor of the best value at level 0 (the
best minus the tolerance), among them those at or above the floor of their best at level 1,
and so on; at the last level the best one wins (the first on ties).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["better", "select"]

#: ``floor(level, best) -> value``: candidates at or above it at ``level`` stay.
Floor = Callable[[int, float], float]


def select(values: Sequence[Sequence[float]], floor: Floor) -> int:
    """The index of the lexicographically best row of ``values`` (K levels per row).

    Args:
        values: (M, K) level values, M >= 1 (NaN never wins).
        floor: the tolerance rule per level (e.g. ``lambda g, best: best - tol``).

    Returns:
        The index of the chosen row.
    """
    arr = np.asarray(values, dtype=float).reshape(len(values), -1)
    alive = np.arange(arr.shape[0])
    for g in range(arr.shape[1]):
        col = arr[alive, g]
        if np.all(np.isnan(col)):
            continue
        best = float(np.nanmax(col))
        if g == arr.shape[1] - 1:
            return int(alive[int(np.nanargmax(col))])
        alive = alive[col >= floor(g, best)]
    return int(alive[0])


def better(candidate: Sequence[float], incumbent: Sequence[float] | None, floor: Floor) -> bool:
    """True when ``candidate`` would be chosen over ``incumbent`` (None: always)."""
    if incumbent is None:
        return True
    return tuple(candidate) != tuple(incumbent) and select([incumbent, candidate], floor) == 1
