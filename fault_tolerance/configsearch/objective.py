"""The lexicographic fault-tolerance objective: rho^2 of every subset and its gradient.

One evaluation at q computes the Jacobian, its derivative (Pinocchio's kinematic Hessian)
and, for every level f = 1..K, rho^2 of all C(n, f) subsets with d(rho^2)/dq. Values are
cached on q, so the objective and the constraints of the optimizer share an evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..analysis import bound, subsets
from ..errors import SingularConfigurationError
from ..gradients import jacobian_derivative, rho_squared_gradient
from ..mechanism import Mechanism


@dataclass(frozen=True, eq=False)
class Evaluation:
    """rho^2 of every subset for each level at one configuration.

    Attributes:
        q: (n,) configuration.
        rho2: per level f (key), (C(n, f),) values of rho^2.
        grad: per level f, (C(n, f), n) gradients d(rho^2)/dq.
        singular: True when the Jacobian lost rank (rho^2 = 0, gradients 0).
    """

    q: np.ndarray
    rho2: dict[int, np.ndarray]
    grad: dict[int, np.ndarray]
    singular: bool

    def worst(self, f: int) -> float:
        """Worst-case rho for f failures."""
        return float(np.sqrt(max(float(self.rho2[f].min()), 0.0)))


class Evaluator:
    """Evaluate rho^2 and its gradients for levels 1..K of a mechanism, with a cache.

    Attributes:
        mech: the mechanism.
        levels: the levels f (1..min(K, r)) that are optimized.
        idx: per level, the (C, f) subsets.
        scale: per level, bound(n, r, f)^2, used to normalize the constraints to ~1.
        evaluations: number of distinct configurations evaluated.
        max_rho1: (n,) the largest single-failure rho seen for each joint at any evaluated
            configuration (to detect joints that are never fault tolerant).
    """

    def __init__(self, mech: Mechanism, levels: tuple[int, ...]):
        """Prepare the subsets of every level."""
        self.mech = mech
        self.levels = tuple(levels)
        n, r = mech.n, mech.r
        needed = sorted(set(self.levels) | {1})
        self.idx = {f: subsets(n, f) for f in needed}
        self.scale = {f: bound(n, r, f) ** 2 for f in needed}
        self.evaluations = 0
        self.max_rho1 = np.zeros(n)
        self._last: Evaluation | None = None

    def __call__(self, q: np.ndarray) -> Evaluation:
        """Evaluate at q (cached for the most recent q)."""
        q = np.asarray(q, dtype=float)
        last = self._last
        if last is not None and np.array_equal(last.q, q):
            return last
        self.evaluations += 1
        J, dJ = jacobian_derivative(self.mech, q)
        rho2: dict[int, np.ndarray] = {}
        grad: dict[int, np.ndarray] = {}
        singular = False
        for f, idx in self.idx.items():
            try:
                rho2[f], grad[f] = rho_squared_gradient(J, dJ, f, idx)
            except (SingularConfigurationError, np.linalg.LinAlgError):
                singular = True
                rho2[f] = np.zeros(idx.shape[0])
                grad[f] = np.zeros((idx.shape[0], q.size))
        if not singular:
            np.maximum(self.max_rho1, np.sqrt(rho2[1]), out=self.max_rho1)
        ev = Evaluation(q=q.copy(), rho2=rho2, grad=grad, singular=singular)
        self._last = ev
        return ev

    def worst(self, q: np.ndarray) -> tuple[float, ...]:
        """Worst-case rho for each optimized level at q."""
        ev = self(q)
        return tuple(ev.worst(f) for f in self.levels)
