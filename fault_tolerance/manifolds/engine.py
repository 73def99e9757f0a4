"""The manifold engine: every configuration that reaches a task target.

:func:`self_motion` finds the components of the self-motion manifold of each target by
inverse kinematics from many seeds (:mod:`.ik`), deduplicated by membership (a solution
that lies on a component already traced is not a new one), traces each new component
(:mod:`.continuation`, r = 1), and reads off its critical points, joint ranges and runs
inside the joint limits (:mod:`.component`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.core.validate import check_max_failures, check_mechanism
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.manifolds.component import build_components
from fault_tolerance.manifolds.continuation import (
    CORRECTOR_TOL,
    DEFAULT_STEP,
    MAX_CORRECTIONS,
    Curve,
    correct,
    trace,
    trace_with,
)
from fault_tolerance.manifolds.coverage import thin
from fault_tolerance.manifolds.ik import solve_ik
from fault_tolerance.manifolds.inputs import check_trace_options, check_two_sided
from fault_tolerance.manifolds.levels import with_best_levels
from fault_tolerance.manifolds.reach import (
    UnreachableTarget,
    check_reached,
    distinct,
    finite_solutions,
    regular_solutions,
)
from fault_tolerance.manifolds.result import SelfMotion
from fault_tolerance.manifolds.sampled import sampled_components
from fault_tolerance.manifolds.torus import difference, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, compiled_task, target_rows, task_targets
from fault_tolerance.sampling.box import JointBox, torus_box
from fault_tolerance.sampling.points import box_points

#: Inverse-kinematics seeds per target.
DEFAULT_SEEDS = 64
#: A solution this close (joint units) to a traced curve's point is tested for membership.
MEMBER_RADIUS = 1.0
#: A solution within this of the curve point on its section is on the curve.
MEMBER_TOL = 1e-7


def _limits(mech: Mechanism, limits: Any) -> tuple[np.ndarray, np.ndarray, str]:
    """(lower, upper, label) of ``limits``: "physical", "none" or an (n, 2) array."""
    if limits is None or (isinstance(limits, str) and limits == "physical"):
        return np.asarray(mech.lower, float), np.asarray(mech.upper, float), "physical"
    if isinstance(limits, str) and limits == "none":
        return np.full(mech.n, -np.inf), np.full(mech.n, np.inf), "none"
    try:
        arr = np.asarray(limits, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError("limits must be 'physical', 'none' or (n, 2) lower/upper values",
                         parameter="limits") from e
    if arr.shape != (mech.n, 2) or np.any(np.isnan(arr)) or np.any(arr[:, 0] > arr[:, 1]):
        raise InputError(f"limits must be {mech.n} (lower, upper) pairs with lower <= upper "
                         f"for the joints {', '.join(mech.joint_names)}", parameter="limits")
    check_two_sided(mech, arr)
    return arr[:, 0].copy(), arr[:, 1].copy(), "given"


def _members_all(
    mech: Mechanism, tg: TaskTargets, sol_target: np.ndarray, q: np.ndarray,
    curves: list[Curve], curve_target: np.ndarray, periodic: np.ndarray,
) -> np.ndarray:
    """(S, C) True where solution q[s] lies on curve c (both of the same target).

    ``sol_target`` (S,) and ``curve_target`` (C,) are their targets. The curve point on
    the hyperplane through q normal to the nearest station's tangent is located by the
    corrector (all pairs at once); q is on the curve when that point is q.
    """
    S, C = q.shape[0], len(curves)
    out = np.zeros((S, C), dtype=bool)
    si, ci = np.nonzero(sol_target[:, None] == curve_target[None, :])
    if not si.size:
        return out
    # nearest station of each pair's curve, on a padded (C, K, n) stack, in bounded chunks
    K = max(cv.points.shape[0] for cv in curves)
    n = q.shape[1]
    Ppad = np.zeros((C, K, n))
    Tpad = np.zeros((C, K, n))
    pad = np.ones((C, K), dtype=bool)
    for c, cv in enumerate(curves):
        Ppad[c, : cv.points.shape[0]] = cv.points
        Tpad[c, : cv.points.shape[0]] = cv.tangents
        pad[c, : cv.points.shape[0]] = False
    k = np.empty(si.size, dtype=int)
    step = max(1, (1 << 22) // (K * n))
    for lo in range(0, si.size, step):
        sl = slice(lo, lo + step)
        d = difference(q[si[sl], None, :], Ppad[ci[sl]], periodic)
        dist = np.einsum("bkn,bkn->bk", d, d)
        dist[pad[ci[sl]]] = np.inf
        k[sl] = np.argmin(dist, axis=1)
    pts, tan = Ppad[ci, k], Tpad[ci, k]
    qq = q[si]
    near = np.linalg.norm(difference(qq, pts, periodic), axis=1) <= MEMBER_RADIUS
    i = np.flatnonzero(near)
    if i.size:
        p = qq[i] - difference(qq[i], pts[i], periodic)
        t = tan[i]
        sigma = np.einsum("bi,bi->b", t, qq[i] - p)
        qc, _, ok, _, _ = correct(mech, tg.take(sol_target[si[i]]), p + sigma[:, None] * t, t,
                                  anchor=qq[i])
        on = ok & (np.linalg.norm(difference(qc, qq[i], periodic), axis=1) <= MEMBER_TOL)
        out[si[i[on]], ci[i[on]]] = True
    return out


#: Curves started per target in one round of tracing (starts at least this far apart).
ROUND_STARTS, ROUND_SPACING = 4, 1.0


def _chosen(q: np.ndarray, periodic: np.ndarray) -> list[int]:
    """Rows of one target's pending solutions q (P, n) that start one round of tracing.

    Up to ROUND_STARTS of them, in order, mutually ROUND_SPACING apart (likely on
    different components).
    """
    chosen: list[int] = []
    free = np.ones(q.shape[0], dtype=bool)  # far from every row chosen so far
    while len(chosen) < ROUND_STARTS and free.any():
        i = int(np.argmax(free))  # the first free row, in order
        chosen.append(i)
        free &= np.linalg.norm(difference(q, q[i], periodic), axis=-1) >= ROUND_SPACING
    return chosen


def _round_starts(
    qsol: np.ndarray, pending: list[np.ndarray], periodic: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(target of each start, starts (C, n)) of one round of tracing (:func:`_chosen`)."""
    todo, first = [], []
    for b, p in enumerate(pending):
        chosen = [qsol[b, p[i]] for i in _chosen(qsol[b, p], periodic)]
        todo += [b] * len(chosen)
        first += chosen
    return np.array(todo, dtype=int), np.array(first)


#: The constants of the compiled membership test, in the order of
#: :func:`fault_tolerance.batch.numba_events.members`.
_MEMBER_SETTINGS = (CORRECTOR_TOL, float(MAX_CORRECTIONS), MEMBER_RADIUS, MEMBER_TOL)


def _members_compiled(task: tuple, tg: TaskTargets, curve: Curve, q: np.ndarray,
                      periodic: np.ndarray) -> np.ndarray:
    """(S,) True where solution q[s] (of the one target ``tg``) lies on ``curve``."""
    on = np.empty(q.shape[0], dtype=bool)
    tp, tR, ta = target_rows(tg, 1)
    compiled.event_kernels().members(
        task, (tp[0], tR[0], float(ta[0])), compiled._arg(curve.points),
        compiled._arg(curve.tangents), compiled._arg(q), compiled._arg(periodic, np.bool_),
        _MEMBER_SETTINGS, on)
    return on


def _trace_target_compiled(task: tuple, tg: TaskTargets, q: np.ndarray,
                           periodic: np.ndarray, step: float, curves: list[Curve],
                           counts: list[int]) -> None:
    """Add the curves of one target from its regular solutions q (P, n), in place.

    ``curves`` and ``counts`` (the solutions on each) hold the target's curves so far (a
    solution on one of them is counted there). The rounds of the batched loop of
    :func:`self_motions`, a curve at a time: each traced curve is tested against every
    pending solution at once, and a round's start that already lies on a curve of the round
    is not traced (the batched loop traces it and drops the repeat: the same components).
    """
    pending = np.arange(q.shape[0])
    for c, curve in enumerate(curves):
        on = _members_compiled(task, tg, curve, q[pending], periodic)
        counts[c] += int(on.sum())
        pending = pending[~on]
    while pending.size:
        taken = np.zeros(pending.size, dtype=bool)
        for i in _chosen(q[pending], periodic):
            if taken[i]:
                continue
            curve = trace_with(task, tg, q[pending[i]][None], periodic, step)[0]
            free = np.flatnonzero(~taken)  # a taken solution is on an earlier curve already
            mine = free[_members_compiled(task, tg, curve, q[pending[free]], periodic)]
            if mine.size:
                taken[mine] = True
                _add_curve(curves, counts, curve, int(mine.size), lambda c, Q: _members_compiled(
                    task, tg, curves[c], Q, periodic))
        pending = pending[~taken]


def _add_curve(curves: list[Curve], counts: list[int], curve: Curve, found: int,
               member: Callable[[int, np.ndarray], np.ndarray]) -> None:
    """Add a target's newly traced ``curve`` with the ``found`` solutions on it, in place.

    Unless it repeats one of the target's ``curves`` (:func:`_repeat_of`, by either engine's
    test ``member``): traced again from a solution whose membership test missed, its
    solutions are counted on that curve.
    """
    same = _repeat_of(_probe_hits(curve, len(curves), member))
    if same is None:
        curves.append(curve)
        counts.append(found)
    else:
        counts[same] += found


#: Stations of a new curve tested against a target's earlier curves (:func:`_repeat_of`).
PROBES = 8


def _probes(curve: Curve) -> np.ndarray:
    """(<= PROBES, n) stations spread along ``curve``, for :func:`_repeat_of`."""
    K = curve.points.shape[0]
    return curve.points[np.unique(np.linspace(0, K - 1, PROBES).astype(int))]


def _probe_hits(curve: Curve, earlier: int,
                member: Callable[[int, np.ndarray], np.ndarray]) -> list[np.ndarray]:
    """The memberships of ``curve``'s probes on each of the ``earlier`` curves.

    ``member(c, Q)`` (len(Q),): points Q on earlier curve c (either engine's test). Two
    probes first (the start and the middle station); the rest only on a curve that holds
    one of them (a distinct component holds neither: 2 correctors each, not 8).
    """
    probes = _probes(curve)
    first = probes[[0, len(probes) // 2]]
    out = []
    for c in range(earlier):
        hits = member(c, first)
        out.append(member(c, probes) if hits.any() else hits)
    return out


def _member_test(mech: Mechanism, tg: TaskTargets, b: int, earlier: list[Curve],
                 periodic: np.ndarray) -> Callable[[int, np.ndarray], np.ndarray]:
    """:func:`_probe_hits`'s test by the numpy engine: points Q of target b on earlier[k]."""
    def member(k: int, Q: np.ndarray) -> np.ndarray:
        return _members_all(mech, tg, np.full(len(Q), b), Q, [earlier[k]], np.array([b]),
                            periodic)[:, 0]
    return member


def _repeat_of(on: list[np.ndarray]) -> int | None:
    """The earlier curve a new curve repeats, from its probes' memberships ``on[c]``, or None.

    A solution's membership test reads the nearest station; where another part of the same
    curve passes closer than the solution's own stations (a curve that comes back near
    itself, close to a singular point), it misses, and the solution starts a trace of a
    component already traced. Two components share no regular point, so a new curve with
    half of its probes on an earlier one is that one.
    """
    for c, hits in enumerate(on):
        if hits.size and 2 * int(hits.sum()) >= hits.size:
            return c
    return None


def _trace_all(mech: Mechanism, tg: TaskTargets, qsol: np.ndarray, pending: list[np.ndarray],
               periodic: np.ndarray, step: float, curves: list[list[Curve]],
               counts: list[list[int]]) -> None:
    """Add the curves of every target from its regular solutions ``pending``, in place.

    ``curves[b]`` and ``counts[b]`` (the solutions on each) hold target b's curves so far
    (a solution on one of them is counted there, not traced). Compiled: target by target
    (:func:`_trace_target_compiled`). numpy: in rounds, the rounds' curves of every target
    traced together, then tested against every solution.
    """
    B = len(pending)
    task = compiled_task(mech)
    if task is not None:
        for b in range(B):
            _trace_target_compiled(task, tg.take([b]), qsol[b, pending[b]], periodic, step,
                                   curves[b], counts[b])
        return
    pending = [_off_curves(mech, tg, b, qsol[b, pending[b]], pending[b], curves[b],
                           counts[b], periodic) for b in range(B)]
    while any(p.size for p in pending):
        todo, first = _round_starts(qsol, pending, periodic)
        new = trace(mech, tg.take(todo), first, periodic, step=step)
        sol_t = np.concatenate([np.full(pending[b].size, b) for b in range(B)])
        sol_i = np.concatenate(pending)
        on = _members_all(mech, tg, sol_t, qsol[sol_t, sol_i], new, todo, periodic)
        taken = np.zeros(sol_t.size, dtype=bool)
        for c in range(len(new)):  # in order: a later curve on a taken component is a repeat
            mine = on[:, c] & ~taken
            if not mine.any():
                continue
            taken |= on[:, c]
            b = int(todo[c])
            _add_curve(curves[b], counts[b], new[c], int(mine.sum()),
                       _member_test(mech, tg, b, curves[b], periodic))
        pending = [sol_i[(sol_t == b) & ~taken] for b in range(B)]


def _off_curves(mech: Mechanism, tg: TaskTargets, b: int, q: np.ndarray, rows: np.ndarray,
                curves: list[Curve], counts: list[int], periodic: np.ndarray) -> np.ndarray:
    """The ``rows`` of target b's solutions q (P, n) on none of its ``curves`` (numpy test).

    The others are counted on their curve (``counts``, in place).
    """
    if not curves or not rows.size:
        return rows
    on = _members_all(mech, tg, np.full(len(q), b), q, curves, np.full(len(curves), b),
                      periodic)
    for c in range(len(curves)):
        counts[c] += int((on[:, c] & ~on[:, :c].any(axis=1)).sum())
    return rows[~on.any(axis=1)]


def _sampled(mech: Mechanism, tg: TaskTargets, b: int, solutions: np.ndarray,
             lower: np.ndarray, upper: np.ndarray, label: str, periodic: np.ndarray,
             max_failures: int, seed: int, seeds: int, converged: int,
             singular: int) -> SelfMotion:
    """The :class:`SelfMotion` of target b for r >= 2 (sampled components)."""
    comps = sampled_components(mech, tg.take([b]), distinct(solutions, periodic), lower,
                               upper, periodic, max_failures, seed)
    return SelfMotion(mechanism=mech.name, joint_names=tuple(mech.joint_names), task=mech.task,
                      target=tg.values[b].copy(), r=mech.r, components=tuple(comps),
                      lower=lower, upper=upper, limits=label, seeds=seeds,
                      converged=converged, periodic=periodic, singular_seeds=singular,
                      length_scale=mech.length_scale)


def _empty(mech: Mechanism, tg: TaskTargets, b: int, limits: tuple, periodic: np.ndarray,
           seeds: int, singular: int) -> SelfMotion:
    """The :class:`SelfMotion` of a target b without a regular solution: no components.

    ``limits``: (lower, upper, label) as :func:`_limits` gives them.
    """
    lower, upper, label = limits
    return SelfMotion(mechanism=mech.name, joint_names=tuple(mech.joint_names), task=mech.task,
                      target=tg.values[b].copy(), r=mech.r, components=(), lower=lower,
                      upper=upper, limits=label, seeds=seeds, converged=int(singular),
                      periodic=periodic, singular_seeds=int(singular),
                      length_scale=mech.length_scale)


def _sampled_all(mech: Mechanism, tg: TaskTargets, qsol: np.ndarray, pending: list,
                 singular: np.ndarray, limits: tuple, periodic: np.ndarray, max_failures: int,
                 seed: int) -> tuple[SelfMotion, ...]:
    """The :class:`SelfMotion` of every target for r >= 2 (no components without a solution).

    ``qsol`` (B, S, n) the solutions, ``pending`` each target's regular ones.
    """
    lower, upper, label = limits
    S = qsol.shape[1]
    return with_best_levels(mech, [_sampled(
        mech, tg, b, qsol[b, pending[b]], lower, upper, label, periodic, max_failures, seed,
        S, len(pending[b]) + int(singular[b]), int(singular[b])) if pending[b].size else
        _empty(mech, tg, b, limits, periodic, S, int(singular[b]))
        for b in range(len(tg))], max_failures)


def ik_seeds(box: JointBox, count: int, seed: int, start: int = 0) -> np.ndarray:
    """The (count, n) inverse-kinematics seeds of the engine in ``box`` (read-only).

    The same Sobol points for every target of a mechanism (the ``manifolds.seeds`` stream,
    points ``start`` .. ``start + count - 1``), drawn once per box, count, seed and start.
    """
    return _seeds(tuple(box.lower), tuple(box.upper), tuple(box.bounded), tuple(box.periodic),
                  int(count), int(seed), int(start))


@functools.lru_cache(maxsize=32)
def _seeds(lower: tuple, upper: tuple, bounded: tuple, periodic: tuple, count: int,
           seed: int, start: int) -> np.ndarray:
    """:func:`ik_seeds` of a box given as tuples (the cache's key)."""
    box = JointBox(np.array(lower), np.array(upper), np.array(bounded), np.array(periodic))
    out = box_points(box, count, seed, "manifolds.seeds", start=start)
    out.flags.writeable = False
    return out


#: The first further round has as many seeds as the first, each later one twice as many as
#: the last; all rounds together at most this many times the first (64 seeds: 64, 128,
#: 256 and 512 more, 1024 in all).
MAX_SEED_FACTOR = 16


def _more_seeds(mech: Mechanism, tg: TaskTargets, box: JointBox, seeds: int, seed: int,
                periodic: np.ndarray, step: float, curves: list[list[Curve]],
                counts: list[list[int]], tally: np.ndarray) -> None:
    """Rounds of more seeds for the targets that have too few (:func:`.coverage.thin`).

    Each round solves the new seeds of the targets still thin (the next points of the
    seeds' stream), counts the solutions that lie on a traced curve there, and traces the
    others (:func:`_trace_all`). ``tally`` (B, 4): per target the seeds tried, converged,
    singular and regular solutions, updated in place.
    """
    extra = seeds // 2
    while True:
        extra *= 2
        todo = np.array([b for b in range(len(tg)) if thin(counts[b], int(tally[b, 3]))
                         and tally[b, 0] + extra <= MAX_SEED_FACTOR * seeds], dtype=int)
        if not todo.size:
            return
        start = ik_seeds(box, extra, seed, int(tally[todo[0], 0]))  # the same for all
        sub = tg.take(todo)
        sol = solve_ik(mech, np.tile(start, (todo.size, 1)), sub.take(
            np.repeat(np.arange(todo.size), extra)))
        pending, singular = regular_solutions(mech, sub, sol, extra)
        mine_c, mine_k = [curves[b] for b in todo], [counts[b] for b in todo]
        _trace_all(mech, sub, sol.q.reshape(todo.size, extra, mech.n), pending, periodic,
                   step, mine_c, mine_k)  # the targets' own lists, extended in place
        tally[todo, 0] += extra
        tally[todo, 1] += sol.converged.reshape(todo.size, extra).sum(axis=1)
        tally[todo, 2] += singular
        tally[todo, 3] += [p.size for p in pending]


def _check_mode(unreachable: str) -> None:
    """Refuse an ``unreachable`` mode other than "raise" and "empty"."""
    if unreachable not in ("raise", "empty"):
        raise InputError(f"unreachable must be 'raise' or 'empty', got {unreachable!r}",
                         parameter="unreachable")


def self_motion(
    mech: Mechanism,
    target: Any,
    limits: Any = "physical",
    seeds: int = DEFAULT_SEEDS,
    step: float = DEFAULT_STEP,
    max_failures: int = 1,
    seed: int = 0,
) -> SelfMotion:
    """The self-motion manifold of one task target.

    Args:
        mech: a serial arm (:func:`fault_tolerance.load`) whose task is redundant by one
            (r = 1: the components are closed curves).
        target: the task target in a form of :data:`fault_tolerance.robot.task.TARGET_FORMS`
            (e.g. a pose x,y,z,roll,pitch,yaw for the spatial task).
        limits: ``"physical"`` (the mechanism's joint limits), ``"none"`` or (n, 2) lower and
            upper values (artificial limits): the runs of each component inside them.
        seeds: inverse-kinematics seeds (scrambled Sobol over the torus); for r = 1 a target
            where they are thin gets more rounds (:func:`.coverage.thin`), up to
            :data:`MAX_SEED_FACTOR` - 1 times as many.
        step: the largest continuation step (rad, m).
        max_failures: the worst-case rho along the components for f = 1..max_failures.
        seed: seed of the Sobol seeds.

    Returns:
        A :class:`fault_tolerance.manifolds.result.SelfMotion`.

    Raises:
        NotRedundantError: the task is not redundant (r = 0: the message counts the
            configurations that reach the target, a finite set; r < 0).
        UnreachableTarget: no seed reached the target (``distance``: how close one came).
        SingularTarget: every configuration found that reaches the target is singular (a
            point of the workspace boundary or of an interior singular set).
        InputError: a malformed target, more than one target (:func:`self_motions` takes
            many), ``mech`` not a Mechanism, or a mechanism without kinematics.
    """
    check_mechanism(mech, "self_motion")
    count = len(task_targets(mech, target))
    if count != 1:
        raise InputError(f"self_motion takes one target, got {count}; self_motions traces "
                         "many", parameter="target")
    return self_motions(mech, target, limits, seeds, step, max_failures, seed)[0]


def self_motions(
    mech: Mechanism,
    targets: Any,
    limits: Any = "physical",
    seeds: int = DEFAULT_SEEDS,
    step: float = DEFAULT_STEP,
    max_failures: int = 1,
    seed: int = 0,
    unreachable: str = "raise",
) -> tuple[SelfMotion, ...]:
    """:func:`self_motion` of many targets (B, k) at once, vectorized over targets.

    ``unreachable="empty"``: a target without a regular solution (unreachable, or singular)
    gets a :class:`SelfMotion` without components instead of raising (a grid of points).
    :data:`TARGET_CHUNK` targets at a time (bounded memory). Each target's components, counts
    and certificates do not depend on the others, but its stations can differ to rounding
    (about 3e-13 rad measured) with the batch it is traced in; :func:`ft.plan_path
    <fault_tolerance.plan_path>` traces fixed chunks of stations so that its plans are the
    same on every backend. No targets (shape (0, k)): an empty tuple.

    Raises:
        InputError: ``mech`` not a Mechanism, and as :func:`self_motion`.
    """
    check_mechanism(mech, "self_motions")
    _check_mode(unreachable)
    if mech.r < 0:
        raise NotRedundantError(mech.n, mech.m)
    seeds, step, seed = check_trace_options(seeds, step, seed)
    max_failures = check_max_failures(max_failures, mech.n)
    tg = task_targets(mech, targets)
    if not len(tg):  # no targets: no manifolds (the limits are still checked)
        _limits(mech, limits)
        return ()
    if len(tg) > TARGET_CHUNK:
        return tuple(sm for lo in range(0, len(tg), TARGET_CHUNK) for sm in _self_motions(
            mech, tg.take(np.arange(lo, min(lo + TARGET_CHUNK, len(tg)))), limits, seeds,
            step, max_failures, seed, unreachable, first=lo))
    return _self_motions(mech, tg, limits, seeds, step, max_failures, seed, unreachable)


#: Targets of one pass of :func:`self_motions` (its arrays: 64 seeds and ~500 stations of
#: n joints per target, a few times over; the passes of 256 targets ran ~7 % faster on
#: 1000 targets than one pass, whose temporaries are fresh memory).
TARGET_CHUNK = 256


def _curves_of(mech: Mechanism, tg: TaskTargets, sol: Any, regular: tuple[list, np.ndarray],
               box: JointBox, S: int, seed: int, step: float, rounds: bool = True
               ) -> tuple[list[list[Curve]], list[list[int]], np.ndarray]:
    """(curves, solutions on each, tally (B, 4)) of r = 1 targets from their first seeds.

    ``sol``: the IK of the first ``S`` seeds of every target; ``regular``: its regular
    solutions per target and the singular counts (:func:`.reach.regular_solutions`);
    ``rounds``: then the rounds of more seeds for thin targets (:func:`_more_seeds`).
    """
    pending, singular = regular
    B = len(tg)
    curves: list[list[Curve]] = [[] for _ in range(B)]
    counts: list[list[int]] = [[] for _ in range(B)]
    _trace_all(mech, tg, sol.q.reshape(B, S, mech.n), pending, box.periodic, step, curves,
               counts)
    tally = np.column_stack([np.full(B, S), sol.converged.reshape(B, S).sum(axis=1),
                             singular, [p.size for p in pending]]).astype(int)
    if rounds:
        _more_seeds(mech, tg, box, S, seed, box.periodic, step, curves, counts, tally)
    return curves, counts, tally


def traced_curves(mech: Mechanism, targets: Any, seeds: int = DEFAULT_SEEDS,
                  step: float = DEFAULT_STEP, seed: int = 0, rounds: bool = True
                  ) -> list[list[Curve]]:
    """The traced curves of each target of an r = 1 task, without their analysis.

    The curves :func:`self_motions` traces (the same seeds, in the same order; its
    components' points are these curves' stations, wrapped), for a caller that needs only
    the stations (the per-point optimal map): no critical points, ranges or limit runs. A
    target without a regular solution (unreachable or singular) has no curves.
    ``rounds=False``: the first ``seeds`` only, without the rounds of more seeds that
    certify a component count (:func:`.coverage.thin`).
    """
    if mech.r != 1:
        raise InputError(f"traced curves need a task redundant by one (r = 1), got "
                         f"r = {mech.r}", parameter="task")
    seeds, step, seed = check_trace_options(seeds, step, seed)
    tg = task_targets(mech, targets)
    box = torus_box(mech)
    out: list[list[Curve]] = []
    for lo in range(0, len(tg), TARGET_CHUNK):
        part = tg.take(np.arange(lo, min(lo + TARGET_CHUNK, len(tg))))
        start = ik_seeds(box, seeds, seed)
        sol = solve_ik(mech, np.tile(start, (len(part), 1)),
                       part.take(np.repeat(np.arange(len(part)), seeds)))
        regular = regular_solutions(mech, part, sol, seeds)
        out += _curves_of(mech, part, sol, regular, box, seeds, seed, step, rounds)[0]
    return out


def _self_motions(mech: Mechanism, tg: TaskTargets, limits: Any, seeds: int, step: float,
                  max_failures: int, seed: int, unreachable: str, first: int = 0
                  ) -> tuple[SelfMotion, ...]:
    """:func:`self_motions` of the targets ``tg`` in one pass.

    ``tg[0]`` is row ``first`` of the caller's targets (the errors' ``index``).
    """
    lower, upper, label = _limits(mech, limits)
    box = torus_box(mech)
    periodic = box.periodic
    B, S = len(tg), int(seeds)
    start = ik_seeds(box, S, seed)
    pair = np.repeat(np.arange(B), S)
    sol = solve_ik(mech, np.tile(start, (B, 1)), tg.take(pair))
    if mech.r == 0:
        if unreachable == "raise":
            check_reached(mech, tg, sol, S, first=first)
        raise finite_solutions(mech, tg, sol, S, periodic)
    pending, singular = regular_solutions(mech, tg, sol, S)
    if unreachable == "raise":
        check_reached(mech, tg, sol, S, pending, first)
    qsol = sol.q.reshape(B, S, mech.n)
    if mech.r > 1:
        return _sampled_all(mech, tg, qsol, pending, singular, (lower, upper, label), periodic,
                            max_failures, seed)
    curves, counts, tally = _curves_of(mech, tg, sol, (pending, singular), box, S, seed, step)
    owner = [b for b in range(B) for _ in curves[b]]
    built = build_components(mech, tg.take(np.array(owner, dtype=int)),
                             [c for cs in curves for c in cs], lower, upper, periodic,
                             max_failures, [k for ks in counts for k in ks])
    out = []
    for b in range(B):
        comps = tuple(c for c, o in zip(built, owner) if o == b)
        out.append(SelfMotion(
            mechanism=mech.name, joint_names=tuple(mech.joint_names), task=mech.task,
            target=tg.values[b].copy(), r=mech.r, components=comps, lower=lower,
            upper=upper, limits=label, seeds=int(tally[b, 0]), converged=int(tally[b, 1]),
            periodic=periodic, singular_seeds=int(tally[b, 2]),
            length_scale=mech.length_scale))
    return tuple(out)


__all__ = ["DEFAULT_SEEDS", "MAX_SEED_FACTOR", "UnreachableTarget", "ik_seeds", "self_motion",
           "self_motions", "traced_curves", "wrap"]
