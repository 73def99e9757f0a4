"""Whether a target has a self-motion manifold: reached, at a regular point, redundant.

After inverse kinematics from every seed, :func:`check_reached` refuses a target that no seed
reached (:class:`UnreachableTarget`, naming the distance) and a target every configuration of
which is singular (:class:`SingularTarget`): at a point of the workspace boundary (the arm
stretched out) or of an interior singular set the solutions are singular configurations, no
curve passes through them, and tracing would only get stuck. :func:`finite_solutions` is the
error of a non-redundant task (r = 0): the target is reached by finitely many configurations,
counted here.

Singular is decided on sigma_min(J) / sigma_max(J) of the task Jacobian at the solutions, at
most :data:`SINGULAR_RATIO`: with the inverse kinematics' residual tolerance of 1e-12, a
solution of a singular target sits about 1e-6 from the singular configuration, where the
ratio is 1e-7 to 1e-6 (the planar 3R stretched out: 1.5e-7 to 3.6e-7), while a target 1e-9
inside the workspace already has solutions at 8e-6.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.batch.sigma_min import all_above
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.manifolds.ik import IKSolution
from fault_tolerance.manifolds.torus import difference
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import TaskTargets, task_residuals

#: sigma_min / sigma_max of J at or below which a solution is a singular configuration.
SINGULAR_RATIO = 2e-6
#: A seed that came this close (metres and radians) without converging may have met a
#: singular target (Newton converges slowly there); its Jacobian decides.
NEAR_MISS = 1e-6
#: The ratio below which such a near miss counts as singular (it is further from the
#: singular configuration than a converged solution).
NEAR_MISS_RATIO = 1e-3
#: Two solutions of an r = 0 task closer than this (joint units, on the torus) are one.
SAME_SOLUTION = 1e-6


class UnreachableTarget(InputError):
    """No seed reached the target: it is outside the workspace (or the seeds missed it).

    Attributes:
        distance: the smallest residual any seed reached (metres and radians combined).
        index: the target's row among those the call was given (None: not known).
    """

    def __init__(self, target: str, distance: float, seeds: int, index: int | None = None):
        """The target's numbers, the smallest residual reached and the seeds tried."""
        super().__init__(
            f"target ({target}) is unreachable: the closest the tip came from {seeds} seeds "
            f"is {distance:.3g} away (metres and radians combined)", parameter="target")
        self.distance = distance
        self.index = index


class SingularTarget(InputError):
    """Every configuration found that reaches the target is singular: it has no manifold.

    Attributes:
        ratio: the largest sigma_min(J) / sigma_max(J) over the configurations found.
        found: how many seeds reached the target.
        index: the target's row among those the call was given (None: not known).
    """

    def __init__(self, target: str, ratio: float, found: int, seeds: int,
                 distance: float | None = None, index: int | None = None):
        """The target's numbers, the largest ratio, the seeds that reached it and tried.

        ``distance``: no seed converged; the closest came this close (a near miss).
        """
        if distance is None:
            which = f"every configuration found that reaches it ({found} of {seeds} seeds)"
            limit = SINGULAR_RATIO
        else:
            which = (f"the closest configuration found from {seeds} seeds ({distance:.2g} "
                     "away; none converged)")
            limit = NEAR_MISS_RATIO
        super().__init__(
            f"target ({target}) is at a singular point: {which} is singular (sigma_min(J) / "
            f"sigma_max(J) <= {ratio:.2g}, the limit is {limit:g}), so no self-motion passes "
            "through it (the workspace boundary, with the arm stretched or folded, or an "
            "interior singular set); move the target inside the workspace",
            parameter="target")
        self.ratio = ratio
        self.found = found
        self.index = index


def _ratios(mech: Mechanism, tg: TaskTargets, q: np.ndarray, owner: np.ndarray) -> np.ndarray:
    """sigma_min(J) / sigma_max(J) (B,) of configurations q (B, n) for targets ``owner``."""
    if not owner.size:
        return np.zeros(0)
    return _ratios_of(task_residuals(mech, q, tg.take(owner))[1])


def _ratios_of(J: np.ndarray) -> np.ndarray:
    """sigma_min / sigma_max (B,) of Jacobians J (B, m, n)."""
    s = np.linalg.svd(J, compute_uv=False)
    return s[:, -1] / np.maximum(s[:, 0], np.finfo(float).tiny)


def regular_jacobians(J: np.ndarray) -> np.ndarray:
    """(B,) sigma_min(J) / sigma_max(J) > SINGULAR_RATIO of Jacobians J (B, m, n), m <= n.

    Certified for the whole batch at once by one Cholesky factorization of
    J J^T - SINGULAR_RATIO^2 |J|_F^2 I (positive definite: sigma_min^2 exceeds that multiple
    of |J|_F^2 >= sigma_max^2), a sixth of the SVDs' cost; where it fails (some member is
    singular or close), from the ratios themselves.
    """
    if all_above(J, SINGULAR_RATIO**2 * np.einsum("bij,bij->b", J, J)):
        return np.ones(J.shape[0], dtype=bool)
    return _ratios_of(J) > SINGULAR_RATIO


def regular_solutions(mech: Mechanism, tg: TaskTargets, sol: IKSolution,
                      seeds: int) -> tuple[list[np.ndarray], np.ndarray]:
    """(per target the indices of its converged regular solutions, singular counts (B,)).

    A converged solution where J loses rank (sigma_min / sigma_max <= SINGULAR_RATIO) is
    not a start: near it the configurations reaching the target need not form a manifold
    of dimension r (aligned axes of a Panda at q = 0 give a family of dimension 3), and a
    continuation from it wanders along the singular set instead of tracing a component.
    """
    B = len(tg)
    conv = sol.converged.reshape(B, seeds)
    b, i = np.nonzero(conv)
    regular = regular_jacobians(task_residuals(
        mech, sol.q.reshape(B, seeds, -1)[b, i], tg.take(b))[1]) if b.size else \
        np.zeros(0, dtype=bool)
    keep = [i[(b == k) & regular] for k in range(B)]
    singular = np.bincount(b[~regular], minlength=B)
    return keep, singular


def check_reached(mech: Mechanism, tg: TaskTargets, sol: IKSolution, seeds: int,
                  regular: list[np.ndarray] | None = None, first: int = 0) -> None:
    """Refuse targets that no seed reached or whose solutions are all singular.

    ``sol`` holds ``seeds`` solutions per target, target by target. ``regular``: per target
    its regular solutions (:func:`regular_solutions`), where known: a target with converged
    solutions and none of them regular is singular. Otherwise the first converged solution
    of each target is tested; only a target whose first one is singular has all of its
    solutions tested (a regular target costs one Jacobian). ``first``: the row of ``tg``'s
    first target among the caller's (the errors' ``index``).

    Raises:
        UnreachableTarget: no seed of a target converged, and none came close at a
            singular configuration.
        SingularTarget: every converged solution of a target is singular, or none
            converged and the closest is a singular configuration close to the target.
    """
    B = len(tg)
    conv = sol.converged.reshape(B, seeds)
    err = sol.error.reshape(B, seeds)
    q = sol.q.reshape(B, seeds, -1)
    for b in np.flatnonzero(~conv.any(axis=1)).tolist():
        k = int(np.argmin(err[b]))
        if err[b, k] <= NEAR_MISS:
            near = float(_ratios(mech, tg, q[b, k][None], np.array([b]))[0])
            if near <= NEAR_MISS_RATIO:
                raise SingularTarget(tg.describe(b), near, 0, seeds, float(err[b, k]),
                                     index=first + b)
        raise UnreachableTarget(tg.describe(b), float(err[b, k]), seeds, index=first + b)
    if regular is not None:
        suspects = [b for b in range(B) if not regular[b].size]
    else:
        first = np.argmax(conv, axis=1)
        ratio = _ratios(mech, tg, q[np.arange(B), first], np.arange(B))
        suspects = np.flatnonzero(ratio <= SINGULAR_RATIO).tolist()
    for b in suspects:
        mine = np.flatnonzero(conv[b])
        all_ratios = _ratios(mech, tg, q[b, mine], np.full(mine.size, b))
        if np.all(all_ratios <= SINGULAR_RATIO):
            raise SingularTarget(tg.describe(b), float(all_ratios.max()), mine.size, seeds,
                                 index=first + b)


def distinct(q: np.ndarray, periodic: np.ndarray, tol: float = SAME_SOLUTION) -> np.ndarray:
    """The rows of q (S, n) that are not repeats (on the torus) of an earlier row."""
    keep: list[int] = []
    for i in range(q.shape[0]):
        if all(np.linalg.norm(difference(q[i], q[k], periodic)) > tol for k in keep):
            keep.append(i)
    return q[keep]


def finite_solutions(mech: Mechanism, tg: TaskTargets, sol: IKSolution, seeds: int,
                     periodic: np.ndarray) -> NotRedundantError:
    """The error of an r = 0 task: the first target is reached by a finite set, counted.

    ``sol`` holds ``seeds`` solutions per target (every target reached).
    """
    conv = sol.converged[:seeds]
    k = len(distinct(sol.q[:seeds][conv], periodic))
    return NotRedundantError(
        mech.n, mech.m,
        hint=f"target ({tg.describe(0)}) is reached by a finite set of configurations, not "
        f"a self-motion manifold: {k} distinct configuration{'s' if k != 1 else ''} found "
        f"from {seeds} seeds (add a joint, or a task of lower dimension, for a self-motion)")


__all__ = [
    "NEAR_MISS",
    "SINGULAR_RATIO",
    "SingularTarget",
    "UnreachableTarget",
    "check_reached",
    "distinct",
    "finite_solutions",
]
