"""Where along each component the robot is most fault tolerant: the best level per f.

The components carry the worst-case rho of every station for f = 1..F (the batch kernel,
run once over all stations), and for a traced curve (r = 1) which subset is the worst at
each. :func:`best_level` is the :class:`~fault_tolerance.manifolds.result.BestLevel` at
the station with the largest worst-case rho for f failures, the same quantity ``search
--pose`` maximizes at one target; :func:`curve_levels` gives a component's levels per f.
:func:`with_best_levels` (the sampled components, r >= 2, whose worst subsets the kernel
did not keep) runs the kernel once more, on the chosen stations of every component
together. The level's ``worst`` is the component's stored value.

Each component also has the same levels among its stations inside the joint limits
(``best_levels_within``): where a user can work. Where the best station is inside, the two
are the same level.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.subsets import subsets
from fault_tolerance.manifolds.result import BestLevel, SelfMotion, best_station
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


def curve_levels(mech: Mechanism, max_failures: int, worst: np.ndarray, points: np.ndarray,
                 arc: np.ndarray, subset: np.ndarray, inside: np.ndarray
                 ) -> tuple[tuple[BestLevel, ...], tuple[BestLevel, ...]]:
    """(best levels, best levels within the limits) for f = 1..F of one component.

    ``worst`` (K, F) and ``subset`` (K, F) its stations' worst-case rho and the index of
    their worst f-subset (the kernel's ``worst_subset``; read at the chosen stations only),
    ``points`` (K, n), ``arc`` (K,), ``inside`` (K,) the stations inside the joint limits.
    Within the limits: () where no station is inside them.
    """
    def level(f: int, k: int) -> BestLevel:
        return best_level(mech, f, worst, points, arc, k, int(subset[k, f - 1]),
                          bool(inside[k]))

    best = tuple(level(f, best_station(worst, f)) for f in range(1, int(max_failures) + 1))
    if not inside.any():
        return best, ()
    return best, tuple(lv if lv.inside_limits else level(lv.f, best_station(worst, lv.f, inside))
                       for lv in best)


def with_best_levels(mech: Mechanism, motions: Sequence[SelfMotion], max_failures: int
                     ) -> tuple[SelfMotion, ...]:
    """``motions`` with each component's best levels for f = 1..F, overall and within limits.

    :attr:`~.Component.best_levels` and :attr:`~.Component.best_levels_within` by
    :func:`curve_levels`, whose stations (the best overall and the best inside the limits,
    per f) are the only ones that need their worst subset: the kernel runs once, on those
    stations of every component together.
    """
    comps = [c for sm in motions for c in sm.components]
    owner = [sm for sm in motions for _ in sm.components]
    F = int(max_failures)
    inside = [np.asarray(inside_limits(c.points, sm.lower, sm.upper, sm.periodic).all(axis=1))
              for c, sm in zip(comps, owner)]
    rows = sorted({(ci, k) for ci, c in enumerate(comps) for f in range(1, F + 1)
                   for k in (best_station(c.worst, f), best_station(c.worst, f, inside[ci]))
                   if k >= 0})
    if not rows:
        return tuple(motions)
    wc = engine_worst_case(mech, np.array([comps[ci].points[k] for ci, k in rows]),
                           max_failures=F)
    subset = [np.full(c.worst.shape, -1, dtype=np.int64) for c in comps]
    for row, (ci, k) in enumerate(rows):
        subset[ci][k] = wc.worst_subset[row]
    out, ci = [], 0
    for sm in motions:
        new = []
        for c in sm.components:
            best, within = curve_levels(mech, F, c.worst, c.points, c.arc, subset[ci],
                                        inside[ci])
            new.append(dataclasses.replace(c, best_levels=best, best_levels_within=within))
            ci += 1
        out.append(dataclasses.replace(sm, components=tuple(new)))
    return tuple(out)


__all__ = ["best_level", "curve_levels", "with_best_levels"]
