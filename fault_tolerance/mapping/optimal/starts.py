"""Further starts of the r >= 2 optimum: a pool of IK solutions ranked by a prediction.

The worst-case rho_1 on a target's self-motion has many local maxima, and the best is often
a sharp peak (near the isotropic point rho_i = sqrt(r / n)) that the solutions ranked by
their own value miss, although SLSQP reaches it from within ~0.1 rad. So, besides the
ascents of :func:`~.optimum.ascend`, each target polishes :data:`SPREAD_STARTS` starts
from a pool of :data:`POOL` inverse-kinematics solutions (the engine's Sobol seeds after
the reach test's, converged, inside the limits, above the floor): ranked by a one-step
linear prediction of the value (:func:`predicted`: the best of min_i rho_i + delta g_i . u
over unit null-space directions u, g_i the derivative of rho_i along the null space, a
step delta = :data:`PREDICT_STEP`), taken in that order while at least :data:`SPREAD` rad
from the ones taken (so that they climb different peaks).
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.core.analysis import null_spaces_batch
from fault_tolerance.manifolds.engine import ik_seeds
from fault_tolerance.manifolds.ik import solve_ik
from fault_tolerance.manifolds.torus import wrap
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals
from fault_tolerance.sampling.box import joint_box

__all__ = ["POOL", "PREDICT_STEP", "SPREAD", "SPREAD_STARTS", "directions", "pool",
           "predicted", "spread_starts"]

#: IK solutions per target the spread starts are chosen from (the reach test's included).
POOL = 256
#: Spread starts polished per target, and their least distance apart (rad, wrapped).
SPREAD_STARTS, SPREAD = 12, 0.3
#: The step of the linear prediction (rad along the null space).
PREDICT_STEP = 0.25
#: Finite-difference step of the null-space derivative of rho_i.
_EPS = 1e-5


def pool(mech: Mechanism, tg: TaskTargets, seeds: int, seed: int, reach: np.ndarray
         ) -> np.ndarray:
    """(B, POOL - seeds, n) further IK solutions of targets ``reach`` (NaN elsewhere).

    The engine's Sobol seeds ``seeds`` .. POOL - 1 (those after the reach test's).
    """
    B, n, extra = len(tg), mech.n, max(POOL - seeds, 0)
    out = np.full((B, extra, n), np.nan)
    idx = np.flatnonzero(reach)
    if not extra or not idx.size:
        return out
    start = ik_seeds(joint_box(mech), extra, seed, start=seeds)
    sol = solve_ik(mech, np.tile(start, (idx.size, 1)), tg.take(np.repeat(idx, extra)),
                   max_iter=60)
    q = np.where(sol.converged[:, None], sol.q, np.nan)
    out[idx] = q.reshape(idx.size, extra, n)
    return out


def directions(r: int) -> np.ndarray:
    """(D, r) unit directions of the prediction.

    24 on the circle (r = 2); else +-e_j and +-(e_j +- e_k) / sqrt 2.
    """
    if r == 2:
        ang = np.linspace(0.0, 2 * np.pi, 24, endpoint=False)
        return np.column_stack([np.cos(ang), np.sin(ang)])
    eye = np.eye(r)
    out = [eye, -eye]
    for j in range(r):
        for k in range(j + 1, r):
            for sj in (1.0, -1.0):
                for sk in (1.0, -1.0):
                    out.append(((sj * eye[j] + sk * eye[k]) / np.sqrt(2.0))[None])
    return np.vstack(out)


def predicted(mech: Mechanism, tg: TaskTargets, q: np.ndarray, step: float = PREDICT_STEP
              ) -> np.ndarray:
    """(R,) the predicted value of configurations q (R, n), each on its target of ``tg``.

    The best min_i (rho_i + step g_i . u) over :func:`directions` u, at least the value
    min_i rho_i itself.

    Only the joints that can fail count (``mech.cannot_fail``).
    """
    cols = np.array([i for i in range(mech.n) if i not in set(mech.cannot_fail_columns)])
    _, J = task_residuals(mech, q, tg)
    N = null_spaces_batch(J)  # (R, n, r)
    rho = np.linalg.norm(N, axis=2)[:, cols]
    G = np.stack([(np.linalg.norm(null_spaces_batch(task_residuals(
        mech, q + _EPS * N[:, :, j], tg)[1]), axis=2)[:, cols] - rho) / _EPS
        for j in range(N.shape[2])], axis=-1)  # (R, f, r)
    pred = (rho[:, None, :] + step * np.einsum("bir,dr->bdi", G,
                                               directions(N.shape[2]))).min(axis=2)
    return np.maximum(pred.max(axis=1), rho.min(axis=1))


def spread_starts(q: np.ndarray, score: np.ndarray, periodic: np.ndarray,
                  count: int = SPREAD_STARTS, apart: float = SPREAD) -> np.ndarray:
    """Indices of up to ``count`` rows of q (P, n), best ``score`` first.

    Each taken is at least ``apart`` (wrapped) from those taken before; rows of score <= -1
    are never taken.
    """
    chosen: list[int] = []
    for i in np.argsort(-score, kind="stable"):
        if score[i] <= -1.0 or len(chosen) == count:
            break
        if not chosen or np.linalg.norm(wrap(q[chosen] - q[i], periodic),
                                        axis=1).min() > apart:
            chosen.append(int(i))
    return np.array(chosen, dtype=np.int64)
