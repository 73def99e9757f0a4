"""Multi-start lexicographic search for optimally fault-tolerant configurations.

Section V of Roberts et al. (2008): a configuration is optimally fault tolerant for up to K
failures when it maximizes the worst-case rho over single failures, then, among the
configurations reaching that optimum, the worst case over pairs, and so on up to K.

Each start (the nominal configuration, then scrambled Sobol points within the joint
limits) is refined level by level (:func:`fault_tolerance.configsearch.local.solve_level`); level
f keeps every level g < f within ``tolerance / 2`` of the value that start reached, and a
start whose level g is already more than ``tolerance / 2`` below the best value found is
not refined further. The result is chosen lexicographically with ``tolerance``: among the
starts within ``tolerance`` of the best level-1 value, those within ``tolerance`` of the
best level-2 value, ..., the one with the best level-K value.
"""

from __future__ import annotations

import itertools
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..analysis import ZERO_TOL, analyze
from ..errors import InputError, NotRedundantError, SearchError
from ..kernel import singular_mask
from ..mechanism import Mechanism
from ..validate import check_max_failures, check_seed
from .explore import DEFAULT_GENERATIONS
from .explore import explore as run_explore
from .local import solve_level
from .objective import Evaluator
from .pose import POSE_TOL, PoseConstraint, pose_target, project, unreachable
from .result import LevelResult, SearchResult, null_space_shape
from .sampling import iter_start_points, search_space

#: Default number of starts (the nominal configuration included).
DEFAULT_STARTS = 500
#: Default lexicographic tolerance on rho: lower levels stay within it of their optimum.
LEVEL_TOL = 1e-4
#: A single-failure rho at or below this counts as zero when naming critical joints.
CRITICAL_TOL = 1e-6


def _check_args(
    mech: Mechanism, failures: int | None, starts: int, time_limit: float | None, tol: float
) -> int:
    if not mech.has_kinematics:
        raise SearchError(
            f"{mech.name} ({mech.source}) has a constant Jacobian, so there is no configuration "
            "to search; use 'fault-tolerance analyze'"
        )
    if mech.n <= mech.m:
        raise NotRedundantError(mech.n, mech.m)
    K = min(mech.r, 3) if failures is None else check_max_failures(failures, mech.n)
    if isinstance(starts, bool) or int(starts) != starts or starts < 1:
        raise InputError(f"starts must be a whole number >= 1, got {starts}", parameter="starts")
    if time_limit is not None and not (np.isfinite(time_limit) and time_limit > 0):
        raise InputError(f"time_limit must be a positive number of seconds, got {time_limit}",
                         parameter="time_limit")
    if not (np.isfinite(tol) and tol > 0):
        raise InputError(f"level_tolerance must be a positive number, got {tol}",
                         parameter="level_tolerance")
    return int(K)


def _kernel_values(mech: Mechanism, q: np.ndarray, levels: tuple[int, ...]) -> tuple[float, ...]:
    """Worst-case rho per level at q without gradients (NaN -> 0 where singular)."""
    from ..kernel import worst_case

    worst = worst_case(mech, np.asarray(q)[None], max_failures=max(levels)).worst[0]
    return tuple(float(np.nan_to_num(worst[f - 1], nan=0.0)) for f in levels)


def _evaluation_cost(mech: Mechanism, q: np.ndarray, levels: tuple[int, ...]) -> float:
    """Rough wall time of one rho^2-and-gradient evaluation: (n + 1) kernel evaluations."""
    t = time.perf_counter()
    _kernel_values(mech, q, levels)
    return (mech.n + 1) * (time.perf_counter() - t)


def _select(values: Sequence[tuple[float, ...]], tol: float) -> int:
    """Lexicographic choice with tolerance: the index of the best values tuple."""
    alive = np.arange(len(values))
    arr = np.array(values, dtype=float)
    for g in range(arr.shape[1]):
        col = arr[alive, g]
        if g == arr.shape[1] - 1:
            return int(alive[int(np.nanargmax(col))])
        alive = alive[col >= np.nanmax(col) - tol]
    return int(alive[0])


class _Progress:
    """A rich progress bar on stderr (no-op when disabled)."""

    def __init__(self, enabled: bool, total: int, label: str):
        self.bar = None
        if not enabled:
            return
        from rich.console import Console
        from rich.markup import escape
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        from ..printable import visible

        # the label holds the robot's name: shown literally (no markup, no format fields)
        label = escape(visible(label)).replace("{", "{{").replace("}", "}}")
        self.bar = Progress(
            TextColumn(f"[bold]{label}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("starts  best {task.fields[best]}"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.task = self.bar.add_task(label, total=total, best="-")
        self.bar.start()

    def update(self, done: int, best: tuple[float, ...]) -> None:
        if self.bar is not None:
            text = " ".join(f"rho{f + 1}={v:.4f}" for f, v in enumerate(best))
            self.bar.update(self.task, completed=done, best=text)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()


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
    progress: bool = False,
    callback: Callable[[int, tuple[float, ...]], None] | None = None,
) -> SearchResult:
    """Search for a configuration that is optimally fault tolerant for up to K failures.

    Args:
        mech: a mechanism with a kinematic model (a serial arm), or a source name for
            :func:`fault_tolerance.load` (loaded with the default options).
        max_failures: K, the number of lexicographic levels (default min(r, 3)); levels with
            f > r are reported (rho = 0 there) but not optimized.
        starts: number of starts (>= 1): the nominal configuration (unless
            ``include_nominal`` is False) and scrambled Sobol points within the limits.
        seed: seed of the start points (the search is deterministic for a given seed).
        time_limit: stop after this many seconds (> 0) with the best found so far.
        pose: hold the tip at this pose: (6,) [x, y, z (m), roll, pitch, yaw (rad)] in the
            base frame (3 numbers for the position task) or a ``pin.SE3``.
        use_limits: respect the joint limits (default); False treats every revolute joint
            as periodic.
        include_nominal: start from ``mech.q0`` first.
        level_tolerance: lexicographic tolerance on rho (see the module docstring); not the
            ``tolerance`` of :func:`fault_tolerance.analyze` (equal fault tolerance).
        explore: generations of the differential-evolution screen whose best members become
            extra starts (see :mod:`fault_tolerance.configsearch.explore`); 0 disables it. Default:
            :data:`~fault_tolerance.configsearch.explore.DEFAULT_GENERATIONS` for multi-level
            searches without a pose, else 0.
        progress: show a rich progress bar on stderr.
        callback: called as ``callback(starts_done, best_values)`` after each start.

    Returns:
        A :class:`SearchResult`.

    Raises:
        SearchError: constant-Jacobian source, or an unreachable pose.
        InputError: invalid arguments.
        NotRedundantError: n <= m.
    """
    if isinstance(mech, str):
        from ..loaders import load

        mech = load(mech)
    tolerance = level_tolerance
    K = _check_args(mech, max_failures, starts, time_limit, tolerance)
    seed = check_seed(seed)
    t_start = time.perf_counter()
    deadline = None if time_limit is None else t_start + float(time_limit)
    levels = tuple(range(1, min(K, mech.r) + 1))
    target = None if pose is None else pose_target(mech, pose)
    constraint = None if target is None else PoseConstraint(mech, target)
    space = search_space(mech, use_limits=use_limits)
    nominal = np.asarray(mech.q0, dtype=float) if include_nominal else None
    requested = int(starts)
    points = iter_start_points(space, requested, int(seed), nominal)
    evaluator = Evaluator(mech, levels)
    generations = (
        (DEFAULT_GENERATIONS if len(levels) > 1 and target is None else 0)
        if explore is None
        else int(explore)
    )
    if generations < 0:
        raise InputError(f"explore must be >= 0 generations, got {explore}",
                         parameter="explore")
    if generations > 0 and target is None:
        # the screen gets at most half of the time limit; the local starts get the rest
        screen_deadline = None if deadline is None else t_start + 0.5 * float(time_limit)
        found, count = run_explore(mech, space, levels, generations, int(seed),
                                   screen_deadline)
        evaluator.evaluations += count
        head = [next(points)] if nominal is not None else []
        points = itertools.islice(itertools.chain(head, found, points), requested)

    records: list[tuple[tuple[float, ...], np.ndarray, int]] = []
    regular = False  # a full-rank configuration has been recorded
    eval_cost: float | None = None  # estimated seconds of one gradient evaluation
    start_rows: list[tuple[float, ...]] = []
    history: list[tuple[float, int, int, tuple[float, ...]]] = []
    best: tuple[float, ...] | None = None
    closest = (np.inf, np.inf)
    done = 0
    timed_out = False
    bar = _Progress(progress, requested, f"search {mech.name}")
    try:
        for k, q0 in enumerate(points):
            if deadline is not None and time.perf_counter() > deadline and (
                    regular or (records and time.perf_counter() > deadline + time_limit)):
                # stop once a regular (full-rank) configuration is in hand
                timed_out = True
                break
            start_rows.append((np.nan,) * len(levels))
            q = q0
            if deadline is not None and constraint is None and singular_mask(
                    mech.jacobian(q)[None])[0]:
                done += 1  # with a time limit, do not spend it on a singular start
                bar.update(done, best or ())
                continue
            if constraint is not None:
                q, _ = project(constraint, space, q)
                errs = constraint.errors(q)
                if max(errs) > POSE_TOL:
                    closest = min(closest, errs, key=max)
                    done += 1
                    bar.update(done, best or ())
                    continue
            if deadline is not None and eval_cost is None:
                eval_cost = _evaluation_cost(mech, q, levels)
            if deadline is not None and deadline - time.perf_counter() < eval_cost:
                # no time left for one gradient evaluation: take this start as it is
                values = _kernel_values(mech, q, levels)
                timed_out = True
                records.append((values, q, k))
                regular = regular or not bool(singular_mask(mech.jacobian(q)[None])[0])
                start_rows[k] = tuple(values)
                done += 1
                if regular or time.perf_counter() > deadline + time_limit:
                    break
                continue
            values = evaluator.worst(q)
            floors: dict[int, float] = {}
            for f in levels:
                if f > 1 and best is not None:
                    if any(values[g - 1] < best[g - 1] - tolerance / 2 for g in floors):
                        break
                out = solve_level(
                    evaluator, space, q, f, floors, equality=constraint, deadline=deadline
                )
                q = out.q
                if constraint is not None:
                    q, _ = project(constraint, space, q)
                values = evaluator.worst(q)
                floors[f] = values[f - 1] - tolerance / 2
                if out.timed_out:
                    timed_out = True
                    break
            if constraint is not None:
                errs = constraint.errors(q)
                if max(errs) > POSE_TOL:
                    closest = min(closest, errs, key=max)
                    done += 1
                    continue
            records.append((values, q, k))
            regular = regular or not bool(singular_mask(mech.jacobian(q)[None])[0])
            start_rows[k] = tuple(values)
            done += 1
            if best is None or (values != best and _select([best, values], tolerance) == 1):
                best = values
                history.append(
                    (time.perf_counter() - t_start, evaluator.evaluations, k, tuple(values))
                )
            bar.update(done, best)
            if callback is not None:
                callback(done, best)
            if timed_out and (regular or time.perf_counter() > deadline + time_limit):
                break
    finally:
        bar.close()

    if not records:
        if target is not None:
            raise unreachable(target, closest[0], closest[1], done)
        raise SearchError(f"the search of {mech.name} evaluated no configuration")
    if regular:  # never report a singular configuration when a regular one was found
        records = [r for r in records if not singular_mask(mech.jacobian(r[1])[None])[0]]
    chosen = _select([r[0] for r in records], tolerance)
    values, q, _ = records[chosen]
    seconds = time.perf_counter() - t_start
    return _finish(
        mech, K, levels, q, evaluator, constraint, target, space, seed, tolerance,
        starts=done, requested=requested, seconds=seconds, timed_out=timed_out,
        start_values=np.array(start_rows, dtype=float).reshape(-1, len(levels)),
        history=tuple(history),
    )


def _finish(
    mech: Mechanism,
    K: int,
    levels: tuple[int, ...],
    q: np.ndarray,
    evaluator: Evaluator,
    constraint: PoseConstraint | None,
    target: Any,
    space: Any,
    seed: int,
    tolerance: float,
    *,
    starts: int,
    requested: int,
    seconds: float,
    timed_out: bool,
    start_values: np.ndarray,
    history: tuple,
) -> SearchResult:
    """Analyze the chosen configuration and assemble the :class:`SearchResult`."""
    names = mech.joint_names
    report = analyze(mech.jacobian(q), max_failures=K, joint_names=names)
    level_results = tuple(
        LevelResult(
            f=lvl.f,
            worst=lvl.worst,
            worst_joints=lvl.worst_joints,
            bound=lvl.bound,
            optimized=lvl.f in levels,
        )
        for lvl in report.levels
    )
    rho1 = report.levels[0].rho
    fault_tolerant = bool(rho1.min() > ZERO_TOL)
    critical: tuple[str, ...] = ()
    if rho1.min() <= CRITICAL_TOL:
        critical = tuple(
            names[i] for i in np.flatnonzero(evaluator.max_rho1 <= CRITICAL_TOL)
        )
    if critical:
        message = (
            f"{mech.name} cannot be fault tolerant: rho = 0 for a failure of "
            f"{', '.join(critical)} in every configuration evaluated "
            f"({evaluator.evaluations} configurations from {starts} starts); "
            "such a joint never takes part in the self-motion"
        )
    elif not fault_tolerant:
        message = (
            f"no configuration found where every single failure keeps rho > 0 "
            f"(worst: {', '.join(report.levels[0].worst_joints)})"
        )
    else:
        parts = [
            f"worst rho{lvl.f} = {lvl.worst:.4f} (bound {lvl.bound:.4f}) at "
            f"{', '.join(lvl.worst_joints)}"
            for lvl in level_results
            if lvl.optimized
        ]
        message = "; ".join(parts)
    pose_values = None
    pose_err = None
    pose_errs = None
    if constraint is not None:
        pose_errs = constraint.errors(q)
        pose_err = float(max(pose_errs))
        pose_values = np.asarray(target.values, dtype=float)
    at_limits = tuple(names[i] for i in np.flatnonzero(space.at_limits(q)))
    return SearchResult(
        robot=mech.name,
        joint_names=names,
        q=np.asarray(q, dtype=float),
        levels=level_results,
        report=report,
        null_space=null_space_shape(report.null_space),
        at_limits=at_limits,
        fault_tolerant=fault_tolerant,
        always_critical_joints=critical,
        message=message,
        evaluations=evaluator.evaluations,
        starts=starts,
        requested_starts=requested,
        seconds=seconds,
        seed=int(seed),
        timed_out=timed_out,
        level_tolerance=float(tolerance),
        pose=pose_values,
        pose_error=pose_err,
        pose_errors=pose_errs,
        start_values=start_values,
        history=history,
    )
