"""A derivative-free local search for objectives with ridges: a pattern search.

The FTW area is piecewise smooth in the artificial limits: where the part of the boundary
that one joint bounds meets another's, the gradient jumps (Bader and Maciejewski 2020),
and an optimum typically sits on such a ridge (for the equal-link planar 3R, joints 2
and 3 bound the FTW's annulus equally there). Coordinate searches (Powell) and
Nelder-Mead stall on a ridge that runs along a diagonal; this search polls the
coordinate directions and every pairwise diagonal (e_i +- e_j) / sqrt 2, moves to the
first improvement (trying the last successful direction first, doubling the step while
it keeps improving) and halves the step when no direction improves.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import numpy as np


def poll_directions(n: int, diagonals: bool = True) -> np.ndarray:
    """(D, n) unit directions: +- e_i, then (+- e_i +- e_j) / sqrt 2 for i < j."""
    out = [s * e for e in np.eye(n) for s in (1.0, -1.0)]
    if diagonals:
        for i, j in itertools.combinations(range(n), 2):
            for si, sj in itertools.product((1.0, -1.0), repeat=2):
                d = np.zeros(n)
                d[i], d[j] = si, sj
                out.append(d / np.sqrt(2.0))
    return np.array(out)


def pattern_search(
    f: Callable[[np.ndarray], float], x0: np.ndarray, step: float, tol: float,
    max_evaluations: int = 5000, diagonals: bool = True,
) -> tuple[np.ndarray, float, int]:
    """Minimize ``f`` from ``x0``: (x, f(x), evaluations).

    Args:
        f: the objective (to minimize).
        x0: (n,) the start.
        step: the first poll step.
        tol: stop when the step falls below this.
        max_evaluations: stop after this many evaluations.
        diagonals: poll the pairwise diagonals too.
    """
    D = poll_directions(len(x0), diagonals)
    x = np.array(x0, dtype=float)
    fx, count, last = float(f(x)), 1, 0
    while step > tol and count < max_evaluations:
        order = np.r_[last, np.delete(np.arange(len(D)), last)]
        moved = False
        for k in order:
            y = x + step * D[k]
            fy = float(f(y))
            count += 1
            if fy < fx - 1e-13:
                x, fx, last, moved = y, fy, int(k), True
                while count < max_evaluations:  # keep going while it improves
                    y = x + 2.0 * step * D[k]
                    fy = float(f(y))
                    count += 1
                    if fy >= fx - 1e-13:
                        break
                    x, fx, step = y, fy, 2.0 * step
                break
        if not moved:
            step *= 0.5
    return x, fx, count


__all__ = ["pattern_search", "poll_directions"]
