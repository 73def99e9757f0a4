"""How likely the seeds missed a component: the rules for more seeds, and the estimates.

Every component is found by inverse kinematics from seeds; a component on which no seed's
solution lands is not found, and no seed count certifies that none was. What the found
components say, treating the seeds as independent draws and each component's share of the
solutions as its basin:

- a component whose basin were as large as the average found one, 1/(c + 1) of the
  solutions with c components found, escapes all N regular solutions with probability
  (c / (c + 1))^N;
- one as small as the smallest found one (k of the N solutions) with (1 - k / N)^N, about
  exp(-k).

A target whose estimates are too large gets another round of seeds (:func:`thin`); a result
reports both (:func:`miss_probabilities`) so that a user can judge the count and ask for more
seeds. They are estimates under that model, not bounds: a basin much smaller than every found
one is not seen by either (a 7R target with components of 16, 16 and 27 solutions missed a
fourth holding 9 % of 2048 seeds' solutions).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

#: A target has too few seeds while fewer than this many of its solutions are regular (near
#: the workspace boundary few seeds converge): it gets another round.
MIN_REGULAR = 16
#: ... or while one of its components holds fewer than this many of them: a component as
#: small as that one would be missed with probability about exp(-MIN_PER_COMPONENT) (1e-3;
#: a component that one seed found: 0.37).
MIN_PER_COMPONENT = 7
#: ... or while a component as large as the average found one would be missed with a
#: probability above this: with 8 components, as most Panda, xArm7 and iiwa14 pose targets
#: have, 118 regular solutions (:func:`covering`).
MISS_PROBABILITY = 1e-6


def covering(components: int) -> int:
    """Regular solutions that a target with ``components`` found needs (:data:`MISS_PROBABILITY`).

    The smallest N with (c / (c + 1))^N <= MISS_PROBABILITY, at least :data:`MIN_REGULAR`.
    """
    if components < 1:
        return MIN_REGULAR
    need = math.log(MISS_PROBABILITY) / math.log(components / (components + 1))
    return max(MIN_REGULAR, math.ceil(need - 1e-9))


def thin(counts: Sequence[int], regular: int) -> bool:
    """True for a target whose solutions may have missed a component: another round.

    ``regular``: its regular solutions, ``counts`` of them on each of its components: fewer
    than :func:`covering` of them, or a component holding fewer than
    :data:`MIN_PER_COMPONENT`. Never for a target without a regular solution (unreachable,
    or singular).
    """
    return regular > 0 and (regular < covering(len(counts))
                            or min(counts, default=MIN_PER_COMPONENT) < MIN_PER_COMPONENT)


def miss_probabilities(counts: Sequence[int]) -> tuple[float, float]:
    """(average, smallest): how likely a component like the found ones escaped every seed.

    ``counts``: the regular solutions on each found component (N in all, c components).
    ``average``: (c / (c + 1))^N, a component whose basin were as large as the average
    found one; ``smallest``: (1 - k / N)^N, one as small as the smallest found one (k
    solutions; 0 with one component). (1.0, 1.0) without a component.
    """
    total, c = int(sum(counts)), len(counts)
    if c == 0 or total == 0:
        return 1.0, 1.0
    average = (c / (c + 1)) ** total
    smallest = (1.0 - min(counts) / total) ** total
    return float(average), float(smallest)


__all__ = ["MIN_PER_COMPONENT", "MIN_REGULAR", "MISS_PROBABILITY", "covering",
           "miss_probabilities", "thin"]
