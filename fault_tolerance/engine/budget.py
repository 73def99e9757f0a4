"""Work estimates and time limits: refuse up front what would run for days, stop what runs long.

A long command (map, rank, and later ftw and path) does two things with this module:

* before any work, :func:`pilot_cost` times the command's own task on a few units (a
  pilot: 4, 16, ... up to 1024 configurations, while it stays short) and
  :func:`check_work` refuses an :class:`Estimate` (count x measured cost) above a limit,
  :data:`MAX_WORK` CPU seconds unless the caller raises it (``max_work``; ``--max-work``
  on the command line), with the count, the estimated time and the largest count that
  fits (the way out). A run with a
  time limit is bounded already and is not refused.
* while it runs, a :class:`~fault_tolerance.core.deadline.Deadline` (``time_limit``
  seconds) tells the engine to stop taking new work
  (:func:`fault_tolerance.engine.chunks.map_chunks`); the command returns the finished
  prefix of its work, labelled ``timed_out``. :func:`timed_slices` sizes a loop's slices to
  fit a deadline.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.validate import short_int
from fault_tolerance.errors import ProblemTooLarge

#: CPU seconds of estimated work a command starts without being asked for more (1 h).
MAX_WORK = 3600.0
#: Pilot sizes (units of work, ascending) timed by :func:`pilot_cost`.
PILOT_SIZES = (4, 16, 64, 256, 1024)
#: Seconds the pilot may take: a larger pilot size is run only if its extrapolated time fits.
PILOT_SECONDS = 0.5


@dataclass(frozen=True)
class Estimate:
    """How much work a request is: ``count`` units at ``cost`` CPU seconds each.

    Attributes:
        count: units of work (configurations, candidate configurations).
        cost: measured CPU seconds per unit.
        unit: what a unit is, for messages (plural, e.g. ``"configurations"``).
    """

    count: int
    cost: float
    unit: str

    @property
    def seconds(self) -> float:
        """The estimated CPU seconds of the whole request (inf past a float's range)."""
        try:
            return self.count * self.cost
        except OverflowError:  # a count of 10^400 (--samples 1e400) is no float
            return math.inf


def duration(seconds: float) -> str:
    """``seconds`` in the largest sensible unit: ``'46 days'``, ``'3.2 h'``, ``'12 s'``."""
    for size, name in ((86400.0 * 365, "years"), (86400.0, "days"), (3600.0, "h"),
                       (60.0, "min")):
        if seconds >= 2 * size:
            return f"{seconds / size:,.3g} {name}"
    return f"{seconds:.2g} s"


def check_work(estimate: Estimate, limit: float | None, *, parameter: str,
               what: str, also: str = "", partial: str = "for a partial result",
               fewer: str | None = None) -> None:
    """Refuse an estimate above ``limit`` CPU seconds (None: :data:`MAX_WORK`).

    Args:
        estimate: the request.
        limit: the largest estimated work allowed, CPU seconds.
        parameter: the parameter holding the count (the way out names it).
        what: the request, for the message (``"a map of 10^12 configurations"``).
        also: another way out (``"fewer samples"``).
        partial: what a time limit gives instead (the way out it names).
        fewer: the first way out, in the caller's words, where the count is not one
            parameter (default: ``parameter`` <= the largest count that fits, or ``also``).

    Raises:
        ProblemTooLarge: over the limit; names the estimate, the limit and the largest
            count that fits, and the ways out (fewer, a time limit, a larger limit).
    """
    limit = MAX_WORK if limit is None else limit
    if estimate.seconds <= limit:
        return
    took = (f"about {duration(estimate.seconds)}" if math.isfinite(estimate.seconds)
            else "more than 10^300 years")  # a count of 10^400 (--samples 1e400)
    fits = int(limit / estimate.cost) if estimate.cost > 0 else estimate.count
    if fewer is None and fits >= 1:
        fewer = f"ask for {parameter} <= {fits:,}" + (f" or {also}" if also else "")
    elif fewer is None:
        fewer = f"even one of the {estimate.unit} is over it" + (
            f": ask for {also}" if also else "")
    raise ProblemTooLarge(
        f"{what} would take {took} of CPU time "
        f"({short_int(estimate.count, commas=True)} {estimate.unit} at {estimate.cost:.2g} s "
        "each, measured), "
        f"more than the limit of {duration(limit)} (max_work={limit:g}); {fewer}, "
        f"give time_limit=SECONDS {partial}, or "
        "raise max_work=SECONDS", count=estimate.count, limit=max(fits, 0),
        parameter=parameter)


def _seconds(run: Callable[[int], Any], size: int) -> float:
    start = time.process_time()
    run(size)
    return max(time.process_time() - start, 1e-9)


def _fit(points: list[tuple[int, float]]) -> tuple[float, float]:
    """(fixed, per unit) seconds of ``t = fixed + per_unit * size`` through the last two."""
    (s1, t1), (s2, t2) = points[-2:] if len(points) > 1 else ((0, 0.0), points[-1])
    per_unit = (t2 - t1) / (s2 - s1)
    if per_unit <= 0:  # timing noise: no fixed part
        return 0.0, t2 / s2
    return max(t2 - per_unit * s2, 0.0), per_unit


def pilot_cost(run: Callable[[int], Any], count: int, group: int = 1,
               sizes: tuple[int, ...] = PILOT_SIZES, seconds: float = PILOT_SECONDS) -> float:
    """CPU seconds per unit of work, from timing ``run(size)`` (``size`` units of the work).

    The smallest size runs once to warm up (imports, caches), then the sizes in ascending
    order (at most ``count``) while the next one's predicted time fits ``seconds``. A line
    ``t = fixed + per_unit * size`` through the last two runs splits the cost; the fixed part
    is paid once per ``group`` units (a task's size).
    """
    count = max(int(count), 1)
    run(min(sizes[0], count))
    points: list[tuple[int, float]] = []
    for size in sizes:
        size = min(int(size), count)
        if points and sum(_fit(points) * np.array([1, size])) > seconds:
            break
        points.append((size, _seconds(run, size)))
        if size >= count:
            break
    fixed, per_unit = _fit(points)
    return per_unit + fixed / max(int(group), 1)


def pilot_estimate(run: Callable[[int], Any], count: int, unit: str,
                   group: int = 1) -> Estimate:
    """The :class:`Estimate` of ``count`` units: ``count`` x :func:`pilot_cost` of ``run``."""
    return Estimate(int(count), pilot_cost(run, count, group), unit)


#: Items of the first slice under a deadline (:func:`timed_slices`).
FIRST_SLICE = 64


def timed_slices(total: int, size: int, deadline: float | None) -> Iterator[tuple[int, int]]:
    """``(start, stop)`` slices of ``range(total)`` whose work fits a deadline.

    Without a deadline: slices of ``size``. With one (a ``time.perf_counter()`` value): at
    least one slice, of :data:`FIRST_SLICE` items, then each sized from the time the
    previous one took per item to a quarter of the time left (at most ``size``), and none
    once the deadline has passed, so that one slice of a large arm (a 200-joint arm takes
    seconds per 10,000 configurations) cannot overrun a short time limit.
    """
    start, step = 0, int(size) if deadline is None else min(int(size), FIRST_SLICE)
    while start < total:
        stop = min(int(total), start + step)
        tick = time.perf_counter()
        yield start, stop
        if deadline is not None:
            now = time.perf_counter()
            if now > deadline:
                return
            each = max(now - tick, 1e-9) / (stop - start)
            step = int(max(1, min(int(size), 0.25 * (deadline - now) / each)))
        start = stop


__all__ = [
    "FIRST_SLICE",
    "MAX_WORK",
    "PILOT_SECONDS",
    "PILOT_SIZES",
    "Estimate",
    "check_work",
    "duration",
    "pilot_cost",
    "pilot_estimate",
    "timed_slices",
]
