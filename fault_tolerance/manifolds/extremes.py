"""The extremes of one joint over a self-motion manifold of any dimension r.

On the manifold M = {q : e(q) = 0} of a target, q_i is largest or smallest where its
gradient e_i is normal to M, i.e. e_i = J^T lambda for some multipliers lambda: there the
i-th row of the null-space basis N vanishes, so rho_i = |N_i| = 0, the certificate every
extreme carries. Each extreme is found from a start on M by:

1. Riemannian gradient steps: q <- correct(q +- a P_N e_i), with P_N e_i the projection of
   e_i on the tangent space (its norm is rho_i), a growing while q_i improves;
2. Newton on the Karush-Kuhn-Tucker system  e(q) = 0,  e_i - J(q)^T lambda = 0  (n + m
   equations), with the Hessians of the task rows from central differences of the
   Jacobian, which converges quadratically to the critical point near the start.

Everything is vectorized over problems (target, joint, direction, start).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch.factor import factor_batch_last
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals

#: Gradient iterations before Newton takes over.
GRADIENT_STEPS = 30
#: Newton iterations at most.
NEWTON_STEPS = 12
#: Central-difference step for the task Hessians (rad, m).
HESSIAN_STEP = 1e-5
#: rho_i at a certified extreme.
CRITICAL_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class Extremes:
    """Critical points reached from B starts.

    Attributes:
        q: (B, n) the points (continuous coordinates from the starts).
        value: (B,) q_joint there.
        rho: (B,) rho_joint there (|N_joint|): the certificate, 0 at a critical point.
        residual: (B,) task residual there.
        certified: (B,) rho <= CRITICAL_TOL (or the joint at its bound), the residual
            within tolerance and q inside the bounds.
        at_bound: (B,) the extreme is the joint's own bound.
    """

    q: np.ndarray
    value: np.ndarray
    rho: np.ndarray
    residual: np.ndarray
    certified: np.ndarray
    at_bound: np.ndarray


def null_row_norms(J: np.ndarray) -> np.ndarray:
    """|N_i| (B, n) for an orthonormal null-space basis N of each (B, m, n) Jacobian.

    From the batch kernel's Householder factor: rho_i of a single failure, without the
    cancellation of 1 - |J^+ J e_i|^2 as rho_i -> 0 (and without the kernel's clip to 0
    below 1e-7: the value itself is the certificate).
    """
    fac = factor_batch_last(np.ascontiguousarray(np.moveaxis(J, 0, -1)), lower=False)
    return np.sqrt(np.einsum("iab,iab->bi", fac.null, fac.null))


def _project(mech: Mechanism, targets: TaskTargets, q: np.ndarray, free: np.ndarray,
             iters: int = 8) -> tuple:
    """Minimum-norm Newton onto the manifold moving only the free joints: (q, e, J)."""
    for _ in range(iters):
        e, J = task_residuals(mech, q, targets)
        if np.all(np.linalg.norm(e, axis=1) <= 1e-13):
            break
        Jf = J * free[:, None, :]
        JJt = np.einsum("bij,bkj->bik", Jf, Jf)
        q = q - np.einsum("bji,bj->bi", Jf, _solve(JJt, e))
    e, J = task_residuals(mech, q, targets)
    return q, e, J


def _solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched solve of A x = b, least squares for singular members."""
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.stack([np.linalg.lstsq(a, v, rcond=None)[0] for a, v in zip(A, b)])


def _tangent_gradient(J: np.ndarray, joint: np.ndarray,
                      free: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(g (B, n), lambda (B, m)) with e_joint = J_free^T lambda + g.

    g is tangent to the manifold with the held joints fixed (0 there).
    """
    B = J.shape[0]
    Jf = J * free[:, None, :]
    JJt = np.einsum("bij,bkj->bik", Jf, Jf)
    lam = _solve(JJt, Jf[np.arange(B), :, joint])
    g = -np.einsum("bji,bj->bi", Jf, lam)
    g[np.arange(B), joint] += 1.0
    return g * free, lam


def _hessian_contraction(
    mech: Mechanism, targets: TaskTargets, q: np.ndarray, lam: np.ndarray
) -> np.ndarray:
    """sum_k lambda_k d^2 e_k / dq^2 (B, n, n), by central differences of the Jacobian."""
    B, n = q.shape
    h = HESSIAN_STEP
    shifts = np.concatenate([np.eye(n), -np.eye(n)]) * h  # (2n, n)
    qq = (q[:, None, :] + shifts[None]).reshape(-1, n)
    _, Jq = task_residuals(mech, qq, targets.take(np.repeat(np.arange(B), 2 * n)))
    Jq = Jq.reshape(B, 2, n, -1, n)
    dJ = (Jq[:, 0] - Jq[:, 1]) / (2 * h)  # (B, j, m, n): d J / d q_j
    H = np.einsum("bk,bjki->bij", lam, dJ)
    return 0.5 * (H + np.swapaxes(H, 1, 2))


def joint_extremes(
    mech: Mechanism,
    targets: TaskTargets,
    starts: np.ndarray,
    joint: np.ndarray,
    direction: np.ndarray,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
) -> Extremes:
    """From each start (B, n) on its target's manifold, the nearest extreme of q_joint.

    Args:
        mech: the mechanism.
        targets: B targets (one per start).
        starts: (B, n) points on the manifolds (inside the bounds, if any).
        joint: (B,) the joint of each problem.
        direction: (B,) +1 to maximize q_joint, -1 to minimize.
        lower: (n,) bounds the other joints must respect (None: unbounded); a joint that
            reaches a bound is held there while the rest move (an active set), and the
            extreme may be where ``joint`` itself reaches its bound.
        upper: (n,) upper bounds.

    Returns:
        The :class:`Extremes` reached; a start whose ascent never settles (the joint turns
        fully around) ends uncertified.
    """
    n = mech.n
    lo = np.full(n, -np.inf) if lower is None else np.asarray(lower, float)
    hi = np.full(n, np.inf) if upper is None else np.asarray(upper, float)
    B = starts.shape[0]
    rows = np.arange(B)
    free = np.ones((B, n), dtype=bool)
    q, e, J = _project(mech, targets, np.array(starts, dtype=float), free)
    step = np.full(B, 0.1)
    for _ in range(GRADIENT_STEPS):
        g, _ = _tangent_gradient(J, joint, free)
        g *= direction[:, None]
        g[~free[rows, joint]] = 0.0  # on its own bound: the extreme
        if np.all(np.linalg.norm(g, axis=1) < 1e-3):
            break
        cand = q + step[:, None] * g
        hit = free & ((cand < lo) | (cand > hi))
        cand = np.clip(cand, lo, hi)
        nfree = free & ~hit  # the joint itself is held once it reaches its bound: done
        cand, ec, Jc = _project(mech, targets, cand, nfree, iters=4)
        ok = (np.linalg.norm(ec, axis=1) <= 1e-10) & \
            (direction * (cand[rows, joint] - q[rows, joint]) > 0) & \
            np.all((cand >= lo - 1e-12) & (cand <= hi + 1e-12), axis=1)
        q[ok], e[ok], J[ok], free[ok] = cand[ok], ec[ok], Jc[ok], nfree[ok]
        step = np.where(ok, np.minimum(step * 2.0, 1.0), step * 0.3)
        free = _release(J, joint, direction, free, q, lo, hi)
    q, e, J, free = _newton(mech, targets, q, e, J, joint, free, lo, hi)
    return _certify(mech, targets, q, joint, direction, free, lo, hi)


def _release(J: np.ndarray, joint: np.ndarray, direction: np.ndarray, free: np.ndarray,
             q: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Free the held joints whose bound no longer holds the ascent back."""
    g_all, _ = _tangent_gradient(J, joint, np.ones_like(free))
    g_all *= direction[:, None]
    at_lo = np.isclose(q, lo, rtol=0, atol=1e-12)
    at_hi = np.isclose(q, hi, rtol=0, atol=1e-12)
    inward = (at_lo & (g_all > 0)) | (at_hi & (g_all < 0))
    out = free | (~free & inward)
    rows = np.arange(q.shape[0])
    out[rows, joint] = free[rows, joint]  # the joint on its own bound stays there
    return out


def _kkt(J: np.ndarray, e: np.ndarray, joint: np.ndarray, free: np.ndarray,
         q: np.ndarray, bound: np.ndarray, held: np.ndarray) -> tuple:
    """(F (B, n + m), g, lambda): the KKT residual [e_joint - J_free^T lambda; e].

    The rows of held joints are q_j - bound_j instead.
    """
    g, lam = _tangent_gradient(J, joint, free)
    F = np.concatenate([g, e], axis=1)
    F[:, : q.shape[1]] = np.where(held, q - bound, F[:, : q.shape[1]])
    return F, g, lam


def _hold(mech: Mechanism, targets: TaskTargets, a: np.ndarray, full: np.ndarray,
          over: np.ndarray, joint: np.ndarray, lo: np.ndarray, hi: np.ndarray, q: np.ndarray,
          e: np.ndarray, J: np.ndarray, F: np.ndarray, lam: np.ndarray, norm: np.ndarray,
          free: np.ndarray, held: np.ndarray, bound: np.ndarray, active: np.ndarray) -> None:
    """Hold at their bounds the joints a Newton step of rows ``a`` would push past them.

    The rows' points move onto the manifold with those joints held (every array is
    updated in place); a problem whose own joint reaches its bound is done.
    """
    r_, c_ = np.nonzero(over)
    rows_o = a[r_]
    free[rows_o, c_] = False
    held[rows_o, c_] = c_ != joint[rows_o]
    bound[rows_o, c_] = np.clip(full[r_, c_], lo[c_], hi[c_])
    active[rows_o[c_ == joint[rows_o]]] = False  # the joint reaches its own bound
    fix = np.unique(rows_o)
    qb = q[fix].copy()
    qb[~free[fix]] = bound[fix][~free[fix]]
    qp, ep, Jp = _project(mech, targets.take(fix), qb, free[fix], iters=8)
    q[fix], e[fix], J[fix] = qp, ep, Jp
    Fn, _, lamn = _kkt(Jp, ep, joint[fix], free[fix], qp, bound[fix], held[fix])
    F[fix], lam[fix], norm[fix] = Fn, lamn, np.linalg.norm(Fn, axis=1)


def _newton(mech: Mechanism, targets: TaskTargets, q: np.ndarray, e: np.ndarray,
            J: np.ndarray, joint: np.ndarray, free: np.ndarray, lo: np.ndarray,
            hi: np.ndarray) -> tuple:
    """Newton on the KKT system with the held joints as equality constraints.

    Each step is halved until the KKT residual decreases (a step that never does ends the
    problem). A step that would take a joint past its bound holds that joint at the bound instead
    (it joins the active set) and the system is solved again. Returns (q, e, J, free).
    """
    B, m, n = J.shape
    rows = np.arange(B)
    held = ~free
    held[rows, joint] = False
    active = free[rows, joint].copy()  # a joint on its own bound needs no refinement
    bound = q.copy()
    F, _, lam = _kkt(J, e, joint, free, q, bound, held)
    norm = np.linalg.norm(F, axis=1)
    for _ in range(NEWTON_STEPS):
        active &= norm > 1e-14
        a = np.flatnonzero(active)
        if not a.size:
            break
        H = _hessian_contraction(mech, targets.take(a), q[a], lam[a])
        Jf = J[a] * free[a, None, :]
        K = np.zeros((a.size, n + m, n + m))
        K[:, :n, :n] = -H
        K[:, :n, n:] = -np.swapaxes(Jf, 1, 2)
        K[:, n:, :n] = J[a]
        h_b, h_j = np.nonzero(held[a])
        K[h_b, h_j, :] = 0.0
        K[h_b, h_j, h_j] = 1.0
        d = _solve(K, -F[a])[:, :n]
        full = q[a] + d
        over = (full < lo) | (full > hi)
        if over.any():  # hold the joints the step would push past a bound, and solve again
            _hold(mech, targets, a, full, over, joint, lo, hi, q, e, J, F, lam, norm, free,
                  held, bound, active)
            continue
        t = np.ones(a.size)
        pending = np.ones(a.size, dtype=bool)
        for _ in range(6):
            idx = np.flatnonzero(pending)
            if not idx.size:
                break
            rows_a = a[idx]
            qn = q[rows_a] + t[idx, None] * d[idx]
            en, Jn = task_residuals(mech, qn, targets.take(rows_a))
            Fn, _, lamn = _kkt(Jn, en, joint[rows_a], free[rows_a], qn, bound[rows_a],
                               held[rows_a])
            nn = np.linalg.norm(Fn, axis=1)
            better = nn < norm[rows_a]
            w = rows_a[better]
            q[w], e[w], J[w], F[w], lam[w], norm[w] = qn[better], en[better], Jn[better], \
                Fn[better], lamn[better], nn[better]
            pending[idx[better]] = False
            t[idx[~better]] *= 0.5
        active[a[pending]] = False  # no decrease along the Newton direction: stop
    return q, e, J, free


def _certify(mech: Mechanism, targets: TaskTargets, q: np.ndarray, joint: np.ndarray,
             direction: np.ndarray, free: np.ndarray, lo: np.ndarray,
             hi: np.ndarray) -> Extremes:
    """The :class:`Extremes` with rho_joint of the free joints' Jacobian as certificate."""
    B = q.shape[0]
    rows = np.arange(B)
    e, J = task_residuals(mech, q, targets)
    on_bound = ~free[rows, joint]
    Jf = J * free[:, None, :]
    # the held joints' columns are removed: rho of the joint in the reduced mechanism
    rho = np.zeros(B)
    for k in np.unique(free, axis=0):
        sel = np.all(free == k, axis=1) & ~on_bound
        if sel.any():
            cols = np.flatnonzero(k)
            pos = np.searchsorted(cols, joint[sel])
            rho[sel] = null_row_norms(Jf[sel][:, :, cols])[np.arange(sel.sum()), pos]
    res = np.linalg.norm(e, axis=1)
    inside = np.all((q >= lo - 1e-10) & (q <= hi + 1e-10), axis=1)
    ok = ((rho <= CRITICAL_TOL) | on_bound) & (res <= 1e-11) & inside
    return Extremes(q=q, value=q[rows, joint].copy(), rho=rho, residual=res, certified=ok,
                    at_bound=on_bound)
