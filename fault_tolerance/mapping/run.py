"""``ft.map``: global fault tolerance over sampled joint space and the workspace.

The samples are split into chunks (:func:`fault_tolerance.sampling.chunk_configurations`:
chunk c from (seed, c) alone); each chunk is one engine task that
loads the mechanism once per process (:func:`fault_tolerance.engine.chunks.cached`, keyed by the
source spec), evaluates the batch kernel, bins the tip positions and returns partial
reductions (:mod:`.reductions`, :mod:`.voxels`), never raw samples. The partials are
merged in chunk order, so the result is bitwise identical in process, on a local Dask
cluster and on a remote one, for any number of workers.

Dexterity floor: ``best_floor`` per voxel counts only samples with w(J) >= the floor. The
default floor is :data:`FLOOR_FRACTION` times the median w(J) of a deterministic pilot
sample (the first :data:`PILOT_SAMPLES` configurations of chunk 0); the search issue's
own floor may replace this rule later. ``min_manipulability`` overrides it (0 disables).
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import concatenate, worst_case_jacobians
from fault_tolerance.core.analysis import bound
from fault_tolerance.core.validate import check_problem_size
from fault_tolerance.engine import chunks as engine
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError
from fault_tolerance.mapping.reductions import JointStats, joint_stats
from fault_tolerance.mapping.result import MapResult, WorkspaceMap, build_levels, distributions
from fault_tolerance.mapping.voxels import VoxelStats, empty_voxels, voxel_stats
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.points import (
    CHUNK_SIZE,
    chunk_configurations,
    chunk_count,
    chunk_size_of,
    pilot_points,
)

#: Default dexterity floor: this fraction of the median w(J) of the pilot sample.
FLOOR_FRACTION = 0.1
#: Configurations of the pilot sample that sets the default floor.
PILOT_SAMPLES = 4096
#: Default voxel edge, metres.
VOXEL = 0.05
#: Largest chunk: its configurations, tips and per-sample results are in memory at once.
MAX_CHUNK = 2**20
#: Kernel sub-chunk when the Jacobian columns are rescaled (``length_scale``).
_KERNEL_CHUNK = 4096


@dataclass(frozen=True)
class ChunkPlan:
    """Everything a task needs besides the chunk index (small, picklable).

    Attributes:
        spec: the :func:`fault_tolerance.load` arguments as sorted (name, value) pairs.
        lower, upper: the sampled joint box.
        seed, chunk_size, samples: fix the configurations of every chunk.
        max_failures: K.
        voxel: voxel edge, metres.
        planar: bin (x, y) squares instead of (x, y, z) cubes.
        floor: dexterity floor on w(J).
        length_scale: metres per radian; prismatic Jacobian columns are multiplied by it.
        levels: (K,) per f, the worst-case rho counted in ``JointStats.at_levels``.
        failure_mode: ``"locked"``, ``"free"`` or ``"both"`` (:mod:`fault_tolerance.failures`).
        probabilities: per-joint failure probabilities, or ``None``.
        rho_min: per level f = 1..K, the keep-probability threshold (with probabilities).
        free_excluded: joints whose free-swinging rho is 0 at every pilot configuration
            (left out of ``free_worst_kept``).
    """

    spec: tuple | None
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    seed: int
    chunk_size: int
    samples: int
    max_failures: int
    voxel: float
    planar: bool
    floor: float
    length_scale: float
    levels: tuple[float, ...] = ()
    failure_mode: str = "locked"
    probabilities: tuple[float, ...] | None = None
    rho_min: tuple[float, ...] | None = None
    free_excluded: tuple[int, ...] = ()

    @property
    def failure_models(self) -> bool:
        """True when the chunks also reduce the failure-model series."""
        return self.failure_mode != "locked" or self.probabilities is not None


def _load_spec(spec: tuple, geometry: bool = False) -> Any:
    """The mechanism of a source spec, without its meshes unless ``geometry``.

    A map needs the kinematics only: the Panda loads in 6 ms instead of 0.5 s, in process
    and in every Dask worker.
    """
    from fault_tolerance.robot.loaders import load

    kwargs = dict(spec)
    return load(kwargs.pop("source"), geometry=geometry, **kwargs)


def evaluate(mech: Any, qs: np.ndarray, max_failures: int, length_scale: float = 1.0,
             tips: bool = False):
    """The kernel's :class:`WorstCase` of ``qs``, prismatic columns scaled by ``length_scale``.

    ``tips``: with the tip positions, from the kernel's own forward pass.
    """
    prismatic = np.array([t == "prismatic" for t in mech.joint_types])
    if length_scale == 1.0 or not prismatic.any():
        return worst_case(mech, qs, max_failures=max_failures, tip_positions=tips)
    scale = np.where(prismatic, float(length_scale), 1.0)
    parts = [worst_case_jacobians(mech.jacobians(qs[i: i + _KERNEL_CHUNK]) * scale, max_failures)
             for i in range(0, len(qs), _KERNEL_CHUNK)]
    wc = concatenate(parts)
    return dataclasses.replace(wc, tip_positions=mech.tip_positions(qs)) if tips else wc


def chunk_partial(plan: ChunkPlan, chunk: int, mech: Any = None) -> tuple:
    """The partial reductions of chunk ``chunk`` (a task of the engine).

    (JointStats, VoxelStats), and a third item, the
    :class:`~fault_tolerance.failures.mapstats.FailureMapStats`, when the plan asks for
    failure models.
    """
    if mech is None:
        mech = engine.cached(("mechanism", plan.spec), lambda: _load_spec(plan.spec))
    qs = chunk_configurations(np.array(plan.lower), np.array(plan.upper), plan.seed, chunk,
                              plan.chunk_size, plan.samples)
    wc = evaluate(mech, qs, plan.max_failures, plan.length_scale, tips=True)
    tips = wc.tip_positions[:, : 2 if plan.planar else 3]
    out = (joint_stats(wc, mech.n, np.array(plan.levels) if plan.levels else None),
           voxel_stats(tips, wc.worst[:, 0], wc.manipulability, plan.floor, plan.voxel))
    if plan.failure_models:
        from fault_tolerance.failures.mapstats import chunk_failure_stats
        from fault_tolerance.mapping.voxels import voxel_keys

        out += (chunk_failure_stats(mech, qs, wc, plan.failure_mode, plan.probabilities,
                                    plan.length_scale, plan.rho_min, plan.max_failures,
                                    voxel_keys(tips, plan.voxel), plan.free_excluded),)
    return out


def _spec(source: Any, tip, joints, task, package_dirs, transpose) -> tuple:
    text = str(source)
    p = Path(text).expanduser()
    if p.is_file():
        text = str(p.resolve())
    return tuple(sorted({
        "source": text, "tip": tip, "joints": tuple(joints) if joints else None, "task": task,
        "package_dirs": tuple(str(Path(d).resolve()) for d in package_dirs),
        "transpose": bool(transpose)}.items()))


def load_cached(source: Any, tip: str | None = None, joints: Any = None,
                task: str = "spatial", package_dirs: tuple[str, ...] = (),
                transpose: bool = False) -> Any:
    """The mechanism of a source spec, loaded once per process (shared with :func:`map`).

    Its meshes are not loaded (:func:`load_with_geometry` gives them, for a picture).
    """
    spec = _spec(source, tip, joints, task, package_dirs, transpose)
    return engine.cached(("mechanism", spec), lambda: _load_spec(spec))


def load_with_geometry(source: Any, tip: str | None = None, joints: Any = None,
                       task: str = "spatial", package_dirs: tuple[str, ...] = (),
                       transpose: bool = False) -> Any:
    """The mechanism of a source spec with its meshes (the ``--html`` page draws them)."""
    return _load_spec(_spec(source, tip, joints, task, package_dirs, transpose), geometry=True)


def default_floor(mech: Any, plan: ChunkPlan) -> tuple[float, str]:
    """The default dexterity floor and a sentence saying how it was chosen."""
    size = min(PILOT_SAMPLES, plan.samples, plan.chunk_size)
    qs = chunk_configurations(np.array(plan.lower), np.array(plan.upper), plan.seed, 0,
                              plan.chunk_size, plan.samples)[:size]
    wc = evaluate(mech, qs, 1, plan.length_scale)
    w = wc.manipulability[~wc.singular]
    median = float(np.median(w)) if w.size else 0.0
    return FLOOR_FRACTION * median, (
        f"{FLOOR_FRACTION:g} x the median w(J), {median:.4g}, of the first {size} samples")


def _check(samples, max_failures, voxel, threshold, chunk_size, seed, length_scale) -> None:
    def integer(v):
        return isinstance(v, (int, np.integer)) and not isinstance(v, bool)

    if not integer(samples) or samples < 1:
        raise InputError(f"samples must be an integer >= 1, got {samples!r}", parameter="samples")
    if not integer(max_failures) or max_failures < 1:
        raise InputError(f"max_failures must be an integer >= 1, got {max_failures!r}",
                         parameter="max_failures")
    if not integer(chunk_size) or not 1 <= chunk_size <= MAX_CHUNK:
        raise InputError(f"chunk_size must be an integer in [1, {MAX_CHUNK}] (a chunk's "
                         f"configurations are held in memory at once), got {chunk_size!r}",
                         parameter="chunk_size")
    if not integer(seed) or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}", parameter="seed")
    for name, value in (("voxel", voxel), ("threshold", threshold),
                        ("length_scale", length_scale)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise InputError(f"{name} must be a number, got {value!r}")
    if not (np.isfinite(voxel) and voxel > 0):
        raise InputError(f"voxel must be a positive size in metres, got {voxel!r}")
    if not (np.isfinite(threshold) and 0 <= threshold <= 1):
        raise InputError(f"threshold must be a fraction of the bound in [0, 1], got {threshold!r}")
    if not (np.isfinite(length_scale) and length_scale > 0):
        raise InputError(f"length_scale must be positive (metres per radian), got {length_scale!r}")


def map(
    source: Any,
    *,
    samples: int = 100_000,
    max_failures: int = 1,
    seed: int = 0,
    voxel: float = VOXEL,
    task: str = "spatial",
    tip: str | None = None,
    joints: Any = None,
    package_dirs: tuple[str, ...] = (),
    transpose: bool = False,
    length_scale: float = 1.0,
    threshold: float = 0.5,
    min_manipulability: float | None = None,
    chunk_size: int = CHUNK_SIZE,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    failure_mode: str = "locked",
    probabilities: Any = None,
    rho_min: Any = None,
) -> MapResult:
    """Map the fault tolerance of a robot over its joint space and workspace.

    Args:
        source: a robot name or file (as for :func:`fault_tolerance.load`), or a loaded
            :class:`~fault_tolerance.Mechanism` (in process only).
        samples: configurations (scrambled Sobol within the joint limits, +-pi for
            unlimited revolute joints).
        max_failures: K: statistics for f = 1..K failed joints.
        seed: sampling seed; chunk c depends on (seed, c) alone.
        voxel: voxel edge, metres (squares in x, y for ``task="planar"``).
        task: task space (``"planar"`` bins squares in x, y).
        tip: tip frame of a URDF arm.
        joints: joints to analyze (default: the chain to the tip).
        package_dirs: mesh directories of a URDF.
        transpose: a Jacobian CSV is stored as J^T (rejected: map needs kinematics).
        length_scale: metres per radian; prismatic Jacobian columns are multiplied by it.
        threshold: the workspace summary counts voxels whose best rho_1 is at least this
            fraction of bound (9).
        min_manipulability: dexterity floor on w(J) for the per-voxel ``best_floor``
            (default: see :func:`default_floor`; 0 disables).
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

    Returns:
        A frozen :class:`MapResult`.

    Raises:
        InputError: bad arguments, a source without kinematics, joints without limits.
    """
    from fault_tolerance.robot.mechanism import Mechanism

    _check(samples, max_failures, voxel, threshold, chunk_size, seed, length_scale)
    report = check_progress(progress)
    if isinstance(source, Mechanism):
        mech, spec = source, None
        if workers is not None or scheduler is not None:
            raise InputError("a loaded Mechanism runs in process only; pass its source name "
                             "or file to run on a Dask cluster")
        if task != "spatial" and task != mech.task:
            mech = mech.with_task(task)
    else:
        spec = _spec(source, tip, joints, task, package_dirs, transpose)
        mech = engine.cached(("mechanism", spec), lambda: _load_spec(spec))
    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has a constant Jacobian and no tip "
                         "position to map; map needs a kinematic chain (URDF, DH or robot name)")
    if mech.r < 1:
        from fault_tolerance.errors import NotRedundantError

        raise NotRedundantError(mech.n, mech.m)
    if max_failures > mech.n:
        raise InputError(f"max_failures must be <= n = {mech.n}, got {max_failures}",
                         parameter="max_failures")
    check_problem_size(mech.n, mech.m, int(max_failures))  # before any sample is drawn
    probs = _check_failure_models(mech, failure_mode, probabilities)
    thresholds = None
    if probs is not None:
        from fault_tolerance.failures.mapstats import default_thresholds

        thresholds = default_thresholds(mech, int(max_failures), rho_min)
    elif rho_min is not None:
        raise InputError("rho_min is the threshold of the keep probability; it needs "
                         "failure probabilities", parameter="rho_min")
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    plan = ChunkPlan(spec=spec, lower=tuple(lo.tolist()), upper=tuple(hi.tolist()),
                     seed=int(seed), chunk_size=int(chunk_size), samples=int(samples),
                     max_failures=int(max_failures), voxel=float(voxel),
                     planar=mech.task == "planar", floor=0.0, length_scale=float(length_scale),
                     levels=tuple(float(threshold) * bound(mech.n, mech.r, f)
                                  for f in range(1, int(max_failures) + 1)),
                     failure_mode=failure_mode, probabilities=probs, rho_min=thresholds)
    if failure_mode != "locked":
        from fault_tolerance.failures.structural import PILOT, structural_free_critical

        plan = ChunkPlan(**{**plan.__dict__, "free_excluded": structural_free_critical(
            mech, pilot_points(box, PILOT, int(seed)))})
    if min_manipulability is None:
        floor, rule = default_floor(mech, plan)
    else:
        if not (np.isfinite(min_manipulability) and min_manipulability >= 0):
            raise InputError(f"min_manipulability must be >= 0, got {min_manipulability!r}")
        floor, rule = float(min_manipulability), "given"
    plan = ChunkPlan(**{**plan.__dict__, "floor": float(floor)})
    fn = functools.partial(chunk_partial, plan) if spec is not None else functools.partial(
        _chunk_with, mech, plan)
    state: dict[str, Any] = {"joint": None, "voxels": empty_voxels(), "done": 0, "fail": None}

    def consume(_pos: int, part: tuple) -> None:
        js, vs = part[:2]
        state["joint"] = js if state["joint"] is None else state["joint"].merge(js)
        state["voxels"] = state["voxels"].merge(vs)
        if len(part) > 2:
            state["fail"] = part[2] if state["fail"] is None else state["fail"].merge(part[2])

    def tick(_done: int, _chunks: int, chunk: int, **_info: Any) -> None:
        state["done"] += chunk_size_of(chunk, plan.chunk_size, plan.samples)
        report(state["done"], plan.samples, unit="configurations")

    engine.map_chunks(fn, range(chunk_count(samples, chunk_size)), workers=workers,
                      scheduler=scheduler, progress=tick, consume=consume)
    stats: JointStats = state["joint"]
    bounds = worst_case(mech, mech.q0, max_failures=max_failures).bounds
    sig, w = distributions(stats)
    R = max(stats.regular, 1)
    return MapResult(
        robot=mech.name, task=mech.task, joint_names=tuple(mech.joint_names), n=mech.n,
        m=mech.m, samples=int(samples), seed=int(seed), chunk_size=int(chunk_size),
        lower=lo, upper=hi, length_scale=float(length_scale),
        singular_fraction=stats.singular / stats.samples,
        levels=build_levels(stats, mech.n, bounds), critical_fraction=stats.critical / R,
        sigma_min=sig, manipulability=w, floor=float(floor), floor_rule=rule,
        threshold=float(threshold),
        workspace=WorkspaceMap.from_stats(state["voxels"], voxel, 2 if plan.planar else 3),
        stats=stats,
        failure_models=None if state["fail"] is None else _summarize_failures(
            state["fail"], plan, mech, stats.regular),
    )


def _check_failure_models(mech: Any, failure_mode: str, probabilities: Any):
    """Validate the failure-model arguments early (before any chunk runs)."""
    from fault_tolerance.failures import FAILURE_MODES
    from fault_tolerance.failures.mapstats import single_failure_weights

    if failure_mode not in FAILURE_MODES:
        raise InputError(
            f"unknown failure mode {failure_mode!r}; valid: {', '.join(FAILURE_MODES)}")
    if failure_mode != "locked":
        mech.mass_matrix(mech.q0)  # ModelError for sources without inertias
    if probabilities is None:
        return None
    single_failure_weights(probabilities, mech.n, mech.joint_names)
    return tuple(float(v) for v in np.asarray(probabilities, dtype=float).reshape(-1))


def _summarize_failures(fail: Any, plan: ChunkPlan, mech: Any, regular: int) -> Any:
    from fault_tolerance.failures.mapstats import summarize

    return summarize(fail, plan.failure_mode, plan.probabilities, tuple(mech.joint_names),
                     regular, plan.rho_min, plan.free_excluded)


def _chunk_with(mech: Any, plan: ChunkPlan, chunk: int) -> tuple[JointStats, VoxelStats]:
    return chunk_partial(plan, chunk, mech)
