"""Internal invariants that narrow optional values (instead of ``assert``).

``present(value, why)`` returns ``value`` when it is not None and otherwise raises
:class:`InternalError`, naming the invariant that was broken: a bug of the package, not of
the input. Unlike ``assert`` it holds under ``python -O``, and it narrows the type for
mypy the same way.
"""

from __future__ import annotations

from typing import TypeVar

from fault_tolerance.errors import FaultToleranceError

T = TypeVar("T")


class InternalError(FaultToleranceError, RuntimeError):
    """An invariant of the package was broken (a bug: please report it)."""


def present(value: T | None, why: str) -> T:
    """``value``, which the invariant ``why`` says is never None here.

    Raises:
        InternalError: ``value`` is None.
    """
    if value is None:
        raise InternalError(f"internal invariant broken: {why}")
    return value
