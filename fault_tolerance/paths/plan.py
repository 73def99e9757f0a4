"""``ft.plan_path``: a fault-tolerant plan along a task path, with its baselines.

1. The self-motion manifold of every station (:func:`fault_tolerance.manifolds.engine.
   self_motions`, in chunks of :data:`MANIFOLD_CHUNK` stations, in process or on Dask
   workers), resampled along arc length into nodes (:mod:`.nodes`).
2. The tolerance of every node: for each joint, whether its locking there is tolerated
   (:mod:`.tolerance`: one continuation step per node and joint, reused backwards).
3. The plan: Viterbi over the stations (:mod:`.graph`) for the objective, then a local
   refinement along the components (:mod:`.refine`).
4. The baselines from the best single configuration of the first station
   (:mod:`.baselines`), and the exact event table of every motion (:mod:`.measures`).
5. With ``fail``, the recovery of one event on the reduced model (:mod:`.recovery`).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Any

import numpy as np

from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.validate import (
    check_mechanism,
    check_time_limit,
    check_whole,
    short_int,
)
from fault_tolerance.engine.budget import Estimate, check_work, pilot_cost
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import (
    FaultToleranceError,
    InputError,
    NotRedundantError,
    ProblemTooLarge,
)
from fault_tolerance.failures.probabilities import check_probabilities
from fault_tolerance.manifolds.best import best_along
from fault_tolerance.manifolds.engine import DEFAULT_SEEDS, UnreachableTarget, self_motions
from fault_tolerance.manifolds.inputs import check_seeds
from fault_tolerance.manifolds.result import SelfMotion
from fault_tolerance.manifolds.torus import wrap
from fault_tolerance.paths.baselines import track
from fault_tolerance.paths.follow import Limits, all_columns, newton
from fault_tolerance.paths.graph import best_plan, bottleneck
from fault_tolerance.paths.measures import event_tables, measure
from fault_tolerance.paths.nodes import Nodes, sample_nodes, with_start
from fault_tolerance.paths.path import POSITION_ROWS, ROTATION_ROWS, TaskPath, values_path
from fault_tolerance.paths.recovery import recover
from fault_tolerance.paths.refine import refine
from fault_tolerance.paths.result import FrontPoint, PathPlan
from fault_tolerance.paths.tolerance import node_tolerance, successors
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals

#: Objectives of :func:`plan_path`.
OBJECTIVES = ("tolerated", "min-rho", "tradeoff")
#: Default largest joint step between stations (rad, m).
DEFAULT_MAX_STEP = 0.2
#: Levels of the tradeoff front.
FRONT_LEVELS = 6
#: A start this close (rad, m: the largest joint's step) to a configuration of its first
#: station is accepted and polished onto it: one typed to 4 decimals is within it.
START_TOL = 1e-3
#: Worst-case rho values this close are a tie between best starts.
TIE = 1e-9
#: Most manifold samples (nodes) of a plan, all stations together.
MAX_NODES = 5_000_000


class UnreachableStation(InputError):
    """A station of the path is outside the workspace.

    Attributes:
        station: the first unreachable station.
    """

    def __init__(self, station: int, error: UnreachableTarget):
        """The station and the engine's error for its target."""
        super().__init__(f"station {station} of the path is unreachable: {error}",
                         parameter="path")
        self.station = station


def _check(mech: Mechanism, objective: str, max_step: float, margin: float) -> None:
    if mech.r < 1:
        raise NotRedundantError(mech.n, mech.m)
    if mech.r != 1:
        raise InputError(
            f"path planning needs a task with one degree of redundancy (r = 1: the arm left "
            f"after a joint locks is square); {mech.describe()}; choose a task with "
            f"m = {mech.n - 1} coordinates", parameter="task")
    if objective not in OBJECTIVES:
        raise InputError(f"objective must be one of {', '.join(OBJECTIVES)}, got "
                         f"{objective!r}", parameter="objective")
    if not (np.isfinite(max_step) and max_step > 0):
        raise InputError(f"max_step must be a positive joint step (rad), got {max_step!r}",
                         parameter="max_step")
    if not (np.isfinite(margin) and margin >= 0):
        raise InputError(f"margin must be >= 0, got {margin!r}", parameter="margin")


def check_spacing(spacing: Any, max_step: float) -> float:
    """The arc length between the planner's nodes: ``spacing``, or max_step / 4 for None.

    Raises:
        InputError: not a finite number > 0.
    """
    if spacing is None:
        return max_step / 4.0
    try:
        value = float(spacing)
    except (TypeError, ValueError):
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        got = f"{value:g}" if isinstance(spacing, (int, float, np.number)) else repr(spacing)
        raise InputError(f"spacing must be a positive arc length (rad) between the "
                         f"planner's manifold samples (default a quarter of the largest "
                         f"joint step: {max_step / 4.0:g}), got {got}", parameter="spacing")
    return value


#: Stations per manifold task, on every backend (a fixed split, so that the plan is the same
#: bits in process and on any Dask cluster). In process, tasks of 16 stations cost ~1.3x one
#: batch on a planar 3R (the manifolds are 10-15 % of a plan) and the same on a Panda.
MANIFOLD_CHUNK = 16


def _manifold_chunk(mech: Mechanism, values: np.ndarray, limits: Any, seeds: int, seed: int,
                    chunks: list[np.ndarray], c: int) -> tuple[SelfMotion, ...]:
    """The manifolds of the stations of chunk c (a Dask task).

    Raises:
        UnreachableStation: a station of the chunk is unreachable (numbered on the path).
    """
    try:
        return self_motions(mech, values[chunks[c]], limits=limits, seeds=seeds, seed=seed)
    except UnreachableTarget as e:
        station = -1 if e.index is None else int(chunks[c][e.index])
        raise UnreachableStation(station, e) from e


def _kinematics_only(mech: Mechanism) -> Mechanism:
    """The mechanism without its meshes (what crosses to Dask workers)."""
    if mech.visual_model is None and mech.collision_model is None:
        return mech
    return dataclasses.replace(mech, visual_model=None, collision_model=None)


def manifolds(mech: Mechanism, path: TaskPath, limits: Any, seeds: int, seed: int,
              workers: int | None, scheduler: str | None, progress: Progress
              ) -> tuple[SelfMotion, ...]:
    """The self-motion manifold of every station, in tasks of :data:`MANIFOLD_CHUNK`.

    The same tasks on every backend (in process, and for any number of Dask workers): the
    engine's rounding depends on the stations traced together, so a split by backend gave
    plans that differed in the last bits (1e-14) between in process and Dask.
    """
    K1 = path.stations
    engine = EngineOptions(workers, scheduler)
    chunks = [np.arange(lo, min(lo + MANIFOLD_CHUNK, K1)) for lo in range(0, K1, MANIFOLD_CHUNK)]
    arm = mech if engine.in_process else _kinematics_only(mech)
    fn = functools.partial(_manifold_chunk, arm, path.values, limits, seeds, seed, chunks)
    if not engine.in_process:  # compiled here, where it is seen, then cached for the workers
        from fault_tolerance.batch.compiled import prepare_engine

        prepare_engine()
    out = engine.run(fn, range(len(chunks)),
                     progress=lambda done, total, **_: progress(
                         done, total, stage="manifolds", unit="chunks"))
    return tuple(sm for part in out for sm in part)


def best_start(mech: Mechanism, path: TaskPath, lim: Limits, seeds: int, seed: int
               ) -> np.ndarray:
    """The configuration of station 0 with the largest worst-case rho inside the limits.

    The best of each component of station 0's manifold refined along it
    (:func:`~fault_tolerance.manifolds.best.best_along`), the manifold traced on its own
    (one target), so that the start is the same whichever backend traced the stations;
    ties between components (symmetric arms) go to the smallest configuration.
    """
    limits = np.column_stack([lim.lower, lim.upper])
    first = self_motions(mech, path.values[:1], limits=limits, seeds=seeds, seed=seed)[0]
    tg = path.targets.take(np.array([0]))
    found = [b for c in first.components
             if (b := best_along(mech, tg, c, 1, lim.lower, lim.upper, lim.periodic)) is not None]
    if not found:
        raise InputError("no configuration of the first station is inside the joint limits",
                         parameter="path")
    # symmetric components often tie: among the best (to TIE), the smallest configuration
    # (wrapped, rounded, lexicographic), so that the start does not depend on rounding
    top = max(b.value for b in found)
    tied = [wrap(b.q, lim.periodic) for b in found if b.value >= top - TIE]
    return min(tied, key=lambda q: np.round(q, 6).tolist())


def _task_gap(mech: Mechanism, q: np.ndarray, target: TaskTargets) -> str:
    """How far the tip at q is from ``target``: its position (m) and orientation (rad)."""
    e = task_residuals(mech, q[None], target)[0][0]
    parts = []
    if mech.task in POSITION_ROWS:
        parts.append(f"the tip is {float(np.linalg.norm(e[POSITION_ROWS[mech.task]])):.3g} m")
    if mech.task in ROTATION_ROWS:
        parts.append(f"{float(np.linalg.norm(e[ROTATION_ROWS[mech.task]])):.3g} rad")
    return " and ".join(parts) + " from it"


def check_start(mech: Mechanism, path: TaskPath, start: Any, lim: Limits) -> np.ndarray:
    """A given start polished onto station 0 (minimum-norm Newton).

    Raises:
        InputError: it does not reach the first station (to :data:`START_TOL`), or it is
            outside the joint limits.
    """
    q = mech.check_q(start)
    station = path.at(np.array([0]), np.zeros(1))
    qc, ok, _ = newton(mech, q[None], station, all_columns(mech.n, 1), False)
    if not ok[0]:  # the iterate is not a configuration of the station: no distance to it
        raise InputError(f"the start configuration does not reach the first station: Newton "
                         f"from it did not converge to station 0 ({_task_gap(mech, q, station)}"
                         f"); give a configuration within {START_TOL:g} (rad, m) of one that "
                         f"reaches it", parameter="start")
    gap = float(np.abs(qc[0] - q).max())
    if gap > START_TOL:
        raise InputError(f"the start configuration does not reach the first station (it is "
                         f"{gap:.3g} from the nearest configuration that does; accepted "
                         f"within {START_TOL:g} and polished)", parameter="start")
    if not lim.inside(qc).all():
        raise InputError("the start configuration is outside the joint limits",
                         parameter="start")
    return qc[0]


def _weights(mech: Mechanism, failure_probability: Any) -> np.ndarray | None:
    if failure_probability is None:
        return None
    p = check_probabilities(failure_probability, mech.n, mech.joint_names)
    if not np.any(p > 0):
        raise InputError("failure_probability is 0 for every joint, which weighs no event: "
                         "the probability-weighted tolerated fraction the planner maximizes "
                         "would be 0/0; give some joint a probability > 0 (or none, for "
                         "every joint alike)",
                         parameter="failure_probability")
    return p


def _fail_event(mech: Mechanism, path: TaskPath, fail: Any) -> tuple[int, int] | None:
    """(joint index, station) of ``fail`` = (joint name or index, station), checked.

    Raises:
        InputError: not a pair (a bare string is none), a station that is not a whole number
            in 0..K, or a joint index that is not one in 0..n - 1.
        JointNotFound: a joint name the mechanism does not have.
    """
    if fail is None:
        return None
    expected = (f"fail must be (joint, station) with a whole-number station in "
                f"0..{path.stations - 1} and a joint name or a joint index in "
                f"0..{mech.n - 1}, got {fail!r}")

    def whole(value: Any, size: int) -> int | None:
        """``value`` as an int in 0..size - 1 (an integral float too), or None."""
        if isinstance(value, (bool, np.bool_)) or not isinstance(
                value, (int, np.integer, float, np.floating)):
            return None
        if isinstance(value, (float, np.floating)) and not (
                np.isfinite(value) and value == int(value)):
            return None
        return int(value) if 0 <= value < size else None

    if isinstance(fail, np.ndarray) and fail.shape == (2,):
        fail = tuple(fail.tolist())
    if not isinstance(fail, (tuple, list)) or len(fail) != 2:
        raise InputError(expected, parameter="fail")
    joint, station = fail
    if isinstance(joint, str):
        if joint not in mech.joint_names:
            from fault_tolerance.errors import JointNotFound

            raise JointNotFound(joint, mech.joint_names)
        joint = mech.joint_names.index(joint)
    else:
        joint = whole(joint, mech.n)
    station = whole(station, path.stations)
    if joint is None or station is None:
        raise InputError(expected, parameter="fail")
    return joint, station


def _check_tuning(gradient_gain: Any, front_levels: Any) -> tuple[float, int]:
    """(gradient_gain, front_levels) as (float, int), checked.

    Raises:
        InputError: a gradient_gain that is not a finite number > 0, or front_levels not
            a whole number >= 1.
    """
    number = not isinstance(gradient_gain, (bool, np.bool_)) and isinstance(
        gradient_gain, (int, float, np.integer, np.floating))
    # nan and inf fail the comparison, and an int past the floats does not overflow float()
    gain = float(gradient_gain) if number and abs(gradient_gain) <= 1e300 else float("nan")
    if not gain > 0:
        got = short_int(int(gradient_gain)) if number and isinstance(
            gradient_gain, (int, np.integer)) else repr(gradient_gain)
        raise InputError(f"gradient_gain must be a finite number > 0 (rad^2: the step of the "
                         f"gradient baseline, default 1), got {got}", parameter="gradient_gain")
    return gain, check_whole(front_levels, "front_levels", 1)




def _choose(nodes: Nodes, succ: np.ndarray, score: np.ndarray, objective: str,
            max_step: float, periodic: np.ndarray, allowed: np.ndarray, levels: int
            ) -> list[tuple[float, np.ndarray]]:
    """(rho floor, node per station) of the plan, or of every level of the tradeoff front."""
    if objective == "tolerated":
        return [(-np.inf, best_plan(nodes, succ, score, max_step, periodic, allowed))]
    top = bottleneck(nodes, succ, max_step, periodic, allowed)
    if objective == "min-rho":
        floor = top - 1e-12
        return [(floor, best_plan(nodes, succ, score, max_step, periodic,
                                  allowed & (nodes.worst >= floor)))]
    floors = np.linspace(0.0, top, max(int(levels), 2))
    floors[-1] = top - 1e-12
    return [(float(f), best_plan(nodes, succ, score, max_step, periodic,
                                 allowed & (nodes.worst >= f))) for f in floors]


def _refined(mech: Mechanism, path: TaskPath, nodes: Nodes, T: np.ndarray,
             chosen: list[tuple[float, np.ndarray]], w: np.ndarray, objective: str,
             max_step: float, lim: Limits, margin: float
             ) -> list[tuple[float, np.ndarray, np.ndarray]]:
    """(floor, q, tolerance) of each chosen plan refined (:func:`.refine.refine`).

    Rho first for ``min-rho``; the tradeoff front's top level twice, also refined for rho
    alone, the min-rho plan's way.
    """
    rho_first = [objective == "min-rho"] * len(chosen) + [True] * (objective == "tradeoff")
    return [(f, *refine(mech, path, nodes, T, p, w, max_step, lim, margin, f,
                        rho_first=first)[:2])
            for (f, p), first in zip(chosen + chosen[-1:], rho_first)]


#: A front point must raise the minimum rho by more than this over the points that
#: tolerate more (stop 37's audit: "100 % at 0.4106, 99.5 % at 0.4106", a gain of 3e-8).
FRONT_RHO_TOL = 1e-6


def _front(mech: Mechanism, path: TaskPath, refined: list[tuple[float, np.ndarray, np.ndarray]],
           lim: Limits, margin: float) -> tuple[FrontPoint, ...]:
    """The tradeoff front: each level's exact tolerated fraction and minimum rho."""
    from fault_tolerance.robot.worst_case import worst_case

    K = path.stations - 1
    tables = event_tables(mech, path, [(q, K) for _, q, _ in refined], lim, margin)
    points = [FrontPoint(floor=max(f, 0.0), tolerated=t.fraction(), min_rho=float(
        np.nanmin(worst_case(mech, q, max_failures=1).worst[:, 0])), q=q)
        for (f, q, _), t in zip(refined, tables)]
    points.sort(key=lambda p: (-p.tolerated, -p.min_rho))
    pareto, best_rho = [], -np.inf
    for p in points:
        if p.min_rho > best_rho + FRONT_RHO_TOL:
            pareto.append(p)
            best_rho = p.min_rho
    return tuple(pareto)


def plan_path(
    mech: Mechanism,
    path: TaskPath | Any,
    *,
    objective: str = "tolerated",
    max_step: float = DEFAULT_MAX_STEP,
    margin: float = 0.0,
    limits: Any = "physical",
    start: Any = None,
    failure_probability: Any = None,
    fail: Any = None,
    spacing: float | None = None,
    seeds: int = DEFAULT_SEEDS,
    seed: int = 0,
    gradient_gain: float = 1.0,
    front_levels: int = FRONT_LEVELS,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    time_limit: float | None = None,
    max_work: float | None = None,
) -> PathPlan:
    """Plan the redundancy along a task path so that locked joints still let it finish.

    Args:
        mech: a serial arm whose task has r = 1 (:func:`fault_tolerance.load`).
        path: a :class:`~fault_tolerance.paths.path.TaskPath` (``line_path``, ``arc_path``)
            or the station targets (K + 1, k) in a form of the task.
        objective: ``"tolerated"`` (the most tolerated events, then the largest minimum
            worst-case rho), ``"min-rho"`` (the largest minimum rho, then the most events)
            or ``"tradeoff"`` (the front between the two; the plan is its first point).
        max_step: the largest joint step between stations (rad, m).
        margin: a floor on sigma_min of the reduced Jacobian along every recovery (0: none).
        limits: ``"physical"``, ``"none"`` or (n, 2) lower/upper limits.
        start: the configuration at station 0 (None: the planner chooses; the baselines
            start from the best single configuration of station 0).
        failure_probability: (n,) per-joint failure probabilities: the weights of the
            tolerated fraction the planner maximizes.
        fail: (joint name or index, station): the event whose recovery is computed.
        spacing: arc length between the planner's nodes (default max_step / 4).
        seeds: inverse-kinematics seeds per station (the manifold engine).
        seed: the seed of those seeds.
        gradient_gain: the gain of the null-space gradient baseline (rad^2).
        front_levels: levels of the rho floor on the tradeoff front.
        workers: compute the manifolds on a local Dask cluster of this many workers.
        scheduler: or on the Dask cluster at this address (``tcp://HOST:8786``).
        progress: ``progress(done, total, **info)`` (stages manifolds, then tolerance and
            edges, each counting the stations).
        time_limit: seconds; a plan still unfinished at a stage's end stops with
            :class:`PlanTimeout` (a partial plan is not a plan). None: no limit.
        max_work: the largest estimated work in CPU seconds started (default
            :data:`~fault_tolerance.engine.budget.MAX_WORK`): the stations times a
            pilot station's manifold, times :data:`WORK_PER_MANIFOLD` for the later stages.

    Returns:
        A :class:`~fault_tolerance.paths.result.PathPlan`.

    Raises:
        NotRedundantError: r = 0. InputError: r >= 2, bad arguments (spacing, seeds, seed,
            fail, gradient_gain, front_levels, all-zero probabilities), an unreachable
            station (:class:`UnreachableStation`), a disconnected graph
            (:class:`~fault_tolerance.paths.graph.DisconnectedPath`); ``mech`` not a
            Mechanism (a robot name: load it with ``ft.load``).
    """
    _check(check_mechanism(mech, "plan_path"), objective, float(max_step), float(margin))
    spacing = check_spacing(spacing, float(max_step))
    seeds, seed = check_seeds(seeds, seed)
    path = path if isinstance(path, TaskPath) else values_path(mech, path)
    report = check_progress(progress)
    weights, event = _weights(mech, failure_probability), _fail_event(mech, path, fail)
    gradient_gain, front_levels = _check_tuning(gradient_gain, front_levels)
    clock = _Clock(_check_work(mech, path, limits, seeds, seed, max_work, time_limit), report)
    sms = manifolds(mech, path, limits, seeds, seed, workers, scheduler, clock.report)
    lim = Limits(sms[0].lower, sms[0].upper, sms[0].periodic)
    q0 = None if start is None else check_start(mech, path, start, lim)
    nodes, allowed = _nodes(mech, path, sms, lim, spacing, q0)
    clock("manifolds")
    T, succ = _tolerance(mech, path, nodes, lim, margin, clock.report)
    w = np.ones(mech.n) if weights is None else weights
    clock("tolerance")
    chosen = _choose(nodes, succ, (T * w).sum(axis=1), objective, float(max_step),
                     lim.periodic, allowed, front_levels)
    refined = _refined(mech, path, nodes, T, chosen, w, objective, float(max_step), lim,
                       margin)
    clock("plan")
    q_start = q0 if q0 is not None else best_start(mech, path, lim, seeds, seed)
    base = [track(mech, path, q_start, lim, gradient=g, gain=gradient_gain,
                  max_step=float(max_step)) for g in (False, True)]
    clock("baselines")
    motions = measure(mech, path, [("plan", refined[0][1], path.stations - 1, "")] + [
        (name, b.q, b.reached, b.reason) for name, b in zip(("pseudoinverse", "gradient"),
                                                            base)], lim, margin)
    front = _front(mech, path, refined, lim, margin) if objective == "tradeoff" else ()
    rec = None if event is None else recover(mech, path, motions[0].q[event[1]],
                                             motions[0].qdot[event[1]], *event, lim, margin)
    clock("events")
    return PathPlan(
        **_about(mech), path=path, objective=objective, max_step=float(max_step),
        margin=float(margin), limits=sms[0].limits, lower=lim.lower, upper=lim.upper,
        probabilities=weights, plan=motions[0], baselines=tuple(motions[1:]), front=front,
        recovery=rec, nodes=len(nodes), predicted=float(refined[0][2].sum()),
        timings=clock.laps)


def _about(mech: Mechanism) -> dict[str, Any]:
    """The :class:`PathPlan` fields of the mechanism: its name, joints and length scale."""
    return {"mechanism": mech.name, "joint_names": tuple(mech.joint_names),
            "length_scale": float(mech.length_scale)}


#: The whole plan costs about this many times the stations' manifolds (which are a small
#: part of a plan: benchmarks/README.md).
WORK_PER_MANIFOLD = 8.0


class PlanTimeout(FaultToleranceError):
    """The time limit passed before the plan was finished."""

    def __init__(self, stage: str, seconds: float):
        """The stage that ended past the limit, and the limit."""
        super().__init__(f"path planning passed its time limit of {seconds:g} s in the "
                         f"{stage} stage (no partial plan is kept); give a larger "
                         "time_limit or fewer stations", parameter="time_limit")
        self.stage = stage


def _tolerance(mech: Mechanism, path: TaskPath, nodes: Nodes, lim: Limits, margin: float,
               report: Progress) -> tuple[np.ndarray, Any]:
    """(the joints each node tolerates, each node's successors), reported per station.

    Two stages: "tolerance" (the stations from the last backwards) and "edges".
    """
    K = path.stations
    report(0, K, stage="tolerance", unit="stations")
    T = node_tolerance(mech, path, nodes, lim, margin,
                       tick=lambda done: report(done, K, stage="tolerance", unit="stations"))
    report(0, K, stage="edges", unit="stations")
    succ = successors(mech, path, nodes, lim,
                      tick=lambda done: report(done, K, stage="edges", unit="stations"))
    return T, succ


def _check_work(mech: Mechanism, path: TaskPath, limits: Any, seeds: int, seed: int,
                max_work: float | None, time_limit: float | None) -> Deadline:
    """The plan's deadline; without one, refuse a plan estimated above ``max_work``."""
    deadline = Deadline.after(check_time_limit(time_limit))
    if deadline.limited or path.stations <= 8:
        return deadline
    limit = check_time_limit(max_work, parameter="max_work") if max_work is not None else None

    def pilot(size: int) -> None:
        self_motions(mech, path.values[:size], limits=limits, seeds=seeds, seed=seed)

    cost = pilot_cost(pilot, path.stations, sizes=(1, 2, 4)) * WORK_PER_MANIFOLD
    check_work(Estimate(path.stations, cost, "points of the path"), limit, parameter="stations",
               what=f"planning a path of {path.stations:,} points",
               partial="to stop with an error after that long")
    return deadline


def _timed(report: Progress, deadline: Deadline) -> Progress:
    """``report``, then :class:`PlanTimeout` at a tick past the deadline.

    The stages report per chunk of stations (manifolds) and per station (tolerance, edges),
    so a time limit stops the plan within one of those, not at the end of a stage (a
    61-station manifolds stage under load ran 2.5 s past a 2 s limit).
    """
    if not deadline.limited:
        return report

    def tick(done: int, total: int, **info: Any) -> None:
        report(done, total, **info)
        if done < total and deadline.passed():
            raise PlanTimeout(str(info.get("stage", "planning")), float(deadline.seconds or 0.0))

    return tick


class _Clock:
    """Wall seconds per stage: ``clock(name)`` ends the stage that started at the last call.

    A stage that ends past the deadline raises :class:`PlanTimeout`; so does a tick of
    ``report`` (``self.report``) within a stage.
    """

    def __init__(self, deadline: Deadline, report: Progress) -> None:
        self.last = time.perf_counter()
        self.laps: dict[str, float] = {}
        self.deadline = deadline
        self.report = _timed(report, deadline)

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self.laps[name] = now - self.last
        self.last = now
        if self.deadline.passed():
            raise PlanTimeout(name, float(self.deadline.seconds or 0.0))


def _nodes(mech: Mechanism, path: TaskPath, sms: tuple[SelfMotion, ...], lim: Limits,
           spacing: float, q0: np.ndarray | None) -> tuple[Nodes, np.ndarray]:
    """(the planner's nodes, the nodes a plan may use): with a start, station 0 is it.

    Raises:
        ProblemTooLarge: the spacing gives more than :data:`MAX_NODES` nodes.
    """
    total = sum(float(c.length) / spacing for sm in sms for c in sm.components)
    if total > MAX_NODES:
        raise ProblemTooLarge(f"spacing {spacing:g} gives about {total:.3g} manifold samples; "
                              f"the most is {MAX_NODES:,}: give a spacing of at least "
                              f"{spacing * total / MAX_NODES:.3g}", count=int(min(total, 2**62)),
                              limit=MAX_NODES, parameter="spacing")
    nodes = sample_nodes(mech, path, sms, spacing, lim)
    if q0 is None:
        return nodes, nodes.inside.copy()
    nodes = with_start(nodes, mech, q0, lim.periodic)
    allowed = nodes.inside & (nodes.station > 0)
    allowed[0] = True
    return nodes, allowed


__all__ = ["DEFAULT_MAX_STEP", "OBJECTIVES", "UnreachableStation", "plan_path"]
