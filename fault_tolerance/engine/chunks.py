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
so a lost worker changes nothing in the result. Every wait on a cluster is bounded
(:mod:`fault_tolerance.engine.cluster`): an address that is not a Dask scheduler, a
scheduler that goes away and a scheduler left without workers are errors with a sentence,
never a wait without end. Every task runs with one BLAS thread, in process as in a worker,
so that no result depends on the number of BLAS threads.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import os
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.batch.threads import single_threaded_blas
from fault_tolerance.core.cache import cached as cached  # the per-process cache, re-exported
from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.invariant import present
from fault_tolerance.engine import cluster as _cluster
from fault_tolerance.engine.cluster import EngineError
from fault_tolerance.engine.progress import Progress, check_progress
from fault_tolerance.errors import InputError

#: Seconds to wait for the scheduler of ``scheduler=`` to answer (and for a lost
#: connection to come back before the run fails).
CONNECT_TIMEOUT = 10.0


def _dask() -> Any:
    try:
        import distributed
    except ImportError as e:  # pragma: no cover - the dev extra installs it
        raise EngineError(
            "the Dask backends need the 'distributed' package: "
            "pip install 'fault-tolerance[distributed]'"
        ) from e
    return distributed


def max_local_workers() -> int:
    """The most worker processes of a local cluster: 4 per CPU of this machine.

    Each is a process of its own (~100 MB and a second of start-up); far more than the CPUs
    only share them, and ``--workers 100000`` (a typo) spent minutes building nannies
    without a word. A real cluster is started with ``dask worker`` (``scheduler=``).
    """
    return 4 * (os.cpu_count() or 1)


def check_workers(workers: Any) -> None:
    """Check a local cluster's worker count (None: no local cluster).

    Raises:
        InputError: not an integer in 1..:func:`max_local_workers`.
    """
    if workers is None:
        return
    integer = isinstance(workers, (int, np.integer)) and not isinstance(workers, (bool,
                                                                                  np.bool_))
    if not integer or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}",
                         parameter="workers")
    most = max_local_workers()
    if workers > most:
        raise InputError(
            f"workers must be at most {most} (4 per CPU of this machine: a local cluster "
            f"starts one process per worker), got {workers}; for a larger cluster start "
            "'dask scheduler' and 'dask worker ADDRESS' on each host, and give "
            "scheduler=ADDRESS", parameter="workers")


def single_threaded(fn: Callable[[int], Any], chunk: int) -> Any:
    """``fn(chunk)`` with one BLAS thread (a task on a worker; picklable with partial)."""
    with single_threaded_blas():
        return fn(chunk)


class _Ordered:
    """Hands results to ``consume`` in chunk order as they arrive in completion order."""

    def __init__(self, n: int, consume: Callable[[int, Any], None] | None):
        self.consume = consume
        # With ``consume`` nothing is kept: no list of n slots (n may be billions).
        self.results: list[Any] = [None] * n if consume is None else []
        self.next = 0
        self.pending: dict[int, Any] = {}

    def add(self, pos: int, value: Any) -> None:
        self.pending[pos] = value
        while self.next in self.pending:
            value = self.pending.pop(self.next)
            if self.consume is None:
                self.results[self.next] = value
            else:
                self.consume(self.next, value)
            self.next += 1


def map_chunks(
    fn: Callable[[int], Any],
    chunks: Sequence[int] | Iterable[int],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Progress | None = None,
    consume: Callable[[int, Any], None] | None = None,
    deadline: Deadline | None = None,
    merge: Callable[[Any, Any], Any] | None = None,
    group: int = 1,
    warm: Callable[[], Any] | None = None,
) -> list[Any]:
    """Run ``fn`` on every chunk index and return the results in the order of ``chunks``.

    Args:
        fn: picklable ``fn(chunk_index) -> partial result`` (small: a reduction, never
            raw samples); it runs with one BLAS thread.
        chunks: the chunk indices.
        workers: run on a local Dask cluster with this many worker processes (>= 1).
        scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``).
        progress: called as ``progress(done, total, unit="chunks", chunk=chunk_index)``
            when a chunk finishes (in completion order; see
            :mod:`fault_tolerance.engine.progress`).
        consume: if given, called as ``consume(position, result)`` in chunk order (position
            in ``chunks``) as soon as every earlier chunk has been consumed, and the results
            are not kept (bounded memory for long runs); the return value is then ``[]``.
        deadline: stop taking new chunks once it has passed; the chunks consumed (or
            returned) are then the longest finished prefix of ``chunks``.
        merge: with ``group`` > 1, ``merge(a, b)`` of two partials: each task runs ``group``
            consecutive chunks and returns their partials merged left to right, on the
            worker (:func:`grouped`), and the results (and ``consume``'s positions) are per
            group. The grouping is the same on every backend, so the merged result is too.
        group: chunks per task (with ``merge``).
        warm: a picklable ``warm()`` every Dask worker runs once as it starts (loading the
            mechanism, the compiled kernel: :mod:`fault_tolerance.engine.warmup`).

    Returns:
        ``[fn(c) for c in chunks]`` (``[]`` with ``consume``; the finished prefix when the
        deadline stopped the run).

    Raises:
        InputError: both ``workers`` and ``scheduler``, or ``workers`` outside
            1..:func:`max_local_workers`.
        EngineError: the cluster could not be started or reached, or was lost.
    """
    # A range stays lazy: a map of 10^14 samples is 3 x 10^9 chunk indices.
    ids: Any = chunks if isinstance(chunks, range) else list(chunks)
    chunk_of = None  # with groups: the chunk indices (ids are then the groups)
    if merge is not None and int(group) > 1:
        fn, ids, chunk_of = functools.partial(grouped, fn, merge), _groups(ids, int(group)), ids
    if workers is not None and scheduler is not None:
        raise InputError("give either workers (a local cluster) or scheduler, not both")
    check_workers(workers)
    order = _Ordered(len(ids), consume)
    report = check_progress(progress)
    total = len(ids)
    deadline = deadline or Deadline.after(None)

    done = 0

    def finished(pos: int, result: Any) -> None:
        nonlocal done
        for c in (ids[pos] if chunk_of is not None else (ids[pos],)):
            done += 1
            report(done, len(chunk_of) if chunk_of is not None else total, unit="chunks",
                   chunk=c)
        order.add(pos, result)

    if workers is None and scheduler is None:
        with single_threaded_blas():
            for pos, c in enumerate(ids):
                if deadline.passed():
                    break
                finished(pos, fn(c))
    else:
        _run_dask(functools.partial(single_threaded, fn), ids, finished, workers=workers,
                  scheduler=scheduler, deadline=deadline, warm=warm)
    return order.results[: order.next] if consume is None else []


def grouped(fn: Callable[[int], Any], merge: Callable[[Any, Any], Any],
            chunks: Sequence[int]) -> Any:
    """The partials of ``chunks`` merged left to right (one task of a grouped run)."""
    out = None
    for c in chunks:
        part = fn(c)
        out = part if out is None else merge(out, part)
    return out


def _groups(ids: Sequence[int], g: int) -> Sequence[Sequence[int]] | _RangeGroups:
    """Consecutive groups of ``g`` chunk indices (lazy for a range)."""
    if isinstance(ids, range):
        return _RangeGroups(ids, g)
    return [ids[i : i + g] for i in range(0, len(ids), g)]


class _RangeGroups:
    """The groups of a range, computed on demand (a map may have billions of chunks)."""

    def __init__(self, ids: range, g: int):
        self.ids, self.g = ids, g

    def __len__(self) -> int:
        return -(-len(self.ids) // self.g)

    def __getitem__(self, k: int) -> range:
        if not 0 <= k < len(self):
            raise IndexError(k)
        return self.ids[k * self.g : (k + 1) * self.g]

    def __iter__(self) -> Iterator[range]:
        return (self[k] for k in range(len(self)))


def local_cluster(workers: int) -> Any:
    """A ``distributed.LocalCluster`` of ``workers`` single-threaded worker processes.

    Everything listens on 127.0.0.1 only: the scheduler, the workers and the scheduler's
    plain HTTP routes (health, metrics; a free port, not :8787); no dashboard.

    The workers are spawned without Dask's default ``MALLOC_TRIM_THRESHOLD_=65536``: with
    it glibc never raises its mmap threshold, every large numpy temporary is a fresh mmap,
    and a map chunk costs twice the CPU (page faults). BLAS stays single-threaded, and the
    workers' statistical profiler (a thread sampling every 10 ms) is off.

    An interrupt (Ctrl-C, SIGTERM) while the cluster starts closes what was started.

    Raises:
        EngineError: the cluster did not start.
    """
    distributed = _dask()
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env,
                              "distributed.worker.profile.enabled": False}), \
                _abandon_on_interrupt(distributed):
            return _start_local_cluster(distributed, workers)
    except Exception as e:
        raise EngineError(f"could not start a local Dask cluster: {e}{_main_guard_hint()}") from e


def _main_guard_hint() -> str:
    """The usual cause in a script: its work is not under ``if __name__ == "__main__":``.

    Dask's worker processes start by importing the main module again; a script that calls
    ``ft.rank(..., workers=2)`` at its top level starts a cluster in each of them, and the
    nannies fail (stop 37's audit). Empty outside a script (a notebook, the CLI).
    """
    import sys

    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if path is None or "fault_tolerance" in str(path) or getattr(main, "__spec__", None):
        return ""
    return (f"; if {Path(path).name} calls this at its top level, put the calls under "
            "'if __name__ == \"__main__\":' (the worker processes import the main module "
            "again)")


@contextlib.contextmanager
def _abandon_on_interrupt(distributed: Any) -> Iterator[None]:
    """Close (or at least forget) the clusters a block started when it is interrupted.

    A LocalCluster interrupted in its constructor is not returned, but distributed keeps it
    and closes it at exit, where its half-started workers failed an assertion
    (``AssertionError: Status.init``) after the interrupt's own message.
    """
    instances = distributed.deploy.spec.SpecCluster._instances
    before = set(instances)
    try:
        yield
    except BaseException:
        for started in set(instances) - before:
            with contextlib.suppress(BaseException):
                started.close(timeout=2)
            instances.discard(started)
        raise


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


def _connect(distributed: Any, workers: int | None, scheduler: str | None) -> tuple[Any, Any]:
    """(cluster or None, client): a new local cluster, or the checked address of one."""
    if workers is not None:
        cluster = local_cluster(int(workers))
        return cluster, distributed.Client(cluster, timeout=CONNECT_TIMEOUT)
    scheduler = present(scheduler, "the engine options name workers or a scheduler")
    security = _cluster.check_address(scheduler)
    _cluster.probe(scheduler, security)
    try:
        return None, distributed.Client(scheduler, timeout=CONNECT_TIMEOUT, security=security)
    except (OSError, TimeoutError, ValueError) as e:
        raise _cluster.cannot_connect(
            scheduler, f"{e}; start one with 'dask scheduler' and 'dask worker ADDRESS'"
        ) from e


#: Loggers kept off stderr while a Dask run lasts: the client's own lines (a lost
#: scheduler, reconnects), and asyncio's and tornado's "Future exception was never
#: retrieved" tracebacks of the comms a stop (Ctrl-C, SIGTERM) closes mid-message (stop
#: 37's audit: 30 lines before "error: terminated by SIGTERM").
QUIET_LOGGERS = ("distributed", "asyncio", "tornado")


@contextlib.contextmanager
def _quiet_client() -> Iterator[None]:
    """The :data:`QUIET_LOGGERS` at CRITICAL for the block (their levels restored after)."""
    logs = [logging.getLogger(name) for name in QUIET_LOGGERS]
    levels = [log.level for log in logs]
    for log in logs:
        log.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for log, level in zip(logs, levels):
            log.setLevel(level)


def _run_dask(
    fn: Callable[[int], Any],
    ids: Sequence[int],
    finished: Callable[[int, Any], None],
    *,
    workers: int | None,
    scheduler: str | None,
    deadline: Deadline,
    warm: Callable[[], Any] | None = None,
) -> None:
    """Submit one task per chunk index; ``finished(position, result)`` as they complete."""
    distributed = _dask()
    cluster = None
    with _quiet_client():
        try:
            cluster, client = _connect(distributed, workers, scheduler)
            address = scheduler or client.scheduler.address
            with client:
                watch = _cluster.Watch(client, address)
                watch.ready(deadline.passed)  # a worker that imports the package, first
                with _warmed(client, warm, address, unregister=cluster is None):
                    _collect(distributed, client, fn, ids, finished, watch, deadline)
        finally:
            if cluster is not None:
                cluster.close()


def _warmed(client: Any, warm: Callable[[], Any] | None, address: str,
            unregister: bool) -> contextlib.AbstractContextManager[None]:
    """The warm-up plugin registered for the run (:mod:`fault_tolerance.engine.warmup`).

    ``unregister``: remove it when the run ends (an external cluster, which outlives it).
    """
    if warm is None:
        return contextlib.nullcontext()
    from fault_tolerance.engine.warmup import registered

    return registered(client, warm, address, unregister)


def _collect(distributed: Any, client: Any, fn: Callable[[int], Any], ids: Sequence[int],
             finished: Callable[[int, Any], None], watch: Any, deadline: Deadline) -> None:
    """Keep :data:`WINDOW` tasks in flight and hand over their results as they complete."""
    todo = iter(enumerate(ids))
    position: dict[Any, int] = {}
    done = distributed.as_completed([], with_results=True, raise_errors=False)

    def submit(k: int) -> None:
        for pos, c in itertools.islice(todo, k):
            future = client.submit(fn, c, pure=False)
            position[future.key] = pos
            done.add(future)

    submit(WINDOW)
    while position and not deadline.passed():
        if not done.has_ready():
            watch.check()
            _wait(done, _cluster.POLL)
            continue
        future, result = next(done)
        pos = position.pop(future.key)
        _raise_failed(future, result, watch)
        future.release()
        finished(pos, result)
        submit(1)
    if position:  # the deadline: the tasks in flight are not needed
        with contextlib.suppress(Exception):
            client.cancel(list(done.futures))


def _wait(done: Any, seconds: float) -> None:
    """Wait up to ``seconds`` for a result of ``done`` (an ``as_completed``)."""
    condition = getattr(done, "thread_condition", None)
    if condition is None:  # pragma: no cover - other distributed versions
        time.sleep(min(seconds, 0.01))
        return
    with condition:
        if not done.has_ready():
            condition.wait(timeout=seconds)


def _raise_failed(future: Any, result: Any, watch: Any) -> None:
    """Raise the task's own exception, or an EngineError for a cancelled or lost task."""
    if future.status == "finished":
        return
    if future.status == "error":
        _typ, exc, tb = result
        if type(exc).__name__ == "KilledWorker":
            raise EngineError(
                "the Dask workers running one of the tasks died, several times in a row "
                "(killed, or out of memory); the run was stopped") from exc
        raise exc.with_traceback(tb)
    raise _cluster.lost_scheduler(watch.address)


__all__ = [
    "CONNECT_TIMEOUT",
    "WINDOW",
    "EngineError",
    "cached",
    "check_workers",
    "grouped",
    "local_cluster",
    "map_chunks",
    "max_local_workers",
    "single_threaded",
]
