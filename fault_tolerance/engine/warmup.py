"""Dask workers that warm up once: a worker plugin run as each worker starts.

A map's first task on a fresh worker used to pay the worker's start-up: loading the
mechanism and, for the compiled kernel, numba's import and its cached machine code
(0.4-1.3 s per process). :class:`Warmup` does that work in the plugin's ``setup``, as the
worker joins (also a worker restarted by its nanny), so that every task is steady-state
work; the tasks then find the mechanism in the per-process cache
(:func:`fault_tolerance.core.cache.cached`) and the kernel loaded. Imports distributed:
only the Dask backend imports this module.

The plugin lives as long as the run (:func:`registered`): it is registered under a name of
its own (two runs on one cluster keep theirs apart) and unregistered when the run ends, also
when it fails, so that a shared cluster keeps nothing of a finished run (a worker joining
later would run the old run's ``warm()``, or fail to start where the package is missing).
"""

from __future__ import annotations

import contextlib
import uuid
from collections.abc import Callable, Iterator
from typing import Any

from distributed.comm.core import CommClosedError
from distributed.diagnostics.plugin import WorkerPlugin

from fault_tolerance.engine.cluster import EngineError, worker_import_error


class Warmup(WorkerPlugin):
    """Run ``warm()`` once on every worker as it starts (a picklable callable of plain data)."""

    name = "fault-tolerance-warmup"

    def __init__(self, warm: Callable[[], Any]):
        self.warm = warm

    def setup(self, worker: Any) -> None:
        """Called by the worker when it starts (or when the plugin is registered)."""
        self.warm()


@contextlib.contextmanager
def registered(client: Any, warm: Callable[[], Any] | None, address: str,
               unregister: bool = True) -> Iterator[None]:
    """:class:`Warmup` of ``warm`` registered on the client's cluster for the block.

    Nothing when ``warm`` is None. With ``unregister`` (a cluster that outlives the run),
    the plugin is unregistered at the end of the block (whatever ends it) while the client
    is still connected; a local cluster closed after the run needs no unregistering.

    Raises:
        WorkerImportError: a worker could not unpickle the plugin (no fault_tolerance).
        EngineError: ``warm()`` failed on a worker (its error in the message).
    """
    if warm is None:
        yield
        return
    name = f"{Warmup.name}-{uuid.uuid4().hex}"
    try:
        _register(client, Warmup(warm), name, address)
        yield
    finally:
        if unregister and client.status == "running":  # kept even when a worker failed
            with contextlib.suppress(Exception):  # a worker that never added it says so
                client.unregister_worker_plugin(name)


#: Broadcasts of the plugin tried when a worker's connection fails during one.
REGISTER_TRIES = 3


def _register(client: Any, plugin: Warmup, name: str, address: str) -> None:
    """Register ``plugin`` on every worker; a worker lost during the broadcast is not an error.

    A worker whose connection fails while the scheduler broadcasts the plugin
    (distributed's ``CommClosedError``, or a timeout: a worker that was just killed and not
    yet removed) fails the whole broadcast. The scheduler has recorded the plugin before
    it broadcasts, so every worker that joins later runs it; the broadcast is repeated (a
    worker that already ran ``setup`` runs it again: ``warm()`` is cached) up to
    :data:`REGISTER_TRIES` times, and after that the run goes on: warming up saves time,
    it is not needed for results, and the run recomputes a lost worker's tasks
    (:func:`fault_tolerance.engine.cluster.check_imports` reads a lost worker the same way).
    Any other error, an ``OSError`` such as a robot file missing on a worker included, is
    the plugin's own failure.
    """
    for _ in range(REGISTER_TRIES):
        try:
            client.register_plugin(plugin, name=name)
            return
        except (CommClosedError, TimeoutError):  # a worker's connection failed: lost
            continue
        except Exception as e:  # distributed re-raises the worker's error as a bare Exception
            raise _warm_up_failed(address, e) from e


def _warm_up_failed(address: str, error: Exception) -> EngineError:
    """The error of a warm-up plugin a worker could not load or run."""
    text = str(error) or type(error).__name__
    if "fault_tolerance" in text and ("ModuleNotFoundError" in text or "ImportError" in text
                                      or isinstance(error, ImportError)):
        return worker_import_error(address, text)
    return EngineError(f"the Dask workers at {address} could not warm up (load the "
                       f"mechanism, the kernel) before the run: {text}")


__all__ = ["Warmup", "registered"]
