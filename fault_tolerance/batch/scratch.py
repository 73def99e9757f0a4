"""Per-thread reusable work arrays for the batch kernel's per-block temporaries."""

from __future__ import annotations

import math
import threading

import numpy as np

#: Members per block of the batch kernel (:mod:`fault_tolerance.batch.kernel`): the
#: per-block cost of ~200 numpy calls is amortized, and the (m, n, B) temporaries of a
#: block still fit in a 2 MB L2 cache (the block sizes compared: benchmarks/README.md).
BLOCK = 4096
#: Largest work array :func:`scratch` keeps (floats): an (m, n, B) block up to m n = 96.
SCRATCH_MAX = BLOCK * 96

_SCRATCH = threading.local()


def scratch(name: str, shape: tuple[int, ...]) -> np.ndarray:
    """A float64 work array of ``shape`` (contents undefined), one buffer per name and thread.

    The kernel's per-block temporaries are 0.1-1 MB each. Allocated afresh for every
    block, glibc unmaps them and faults their pages in again each time (system time:
    benchmarks/README.md), and they arrive cold in the cache; reused, they do neither.
    Only for temporaries that never leave the kernel: the next call in the same thread
    with the same name overwrites the array. Arrays larger than :data:`SCRATCH_MAX`
    floats are not kept.
    """
    size = math.prod(shape)
    if size > SCRATCH_MAX:
        return np.empty(shape)
    buf = getattr(_SCRATCH, name, None)
    if buf is None or buf.size < size:
        buf = np.empty(size)
        setattr(_SCRATCH, name, buf)
    return buf[:size].reshape(shape)
