"""The local optimum of the worst-case rho_1 at one task target (r >= 2), by SLSQP.

The max-min of the single-failure indices is written as a smooth problem in (q, t):

    maximize t  subject to  rho_i(q) >= t (each joint i that can fail),
                            e(q) = 0 (the task target),
                            log w(q) >= log W (the dexterity floor),  lower <= q <= upper,

with rho_i = |N_i| the row norms of an orthonormal basis of the null space of the task
Jacobian (rho_i^2 is the diagonal of the projector), their gradients by central
differences (all 2n perturbed configurations in one batch), and the task residual and its
derivative from :func:`fault_tolerance.robot.task.task_residuals`. Where several rho_i are
equal at the optimum (a kink of the worst case, where a random ascent stalls) the epigraph
form has an ordinary KKT point. It is what ``search --pose`` solves (the same objective,
floor and limits) from one start: the best start of the map's ascent.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.core.analysis import null_spaces_batch
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals

__all__ = ["FD_STEP", "polish"]

#: Central-difference step of the rho_i gradients (rad, m).
FD_STEP = 1e-6


def _rho_and_log_w(mech: Mechanism, tg: TaskTargets, qs: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(rho_i (B, n), log w (B,)) of configurations qs (B, n) in the task of ``tg``."""
    _, J = task_residuals(mech, qs, tg.take(np.zeros(len(qs), dtype=int)))
    N, s = null_spaces_batch(J, return_singular_values=True)
    return np.linalg.norm(N, axis=2), np.sum(np.log(np.maximum(s, 1e-300)), axis=1)


def _values_and_gradients(mech: Mechanism, tg: TaskTargets, q: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(values (n + 1,), gradients (n + 1, n)): rho_1..rho_n and log w, and d/dq."""
    n = q.size
    steps = np.vstack([np.zeros(n), FD_STEP * np.eye(n), -FD_STEP * np.eye(n)])
    rho, logw = _rho_and_log_w(mech, tg, q[None] + steps)
    vals = np.concatenate([rho, logw[:, None]], axis=1)  # (2n + 1, n + 1)
    grad = (vals[1: n + 1] - vals[n + 1:]).T / (2 * FD_STEP)
    return vals[0], grad


def polish(mech: Mechanism, tg: TaskTargets, q0: np.ndarray, floor: float,
           iterations: int = 60) -> tuple[np.ndarray, float] | None:
    """(q, min_i rho_i) of the local optimum from q0 on the target ``tg`` (one row).

    None when SLSQP ends at a point that does not hold the target (1e-9), leaves the
    limits, or is below the floor. ``floor``: W on w(J) (0: none). The joints of
    ``mech.cannot_fail`` take no constraint (the worst case over the others).
    """
    from scipy.optimize import minimize

    n = q0.size
    excluded = set(mech.cannot_fail_columns)
    cols = np.array([i for i in range(n) if i not in excluded])  # the joints that can fail
    lo = [float(v) if np.isfinite(v) else None for v in mech.lower]
    hi = [float(v) if np.isfinite(v) else None for v in mech.upper]
    cache: dict = {}

    def vg(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = x[:n].tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = _values_and_gradients(mech, tg, x[:n].copy())
        return cache[key]

    def ineq(x: np.ndarray) -> np.ndarray:
        v, _ = vg(x)
        out = v[cols] - x[n]
        return np.append(out, v[n] - np.log(floor)) if floor > 0 else out

    def ineq_jac(x: np.ndarray) -> np.ndarray:
        _, g = vg(x)
        rows = np.hstack([g[cols], -np.ones((len(cols), 1))])
        return np.vstack([rows, np.append(g[n], 0.0)]) if floor > 0 else rows

    def eq(x: np.ndarray) -> np.ndarray:
        return task_residuals(mech, x[None, :n], tg)[0][0]

    def eq_jac(x: np.ndarray) -> np.ndarray:
        de = task_residuals(mech, x[None, :n], tg)[1][0]
        return np.hstack([de, np.zeros((de.shape[0], 1))])

    rho0, _ = vg(np.append(q0, 0.0))
    x0 = np.append(q0, rho0[cols].min())
    res = minimize(lambda x: -x[n], x0, jac=lambda x: np.append(np.zeros(n), -1.0),
                   method="SLSQP", bounds=list(zip(lo, hi)) + [(0.0, 1.0)],
                   constraints=[{"type": "ineq", "fun": ineq, "jac": ineq_jac},
                                {"type": "eq", "fun": eq, "jac": eq_jac}],
                   options={"maxiter": iterations, "ftol": 1e-12})
    q = np.asarray(res.x[:n], dtype=float)
    err = np.linalg.norm(eq(res.x))
    rho, logw = _rho_and_log_w(mech, tg, q[None])
    inside = np.all((q >= mech.lower - 1e-9) & (q <= mech.upper + 1e-9))
    if err > 1e-9 or not inside or (floor > 0 and logw[0] < np.log(floor)):
        return None
    return q, float(rho[0][cols].min())
