"""One evaluation of a configuration: rho^2 of every subset with its gradient, and dexterity.

One evaluation at q computes the Jacobian, its derivative (Pinocchio's kinematic Hessian)
and, for every level f = 1..K, rho^2 of all C(n, f) subsets with d(rho^2)/dq, plus the
dexterity measures log w(J) and sigma_min(J) with their gradients (for the dexterity
floor). Values are cached on q, so the objective and the constraints of the optimizer
share an evaluation. What is maximized is the objective's business
(:mod:`fault_tolerance.configsearch.objective`).

With a failure mode (:class:`~fault_tolerance.failures.model.FailureMode`) other than
locked the worst case of every level is taken over free-swinging failures (free:
rho_free,S = w(J_free,S) / w(J), :mod:`fault_tolerance.failures.gradients`) or over both
models (both: each subset may fail locked or free, the worst of the two counts), leaving out
the subsets that contain a joint whose free swinging leaves rho = 0 at every configuration
(``free_excluded``; see :func:`fault_tolerance.failures.structural.structural_free_critical`).
The joints that cannot fail (:attr:`~fault_tolerance.robot.mechanism.Mechanism.cannot_fail`)
take part in no subset: every level holds only the failed sets without them.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.numerics import clip_squares, rho_from_minors
from fault_tolerance.core.subsets import failable_subsets
from fault_tolerance.errors import SingularConfigurationError
from fault_tolerance.failures.model import FailureMode
from fault_tolerance.robot.gradients import (
    jacobian_derivative,
    log_manipulability_gradient,
    rho_squared_gradient,
    sigma_min_gradient,
)
from fault_tolerance.robot.mechanism import Mechanism

__all__ = ["LOG_W_SINGULAR", "Evaluation", "Evaluator"]

#: log w used where J is singular (w = 2e-22), so the floor constraint stays finite.
LOG_W_SINGULAR = -50.0


@dataclass(frozen=True, eq=False)
class Evaluation:
    """rho^2 of every subset for each level at one configuration.

    Attributes:
        q: (n,) configuration.
        rho2: per level f (key), (C,) values of rho^2 of the evaluator's subsets ``idx[f]``.
        grad: per level f, (C, n) gradients d(rho^2)/dq.
        singular: True when the Jacobian lost rank (rho^2 = 0, gradients 0).
        log_w: log w(J) (:data:`LOG_W_SINGULAR` where singular).
        log_w_grad: (n,) d log w / dq.
        sigma_min: sigma_min(J), task units.
        sigma_grad: (n,) d sigma_min / dq.
        free_rho2: per level f, (C(n, f),) free-swinging rho^2 (failure modes free, both).
        free_grad: per level f, (C(n, f), n) its gradients.
    """

    q: np.ndarray
    rho2: dict[int, np.ndarray]
    grad: dict[int, np.ndarray]
    singular: bool
    log_w: float = LOG_W_SINGULAR
    log_w_grad: np.ndarray | None = None
    sigma_min: float = 0.0
    sigma_grad: np.ndarray | None = None
    free_rho2: dict[int, np.ndarray] | None = None
    free_grad: dict[int, np.ndarray] | None = None

    def worst(self, f: int) -> float:
        """Worst-case (locked) rho for f failures (the reporting rule of ``rho_from_minors``)."""
        return float(rho_from_minors(self.rho2[f].min()))

    def free(self, f: int) -> tuple[np.ndarray, np.ndarray]:
        """Free-swinging rho^2 (C,) and gradients (C, n) of level f.

        Raises:
            ValueError: the evaluation has no free-swinging values (failure mode locked).
        """
        if self.free_rho2 is None or self.free_grad is None:
            raise ValueError("no free-swinging values: the evaluator's failure mode is locked")
        return self.free_rho2[f], self.free_grad[f]

    @property
    def manipulability(self) -> float:
        """w(J) (0 where singular)."""
        return 0.0 if self.singular else float(np.exp(self.log_w))


class Evaluator:
    """Evaluate rho^2 and its gradients for levels 1..K of a mechanism, with a cache.

    Attributes:
        mech: the mechanism.
        levels: the levels f (1..min(K, r)) that are optimized.
        failure_mode: the :class:`~fault_tolerance.failures.model.FailureMode` of the worst case.
        free_excluded: joints whose free-swinging subsets are left out of the worst case.
        idx: per level, the (C, f) subsets (those without a joint that cannot fail).
        scale: per level, bound(n, r, f)^2, used to normalize the constraints to ~1.
        free_keep: per level, (C,) mask of the free-swinging subsets in the worst case.
        evaluations: number of distinct configurations evaluated.
        max_rho1: (n,) the largest single-failure rho seen for each joint at any evaluated
            configuration (to detect joints that are never fault tolerant).
        max_free_rho1: (n,) the same for the free-swinging rho.
    """

    def __init__(self, mech: Mechanism, levels: tuple[int, ...],
                 failure_mode: FailureMode | str = FailureMode.LOCKED,
                 free_excluded: tuple[int, ...] = ()):
        """Prepare the subsets of every level.

        Args:
            mech: the mechanism.
            levels: the optimized levels f.
            failure_mode: the failure model of the worst case.
            free_excluded: joints whose free-swinging subsets are left out of the worst case.
        """
        self.mech = mech
        self.levels = tuple(levels)
        self.failure_mode = FailureMode.parse(failure_mode)
        self.free_excluded = tuple(int(i) for i in free_excluded)
        n, r = mech.n, mech.r
        needed = sorted(set(self.levels) | {1})
        self.idx = {f: failable_subsets(n, f, mech.cannot_fail_columns)[0] for f in needed}
        self._single = self.idx[1][:, 0]  # the joints of the level-1 subsets
        self.scale = {f: bound(n, r, f) ** 2 for f in needed}
        self.free_keep = {f: ~np.isin(idx, self.free_excluded).any(axis=1)
                          for f, idx in self.idx.items()}
        self.evaluations = 0
        self.max_rho1 = np.zeros(n)
        self.max_free_rho1 = np.zeros(n)
        self._last: Evaluation | None = None

    def __call__(self, q: np.ndarray) -> Evaluation:
        """Evaluate at q (cached for the most recent q)."""
        q = np.asarray(q, dtype=float)
        last = self._last
        if last is not None and np.array_equal(last.q, q):
            return last
        self.evaluations += 1
        J, dJ = jacobian_derivative(self.mech, q)
        rho2, grad, singular = self._locked(J, dJ, q.size)
        if not singular:
            cols = self._single
            self.max_rho1[cols] = np.maximum(self.max_rho1[cols], np.sqrt(rho2[1]))
        log_w, log_w_grad = log_manipulability_gradient(J, dJ)
        if singular or not np.isfinite(log_w) or log_w < LOG_W_SINGULAR:
            log_w, log_w_grad = LOG_W_SINGULAR, np.zeros(q.size)
        sigma, sigma_grad = sigma_min_gradient(J, dJ)
        free_rho2 = free_grad = None
        if self.failure_mode.free:
            free_rho2, free_grad = self._free(J, dJ, q, singular)
        ev = Evaluation(
            q=q.copy(), rho2=rho2, grad=grad, singular=singular, log_w=log_w,
            log_w_grad=log_w_grad, sigma_min=sigma, sigma_grad=sigma_grad,
            free_rho2=free_rho2, free_grad=free_grad,
        )
        self._last = ev
        return ev

    def _locked(self, J: np.ndarray, dJ: np.ndarray, n: int
                ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray], bool]:
        """Locked-joint rho^2 and gradients of every level, and the singular flag."""
        rho2: dict[int, np.ndarray] = {}
        grad: dict[int, np.ndarray] = {}
        singular = False
        for f, idx in self.idx.items():
            try:
                rho2[f], grad[f] = rho_squared_gradient(J, dJ, f, idx)
            except (SingularConfigurationError, np.linalg.LinAlgError):
                singular = True
                rho2[f] = np.zeros(idx.shape[0])
                grad[f] = np.zeros((idx.shape[0], n))
        return rho2, grad, singular

    def _free(self, J: np.ndarray, dJ: np.ndarray, q: np.ndarray, singular: bool
              ) -> tuple[dict[int, np.ndarray], dict[int, np.ndarray]]:
        """Free-swinging rho^2 and gradients of every level (zeros where singular)."""
        from fault_tolerance.errors import InputError
        from fault_tolerance.failures.gradients import (
            free_rho_squared_gradient,
            mass_matrix_derivative,
        )

        rho2: dict[int, np.ndarray] = {}
        grad: dict[int, np.ndarray] = {}
        M, dM = mass_matrix_derivative(self.mech, q)
        for f, idx in self.idx.items():
            rho2[f], grad[f] = np.zeros(idx.shape[0]), np.zeros((idx.shape[0], q.size))
            if not singular:
                with contextlib.suppress(InputError):
                    rho2[f], grad[f] = free_rho_squared_gradient(J, dJ, M, dM, f, idx)
        cols = self._single
        self.max_free_rho1[cols] = np.maximum(self.max_free_rho1[cols], np.sqrt(rho2[1]))
        return rho2, grad

    def free_worst(self, ev: Evaluation, f: int) -> float:
        """Worst free-swinging rho for f failures over the kept subsets (all if none kept)."""
        keep = self.free_keep[f]
        rho2 = ev.free(f)[0]
        vals = rho2[keep] if keep.any() else rho2
        return float(np.sqrt(clip_squares(vals.min(), bounded=False)))

    def worst(self, ev: Evaluation, f: int) -> float:
        """Worst-case rho of level f under the failure mode."""
        mode = self.failure_mode
        if mode is FailureMode.FREE:
            return self.free_worst(ev, f)
        if mode is FailureMode.BOTH:
            return min(ev.worst(f), self.free_worst(ev, f))
        return ev.worst(f)

    def single(self, ev: Evaluation) -> tuple[np.ndarray, np.ndarray]:
        """rho_i^2 (n,) and gradients (n, n) of the single failures under the failure mode.

        A joint that cannot fail has rho^2 = 0 and gradient 0 here (its failure
        probability is 0, so it weighs nothing).
        """
        rho2, grad = ev.free(1) if self.failure_mode is FailureMode.FREE else (
            ev.rho2[1], ev.grad[1])
        if rho2.shape[0] == self.mech.n:
            return rho2, grad
        full, full_grad = np.zeros(self.mech.n), np.zeros((self.mech.n, grad.shape[1]))
        full[self._single], full_grad[self._single] = rho2, grad
        return full, full_grad

    def rho_merit(self, ev: Evaluation, f: int) -> tuple[np.ndarray, np.ndarray]:
        """rho_S^2 / b_f^2 of every subset in the worst case of level f, with the gradients.

        Locked: every f-subset; free: the kept free-swinging subsets; both: the two side by
        side (each subset counts locked and free).
        """
        if not self.failure_mode.free:
            return ev.rho2[f] / self.scale[f], ev.grad[f] / self.scale[f]
        keep = self.free_keep[f] if self.free_keep[f].any() else slice(None)
        free_rho2, free_grad = ev.free(f)
        values, grads = free_rho2[keep], free_grad[keep]
        if self.failure_mode.locked:
            values = np.concatenate([ev.rho2[f], values])
            grads = np.vstack([ev.grad[f], grads])
        return values / self.scale[f], grads / self.scale[f]
