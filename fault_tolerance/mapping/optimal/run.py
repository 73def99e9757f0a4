"""``map --optimize``: the per-point optimal map, grid by grid, in process or on Dask.

:func:`optimal_map` is the keyword API over :func:`run_optimal_map`: the mechanism is
analyzed in the cells' task (:func:`~.settings.optimal_task`), the candidate cells come from
the map's joint-space samples (:mod:`.cells`), the default dexterity floor is the map's
(:func:`fault_tolerance.mapping.plan.pilot_floor`: 0.1 x the median w(J) of the first 4096
samples, in the cells' task), and each grid's targets run as tasks of
:data:`~.settings.OptimalSettings.chunk` targets on the engine
(:meth:`~fault_tolerance.engine.options.EngineOptions.run`), merged in task order (so the
result is the same on any backend). A cell's value is the best over its targets (its rolls
about a tool axis).
"""

from __future__ import annotations

import functools
import time
from dataclasses import replace
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.invariant import present
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.mapping.chunk import ChunkPlan
from fault_tolerance.mapping.optimal.adapt import Leaves, split_cells
from fault_tolerance.mapping.optimal.cells import (
    candidate_cells,
    cell_targets,
    near_reachable,
    region_tips,
)
from fault_tolerance.mapping.optimal.chunk import OptimalPlan, optimal_chunk, optimal_chunk_with
from fault_tolerance.mapping.optimal.lattice import (
    cell_centres,
    cell_index,
    children,
    free_axes,
)
from fault_tolerance.mapping.optimal.optimum import TargetOptima
from fault_tolerance.mapping.optimal.result import OptimalGrid, OptimalMap, Refinement
from fault_tolerance.mapping.optimal.settings import AXES, OptimalSettings, optimal_task
from fault_tolerance.mapping.plan import pilot_floor
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.points import CHUNK_SIZE

__all__ = ["optimal_map", "run_optimal_map"]


def optimal_map(source: Any, *, cell: float = 0.05, orientation: Any = None,
                tool_axis: Any = None, rolls: int = 8, slice: Any = None,
                threshold: float = 0.5, refine: int = 1, adapt: int = 0,
                adapt_workspace: bool = False, samples: int = 100_000,
                seeds: int = 32, seed: int = 0, min_manipulability: float | None = None,
                task: str = "spatial", tip: str | None = None, joints: Any = None,
                package_dirs: tuple[str, ...] = (), workers: int | None = None,
                scheduler: str | None = None, progress: Progress | None = None) -> OptimalMap:
    """The per-point optimal map of a robot (see :class:`~.settings.OptimalSettings`).

    ``source`` is a robot name or file (as :func:`fault_tolerance.load`, with ``task``,
    ``tip``, ``joints``, ``package_dirs``) or a loaded mechanism (in process only);
    ``min_manipulability`` the dexterity floor (None: the map's default rule, 0: none);
    ``workers``/``scheduler`` the Dask backend; ``progress(done, total, unit="targets")``.

    Raises:
        InputError: bad settings, a robot without kinematics, an orientation the task
            cannot take.
        NotRedundantError: the cells' task is not redundant.
    """
    settings = OptimalSettings(cell=cell, orientation=orientation, tool_axis=tool_axis,
                               rolls=rolls, slice=slice, threshold=threshold, refine=refine,
                               adapt=adapt, adapt_workspace=adapt_workspace,
                               samples=samples, seeds=seeds, seed=seed)
    robot = source if isinstance(source, Mechanism) else RobotSpec.of(
        source, tip=tip, joints=joints, task=task, package_dirs=package_dirs)
    return run_optimal_map(robot, settings, floor=DexterityFloor(min_manipulability),
                           engine=EngineOptions(workers, scheduler), progress=progress)


def _mechanism(robot: RobotSpec | Mechanism, settings: OptimalSettings, engine: EngineOptions
               ) -> tuple[Mechanism, RobotSpec | None]:
    """The mechanism in the cells' task, and its spec (None: a mechanism in process)."""
    if isinstance(robot, Mechanism):
        if not engine.in_process:
            raise InputError("a loaded Mechanism runs in process only; pass its source name "
                             "or file to run on a Dask cluster")
        if not robot.has_kinematics:
            raise InputError(f"{robot.name} has a constant Jacobian: no cells to map")
        return robot.with_task(optimal_task(robot.task, settings)), None
    spec = replace(robot.absolute(), task=optimal_task(robot.task, settings))
    mech = spec.cached()
    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has a constant Jacobian: no cells to map")
    return mech, spec


def run_optimal_map(robot: RobotSpec | Mechanism, settings: OptimalSettings | None = None, *,
                    floor: DexterityFloor | None = None, engine: EngineOptions | None = None,
                    progress: Progress | None = None) -> OptimalMap:
    """The per-point optimal map over option values (see :func:`optimal_map`)."""
    settings = settings or OptimalSettings()
    engine = engine or EngineOptions()
    report = check_progress(progress)
    mech, spec = _mechanism(robot, settings, engine)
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
    grids: list[OptimalGrid] = []
    for size in settings.sizes:
        grids.append(_grid(mech, spec, settings, floor_value, tips, size,
                           dims, engine, report, grids[-1] if grids else None))
    levels: list[Refinement] = []
    if settings.adapt:
        g = grids[-1]
        leaves = _leaves(mech, settings, dims, g.size, g.centres, g.reachable, g.best)
    for _ in range(settings.adapt):
        level, leaves = _refine(mech, spec, settings, floor_value, leaves, dims, engine,
                                report)
        levels.append(level)
    return OptimalMap(
        robot=mech.name, task=mech.task, joint_names=tuple(mech.joint_names), n=mech.n,
        m=mech.m, dims=dims, orientation=settings.orientation, tool_axis=settings.tool_axis,
        rolls=settings.rolls, slice=settings.slice, threshold=settings.threshold,
        bound=bound(mech.n, mech.r, 1), floor=floor_value,
        floor_rule=floor.rule, method="traced" if mech.r == 1 else "ascent",
        seeds=settings.seeds, seed=settings.seed, samples=settings.samples, grids=tuple(grids),
        refinements=tuple(levels))


def _grid(mech: Mechanism, spec: RobotSpec | None, settings: OptimalSettings, floor: float,
          tips: np.ndarray, size: float, dims: int, engine: EngineOptions,
          report: Any, coarse: OptimalGrid | None = None) -> OptimalGrid:
    """One grid: candidate cells, their targets on the engine, the per-cell best.

    After a coarser grid only the cells near its reachable ones are candidates
    (:func:`~.cells.near_reachable`).
    """
    start = time.perf_counter()
    centres = candidate_cells(tips, size, dims, settings.slice)
    if coarse is not None:
        centres = centres[near_reachable(centres, coarse.centres, coarse.reachable,
                                         coarse.size, dims)]
    reachable, best, q, rolls = _evaluate(mech, spec, settings, floor, centres, size,
                                          engine, report)
    sig, w = np.full(len(centres), np.nan), np.full(len(centres), np.nan)
    ok = ~np.isnan(best)
    if ok.any():
        wc = worst_case(mech, q[ok], max_failures=1)
        sig[ok], w[ok] = wc.sigma_min, wc.manipulability
    fraction, error, edge = _leaves(mech, settings, dims, size, centres, reachable,
                                    best).fraction()
    return OptimalGrid(size=size, centres=centres, reachable=reachable, best=best, q=q,
                       roll=rolls, sigma_min=sig, manipulability=w, fraction=fraction,
                       error=error, boundary=edge, seconds=time.perf_counter() - start)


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
            leaves: Leaves, dims: int, engine: EngineOptions, report: Any
            ) -> tuple[Refinement, Leaves]:
    """One adaptive level: the boundary cells of ``leaves`` split and evaluated (:mod:`.adapt`)."""
    start = time.perf_counter()
    axes = free_axes(dims, settings.slice)
    split = split_cells(leaves, settings.adapt_workspace)
    size = 0.5 * leaves.size
    centres = cell_centres(children(leaves.index[split]), size, axes, settings.slice)
    reachable, best, q, rolls = _evaluate(mech, spec, settings, floor, centres, size,
                                          engine, report)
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
    """(reachable, best, q, roll) per cell: the cells' targets as tasks on the engine."""
    targets, cell_of, roll = cell_targets(centres, mech.task, settings)
    plan = OptimalPlan(robot=spec, targets=targets, chunk=settings.chunk, floor=floor,
                       seeds=settings.seeds, seed=settings.seed)
    task = (functools.partial(optimal_chunk, plan) if spec is not None
            else functools.partial(optimal_chunk_with, mech, plan))
    parts: list[TargetOptima] = []
    counted = [0]

    def tick(done: int, total: int, **info: Any) -> None:
        chunk = int(info["chunk"])
        counted[0] += len(targets[chunk * plan.chunk: (chunk + 1) * plan.chunk])
        report(counted[0], len(targets), unit="targets", cell=size)

    engine.run(task, range(plan.tasks), progress=tick,
               consume=lambda _pos, part: parts.append(part))
    return _per_cell(len(centres), mech.n, cell_of, roll, parts)


def _per_cell(V: int, n: int, cell_of: np.ndarray, roll: np.ndarray,
              parts: list[TargetOptima]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray]:
    """(reachable, best, q, roll) per cell: the best of each cell's targets (its rolls)."""
    reach = np.concatenate([p.reachable for p in parts]) if parts else np.zeros(0, bool)
    value = np.concatenate([p.value for p in parts]) if parts else np.zeros(0)
    qs = np.concatenate([p.q for p in parts]) if parts else np.zeros((0, n))
    reachable = np.zeros(V, bool)
    np.logical_or.at(reachable, cell_of, reach)
    order = np.lexsort((-np.nan_to_num(value, nan=-np.inf), cell_of))  # best target first
    first = order[np.r_[True, cell_of[order][1:] != cell_of[order][:-1]]] if V else order
    best, q, rolls = np.full(V, np.nan), np.full((V, n), np.nan), np.zeros(V)
    best[cell_of[first]], q[cell_of[first]] = value[first], qs[first]
    rolls[cell_of[first]] = roll[first]
    return reachable, best, q, rolls
