"""How much work a multi-start optimization may do: :class:`Budget` (starts, screen, time).

The search (refined starts, screened configurations, a time limit), its trade-off curve and
the null-space design (random starts, a time limit) take their budget as one value, checked
once (:meth:`Budget.of`) and turned into the run's
:class:`~fault_tolerance.core.deadline.Deadline` when the run starts (:meth:`Budget.deadline`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.validate import check_at_most, check_time_limit
from fault_tolerance.errors import FaultToleranceError, InputError

__all__ = ["MAX_SCREEN", "Budget"]

#: Most screened configurations (each held with its merit and dexterities; the default is
#: 16,384; stop 40's audit: 2e9 asked for a (2 x 10^9, n) array).
MAX_SCREEN = 10_000_000


def _whole(value: Any, least: int, name: str, error: type[FaultToleranceError]) -> int:
    """``value`` as a whole number >= ``least`` (bools refused; ``1e9`` accepted)."""
    whole = isinstance(value, (int, np.integer)) or (
        isinstance(value, (float, np.floating)) and bool(np.isfinite(value))
        and int(value) == value)
    if isinstance(value, (bool, np.bool_)) or not whole or value < least:
        raise error(f"{name} must be a whole number >= {least}, got {value!r}", parameter=name)
    return int(value)


@dataclass(frozen=True)
class Budget:
    """The work a multi-start run may do.

    Attributes:
        starts: refined starts (>= 1).
        screen: configurations screened before refining (>= 0; None: the command's default).
        time_limit: seconds (> 0) after which the run ends with the best found so far, or
            None for no limit.
    """

    starts: int
    screen: int | None = None
    time_limit: float | None = None

    @classmethod
    def of(cls, starts: Any, screen: Any = None, time_limit: Any = None,
           error: type[FaultToleranceError] = InputError) -> Budget:
        """The checked budget of keyword arguments (``error``: the class raised).

        Raises:
            InputError (or ``error``): starts < 1, screen < 0 or not whole, a time limit
                that is not a finite positive number (the message names the parameter).
            ProblemTooLarge: screen above :data:`MAX_SCREEN`.
        """
        n = _whole(starts, 1, "starts", error)
        check_time_limit(time_limit, error)
        if screen is not None:
            screen = check_at_most(_whole(screen, 0, "screen", error), MAX_SCREEN, "screen",
                                   "the screened configurations are held in memory")
        return cls(starts=n, screen=screen,
                   time_limit=None if time_limit is None else float(time_limit))

    def deadline(self) -> Deadline:
        """The run's deadline, starting now."""
        return Deadline.after(self.time_limit)
