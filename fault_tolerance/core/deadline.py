"""The one wall-clock limit of a run: a ``time.perf_counter()`` deadline.

A :class:`Deadline` is made once, when a command starts (``Deadline.after(time_limit)``), and
handed to every stage that may stop early. The chunk engine
(:func:`fault_tolerance.engine.chunks.map_chunks`) starts no chunk once it has passed. In an
optimization: the screens (a :meth:`Deadline.share` of it), the
local solves (which raise :class:`DeadlineReached` from inside SLSQP through
:meth:`Deadline.check`) and the multi-start driver, which stops once a result is in hand and
gives up looking for a first one after the :meth:`Deadline.grace_passed` period (another
``time_limit``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

__all__ = ["Deadline", "DeadlineReached"]


class DeadlineReached(Exception):
    """Raised inside a solve when its deadline has passed (caught by the solver)."""


@dataclass(frozen=True)
class Deadline:
    """A time limit that started at ``start`` (``time.perf_counter()`` seconds).

    Attributes:
        start: when the limit started, ``time.perf_counter()`` seconds.
        seconds: the limit in seconds (> 0), or None for no limit.
    """

    start: float
    seconds: float | None = None

    @classmethod
    def after(cls, seconds: float | None, start: float | None = None) -> Deadline:
        """A deadline ``seconds`` after ``start`` (default now); None = no limit."""
        return cls(time.perf_counter() if start is None else float(start),
                   None if seconds is None else float(seconds))

    @property
    def limited(self) -> bool:
        """True when there is a time limit."""
        return self.seconds is not None

    @property
    def at(self) -> float | None:
        """The deadline as a ``time.perf_counter()`` value, None without a limit."""
        return None if self.seconds is None else self.start + self.seconds

    def remaining(self) -> float:
        """Seconds left (negative once passed; ``inf`` without a limit)."""
        at = self.at
        return math.inf if at is None else at - time.perf_counter()

    def passed(self) -> bool:
        """True once the deadline has passed (never without a limit)."""
        return self.remaining() < 0.0

    def grace_passed(self) -> bool:
        """True once a second ``seconds`` has passed too: stop looking for a first result."""
        at = self.at
        return at is not None and time.perf_counter() > at + float(self.seconds or 0.0)

    def check(self) -> None:
        """Raise :class:`DeadlineReached` once the deadline has passed."""
        if self.passed():
            raise DeadlineReached

    def share(self, fraction: float) -> Deadline:
        """The deadline after ``fraction`` of the limit (e.g. 0.5 for a screening stage)."""
        if self.seconds is None:
            return self
        return Deadline(self.start, fraction * self.seconds)
