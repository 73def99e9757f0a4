"""Self-motion manifolds of dimension r >= 2, by sampling and constrained optimization.

Components cannot be traced as curves when r >= 2. They are sampled instead: random walks
on the manifold from every inverse-kinematics solution (a step along a random tangent
direction N xi, then the minimum-norm corrector back onto f(q) = x; a step the corrector
cannot bring back, or that moves too far, is refused), and the samples are grouped into
components by connectivity (consecutive steps of a walk, and samples of different walks
closer than the walk's step whose midpoint projects back onto the manifold beside them).

The range of each joint over a component (and over its pieces inside the joint limits)
is not taken from the sample extremes: from the samples with the largest and smallest
values, :func:`fault_tolerance.manifolds.extremes.joint_extremes` climbs to the critical
points (rho_i = 0, or a limit), which bound the range. The range found is an inner
approximation of the true one (a maximum the samples never came near can be missed) whose
ends are certified critical points or limits: local extremes, not necessarily the range's
ends (``JointRange.exact`` False).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.manifolds.extremes import _project, joint_extremes, null_row_norms
from fault_tolerance.manifolds.result import Component, CriticalPoint, JointRange, Run
from fault_tolerance.manifolds.torus import TWO_PI, difference, inside_limits, wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals
from fault_tolerance.robot.worst_case import engine_worst_case
from fault_tolerance.sampling.seeds import generator

#: Random-walk steps from each solution, and the step (rad, m).
WALK_STEPS, WALK_STEP = 40, 0.15
#: Starts per joint and direction for the range optimization.
EXTREME_STARTS = 3


def _walk(mech: Mechanism, targets: TaskTargets, starts: np.ndarray, steps: int,
          step: float, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random walks on the manifolds: (samples (W, steps + 1, n), accepted (W, steps + 1))."""
    W, n = starts.shape
    out = np.empty((W, steps + 1, n))
    ok = np.ones((W, steps + 1), dtype=bool)
    q = starts.copy()
    out[:, 0] = q
    free = np.ones((W, n), dtype=bool)
    for k in range(1, steps + 1):
        _, J = task_residuals(mech, q, targets)
        from fault_tolerance.batch.factor import factor_batch_last

        N = factor_batch_last(np.ascontiguousarray(np.moveaxis(J, 0, -1)), lower=False).null
        xi = rng.standard_normal((W, N.shape[1]))
        xi /= np.linalg.norm(xi, axis=1, keepdims=True)
        d = np.einsum("iab,ba->bi", N, xi)
        cand, e, _ = _project(mech, targets, q + step * d, free, iters=6)
        good = (np.linalg.norm(e, axis=1) <= 1e-11) & \
            (np.linalg.norm(cand - q, axis=1) <= 2.0 * step)
        q = np.where(good[:, None], cand, q)
        out[:, k], ok[:, k] = q, good
    return out, ok


class _UnionFind:
    def __init__(self, n: int) -> None:
        self.parent = np.arange(n)

    def find(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return int(i)

    def union(self, a: int, b: int) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[max(ra, rb)] = min(ra, rb)


def steer(mech: Mechanism, targets: TaskTargets, a: np.ndarray, b: np.ndarray,
          periodic: np.ndarray, step: float = 0.2, iterations: int = 80,
          box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """(P,) True where a walk on the manifold from a (P, n) reaches b (P, n).

    Each step moves along the projection of (b - q) on the tangent space, by at most
    ``step``, and is corrected back onto the manifold; a walk that stops getting closer
    (a local minimum of the distance on the manifold) ends unreached: False means only
    "not shown to be connected". ``box``: (lower, upper) (n,) bounds on the walk, in the
    coordinates of a and b (a step that would leave them ends the walk unreached).
    """
    q = a.copy()
    P = q.shape[0]
    free = np.ones(q.shape, dtype=bool)
    reached = np.zeros(P, dtype=bool)
    active = np.arange(P)
    dist = np.linalg.norm(difference(b, q, periodic), axis=1)
    for _ in range(iterations):
        reached[active[dist[active] <= step]] = True
        active = active[~reached[active]]
        if not active.size:
            break
        d = difference(b[active], q[active], periodic)
        _, J = task_residuals(mech, q[active], targets.take(active))
        JJt = np.einsum("bij,bkj->bik", J, J)
        y = np.linalg.solve(JJt, np.einsum("bij,bj->bi", J, d)[..., None])[..., 0]
        g = d - np.einsum("bji,bj->bi", J, y)
        gn = np.linalg.norm(g, axis=1)
        move = np.minimum(step, dist[active])[:, None] * g / np.where(gn > 0, gn, 1.0)[:, None]
        cand, e, _ = _project(mech, targets.take(active), q[active] + move, free[active],
                              iters=6)
        nd = np.linalg.norm(difference(b[active], cand, periodic), axis=1)
        progress = (np.linalg.norm(e, axis=1) <= 1e-11) & (nd < dist[active] - 1e-3 * step) & \
            (gn > 1e-3 * dist[active])
        if box is not None:  # stop 37's audit: pieces apart inside the limits were joined
            with np.errstate(invalid="ignore"):
                progress &= np.all((cand >= box[0] - 1e-12) & (cand <= box[1] + 1e-12), axis=1)
        ok = active[progress]
        q[ok], dist[ok] = cand[progress], nd[progress]
        active = ok
    return reached


def _connect(mech: Mechanism, target: TaskTargets, sols: np.ndarray, periodic: np.ndarray,
             neighbours: int = 3, rounds: int = 3,
             box: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Component label of each solution (S, n), by steering between them on the manifold.

    First to each solution's nearest neighbours, then between the closest solutions of the
    groups still apart; ``box``: the walks stay within these bounds (:func:`steer`).
    """
    S = sols.shape[0]
    uf = _UnionFind(S)
    if S == 1:
        return np.zeros(1, dtype=int)
    D = np.linalg.norm(difference(sols[:, None], sols[None], periodic), axis=2)
    np.fill_diagonal(D, np.inf)
    pairs = {(min(i, j), max(i, j)) for i in range(S)
             for j in np.argsort(D[i])[:neighbours]}
    for _ in range(rounds):
        pairs = {(i, j) for i, j in pairs if uf.find(i) != uf.find(j)}
        if not pairs:
            break
        ii, jj = np.array(sorted(pairs)).T
        ok = steer(mech, target.take(np.zeros(ii.size, dtype=int)), sols[ii], sols[jj], periodic,
                   box=box)
        ok |= steer(mech, target.take(np.zeros(ii.size, dtype=int)), sols[jj], sols[ii],
                    periodic, box=box) & ~ok
        for a, b in zip(ii[ok], jj[ok]):
            uf.union(int(a), int(b))
        roots = np.array([uf.find(i) for i in range(S)])
        groups = np.unique(roots)
        if groups.size == 1:
            break
        # the closest pairs between groups still apart
        pairs = set()
        for x in range(groups.size):
            for y in range(x + 1, groups.size):
                ia, ib = np.flatnonzero(roots == groups[x]), np.flatnonzero(roots == groups[y])
                sub = D[np.ix_(ia, ib)]
                for flat in np.argsort(sub, axis=None)[:2]:
                    a, b = np.unravel_index(flat, sub.shape)
                    pairs.add((min(ia[a], ib[b]), max(ia[a], ib[b])))
    roots = np.array([uf.find(i) for i in range(S)])
    _, labels = np.unique(roots, return_inverse=True)
    return labels


def _sheet(values: np.ndarray, periodic: bool) -> np.ndarray:
    """Values of one joint on one sheet.

    A periodic joint's angles are cut at their largest gap on the circle, so that a range
    that is not the whole circle is an interval.
    """
    if not periodic:
        return values.copy()
    w = (values + np.pi) % TWO_PI - np.pi
    order = np.sort(w)
    gaps = np.diff(np.concatenate([order, [order[0] + TWO_PI]]))
    base = order[(int(np.argmax(gaps)) + 1) % order.size]
    return base + (w - base) % TWO_PI


def _ranges(mech: Mechanism, target: TaskTargets, pts: np.ndarray, periodic: np.ndarray,
            lower: np.ndarray | None, upper: np.ndarray | None
            ) -> tuple[tuple[JointRange, ...], list[CriticalPoint]]:
    """Certified ranges of every joint over samples ``pts`` of one connected piece.

    From the EXTREME_STARTS samples with the largest (smallest) value of each joint, the
    joint is maximized (minimized) on the manifold within the bounds; a range end is
    certified when such an ascent ends on a critical point or a bound beyond every sample.
    """
    n = mech.n
    lo_lim = np.full(n, -np.inf) if lower is None else lower
    hi_lim = np.full(n, np.inf) if upper is None else upper
    bounded = np.isfinite(lo_lim) & np.isfinite(hi_lim) & (hi_lim - lo_lim < TWO_PI)
    # a joint with limits narrower than a turn stays on the limits' sheet (pts are there)
    sheets = [pts[:, j].copy() if bounded[j] else _sheet(pts[:, j], bool(periodic[j]))
              for j in range(n)]
    starts, joints, dirs, base = [], [], [], []
    for j in range(n):
        for d in (1.0, -1.0):
            order = np.argsort(-d * sheets[j])[:EXTREME_STARTS]
            starts.append(pts[order])
            joints += [j] * order.size
            dirs += [d] * order.size
            base.append(sheets[j][order] - pts[order, j])  # sheet offset of each start
    S = np.concatenate(starts)
    ex = joint_extremes(mech, target.take(np.zeros(len(S), dtype=int)), S, np.array(joints),
                        np.array(dirs), lower, upper)
    joints_a, dirs_a, offset = np.array(joints), np.array(dirs), np.concatenate(base)
    value = ex.value + offset
    out, crit = [], []
    for j in range(n):
        v = sheets[j]
        ends = []
        for d in (1.0, -1.0):
            hit = np.flatnonzero((joints_a == j) & (dirs_a == d) & ex.certified)
            best = d * max(d * v.max(), *(d * value[hit])) if hit.size else \
                (v.max() if d > 0 else v.min())
            k = hit[np.argmax(d * value[hit])] if hit.size else None
            ends.append((best, k is not None and d * value[k] >= d * best - 1e-12, k))
        (hi, hi_ok, k_hi), (lo, lo_ok, k_lo) = ends
        if bounded[j]:
            lo, hi = max(lo, float(lo_lim[j])), min(hi, float(hi_lim[j]))
        elif periodic[j] and hi - lo >= TWO_PI - 1e-9:
            out.append(JointRange(j, -np.pi, np.pi, True))
            continue
        certified = hi_ok and lo_ok
        if periodic[j] and not bounded[j] and not certified and \
                TWO_PI - (v.max() - v.min()) <= 4 * WALK_STEP:
            # no certified end and the samples leave no real gap: the joint turns around
            out.append(JointRange(j, -np.pi, np.pi, True))
            continue
        start = (lo + np.pi) % TWO_PI - np.pi if periodic[j] and not bounded[j] else lo
        # an inner approximation: certified ends are local extremes, the range may be wider
        out.append(JointRange(j, float(start), float(start + hi - lo), False, certified,
                              exact=False))
        for k, kind in ((k_hi, "max"), (k_lo, "min")):
            if k is not None:
                crit.append(CriticalPoint(joint=j, q=wrap(ex.q[k], periodic),
                                          arc=float("nan"), rho=float(ex.rho[k]),
                                          value=float(ex.value[k]), kind=kind))
    return tuple(out), crit


def sampled_components(
    mech: Mechanism, target: TaskTargets, solutions: np.ndarray, lower: np.ndarray,
    upper: np.ndarray, periodic: np.ndarray, max_failures: int, seed: int = 0,
) -> list[Component]:
    """The components of one target's manifold (r >= 2) from its IK solutions (S, n).

    Solutions are grouped by :func:`steer` (a count of components is therefore an upper
    bound: two groups that no walk joined may still be one component); each group is
    sampled by random walks from its solutions.
    """
    rng = generator(seed, "manifolds.walk")
    labels = _connect(mech, target, solutions, periodic)
    W = solutions.shape[0]
    walks, ok = _walk(mech, target.take(np.zeros(W, dtype=int)), solutions, WALK_STEPS,
                      WALK_STEP, rng)
    out = []
    for c in range(labels.max() + 1):
        mine = labels == c
        pts = walks[mine][ok[mine]]
        ranges, crit = _ranges(mech, target, pts, periodic, None, None)
        runs = _pieces(mech, target, pts, periodic, lower, upper)
        wc = engine_worst_case(mech, wrap(pts, periodic), max_failures=max_failures)
        e, J = task_residuals(mech, pts, target.take(np.zeros(len(pts), dtype=int)))
        out.append(Component(
            points=wrap(pts, periodic), arc=np.full(len(pts), np.nan), closed=False,
            reason="sampled", rho=null_row_norms(J), worst=wc.worst, sigma_min=wc.sigma_min,
            manipulability=wc.manipulability, ranges=ranges, critical=tuple(crit),
            singular=(), runs=runs, seeds=int(mine.sum()),
            residual=float(np.linalg.norm(e, axis=1).max())))
    return out


def _join_picks(mech: Mechanism, target: TaskTargets, sub: np.ndarray, pick: np.ndarray,
                lab: np.ndarray, periodic: np.ndarray, box: tuple[np.ndarray, np.ndarray],
                tries: int = 3) -> np.ndarray:
    """Each sample's group: that of the nearest pick a walk inside ``box`` reaches (-1: none).

    Stop 37's review: joined to its nearest pick by straight distance, a sample beside a
    gap inside the limits could join the group across it and widen that group's range. A
    sample no walk joins to one of its ``tries`` nearest picks is left out (its group's
    ranges stay inner approximations, never wider).
    """
    labels = np.full(sub.shape[0], -1)
    labels[pick] = lab
    D = np.linalg.norm(difference(sub[:, None], sub[pick][None], periodic), axis=2)
    order = np.argsort(D, axis=1)
    for k in range(min(tries, pick.size)):
        todo = np.flatnonzero(labels < 0)
        if not todo.size:
            break
        near = pick[order[todo, k]]
        ok = steer(mech, target.take(np.zeros(todo.size, dtype=int)), sub[todo], sub[near],
                   periodic, step=0.05, box=box)
        labels[todo[ok]] = labels[near[ok]]
    return labels


def _pieces(mech: Mechanism, target: TaskTargets, pts: np.ndarray, periodic: np.ndarray,
            lower: np.ndarray, upper: np.ndarray) -> tuple[Run, ...]:
    """The pieces of a sampled component inside the limits, with certified ranges.

    The samples inside are grouped by :func:`steer` within the limits' box (a walk that
    would leave the box does not connect) and each group's ranges are optimized within
    the bounds.
    """
    inside = inside_limits(pts, lower, upper, periodic).all(axis=1)
    if not inside.any():
        return ()
    with np.errstate(invalid="ignore"):
        centre = np.where(np.isfinite(lower) & np.isfinite(upper), 0.5 * (lower + upper), 0.0)
    # the samples inside, moved onto the limits' sheet so that bounds apply to them directly
    sub = centre + difference(pts[inside], centre, periodic)
    if sub.shape[0] > 24:  # group a subset; the rest join the group of their nearest
        pick = np.linspace(0, sub.shape[0] - 1, 24).astype(int)
    else:
        pick = np.arange(sub.shape[0])
    lab = _connect(mech, target, sub[pick], periodic, box=(lower, upper))
    labels = _join_picks(mech, target, sub, pick, lab, periodic, (lower, upper))
    out = []
    for c in range(lab.max() + 1):
        if not np.any(labels == c):
            continue
        ranges, _ = _ranges(mech, target, sub[labels == c], periodic, lower, upper)
        out.append(Run(start=None, end=None, start_limit=None, end_limit=None,
                       length=float("nan"), ranges=ranges))
    return tuple(out)
