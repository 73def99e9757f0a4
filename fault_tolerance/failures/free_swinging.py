"""Free-swinging joint failures (English and Maciejewski, IEEE T-RA 1998).

A joint that loses its actuator without a brake has zero torque and is driven by the
dynamic coupling with the working joints. At zero velocity and without gravity, with the
working joints -F commanding accelerations qdd_-F, the joint-space dynamics M qdd = tau
with tau_F = 0 gives qdd_F = -M_FF^-1 M_F,-F qdd_-F, so the tip acceleration is
J qdd = J_free qdd_-F with

    J_free = J_-F - J_F M_FF^-1 M_F,-F        (m, n - f).

The free-swinging relative index is w(J_free) / w(J), w(A) = sqrt(det(A A^T)). When the
failed joints are inertially decoupled (M_F,-F = 0) it equals the locked-joint rho. Unlike
the locked-joint rho it is not bounded by 1: the coupling can amplify the tip motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fault_tolerance.batch.kernel import singular_mask
from fault_tolerance.core.numerics import clip_squares
from fault_tolerance.core.subsets import subsets
from fault_tolerance.core.validate import (
    bounded_slices,
    check_max_failures,
    check_subsets,
    real_array,
)
from fault_tolerance.errors import InputError


def check_inertia(J: Any, M: Any) -> tuple[np.ndarray, np.ndarray]:
    """J (..., m, n) and a symmetric positive definite M (..., n, n) as float arrays.

    Raises:
        InputError: complex or non-numeric values, shapes that do not match, non-finite
            values, or an M that is not symmetric positive definite.
    """
    Ja = real_array(J, "the Jacobian", "an (m, n) Jacobian of real numbers")
    Ma = real_array(M, "the inertia matrix", "an (n, n) inertia matrix of real numbers")
    if Ja.ndim < 2:
        raise InputError(f"the Jacobian must be an (m, n) matrix, got shape {Ja.shape}")
    n = Ja.shape[-1]
    if Ma.ndim < 2 or Ma.shape[-2:] != (n, n):
        raise InputError(
            f"the inertia matrix must be ({n}, {n}) for a Jacobian with {n} columns, "
            f"got shape {Ma.shape}"
        )
    if not (np.all(np.isfinite(Ja)) and np.all(np.isfinite(Ma))):
        raise InputError("the Jacobian and the inertia matrix must be finite")
    if not np.allclose(Ma, np.swapaxes(Ma, -1, -2), rtol=1e-9, atol=1e-12 * np.abs(Ma).max()):
        raise InputError("the inertia matrix must be symmetric")
    try:
        np.linalg.cholesky(Ma)
    except np.linalg.LinAlgError as e:
        raise InputError("the inertia matrix must be positive definite") from e
    return Ja, Ma


def _subset_array(failed: Any, n: int) -> tuple[np.ndarray, bool]:
    """(C, f) sorted subsets from an int, one sequence of ints, or a (C, f) array.

    Returns the array and whether a single subset was given.
    """
    arr = np.asarray(failed)
    single = arr.ndim <= 1
    idx = arr.reshape(1, -1) if single else arr
    if idx.ndim != 2 or idx.shape[1] < 1 or not np.issubdtype(idx.dtype, np.integer):
        raise InputError(
            f"failed joints must be an index, a list of indices or a (C, f) array, got {failed!r}"
        )
    idx = np.sort(idx, axis=1)
    if idx.size and (idx.min() < 0 or idx.max() >= n or np.any(np.diff(idx, axis=1) == 0)):
        raise InputError(f"failed joints must be distinct indices in 0..{n - 1}, got {failed!r}")
    return idx, single


def _complements(idx: np.ndarray, n: int) -> np.ndarray:
    """(C, n - f) sorted indices of the working joints of each subset."""
    failed = np.zeros((idx.shape[0], n), dtype=bool)
    np.put_along_axis(failed, idx, True, axis=1)
    return np.argsort(failed, axis=1, kind="stable")[:, : n - idx.shape[1]]


def free_swinging_jacobian(J: Any, M: Any, failed: int | Sequence[int] | np.ndarray) -> np.ndarray:
    """Tip acceleration map of the working joints when the joints ``failed`` swing freely.

    J_free = J_-F - J_F M_FF^-1 M_F,-F, columns in the order of the working joints.
    Vectorized over subsets (and over leading batch dimensions of J and M).

    Args:
        J: (m, n) Jacobian, or a (..., m, n) stack.
        M: (n, n) joint-space inertia matrix (symmetric positive definite), or (..., n, n).
        failed: one failed joint (int), one set of failed joints (a sequence of f ints),
            or a (C, f) integer array of C sets.

    Returns:
        (..., m, n - f) for one set, (..., C, m, n - f) for a (C, f) array.

    Raises:
        InputError: shapes that do not match, bad indices, or a singular M_FF.
    """
    Ja, Ma = check_inertia(J, M)
    n = Ja.shape[-1]
    idx, single = _subset_array(failed, n)
    Jf = _free_jacobians(Ja, Ma, idx)
    return Jf[..., 0, :, :] if single else Jf


def _free_jacobians(J: np.ndarray, M: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(..., C, m, n - f) free-swinging Jacobians of the (C, f) subsets ``idx``."""
    n = J.shape[-1]
    comp = _complements(idx, n)
    Jt = np.swapaxes(J, -1, -2)  # (..., n, m)
    J_fail = np.swapaxes(Jt[..., idx, :], -1, -2)  # (..., C, m, f)
    J_work = np.swapaxes(Jt[..., comp, :], -1, -2)  # (..., C, m, n - f)
    M_ff = M[..., idx[:, :, None], idx[:, None, :]]  # (..., C, f, f)
    M_fw = M[..., idx[:, :, None], comp[:, None, :]]  # (..., C, f, n - f)
    try:
        X = np.linalg.solve(M_ff, M_fw)
    except np.linalg.LinAlgError as e:
        raise InputError(
            "the inertia matrix block of the failed joints is singular; the inertia matrix "
            "must be positive definite"
        ) from e
    return J_work - J_fail @ X


def _free_rho(J: np.ndarray, M: np.ndarray, idx: np.ndarray, singular: np.ndarray) -> np.ndarray:
    """(..., C) w(J_free) / w(J) of the (C, f) subsets (rows of singular J: a placeholder)."""
    m, n = J.shape[-2], J.shape[-1]
    gram = J @ np.swapaxes(J, -1, -2)
    gram = np.where(singular[..., None, None], np.eye(m), gram)
    Jw = np.linalg.solve(np.linalg.cholesky(gram), J)
    # the (..., C, m, n - f) free Jacobians in slices of subsets (bounded memory)
    members = int(np.prod(J.shape[:-2], dtype=np.int64))
    rho = np.empty(J.shape[:-2] + (idx.shape[0],))
    for sl in bounded_slices(idx.shape[0], 8 * max(members, 1) * (4 * m * n + n * n)):
        Jf = _free_jacobians(Jw, M, idx[sl])
        R = np.linalg.qr(np.swapaxes(Jf, -1, -2), mode="r")
        rho[..., sl] = np.abs(np.prod(np.diagonal(R, axis1=-2, axis2=-1), axis=-1))
    return rho


def free_swinging_rho(J: Any, M: Any, f: int = 1, idx: np.ndarray | None = None) -> np.ndarray:
    """Free-swinging relative index w(J_free) / w(J) for every f-subset of failed joints.

    Args:
        J: full-rank (m, n) Jacobian, or a (B, m, n) stack.
        M: (n, n) joint-space inertia matrix, or a (B, n, n) stack.
        f: number of failed joints.
        idx: optional (C, f) subsets; default :func:`subsets` (n, f), lexicographic.

    Returns:
        (C,) or (B, C) indices; exactly 0 where f > n - m (too few working joints) and
        where rho^2 is below ``MINOR_EPS`` (:func:`~fault_tolerance.core.numerics.clip_squares`,
        so rho is 0 or at least ``ZERO_TOL``); not bounded by 1.

    Raises:
        InputError: bad shapes, f not a whole number in 1..n, or ``idx`` not a (C, f) array
            of distinct column indices in 0..n-1. A rank-deficient J
            (``kernel.singular_mask``) is not an error here: its row is NaN.
    """
    Ja, Ma = check_inertia(J, M)
    m, n = Ja.shape[-2], Ja.shape[-1]
    f = check_max_failures(f, n, parameter="f")
    idx = subsets(n, f) if idx is None else check_subsets(idx, n, f)
    if n - f < m:
        return np.zeros(Ja.shape[:-2] + (idx.shape[0],))
    # w(A J_free) / w(A J) does not depend on an invertible A: with J J^T = L L^T and
    # A = L^-1 the denominator is 1, and w(L^-1 J_free) = |prod diag R| of the QR
    # factorization of its transpose (backward stable like an SVD, so an exact zero stays
    # at rounding level, and about 4x cheaper; a Gram determinant would square the noise)
    batch = Ja.reshape((-1,) + Ja.shape[-2:])
    singular = singular_mask(batch).reshape(Ja.shape[:-2])
    try:
        rho = _free_rho(Ja, Ma, idx, np.asarray(singular))
    except np.linalg.LinAlgError as e:  # values at the edge of the float range
        raise InputError(f"the free-swinging Jacobians cannot be factorized ({e}); the "
                         "Jacobian or the inertia matrix has values too large or too "
                         "small for double precision") from e
    if not np.all(np.isfinite(rho[~np.asarray(singular)])):
        raise InputError("the free-swinging rho is not finite: the Jacobian or the inertia "
                         "matrix has values too large or too small for double precision")
    rho = np.sqrt(clip_squares(np.square(rho), bounded=False))  # sqrt(x^2) = x exactly
    return np.where(np.asarray(singular)[..., None], np.nan, rho)
