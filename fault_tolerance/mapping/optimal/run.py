"""``map --optimize``: the per-point optimal map, grid by grid, in process or on Dask.

:func:`optimal_map` is the keyword API over :func:`run_optimal_map`: the mechanism is
analyzed in the cells' task (:func:`~.settings.optimal_task`), the candidate cells come from
the map's joint-space samples (:mod:`.cells`), the default dexterity floor is the map's
(:func:`fault_tolerance.mapping.plan.pilot_floor`: 0.1 x the median w(J) of the first 4096
samples, in the cells' task), and each grid's targets run as tasks of
:data:`~.settings.OptimalSettings.chunk` targets on the engine
(:meth:`~fault_tolerance.engine.options.EngineOptions.run`), merged in task order (so the
result is the same on any backend). With r >= 2 each grid's (and adaptive level's) targets
are then seeded from their neighbour cells' optima (:mod:`.neighbours`), in rounds of tasks
on the same engine. A cell's value is the best over its targets (its rolls about a tool
axis).
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.invariant import present
from fault_tolerance.engine.budget import MAX_WORK, Estimate, check_work, pilot_cost
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.mapping.chunk import ChunkPlan
from fault_tolerance.mapping.optimal.adapt import Leaves, split_cells
from fault_tolerance.mapping.optimal.cells import candidate_cells, cell_targets, region_tips
from fault_tolerance.mapping.optimal.chunk import OptimalPlan, optimal_chunk, optimal_chunk_with
from fault_tolerance.mapping.optimal.lattice import (
    cell_centres,
    cell_index,
    children,
    free_axes,
)
from fault_tolerance.mapping.optimal.neighbours import neighbour_table, seed_from_neighbours
from fault_tolerance.mapping.optimal.optimum import TargetOptima, optimize_targets
from fault_tolerance.mapping.optimal.result import OptimalGrid, OptimalMap, Refinement
from fault_tolerance.mapping.optimal.settings import AXES, OptimalSettings, optimal_task
from fault_tolerance.mapping.plan import pilot_floor
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec, check_no_load_options
from fault_tolerance.robot.task import SERIAL_ARM
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.points import CHUNK_SIZE

__all__ = ["PILOT_SECONDS", "optimal_map", "run_optimal_map"]

#: Seconds the work estimate's pilot may take (its targets, spread over the finest grid's,
#: are timed at 4, 16, ... while the next size fits; a short pilot: a map runs it each time).
PILOT_SECONDS = 0.1


def optimal_map(source: Any, *, cell: float = 0.05, orientation: Any = None,
                tool_axis: Any = None, rolls: int = 8, slice: Any = None,
                threshold: float = 0.5, refine: int = 1, adapt: int = 0,
                adapt_workspace: bool = False, samples: int = 100_000,
                seeds: int = 32, seed: int = 0, min_manipulability: float | None = None,
                exclude_failures: Sequence[str] | None = None,
                task: str | None = None, tip: str | None = None, joints: Any = None,
                package_dirs: tuple[str, ...] = (), workers: int | None = None,
                scheduler: str | None = None, time_limit: float | None = None,
                max_work: float | None = None, progress: Progress | None = None
                ) -> OptimalMap:
    """The per-point optimal map of a robot (see :class:`~.settings.OptimalSettings`).

    ``source`` is a robot name or file (as :func:`fault_tolerance.load`, with ``task``,
    ``tip``, ``joints``, ``package_dirs``; ``task`` None is ``"spatial"``) or a loaded
    mechanism (in process only; ``task`` None keeps its own, another is applied to it);
    ``min_manipulability`` the dexterity floor (None: the map's default rule, 0: none);
    ``exclude_failures`` joints that cannot fail (every worst case is over the failures of
    the others); ``workers``/``scheduler`` the Dask backend; ``time_limit`` seconds after
    which no task starts (the finished cells, labelled ``timed_out``); ``max_work`` the
    estimated CPU seconds started without a time limit (default
    :data:`~fault_tolerance.engine.budget.MAX_WORK`); ``progress(done, total,
    unit="targets")``.

    Raises:
        InputError: bad settings, a robot without kinematics, an orientation the task
            cannot take, a region that holds no reachable cell.
        ProblemTooLarge: the estimated work is above ``max_work`` (and no ``time_limit``).
        NotRedundantError: the cells' task is not redundant.
    """
    settings = OptimalSettings(cell=cell, orientation=orientation, tool_axis=tool_axis,
                               rolls=rolls, slice=slice, threshold=threshold, refine=refine,
                               adapt=adapt, adapt_workspace=adapt_workspace,
                               samples=samples, seeds=seeds, seed=seed)
    check_no_load_options(source, tip=tip, joints=joints, package_dirs=package_dirs)
    robot: Mechanism | RobotSpec
    if isinstance(source, Mechanism):
        robot = source if task is None else source.with_task(task)
    else:
        robot = RobotSpec.of(source, tip=tip, joints=joints, task=task or "spatial",
                             package_dirs=package_dirs)
    engine = EngineOptions(workers, scheduler, time_limit=time_limit, max_work=max_work)
    return run_optimal_map(robot, settings, floor=DexterityFloor(min_manipulability),
                           engine=engine, progress=progress,
                           exclude_failures=exclude_failures)


def _no_cells(mech: Mechanism) -> InputError:
    """The refusal of a constant-Jacobian source (a strut table, a Jacobian): no cells."""
    return InputError(f"{mech.name} ({mech.source}) has a constant Jacobian and no tip "
                      f"position: no cells to map; the per-point optimal map needs {SERIAL_ARM}")


def _mechanism(robot: RobotSpec | Mechanism, settings: OptimalSettings, engine: EngineOptions,
               exclude_failures: Sequence[str] | None = None
               ) -> tuple[Mechanism, RobotSpec | None]:
    """The mechanism in the cells' task, and its spec (None: a mechanism in process).

    The joints of ``exclude_failures`` are added to the mechanism's own that cannot fail.
    """
    if isinstance(robot, Mechanism):
        if not engine.in_process:
            raise InputError("a loaded Mechanism runs in process only; pass its source name "
                             "or file to run on a Dask cluster")
        if not robot.has_kinematics:
            raise _no_cells(robot)
        mech, spec = robot.with_task(optimal_task(robot.task, settings)), None
    else:
        spec = replace(robot.absolute(), task=optimal_task(robot.task, settings))
        try:
            mech = spec.cached()
        except InputError as e:  # in the cells' task, a constant Jacobian refuses that task
            given = robot.absolute().cached()
            if not given.has_kinematics:
                raise _no_cells(given) from e
            raise
        if not mech.has_kinematics:
            raise _no_cells(mech)
    if exclude_failures is not None:
        names = (exclude_failures,) if isinstance(exclude_failures, str) else tuple(
            exclude_failures)
        mech = mech.with_cannot_fail(tuple(dict.fromkeys((*mech.cannot_fail, *names))))
    return mech, spec


def run_optimal_map(robot: RobotSpec | Mechanism, settings: OptimalSettings | None = None, *,
                    floor: DexterityFloor | None = None, engine: EngineOptions | None = None,
                    progress: Progress | None = None,
                    exclude_failures: Sequence[str] | None = None) -> OptimalMap:
    """The per-point optimal map over option values (see :func:`optimal_map`).

    Every grid measures all its candidate cells (the cells of the joint-space samples'
    tips), so the finest grid is the same whatever ``refine`` is. The engine's time limit
    covers all the grids and levels: the grid it cuts keeps its finished cells (a prefix in
    cell order), the grids and levels after it are not started, and the map is labelled
    ``timed_out``.
    """
    settings = settings or OptimalSettings()
    engine = engine or EngineOptions()
    report = check_progress(progress)
    mech, spec = _mechanism(robot, settings, engine, exclude_failures)
    if mech.r < 1:
        raise NotRedundantError(mech.n, mech.m)
    dims = 2 if mech.task.startswith("planar") else 3
    if settings.slice is not None and AXES.index(settings.slice[0]) >= dims:
        raise InputError(f"a planar map has no {settings.slice[0]} axis to slice",
                         parameter="slice")
    box = joint_box(mech)
    pilot = ChunkPlan(robot=None, lower=tuple(box.lower), upper=tuple(box.upper),
                      seed=settings.seed, chunk_size=CHUNK_SIZE, samples=settings.samples,
                      max_failures=1, voxel=settings.cell, planar=dims == 2, floor=0.0)
    floor = pilot_floor(mech, pilot, DexterityFloor(None) if floor is None else floor)
    tips = region_tips(mech, settings.samples, settings.seed)
    floor_value = float(present(floor.min_manipulability, "pilot_floor resolves the floor"))
    _check_coarsest(settings, tips, dims)
    candidates = [candidate_cells(tips, size, dims, settings.slice) for size in settings.sizes]
    if not len(candidates[-1]):
        raise InputError(_no_candidates(settings, tips, dims), parameter="slice")
    _check_work(mech, spec, settings, floor_value, candidates, engine)
    deadline = Deadline.after(engine.time_limit)
    grids, timed_out = _uniform_grids(mech, spec, settings, floor_value, candidates, dims,
                                      engine, deadline, report)
    levels: list[Refinement] = []
    if settings.adapt and not timed_out:
        levels, timed_out = _adaptive_levels(mech, spec, settings, floor_value, grids[-1],
                                             dims, engine, deadline, report)
    res = OptimalMap(
        robot=mech.name, task=mech.task, joint_names=tuple(mech.joint_names), n=mech.n,
        m=mech.m, dims=dims, orientation=settings.orientation, tool_axis=settings.tool_axis,
        rolls=settings.rolls, slice=settings.slice, threshold=settings.threshold,
        bound=bound(mech.n, mech.r, 1), floor=floor_value,
        floor_rule=floor.rule, method="traced" if mech.r == 1 else "ascent",
        seeds=settings.seeds, seed=settings.seed, samples=settings.samples, grids=tuple(grids),
        refinements=tuple(levels), cannot_fail=tuple(mech.cannot_fail), timed_out=timed_out,
        length_scale=float(mech.length_scale))
    if not res.grid.reachable.any():
        raise InputError(_none_reachable(res, tips, engine.time_limit if timed_out else None),
                         parameter="time_limit" if timed_out else "slice")
    return res


def _uniform_grids(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings,
                   floor_value: float, candidates: list[np.ndarray], dims: int,
                   engine: EngineOptions, deadline: Deadline, report: Any
                   ) -> tuple[list[OptimalGrid], bool]:
    """(the grids coarse to fine, timed out).

    The grid the time limit cuts keeps its finished cells and ends the list.

    Raises:
        InputError: the limit ran out before the first task finished.
    """
    grids: list[OptimalGrid] = []
    timed_out = False
    for size, centres in zip(settings.sizes, candidates):
        grid = _grid(mech, spec, settings, floor_value, centres, size, dims,
                     _remaining(engine, deadline), report)
        if grid is None or grid.cells < grid.requested:
            timed_out = True
            if grid is not None and grid.cells:
                grids.append(grid)
            break
        grids.append(grid)
    if not grids:
        raise InputError(
            f"the time limit (time_limit={engine.time_limit:g} s) ran out before the first "
            f"task of {settings.chunk} targets finished; give a longer one",
            parameter="time_limit")
    return grids, timed_out


def _adaptive_levels(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings,
                     floor_value: float, g: OptimalGrid, dims: int, engine: EngineOptions,
                     deadline: Deadline, report: Any) -> tuple[list[Refinement], bool]:
    """(the adaptive levels below the finest grid ``g``, timed out).

    A level the time limit cuts is left out.
    """
    levels: list[Refinement] = []
    leaves = _leaves(mech, settings, dims, g.size, g.centres, g.reachable, g.best)
    for _ in range(settings.adapt):
        step = _refine(mech, spec, settings, floor_value, leaves, dims,
                       _remaining(engine, deadline), report)
        if step is None:
            return levels, True
        level, leaves = step
        levels.append(level)
    return levels, False


def _region(settings: OptimalSettings) -> str:
    """The region of the cells, in words."""
    if settings.slice is None:
        return "the workspace"
    return f"the plane {settings.slice[0]} = {settings.slice[1]:g} m"


def _span(tips: np.ndarray, dims: int) -> str:
    """Where the joint-space samples' tips lie, per axis, in words."""
    lo, hi = tips[:, :dims].min(axis=0), tips[:, :dims].max(axis=0)
    return ", ".join(f"{a} in [{lo[k]:.3g}, {hi[k]:.3g}] m" for k, a in enumerate(AXES[:dims]))


def _no_candidates(settings: OptimalSettings, tips: np.ndarray, dims: int) -> str:
    """Why a region holds no candidate cell: the samples' reach."""
    return (f"{_region(settings)} holds no cell of the reach: no tip of the "
            f"{settings.samples:,} joint-space samples lies within half a cell of it (the "
            f"tips span {_span(tips, dims)}); give a plane inside the reach")


def _none_reachable(res: OptimalMap, tips: np.ndarray, time_limit: float | None) -> str:
    """Why a finished map is refused: none of its cells is reachable.

    ``time_limit``: the limit that stopped the map (None: it finished).
    """
    g = res.grid
    if time_limit is not None:
        return (f"the time limit (time_limit={time_limit:g} s) ran out before a reachable "
                f"cell was found ({g.cells:,} of the {g.requested:,} cells of {g.size:g} m "
                "measured); give a longer one")
    what = ("with the orientation " + ",".join(f"{v:g}" for v in res.orientation)
            if res.orientation is not None else
            "with the tool axis " + ",".join(f"{v:.3g}" for v in res.tool_axis)
            if res.tool_axis is not None else "by the tip")
    region = ("the workspace" if res.slice is None else
              f"the plane {res.slice[0]} = {res.slice[1]:g} m")
    return (f"{region} holds no reachable cell: none of its {g.cells:,} cells of {g.size:g} "
            f"m is reached {what} inside the joint limits (the joint-space samples' tips "
            f"span {_span(tips, res.dims)}); give a plane, an orientation or a tool axis "
            "inside the reach")


def _remaining(engine: EngineOptions, deadline: Deadline) -> EngineOptions | None:
    """The engine with the time left of the run's limit (None: none is left)."""
    if not deadline.limited:
        return engine
    left = deadline.remaining()
    return replace(engine, time_limit=left) if left > 0 else None


def _check_coarsest(settings: OptimalSettings, tips: np.ndarray, dims: int) -> None:
    """Refuse a ``refine`` whose coarsest cells are larger than the workspace.

    Such a grid's few cells have their centres outside the reach (stop 37's audit:
    ``--refine 12`` on a 3 m planar arm made grids of 102.4 m cells, none reachable, and a
    summary of NaN).

    Raises:
        InputError: the coarsest cell edge above the sampled tips' largest extent.
    """
    extent = float(np.max(np.ptp(tips[:, :dims], axis=0)))
    sizes = settings.sizes
    if sizes[0] <= extent:
        return
    most = sum(1 for s in sizes if s <= extent)
    if most == 0:  # the finest cells alone are larger than the workspace
        raise InputError(f"cells of {settings.cell:g} m are larger than the workspace "
                         f"({extent:.3g} m across the sampled tips); give cell below that",
                         parameter="cell")
    raise InputError(
        f"refine {settings.refine} makes the coarsest cells {sizes[0]:g} m, larger than the "
        f"workspace ({extent:.3g} m across the sampled tips); give refine at most "
        f"{most} for cells of {settings.cell:g} m", parameter="refine")


def _check_work(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings,
                floor: float, candidates: list[np.ndarray], engine: EngineOptions) -> None:
    """Refuse grids whose targets are estimated above ``max_work`` (no time limit only).

    The estimate is the targets of every uniform grid times the CPU seconds of a target,
    timed on targets spread over the finest grid's (a pilot,
    :func:`~fault_tolerance.engine.budget.pilot_cost`); the adaptive levels come on top, and
    with r >= 2 the neighbour seeding (up to a fifth of a grid's cost: planar 4R, Panda).

    Raises:
        ProblemTooLarge: over the limit: names the estimate, the limit and a cell edge
            that fits.
    """
    if engine.time_limit is None:
        limit = MAX_WORK if engine.max_work is None else engine.max_work
        per_cell = settings.rolls if settings.tool_axis is not None else 1
        count = per_cell * sum(len(c) for c in candidates)
        targets, _, _ = cell_targets(candidates[-1], mech.task, settings)

        def run(size: int) -> None:
            rows = np.unique(np.linspace(0, len(targets) - 1, size).round().astype(int))
            optimize_targets(mech, targets[rows], floor, settings.seeds, settings.seed)

        cost = pilot_cost(run, len(targets), group=settings.chunk, seconds=PILOT_SECONDS)
        dims = 2 if settings.slice is not None or mech.task.startswith("planar") else 3
        cell = settings.cell * (count * cost / limit) ** (1 / dims)
        check_work(Estimate(count, cost, "targets"), limit, parameter="max_work",
                   what=f"a per-point map of {count:,} targets ({len(candidates)} grid(s) "
                   f"down to cells of {settings.cell:g} m)",
                   fewer=f"ask for cells of {cell:.2g} m or more, fewer grids or a slice")


def _grid(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings, floor: float,
          centres: np.ndarray, size: float, dims: int, engine: EngineOptions | None,
          report: Any) -> OptimalGrid | None:
    """One grid: its candidate cells' targets on the engine, the per-cell best.

    With a time limit the grid holds the cells whose targets all finished (``cells`` <
    ``requested``); None when the limit left no time for it.
    """
    if engine is None:
        return None
    start = time.perf_counter()
    reachable, best, q, rolls = _evaluate(mech, spec, settings, floor, centres, size,
                                          engine, report)
    requested, centres = len(centres), centres[: len(best)]
    sig, w = np.full(len(centres), np.nan), np.full(len(centres), np.nan)
    ok = ~np.isnan(best)
    if ok.any():
        wc = worst_case(mech, q[ok], max_failures=1)
        sig[ok], w[ok] = wc.sigma_min, wc.manipulability
    fraction, error, edge = _leaves(mech, settings, dims, size, centres, reachable,
                                    best).fraction()
    return OptimalGrid(size=size, centres=centres, reachable=reachable, best=best, q=q,
                       roll=rolls, sigma_min=sig, manipulability=w, fraction=fraction,
                       error=error, boundary=edge, seconds=time.perf_counter() - start,
                       requested_cells=requested)


def _leaves(mech: Mechanism, settings: OptimalSettings, dims: int, size: float,
            centres: np.ndarray, reachable: np.ndarray, best: np.ndarray) -> Leaves:
    """The cells of a uniform grid as the lattice its fraction and adaptive levels read."""
    index = cell_index(centres, size, free_axes(dims, settings.slice))
    return Leaves.of_grid(size, index, reachable, _above(mech, settings, best))


def _above(mech: Mechanism, settings: OptimalSettings, best: np.ndarray) -> np.ndarray:
    """(V,) cells whose best rho_1 reaches the threshold times the bound (9)."""
    level = settings.threshold * bound(mech.n, mech.r, 1)
    return np.nan_to_num(best, nan=-1.0) >= level


def _refine(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings, floor: float,
            leaves: Leaves, dims: int, engine: EngineOptions | None, report: Any
            ) -> tuple[Refinement, Leaves] | None:
    """One adaptive level: the boundary cells of ``leaves`` split and evaluated (:mod:`.adapt`).

    None when the time limit left no time for it or cut it (a level is whole or left out).
    """
    if engine is None:
        return None
    start = time.perf_counter()
    axes = free_axes(dims, settings.slice)
    split = split_cells(leaves, settings.adapt_workspace)
    size = 0.5 * leaves.size
    centres = cell_centres(children(leaves.index[split]), size, axes, settings.slice)
    reachable, best, q, rolls = _evaluate(mech, spec, settings, floor, centres, size,
                                          engine, report)
    if len(best) < len(centres):
        return None
    nxt = leaves.refined(split, reachable, _above(mech, settings, best))
    fraction, error, edge = nxt.fraction()
    level = Refinement(size=size, split=int(split.sum()), centres=centres,
                       reachable=reachable, best=best, q=q, roll=rolls,
                       leaves=len(nxt.index), reachable_leaves=int(nxt.reachable.sum()),
                       fraction=fraction, error=error, boundary=edge,
                       seconds=time.perf_counter() - start)
    return level, nxt


def _evaluate(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings,
              floor: float, centres: np.ndarray, size: float, engine: EngineOptions,
              report: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(reachable, best, q, roll) per cell: the cells' targets as tasks on the engine.

    The arrays hold the first cells whose targets all finished: every cell without a time
    limit, a prefix of them when the limit stopped the engine.
    """
    targets, cell_of, roll = cell_targets(centres, mech.task, settings)
    plan = OptimalPlan(robot=spec, targets=targets, chunk=settings.chunk, floor=floor,
                       seeds=settings.seeds, seed=settings.seed,
                       cannot_fail=tuple(mech.cannot_fail))
    task = (functools.partial(optimal_chunk, plan) if spec is not None
            else functools.partial(optimal_chunk_with, mech, plan))
    parts: list[TargetOptima] = []
    counted = [0]

    def tick(done: int, total: int, **info: Any) -> None:
        chunk = int(info["chunk"])
        counted[0] += len(targets[chunk * plan.chunk: (chunk + 1) * plan.chunk])
        report(counted[0], len(targets), unit="targets", cell=size)

    deadline = Deadline.after(engine.time_limit)
    if not engine.in_process:  # compiled here, where it is seen, then cached for the workers
        from fault_tolerance.batch.compiled import prepare_engine

        prepare_engine()
    engine.run(task, range(plan.tasks), progress=tick,
               consume=lambda _pos, part: parts.append(part))
    if mech.r >= 2 and parts and sum(len(p.value) for p in parts) == len(targets):
        index = cell_index(centres, size, free_axes(2 if mech.task.startswith("planar") else 3,
                                                    settings.slice))
        parts = [_seeded(mech, spec, plan, _merged(parts), index, engine, deadline)]
    return _per_cell(len(centres), mech.n, cell_of, roll, parts)


def _merged(parts: list[TargetOptima]) -> TargetOptima:
    """The tasks' optima as one :class:`TargetOptima` (copies)."""
    return TargetOptima(*(np.concatenate([getattr(p, name) for p in parts]) for name in
                          ("reachable", "value", "q", "components")))


def _seeded(mech: Mechanism, spec: RobotSpec | None, plan: OptimalPlan, out: TargetOptima,
            index: np.ndarray, engine: EngineOptions, deadline: Deadline) -> TargetOptima:
    """``out`` after neighbour seeding (:mod:`.neighbours`) on the cells' lattice ``index``.

    Each round's tasks run on the engine; none starts once ``deadline`` (the grid's) passed.
    """
    def empty() -> TargetOptima:
        return TargetOptima(np.zeros(0, bool), np.zeros(0), np.zeros((0, mech.n)),
                            np.zeros(0, np.int64))

    def run(rows: np.ndarray, starts: np.ndarray) -> TargetOptima:
        sub = replace(plan, targets=plan.targets[rows], starts=starts)
        left = _remaining(engine, deadline)
        if left is None:
            return empty()
        task = (functools.partial(optimal_chunk, sub) if spec is not None
                else functools.partial(optimal_chunk_with, mech, sub))
        got: list[TargetOptima] = []
        left.run(task, range(sub.tasks), consume=lambda _pos, part: got.append(part))
        return _merged(got) if got else empty()

    seed_from_neighbours(run, neighbour_table(index), len(plan.targets) // len(index),
                         out.value, out.q, out.reachable)
    return out


def _per_cell(V: int, n: int, cell_of: np.ndarray, roll: np.ndarray,
              parts: list[TargetOptima]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """(reachable, best, q, roll) per cell: the best of each cell's targets (its rolls).

    ``parts`` are the finished tasks, in order: a prefix of the targets (the time limit
    may stop the engine early). A cell counts once all its targets are in (``cell_of`` is
    nondecreasing: a cell's targets are consecutive); the arrays hold those cells, the
    first ones.
    """
    reach = np.concatenate([p.reachable for p in parts]) if parts else np.zeros(0, bool)
    value = np.concatenate([p.value for p in parts]) if parts else np.zeros(0)
    qs = np.concatenate([p.q for p in parts]) if parts else np.zeros((0, n))
    done = len(value)
    V = V if done == len(cell_of) else int(cell_of[done])  # the cells all of whose targets ran
    kept = int(np.searchsorted(cell_of, V))  # their targets
    cell_of, roll = cell_of[:kept], roll[:kept]
    reach, value, qs = reach[:kept], value[:kept], qs[:kept]
    reachable = np.zeros(V, bool)
    np.logical_or.at(reachable, cell_of, reach)
    order = np.lexsort((-np.nan_to_num(value, nan=-np.inf), cell_of))  # best target first
    first = order[np.r_[True, cell_of[order][1:] != cell_of[order][:-1]]] if V else order
    best, q, rolls = np.full(V, np.nan), np.full((V, n), np.nan), np.zeros(V)
    best[cell_of[first]], q[cell_of[first]] = value[first], qs[first]
    rolls[cell_of[first]] = roll[first]
    return reachable, best, q, rolls
