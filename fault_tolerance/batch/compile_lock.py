"""One compilation of the numba kernels at a time per machine: the others wait, then load it.

numba compiles in every process whose cache is cold; processes started together (two
commands, pytest workers, Dask workers on one machine) would each compile the same code for
minutes and write the same cache. A process that finds another compiling (or loading) waits
for it, then finds the cache written and loads it in seconds. The lock is an advisory file
lock (``fcntl.flock``, released by the system when its holder exits, so a killed process
cannot leave it held) in the temporary directory, named by the user and the kernels'
fingerprint; where ``fcntl`` is missing (Windows) there is no lock.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

#: Seconds a process waits for another's compilation before it says so.
WAIT_NOTICE_AFTER = 2.0


def lock_path() -> Path:
    """The lock file of this user and this version of the kernels."""
    from fault_tolerance.batch.numba_cache import fingerprint

    user = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"fault-tolerance-numba-{user}-{fingerprint()[:16]}.lock"


@contextlib.contextmanager
def compile_lock(notice: Callable[[str], None] | None = None) -> Iterator[None]:
    """Hold the machine-wide compilation lock for the block.

    Args:
        notice: told once if another process holds the lock for more than
            :data:`WAIT_NOTICE_AFTER` s (the CLI prints it on stderr).
    """
    try:
        import fcntl
    except ImportError:  # no advisory locks here: every process compiles on its own
        yield
        return
    try:
        handle = open(lock_path(), "a+b")  # noqa: SIM115 (held for the block)
    except OSError:  # an unwritable temporary directory: no lock, as without fcntl
        yield
        return
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            timer = None
            if notice is not None:
                timer = threading.Timer(WAIT_NOTICE_AFTER, notice, args=(
                    "another process is compiling the numba kernel; waiting for it, then "
                    "loading its cache...",))
                timer.daemon = True
                timer.start()
            try:
                fcntl.flock(handle, fcntl.LOCK_EX)
            finally:
                if timer is not None:
                    timer.cancel()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


__all__ = ["WAIT_NOTICE_AFTER", "compile_lock", "lock_path"]
