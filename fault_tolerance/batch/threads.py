"""Run many tiny linear-algebra calls (the design and search optimizers) with one BLAS thread.

The design and search optimizers call LAPACK/BLAS on 6 x 6 to 40 x 40 matrices thousands of
times. Multi-threaded BLAS makes each call slower (thread wake-up), much slower on a loaded
machine. :func:`single_threaded_blas` limits every BLAS library loaded by numpy
and scipy to one thread for the duration of a block (``threadpoolctl``), and restores the
previous counts after it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Context manager (or decorator): BLAS uses one thread inside, the previous count after.

    scipy's own BLAS is loaded first: a block that imports scipy.optimize lazily would
    otherwise run its first call multi-threaded (threadpoolctl limits the libraries that
    are loaded when the block starts), and the optimizers' results would depend on what
    the process imported before (a different null space for the same seed).
    """
    import scipy.linalg  # noqa: F401  (loads scipy's BLAS before the libraries are limited)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        yield


__all__ = ["single_threaded_blas"]
