"""The one execution engine of map, rank and search screening: chunk tasks in or out of process.

A task is a picklable callable ``fn(chunk_index) -> partial`` (a module-level function
bound with :func:`functools.partial` to plain data, such as a robot source spec, so that
each worker builds its mechanism once and caches it). :func:`map_chunks` returns the
partial results in chunk order, so that the caller's reduction is done in one fixed
order and the result is identical for any backend and any number of workers.

This module is the contract; the Dask backends (``workers=`` for a
``distributed.LocalCluster``, ``scheduler=`` for an existing cluster) are filled in by
the map issue.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .errors import InputError


def map_chunks(
    fn: Callable[[int], Any],
    chunks: Sequence[int] | Iterable[int],
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """Run ``fn`` on every chunk index and return the results in the order of ``chunks``.

    Args:
        fn: picklable ``fn(chunk_index) -> partial result`` (small: a reduction, never
            raw samples).
        chunks: the chunk indices.
        workers: run on a local Dask cluster with this many worker processes.
        scheduler: address of an existing Dask scheduler (``tcp://HOST:PORT``).
        progress: called as ``progress(chunk_index, result)`` when a chunk finishes
            (in completion order).

    Returns:
        ``[fn(c) for c in chunks]``.
    """
    ids = list(chunks)
    if workers is not None or scheduler is not None:
        raise InputError("the Dask backends are not built yet (see the map issue)")
    out = []
    for c in ids:
        res = fn(c)
        if progress is not None:
            progress(c, res)
        out.append(res)
    return out
