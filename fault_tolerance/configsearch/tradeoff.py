"""The trade-off curve: best worst-case rho as a function of a floor on w(J).

Maximizing rho alone sends real arms next to singularities (rho is relative: a nearly
singular arm loses little *relative* dexterity because it has almost none). The curve
shows what fault tolerance costs in dexterity: for floors W = c w_max (c in
``fractions``, w_max the robot's best w(J) found), the best worst-case rho1 a search
reaches with w(J) >= W. A configuration found for a higher floor is feasible for every
lower one, so the curve is made non-increasing by carrying the best result down.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.configsearch.evaluator import Evaluator
from fault_tolerance.configsearch.screen import screen as run_screen
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.schema import document
from fault_tolerance.core.validate import check_time_limit, real_array
from fault_tolerance.engine.progress import Progress
from fault_tolerance.io.documents import mechanism_fields
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.sampling.box import JointBox, joint_box

#: Default floors, as fractions of the best w(J).
DEFAULT_FRACTIONS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5)
#: Refined starts per point of the curve.
TRADEOFF_STARTS = 40


@dataclass(frozen=True, eq=False)
class TradeoffCurve:
    """Best worst-case rho against a floor on w(J).

    Attributes:
        robot: the mechanism name.
        max_failures: K of the searches.
        w_max: the best w(J) found (task units).
        q_w_max: (n,) where w_max is reached.
        fractions: (P,) the floors as fractions of w_max.
        floors: (P,) the floors W = fraction * w_max.
        worst: (P, K) best worst-case rho per level found with w(J) >= W.
        manipulability: (P,) w(J) at each point's configuration.
        sigma_min: (P,) sigma_min(J) at each point's configuration.
        robust: (P,) sampled robust worst-case rho1 of each point (perturbation box).
        q: (P, n) the configurations.
        radius: the perturbation radius of ``robust``.
        seconds: wall time.
    """

    robot: str
    max_failures: int
    w_max: float
    q_w_max: np.ndarray
    fractions: np.ndarray
    floors: np.ndarray
    worst: np.ndarray
    manipulability: np.ndarray
    sigma_min: np.ndarray
    robust: np.ndarray
    q: np.ndarray
    radius: float
    seconds: float

    def to_document(self, mechanism: Any = None) -> dict:
        """The ``search --tradeoff --json`` document, header included (docs/search.md).

        ``mechanism``: the searched Mechanism (its ``robot``, ``source``, ``task``, ``tip``).
        """
        return document("search", {**mechanism_fields(mechanism), **self.to_dict()})

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the body of the trade-off document)."""
        return {
            "robot": self.robot,
            "max_failures": self.max_failures,
            "w_max": self.w_max,
            "q_w_max": self.q_w_max.tolist(),
            "points": [
                {
                    "fraction": float(c),
                    "min_manipulability": float(W),
                    "worst": self.worst[i].tolist(),
                    "manipulability": float(self.manipulability[i]),
                    "relative_manipulability": float(self.manipulability[i] / self.w_max),
                    "sigma_min": float(self.sigma_min[i]),
                    "robust_worst": float(self.robust[i]),
                    "q": self.q[i].tolist(),
                }
                for i, (c, W) in enumerate(zip(self.fractions, self.floors))
            ],
            "robust_radius": self.radius,
            "seconds": self.seconds,
        }


#: Smallest time limit handed to one point's search once the curve's time is used up (each
#: search still refines one start).
MIN_SHARE = 1e-3


def max_manipulability(mech: Mechanism, space: JointBox, seed: int = 0,
                       sample: int = 4096, refine: int = 4) -> tuple[float, np.ndarray]:
    """The best w(J) found: a screened sample, then SLSQP on log w from the best few.

    Args:
        mech: the mechanism.
        space: the search space.
        seed: seed of the sample.
        sample: screened configurations.
        refine: how many of the best are refined (gradient d log w = tr(J^+ dJ)).

    Returns:
        ``(w_max, q)``.
    """
    from scipy.optimize import minimize

    sc = run_screen(mech, space, sample, seed, (1,))
    order = np.argsort(-np.nan_to_num(sc.manipulability, nan=0.0))[:refine]
    ev = Evaluator(mech, (1,))

    def fun(q: np.ndarray) -> tuple[float, np.ndarray]:
        e = ev(q)
        return -e.log_w, -np.asarray(e.log_w_grad)

    best_q = sc.q[order[0]]
    best = float(ev(best_q).log_w)
    for i in order:
        res = minimize(fun, sc.q[i], jac=True, method="SLSQP", bounds=space.scipy_bounds(),
                       options={"maxiter": 200, "ftol": 1e-12})
        q = space.wrap(np.asarray(res.x, dtype=float))
        v = float(ev(q).log_w)
        if v > best:
            best, best_q = v, q
    return float(np.exp(best)), best_q


#: The keywords of :func:`fault_tolerance.search` that :func:`tradeoff` sets itself.
OWN_KEYWORDS = ("mech", "min_manipulability")


def check_search_options(options: dict[str, Any]) -> None:
    """Refuse keywords of :func:`tradeoff` that :func:`fault_tolerance.search` does not take.

    Raises:
        InputError: ``min_manipulability`` (each point's floor is fraction * w_max: give
            ``fractions``), or a keyword that is not a search option (naming the valid ones).
    """
    import inspect

    from fault_tolerance.configsearch.driver import search
    from fault_tolerance.errors import InputError, did_you_mean

    if "min_manipulability" in options:
        raise InputError("tradeoff sets min_manipulability itself: each point's floor is "
                         "fraction * w_max; give fractions (each in [0, 1)) instead",
                         parameter="min_manipulability")
    valid = [k for k in inspect.signature(search).parameters if k not in OWN_KEYWORDS]
    for key in options:
        if key not in valid:
            raise InputError(f"tradeoff got an unknown keyword argument {key!r}; it takes "
                             f"fractions and the options of ft.search: {', '.join(valid)}"
                             f"{did_you_mean(key, valid)}", parameter=key)


def tradeoff(
    mech: Mechanism | str,
    *,
    fractions: Any = DEFAULT_FRACTIONS,
    max_failures: int = 1,
    seed: int = 0,
    starts: int = TRADEOFF_STARTS,
    use_limits: bool = True,
    robust_radius: float = 0.01,
    progress: Progress | None = None,
    **search_options: Any,
) -> TradeoffCurve:
    """Best worst-case rho for each floor W = fraction * w_max on w(J).

    Args:
        mech: a mechanism with a kinematic model, or a robot name or file (as
            :func:`fault_tolerance.search`).
        fractions: floors relative to the best w(J), each in [0, 1].
        max_failures: K of each search.
        seed: seed of every search (and of the w_max screen).
        starts: refined starts per point.
        use_limits: respect the joint limits.
        robust_radius: perturbation radius of the reported robust worst case.
        progress: passed to each search (:mod:`fault_tolerance.engine.progress`).
        **search_options: passed to :func:`fault_tolerance.search` (``screen``, ...; not
            ``min_manipulability``: each point's floor comes from ``fractions``);
            ``time_limit`` bounds the whole curve (the time left is shared by the points
            still to search).

    Returns:
        A :class:`TradeoffCurve`.

    Raises:
        InputError: a bad source, fraction or keyword (an unknown one, or
            ``min_manipulability``).
    """
    import time

    from fault_tolerance.configsearch.options import search_source
    from fault_tolerance.errors import InputError

    mech = search_source(mech)
    check_search_options(search_options)
    fr = np.sort(real_array(fractions, "fractions", "fractions: numbers in [0, 1)").ravel())
    if fr.size == 0 or np.any(~np.isfinite(fr)) or np.any(fr < 0) or np.any(fr >= 1):
        raise InputError(f"trade-off fractions must be in [0, 1), got {fr.tolist()}",
                         parameter="fractions")
    t0 = time.perf_counter()
    limit = search_options.get("time_limit")
    deadline = None if limit is None else Deadline.after(check_time_limit(limit))
    space = joint_box(mech, limits=use_limits)
    w_max, q_w = max_manipulability(mech, space, seed)
    P = fr.size
    results = _search_floors(mech, fr * w_max, deadline, dict(
        search_options, max_failures=max_failures, seed=seed, starts=starts,
        use_limits=use_limits, robust_radius=robust_radius, progress=progress))
    # A configuration found for a higher floor is feasible for the lower ones.
    for i in range(P - 2, -1, -1):
        if _better(results[i + 1].worst, results[i].worst):
            results[i] = results[i + 1]
    K = len(results[0].worst)
    return TradeoffCurve(
        robot=mech.name,
        max_failures=K,
        w_max=w_max,
        q_w_max=mech.canonical(q_w),
        fractions=fr,
        floors=fr * w_max,
        worst=np.array([r.worst for r in results]).reshape(P, K),
        manipulability=np.array([r.dexterity.manipulability for r in results]),
        sigma_min=np.array([r.dexterity.sigma_min for r in results]),
        robust=np.array([r.robust.worst[0] if r.robust is not None else np.nan
                         for r in results]),
        q=np.array([r.q for r in results]),
        radius=float(robust_radius),
        seconds=time.perf_counter() - t0,
    )


def _search_floors(mech: Mechanism, floors: np.ndarray, deadline: Deadline | None,
                   options: dict) -> list[Any]:
    """One search per floor on w(J), the highest first; a time limit is shared by them all.

    Each search gets the time left divided by the floors left. A floor whose share found no
    start above it takes the next higher floor's result (feasible for it too).

    Raises:
        SearchError: the highest floor found nothing (naming the shared time limit).
    """
    from fault_tolerance.configsearch.driver import search
    from fault_tolerance.errors import SearchError

    results: list[Any] = [None] * len(floors)
    for i in range(len(floors) - 1, -1, -1):
        if deadline is not None:
            options["time_limit"] = max(deadline.remaining() / (i + 1), MIN_SHARE)
        try:
            results[i] = search(mech, min_manipulability=float(floors[i]), **options)
        except SearchError as e:
            if deadline is None or i == len(floors) - 1:
                raise SearchError(f"{e}" + ("" if deadline is None else
                                  "; the trade-off's time limit is shared by its points: "
                                  "give a longer one")) from e
            results[i] = results[i + 1]
    return results


def _better(a: tuple[float, ...], b: tuple[float, ...], tol: float = 1e-9) -> bool:
    """Lexicographically a > b (level 1 first)."""
    for x, y in zip(a, b):
        if x > y + tol:
            return True
        if x < y - tol:
            return False
    return False
