"""Which batch kernel runs, and the fused compiled kernel behind the numpy kernel's contract.

Two kernels compute the :class:`~fault_tolerance.batch.kernel.WorstCase` of a batch:

- ``"numpy"``: :mod:`fault_tolerance.batch.kernel`, the reference (and the fallback);
- ``"numba"``: the fused kernel of :mod:`fault_tolerance.batch.numba_kernel` (and, for a
  serial chain, :mod:`fault_tolerance.batch.numba_chain`: configurations -> Jacobians ->
  factor -> rho -> worst case, sigma_min and w in one compiled pass, threaded over blocks),
  from the optional ``numba`` extra (``pip install 'fault-tolerance[numba]'``).

The compiled kernel decides only the members the numpy kernel decides in its plain path;
the others (a row norm outside (TINY_ROW, HUGE_ROW), the rank test's band, singular
members, sigma_min not certified after the last squaring) are handed to the numpy
kernel, so both give the same contract and agree to rounding (tests/batch/test_compiled.py:
rho to 1e-12, sigma_min and w to 1e-11 relative on 10^5 configurations).

The switch: :func:`set_kernel` or the environment variable ``FAULT_TOLERANCE_KERNEL``
(``auto``, ``numba``, ``numpy``). ``auto`` (the default) runs the compiled kernel for
batches of at least :data:`COMPILED_MIN_BATCH` configurations when numba can be
imported, and the numpy kernel otherwise: the choice depends on the batch alone, never on
what the process did before, so a map or a rank gives the same bits in process and on
any worker. numba is imported on first use; its machine code is cached on disk
(compiled once per installation, see :func:`prepare`).
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import WorstCase, level_bounds, worst_case_batch_last
from fault_tolerance.core.subsets import subsets
from fault_tolerance.errors import InputError

#: The kernels the switch accepts.
KERNELS = ("auto", "numba", "numpy")
#: The environment variable read when no kernel was set with :func:`set_kernel`.
ENV = "FAULT_TOLERANCE_KERNEL"
#: ``auto`` runs the compiled kernel from this batch size on. Smaller batches are a few
#: milliseconds in numpy, less than numba's import and cache load (~0.25 s once per
#: process), which a 10^4-sample map or one analyze should not pay.
COMPILED_MIN_BATCH = 16_384
#: Largest failure level of the compiled kernel (its minors are the closed forms of f <= 3);
#: larger K go to the numpy kernel.
COMPILED_MAX_LEVEL = 3
#: Largest task dimension m of the compiled kernel (its m x m matrices are padded to it).
COMPILED_MAX_ROWS = 6
#: Configurations per call of the compiled kernel (its memory is O(chunk (n + K)), so a
#: larger chunk than the numpy kernel's costs little; measured on 10^5 Panda
#: configurations: 500 ns per configuration at 4,096 per call, 400 at 65,536).
COMPILED_CHUNK = 65_536
#: Seconds after which a load says that it is compiling (:func:`prepare`): a warm load (numba's
#: import and the cached code) takes 0.4-2 s on the loaded two-core machine, a compilation
#: 40-160 s.
NOTICE_AFTER = 5.0

_STATE: dict[str, Any] = {"kernel": None, "notice": None, "modules": None}
_LOCK = threading.Lock()


@functools.cache
def available() -> bool:
    """True when numba can be imported (the ``numba`` extra is installed).

    Asked once per process: the search of the import path costs ~30 us, and the engine and
    every kernel call ask (about six times per self-motion target).
    """
    import importlib.util

    return importlib.util.find_spec("numba") is not None


def kernel_setting() -> str:
    """The kernel in force: set by :func:`set_kernel`, else ``FAULT_TOLERANCE_KERNEL``, else auto.

    Raises:
        InputError: the environment names no kernel of :data:`KERNELS`.
    """
    name = _STATE["kernel"] or os.environ.get(ENV, "auto").strip().lower() or "auto"
    if name not in KERNELS:
        raise InputError(f"{ENV}={name!r} is not a kernel; valid: {', '.join(KERNELS)}",
                         parameter="kernel")
    return name


def set_kernel(name: str | None) -> None:
    """Select the batch kernel for this process (``None``: back to the environment's).

    Raises:
        InputError: an unknown name, or ``"numba"`` without numba installed.
    """
    if name is not None and name not in KERNELS:
        raise InputError(f"unknown kernel {name!r}; valid: {', '.join(KERNELS)}",
                         parameter="kernel")
    if name == "numba" and not available():
        raise InputError("the numba kernel needs numba: pip install 'fault-tolerance[numba]'",
                         parameter="kernel")
    _STATE["kernel"] = name


@contextlib.contextmanager
def use_kernel(name: str) -> Iterator[None]:
    """Context manager: :func:`set_kernel` ``name`` inside, the previous setting after."""
    before = _STATE["kernel"]
    set_kernel(name)
    try:
        yield
    finally:
        _STATE["kernel"] = before


def compiled_for(batch: int, max_failures: int, m: int, exclude: Sequence[int] = ()) -> bool:
    """True when a batch of ``batch`` (m, n) Jacobians at K = ``max_failures`` runs compiled.

    The compiled kernel takes K <= :data:`COMPILED_MAX_LEVEL`, m <= :data:`COMPILED_MAX_ROWS`
    and no excluded columns (joints that cannot fail: ``exclude``), which it has no way to
    leave out of the failed sets.
    """
    if max_failures > COMPILED_MAX_LEVEL or m > COMPILED_MAX_ROWS or len(exclude):
        return False
    name = kernel_setting()
    if name == "numpy":
        return False
    if name == "numba":
        if not available():
            raise InputError(f"{ENV}=numba needs numba: pip install 'fault-tolerance[numba]'",
                             parameter="kernel")
        return True
    return batch >= COMPILED_MIN_BATCH and available()


def engine_compiled() -> bool:
    """True when the manifold engine's inner loops run compiled (:func:`trace_kernels`).

    ``numba``: always; ``numpy``: never; ``auto``: when numba can be imported (the engine's
    calls are small and many: no batch size makes the numpy path the cheaper one).
    """
    name = kernel_setting()
    if name == "numba" and not available():
        raise InputError(f"{ENV}=numba needs numba: pip install 'fault-tolerance[numba]'",
                         parameter="kernel")
    return name == "numba" or (name == "auto" and available())


def trace_kernels() -> tuple[Any, Any]:
    """The compiled modules of the manifold engine (numba_trace, numba_curve), loaded once.

    Their first use compiles them (once per installation; the notice of
    :func:`set_notice` is told as for the batch kernel).
    """
    return _once("trace", lambda: _with_notice(_load_trace))


def event_kernels() -> Any:
    """The compiled event locator and membership test (numba_events), loaded once."""
    if _STATE.get("events") is None:
        trace_kernels()  # installs the cache fingerprint first
    return _once("events", lambda: _with_notice(_load_events))


def prepare_engine() -> None:
    """Compile (or load from the cache) the manifold engine's kernels, when it runs compiled.

    Called in the driver before a Dask cluster takes the engine's tasks, so that a first
    compilation says "compiling..." where the user sees it and the workers then load the
    cached kernels (stop 37's audit: each worker compiled its own, for minutes, unseen).
    """
    if engine_compiled():
        trace_kernels()
        event_kernels()


def _once(key: str, load: Callable[[], Any]) -> Any:
    """``_STATE[key]``, set by ``load()`` on the first call (one thread loads, the others wait)."""
    value = _STATE.get(key)
    if value is None:
        with _LOCK:
            if _STATE.get(key) is None:
                _STATE[key] = load()
            value = _STATE[key]
    return value


def _load_events() -> Any:
    from fault_tolerance.batch import numba_events

    return numba_events


def _load_trace() -> tuple[Any, Any]:
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from fault_tolerance.batch import numba_cache

    numba_cache.install()
    from fault_tolerance.batch import numba_curve, numba_trace

    _warm_trace(numba_trace, numba_curve)
    return numba_trace, numba_curve


def _warm_trace(trace: Any, curve: Any) -> None:
    """Run every entry point of the compiled engine once on a planar 3R arm (loads them)."""
    plan = (np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]]), np.zeros((3, 3, 3)),
            np.zeros(3, dtype=np.bool_), np.full(3, 2, dtype=np.int64), np.ones(3),
            np.tile([0.0, 0.0, 1.0], (3, 1)), np.ones(3, dtype=np.bool_),
            np.arange(3, dtype=np.int64), 3)
    task = (plan, np.eye(3), 4, np.array([0, 1], dtype=np.int64))
    tp, tR, ta = np.array([[1.5, 0.5, 0.0]]), np.eye(3)[None].copy(), np.zeros(1)
    q = np.array([[0.3, 0.4, -0.2]])
    err = np.empty(1)
    trace.ik_batch(task, tp, tR, ta, q, 1e-12, 200, 1e-4, (1e-8, 1e-6), err, 4)
    e, J = np.empty((1, 2)), np.empty((1, 2, 3))
    trace.residual_batch(task, tp, tR, ta, q, e, J)
    t, sign = np.empty((1, 3)), np.empty(1)
    trace.tangents_batch(task, J, np.ones((1, 3)), t, sign)
    out = (np.empty((1, 3)), np.empty((1, 2, 3)), np.empty(1, dtype=np.bool_), np.empty(1),
           np.empty(1))
    trace.correct_batch(task, tp, tR, ta, q, t, q.copy(), 1e-12, 6, *out)
    curve.trace_curve(task, (tp[0], tR[0], 0.0), q[0], np.ones(3, dtype=np.bool_), 0.25,
                      200.0, 100_000, (1e-12, 6.0, 0.3, 0.3, 1e-7, 1e-4, 0.3, 1e-8))


def _with_notice(load: Callable[[], Any]) -> Any:
    """``load()``, telling the notice of :func:`set_notice` if it takes over NOTICE_AFTER s.

    Under the machine-wide compilation lock (:mod:`.compile_lock`): a process that finds
    another compiling waits for it and then loads the cache it wrote.
    """
    from fault_tolerance.batch.compile_lock import compile_lock

    notice = _STATE["notice"]
    with compile_lock(notice):
        timer = None
        if notice is not None:
            timer = threading.Timer(NOTICE_AFTER, notice, args=(
                "compiling the numba kernel (once per installation; a few minutes)...",))
            timer.daemon = True
            timer.start()
        try:
            return load()
        finally:
            if timer is not None:
                timer.cancel()


def set_notice(notice: Callable[[str], None] | None) -> None:
    """Where to say that the kernel is being compiled (the CLI prints it on stderr)."""
    _STATE["notice"] = notice


def _modules() -> Any:
    """The module of the compiled entry point, imported (and its cached code loaded) once."""
    return _once("modules", _load)


def _load() -> Any:
    """Import the compiled module and run its entry point once on a tiny batch.

    The first run loads the machine code from numba's cache, or compiles it (40-160 s on
    the two-core machine, once per installation); if that takes longer than
    :data:`NOTICE_AFTER`, the notice of :func:`set_notice` is told, so that a first run
    does not stall silently.
    """
    return _with_notice(_load_fused)


def _load_fused() -> Any:
    # GNU OpenMP threads spin between parallel regions by default: CPU time a process
    # pays for nothing (measured: 2 threads 1,253 against 450 ns CPU per configuration)
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    from fault_tolerance.batch import numba_cache

    numba_cache.install()
    from fault_tolerance.batch import numba_fused

    _warm(numba_fused.fused)
    return numba_fused


def prepare() -> float:
    """Load (or compile) the compiled kernel now; the seconds it took.

    Cold (nothing cached): the compilation of every entry point. Warm: numba's import and
    the cache load.
    """
    start = time.perf_counter()
    _modules()
    return time.perf_counter() - start


def _outputs(B: int, n: int, K: int) -> tuple[np.ndarray, ...]:
    """The kernel's output arrays: worst, which, rho1, sigma, w, flag."""
    return (np.empty((B, K)), np.empty((B, K), dtype=np.int64), np.empty((B, n)),
            np.full(B, np.nan), np.empty(B), np.zeros(B, dtype=bool))


def _arg(a: np.ndarray, dtype: type = np.float64) -> np.ndarray:
    """``a`` as a C-contiguous, writable array of ``dtype`` (a copy only when it must).

    numba compiles one machine code per argument type, and a read-only or strided array is
    another type: every argument of the entry point goes through this, so that there is
    one compilation (``_warm``'s), not one per caller.
    """
    if (type(a) is np.ndarray and a.dtype == dtype and a.flags.c_contiguous
            and a.flags.writeable):
        return a  # the common case, without np.require's flag parsing (~3 us a call)
    return np.require(a, dtype=dtype, requirements=["C", "W"])


def _subsets(n: int, K: int) -> tuple[np.ndarray, np.ndarray]:
    """The (C, 2) and (C, 3) subsets the kernel's levels need (placeholders otherwise)."""
    two = subsets(n, 2) if K >= 2 and n >= 2 else np.zeros((0, 2), dtype=np.int64)
    three = subsets(n, 3) if K >= 3 and n >= 3 else np.zeros((0, 3), dtype=np.int64)
    return _arg(two, np.int64), _arg(three, np.int64)


def _groups(B: int) -> int:
    """Thread groups for B configurations: one per numba thread of the calling thread."""
    from numba import get_num_threads

    return max(1, min(-(-B // 64), int(get_num_threads())))


@contextlib.contextmanager
def _threads(threads: bool) -> Iterator[None]:
    """Numba's threads as they are (``threads``), or the calling thread alone inside.

    ``numba.set_num_threads`` is per calling thread, so a thread pool whose workers each
    run the kernel (and release the GIL) runs one kernel per worker.
    """
    if threads:
        yield
        return
    import numba

    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _finish(outs: tuple[np.ndarray, ...], n: int, m: int, K: int, sv: bool,
            redo: Callable[[np.ndarray], WorstCase]) -> WorstCase:
    """The :class:`WorstCase` of the kernel's outputs, flagged members by ``redo(indices)``."""
    worst, which, rho1, sigma, w, flag = outs
    singular = np.zeros(flag.shape[0], dtype=bool)
    if not sv:
        sigma[:] = np.nan
    bad = np.flatnonzero(flag)
    if bad.size:
        part = redo(bad)
        worst[bad], which[bad], rho1[bad] = part.worst, part.worst_subset, part.rho1
        sigma[bad], w[bad], singular[bad] = part.sigma_min, part.manipulability, part.singular
    return WorstCase(max_failures=K, worst=worst, worst_subset=which, rho1=rho1,
                     sigma_min=sigma, manipulability=w, singular=singular,
                     bounds=level_bounds(n, m, K))


#: The inputs of :func:`fault_tolerance.batch.numba_fused.fused` that a run does not use.
_NO_STACK = np.zeros((0, 1, 2))
_NO_PLAN = (np.zeros((2, 3)), np.zeros((1, 3, 3)), np.zeros(1, dtype=np.bool_),
            np.zeros(1, dtype=np.int64), np.ones(1), np.zeros((1, 3)),
            np.ones(1, dtype=np.bool_), np.zeros(1, dtype=np.int64), 2)
_NO_Q = np.zeros((0, 1))
_NO_TIPS = np.zeros((0, 3))
_NO_POST = np.zeros((0, 1))


def worst_case_stack(jacobians: np.ndarray, max_failures: int, singular_values: bool = True,
                     threads: bool = True) -> WorstCase:
    """The compiled :func:`~fault_tolerance.batch.kernel.worst_case_jacobians` of a stack.

    Args:
        jacobians: (B, m, n) Jacobians, validated (n > m, K <= :data:`COMPILED_MAX_LEVEL`).
        max_failures: K.
        singular_values: compute sigma_min(J) (else NaN).
        threads: run on numba's threads (False: in the calling thread only).
    """
    return _stack(jacobians, max_failures, singular_values, threads, None)[0]


def worst_case_and_deletions(jacobians: np.ndarray, max_failures: int,
                             threads: bool = True) -> tuple[WorstCase, np.ndarray]:
    """:func:`worst_case_stack` and sigma_min(J_-i) (B, n) of every deleted column i.

    The deletions are :func:`fault_tolerance.batch.deletion.deleted_sigma_min`'s, compiled
    (:mod:`fault_tolerance.batch.numba_deletion`); members the compiled kernel flags get
    both from numpy.
    """
    from fault_tolerance.batch.deletion import deleted_sigma_min

    J = _arg(jacobians)
    post = np.empty((J.shape[0], J.shape[2]))
    wc, bad = _stack(J, max_failures, True, threads, post)
    if bad.size:
        post[bad] = deleted_sigma_min(J[bad])
    return wc, post


def _stack(jacobians: np.ndarray, max_failures: int, singular_values: bool, threads: bool,
           post: np.ndarray | None) -> tuple[WorstCase, np.ndarray]:
    """(:class:`WorstCase`, the flagged members) of a stack; ``post`` filled when given."""
    J = _arg(jacobians)
    B, m, n = J.shape
    K = int(max_failures)
    outs = _outputs(B, n, K)
    if B:
        fused = _modules().fused
        with _threads(threads):
            fused(J, _NO_PLAN, _NO_Q, np.arange(m, dtype=np.int64), np.ones(n), K,
                  bool(singular_values), *_subsets(n, K), _groups(B), *outs, _NO_TIPS,
                  _NO_POST if post is None else post)
    bad = np.flatnonzero(outs[-1])
    return _finish(outs, n, m, K, singular_values, lambda idx: worst_case_batch_last(
        np.moveaxis(J[idx], 0, -1), K, singular_values)), bad


def worst_case_chain(plan: tuple, qs: np.ndarray, rows: np.ndarray, scale: np.ndarray,
                     max_failures: int, singular_values: bool, tips: bool,
                     redo: Callable[[np.ndarray], WorstCase],
                     threads: bool = True) -> tuple[WorstCase, np.ndarray | None]:
    """The fused kernel on a serial chain: configurations -> :class:`WorstCase` (and tips).

    Args:
        plan: :func:`fault_tolerance.robot.chain.plan_arrays` of the chain.
        qs: (B, n) configurations, validated (cos q and sin q are computed on the kernel's
            lanes, :mod:`fault_tolerance.batch.numba_trig`).
        rows: task rows of [linear; angular] (int64).
        scale: (n,) column factors (1, or the length scale for prismatic joints).
        max_failures: K (<= :data:`COMPILED_MAX_LEVEL`).
        singular_values: compute sigma_min(J).
        tips: also return the (B, 3) tip positions (metres).
        redo: the numpy kernel's :class:`WorstCase` of the configurations ``qs[indices]``
            (the flagged members).
        threads: run on numba's threads (False: in the calling thread only).
    """
    B, n = qs.shape
    K = int(max_failures)
    outs = _outputs(B, n, K)
    P = np.empty((B, 3)) if tips else _NO_TIPS
    if B:
        plan = (*(_arg(a, a.dtype) for a in plan[:8]), int(plan[8]))
        fused = _modules().fused
        with _threads(threads):
            fused(_NO_STACK, plan, _arg(qs), _arg(rows, np.int64), _arg(scale),
                  K, bool(singular_values), *_subsets(n, K), _groups(B), *outs, P, _NO_POST)
    return _finish(outs, n, len(rows), K, singular_values, redo), (P if tips else None)


def _warm(fused: Any) -> None:
    """Run the entry point once on a 2 x 3 stack and a toy chain (loads or compiles it)."""
    J = np.array([[[1.0, 0.0, 0.5], [0.0, 1.0, 0.25]]] * 2)
    outs = _outputs(2, 3, 1)
    fused(J, _NO_PLAN, _NO_Q, np.arange(2, dtype=np.int64), np.ones(3), 1, True,
          *_subsets(3, 1), 1, *outs, _NO_TIPS, np.empty((2, 3)))
    if len(fused.signatures) != 1:  # pragma: no cover - a second type would be compiled
        raise RuntimeError(f"the compiled kernel has {len(fused.signatures)} signatures")


__all__ = ["COMPILED_CHUNK", "COMPILED_MAX_LEVEL", "COMPILED_MAX_ROWS", "COMPILED_MIN_BATCH",
           "ENV", "KERNELS", "available", "compiled_for", "engine_compiled", "event_kernels",
           "kernel_setting", "prepare", "prepare_engine", "set_kernel", "set_notice",
           "trace_kernels",
           "use_kernel", "worst_case_and_deletions", "worst_case_chain", "worst_case_stack"]
