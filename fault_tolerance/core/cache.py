"""A per-process cache of built values (the mechanism a worker loads once for its tasks)."""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

__all__ = ["cached"]

_CACHE: dict[Hashable, Any] = {}


def cached(key: Hashable, build: Callable[[], Any]) -> Any:
    """The value of ``build()`` computed once per process for ``key`` (a worker-side cache).

    Tasks call this (through :meth:`fault_tolerance.robot.spec.RobotSpec.cached`) to load
    their mechanism once per worker process: the key is the picklable robot spec.
    """
    try:
        return _CACHE[key]
    except KeyError:
        value = _CACHE[key] = build()
        return value
