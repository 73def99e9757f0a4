"""Argument checks shared by the analysis, the search and the design.

Each raises an :class:`~fault_tolerance.errors.InputError` whose message uses the Python
parameter name (the CLI replaces it with its flag).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator, Sequence
from math import comb
from typing import Any

import numpy as np

from fault_tolerance.errors import (
    FaultToleranceError,
    InputError,
    NotRedundantError,
    ProblemTooLarge,
    did_you_mean,
)

#: Most subsets one analysis enumerates (all levels together): about 0.3 GB of work arrays
#: at f = 6. Larger requests are refused up front with the count and a smaller K.
MAX_SUBSETS = 1_000_000
#: Most entries of the (n, r) null-space matrix (0.4 GB).
MAX_NULL_SPACE_ENTRIES = 50_000_000
#: Bytes of per-subset temporaries one step over the subsets may hold: the kernel's minors
#: and the gradients' submatrices are taken in slices of subsets within it, so memory stays
#: bounded below :data:`MAX_SUBSETS` whatever C(n, f) is.
SUBSET_SLICE_BYTES = 256 * 2**20


def bounded_slices(count: int, item_bytes: int) -> Iterator[slice]:
    """Consecutive slices covering range(count), each within :data:`SUBSET_SLICE_BYTES`.

    A slice holds as many items as fit at ``item_bytes`` of temporaries each (at least one).

    The one rule behind every walk over subsets (or samples) that must keep its memory
    bounded whatever C(n, f) is: the kernel's minors, the gradients' submatrices, the
    free-swinging Jacobians, the map's failure-model series.
    """
    step = max(1, SUBSET_SLICE_BYTES // max(1, int(item_bytes)))
    for s in range(0, int(count), step):
        yield slice(s, s + step)


def real_array(values: Any, what: str, expected: str, parameter: str | None = None
               ) -> np.ndarray:
    """``values`` as a float array (not copied when it is one).

    ``parameter`` (optional) is the argument's name the error carries.

    Raises:
        InputError: complex values ("``what`` must be real"), or values numpy cannot read as
            one float array: ragged, not numbers, or integers beyond the float range
            ("expected ``expected``").
    """
    try:
        arr = None if np.iscomplexobj(values) else np.asarray(values, dtype=float)
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(f"expected {expected}: {e}", parameter=parameter) from e
    if arr is None:
        raise InputError(f"{what} must be real; got complex values", parameter=parameter)
    return arr


def check_stack(jacobians: Any, redundant: bool = True) -> np.ndarray:
    """A (B, m, n) stack of real Jacobians as a float array (not copied when it is one).

    Raises:
        InputError: complex values, or not three-dimensional.
        NotRedundantError: n <= m (only with ``redundant``).
    """
    arr = real_array(jacobians, "Jacobians", "a (B, m, n) stack of real Jacobians")
    if arr.ndim != 3:
        raise InputError(f"expected a (B, m, n) stack of Jacobians, got shape {arr.shape}")
    if arr.shape[1] == 0 or arr.shape[2] == 0:
        raise InputError(f"a (B, m, n) stack of Jacobians needs m >= 1 rows and n >= 1 "
                         f"columns, got shape {arr.shape}")
    if redundant and arr.shape[2] <= arr.shape[1]:
        raise NotRedundantError(arr.shape[2], arr.shape[1])
    return arr


def check_subsets(idx: Any, n: int, f: int, parameter: str = "idx") -> np.ndarray:
    """Failed sets given by a caller: a (C, f) array of distinct column indices in 0..n-1.

    Returns them as an int array (rows in any order; each row's order does not matter).

    Raises:
        InputError: not whole numbers, not (C, f), an index outside 0..n-1 or a row naming a
            column twice.
    """
    try:
        arr = np.asarray(idx)
    except (TypeError, ValueError) as e:
        raise InputError(f"{parameter} must be a (C, {f}) array of column indices: {e}",
                         parameter=parameter) from e
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        raise InputError(f"{parameter} must hold whole-number column indices, got dtype "
                         f"{arr.dtype}", parameter=parameter)
    if arr.ndim != 2 or arr.shape[1] != f:
        per = "index" if f == 1 else "indices"
        raise InputError(f"{parameter} must be a (C, {f}) array of failed sets ({f} column "
                         f"{per} per row), got shape {arr.shape}", parameter=parameter)
    arr = arr.astype(int, copy=False)
    if arr.size and (arr.min() < 0 or arr.max() >= n):
        raise InputError(f"{parameter} holds column indices outside 0..{n - 1}",
                         parameter=parameter)
    if f > 1 and arr.size and np.any(np.diff(np.sort(arr, axis=1), axis=1) == 0):
        raise InputError(f"{parameter} has a failed set naming a column twice",
                         parameter=parameter)
    return arr


def short_int(value: int, commas: bool = False) -> str:
    """An integer for a message: its digits, or its order of magnitude when huge.

    ``commas``: ``1,000`` (below 10^40); huge: ``about 10^400``.
    """
    value = int(value)
    if abs(value) < 10**40:
        return f"{value:,}" if commas else str(value)
    return f"about 10^{len(str(abs(value))) - 1}"


def check_max_failures(max_failures: Any, n: int | None, parameter: str = "max_failures", *,
                       least: int = 1, least_why: str = "", most: int | None = None,
                       most_why: str = "", error: type[InputError] = InputError) -> int:
    """Validate K = ``max_failures`` against n joints; returns it as an int.

    The one K check of every entry point (analyze, map, search, smm, ftw, theory, rank,
    design): an int, a numpy integer or an integral float (2.0) is taken; a bool, a string,
    a fraction or a non-finite float is not.

    Args:
        max_failures: K.
        n: the joints (K <= n: no more failures than joints); None where the robot is not
            known yet (then only the lower bound is checked).
        parameter: the name the messages carry.
        least: the smallest K (1; ftw takes 0, the intact arm alone).
        least_why: why K starts at ``least`` when it is not 1 (in the message).
        most: an upper bound tighter than n (rank and design: K <= r = n - m).
        most_why: why K stops at ``most`` (in the message).
        error: the class of the out-of-range errors (design and theory: DesignError).

    Raises:
        InputError: not a whole number (the message names ``parameter``).
        ``error``: K < ``least``, K > n or K > ``most``.
    """
    if (type(max_failures) is int and least <= max_failures and (n is None or max_failures <= n)
            and (most is None or max_failures <= most)):  # the common case, no numpy call
        return max_failures
    if isinstance(max_failures, (bool, np.bool_)) or not isinstance(
        max_failures, (int, np.integer, float, np.floating)
    ) or (not isinstance(max_failures, (int, np.integer))  # a Python int may pass 2^64
          and (not math.isfinite(max_failures) or int(max_failures) != max_failures)):
        raise InputError(f"{parameter} must be a whole number >= {least}, got {max_failures!r}",
                         parameter=parameter)
    K = int(max_failures)
    if least > K:
        why = f" ({least_why})" if least_why else ""
        raise error(f"{parameter} must be >= {least}{why}, got {short_int(K)}",
                    parameter=parameter)
    if n is not None and n < K:
        raise error(f"{parameter} must be <= {n} (cannot fail {short_int(K)} of {n} "
                    f"joints), got {short_int(K)}", parameter=parameter)
    if most is not None and most < K:
        why = f" ({most_why})" if most_why else ""
        raise error(f"{parameter} must be <= {most}{why}, got {short_int(K)}",
                    parameter=parameter)
    return K


def check_exclude(exclude: Any, names: Sequence[str], parameter: str = "exclude"
                  ) -> tuple[int, ...]:
    """The joints that cannot fail, as sorted column indices into ``names``.

    Args:
        exclude: joint names of ``names`` or 0-based column indices (any iterable; None or
            empty: every joint can fail).
        names: the joint names in column order.
        parameter: the name used in error messages.

    Raises:
        InputError: an unknown name, an index outside 0..n-1, a joint given twice, or every
            joint excluded (then nothing can fail).
    """
    if exclude is None:
        return ()
    if isinstance(exclude, (str, int, np.integer)):
        exclude = [exclude]
    out: list[int] = []
    for item in exclude:
        if isinstance(item, str):
            if item not in names:
                raise InputError(f"{parameter}: unknown joint {item!r}"
                                 f"{did_you_mean(item, names)}; joints: {', '.join(names)}",
                                 parameter=parameter)
            out.append(list(names).index(item))
        elif isinstance(item, (int, np.integer)) and not isinstance(item, (bool, np.bool_)) \
                and 0 <= int(item) < len(names):
            out.append(int(item))
        else:
            raise InputError(f"{parameter} takes joint names or column indices in "
                             f"0..{len(names) - 1}, got {item!r}", parameter=parameter)
    if len(set(out)) != len(out):
        raise InputError(f"{parameter} names a joint twice", parameter=parameter)
    if len(out) >= len(names):
        raise InputError(f"{parameter} leaves no joint that can fail", parameter=parameter)
    return tuple(sorted(out))


def check_failable(max_failures: int, n: int, exclude: tuple[int, ...],
                   parameter: str = "max_failures") -> None:
    """K failures need K joints that can fail: n - len(exclude) >= K.

    Raises:
        InputError: more failures than joints that can fail.
    """
    if exclude and max_failures > n - len(exclude):
        raise InputError(f"{parameter} must be <= {n - len(exclude)}: {len(exclude)} of the "
                         f"{n} joints cannot fail, got {max_failures}", parameter=parameter)


#: Up to this many joints every analysis fits (2^19 subsets < MAX_SUBSETS).
_ALWAYS_FITS = 19


def check_tolerance(tolerance: Any, parameter: str = "tolerance") -> float:
    """A tolerance: a finite real number >= 0 (not a bool); returns it as a float.

    Raises:
        InputError: anything else (the message names ``parameter``).
    """
    if type(tolerance) is float and 0.0 <= tolerance < math.inf:  # the common case
        return tolerance
    if isinstance(tolerance, (bool, np.bool_)) or not isinstance(
        tolerance, (int, float, np.integer, np.floating)
    ) or not np.isfinite(tolerance) or tolerance < 0:
        raise InputError(f"{parameter} must be a finite number >= 0, got {tolerance!r}",
                         parameter=parameter)
    return float(tolerance)


def subset_count(n: int, max_failures: int) -> int:
    """Number of subsets of 1..K failed joints of n: sum of C(n, f) for f = 1..K."""
    return sum(comb(n, f) for f in range(1, int(max_failures) + 1))


def check_problem_size(n: int, m: int, max_failures: int, parameter: str = "max_failures",
                       limit: int = MAX_SUBSETS) -> None:
    """Refuse, before any work, an analysis too large for memory.

    Raises:
        ProblemTooLarge: more than ``limit`` subsets (names the count and the largest
            ``max_failures`` that fits), or a null-space matrix above
            :data:`MAX_NULL_SPACE_ENTRIES` entries.
    """
    if n <= _ALWAYS_FITS and limit >= 2**_ALWAYS_FITS:
        return  # at most 2^n subsets and n^2 null-space entries: nothing to refuse
    r = n - m
    if n * max(r, 0) > MAX_NULL_SPACE_ENTRIES:
        gib = f"{n * r * 8 / 2**30:.3g}" if n < 10**100 else short_int(n * r * 8 >> 30)
        rows, cols = short_int(n), short_int(r)  # a float's range: --n 1e400
        raise ProblemTooLarge(
            f"a ({m}, {rows}) Jacobian has an ({rows}, {cols}) null-space matrix ({gib} GiB); "
            f"at most {MAX_NULL_SPACE_ENTRIES:,} entries are supported: analyze fewer joints",
            count=n * r, limit=MAX_NULL_SPACE_ENTRIES)
    total = subset_count(n, max_failures)
    if total > limit:
        fits = max((k for k in range(1, max_failures) if subset_count(n, k) <= limit),
                   default=0)
        way_out = (f"use {parameter} <= {fits}" if fits else "analyze fewer joints")
        raise ProblemTooLarge(
            f"{parameter} = {max_failures} with {n} joints means {total:,} failure subsets "
            f"(C({n}, {max_failures}) = {comb(n, max_failures):,} at the last level), more "
            f"than the {limit:,} supported; {way_out}",
            count=total, limit=limit, parameter=parameter)


def check_time_limit(time_limit: Any, error: type[FaultToleranceError] = InputError,
                     parameter: str = "time_limit") -> float | None:
    """A time limit: None (no limit) or a finite positive number of seconds, as a float.

    ``error`` is the exception class to raise (search raises InputError, design its
    DesignError); either way the message names ``parameter`` (``max_work`` is a limit in
    CPU seconds, checked the same way).
    """
    if time_limit is None:
        return None
    if isinstance(time_limit, (bool, np.bool_)) or not isinstance(
            time_limit, (int, float, np.number)) or not (np.isfinite(time_limit)
                                                         and time_limit > 0):
        omit = " (omit time_limit for no limit)" if parameter == "time_limit" else ""
        raise error(f"{parameter} must be a finite positive number of seconds, got "
                    f"{time_limit}{omit}", parameter=parameter)
    return float(time_limit)


def check_whole(value: Any, parameter: str, least: int | None = 0,
                most: int | None = None) -> int:
    """A whole number in [``least``, ``most``] (an int or a numpy integer, not a bool) as an int.

    Not a float, even 7.0 (counts index arrays). ``least`` or ``most`` None: no bound there.

    Raises:
        InputError: anything else ("``parameter`` must be a whole number >= ``least``", "in
            [least, most]" with both bounds, or without any).
    """
    low = -math.inf if least is None else least
    high = math.inf if most is None else most
    if type(value) is int and low <= value <= high:  # the common case, no numpy call
        return value
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or not low <= value <= high:
        span = ("" if least is None and most is None else f" >= {least}" if most is None
                else f" <= {most}" if least is None else f" in [{least}, {most}]")
        raise InputError(f"{parameter} must be a whole number{span}, got {value!r}",
                         parameter=parameter)
    return int(value)


def check_at_most(value: int, most: int, parameter: str, why: str) -> int:
    """A count of at most ``most`` (``why``: what holds it), as given.

    The one bound of the counts whose arrays are held in memory at once (seeds per target,
    screened configurations, robust samples, a per-point map's samples and rolls).

    Raises:
        ProblemTooLarge: ``value`` > ``most``: "seeds = about 10^400 is more than the
            1,048,576 supported (why); use seeds <= 1,048,576", before any memory.
    """
    if value > most:
        raise ProblemTooLarge(f"{parameter} = {short_int(value, commas=True)} is more than the "
                              f"{most:,} supported ({why}); use {parameter} <= {most:,}",
                              count=min(int(value), 2**62), limit=most, parameter=parameter)
    return value


def check_seed(seed: Any, parameter: str = "seed") -> int:
    """A random seed: a whole number >= 0 (any size)."""
    return check_whole(seed, parameter, 0)


def check_mechanism(mech: Any, function: str, parameter: str = "mech") -> Any:
    """``mech`` itself when it is a :class:`~fault_tolerance.Mechanism`.

    A robot name or a file is not loaded here (that is :func:`fault_tolerance.load`'s job,
    with its options): the message says so.

    Args:
        mech: what the caller gave.
        function: the public function's name, for the message.
        parameter: the argument's name.

    Raises:
        InputError: anything else ("``function`` takes a Mechanism (ft.load(...)), got
            'table2-7r' (a str)").
    """
    # core sits below robot (no import of it here): a Mechanism exists only once its module
    # has been imported, so the class is looked up where that import left it
    module = sys.modules.get("fault_tolerance.robot.mechanism")
    if module is not None and isinstance(mech, module.Mechanism):
        return mech
    shown = repr(mech)
    if len(shown) > 60:
        shown = shown[:57] + "..."
    kind = "" if mech is None else f" (a {type(mech).__name__})"
    hint = f"; load it first: ft.load({mech!r})" if isinstance(mech, str) else ""
    raise InputError(f"{function} takes a Mechanism (ft.load(...)), got {shown}{kind}{hint}",
                     parameter=parameter)


def check_rtol(rtol: Any, parameter: str = "rtol") -> float:
    """A relative rank tolerance: a finite real number in (0, 1) (not a bool), as a float.

    Raises:
        InputError: anything else (the message names ``parameter``).
    """
    if type(rtol) is float and 0.0 < rtol < 1.0:  # the common case, no numpy call
        return rtol
    if isinstance(rtol, (bool, np.bool_)) or not isinstance(
            rtol, (int, float, np.integer, np.floating)) or not 0.0 < float(rtol) < 1.0:
        raise InputError(f"{parameter} must be a finite real number in (0, 1) (a relative "
                         f"tolerance on the singular values, e.g. 1e-9), got {rtol!r}",
                         parameter=parameter)
    return float(rtol)
