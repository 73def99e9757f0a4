"""Inverse kinematics from many seeds at once: damped least squares (Levenberg-Marquardt).

Pinocchio has no generic inverse kinematics; this is the small solver the manifold engine
needs: for B (seed, target) pairs at once, steps dq = -J^T (J J^T + lam I)^-1 e on the task
residual of :func:`fault_tolerance.robot.task.task_residuals`, with a damping lam per pair
that shrinks after a successful step and grows after a failed one (Marquardt's rule), and
plain Gauss-Newton (minimum-norm) steps once the residual is small, so the last digits
converge quadratically. Joint limits are not imposed: the self-motion manifold lives on
the whole torus of the revolute joints (limits are applied to it afterwards). A pair whose
residual stagnates above 1e-6 (a local minimum) stops early (:data:`IK_STALL`). Optionally
(``free``, ``lower``/``upper``) joints are held still and the others kept in a box (a
joint the step would take out stops on its face and the others take the step of the
residual that leaves, :func:`_box_step`): inverse kinematics with locked joints, or inside
artificial limits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, compiled_task, target_rows, task_residuals

#: Residual norm (metres and radians) at which a pair has converged.
IK_TOL = 1e-12
#: Iteration limit of :func:`solve_ik`.
IK_ITERATIONS = 200
#: Residual norm below which steps are undamped (Gauss-Newton).
_NEWTON_ZONE = 1e-4
#: A pair stops (stagnation: a local minimum of the residual, or a crawl towards none)
#: after an accepted step that reduced its residual norm by less than this fraction while
#: the norm was above :data:`IK_STALL_FLOOR`, as MINPACK's ``ftol`` ends Levenberg-Marquardt.
#: Measured on 12,800 seeds of the 7R arm and of the Panda (64 per target, 200 targets): no
#: pair that would have converged stops; 15 % and 28 % of the iterations are saved.
IK_STALL = 1e-8
#: The residual norm below which a pair never stops for stagnation (its Newton steps).
IK_STALL_FLOOR = 1e-6
#: The compiled IK runs its pairs on the kernel's lanes; once no pair is waiting and this
#: many or fewer are still running, they continue one at a time (a pass over a few lanes
#: costs more than their one-row iterations: :mod:`fault_tolerance.batch.numba_ik`).
IK_LANES_TAIL = 4


def _dls_step(J: np.ndarray, e: np.ndarray, damp: np.ndarray, eye: np.ndarray) -> np.ndarray:
    """(B, n) the damped least-squares steps -J^T (J J^T + damp I)^-1 e of (B, m, n) J."""
    A = np.einsum("bij,bkj->bik", J, J) + damp[:, None, None] * eye
    # a tiny regularization keeps the solve defined at singular configurations
    A += 1e-14 * np.einsum("bii->b", A)[:, None, None] * eye
    return -np.einsum("bji,bj->bi", J, np.linalg.solve(A, e[..., None])[..., 0])


def _box_step(J: np.ndarray, e: np.ndarray, damp: np.ndarray, eye: np.ndarray,
              q: np.ndarray, cand: np.ndarray, lower: np.ndarray,
              upper: np.ndarray) -> np.ndarray:
    """(B, n) the step's end kept in the box [lower, upper], clipped joints on their face.

    The other joints take the damped step of the residual the clipped joints leave.
    Clipping alone drops the clipped joints' share of the step, so a solution on a face
    of the box (a joint at an artificial limit) was approached linearly and, within the
    iteration limit or the stall rule, often not reached: on the planar 4R inside
    A = [-0.5, 0.5] x [0.3, 1.2]^3, 14 of 400 tips of configurations on two faces were
    missed (residuals 3e-8 to 8e-5 against a tolerance of 1e-9); with this step, none.
    """
    clipped = (cand < lower) | (cand > upper)
    rows = np.flatnonzero(clipped.any(axis=1))
    if rows.size:
        c = clipped[rows]
        fixed = np.where(c, np.clip(cand[rows], lower[rows], upper[rows]) - q[rows], 0.0)
        Jr = J[rows]
        rest = e[rows] + np.einsum("bij,bj->bi", Jr, fixed)
        cand = cand.copy()
        cand[rows] = q[rows] + fixed + _dls_step(Jr * ~c[:, None, :], rest, damp[rows], eye)
    return np.clip(cand, lower, upper)


@dataclass(frozen=True, eq=False)
class IKSolution:
    """Solutions of B (seed, target) pairs.

    Attributes:
        q: (B, n) final configurations (joint units; revolute joints not wrapped).
        error: (B,) final residual norms (metres and radians).
        converged: (B,) ``error <= IK_TOL``.
        iterations: iterations used.
    """

    q: np.ndarray
    error: np.ndarray
    converged: np.ndarray
    iterations: int


def solve_ik(
    mech: Mechanism,
    seeds: np.ndarray,
    targets: TaskTargets,
    tol: float = IK_TOL,
    max_iter: int = IK_ITERATIONS,
    free: np.ndarray | None = None,
    lower: np.ndarray | None = None,
    upper: np.ndarray | None = None,
) -> IKSolution:
    """Solve f(q) = x from each seed (B, n) for its target (B targets, or one for all).

    Args:
        mech: the mechanism.
        seeds: (B, n) starting configurations.
        targets: B targets, or one for every seed.
        tol: residual norm of convergence.
        max_iter: iteration limit.
        free: (B, n) or (n,) False for the joints that stay at their seed value.
        lower: (B, n) or (n,) box the steps are clipped to (-inf: none); with ``upper``.
        upper: (B, n) or (n,) upper end of the box.

    Returns:
        An :class:`IKSolution`; pairs that did not reach ``tol`` keep their best point.
        Compiled (:func:`fault_tolerance.batch.numba_trace.ik_batch`, the pairs on the
        kernel's lanes) when the engine is and neither ``free`` nor a box is given; the
        same iteration.
    """
    q = np.array(seeds, dtype=float, copy=True)
    B, _n = q.shape
    idx = np.zeros(B, dtype=int) if len(targets) == 1 and B > 1 else np.arange(B)
    # the compiled solver has neither locked joints nor a box: those take the numpy loop
    plain = free is None and lower is None and upper is None
    task = compiled_task(mech) if plain else None
    if task is not None:
        err = np.empty(B)
        it = compiled.trace_kernels()[0].ik_batch(
            task, *target_rows(targets.take(idx), B), q, float(tol), int(max_iter),
            _NEWTON_ZONE, (IK_STALL, IK_STALL_FLOOR), err, IK_LANES_TAIL) if B else 0
        return IKSolution(q=q, error=err, converged=err <= tol, iterations=int(it))
    e, J = task_residuals(mech, q, targets.take(idx))
    err = np.linalg.norm(e, axis=1)
    lam = np.full(B, 1e-2)
    stopped = np.zeros(B, dtype=bool)  # stagnated
    active = np.flatnonzero(err > tol)
    it = 0
    m = e.shape[1]
    eye = np.eye(m)
    mask = None if free is None else np.broadcast_to(np.asarray(free, bool), q.shape)
    box = None if lower is None or upper is None else (np.broadcast_to(lower, q.shape),
                                                       np.broadcast_to(upper, q.shape))
    while active.size and it < max_iter:
        it += 1
        Ja, ea = J[active], e[active]
        if mask is not None:
            Ja = Ja * mask[active][:, None, :]
        damp = np.where(err[active] < _NEWTON_ZONE, 0.0, lam[active])
        step = _dls_step(Ja, ea, damp, eye)
        cand = q[active] + step
        if box is not None:
            cand = _box_step(Ja, ea, damp, eye, q[active], cand, box[0][active],
                             box[1][active])
        e2, J2 = task_residuals(mech, cand, targets.take(idx[active]))
        err2 = np.linalg.norm(e2, axis=1)
        better = err2 < err[active]
        stalled = active[better & (err2 > IK_STALL_FLOOR) &
                         (err[active] - err2 <= IK_STALL * err[active])]
        win = active[better]
        q[win], e[win], J[win], err[win] = cand[better], e2[better], J2[better], err2[better]
        lam[win] = np.maximum(lam[win] / 3.0, 1e-9)
        lose = active[~better]
        lam[lose] *= 4.0
        # pairs that cannot improve (damping exhausted), stagnate or have converged stop
        stopped[stalled] = True
        active = active[(err[active] > tol) & (lam[active] < 1e8) & ~stopped[active]]
    return IKSolution(q=q, error=err, converged=err <= tol, iterations=it)
