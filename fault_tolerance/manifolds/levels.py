"""Where along each component the robot is most fault tolerant: the best level per f.

The components carry the worst-case rho of every station for f = 1..F (the batch kernel,
run once over all stations), and for a traced curve (r = 1) which subset is the worst at
each: :func:`best_level` is the :class:`~fault_tolerance.manifolds.result.BestLevel` at the
station with the largest worst-case rho for f failures, the same quantity ``search --pose``
maximizes at one target. :func:`with_best_levels` (the sampled components, r >= 2) picks
those stations and runs the kernel once more, on the F stations of every component
together, for the worst-case subset there. The level's ``worst`` is the component's
stored value.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.subsets import subsets
from fault_tolerance.manifolds.result import BestLevel, SelfMotion
from fault_tolerance.manifolds.torus import inside_limits
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import engine_worst_case


def best_level(mech: Mechanism, f: int, worst: np.ndarray, points: np.ndarray,
               arc: np.ndarray, k: int, at: int, inside: bool) -> BestLevel:
    """The :class:`BestLevel` for f failures at station k of a component.

    ``worst`` (K, F) its stations' worst-case rho, ``points`` (K, n) and ``arc`` (K,) its
    stations, ``at`` the index of the worst f-subset at station k (in
    :func:`fault_tolerance.core.subsets.subsets` order; < 0: none), ``inside``: station k
    is inside the joint limits of the self-motion's runs.
    """
    joints = None if at < 0 else tuple(mech.joint_names[j] for j in subsets(mech.n, f)[at])
    return BestLevel(f=f, worst=float(worst[k, f - 1]), worst_joints=joints,
                     bound=bound(mech.n, mech.r, f), station=k, arc=float(arc[k]),
                     q=points[k].copy(), inside_limits=inside)


def with_best_levels(mech: Mechanism, motions: Sequence[SelfMotion], max_failures: int
                     ) -> tuple[SelfMotion, ...]:
    """``motions`` with each component's :attr:`~.Component.best_levels` for f = 1..F."""
    comps = [c for sm in motions for c in sm.components]
    owner = [sm for sm in motions for _ in sm.components]
    F = int(max_failures)
    rows = [(ci, f, c.best_station(f)) for ci, c in enumerate(comps) for f in range(1, F + 1)]
    if not rows:
        return tuple(motions)
    wc = engine_worst_case(mech, np.array([comps[ci].points[k] for ci, _, k in rows]),
                           max_failures=F)
    levels: list[list[BestLevel]] = [[] for _ in comps]
    for row, (ci, f, k) in enumerate(rows):
        c, sm = comps[ci], owner[ci]
        levels[ci].append(best_level(
            mech, f, c.worst, c.points, c.arc, k, int(wc.worst_subset[row, f - 1]),
            bool(inside_limits(c.points[k], sm.lower, sm.upper, sm.periodic).all())))
    out, ci = [], 0
    for sm in motions:
        new = []
        for c in sm.components:
            new.append(dataclasses.replace(c, best_levels=tuple(levels[ci])))
            ci += 1
        out.append(dataclasses.replace(sm, components=tuple(new)))
    return tuple(out)


__all__ = ["best_level", "with_best_levels"]
