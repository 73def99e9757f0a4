"""``ft.ftw``: the failure-tolerant workspace of a redundant arm under artificial limits."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.core.validate import check_whole
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress
from fault_tolerance.errors import InputError, NotRedundantError, ProblemTooLarge
from fault_tolerance.failures.probabilities import check_probabilities
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.spec import RobotSpec, check_no_load_options
from fault_tolerance.workspaces.closed import DEFAULT_STEP_FRACTION, closed_form
from fault_tolerance.workspaces.engine_path import LATTICE_COORDS, ORIENTATION_VALUES, engine_parts
from fault_tolerance.workspaces.flags import limited
from fault_tolerance.workspaces.limits import artificial_limits, physical_limits
from fault_tolerance.workspaces.locked import locked_workspace, two_failures
from fault_tolerance.workspaces.optimize import optimize_area, optimize_completion, standby_joint
from fault_tolerance.workspaces.planar3r import Planar3R, planar3r_of
from fault_tolerance.workspaces.result import FTWResult, Measure, Optimization
from fault_tolerance.workspaces.tasks import check_failure_count, completion, task_points

#: Failure probability of every joint in the probability of task completion (``tasks``).
DEFAULT_FAILURE_PROBABILITY = 0.1
#: Inverse-kinematics seeds per cell of the engine path.
FTW_SEEDS = 32
#: Default lattice step of the engine path: planar (fraction of the reach), spatial (m).
PLANAR_CELLS, SPATIAL_STEP = 40, 0.05
#: Evaluation methods.
METHODS = ("auto", "closed form", "engine")


def load_arm(source: Any, task: str | None, tip: str | None = None, joints: Any = None,
             package_dirs: tuple[str, ...] = (), transpose: bool = False
             ) -> tuple[Mechanism, RobotSpec | None]:
    """(mechanism, its picklable spec or None) of a source name, file or loaded Mechanism."""
    check_no_load_options(source, tip=tip, joints=joints, package_dirs=package_dirs,
                          transpose=transpose)
    if isinstance(source, Mechanism):
        mech = source if task is None or task == source.task else source.with_task(task)
        return mech, None
    spec = RobotSpec.of(source, tip=tip, joints=joints, task=task or "spatial",
                        package_dirs=package_dirs, transpose=transpose).absolute()
    return spec.cached(), spec


def check_arm(mech: Mechanism) -> None:
    """Raise unless the arm has kinematics, a task with positions and redundancy.

    Raises:
        InputError: a Jacobian-only source, or the orientation task.
        NotRedundantError: r = 0 on the task.
    """
    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has a constant Jacobian and no "
                         "workspace; ftw needs a kinematic chain (URDF, DH or robot name)")
    if mech.task not in LATTICE_COORDS:
        raise InputError(f"ftw needs a task with a position (planar-position, planar, "
                         f"position or spatial), got {mech.task!r}", parameter="task")
    if mech.r < 1:
        raise NotRedundantError(mech.n, mech.m, "a failure-tolerant workspace needs a "
                                "redundant task: try the planar-position or position task")


def closed_form_arm(mech: Mechanism, physical: str, method: str) -> Planar3R | None:
    """The planar 3R closed form when it applies (no physical limits after a failure)."""
    if method not in METHODS:
        raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}",
                         parameter="method")
    if method == "engine":
        return None
    arm = planar3r_of(mech) if physical == "none" or not limited(mech) else None
    if arm is None and method == "closed form":
        raise InputError("the closed forms are those of a planar 3R on the planar-position "
                         "task without physical joint limits", parameter="method")
    return arm


def orientation_of(mech: Mechanism, orientation: Any) -> np.ndarray | None:
    """(K, k) the orientations of every cell (planar: theta; spatial: roll, pitch, yaw).

    One orientation (k,) or a set (K, k): the FTW at all of them.
    """
    k = ORIENTATION_VALUES[mech.task]
    if k == 0:
        if orientation is not None:
            raise InputError(f"the {mech.task} task has no orientation; orientation applies "
                             "to the spatial (roll,pitch,yaw) and planar (theta) tasks",
                             parameter="orientation")
        return None
    try:
        arr = np.asarray(np.zeros(k) if orientation is None else orientation, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if arr.size == 0 or arr.size % k or not np.all(np.isfinite(arr)):
        raise InputError(f"the {mech.task} task's orientation is {k} finite number(s) "
                         f"({'roll,pitch,yaw' if k == 3 else 'theta'}, rad), or rows of them",
                         parameter="orientation")
    return arr.reshape(-1, k)


#: The closed form's largest step h, as a fraction of the reach: at 4h ~ the reach the
#: quadrature's panels fall on the breakpoints and the areas at h, 2h, 4h agree whatever
#: their error (a stated error of 0).
MAX_STEP_FRACTION = 1 / 8
#: The closed form's smallest step h, as a fraction of the reach: the planar 3R of reach
#: 3 m took 4 s and 0.7 GB at h = 1e-4 m (reach / 30000), and both grow as 1 / h
#: (h = 1e-5 m: 51 s and 5.5 GB; 1e-9 m ran out of memory after 43 s).
MIN_STEP_FRACTION = 1 / 20000


def check_resolution(resolution: Any) -> float | None:
    """None or a positive finite step (m)."""
    if resolution is None:
        return None
    try:
        r = float(resolution)
    except (TypeError, ValueError):
        r = float("nan")
    if isinstance(resolution, bool) or not (np.isfinite(r) and r > 0):
        raise InputError(f"resolution must be a positive length in metres, got {resolution!r}",
                         parameter="resolution")
    return r


def check_closed_form_step(arm: Planar3R, resolution: float | None) -> None:
    """The closed form's radial step h (m): None, or in [reach x MIN, reach x MAX fraction].

    Raises:
        InputError: h above the reach x :data:`MAX_STEP_FRACTION` (the error estimate
            compares the areas at h, 2h and 4h).
        ProblemTooLarge: h below the reach x :data:`MIN_STEP_FRACTION` (its quadrature
            nodes, about 0.7 GB at the limit, grow as 1 / h).
    """
    if resolution is None:
        return
    if resolution > arm.reach * MAX_STEP_FRACTION:
        raise InputError(f"resolution must be at most the reach / "
                         f"{1 / MAX_STEP_FRACTION:g} = {arm.reach * MAX_STEP_FRACTION:.4g} m "
                         f"for the closed form (its error compares the areas at h, 2h and "
                         f"4h), got {resolution:g} m", parameter="resolution")
    finest = arm.reach * MIN_STEP_FRACTION
    if resolution < finest:
        raise ProblemTooLarge(
            f"resolution {resolution:g} m is finer than the reach / {1 / MIN_STEP_FRACTION:,g}"
            f" = {finest:.4g} m the closed form supports (its quadrature takes about "
            f"{arm.reach / resolution:,.3g} panels per set, memory and time growing as "
            f"1 / resolution); use resolution >= {finest:.4g} m (default reach / "
            f"{1 / DEFAULT_STEP_FRACTION:g})", count=int(min(arm.reach / resolution, 2**62)),
            limit=int(1 / MIN_STEP_FRACTION), parameter="resolution")


def evaluate(
    mech: Mechanism, spec: RobotSpec | None, limits: np.ndarray, physical: str,
    arm: Planar3R | None, resolution: float | None, orientation: np.ndarray | None,
    seeds: int, seed: int, workers: int | None, scheduler: str | None,
    progress: Progress | None,
) -> FTWResult:
    """The FTW result of fixed artificial limits (closed forms or the engine)."""
    t0 = time.perf_counter()
    phys = physical_limits(mech, physical)
    if arm is not None:
        check_closed_form_step(arm, resolution)
        parts = closed_form(arm, limits[:, 0], limits[:, 1], resolution)
        step = resolution or arm.reach * DEFAULT_STEP_FRACTION
        method = "closed form"
    else:
        step = resolution or (SPATIAL_STEP if LATTICE_COORDS[mech.task] == 3 else
                              _planar_step(mech))
        parts = engine_parts(mech, spec, limits, phys, physical, step, orientation, seeds,
                             seed, workers, scheduler, progress)
        method = "manifold engine"
    return FTWResult(
        robot=mech.name, task=mech.task, joint_names=tuple(mech.joint_names), method=method,
        artificial=limits.copy(), physical=phys, physical_mode=physical,
        dims=LATTICE_COORDS[mech.task], ftw=parts.ftw, pre=parts.pre, post=parts.post,
        boundary=parts.boundary, cells=parts.cells, resolution=float(step),
        seconds=time.perf_counter() - t0,
        notes=parts.notes + _empty_note(parts.ftw, parts.post, mech.joint_names))


def _empty_note(ftw: Measure, post: tuple[Measure, ...], names: Sequence[str]
                ) -> tuple[str, ...]:
    """Why an FTW is empty and what to do (audit 38: "0 m²" alone left users stuck)."""
    if ftw.upper > 0:
        return ()
    zero = [name for name, m in zip(names, post) if m.upper <= 0]
    its = "its artificial range A" if len(zero) == 1 else "their artificial ranges A"
    why = (f"no point stays reachable at every lock angle of {', '.join(zero)} within "
           f"{its}" if zero else
           "the post-failure parts of the joints do not overlap")
    return (f"the FTW is empty: {why}; narrow the artificial limits (--artificial or "
            "a --limits file; artificial= in ft.ftw) or let --optimize-limits "
            "(optimize_limits=True) choose them",)


def _planar_step(mech: Mechanism) -> float:
    """The default planar lattice step: the reach (DH link lengths, or 1 m) / PLANAR_CELLS."""
    dh = getattr(mech, "dh", None)
    reach = float(np.sum(np.hypot(dh["a"], dh["d"]))) if dh is not None else 1.0
    return reach / PLANAR_CELLS


def check_standby(standby: Any, design: bool, optimize_limits: bool, tasks: bool) -> None:
    """Refuse a standby joint where nothing uses it: it applies to the FTW area's optimization.

    Raises:
        InputError: ``standby`` without ``design`` or ``optimize_limits``, or with
            ``tasks`` (the probability of task completion has no standby joint).
    """
    if standby is None or design or (optimize_limits and not tasks):
        return
    raise InputError(f"standby (a joint held at one value before a failure) applies when the "
                     f"FTW area is optimized: with design, or with optimize_limits without "
                     f"tasks; got standby {standby!r} "
                     + ("with tasks" if tasks and not design else "without either"),
                     parameter="standby")


def optimized(mech: Mechanism, arm: Planar3R | None, design: bool, standby: Any,
              starts: int, seed: int, points: np.ndarray | None, probabilities: Any,
              max_failures: int) -> tuple[Planar3R, np.ndarray, Optimization]:
    """(arm, limits, optimization) of ``optimize_limits`` or ``design`` (planar 3R only)."""
    if arm is None:
        raise InputError("optimizing the artificial limits (and designs) needs the planar 3R's "
                         "closed forms: a planar 3R on the planar-position task without "
                         "physical limits (the manifold engine tests one cell in 5-300 ms)",
                         parameter="optimize_limits")
    if points is not None and not design:
        p = check_probabilities(probabilities, 3, mech.joint_names, one_for_all=True)
        opt, limits = optimize_completion(arm, points, p, max_failures, starts, seed)
        return arm, limits, opt
    if points is not None:
        raise InputError("a design maximizes the FTW area; give tasks without design",
                         parameter="design")
    opt, arm, limits = optimize_area(arm, design, standby_joint(mech, standby), starts, seed)
    return arm, limits, opt


def check_failure_probability(failure_probability: Any, tasks: bool) -> Any:
    """The failure probabilities of the task completion: the given ones, or the default.

    They weigh the probability of task completion only, so without ``tasks`` they are
    refused (as ``search`` refuses probabilities its objective does not use), not ignored.

    Raises:
        InputError: ``failure_probability`` given without ``tasks``.
    """
    if failure_probability is None:
        return DEFAULT_FAILURE_PROBABILITY
    if not tasks:
        raise InputError("failure_probability weighs the probability of task completion, "
                         "which needs task points (tasks=POINTS); give them or leave "
                         "failure_probability out", parameter="failure_probability")
    return failure_probability


def _check_options(artificial: Any, seeds: Any, seed: Any, standby: Any, design: bool,
                   optimize_limits: bool, tasks: bool, starts: Any) -> tuple[int, int]:
    """(seeds, seed) of :func:`ftw`, after the options that do not go together are refused.

    ``starts`` is checked whether or not anything is optimized, as the seeds are (stop 40's
    audit: ``--starts -1`` passed without a word when nothing was optimized).
    """
    from fault_tolerance.manifolds.inputs import check_seeds

    out = check_seeds(seeds, seed)
    check_whole(starts, "starts", 1)
    check_standby(standby, design, optimize_limits, tasks)
    if artificial is not None and (optimize_limits or design):
        raise InputError("the artificial limits are what optimize_limits and design find: "
                         "give limits to evaluate, or optimize them, not both",
                         parameter="artificial")
    return out


def _check_counts(mech: Mechanism, max_failures: Any, workers: Any, scheduler: Any) -> int:
    """K = ``max_failures`` in [0, n], checked with the engine options before work.

    Raises:
        InputError: K out of range or not a whole number; workers < 1, or both workers
            and scheduler (:class:`~fault_tolerance.engine.options.EngineOptions`).
    """
    EngineOptions(workers, scheduler)  # checks them as every engine caller does
    return check_failure_count(max_failures, mech.n)


def ftw(
    source: Any,
    artificial: Any = None,
    *,
    task: str | None = None,
    physical: str = "physical",
    resolution: float | None = None,
    orientation: Any = None,
    method: str = "auto",
    optimize_limits: bool = False,
    design: bool = False,
    standby: Any = None,
    starts: int = 12,
    tasks: Any = None,
    failure_probability: Any = None,
    max_failures: int = 1,
    locked: Any = None,
    seeds: int = FTW_SEEDS,
    seed: int = 0,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    tip: str | None = None,
    joints: Any = None,
    package_dirs: tuple[str, ...] = (),
    transpose: bool = False,
) -> FTWResult:
    """The failure-tolerant workspace FTW(A) of an arm under artificial limits A.

    FTW(A) = W(A) intersected with, for every joint i and every lock value c in A_i, the
    workspace W_i(c) of the arm with joint i locked at c and the others within their
    physical limits (docs/ftw.md).

    Args:
        source: a robot name, a file (URDF, DH table) or a loaded Mechanism.
        artificial: A: None (the physical limits), (n, 2) values (rad, m; a NaN or
            infinite end keeps the physical limit on that side, as ``-`` does in the text
            form), ``"a1:b1,..."``, or the ``os.PathLike`` of a ``joint,lower,upper`` file.
        task: the task space (default: the source's; a planar arm needs
            ``"planar-position"``).
        physical: ``"physical"`` (the joints' limits hold after a failure) or ``"none"``.
        resolution: the step h (m): the radial step of the planar 3R's quadrature, or the
            lattice step of the engine (default reach / 600, reach / 40, 0.05 m).
        orientation: the tool orientation of the spatial (roll, pitch, yaw) or planar
            (theta) task, or a set of them (K, k): the FTW at every one.
        method: ``"auto"`` (closed forms where they exist), ``"closed form"`` or ``"engine"``.
        optimize_limits: find the limits that maximize the FTW area (or, with ``tasks``,
            the probability of task completion): every distinct local optimum is in
            ``result.optimization`` and the result is the best one's FTW.
        design: optimize the link lengths (fixed total reach) and the limits together.
        standby: with ``design`` (or ``optimize_limits`` without ``tasks``): a joint held
            at one value before a failure, a joint name or a 1-based number.
        starts: starts of the optimizations.
        tasks: (P, k) task points: the probability of task completion.
        failure_probability: p_i per joint (one number: every joint) of the probability of
            task completion; with ``tasks`` only (default :data:`DEFAULT_FAILURE_PROBABILITY`).
        max_failures: K, the most joints that fail together: in the probability of task
            completion, and for K >= 2 the FTW for any two locked joints
            (``result.multi``, arms with r >= 2).
        locked: ``{joint: value}`` or ``"name=value,..."``: also the workspace with these
            joints locked (``result.locked``), at the result's reachable cells.
        seeds: the engine's inverse-kinematics seeds per cell.
        seed: the seed of every seeded draw (seeds, prefilter, optimization starts).
        workers: run the engine's chunks on a local Dask cluster of this many processes.
        scheduler: or on an existing Dask cluster (``tcp://HOST:PORT``).
        progress: ``progress(done, total, **info)`` (engine chunks).
        tip: the tip frame of a URDF (``ft.load``).
        joints: the analyzed joints of a URDF.
        package_dirs: mesh directories of a URDF.
        transpose: a Jacobian CSV stored transposed.

    Returns:
        An :class:`fault_tolerance.workspaces.result.FTWResult`.

    Raises:
        InputError: bad limits (outside the physical ones, empty), a task without a
            position, a bad resolution or orientation, unreachable task points, seeds < 1
            or seed < 0, a standby joint without design, artificial limits with
            optimize_limits or design, failure_probability without tasks (or not n
            numbers in [0, 1] with them).
        ProblemTooLarge: a resolution too fine for memory (the closed form's quadrature,
            the engine's lattice).
        NotRedundantError: the task is not redundant.
    """
    seeds, seed = _check_options(artificial, seeds, seed, standby, design, optimize_limits,
                                 tasks is not None, starts)
    failure_probability = check_failure_probability(failure_probability, tasks is not None)
    mech, spec = load_arm(source, task, tip, joints, package_dirs, transpose)
    check_arm(mech)
    max_failures = _check_counts(mech, max_failures, workers, scheduler)
    arm = closed_form_arm(mech, physical, method)
    points = task_points(mech, tasks) if tasks is not None else None
    opt = None
    if optimize_limits or design:
        arm, limits, opt = optimized(mech, arm, design, standby, int(starts), int(seed),
                                     points, failure_probability, max_failures)
    else:
        limits = artificial_limits(mech, artificial, physical)
    orient = orientation_of(mech, orientation)
    result = evaluate(mech, spec, limits, physical, arm, check_resolution(resolution),
                      orient, int(seeds), int(seed), workers, scheduler, progress)
    result = replace(result, orientation=orient, seed=int(seed),
                     seeds=None if arm is not None else int(seeds))
    comp = None if points is None else completion(
        mech, arm, limits, points, failure_probability, max_failures, physical, int(seeds),
        int(seed))
    cells = present(result.cells, "both evaluations (closed form, engine) fill the cells")
    if locked is not None:
        result = replace(result, locked=locked_workspace(mech, cells, locked, physical,
                                                         int(seed), arm))
    if max_failures >= 2:
        result = replace(result, multi=two_failures(mech, cells, limits, physical, int(seed)))
    if opt is not None and opt.reach is not None and arm is not None:
        result = replace(result, robot=f"{mech.name} (designed: links "
                         f"{', '.join(f'{v:.4g}' for v in arm.lengths)} m)")
    return replace(result, optimization=opt, completion=comp)


__all__ = ["DEFAULT_FAILURE_PROBABILITY", "FTW_SEEDS", "METHODS", "check_arm",
           "check_closed_form_step", "check_failure_probability", "check_standby",
           "closed_form_arm", "evaluate", "ftw", "load_arm", "optimized"]
