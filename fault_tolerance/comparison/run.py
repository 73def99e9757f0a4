"""``ft.compare``: several robots on the same measures, one table and one figure.

Per robot (:func:`summarize`): a sampled map (:func:`fault_tolerance.mapping.run_map`: the
CDF of the worst rho_1 over joint space, its certified quantiles, the best post-failure
manipulability, the weak joint, the structural zero sets) and a per-point optimal map
(:func:`fault_tolerance.mapping.optimal.run_optimal_map`) with the same tool orientation in
every robot's base frame and the same cell grid (the common frame): the fraction and the
volume of the reachable cells where the best configuration keeps rho_1 >= the level.
The defaults (20,000 samples, 0.2 m cells) answer for three 7-joint arms in about two
minutes on two cores.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from fault_tolerance.comparison.result import Comparison, RobotSummary
from fault_tolerance.comparison.robots import robot_of
from fault_tolerance.core.analysis import bound
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import (
    InputError,
    NotRedundantError,
    ProblemTooLarge,
    rename_parameter,
)
from fault_tolerance.mapping.optimal.run import run_optimal_map
from fault_tolerance.mapping.optimal.settings import OptimalSettings
from fault_tolerance.mapping.result import QUANTILES
from fault_tolerance.mapping.run import run_map
from fault_tolerance.mapping.settings import MapSettings

__all__ = ["CELL", "LEVEL", "SAMPLES", "compare", "summarize"]

#: Default joint-space samples per robot and per-point cell edge (m).
SAMPLES, CELL = 20_000, 0.2
#: Default level: worst-case rho_1 >= 0.1 (issue 25's user question).
LEVEL = 0.1
#: How to compare planar arms, which compare (the spatial task, volumes in m^3) cannot take.
PLANAR_ARMS = ("to compare planar arms, map each in its task: "
               "map {name} --task planar --optimize --orientation THETA (or --task "
               "planar-position; ft.optimal_map(..., task='planar'))")
#: Default tool orientation of the per-point maps: pointing down (roll pi).
DOWN = (float(np.pi), 0.0, 0.0)


def summarize(name: str, samples: int, seed: int, level: float, cell: float,
              orientation: tuple[float, ...], engine: EngineOptions,
              progress: Progress | None = None) -> tuple[RobotSummary, dict]:
    """The :class:`RobotSummary` of one robot and its per-point cell table.

    ``level``: the rho_1 counted, the same for every robot (its fraction of each robot's
    bound (9) is the maps' threshold). ``engine.time_limit`` bounds both maps together.
    ``progress``: the maps' reports, their stages prefixed with the robot's name.
    """
    start = time.perf_counter()
    spec = robot_of(name)
    mech = spec.cached()
    threshold = min(1.0, level / bound(mech.n, mech.r, 1))
    def report(stage: str) -> Progress | None:
        return None if progress is None else functools.partial(_staged, progress,
                                                                f"{name} {stage}")

    res = run_map(spec, MapSettings(samples, 1, seed, cell, threshold), engine=engine,
                  progress=report("sampled map"))
    if engine.time_limit is not None:  # the per-point map gets what the sampled one left
        left = engine.time_limit - (time.perf_counter() - start)
        engine = dataclasses.replace(engine, time_limit=max(left, 1e-3))
    opt = run_optimal_map(spec, OptimalSettings(cell=cell, orientation=orientation,
                                                threshold=threshold, samples=samples,
                                                seed=seed),
                          floor=DexterityFloor(None), engine=engine,
                          progress=report("per-point map"))
    lvl, g = res.levels[0], opt.grid
    q = dict(zip(QUANTILES, lvl.quantiles))
    weak = int(np.argmax(lvl.worst_fraction))
    ok = ~np.isnan(g.best)
    top = int(np.nanargmax(np.where(ok, g.best, -1.0))) if ok.any() else 0
    cells = opt.tables()["cells"]
    summary = RobotSummary(
        name=name, robot=res.robot, n=res.n, m=res.m, joint_names=res.joint_names,
        bound=lvl.bound, mean=lvl.mean, q05=q[0.05], median=q[0.5], q95=q[0.95],
        joint_fraction=lvl.fraction_at_threshold, best_post_failure=lvl.best_post_failure,
        weak_joint=res.joint_names[weak], weak_share=float(lvl.worst_fraction[weak]),
        structural=res.critical_joints, cdf=lvl.cdf(), region_fraction=g.fraction,
        region_error=g.error, reachable_cells=int(g.reachable.sum()),
        region_volume=float(np.sum(np.nan_to_num(g.best, nan=-1.0) >= level)) * g.size ** 3,
        region_volume_error=float(g.error) * int(g.reachable.sum()) * g.size ** 3,
        region_median=float(np.median(g.best[ok])) if ok.any() else float("nan"),
        best_cell=g.centres[top].copy(), best_value=float(g.best[top]) if ok.any() else
        float("nan"), cell_values=np.sort(g.best[ok]), seconds=time.perf_counter() - start,
        timed_out=bool(res.timed_out or opt.timed_out))
    return summary, cells


def _staged(progress: Progress, label: str, done: int, total: int, **info: Any) -> None:
    """``progress`` of one robot's map under the stage ``label`` (the robot and the map).

    The map's own stage, if it has one, follows the label.
    """
    stage = info.pop("stage", None)
    progress(done, total, stage=label if not stage else f"{label} {stage}", **info)


def _in_compare_terms(e: InputError, name: str, done: str, time_limit: float | None
                      ) -> InputError:
    """A map's refusal as compare's: the given time limit, the cell for the voxel."""
    if e.parameter == "time_limit":  # the given limit, not the time left of it
        return InputError(f"the time limit (time_limit={time_limit:g} s) ran out in {name}'s "
                          f"maps before their first results ({done}); give a longer one",
                          parameter="time_limit")
    if e.parameter == "voxel":  # the sampled map's voxel is compare's cell: name it so
        return InputError(rename_parameter(str(e), "voxel", "cell"), parameter="cell")
    return e


def _whose(name: str, e: ProblemTooLarge) -> ProblemTooLarge:
    """A work-estimate refusal ``e`` of robot ``name``, its message headed by the name."""
    return ProblemTooLarge(f"{name}: {e}", count=e.count, limit=e.limit, parameter=e.parameter)


def compare(robots: Sequence[str], *, samples: int = SAMPLES, cell: float = CELL,
            orientation: Any = DOWN, level: float = LEVEL, seed: int = 0,
            workers: int | None = None, scheduler: str | None = None,
            time_limit: float | None = None, max_work: float | None = None,
            progress: Progress | None = None) -> Comparison:
    """Compare robots (names, files or arm spellings such as ``pr2-left-arm``).

    Args:
        robots: two or more robots.
        samples: joint-space samples per robot (the CDF and the per-point map's region).
        cell: the per-point map's cell edge, metres.
        orientation: the tool orientation (roll, pitch, yaw, rad) of the per-point maps.
        level: the worst-case rho_1 counted by the fractions and the volume, the same for
            every robot (default 0.1, issue 25's level).
        seed: the samples' seed.
        workers: run on a local Dask cluster of this many workers (default in process).
        scheduler: run on an existing Dask cluster (``tcp://HOST:PORT``).
        time_limit: seconds for the whole comparison: each robot's maps get what is left
            (labelled ``timed_out`` when cut), robots not started are left out.
        max_work: the estimated CPU seconds each robot's maps may take without a time
            limit (default :data:`~fault_tolerance.engine.budget.MAX_WORK`).
        progress: ``progress(done, total, unit="robots")`` after each robot, and each
            robot's maps' reports (their ``stage`` prefixed with the robot's name).

    Raises:
        InputError: fewer than two robots, a robot given twice, or bad settings.
    """
    from fault_tolerance.robot.loaders import name_list

    names = list(name_list(robots, "robots", comma=False))  # one string is one robot
    if len(names) < 2:
        raise InputError(f"compare needs two or more robots (a list of names or files), got "
                         f"{len(names)}{'' if not names else f': {names[0]!r}'}",
                         parameter="robots")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InputError(f"compare needs different robots; {', '.join(repeated)} is given "
                         "more than once", parameter="robots")
    report = check_progress(progress)
    if not (isinstance(level, (int, float, np.number)) and 0 < level <= 1):
        raise InputError(f"level must be a rho in (0, 1], got {level!r}", parameter="level")
    OptimalSettings(cell=cell)  # the cell edge, checked as compare's own ("cell ...")
    settings = MapSettings(samples, 1, seed, cell, 0.5)  # checks the numbers
    for name in names:  # every robot loads, and is redundant for its task, before any work
        mech = robot_of(name).cached()
        if mech.r < 1:
            raise NotRedundantError(mech.n, mech.m, hint=f"{name}: compare needs robots "
                                    f"redundant in the spatial task ({mech.n} joints, m = "
                                    f"{mech.m}); {PLANAR_ARMS.format(name=name)}")
    axes = OptimalSettings(cell=cell, orientation=orientation)
    if axes.orientation is None:
        raise InputError("compare needs a fixed tool orientation (roll, pitch, yaw in rad; "
                         f"default {DOWN})", parameter="orientation")
    EngineOptions(workers, scheduler, time_limit=time_limit, max_work=max_work)  # checks
    deadline = Deadline.after(time_limit)
    orientation = tuple(axes.orientation)
    rows, tables = [], {}
    for k, name in enumerate(names):
        left = deadline.remaining() if deadline.limited else None
        if left is not None and left <= 0:
            break  # the robots after this one are left out (Comparison.timed_out)
        engine = EngineOptions(workers, scheduler, time_limit=left, max_work=max_work)
        try:
            summary, cells = summarize(name, settings.samples, settings.seed, float(level),
                                       settings.voxel, orientation, engine,
                                       None if progress is None else report)
        except ProblemTooLarge as e:  # a work estimate: say whose
            raise _whose(name, e) from e
        except InputError as e:
            raise _in_compare_terms(e, name, f"{k} of the {len(names)} robots done",
                                    time_limit) from e
        rows.append(summary)
        tables[name] = cells
        report(k + 1, len(names), unit="robots")
    if len(rows) < 2:
        raise InputError(f"the time limit (time_limit={time_limit:g} s) ran out after "
                         f"{len(rows)} of the {len(names)} robots; compare needs two: give a "
                         "longer one", parameter="time_limit")
    return Comparison(robots=tuple(rows), samples=settings.samples, seed=settings.seed,
                      level=float(level), cell=settings.voxel,
                      orientation=orientation, cells=tables, requested=tuple(names))
