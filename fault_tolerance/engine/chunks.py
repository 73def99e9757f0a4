"""The one execution engine of map, rank and search screening: chunk tasks in or out of process.

A task is a picklable callable ``fn(chunk_index) -> partial`` (a module-level function
bound with :func:`functools.partial` to plain data, such as a robot source spec, so that
each worker builds its mechanism once and keeps it in :func:`cached`). :func:`map_chunks`
returns the partial results in chunk order (or hands them to ``consume`` in chunk order),
so the caller's reduction is done in one fixed order and the result is identical for any
backend and any number of workers.

Backends:

* in process (default): a plain loop, no Dask import.
* ``workers=N``: a ``distributed.LocalCluster`` of N single-threaded worker processes
  bound to 127.0.0.1, without a dashboard, started and closed by the call.
* ``scheduler="tcp://HOST:PORT"``: an existing Dask cluster (``dask scheduler`` and
  ``dask worker``); the workers must be able to import fault_tolerance.

Dask recomputes the tasks of a worker that dies (the LocalCluster's nanny restarts it),
so a lost worker changes nothing in the result.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from fault_tolerance.core.cache import cached as cached  # the per-process cache, re-exported
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import FaultToleranceError, InputError

#: Seconds to wait for the scheduler of ``scheduler=`` to answer.
CONNECT_TIMEOUT = 10.0


class EngineError(FaultToleranceError):
    """The Dask backend could not start, connect or finish (for example, a bad address)."""


def _dask() -> Any:
    try:
        import distributed
    except ImportError as e:  # pragma: no cover - the dev extra installs it
        raise EngineError(
            "the Dask backends need the 'distributed' package: "
            "pip install 'fault-tolerance[distributed]'"
        ) from e
    return distributed


class _Ordered:
    """Hands results to ``consume`` in chunk order as they arrive in completion order."""

    def __init__(self, n: int, consume: Callable[[int, Any], None] | None):
        self.consume = consume
        # With ``consume`` nothing is kept: no list of n slots (n may be billions).
        self.results: list[Any] = [None] * n if consume is None else []
        self.next = 0
        self.pending: dict[int, Any] = {}

    def add(self, pos: int, value: Any) -> None:
        if self.consume is None:
            self.results[pos] = value
            return
        self.pending[pos] = value
        while self.next in self.pending:
            self.consume(self.next, self.pending.pop(self.next))
            self.next += 1


def map_chunks(
    fn: Callable[[int], Any],
    chunks: Sequence[int] | Iterable[int],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    consume: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """Run ``fn`` on every chunk index and return the results in the order of ``chunks``.

    Args:
        fn: picklable ``fn(chunk_index) -> partial result`` (small: a reduction, never
            raw samples).
        chunks: the chunk indices.
        workers: run on a local Dask cluster with this many worker processes (>= 1).
        scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``).
        progress: called as ``progress(done, total, unit="chunks", chunk=chunk_index)``
            when a chunk finishes (in completion order; see
            :mod:`fault_tolerance.engine.progress`).
        consume: if given, called as ``consume(position, result)`` in chunk order (position
            in ``chunks``) as soon as every earlier chunk has been consumed, and the results
            are not kept (bounded memory for long runs); the return value is then ``[]``.

    Returns:
        ``[fn(c) for c in chunks]`` (``[]`` with ``consume``).

    Raises:
        InputError: both ``workers`` and ``scheduler``, or ``workers < 1``.
        EngineError: the cluster could not be started or reached.
    """
    # A range stays lazy: a map of 10^14 samples is 3 x 10^9 chunk indices.
    ids = chunks if isinstance(chunks, range) else list(chunks)
    if workers is not None and scheduler is not None:
        raise InputError("give either workers (a local cluster) or scheduler, not both")
    if workers is not None and (int(workers) != workers or workers < 1):
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    order = _Ordered(len(ids), consume)
    report = check_progress(progress)
    total = len(ids)

    done = 0

    def finished(pos: int, result: Any) -> None:
        nonlocal done
        done += 1
        report(done, total, unit="chunks", chunk=ids[pos])
        order.add(pos, result)

    if workers is None and scheduler is None:
        for pos, c in enumerate(ids):
            finished(pos, fn(c))
    else:
        _run_dask(fn, ids, finished, workers=workers, scheduler=scheduler)
    return order.results if consume is None else []


def local_cluster(workers: int) -> Any:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes.

    Everything listens on 127.0.0.1 only: the scheduler, the workers and the scheduler's
    plain HTTP routes (health, metrics; a free port, not :8787); no dashboard.

    The workers are spawned without Dask's default ``MALLOC_TRIM_THRESHOLD_=65536``: with
    it glibc never raises its mmap threshold, every large numpy temporary is a fresh mmap,
    and a map chunk costs twice the CPU (page faults). BLAS stays single-threaded, and the
    workers' statistical profiler (a thread sampling every 10 ms) is off.

    Raises:
        EngineError: the cluster did not start.
    """
    distributed = _dask()
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env,
                              "distributed.worker.profile.enabled": False}):
            return _start_local_cluster(distributed, workers)
    except Exception as e:
        raise EngineError(f"could not start a local Dask cluster: {e}") from e


def _start_local_cluster(distributed: Any, workers: int) -> Any:
    """The LocalCluster of :func:`local_cluster` (the nanny reads its environment here)."""
    return distributed.LocalCluster(
        n_workers=int(workers),
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        silence_logs=logging.CRITICAL,
    )


#: Tasks in flight on a Dask cluster at once (more are submitted as these complete), so
#: the scheduler and this process hold a bounded number of futures for any chunk count.
WINDOW = 512


def _run_dask(
    fn: Callable[[int], Any],
    ids: Sequence[int],
    finished: Callable[[int, Any], None],
    *,
    workers: int | None,
    scheduler: str | None,
) -> None:
    """Submit one task per chunk index; ``finished(position, result)`` as they complete."""
    distributed = _dask()
    cluster = None
    try:
        if workers is not None:
            cluster = local_cluster(int(workers))
            address = cluster
        else:
            address = scheduler
        try:
            client = distributed.Client(address, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError, ValueError) as e:
            raise EngineError(
                f"could not connect to the Dask scheduler at {scheduler!r}: {e}; "
                "start one with 'dask scheduler' and 'dask worker ADDRESS'"
            ) from e
        with client:
            todo = iter(enumerate(ids))
            position: dict[Any, int] = {}
            done = distributed.as_completed([], with_results=True)

            def submit(k: int) -> None:
                for pos, c in itertools.islice(todo, k):
                    future = client.submit(fn, c, pure=False)
                    position[future.key] = pos
                    done.add(future)

            submit(WINDOW)
            for future, result in done:
                pos = position.pop(future.key)
                future.release()
                finished(pos, result)
                submit(1)
    finally:
        if cluster is not None:
            cluster.close()
