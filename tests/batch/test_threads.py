"""batch/threads.py: single_threaded_blas limits every loaded BLAS to one thread, then restores."""

from __future__ import annotations

import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from fault_tolerance.batch.threads import single_threaded_blas


def _blas_threads() -> list[int]:
    """The thread count of every BLAS library threadpoolctl finds in this process."""
    return [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]


def test_one_blas_thread_inside_the_block_and_the_previous_count_after():
    import scipy.linalg  # noqa: F401  (scipy's BLAS as well as numpy's)

    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        if not before or max(before) < 2:
            pytest.skip(f"no BLAS library here can run 2 threads ({before})")
        with single_threaded_blas():
            assert _blas_threads() == [1] * len(before)
        assert _blas_threads() == before


def test_as_a_decorator_and_after_an_exception():
    @single_threaded_blas()
    def counts() -> list[int]:
        return _blas_threads()

    with threadpool_limits(limits=2, user_api="blas"):
        before = _blas_threads()
        assert set(counts()) == {1}
        with pytest.raises(ZeroDivisionError), single_threaded_blas():
            1 / 0  # noqa: B018
        assert _blas_threads() == before
