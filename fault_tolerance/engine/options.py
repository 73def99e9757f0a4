"""Where the chunk tasks of a command run: :class:`EngineOptions` (workers, scheduler, chunk).

map and rank take their engine as one value: in process (the default), a local Dask cluster
of ``workers`` processes or an existing cluster at ``scheduler``, and the configurations per
task (``chunk_size``; with the seed it fixes the samples, see
:func:`fault_tolerance.sampling.points.chunk_configurations`). :meth:`EngineOptions.run` hands
the tasks to :func:`fault_tolerance.engine.chunks.map_chunks`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.engine.chunks import map_chunks
from fault_tolerance.engine.progress import Progress
from fault_tolerance.errors import InputError
from fault_tolerance.sampling.points import CHUNK_SIZE

__all__ = ["MAX_CHUNK", "EngineOptions"]

#: Largest chunk: its configurations, tips and per-sample results are in memory at once.
MAX_CHUNK = 2**20


def _integer(value: Any) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


@dataclass(frozen=True)
class EngineOptions:
    """The backend and the task size of a chunked run.

    Attributes:
        workers: run on a local Dask cluster of this many worker processes (>= 1), or None.
        scheduler: the address of an existing Dask scheduler (``tcp://HOST:PORT``), or None.
        chunk_size: configurations per task, 1..:data:`MAX_CHUNK`.
    """

    workers: int | None = None
    scheduler: str | None = None
    chunk_size: int = CHUNK_SIZE

    def __post_init__(self) -> None:
        """Check the values (before any work).

        Raises:
            InputError: both workers and scheduler, workers < 1, a scheduler that is not a
                string, or a chunk size outside [1, :data:`MAX_CHUNK`].
        """
        if self.workers is not None and self.scheduler is not None:
            raise InputError("give either workers (a local cluster) or scheduler, not both")
        if self.workers is not None and (not _integer(self.workers) or self.workers < 1):
            raise InputError(f"workers must be an integer >= 1, got {self.workers!r}",
                             parameter="workers")
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise InputError(f"scheduler must be an address like tcp://HOST:8786, got "
                             f"{self.scheduler!r}", parameter="scheduler")
        if not _integer(self.chunk_size) or not 1 <= self.chunk_size <= MAX_CHUNK:
            raise InputError(f"chunk_size must be an integer in [1, {MAX_CHUNK}] (a chunk's "
                             f"configurations are held in memory at once), got "
                             f"{self.chunk_size!r}", parameter="chunk_size")

    @property
    def in_process(self) -> bool:
        """True when the tasks run in this process (no Dask)."""
        return self.workers is None and self.scheduler is None

    @property
    def parallelism(self) -> int:
        """The local workers (1 in process or on a remote cluster of unknown size)."""
        return max(1, int(self.workers or 1))

    def run(self, fn: Callable[[int], Any], chunks: Sequence[int] | Iterable[int], *,
            progress: Progress | None = None,
            consume: Callable[[int, Any], None] | None = None) -> list[Any]:
        """:func:`~fault_tolerance.engine.chunks.map_chunks` of ``fn`` on this backend."""
        return map_chunks(fn, chunks, workers=self.workers, scheduler=self.scheduler,
                          progress=progress, consume=consume)
