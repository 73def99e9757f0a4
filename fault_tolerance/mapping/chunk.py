"""One chunk task of a map (:class:`ChunkPlan`): configurations -> kernel -> partial reductions.

A task loads the mechanism once per process (:meth:`RobotSpec.cached
<fault_tolerance.robot.spec.RobotSpec.cached>`), draws chunk c of the samples from (seed, c)
alone (:func:`fault_tolerance.sampling.points.chunk_configurations`), evaluates the batch
kernel, bins the tip positions and returns partial reductions (:mod:`.reductions`,
:mod:`.voxels`, :mod:`fault_tolerance.failures.mapstats`), never raw samples.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import WorstCase, concatenate, worst_case_jacobians
from fault_tolerance.core.invariant import present
from fault_tolerance.failures.model import FailureModel
from fault_tolerance.mapping.reductions import joint_stats
from fault_tolerance.mapping.voxels import voxel_keys, voxel_stats
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.points import chunk_configurations

__all__ = ["MAX_GROUP", "TASK_CONFIGURATIONS", "ChunkPlan", "chunk_partial", "chunk_with",
           "evaluate",
           "merge_partials", "task_group", "warm_worker"]

#: Configurations per engine task: the chunks of a task are reduced and merged on the
#: worker (:func:`fault_tolerance.engine.chunks.grouped`), so that the driver merges one
#: partial per task; 2^18 is 0.1-0.3 s of compiled work, against a Dask task overhead of
#: ~5-10 ms (under 5 %).
TASK_CONFIGURATIONS = 2**18
#: Chunks per task at most (maps of small chunks keep several tasks to share out).
MAX_GROUP = 8

#: Kernel sub-chunk when the Jacobian columns are rescaled (a length scale).
_KERNEL_CHUNK = 4096


@dataclass(frozen=True)
class ChunkPlan:
    """Everything a task needs besides the chunk index (small, picklable).

    Attributes:
        robot: the robot's :class:`~fault_tolerance.robot.spec.RobotSpec` (each worker
            loads it once), or None for a mechanism handed in process.
        lower, upper: the sampled joint box.
        seed, chunk_size, samples: fix the configurations of every chunk.
        max_failures: K.
        voxel: voxel edge, metres.
        planar: bin (x, y) squares instead of (x, y, z) cubes.
        floor: dexterity floor on w(J).
        levels: (K,) per f, the worst-case rho counted in ``JointStats.at_levels``.
        failure: the :class:`~fault_tolerance.failures.model.FailureModel`.
        thresholds: per level f = 1..K, the keep-probability threshold (with probabilities).
        free_excluded: joints whose free-swinging rho is 0 at every pilot configuration
            (left out of ``free_worst_kept``).
        cannot_fail: columns of the joints that cannot fail (the failure model's
            :meth:`~fault_tolerance.failures.model.FailureModel.cannot_fail_columns`).
    """

    robot: RobotSpec | None
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    seed: int
    chunk_size: int
    samples: int
    max_failures: int
    voxel: float
    planar: bool
    floor: float
    levels: tuple[float, ...] = ()
    failure: FailureModel = field(default_factory=FailureModel)
    thresholds: tuple[float, ...] | None = None
    free_excluded: tuple[int, ...] = ()
    cannot_fail: tuple[int, ...] = ()

    @property
    def failure_models(self) -> bool:
        """True when the chunks also reduce the failure-model series."""
        return self.failure.extended


def evaluate(mech: Mechanism, qs: np.ndarray, max_failures: int,
             exclude: tuple[int, ...] = (), tips: bool = False) -> WorstCase:
    """The kernel's :class:`WorstCase` of ``qs`` (prismatic columns in the mechanism's unit).

    ``exclude``: the columns that cannot fail. ``tips``: with the tip positions, from the
    kernel's own forward pass.
    """
    if mech.column_scale is None:
        return worst_case(mech, qs, max_failures=max_failures, exclude=exclude,
                          tip_positions=tips)
    parts = [worst_case_jacobians(mech.jacobians(qs[i: i + _KERNEL_CHUNK]), max_failures,
                                  exclude=exclude)
             for i in range(0, len(qs), _KERNEL_CHUNK)]
    wc = concatenate(parts)
    return dataclasses.replace(wc, tip_positions=mech.tip_positions(qs)) if tips else wc


def chunk_partial(plan: ChunkPlan, chunk: int, mech: Mechanism | None = None) -> tuple:
    """The partial reductions of chunk ``chunk`` (a task of the engine).

    (JointStats, VoxelStats), and a third item, the
    :class:`~fault_tolerance.failures.mapstats.FailureMapStats`, when the plan asks for
    failure models. ``mech``: the mechanism (default: the plan's robot, loaded once per
    process).
    """
    if mech is None:
        mech = present(plan.robot, "a plan without a robot runs with its mechanism").cached()
    qs = chunk_configurations(np.array(plan.lower), np.array(plan.upper), plan.seed, chunk,
                              plan.chunk_size, plan.samples)
    wc = evaluate(mech, qs, plan.max_failures, plan.cannot_fail, tips=True)
    tips = present(wc.tip_positions, "evaluate(tips=True)")[:, : 2 if plan.planar else 3]
    out: tuple[Any, ...] = (
        joint_stats(wc, mech.n, np.array(plan.levels) if plan.levels else None),
        voxel_stats(tips, wc.worst[:, 0], wc.manipulability, plan.floor, plan.voxel))
    if plan.failure_models:
        from fault_tolerance.failures.mapstats import chunk_failure_stats

        out += (chunk_failure_stats(mech, qs, wc, plan.failure, plan.max_failures,
                                    voxel_keys(tips, plan.voxel),
                                    tuple(plan.free_excluded), tuple(plan.cannot_fail)),)
    return out


def chunk_with(mech: Mechanism, plan: ChunkPlan, chunk: int) -> tuple:
    """:func:`chunk_partial` of a mechanism handed in process (the plan has no robot)."""
    return chunk_partial(plan, chunk, mech)


def merge_partials(a: tuple, b: tuple) -> tuple:
    """Two partials of :func:`chunk_partial` merged (``a``'s chunks first: sums in order)."""
    return tuple(x.merge(y) for x, y in zip(a, b))


def task_group(plan: ChunkPlan) -> int:
    """Chunks per engine task: up to TASK_CONFIGURATIONS configurations and MAX_GROUP chunks.

    From the chunk size alone (never the backend, nor the number of samples), so that the
    merged result is the same bits on every backend, and the finished prefix of a
    time-limited map (whole tasks) is the map of that many samples.
    """
    return max(1, min(MAX_GROUP, TASK_CONFIGURATIONS // plan.chunk_size))


def warm_worker(plan: ChunkPlan) -> None:
    """A Dask worker's warm-up for ``plan`` (:mod:`fault_tolerance.engine.warmup`).

    The mechanism and, when the plan's chunks run compiled, the compiled kernel.
    """
    from fault_tolerance.batch import compiled

    if plan.robot is None:
        return
    if runs_compiled(plan, plan.robot.cached()):
        compiled.prepare()


def runs_compiled(plan: ChunkPlan, mech: Mechanism) -> bool:
    """Whether the plan's chunks run the compiled kernel.

    Judged on a chunk's real length, ``min(chunk_size, samples)`` (stop 37's audit: a
    2000-sample map on 2 workers had each worker compile, for minutes, a kernel its
    chunks below :data:`~fault_tolerance.batch.compiled.COMPILED_MIN_BATCH` never ran).
    """
    from fault_tolerance.batch import compiled

    return compiled.compiled_for(min(plan.chunk_size, plan.samples), plan.max_failures, mech.m,
                                 plan.cannot_fail)
