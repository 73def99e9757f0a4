"""The kernel on a mechanism: configurations -> Jacobians -> :class:`WorstCase`.

:func:`worst_case` builds the Jacobians of a (B, n) batch of configurations with
:meth:`Mechanism.jacobians` (in the kernel's (m, n, B) layout, block by block) and hands
them to :func:`fault_tolerance.batch.kernel.worst_case_batch_last`, in chunks of bounded
memory; the result does not depend on the chunk size. When the compiled kernel is
selected (:func:`fault_tolerance.batch.compiled.compiled_for`, decided once for the
whole batch) a serial chain goes through the fused kernel instead: configurations ->
Jacobians -> worst case in one compiled pass, no Jacobian stack stored.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from fault_tolerance.batch import compiled
from fault_tolerance.batch.kernel import CHUNK_SIZE, WorstCase, concatenate, worst_case_batch_last
from fault_tolerance.batch.scratch import BLOCK as _BLOCK
from fault_tolerance.core.validate import (
    check_exclude,
    check_failable,
    check_max_failures,
    check_problem_size,
    check_whole,
)
from fault_tolerance.errors import InputError, NotRedundantError
from fault_tolerance.robot.mechanism import Mechanism


def _chunk(
    mech: Any, qs: np.ndarray, method: str | None, K: int, singular_values: bool, tips: bool,
    exclude: tuple[int, ...] = (),
) -> WorstCase:
    """One chunk; every chunk's Jacobians by the same method (bit-identical rows).

    The Jacobians are built block by block, in the (m, n, B) layout of the kernel, so
    that each block arrives C-contiguous (no copy).
    """
    if method == "fused":
        return _fused(mech, qs, K, singular_values, tips)
    if qs.shape[0] > _BLOCK:
        return concatenate([_chunk(mech, qs[i : i + _BLOCK], method, K, singular_values, tips,
                                   exclude) for i in range(0, qs.shape[0], _BLOCK)])
    if tips:
        J, P = mech.jacobians_and_tips(qs, method=method, batch_last=True)
        return dataclasses.replace(worst_case_batch_last(J, K, singular_values, exclude),
                                   tip_positions=P)
    return worst_case_batch_last(mech.jacobians(qs, method=method, batch_last=True), K,
                                 singular_values, exclude)


def worst_case(
    mech: Any,
    qs: Any,
    max_failures: int = 1,
    chunk_size: int = CHUNK_SIZE,
    singular_values: bool = True,
    tip_positions: bool = False,
    exclude: Any = None,
) -> WorstCase:
    """Worst-case rho per f <= ``max_failures`` for each configuration of ``qs``.

    Args:
        mech: a :class:`fault_tolerance.Mechanism`.
        qs: (B, n) configurations (radians or metres), or (n,) for one.
        max_failures: K >= 1.
        chunk_size: configurations per chunk (memory is O(chunk_size * C(n, K))).
        singular_values: compute sigma_min(J) (else NaN; see :func:`worst_case_jacobians`).
        tip_positions: also return the tip positions, from the same forward pass (serial
            arms only).
        exclude: joints that cannot fail (names or column indices): every worst case is
            over the failed sets without them (a brake, a joint assumed reliable). None:
            the mechanism's own (:attr:`Mechanism.cannot_fail`).

    Returns:
        A :class:`WorstCase` with B rows, independent of ``chunk_size``.
    """
    arr, K, exclude = _checked(mech, qs, max_failures, exclude)
    if tip_positions and not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has no kinematic model (no tip)")
    # one method for every chunk, chosen by the whole batch: rows do not depend on chunking
    method = _method(mech, arr.shape[0], K, exclude)
    chunk = check_whole(chunk_size, "chunk_size", 1)
    if method == "fused":
        chunk = max(chunk, compiled.COMPILED_CHUNK)
    return _run(mech, arr, method, chunk, K, singular_values, tip_positions, exclude)


def _method(mech: Any, batch: int, K: int, exclude: tuple[int, ...]) -> str | None:
    """How a batch of ``batch`` rows is run: "fused", "chain", "pinocchio" or None."""
    method = mech.jacobian_method(batch) if mech.has_kinematics else None
    if method == "chain" and compiled.compiled_for(batch, K, mech.m, exclude):
        return "fused"
    return method


def engine_worst_case(mech: Mechanism, qs: np.ndarray, max_failures: int = 1) -> WorstCase:
    """:func:`worst_case` of the manifold engine's stations: many small batches.

    When the engine runs compiled (:func:`fault_tolerance.batch.compiled.engine_compiled`:
    numba is loaded already) a serial chain takes the fused kernel at any batch size (the
    batch kernel takes it from :data:`~fault_tolerance.batch.compiled.COMPILED_MIN_BATCH`
    configurations, so that a process with a small batch does not load numba for it);
    otherwise this is :func:`worst_case`. The same kernel for every call of one run: rho
    and w agree with the numpy kernel bit for bit, sigma_min to rounding.

    Args:
        mech: a :class:`fault_tolerance.Mechanism` (its own joints that cannot fail).
        qs: (B, n) configurations (radians or metres).
        max_failures: K >= 1.
    """
    arr, K, exclude = _checked(mech, qs, max_failures, None)
    # as a batch of COMPILED_MIN_BATCH rows would be run, at any size
    if compiled.engine_compiled() and _method(
            mech, compiled.COMPILED_MIN_BATCH, K, exclude) == "fused":
        return _run(mech, arr, "fused", compiled.COMPILED_CHUNK, K, True, False, exclude)
    return _run(mech, arr, _method(mech, arr.shape[0], K, exclude), CHUNK_SIZE, K, True,
                False, exclude)


def _run(mech: Any, arr: np.ndarray, method: str | None, chunk: int, K: int,
         singular_values: bool, tips: bool, exclude: tuple[int, ...]) -> WorstCase:
    """The chunks of a validated batch by one Jacobian ``method``, concatenated."""
    parts = [
        _chunk(mech, arr[i : i + chunk], method, K, singular_values, tips, exclude)
        for i in range(0, max(arr.shape[0], 1), chunk)
    ]
    return concatenate(parts)


def _checked(mech: Any, qs: Any, max_failures: int, exclude: Any
             ) -> tuple[np.ndarray, int, tuple[int, ...]]:
    """(configurations (B, n), K, excluded columns) of :func:`worst_case`'s arguments."""
    if not isinstance(mech, Mechanism):
        raise InputError(
            f"worst_case takes a Mechanism (ft.load(...)) and configurations, got "
            f"{type(mech).__name__}; for a (B, m, n) stack of Jacobians use "
            "ft.worst_case_batch(jacobians, f)", parameter="mech")
    if mech.r < 1:
        raise NotRedundantError(mech.n, mech.m)
    K = check_max_failures(max_failures, mech.n)
    exclude = (mech.cannot_fail_columns if exclude is None
               else check_exclude(exclude, mech.joint_names))
    check_failable(K, mech.n, exclude)
    check_problem_size(mech.n, mech.m, min(K, mech.r))  # before any Jacobian is built
    arr = mech.check_qs(qs)  # refuses complex, ragged and non-finite values
    return arr, K, exclude


def _fused(mech: Any, qs: np.ndarray, K: int, singular_values: bool, tips: bool) -> WorstCase:
    """One chunk through the fused compiled kernel; its flagged members by the numpy kernel."""
    chain = mech.chain
    scale = mech.column_scale if mech.column_scale is not None else np.ones(mech.n)

    def redo(idx: np.ndarray) -> WorstCase:
        return _chunk(mech, qs[idx], "chain", K, singular_values, False)

    wc, P = compiled.worst_case_chain(chain.arrays, qs, np.array(mech.task_rows, dtype=np.int64),
                                      scale, K, singular_values, tips, redo)
    return dataclasses.replace(wc, tip_positions=P) if tips else wc
