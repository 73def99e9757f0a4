"""What ``rank`` generates, samples and sorts by: :class:`RankSettings`, checked before any work."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import check_max_failures, check_seed, short_int
from fault_tolerance.errors import InputError, ProblemTooLarge
from fault_tolerance.ranking.measures import keep_count, measure_names, quantity_names
from fault_tolerance.robot.loaders.checks import MAX_JOINTS

__all__ = ["DEFAULT_PARETO", "DEFAULT_SCORE", "MAX_TIP_LENGTH", "QUANTILE_MEMORY",
           "RankSettings"]

#: Default ranking score and Pareto axes (all maximized): the sigma_min-based global pre- and
#: post-failure dexterity, as Xie and Maciejewski (RA-L 2017) rank on singular-value
#: measures (the w-based ones give a candidate and its reversed arm the same distribution;
#: sigma_min tells them apart); see docs/rank.md.
DEFAULT_SCORE = "post_smin_mean"
DEFAULT_PARETO = ("pre_smin_mean", "post_smin_mean")
#: Largest |tip_length| (the arms' length unit): a longer tip overflows the DH realization
#: and the Jacobians (1e308 made the eigenvalue solver fail).
MAX_TIP_LENGTH = 1e6
#: Bytes the exact 5 % quantiles may hold for one candidate (see :func:`_quantile_bytes`).
QUANTILE_MEMORY = 2**30


def _quantile_bytes(samples: int, q: int) -> int:
    """Peak bytes of one candidate's quantile state.

    The k smallest values per quantity of the running merge and of the arriving block,
    their concatenation and its sort.
    """
    return 8 * q * 6 * keep_count(samples)


def _check_quantile_memory(samples: int, max_failures: int) -> None:
    """Refuse a sample count whose exact quantiles would not fit :data:`QUANTILE_MEMORY`."""
    q = len(quantity_names(max_failures))
    capped = min(samples, 2**62)  # keep_count counts in floats: 10^400 is none
    need = _quantile_bytes(capped, q)
    if need <= QUANTILE_MEMORY:
        return
    lo, hi = 1, capped
    while hi - lo > 1:  # the largest sample count that fits
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if _quantile_bytes(mid, q) <= QUANTILE_MEMORY else (lo, mid)
    size = (f"{need / 2**30:,.1f} GiB" if capped == samples
            else f"more than {need / 2**30:,.3g} GiB")
    raise ProblemTooLarge(
        f"samples = {short_int(samples, commas=True)} would hold {size} per candidate for the "
        f"exact 5 % quantiles of {q} quantities; use samples <= {lo:,}",
        count=capped, limit=lo, parameter="samples")


def _pareto_pair(pareto: Any) -> tuple[Any, ...]:
    """The Pareto measures as a tuple: a pair as given, or one string ``"a,b"`` split.

    Raises:
        InputError: a single measure, or neither a string nor a sequence of measures.
    """
    if isinstance(pareto, str):
        names = tuple(p.strip() for p in pareto.split(","))
        if len(names) == 1:
            raise InputError(f"pareto needs two measures, got the one measure {pareto!r}; "
                             f"give two, e.g. ({DEFAULT_PARETO[0]!r}, {DEFAULT_PARETO[1]!r}) "
                             f"or '{DEFAULT_PARETO[0]},{DEFAULT_PARETO[1]}'", parameter="pareto")
        return names
    if not isinstance(pareto, (list, tuple)):
        raise InputError(f"pareto must be two measures, e.g. ({DEFAULT_PARETO[0]!r}, "
                         f"{DEFAULT_PARETO[1]!r}), got {pareto!r}", parameter="pareto")
    return tuple(pareto)


@dataclass(frozen=True)
class RankSettings:
    """The candidates, the samples and the order of a ranking (see :func:`~.run.rank`).

    Attributes:
        orders: ``"all"``, a number of seeded random orders, or a (C, n) array.
        signs: also the column sign patterns.
        samples: joint-space samples per candidate (>= 1).
        max_failures: K (>= 1; <= n - 6 is checked against the source).
        seed: the seed of the samples, the random orders and an int source's design.
        dedupe: remove candidates provably equivalent to an earlier one.
        tip_length: tip offset along the last axis of every realized arm.
        score: the measure sorted by (descending).
        pareto: the two measures of the Pareto front (a pair, or one string ``"a,b"``).
        exclude_failures: the joints that cannot fail, by name: ``jointC`` is the joint
            turning about column C of the Jacobian (1-based), in every candidate, the name
            it has in the candidate's DH table (``--dh-out-dir``); every post-failure
            measure and worst case is over the failed sets without them.
    """

    orders: Any = "all"
    signs: bool = False
    samples: int = 2000
    max_failures: int = 1
    seed: int = 0
    dedupe: bool = True
    tip_length: float = 0.0
    score: str = DEFAULT_SCORE
    pareto: tuple[str, str] = DEFAULT_PARETO
    exclude_failures: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        """Check the values in the order the errors have always come.

        Raises:
            InputError: samples < 1, K < 1, a tip length that is not finite or beyond
                :data:`MAX_TIP_LENGTH`, a negative seed, an unknown measure, a Pareto front
                of other than two different measures.
            ProblemTooLarge: quantiles of too many samples for memory.
        """
        n = self.samples
        if isinstance(n, (bool, np.bool_)) or not isinstance(
                n, (int, float, np.integer, np.floating)) or (isinstance(
                    n, (float, np.floating)) and not math.isfinite(n)) \
                or int(n) != n or n < 1:  # a string or None leaked int()'s ValueError,
            # and np.isfinite(10**400) numpy's TypeError
            raise InputError(f"samples must be an integer >= 1, got {self.samples!r}",
                             parameter="samples")
        K = check_max_failures(self.max_failures, None)  # <= n - m: against the source
        # the measures of at most MAX_JOINTS levels (K = 10^9 built 10^9 names, hanging
        # before the source's K <= n - m refused it)
        levels = min(K, MAX_JOINTS)
        _check_quantile_memory(int(self.samples), levels)
        length = self.tip_length
        if isinstance(length, bool) or not isinstance(length, (int, float, np.number)) \
                or not np.isfinite(length):
            raise InputError(f"tip_length must be a finite length, got {length!r}",
                             parameter="tip_length")
        if abs(length) > MAX_TIP_LENGTH:
            raise InputError(f"tip_length must be within +-{MAX_TIP_LENGTH:g} (in the unit of "
                             f"the arms' lengths), got {length!r}", parameter="tip_length")
        object.__setattr__(self, "seed", check_seed(self.seed))
        object.__setattr__(self, "pareto", _pareto_pair(self.pareto))
        self._check_measures(levels)
        object.__setattr__(self, "samples", int(self.samples))
        object.__setattr__(self, "max_failures", K)
        object.__setattr__(self, "pareto", tuple(self.pareto))
        names = self.exclude_failures
        object.__setattr__(self, "exclude_failures",
                           (names,) if isinstance(names, str) else tuple(names or ()))

    def cannot_fail(self, n: int) -> tuple[int, ...]:
        """The 0-based Jacobian columns of :attr:`exclude_failures` for n columns, checked.

        Raises:
            InputError: a name that is not ``joint1`` .. ``joint<n>``, or K more than the
                joints that can fail.
        """
        from fault_tolerance.core.validate import check_exclude, check_failable

        cols = check_exclude(self.exclude_failures, [f"joint{k + 1}" for k in range(n)],
                             parameter="exclude_failures")
        check_failable(self.max_failures, n, cols)
        return cols

    def _check_measures(self, K: int) -> None:
        names = measure_names(K)
        for name in (self.score, *self.pareto):
            if name not in names:
                raise InputError(f"unknown measure {name!r}; measures: {', '.join(names)}",
                                 parameter="score" if name == self.score else "pareto")
        if len(self.pareto) != 2:
            raise InputError(f"pareto needs two measures, got {self.pareto!r}",
                             parameter="pareto")
        if self.pareto[0] == self.pareto[1]:
            raise InputError(f"pareto needs two different measures, got {self.pareto[0]!r} "
                             f"twice; e.g. {DEFAULT_PARETO[0]},{DEFAULT_PARETO[1]}",
                             parameter="pareto")
