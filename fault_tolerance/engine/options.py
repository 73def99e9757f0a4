"""Where and how long the chunk tasks of a command run: :class:`EngineOptions`.

map and rank take their engine as one value: in process (the default), a local Dask cluster
of ``workers`` processes or an existing cluster at ``scheduler``, the configurations per
task (``chunk_size``; with the seed it fixes the samples, see
:func:`fault_tolerance.sampling.points.chunk_configurations`), and the run's time budget:
``time_limit`` (no task starts after it) or, without one, ``max_work`` (the estimated CPU
seconds :meth:`EngineOptions.check_work` accepts; :mod:`fault_tolerance.engine.budget`).
:meth:`EngineOptions.run` hands the tasks to :func:`fault_tolerance.engine.chunks.map_chunks`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.deadline import Deadline
from fault_tolerance.core.validate import check_time_limit
from fault_tolerance.engine.budget import check_work, pilot_estimate
from fault_tolerance.engine.chunks import check_workers, map_chunks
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
        workers: run on a local Dask cluster of this many worker processes (1 to 4 per CPU:
            :func:`~fault_tolerance.engine.chunks.max_local_workers`), or None.
        scheduler: the address of an existing Dask scheduler (``tcp://HOST:PORT``), or None.
        chunk_size: configurations per task, 1..:data:`MAX_CHUNK`.
        time_limit: seconds after which no task starts (the run returns the finished
            prefix), or None.
        max_work: the estimated CPU seconds a run without a time limit may take (None:
            :data:`~fault_tolerance.engine.budget.MAX_WORK`).
    """

    workers: int | None = None
    scheduler: str | None = None
    chunk_size: int = CHUNK_SIZE
    time_limit: float | None = None
    max_work: float | None = None

    def __post_init__(self) -> None:
        """Check the values (before any work).

        Raises:
            InputError: both workers and scheduler, workers outside
                1..:func:`~fault_tolerance.engine.chunks.max_local_workers`, a scheduler
                that is not a string, or a chunk size outside [1, :data:`MAX_CHUNK`].
        """
        if self.workers is not None and self.scheduler is not None:
            raise InputError("give either workers (a local cluster) or scheduler, not both")
        check_workers(self.workers)
        if self.scheduler is not None and not isinstance(self.scheduler, str):
            raise InputError(f"scheduler must be an address like tcp://HOST:8786, got "
                             f"{self.scheduler!r}", parameter="scheduler")
        if not _integer(self.chunk_size) or not 1 <= self.chunk_size <= MAX_CHUNK:
            raise InputError(f"chunk_size must be an integer in [1, {MAX_CHUNK}] (a chunk's "
                             f"configurations are held in memory at once), got "
                             f"{self.chunk_size!r}", parameter="chunk_size")
        object.__setattr__(self, "time_limit", check_time_limit(self.time_limit))
        object.__setattr__(self, "max_work", check_time_limit(self.max_work,
                                                              parameter="max_work"))

    @property
    def in_process(self) -> bool:
        """True when the tasks run in this process (no Dask)."""
        return self.workers is None and self.scheduler is None

    @property
    def parallelism(self) -> int:
        """The local workers (1 in process or on a remote cluster of unknown size)."""
        return max(1, int(self.workers or 1))

    def check_work(self, pilot: Callable[[int], Any], count: int, *, unit: str, group: int,
                   parameter: str, what: str, also: str = "") -> None:
        """Refuse ``count`` units of work estimated above ``max_work`` (no time limit only).

        ``pilot(size)`` does ``size`` units of the real work (timed by
        :func:`~fault_tolerance.engine.budget.pilot_cost`; a task's fixed cost is paid once
        per ``group`` units); the other arguments word the refusal
        (:func:`~fault_tolerance.engine.budget.check_work`).

        Raises:
            ProblemTooLarge: the estimate is above the limit.
        """
        if self.time_limit is None:
            check_work(pilot_estimate(pilot, count, unit, group), self.max_work,
                       parameter=parameter, what=what, also=also)

    def run(self, fn: Callable[[int], Any], chunks: Sequence[int] | Iterable[int], *,
            progress: Progress | None = None,
            consume: Callable[[int, Any], None] | None = None,
            merge: Callable[[Any, Any], Any] | None = None, group: int = 1,
            warm: Callable[[], Any] | None = None) -> list[Any]:
        """:func:`~fault_tolerance.engine.chunks.map_chunks` of ``fn`` on this backend.

        The time limit starts here: no chunk starts after it (the finished prefix is what
        ``consume`` got). ``merge``, ``group`` and ``warm`` as for ``map_chunks``.
        """
        return map_chunks(fn, chunks, workers=self.workers, scheduler=self.scheduler,
                          progress=progress, consume=consume,
                          deadline=Deadline.after(self.time_limit), merge=merge, group=group,
                          warm=warm)
