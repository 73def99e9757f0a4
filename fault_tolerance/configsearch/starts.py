"""Where a search starts: the pose, the search space, the evaluator, the floor and the starts.

:func:`prepare_search` builds, in this order, the pose target (when one is held), the
search space, the :class:`~fault_tolerance.configsearch.evaluator.Evaluator` (with the joints
whose free swinging is structurally critical left out, for failure modes free and both), the
differential-evolution candidates (:mod:`.explore`), and the starts: screened and climbed
configurations (:class:`~fault_tolerance.configsearch.screen.ScreenedStarts`, best first,
with the nominal configuration and the candidates after the best one), or, with a pose or
``screen=0``, the nominal configuration, the candidates and scrambled Sobol points. The
screens get at most half of the time limit. The dexterity floor is the given one or the
default from the screened sample (:meth:`fault_tolerance.core.floor.DexterityFloor.resolve`).
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.configsearch.evaluator import Evaluator
from fault_tolerance.configsearch.explore import explore as run_explore
from fault_tolerance.configsearch.options import SearchOptions
from fault_tolerance.configsearch.pose import PoseConstraint, PoseTarget, pose_target
from fault_tolerance.configsearch.screen import ScreenedStarts
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.floor import SEARCH_FLOOR_FRACTION, DexterityFloor
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import JointBox, joint_box
from fault_tolerance.sampling.points import box_points, iter_start_points

__all__ = ["SearchSetup", "prepare_search"]


@dataclass(frozen=True, eq=False)
class SearchSetup:
    """Everything a search needs before its first local solve.

    Attributes:
        space: joint bounds and periodic joints.
        target: the held pose, or None.
        constraint: the pose constraint e(q) = 0, or None.
        evaluator: the evaluation of every optimized level.
        floor: the dexterity floor.
        starts: the start configurations (lazy: a second screening stage runs when reached).
        screened: the screened starts (None with a pose or ``screen=0``).
    """

    space: JointBox
    target: PoseTarget | None
    constraint: PoseConstraint | None
    evaluator: Evaluator
    floor: DexterityFloor
    starts: Iterable[np.ndarray]
    screened: ScreenedStarts | None


def prepare_search(mech: Mechanism, options: SearchOptions, deadline: Deadline) -> SearchSetup:
    """The pose, space, evaluator, floor and starts of a search (module docstring)."""
    target = None if options.pose is None else pose_target(mech, options.pose)
    constraint = None if target is None else PoseConstraint(mech, target)
    space = joint_box(mech, limits=options.use_limits)
    excluded = options.failure.excluded(mech, space, options.seed)
    evaluator = Evaluator(mech, options.levels, options.failure.mode, excluded)
    screen_deadline = deadline.share(0.5).at  # the screens get at most half of the limit
    found = np.zeros((0, mech.n))
    if options.generations > 0 and target is None:
        found, count = run_explore(mech, space, options.levels, options.generations,
                                   options.seed, screen_deadline, tolerance=options.tolerance)
        evaluator.evaluations += count
    nominal = np.asarray(mech.q0, dtype=float) if options.include_nominal else None
    budget = options.budget
    if target is None and budget.screen:
        screened = ScreenedStarts(
            mech, space, budget.screen, options.seed, options.levels,
            options.objective, lambda sc: _floor(options, sc, mech, space),
            budget.starts, deadline=screen_deadline, tolerance=options.tolerance,
        )
        if nominal is not None:
            screened.head.append(space.wrap(nominal))
        screened.head.extend(found)
        return SearchSetup(space, target, constraint, evaluator, screened.floor, screened,
                           screened)
    points = iter_start_points(space, budget.starts, options.seed, nominal)
    head = [next(points)] if nominal is not None else []
    starts = itertools.islice(itertools.chain(head, found, points), budget.starts)
    return SearchSetup(space, target, constraint, evaluator,
                       _floor(options, None, mech, space), starts, None)


def _floor(options: SearchOptions, screened: Any, mech: Mechanism,
           space: JointBox) -> DexterityFloor:
    """The dexterity floor: given, or the default from the screening sample."""
    if not options.floor.pending:
        return options.floor
    what = None  # the default "<count> screened configurations"
    if screened is None:  # a pose is held or screening is off: a small sample for the median
        sample = box_points(space, 1024, options.seed, "search.floor")
        w = worst_case(mech, sample, max_failures=1, singular_values=False).manipulability
    else:  # the first of the two screening stages (the second screens above the floor)
        w = screened.manipulability
        what = (f"the first screening stage's {np.count_nonzero(np.isfinite(w))} "
                "configurations")
    return options.floor.resolve(w, fraction=SEARCH_FLOOR_FRACTION, statistic="largest",
                                 sample=what)
