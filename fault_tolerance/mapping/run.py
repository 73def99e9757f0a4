"""``ft.map``: global fault tolerance over sampled joint space and the workspace.

:func:`map` is the keyword API; it builds the option values and calls :func:`run_map`, which
plans (:func:`~fault_tolerance.mapping.plan.plan_map`: the checks, the joint box, the failure
model, the floor), executes the chunk tasks (:func:`~fault_tolerance.mapping.chunk.chunk_partial`,
one per chunk of (seed, c)) on the engine, reduces their partials in chunk order
(:class:`MapReduction`) and assembles the :class:`~fault_tolerance.mapping.result.MapResult`.
The partials are merged in chunk order, so the result is bitwise identical in process, on a
local Dask cluster and on a remote one, for any number of workers.

Dexterity floor: ``best_floor`` per voxel counts only samples with w(J) >= the floor. The
default floor is :data:`~fault_tolerance.mapping.plan.FLOOR_FRACTION` times the median w(J)
of a deterministic pilot sample (the first
:data:`~fault_tolerance.mapping.plan.PILOT_SAMPLES` configurations of chunk 0);
``min_manipulability`` overrides it (0 disables).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from fault_tolerance.core.floor import DexterityFloor
from fault_tolerance.core.invariant import present
from fault_tolerance.core.validate import short_int
from fault_tolerance.engine.options import MAX_CHUNK, EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError
from fault_tolerance.failures.model import FailureMode, FailureModel
from fault_tolerance.failures.zero_sets import StructuralZeros, structural_zeros
from fault_tolerance.mapping.chunk import (
    ChunkPlan,
    chunk_partial,
    chunk_with,
    evaluate,
    merge_partials,
    runs_compiled,
    task_group,
    warm_worker,
)
from fault_tolerance.mapping.plan import FLOOR_FRACTION, PILOT_SAMPLES, plan_map
from fault_tolerance.mapping.reductions import JointStats
from fault_tolerance.mapping.result import MapResult, WorkspaceMap, build_levels, distributions
from fault_tolerance.mapping.settings import VOXEL, MapSettings
from fault_tolerance.mapping.voxels import VoxelStats, empty_voxels
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec, check_no_load_options
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.points import CHUNK_SIZE, chunk_count, chunk_size_of

__all__ = [
    "FLOOR_FRACTION", "MAX_CHUNK", "PILOT_SAMPLES", "VOXEL", "ChunkPlan", "MapReduction",
    "chunk_partial", "evaluate", "map", "run_map",
]


def map(
    source: Any,
    *,
    samples: int = 100_000,
    max_failures: int = 1,
    seed: int = 0,
    voxel: float = VOXEL,
    task: str | None = None,
    tip: str | None = None,
    joints: Any = None,
    package_dirs: tuple[str, ...] = (),
    transpose: bool = False,
    length_scale: float | None = None,
    threshold: float = 0.5,
    min_manipulability: float | None = None,
    chunk_size: int = CHUNK_SIZE,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    failure_mode: str | FailureMode = FailureMode.LOCKED,
    probabilities: Any = None,
    rho_min: Any = None,
    time_limit: float | None = None,
    max_work: float | None = None,
    exclude_failures: Any = None,
) -> MapResult:
    """Map the fault tolerance of a robot over its joint space and workspace.

    The keyword layer of :func:`run_map`: the arguments become its option values.

    Args:
        source: a robot name or file (as for :func:`fault_tolerance.load`), or a loaded
            :class:`~fault_tolerance.Mechanism` (in process only).
        samples: configurations (scrambled Sobol within the joint limits, +-pi for
            unlimited revolute joints).
        max_failures: K: statistics for f = 1..K failed joints.
        seed: sampling seed; chunk c depends on (seed, c) alone.
        voxel: voxel edge, metres (squares in x, y for ``task="planar"``).
        task: task space (``"planar"`` bins squares in x, y); None: a loaded Mechanism's
            own, ``"spatial"`` for a source name or file.
        tip: tip frame of a URDF arm.
        joints: joints to analyze (default: the chain to the tip).
        package_dirs: mesh directories of a URDF.
        transpose: a Jacobian CSV is stored as J^T (rejected: map needs kinematics).
        length_scale: metres per radian; prismatic Jacobian columns are multiplied by it
            (None: the mechanism's, 1 for a loaded source).
        threshold: the workspace summary counts voxels whose best rho_1 is at least this
            fraction of bound (9).
        min_manipulability: dexterity floor on w(J) for the per-voxel ``best_floor``
            (default: see :func:`~fault_tolerance.mapping.plan.pilot_floor`; 0 disables).
        chunk_size: configurations per task (changes the samples, not their distribution).
        workers: run on a local Dask cluster of this many worker processes.
        scheduler: run on an existing Dask cluster (``tcp://HOST:PORT``).
        progress: called as ``progress(done, total, unit="configurations")`` as chunks
            finish (:mod:`fault_tolerance.engine.progress`).
        failure_mode: ``"free"`` or ``"both"`` add the distribution of the worst
            free-swinging rho over single failures (needs link inertias).
        probabilities: (n,) per-joint failure probabilities: add the distribution of the
            expected rho given one failure (:mod:`fault_tolerance.failures.mapstats`)
            and of the probability of keeping rho >= rho_min.
        rho_min: the keep-probability threshold: one number in [0, 1], one per level
            f = 1..K, or None for 0.5 x the bound (9) of each level (as
            :func:`fault_tolerance.failures.failure_probabilities`); needs probabilities.
        time_limit: seconds; the map stops taking new chunks then and returns the finished
            prefix (``timed_out``, ``requested``; identical to a map of that many samples).
        max_work: CPU seconds of estimated work allowed without a time limit (default
            :data:`~fault_tolerance.engine.budget.MAX_WORK`; the estimate is ``samples``
            times the cost of a configuration measured on a pilot chunk).
        exclude_failures: names of joints that cannot fail (a brake, a joint assumed
            reliable): every worst case is over the failed sets without them.

    Returns:
        A frozen :class:`MapResult`.

    Raises:
        InputError: bad arguments, a source without kinematics, joints without limits.
        ProblemTooLarge: the estimated work is above ``max_work`` (and no ``time_limit``).
    """
    settings = MapSettings(samples, max_failures, seed, voxel, threshold)
    engine = EngineOptions(workers, scheduler, chunk_size, time_limit, max_work)
    floor = DexterityFloor(min_manipulability)
    failure = FailureModel.of(failure_mode, probabilities, rho_min, exclude_failures)
    robot: RobotSpec | Mechanism
    check_no_load_options(source, tip=tip, joints=joints, package_dirs=package_dirs,
                          transpose=transpose)
    if isinstance(source, Mechanism):
        mech = source if task is None else source.with_task(task)
        robot = mech if length_scale is None else mech.with_length_scale(length_scale)
    else:
        robot = RobotSpec.of(source, tip=tip, joints=joints, task=task or "spatial",
                             package_dirs=package_dirs, transpose=transpose,
                             length_scale=length_scale)
    return run_map(robot, settings, failure=failure, floor=floor, engine=engine,
                   progress=progress)


def run_map(robot: RobotSpec | Mechanism, settings: MapSettings | None = None, *,
            failure: FailureModel | None = None, floor: DexterityFloor | None = None,
            engine: EngineOptions | None = None, progress: Progress | None = None
            ) -> MapResult:
    """The map of a robot over option values (see :func:`map` for each).

    Args:
        robot: a :class:`~fault_tolerance.robot.spec.RobotSpec` (loaded once per process,
            on any engine) or a loaded mechanism (in process only).
        settings: samples, K, seed, voxel, threshold (default :class:`MapSettings`()).
        failure: the failure model (default: locked joints, no probabilities).
        floor: the dexterity floor of ``best_floor`` (default: the pilot rule).
        engine: where the chunks run and their size (default: in process).
        progress: ``progress(done, total, unit="configurations")``.

    Raises:
        InputError: a mechanism on a Dask cluster, a robot that cannot be mapped.
    """
    settings = settings or MapSettings()
    engine = engine or EngineOptions()
    report = check_progress(progress)
    if isinstance(robot, Mechanism):
        if not engine.in_process:
            raise InputError("a loaded Mechanism runs in process only; pass its source name "
                             "or file to run on a Dask cluster")
        mech, spec = robot, None
    else:
        mech, spec = robot.cached(), robot.absolute()
    plan, floor = plan_map(mech, spec, settings, failure or FailureModel(),
                           DexterityFloor(None) if floor is None else floor, engine)
    # before any chunk: a task the arm is singular in everywhere fails here, not at the end
    structural = structural_zeros(mech, plan.max_failures, exclude=plan.cannot_fail)
    engine.check_work(functools.partial(_pilot, mech, plan), plan.samples,
                      unit="configurations", group=plan.chunk_size, parameter="samples",
                      what=f"a map of {short_int(plan.samples, commas=True)} configurations")
    if not engine.in_process and runs_compiled(plan, mech):
        # compiled here first, where "compiling..." reaches the user; the workers then
        # load it from the cache instead of each compiling it at once, unseen
        from fault_tolerance.batch import compiled

        compiled.prepare()
    task = (functools.partial(chunk_partial, plan) if spec is not None
            else functools.partial(chunk_with, mech, plan))
    reduction = MapReduction(plan, report, structural)
    engine.run(task, range(chunk_count(plan.samples, plan.chunk_size)),
               progress=reduction.tick, consume=reduction.consume, merge=merge_partials,
               group=task_group(plan),
               warm=None if spec is None else functools.partial(warm_worker, plan))
    if reduction.joint is None:  # the time limit passed before the first chunk
        raise InputError(
            f"the time limit (time_limit={engine.time_limit:g} s) ran out before the first "
            f"chunk of {plan.chunk_size:,} configurations finished; give a longer one, or "
            f"smaller chunks (chunk_size={max(plan.chunk_size // 8, 1)}, say)",
            parameter="time_limit")
    return reduction.result(mech, settings, floor)


def _pilot(mech: Mechanism, plan: ChunkPlan, size: int) -> None:
    """The work of ``size`` configurations of ``plan`` (one chunk; the work estimate's pilot)."""
    chunk_partial(replace(plan, samples=size, chunk_size=size), 0, mech)


@dataclass
class MapReduction:
    """The partials of a map's chunks merged in chunk order, and the progress they make.

    Attributes:
        plan: the map's plan.
        report: the checked progress callback.
        structural: the failure sets zero at every configuration (decided before the chunks).
        joint, voxels, failures: the merged joint-space, voxel and failure-model partials.
        done: configurations finished.
    """

    plan: ChunkPlan
    report: Any
    structural: StructuralZeros
    joint: JointStats | None = None
    voxels: VoxelStats = field(default_factory=empty_voxels)
    failures: Any = None
    done: int = 0

    def consume(self, _pos: int, part: tuple) -> None:
        """Merge one task's partials (called in task order; a task's chunks are merged)."""
        if self.joint is None:
            self.joint, self.voxels = part[:2]
            self.failures = part[2] if len(part) > 2 else None
            return
        merged = merge_partials((self.joint, self.voxels, self.failures)[:len(part)], part)
        self.joint, self.voxels = merged[:2]
        if len(part) > 2:
            self.failures = merged[2]

    def tick(self, done: int, total: int, **info: Any) -> None:
        """Report the configurations of the finished chunk ``info["chunk"]`` (any order).

        ``done`` and ``total`` count chunks; configurations are reported instead.
        """
        chunk = info["chunk"]
        self.done += chunk_size_of(chunk, self.plan.chunk_size, self.plan.samples)
        self.report(self.done, self.plan.samples, unit="configurations")

    def result(self, mech: Mechanism, settings: MapSettings, floor: DexterityFloor
               ) -> MapResult:
        """The :class:`MapResult` of the merged partials."""
        from fault_tolerance.failures.mapstats import summarize

        stats, plan, structural = self.joint, self.plan, self.structural
        stats = present(stats, "at least one chunk (run_map refuses a map of none)")
        sig, w = distributions(stats)
        bounds = worst_case(mech, mech.q0, max_failures=plan.max_failures).bounds
        return MapResult(
            robot=mech.name, task=mech.task, tip=mech.tip_frame,
            cannot_fail=tuple(mech.joint_names[i] for i in plan.cannot_fail),
            joint_names=tuple(mech.joint_names), n=mech.n,
            m=mech.m, samples=stats.samples, seed=plan.seed, chunk_size=plan.chunk_size,
            lower=np.array(plan.lower), upper=np.array(plan.upper),
            length_scale=float(mech.length_scale),
            singular_fraction=stats.singular / stats.samples,
            levels=build_levels(stats, mech.n, bounds, structural), structural=structural,
            critical_fraction=stats.critical / max(stats.regular, 1),
            sigma_min=sig, manipulability=w, floor=plan.floor, floor_rule=floor.rule,
            threshold=settings.threshold,
            workspace=WorkspaceMap.from_stats(self.voxels, plan.voxel, 2 if plan.planar else 3),
            stats=stats,
            failure_models=None if self.failures is None else summarize(
                self.failures, plan.failure, tuple(mech.joint_names), stats.regular,
                plan.thresholds, plan.free_excluded),
            requested=plan.samples, timed_out=stats.samples < plan.samples,
        )
