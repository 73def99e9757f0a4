"""Independent per-joint failure probabilities over a mission.

Joint i fails with probability p_i, independently of the others, so a failure set S has
probability P(S) = prod_{i in S} p_i prod_{j not in S} (1 - p_j). From the rho of every
set with up to K failures (locked or free-swinging) this reports, per f = 1..K,

- the probability that exactly f joints fail (sum of P(S) over |S| = f),
- the expected rho given exactly f failures, sum P(S) rho(S) / sum P(S) (with equal p_i
  every P(S) is the same and this is the mean rho of eq. (27)),
- the probability of the sets with rho(S) >= rho_min(f),

and over the mission: the probability that the robot keeps rho >= rho_min (the empty set
counts, with rho = 1; sets of more than K failures are not analyzed and count as lost,
so this is a lower bound), the expected rho E = sum_{|S| <= K} P(S) rho(S) (rho(empty) = 1,
more than K failures count as rho = 0), and per joint its importance: how much E drops if
p_i doubles. E is linear in each p_i, so that drop is exactly -p_i dE/dp_i (analytic).

The default threshold is rho_min(f) = :data:`RHO_MIN_FRACTION` x the bound (9) for f
failures; a set with rho = 0 (lost full motion) never counts as kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.numerics import ZERO_TOL
from fault_tolerance.core.validate import real_array
from fault_tolerance.errors import InputError

#: Default rho_min as a fraction of the bound (9) sqrt(C(r, f) / C(n, f)) of each level.
RHO_MIN_FRACTION = 0.5


def check_probabilities(p: Any, n: int, joint_names: Sequence[str] | None = None,
                        one_for_all: bool = False) -> np.ndarray:
    """Validate n failure probabilities and return them as a float array of shape (n,).

    The one check of every failure probability, the library's and the commands'
    (``--failure-probability`` of analyze, map, search, path and ftw:
    :func:`fault_tolerance.cli.failure_options.probabilities_from_args`). All zeros pass:
    where they leave nothing to weigh, the caller says why (the expected rho given one
    failure, :func:`single_failure_weights`; the weighted fraction of ``plan_path``).

    Args:
        p: (n,) probabilities in [0, 1], one per joint; with ``one_for_all`` also one
            number for every joint.
        n: the number of joints.
        joint_names: the n names, for the messages.
        one_for_all: a single number applies to every joint (the commands' option and
            ``ftw``'s argument take that form).

    Raises:
        InputError: the wrong count, non-numbers (complex ones too), or values outside
            [0, 1] (naming the joints), with ``parameter="failure_probability"``.
    """
    arr = real_array(p, "failure probabilities", f"{n} failure probabilities in [0, 1]",
                     parameter="failure_probability").reshape(-1)
    if one_for_all and arr.size == 1:
        _check_range(arr, ["every joint"])
        return np.full(n, float(arr[0]))
    if arr.size != n:
        names = f" ({', '.join(joint_names)})" if joint_names else ""
        alone = " (or one for every joint)" if one_for_all else ""
        raise InputError(
            f"{arr.size} failure probabilities for {n} joints{names}; give one per joint"
            f"{alone}", parameter="failure_probability")
    _check_range(arr, [joint_names[i] if joint_names else f"#{i + 1}" for i in range(n)])
    return arr


def _check_range(arr: np.ndarray, names: Sequence[str]) -> None:
    """Every probability of ``arr`` in [0, 1] (NaN and inf are not), naming the bad ones."""
    bad = ~(np.isfinite(arr) & (arr >= 0) & (arr <= 1))
    if np.any(bad):
        where = np.flatnonzero(bad).tolist()
        values = ", ".join(f"{arr[i]:g}" for i in where)
        raise InputError(f"failure probabilities must be in [0, 1]; got {values} for "
                         f"{', '.join(names[i] for i in where)}",
                         parameter="failure_probability")


def single_failure_weights(probabilities: Any, n: int, joint_names: Any = None) -> np.ndarray:
    """(n,) P({i}) / sum_j P({j}): the law of the failed joint given exactly one failure.

    Raises:
        InputError: bad probabilities, or P(exactly one failure) = 0.
    """
    p = check_probabilities(probabilities, n, joint_names)
    P = set_probabilities(p, np.arange(n).reshape(n, 1))
    total = P.sum()
    if not total > 0:
        raise InputError("the probability of exactly one failure is 0 for these failure "
                         "probabilities, so the expected rho given one failure is undefined")
    return P / total


def rho_thresholds(bounds: Sequence[float], rho_min: Any = None) -> tuple[float, ...]:
    """rho_min(f) of each level: the given value(s), or :data:`RHO_MIN_FRACTION` x its bound.

    Args:
        bounds: the bound (9) of each level f = 1..K.
        rho_min: one number for every level, one per level, or None.

    Raises:
        InputError: a threshold that is not finite and >= 0, or the wrong count.
    """
    K = len(bounds)
    if rho_min is None:
        return tuple(RHO_MIN_FRACTION * float(b) for b in bounds)
    try:
        vals = np.broadcast_to(np.asarray(rho_min, dtype=float), (K,))
    except (TypeError, ValueError) as e:
        raise InputError(f"rho_min must be one number or one per level f = 1..{K}, got "
                         f"{rho_min!r}", parameter="rho_min") from e
    if not np.all(np.isfinite(vals) & (vals >= 0)):
        raise InputError(f"rho_min must be finite and >= 0, got {rho_min!r}",
                         parameter="rho_min")
    return tuple(float(v) for v in vals)


def default_thresholds(mech: Any, K: int, rho_min: Any = None) -> tuple[float, ...]:
    """rho_min(f), f = 1..K, of a mechanism (:func:`rho_thresholds` of its bounds (9))."""
    return rho_thresholds([bound(mech.n, mech.r, f) for f in range(1, K + 1)], rho_min)


def _factors(p: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(C, n) factors of P(S): p_i for i in S, 1 - p_i otherwise."""
    failed = np.zeros((idx.shape[0], p.size), dtype=bool)
    if idx.shape[1]:
        np.put_along_axis(failed, idx, True, axis=1)
    return np.where(failed, p, 1.0 - p)


def set_probabilities(p: Any, idx: np.ndarray) -> np.ndarray:
    """P(S) = prod_{i in S} p_i prod_{j not in S} (1 - p_j) of each (C, f) subset, shape (C,)."""
    pa = np.asarray(p, dtype=float)
    return np.prod(_factors(pa, np.asarray(idx, dtype=int).reshape(len(idx), -1)), axis=1)


def _exclusive_products(F: np.ndarray) -> np.ndarray:
    """(C, n): the product of each row of F without column i (prefix x suffix products)."""
    ones = np.ones((F.shape[0], 1))
    left = np.cumprod(np.hstack([ones, F[:, :-1]]), axis=1)
    right = np.cumprod(np.hstack([ones, F[:, :0:-1]]), axis=1)[:, ::-1]
    return left * right


def exactly_probabilities(p: Any) -> np.ndarray:
    """Probability of exactly f failures for f = 0..n (the Poisson-binomial law), shape (n+1,)."""
    dist = np.array([1.0])
    for pi in np.asarray(p, dtype=float):  # one step per joint: polynomial product
        dist = np.convolve(dist, [1.0 - pi, pi])
    return dist


@dataclass(frozen=True, eq=False)
class ProbabilityLevel:
    """Failure-probability summary of the sets of exactly f failed joints.

    Attributes:
        f: number of failed joints.
        probability: probability that exactly f joints fail.
        expected_rho: expected rho given exactly f failures (NaN when ``probability`` is 0).
        rho_min: the threshold used for this level.
        kept_probability: probability of the f-sets with rho >= rho_min (and rho > 0).
        set_probabilities: (C,) P(S) of each subset, in the level's subset order.
    """

    f: int
    probability: float
    expected_rho: float
    rho_min: float
    kept_probability: float
    set_probabilities: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready dictionary (without the per-set probabilities)."""
        return {
            "f": self.f,
            "probability": self.probability,
            "expected_rho": None if np.isnan(self.expected_rho) else self.expected_rho,
            "rho_min": self.rho_min,
            "kept_probability": self.kept_probability,
        }


@dataclass(frozen=True, eq=False)
class ProbabilityReport:
    """Failure-probability summary of an analysis (one failure model).

    Attributes:
        joint_names: the joints, length n.
        probabilities: (n,) p_i.
        levels: one :class:`ProbabilityLevel` per f = 1..K.
        none_probability: probability that no joint fails.
        beyond_probability: probability of more than K failures (not analyzed).
        keep_probability: probability that rho >= rho_min over the mission (the empty set
            included; more than K failures count as lost).
        expected_rho: E = sum_{|S| <= K} P(S) rho(S), rho(empty) = 1, beyond K counted 0.
        gradient: (n,) dE/dp_i.
        importance: (n,) E(p) - E(p with p_i doubled) = -p_i dE/dp_i.
    """

    joint_names: tuple[str, ...]
    probabilities: np.ndarray
    levels: tuple[ProbabilityLevel, ...]
    none_probability: float
    beyond_probability: float
    keep_probability: float
    expected_rho: float
    gradient: np.ndarray
    importance: np.ndarray

    @property
    def most_important(self) -> str:
        """The joint whose doubled failure probability costs the most expected rho."""
        return self.joint_names[int(np.argmax(self.importance))]

    def to_dict(self) -> dict:
        """JSON-ready dictionary (the ``probabilities`` entries of ``analyze --json``)."""
        return {
            "p": [float(v) for v in self.probabilities],
            "none_probability": self.none_probability,
            "beyond_probability": self.beyond_probability,
            "keep_probability": self.keep_probability,
            "expected_rho": self.expected_rho,
            "levels": [lvl.to_dict() for lvl in self.levels],
            "importance": [
                {"joint": name, "p": float(p), "importance": float(v), "gradient": float(g)}
                for name, p, v, g in zip(
                    self.joint_names, self.probabilities, self.importance, self.gradient,
                    strict=True,
                )
            ],
        }


def failure_probabilities(
    levels: Sequence[Any],
    probabilities: Any,
    joint_names: Sequence[str],
    rho_min: float | Sequence[float] | None = None,
) -> ProbabilityReport:
    """Weigh the rho of every analyzed failure set by its probability.

    Args:
        levels: the levels f = 1..K of an analysis, each with ``f``, ``subsets`` (C, f),
            ``rho`` (C,) and ``bound`` (a :class:`~fault_tolerance.core.analysis.FailureLevel`
            or a free-swinging level).
        probabilities: (n,) independent failure probabilities p_i in [0, 1].
        joint_names: the n joint names.
        rho_min: the threshold on rho: one number for every level, one per level, or
            ``None`` for :data:`RHO_MIN_FRACTION` x each level's bound.

    Returns:
        A :class:`ProbabilityReport`.

    Raises:
        InputError: bad probabilities or thresholds.
    """
    names = tuple(joint_names)
    n = len(names)
    p = check_probabilities(probabilities, n, names)
    K = len(levels)
    thresholds = rho_thresholds([lvl.bound for lvl in levels], rho_min)
    none = float(np.prod(1.0 - p))
    expected = none
    keep = none
    gradient = -_exclusive_products(np.reshape(1.0 - p, (1, n)))[0]  # d P(empty) / d p_i
    out = []
    for lvl, threshold in zip(levels, thresholds, strict=True):
        idx = np.asarray(lvl.subsets, dtype=int)
        rho = np.asarray(lvl.rho, dtype=float)
        F = _factors(p, idx)
        P = np.prod(F, axis=1)
        total = float(P.sum())
        weighted = float(P @ rho)
        kept = (rho >= threshold) & (rho > ZERO_TOL)
        kept_p = float(P[kept].sum())
        # dP(S)/dp_i = +prod_{j != i} for i in S, -prod_{j != i} otherwise
        failed = np.zeros((idx.shape[0], n), dtype=bool)
        np.put_along_axis(failed, idx, True, axis=1)
        dP = np.where(failed, 1.0, -1.0) * _exclusive_products(F)
        gradient = gradient + rho @ dP
        expected += weighted
        keep += kept_p
        out.append(
            ProbabilityLevel(
                f=int(lvl.f),
                probability=total,
                expected_rho=weighted / total if total > 0 else float("nan"),
                rho_min=float(threshold),
                kept_probability=kept_p,
                set_probabilities=P,
            )
        )
    dist = exactly_probabilities(p)
    beyond = float(max(0.0, 1.0 - dist[: K + 1].sum())) if n > K else 0.0
    return ProbabilityReport(
        joint_names=names,
        probabilities=p,
        levels=tuple(out),
        none_probability=none,
        beyond_probability=beyond,
        keep_probability=float(keep),
        expected_rho=float(expected),
        gradient=gradient,
        importance=-p * gradient,
    )
