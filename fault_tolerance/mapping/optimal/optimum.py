"""The best worst-case rho_1 over the self-motion of each of many task targets.

For every target (a cell's position, with its orientation if any) the most fault-tolerant
configuration that reaches it inside the joint limits, with w(J) at least the dexterity
floor: the per-point optimum (Abdi, Maciejewski and Nahavandi, ICRA 2013, optimize the
configuration per point of a region).

* Reach: inverse kinematics from the manifold engine's seeds (:func:`reachable`); a target
  no seed reaches is unreachable (empty, not zero).
* r = 1 (a 7R arm with a fixed orientation): the engine traces every component of the
  self-motion (:func:`fault_tolerance.manifolds.engine.traced_curves`: the curves
  :func:`~fault_tolerance.manifolds.engine.self_motions` traces, without their critical
  points, ranges and limit runs, which a cell's value does not use) and
  :func:`~fault_tolerance.manifolds.best.best_along_many` refines the maximum along each,
  inside the limits and above the floor: the optimum to rounding, over every component the
  seeds found.
* r >= 2 (the position task, a tool axis): the seeds' solutions inside the limits start a
  batched local ascent on the manifold (:func:`ascend`: steps along random null-space
  directions, corrected back onto the target, kept when the worst case improves and the
  configuration stays admissible, the step adapted per start), and the best
  :data:`POLISHED` ascents of each target are polished by SLSQP on the epigraph form
  (:func:`~.polish.polish`: the problem ``search --pose`` solves); so are the spread starts
  of a larger pool of solutions, ranked by a linear prediction of their value
  (:mod:`.starts`), and, after the grid, its neighbour cells' optima (:mod:`.neighbours`,
  :func:`seeded_targets`). The value is the best of these local optima, a lower bound of
  the global one (on the planar 4R it equals a brute force's: ``benchmarks/optimal_gap.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.manifolds.best import best_along_many
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.engine import ik_seeds, traced_curves
from fault_tolerance.manifolds.ik import solve_ik
from fault_tolerance.manifolds.torus import inside_limits, wrap
from fault_tolerance.mapping.optimal.polish import polish
from fault_tolerance.mapping.optimal.starts import pool, predicted, spread_starts
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals, task_targets
from fault_tolerance.robot.worst_case import engine_worst_case, worst_case
from fault_tolerance.sampling.box import canonical_angles, joint_box, torus_box
from fault_tolerance.sampling.seeds import generator

__all__ = ["ASCENT_STARTS", "ASCENT_STEPS", "POLISHED", "REACH_ITERATIONS",
           "SEED_IK_ITERATIONS", "SEED_ROUNDS", "TargetOptima", "ascend", "optimize_targets",
           "reachable", "seeded_targets"]

#: Inverse-kinematics iterations of the reach test (a reachable target converges in ~10).
REACH_ITERATIONS = 60
#: r >= 2: starts per target (the best admissible solutions) and ascent steps.
ASCENT_STARTS, ASCENT_STEPS = 6, 60
#: r >= 2: ascents per target polished by SLSQP (the best ones).
POLISHED = 2
#: Inverse-kinematics iterations moving a neighbour's optimum onto a target.
SEED_IK_ITERATIONS = 30
#: r = 1: the engine's rounds of more seeds for thin targets (they certify a component
#: count, which a cell's best value does not need; see docs/map.md "Cost").
SEED_ROUNDS = True


@dataclass(frozen=True, eq=False)
class TargetOptima:
    """The per-target optimum of B targets.

    Attributes:
        reachable: (B,) some configuration reaches the target inside the joint limits.
        value: (B,) the best worst-case rho_1 (NaN: unreachable, or nothing admissible).
        q: (B, n) the configuration achieving it (NaN rows where value is NaN).
        components: (B,) components of the self-motion found (r = 1), or solutions (r >= 2).
    """

    reachable: np.ndarray
    value: np.ndarray
    q: np.ndarray
    components: np.ndarray


def reachable(mech: Mechanism, tg: TaskTargets, seeds: int, seed: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """(reached (B,), solutions (B, S, n) NaN where not converged) from the engine's seeds."""
    start = ik_seeds(torus_box(mech) if mech.r == 1 else joint_box(mech), seeds, seed)
    B = len(tg)
    sol = solve_ik(mech, np.tile(start, (B, 1)), tg.take(np.repeat(np.arange(B), seeds)),
                   max_iter=REACH_ITERATIONS)
    q = np.where(sol.converged[:, None], sol.q, np.nan).reshape(B, seeds, mech.n)
    return np.asarray(sol.converged.reshape(B, seeds).any(axis=1)), q


@dataclass(frozen=True, eq=False)
class _Along:
    """The stations of one traced curve as :func:`best_along_many` reads them.

    points (K, n) wrapped, arc (K,), worst (K, 1) worst-case rho_1, manipulability (K,):
    what a :class:`~fault_tolerance.manifolds.result.Component` holds at its stations.
    """

    points: np.ndarray
    arc: np.ndarray
    worst: np.ndarray
    manipulability: np.ndarray


def _stations(mech: Mechanism, curves: list[list[Curve]]) -> tuple[list[_Along], list[int]]:
    """(every curve's stations with their worst case, the target of each), one kernel pass."""
    flat = [(b, cv) for b, cs in enumerate(curves) for cv in cs]
    if not flat:
        return [], []
    periodic = torus_box(mech).periodic
    points = wrap(np.concatenate([cv.points for _, cv in flat]), periodic)
    wc = engine_worst_case(mech, points, max_failures=1)
    ends = np.cumsum([0] + [len(cv.points) for _, cv in flat])
    return [_Along(points[a:e], cv.arc, wc.worst[a:e], wc.manipulability[a:e])
            for (_, cv), a, e in zip(flat, ends[:-1], ends[1:])], [b for b, _ in flat]


def _best_traced(mech: Mechanism, values: np.ndarray, floor: float, seeds: int, seed: int
                 ) -> TargetOptima:
    """With r = 1: trace every component and refine the best along each (module docstring).

    The engine's curves without their analysis (:func:`traced_curves`), from the first
    ``seeds`` only (:data:`SEED_ROUNDS`).
    """
    B, n = len(values), mech.n
    out = TargetOptima(np.zeros(B, bool), np.full(B, np.nan), np.full((B, n), np.nan),
                       np.zeros(B, np.int64))
    curves = traced_curves(mech, values, seeds=seeds, seed=seed, rounds=SEED_ROUNDS)
    out.components[:] = [len(cs) for cs in curves]
    lower, upper = np.asarray(mech.lower, float), np.asarray(mech.upper, float)
    periodic = torus_box(mech).periodic
    along, owner = _stations(mech, curves)
    comps, mine = [], []
    for c, b in zip(along, owner):
        if inside_limits(c.points, lower, upper, periodic).all(axis=1).any():
            out.reachable[b] = True
            comps.append(c)
            mine.append(b)
    best = best_along_many(mech, task_targets(mech, values), comps, np.array(mine, int), 1,
                           lower, upper, periodic, floor)
    for b, res in zip(mine, best):
        if res is not None and not res.value <= out.value[b]:
            out.value[b] = res.value
            # inside the limits: the trace brings a limited joint back 2 pi away; the
            # clip only takes off rounding
            out.q[b] = np.clip(canonical_angles(res.q, mech.joint_types, lower, upper),
                               lower, upper)
    return out


def _admissible_values(mech: Mechanism, q: np.ndarray, floor: float) -> np.ndarray:
    """Worst-case rho_1 of configurations (R, n); -1 outside the limits or below the floor."""
    wc = worst_case(mech, q, max_failures=1)
    ok = inside_limits(q, mech.lower, mech.upper, mech.periodic).all(axis=1)
    ok &= wc.manipulability >= floor
    return np.where(ok, np.nan_to_num(wc.worst[:, 0], nan=-1.0), -1.0)


def ascend(mech: Mechanism, tg: TaskTargets, q: np.ndarray, floor: float,
           rng: np.random.Generator, steps: int = ASCENT_STEPS, step: float = 0.2
           ) -> tuple[np.ndarray, np.ndarray]:
    """(q, value): a local ascent of the admissible worst-case rho_1 on each row's manifold.

    Row i starts at q[i] (on target i) and moves along random unit directions of the null
    space of the task Jacobian by its step, corrected back onto the target by Gauss-Newton;
    a move is kept when the value rises (the step grows by 1.5), else the step shrinks by
    0.7. Values are those of :func:`_admissible_values` (-1: inadmissible).
    """
    q = q.copy()
    val = _admissible_values(mech, q, floor)
    h = np.full(len(q), step)
    for _ in range(steps):
        _, J = task_residuals(mech, q, tg)
        _, _, vt = np.linalg.svd(J, full_matrices=True)
        N = np.swapaxes(vt[:, mech.m:, :], 1, 2)  # (R, n, r)
        xi = rng.standard_normal((len(q), N.shape[2]))
        xi /= np.linalg.norm(xi, axis=1, keepdims=True)
        cand = q + h[:, None] * np.einsum("bij,bj->bi", N, xi)
        sol = solve_ik(mech, cand, tg, max_iter=8)
        v = np.where(sol.converged, _admissible_values(mech, sol.q, floor), -1.0)
        up = v > val
        q[up], val[up] = sol.q[up], v[up]
        h = np.clip(np.where(up, 1.5 * h, 0.7 * h), 1e-4, 0.5)
    return q, val


def _best_sampled(mech: Mechanism, tg: TaskTargets, sols: np.ndarray, floor: float,
                  seed: int, chunk: int, spread: bool = True) -> TargetOptima:
    """With r >= 2: local ascent from the best admissible solutions of each target.

    ``spread``: also polish the spread starts of a larger pool (:mod:`.starts`; False: the
    ascents only, the start set before them, kept for comparison).
    """
    B, S, n = sols.shape
    flat = sols.reshape(B * S, n)
    ok = ~np.isnan(flat).any(axis=1)
    val = np.full(B * S, -np.inf)
    val[ok] = _admissible_values(mech, wrap(flat[ok], mech.periodic), floor)
    inside = np.zeros(B * S, bool)
    inside[ok] = inside_limits(wrap(flat[ok], mech.periodic), mech.lower, mech.upper,
                               mech.periodic).all(axis=1)
    order = np.argsort(-val.reshape(B, S), axis=1)[:, :ASCENT_STARTS]
    rows = (np.arange(B)[:, None] * S + order).ravel()
    rows = rows[val[rows] > -1.0]
    out = TargetOptima(np.asarray(inside.reshape(B, S).any(axis=1)), np.full(B, np.nan),
                       np.full((B, n), np.nan), ok.reshape(B, S).sum(axis=1))
    if rows.size:
        owner = rows // S
        q, v = ascend(mech, tg.take(owner), wrap(flat[rows], mech.periodic), floor,
                      generator(seed, "map.optimize", chunk))
        for b in np.unique(owner):
            mine = np.flatnonzero(owner == b)
            for i in mine[np.argsort(-v[mine])][:POLISHED]:
                if v[i] >= 0:
                    _polished(mech, tg, b, q[i], v[i], floor, out)
    if spread:
        _spread_polish(mech, tg, sols, out.reachable, floor, S, seed, out)
    return out


def _polished(mech: Mechanism, tg: TaskTargets, b: int, q0: np.ndarray, v0: float,
              floor: float, out: TargetOptima) -> None:
    """Polish q0 (of admissible value v0, or -1) on target b; keep the better in ``out``."""
    done = polish(mech, tg.take([b]), q0, floor)
    qi, vi = (q0, v0) if done is None or done[1] < v0 else done
    if vi >= 0 and not vi <= out.value[b]:
        out.value[b], out.q[b] = vi, wrap(qi, mech.periodic)


def _spread_polish(mech: Mechanism, tg: TaskTargets, sols: np.ndarray, reach: np.ndarray,
                   floor: float, seeds: int, seed: int, out: TargetOptima) -> None:
    """Polish each target's :func:`~.starts.spread_starts` of its pool (:mod:`.starts`)."""
    full = np.concatenate([sols, pool(mech, tg, seeds, seed, reach)], axis=1)
    B, P, n = full.shape
    flat = full.reshape(B * P, n)
    rows = np.flatnonzero(~np.isnan(flat).any(axis=1) & np.repeat(reach, P))
    if not rows.size:
        return
    owner = rows // P
    q = wrap(flat[rows], mech.periodic)
    val = _admissible_values(mech, q, floor)
    ok = val > -1.0
    score = np.full(len(rows), -1.0)
    if ok.any():
        score[ok] = np.maximum(predicted(mech, tg.take(owner[ok]), q[ok]), val[ok])
    for b in np.unique(owner):
        mine = np.flatnonzero(owner == b)
        for i in mine[spread_starts(q[mine], score[mine], mech.periodic)]:
            _polished(mech, tg, b, q[i], val[i], floor, out)


def seeded_targets(mech: Mechanism, values: np.ndarray, starts: np.ndarray, floor: float
                   ) -> TargetOptima:
    """The best polish of each target (B, k) from its starts (B, S, n; NaN rows: none).

    Each start (a neighbour cell's optimum, :mod:`.neighbours`) is moved onto the target by
    inverse kinematics (:data:`SEED_IK_ITERATIONS`), then polished (:func:`~.polish.polish`);
    value NaN where no start gives an admissible configuration.
    """
    tg = task_targets(mech, values)
    B, S, n = starts.shape
    out = TargetOptima(np.zeros(B, bool), np.full(B, np.nan), np.full((B, n), np.nan),
                       np.zeros(B, np.int64))
    flat = starts.reshape(B * S, n)
    rows = np.flatnonzero(~np.isnan(flat).any(axis=1))
    if not rows.size:
        return out
    owner = rows // S
    sol = solve_ik(mech, flat[rows], tg.take(owner), max_iter=SEED_IK_ITERATIONS)
    q = wrap(sol.q, mech.periodic)
    val = _admissible_values(mech, q, floor)
    for k in np.flatnonzero(sol.converged):
        _polished(mech, tg, int(owner[k]), q[k], float(val[k]), floor, out)
    out.reachable[:] = ~np.isnan(out.value)
    return out


def optimize_targets(mech: Mechanism, values: np.ndarray, floor: float, seeds: int,
                     seed: int, chunk: int = 0, spread: bool = True) -> TargetOptima:
    """The :class:`TargetOptima` of targets (B, k) in the mechanism's task (module docstring).

    ``chunk`` splits the random stream of the r >= 2 ascent (a task of the engine);
    ``spread`` (r >= 2): also the spread starts of :mod:`.starts` (False: the ascents only).
    """
    tg = task_targets(mech, values)
    B, n = len(tg), mech.n
    reached, sols = reachable(mech, tg, seeds, seed)
    if mech.r >= 2:
        return _best_sampled(mech, tg, sols, floor, seed, chunk, spread)
    out = TargetOptima(np.zeros(B, bool), np.full(B, np.nan), np.full((B, n), np.nan),
                       np.zeros(B, np.int64))
    idx = np.flatnonzero(reached)
    if idx.size:
        part = _best_traced(mech, np.asarray(values, float)[idx], floor, seeds, seed)
        for name in ("reachable", "value", "q", "components"):
            getattr(out, name)[idx] = getattr(part, name)
    return out
