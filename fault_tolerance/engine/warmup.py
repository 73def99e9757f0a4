"""Dask workers that warm up once: a worker plugin run as each worker starts.

A map's first task on a fresh worker used to pay the worker's start-up: loading the
mechanism and, for the compiled kernel, numba's import and its cached machine code
(0.4-1.3 s per process). :class:`Warmup` does that work in the plugin's ``setup``, as the
worker joins (also a worker restarted by its nanny), so that every task is steady-state
work; the tasks then find the mechanism in the per-process cache
(:func:`fault_tolerance.core.cache.cached`) and the kernel loaded. Imports distributed:
only the Dask backend imports this module.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from distributed.diagnostics.plugin import WorkerPlugin


class Warmup(WorkerPlugin):
    """Run ``warm()`` once on every worker as it starts (a picklable callable of plain data)."""

    name = "fault-tolerance-warmup"

    def __init__(self, warm: Callable[[], Any]):
        self.warm = warm

    def setup(self, worker: Any) -> None:
        """Called by the worker when it starts (or when the plugin is registered)."""
        self.warm()


def register(client: Any, warm: Callable[[], Any] | None) -> None:
    """Register :class:`Warmup` of ``warm`` on the client's cluster (nothing when None)."""
    if warm is not None:
        client.register_plugin(Warmup(warm), name=Warmup.name)


__all__ = ["Warmup", "register"]
