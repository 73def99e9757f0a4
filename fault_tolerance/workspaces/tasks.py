"""The probability of task completion of a task set (docs/ftw.md): closed forms or the engine.

The model and R(S) are those of :mod:`fault_tolerance.workspaces.completion`; here they meet
the arm: the planar 3R's cosine bands, or Theta_i(x) from the manifold engine and, for two or
more locked joints, the sampled lock values of
:func:`fault_tolerance.workspaces.locked.set_fraction`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_max_failures
from fault_tolerance.errors import InputError
from fault_tolerance.failures.probabilities import check_probabilities
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.workspaces.completion import (
    closed_lock_fractions,
    failure_sets,
    range_lock_fraction,
)
from fault_tolerance.workspaces.flags import closed_form_flags, engine_theta, holds
from fault_tolerance.workspaces.limits import physical_limits
from fault_tolerance.workspaces.locked import set_fraction
from fault_tolerance.workspaces.planar3r import Arcs, Planar3R
from fault_tolerance.workspaces.result import TaskCompletion


def task_points(mech: Mechanism, tasks: Any) -> np.ndarray:
    """(P, k) task points of the mechanism's task (k = the task's position coordinates)."""
    from fault_tolerance.robot.task import TARGET_FORMS

    try:
        pts = np.atleast_2d(np.asarray(tasks, dtype=float))
    except (TypeError, ValueError):
        raise InputError("tasks must be numbers, one task point per row",
                         parameter="tasks") from None
    k = min(TARGET_FORMS[mech.task])
    if pts.ndim != 2 or pts.shape[1] != k or pts.shape[0] == 0 or \
            not np.all(np.isfinite(pts)):
        raise InputError(f"tasks of the {mech.task} task are rows of {k} finite numbers "
                         f"({TARGET_FORMS[mech.task][k]}), got {pts.shape[-1]} per row",
                         parameter="tasks")
    return pts


def completion_closed(arm: Planar3R, arcs: Arcs, points: np.ndarray, p: np.ndarray,
                      max_failures: int) -> tuple[float, list, np.ndarray, np.ndarray]:
    """(P(completion), terms, in FTW (P,), in W(A) (P,)) of a planar 3R (closed forms).

    Two or more locked joints leave the planar 3R a 1R or 0R arm: a set of lock values
    of measure zero reaches a planar point, so those terms are 0.
    """
    lower = arcs.start - np.asarray(arm.offsets)
    fl = closed_form_flags(arm, lower, lower + arcs.width, points)
    fractions = closed_lock_fractions(arm, arcs, points)
    terms = [(S, q, 1.0 if not S else float(fractions[S[0]]) if len(S) == 1 else 0.0)
             for S, q in failure_sets(p, max_failures)]
    ok = bool(fl.pre.all())
    return (sum(q * r for _, q, r in terms) if ok else 0.0), terms, fl.inside, fl.pre


def check_failure_count(max_failures: Any, n: int) -> int:
    """K = ``max_failures`` of the FTW and its probability of task completion, in [0, n].

    The K check of every entry point, from 0 (the intact arm: the probability that no
    joint fails) where the others start at 1; 2.0 is taken as 2 as they take it.

    Raises:
        InputError: not a whole number in [0, n].
    """
    return check_max_failures(max_failures, n, least=0,
                              least_why="0: no joint fails, the intact arm alone")


def completion(mech: Mechanism, arm: Planar3R | None, limits: np.ndarray, points: np.ndarray,
               probabilities: Any, max_failures: int, physical: str, seeds: int,
               seed: int) -> TaskCompletion:
    """The probability of task completion of ``points`` under the artificial limits."""
    p = check_probabilities(probabilities, mech.n, mech.joint_names, one_for_all=True)
    check_failure_count(max_failures, mech.n)
    if arm is not None:
        arcs = arm.arcs(limits[:, 0], limits[:, 1])
        _check_reachable(points, closed_form_flags(arm, limits[:, 0], limits[:, 1],
                                                   points).reachable)
        value, terms, inside, pre = completion_closed(arm, arcs, points, p, max_failures)
    else:
        value, terms, inside, pre = _completion_engine(mech, limits, points, p, max_failures,
                                                       physical, seeds, seed)
    return TaskCompletion(points=points, probabilities=p, max_failures=int(max_failures),
                          probability=float(value), terms=tuple(terms), guaranteed=inside,
                          pre=pre)


def _check_reachable(points: np.ndarray, reachable: np.ndarray) -> None:
    if not reachable.all():
        k = int(np.flatnonzero(~reachable)[0])
        raise InputError(f"task point {k + 1} ({', '.join(f'{v:g}' for v in points[k])}) is "
                         "unreachable: no configuration within the physical limits reaches "
                         "it", parameter="tasks")


def _completion_engine(mech: Mechanism, limits: np.ndarray, points: np.ndarray,
                       p: np.ndarray, max_failures: int, physical: str, seeds: int,
                       seed: int) -> tuple[float, list, np.ndarray, np.ndarray]:
    """P(completion) through the manifold engine.

    Sets of two or more joints: the share of scrambled-Sobol lock values at which every
    point stays reachable (locked inverse kinematics); 0 when they leave fewer free joints
    than the task needs.
    """
    reach, pre, thetas = engine_theta(mech, points, limits[:, 0], limits[:, 1], physical,
                                      seeds, seed)
    _check_reachable(points, reach)
    periodic = np.array([t in ("revolute", "continuous") for t in mech.joint_types])
    frac = [range_lock_fraction([th[i] for th in thetas], float(limits[i, 0]),
                                float(limits[i, 1]), bool(periodic[i])) for i in range(mech.n)]
    phys = physical_limits(mech, physical)

    def reach_after(S: tuple[int, ...]) -> float:
        if len(S) < 2:
            return 1.0 if not S else frac[S[0]]
        if len(S) > mech.r:  # fewer free joints than the task needs: measure zero
            return 0.0
        return set_fraction(mech, points, limits[:, 0], limits[:, 1], phys, S, seed)[0]

    terms = [(S, q, reach_after(S)) for S, q in failure_sets(p, max_failures)]
    inside = pre & np.array([all(holds(th[i], float(limits[i, 0]), float(limits[i, 1]),
                                       bool(periodic[i])) for i in range(mech.n))
                             for th in thetas])
    value = sum(q * r for _, q, r in terms) if pre.all() else 0.0
    return float(value), terms, inside, pre


__all__ = ["completion", "completion_closed", "task_points"]
