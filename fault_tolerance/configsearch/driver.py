"""Multi-start lexicographic search for optimally fault-tolerant configurations.

Section V of Roberts et al. (2008): a configuration is optimally fault tolerant for up to K
failures when it maximizes the worst-case rho over single failures, then, among the
configurations reaching that optimum, the worst case over pairs, and so on up to K.

:func:`search` checks its arguments (:func:`~fault_tolerance.configsearch.options.search_options`),
prepares the starts (:func:`~fault_tolerance.configsearch.starts.prepare_search`: screened and
climbed configurations, or the nominal one and scrambled Sobol points) and hands a
:class:`~fault_tolerance.configsearch.problem.SearchProblem` to the lexicographic max-min
driver (:func:`fault_tolerance.optimize.maximize`). Each start is refined level by level; level
f keeps every level g < f within ``tolerance / 2`` of the value that start reached, and a
start whose level g is already more than ``tolerance / 2`` below the best value found is
not refined further. The result is chosen lexicographically with ``tolerance``: among the
starts within ``tolerance`` of the best level-1 value, those within ``tolerance`` of the
best level-2 value, ..., the one with the best level-K value (the objective decides the
tolerance rule: relative and for the floors only with ``"post-failure"``).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from fault_tolerance.batch.threads import single_threaded_blas
from fault_tolerance.configsearch.assemble import CRITICAL_TOL, SearchRun, assemble
from fault_tolerance.configsearch.objective import LEVEL_TOL, OBJECTIVES
from fault_tolerance.configsearch.options import SearchOptions, search_options, search_source
from fault_tolerance.configsearch.pose import unreachable
from fault_tolerance.configsearch.problem import SearchProblem
from fault_tolerance.configsearch.result import SearchResult, Unconstrained
from fault_tolerance.configsearch.robust import (
    DEFAULT_RADIUS,
    DEFAULT_SAMPLES,
    refine_robust,
    robust_worst,
)
from fault_tolerance.configsearch.starts import SearchSetup, prepare_search
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.invariant import present
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import SearchError
from fault_tolerance.failures.model import FailureMode, FailureModel
from fault_tolerance.optimize.budget import Budget
from fault_tolerance.optimize.lexicographic import MultiStart, StartReport, maximize
from fault_tolerance.optimize.selection import select
from fault_tolerance.robot.mechanism import Mechanism

__all__ = ["CRITICAL_TOL", "DEFAULT_STARTS", "LEVEL_TOL", "OBJECTIVES", "ROBUST_CANDIDATES",
           "run_search", "search"]

#: Default number of refined starts (the nominal configuration included).
DEFAULT_STARTS = 100
#: Refined optima that the robust objective refines and compares.
ROBUST_CANDIDATES = 4


class _Progress:
    """The search's reports: ``progress(done, total, unit="starts", best=...)`` per start.

    ``best`` is the best worst-case rho per optimized level so far (``()`` before the
    first); see :mod:`fault_tolerance.engine.progress`.
    """

    def __init__(self, progress: Progress | None, total: int, objective: str = "rho"):
        self.report = check_progress(progress)
        self.total = int(total)
        self.done = 0
        self.best: tuple[float, ...] = ()
        self.objective = objective  # what ``best`` holds (stop 37's audit: it said rho1)

    def update(self, done: int, best: tuple[float, ...]) -> None:
        self.done, self.best = int(done), tuple(best)
        self.report(self.done, self.total, unit="starts", best=self.best,
                    objective=self.objective)

    def close(self, done: int) -> None:
        """Report the final count (starts may end without an update: unreachable, timed out)."""
        if int(done) != self.done:
            self.update(done, self.best)


@single_threaded_blas()
def search(
    mech: Mechanism | str,
    *,
    max_failures: int | None = None,
    starts: int = DEFAULT_STARTS,
    seed: int = 0,
    time_limit: float | None = None,
    pose: Any = None,
    use_limits: bool = True,
    include_nominal: bool = True,
    level_tolerance: float = LEVEL_TOL,
    explore: int | None = None,
    progress: Progress | None = None,
    screen: int | None = None,
    min_manipulability: float | None = None,
    min_sigma: float = 0.0,
    objective: str = "rho",
    robust_radius: float = DEFAULT_RADIUS,
    robust_samples: int = DEFAULT_SAMPLES,
    length_scale: float | None = None,
    probabilities: Any = None,
    failure_mode: str | FailureMode = FailureMode.LOCKED,
    exclude_failures: Any = None,
) -> SearchResult:
    """Search for a configuration that is optimally fault tolerant for up to K failures.

    Args:
        mech: a mechanism with a kinematic model (a serial arm), or a robot name or file
            (a str or path) for :func:`fault_tolerance.load` (loaded with the default
            options).
        max_failures: K, the number of lexicographic levels (default min(r, 3)); levels with
            f > r are reported (rho = 0 there) but not optimized.
        starts: number of refined starts (>= 1): the best screened configurations in
            order, with the nominal configuration second (unless ``include_nominal`` is
            False); with ``screen=0`` or a pose, the nominal one then scrambled Sobol points.
        seed: seed of the screening sample, the starts and the robustness samples (the
            search is deterministic for a given seed).
        time_limit: stop after this many seconds (> 0) with the best found so far.
        pose: hold the tip at this pose (base frame): a target of the task in a form of
            :data:`~fault_tolerance.robot.task.TARGET_FORMS` (as ``self_motion``'s, e.g.
            (6,) [x, y, z (m), roll, pitch, yaw (rad)], (7,) with a quaternion, a 4x4
            matrix; (3,) [x, y, z] for the position task) or a ``pin.SE3``.
        use_limits: respect the joint limits (default); False treats every revolute joint
            as periodic.
        include_nominal: start from ``mech.q0`` first.
        level_tolerance: lexicographic tolerance on rho (see the module docstring; relative
            for the post-failure objective); not the ``tolerance`` of
            :func:`fault_tolerance.analyze` (equal fault tolerance).
        explore: generations of the differential-evolution screen whose best members become
            extra starts (see :mod:`fault_tolerance.configsearch.explore`); 0 disables it.
            Default: :data:`~fault_tolerance.configsearch.explore.DEFAULT_GENERATIONS` for
            multi-level searches without a pose (the 8R arm's two-level optimum has a basin
            the screening alone misses in 1 of 3 seeds), else 0.
        progress: called as ``progress(starts_done, starts, unit="starts", best=values)``
            after each start, ``values`` the best worst-case rho per optimized level so far
            (:mod:`fault_tolerance.engine.progress`; the command line draws it as a bar).
        screen: configurations screened with the batch kernel before refining (default
            :data:`~fault_tolerance.configsearch.screen.DEFAULT_SCREEN`; 0 = Sobol starts
            without screening; ignored with a pose).
        min_manipulability: the floor W on w(J) (task units). None (default): 0.12 times
            the largest w(J) of the screening sample, the robot's own best dexterity (see
            :mod:`fault_tolerance.core.floor`), and the result also holds the optimum
            without a floor (``result.unconstrained``); 0: no floor (the paper's problem).
        min_sigma: the floor S on sigma_min(J) (task units; 0 = none).
        objective: ``"rho"`` (the paper's worst-case rho), ``"post-failure"`` (the worst
            post-failure manipulability rho w(J), task units) or ``"robust"`` (the best
            refined optima are refined further on the *sampled* worst case over the
            perturbation box, scenario approach, and the best sampled one is returned).
        robust_radius: half-width of the joint perturbation box for the reported robust
            worst case (rad, m for prismatic joints; 0 = skip).
        robust_samples: sampled perturbations for the robust worst case.
        length_scale: L, metres per radian for the prismatic columns (see
            :meth:`Mechanism.with_length_scale`); None keeps the mechanism's.
        probabilities: (n,) per-joint failure probabilities, needed by the ``"expected"``
            objective: level 1 maximizes the expected rho given one failure
            (:mod:`fault_tolerance.failures.objectives`) instead of the worst case.
        failure_mode: ``"locked"`` (the paper's locked joints), ``"free"`` (maximize the
            worst free-swinging rho, English and Maciejewski 1998; needs link inertias) or
            ``"both"`` (each failed joint may be locked or free: maximize the worse of
            the two). Joints whose free-swinging rho is 0 at every configuration (a free
            last joint for the spatial task) are left out of the free-swinging worst case
            and named in ``result.free`` (:mod:`fault_tolerance.failures.structural`).
            Objective ``"rho"`` only.
        exclude_failures: names of joints that cannot fail (a brake, a joint assumed
            reliable): every worst case is over the failed sets without them
            (:meth:`Mechanism.with_cannot_fail`).

    Returns:
        A :class:`SearchResult`.

    Raises:
        SearchError: constant-Jacobian source, or an unreachable pose.
        InputError: invalid arguments (a source that is neither a Mechanism nor a str or
            path included).
        NotRedundantError: n <= m.
    """
    mech = search_source(mech)
    if length_scale is not None:
        mech = mech.with_length_scale(length_scale)
    options = search_options(
        mech, budget=Budget.of(starts, screen, time_limit),
        floor=DexterityFloor(min_manipulability, min_sigma),
        failure=FailureModel.of(failure_mode, probabilities, exclude_failures=exclude_failures),
        max_failures=max_failures,
        seed=seed, pose=pose, use_limits=use_limits, include_nominal=include_nominal,
        level_tolerance=level_tolerance, explore=explore, objective=objective,
        robust_radius=robust_radius, robust_samples=robust_samples,
    )
    return run_search(mech, options, check_progress(progress))  # progress checked before work


@single_threaded_blas()
def run_search(mech: Mechanism, options: SearchOptions,
               progress: Progress | None = None) -> SearchResult:
    """The search of :func:`search` over checked option values (see there for each).

    Args:
        mech: the mechanism (its length scale applied; the failure model's joints that
            cannot fail are applied here).
        options: the :class:`~fault_tolerance.configsearch.options.SearchOptions` of
            :func:`~fault_tolerance.configsearch.options.search_options`.
        progress: ``progress(done, total, unit="starts", best=...)`` per start.
    """
    deadline = options.budget.deadline()
    mech = options.failure.apply(mech)
    setup = prepare_search(mech, options, deadline)
    problem = SearchProblem(setup.evaluator, options.objective, setup.space, options.tolerance,
                            setup.floor, setup.constraint, hurry=deadline.limited)
    history: list[tuple[float, int, int, tuple[float, ...]]] = []
    bar = _Progress(progress, options.budget.starts, options.objective.name)
    done = 0

    def observe(report: StartReport) -> None:
        nonlocal done
        done = report.done
        if report.improved and report.best is not None:
            history.append((time.perf_counter() - deadline.start,
                            setup.evaluator.evaluations, report.start, report.best))
        bar.update(report.done, report.best or ())

    try:
        run = maximize(problem, setup.starts, deadline, observe)
    finally:
        bar.close(done)
    if run.best is None:
        raise _nothing_found(mech, setup, problem, run)
    q = mech.canonical(_choose(mech, options, setup, problem, run))  # 4.893 -> -1.390
    robust = (robust_worst(mech, setup.space, q, options.max_failures, options.robust_radius,
                           options.robust_samples, options.seed, deadline=deadline.at)
              if options.robust_radius > 0 else None)
    result = assemble(mech, q, options, setup, SearchRun(
        starts=run.starts, seconds=time.perf_counter() - deadline.start,
        timed_out=run.timed_out, start_values=run.rows, history=tuple(history),
        robust=robust, screened=0 if setup.screened is None else len(setup.screened.screen),
    ))
    if not (setup.floor.defaulted and setup.floor.active) or deadline.passed():
        return result
    return dataclasses.replace(result, unconstrained=unconstrained(
        mech.with_nominal(result.q), options, deadline, result))


#: Refined starts of the comparison search without a floor.
UNCONSTRAINED_STARTS = 4


def unconstrained(mech: Mechanism, options: SearchOptions, deadline: Deadline,
                  floored: SearchResult | None = None) -> Unconstrained | None:
    """The best of a short search without a floor (fewer starts, no robust sample).

    What a result with a default floor reports beside itself (``result.unconstrained``):
    ``mech``'s nominal configuration is that result (``floored``), a start of this search
    (feasible without the floor), and the floored result is reported instead whenever the
    short search ends lexicographically below it, so the value without a floor is never
    below the one with it. It is a lower bound on the unfloored optimum (audit 39 R: xArm7
    0.3088 from 4 starts, 0.31892 from a full search). None when nothing is found before
    the deadline.
    """
    plain = dataclasses.replace(
        options, floor=DexterityFloor(0.0, options.floor.min_sigma),
        budget=dataclasses.replace(options.budget,
                                   starts=min(UNCONSTRAINED_STARTS, options.budget.starts),
                                   time_limit=None if deadline.seconds is None
                                   else max(deadline.remaining(), 1e-3)),
        robust_radius=0.0, generations=0, include_nominal=True)
    try:
        res = run_search(mech, plain)
    except SearchError:
        res = None
    best = _at_least(res, floored)
    if best is None:
        return None
    dexterity = present(best.dexterity, "every assembled result has its dexterity")
    return Unconstrained(q=best.q, worst=_optimized_worst(best), dexterity=dexterity,
                         starts=0 if best is floored else best.starts)


def _optimized_worst(result: SearchResult) -> tuple[float, ...]:
    """The worst-case rho of each optimized level."""
    return tuple(lvl.worst for lvl in result.levels if lvl.optimized)


def _at_least(res: SearchResult | None, floored: SearchResult | None) -> SearchResult | None:
    """``res``, or ``floored`` where ``res`` is missing or lexicographically below it."""
    if res is None or floored is None:
        return floored if res is None else res
    return floored if _optimized_worst(res) < _optimized_worst(floored) else res


#: (m, rad): a search held to a floor that came this close to a pose may have missed it
#: only for the floor (an xArm7 pose reachable at w(J) = 0.0078 ended 0.016 m away).
NEAR_POSE = (0.1, 0.5)


def _nothing_found(mech: Mechanism, setup: SearchSetup, problem: SearchProblem,
                   run: MultiStart) -> SearchError:
    """The error of a search without a single acceptable configuration."""
    dex = setup.floor
    if setup.target is not None:
        err = unreachable(setup.target, problem.closest[0], problem.closest[1], run.starts)
        if not dex.active or problem.closest[0] > NEAR_POSE[0] or \
                problem.closest[1] > NEAR_POSE[1]:
            return err  # far off: the pose itself is out of reach, the floor aside
        # stop 37's audit: a reachable pose whose configurations all lie below the floor
        # was called unreachable (the floor holds every local solve back)
        off = "min_manipulability=0" + (" and min_sigma=0" if dex.min_sigma > 0 else "")
        return SearchError(f"{err}, every start held to the {dex.describe()}; the pose may be "
                           f"reachable only below it: {off} searches without a floor",
                           parameter="min_manipulability")
    return SearchError(
        f"the search of {mech.name} found no non-singular configuration"
        + (f" satisfying the {dex.describe()}; lower min_manipulability / min_sigma "
           "(0 = no floor)" if dex.active else "")
    )


def _choose(mech: Mechanism, options: SearchOptions, setup: SearchSetup,
            problem: SearchProblem, run: MultiStart) -> np.ndarray:
    """The result's configuration: the driver's choice, or the most robust refined optimum."""
    if not options.objective.robust:
        return run.best.x  # type: ignore[union-attr]
    radius = options.robust_radius if options.robust_radius > 0 else DEFAULT_RADIUS
    order = sorted(range(len(run.records)), key=lambda i: run.records[i].values, reverse=True)
    cands = []
    for i in order[:ROBUST_CANDIDATES]:
        q = run.records[i].x
        cands.append(q)
        cands.append(refine_robust(mech, setup.space, q, setup.floor, radius, seed=options.seed))
    K = options.max_failures
    values = []
    for q in cands:
        rob = robust_worst(mech, setup.space, q, K, radius,
                           max(256, options.robust_samples // 4), options.seed)
        values.append(tuple(rob.worst[: max(1, min(K, mech.r))]))
    return cands[select(values, lambda g, best: best - options.tolerance)]
