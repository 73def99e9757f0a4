"""Relative manipulability indices from the null-space projector (Roberts et al. 2008).

For a full-rank (m, n) Jacobian J with r = n - m, let N be an (n, r) orthonormal basis of
its null space and P_N = N N^T. The relative manipulability index of the failed joints
i_1..i_f is rho = w(reduced J) / w(J) with w(J) = sqrt(det(J J^T)); by eqs. (3)-(5) of
the paper, rho^2 is the (i_1..i_f) principal minor of P_N. Everything here computes
those minors for all subsets of one size at once (batched determinants).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from functools import lru_cache
from math import comb
from typing import Any, Literal, overload

import numpy as np

from fault_tolerance.core.levels import FailureLevel
from fault_tolerance.core.minors import level_minors, principal_minors
from fault_tolerance.core.numerics import (
    EQUAL_TOL,
    ILL_CONDITIONED,
    RANK_RTOL,
    TIE_TOL,
    ZERO_TOL,
    rho_from_minors,
)
from fault_tolerance.core.subsets import failable_rows, failable_subsets, subsets
from fault_tolerance.core.validate import (
    check_exclude,
    check_failable,
    check_max_failures,
    check_problem_size,
    check_rtol,
    check_stack,
    check_subsets,
    check_tolerance,
    check_whole,
    real_array,
)
from fault_tolerance.errors import InputError, NotRedundantError, SingularConfigurationError

_EPS = float(np.finfo(float).eps)


def _real_matrix(J: Any) -> np.ndarray:
    """J as a C-ordered 2-D float array of finite reals, at least one row and one column.

    Raises:
        InputError: complex, ragged or non-numeric values, not 2-D, empty, NaN or infinity.
    """
    # C order: the results do not depend on how the caller laid the matrix out
    arr = np.ascontiguousarray(real_array(J, "a Jacobian", "a 2-D array of real numbers"))
    if arr.ndim != 2:
        raise InputError(f"a Jacobian must be a 2-D (m, n) array, got shape {arr.shape}")
    if arr.size == 0:
        raise InputError(f"a Jacobian needs at least one row and one column, got shape "
                         f"{arr.shape}")
    return arr


def _check_matrix(J: Any) -> np.ndarray:
    arr = _real_matrix(J)
    # one reduction decides the common case (a sum of finite numbers may still overflow)
    if not math.isfinite(float(np.einsum("ij->", arr))) and not np.all(np.isfinite(arr)):
        raise InputError("the Jacobian has non-finite entries (NaN or infinity)")
    m, n = arr.shape
    if n <= m:
        raise NotRedundantError(n, m)
    return arr


_DGESDD = None
_QR = None


def _gesdd(a: np.ndarray, full: bool) -> tuple[np.ndarray, np.ndarray]:
    """(singular values, V^T or None) of an (m, n) array by LAPACK gesdd, called directly."""
    global _DGESDD
    if _DGESDD is None:
        from scipy.linalg import lapack

        _DGESDD = lapack.dgesdd
    if full:
        _, s, vt, info = _DGESDD(a, compute_uv=1, full_matrices=1)
    else:
        _, s, vt, info = _DGESDD(a, compute_uv=0)
        vt = None
    if info != 0:  # gesdd did not converge: numpy's driver (gesdd as well, other workspace)
        if full:
            _, s, vt = np.linalg.svd(a, full_matrices=True)
        else:
            s = np.linalg.svd(a, compute_uv=False)
    return s, vt


def _null_space_and_singular_values(
    arr: np.ndarray, rtol: float = RANK_RTOL, hint: str = ""
) -> tuple[np.ndarray, float]:
    """(N (n, r), w(J)) of a checked full-rank (m, n) array, one Householder QR.

    Scale-free, the rule of :func:`fault_tolerance.singular_mask`: the rows are
    equilibrated (unit norm; same null space), E^T = Q R by LAPACK (geqrf, orgqr, called
    directly) gives N = the last r columns of Q and the pivots |R_ii|, which decide
    sigma_min(E) <= rtol sigma_max(E) except in a narrow band (then the SVD of E does).
    w(J) = prod |R_ii| * prod(row norms).
    """
    m, n = arr.shape
    # row norms in plain Python (hypot: no overflow; numpy's per-call cost dominates here)
    norms = [math.hypot(*row) for row in arr.tolist()]
    if min(norms) == 0.0:
        s = np.linalg.svd(arr, compute_uv=False)
        rank = int(np.sum(s > rtol * max(s[0], np.finfo(float).tiny)))
        raise SingularConfigurationError(min(rank, m - 1), m, np.sort(s)[: min(3, m)], hint=hint)
    global _QR
    if _QR is None:
        from scipy.linalg import lapack

        _QR = (lapack.dgeqrf, lapack.dorgqr)
    a = np.zeros((n, n), order="F")
    np.divide(arr.T, norms, out=a[:, :m])  # E^T, E = the row-equilibrated J
    qr, tau, _, info = _QR[0](a, overwrite_a=1)
    if info != 0:  # pragma: no cover - LAPACK argument errors only
        raise RuntimeError(f"LAPACK geqrf failed (info {info})")
    pivots = [abs(v) for v in qr.diagonal()[:m].tolist()]
    q, _, info = _QR[1](qr, tau, overwrite_a=1)
    if info != 0:  # pragma: no cover - LAPACK argument errors only
        raise RuntimeError(f"LAPACK orgqr failed (info {info})")
    singular = min(pivots) <= rtol
    E = None
    if not singular and not math.prod(pivots) > rtol * float(m) ** (m / 2.0):
        E = arr / np.array(norms)[:, None]
        se = _gesdd(E, full=False)[0]
        singular = not se[-1] > rtol * se[0]
    if singular:
        E = arr / np.array(norms)[:, None] if E is None else E
        se = _gesdd(E, full=False)[0].tolist()
        rank = sum(1 for v in se if v > rtol * se[0])
        sj = np.linalg.svd(arr, compute_uv=False)
        raise SingularConfigurationError(min(rank, m - 1), m, np.sort(sj)[: min(3, m)],
                                         hint=hint)
    return np.ascontiguousarray(q[:, m:]), math.prod(pivots) * math.prod(norms)


def null_space(J: Any, rtol: float = RANK_RTOL, hint: str = "") -> np.ndarray:
    """Orthonormal null-space basis N of a full-rank (m, n) Jacobian, shape (n, r).

    Args:
        J: the (m, n) Jacobian, m < n, finite real values.
        rtol: the relative rank tolerance, a finite real number in (0, 1): J is singular
            when the smallest singular value of its row-equilibrated form is at most
            ``rtol`` times the largest (default :data:`RANK_RTOL`).
        hint: appended to the singular-configuration error message.

    Raises:
        InputError: J not a 2-D array of finite reals, or ``rtol`` not in (0, 1).
        NotRedundantError: n <= m.
        SingularConfigurationError: J has rank < m (the error carries the rank and the
            smallest singular values).
    """
    rtol = check_rtol(rtol)
    return _null_space_and_singular_values(_check_matrix(J), rtol, hint)[0]


def projector(J: Any) -> np.ndarray:
    """Null-space projector P_N = N N^T = I - J^+ J of a full-rank Jacobian, shape (n, n)."""
    N = null_space(J)
    return N @ N.T


def _null_space_matrix(N: Any) -> np.ndarray:
    """N as a float (n, r) matrix or (B, n, r) stack of finite reals (not copied if one).

    Raises:
        InputError: complex, ragged or non-numeric values, not 2-D or 3-D, NaN or infinity.
    """
    expected = "an (n, r) null-space matrix or a (B, n, r) stack of real numbers"
    if isinstance(N, np.ndarray) and N.dtype == np.float64:
        arr = N
    else:
        try:
            raw = np.asarray(N)
        except (TypeError, ValueError) as e:  # ragged
            raise InputError(f"N must be {expected}: {e}", parameter="N") from e
        if raw.dtype.kind == "c":
            raise InputError("N must be real; got complex values", parameter="N")
        if raw.dtype.kind not in "iuf":
            raise InputError(f"N must be {expected}, got values of dtype {raw.dtype}",
                             parameter="N")
        arr = raw.astype(float)
    if arr.ndim not in (2, 3):
        raise InputError(f"N must be an (n, r) null-space matrix or a (B, n, r) stack, got "
                         f"shape {arr.shape}", parameter="N")
    if not np.all(np.isfinite(arr)):
        raise InputError("N has non-finite entries (NaN or infinity)", parameter="N")
    return arr


#: Largest |N^T N - I| entry for which N counts as orthonormal (rounding of an SVD or QR basis
#: is ~1e-15); a basis further from it is replaced by its projector N (N^T N)^-1 N^T.
ORTHONORMAL_TOL = 1e-8


def rho_from_null_space(N: Any, f: int, idx: np.ndarray | None = None) -> np.ndarray:
    """Relative manipulability indices for all f-subsets from a null-space matrix.

    rho depends on the null space only, not its basis: a basis whose columns are not
    orthonormal (|N^T N - I| above :data:`ORTHONORMAL_TOL`) is used through its projector
    N (N^T N)^-1 N^T, which is N N^T for an orthonormal one.

    Args:
        N: (n, r) null-space basis, or a (B, n, r) stack (any array-like of real numbers).
        f: number of failed joints.
        idx: optional (C, f) subsets.

    Returns:
        rho, shape (C,) or (B, C); exactly 0 where f > r.

    Raises:
        InputError: N not a 2-D or 3-D array of finite real numbers, N with linearly
            dependent columns, f not in 1..n, or ``idx`` not (C, f) distinct column indices.
    """
    N = _null_space_matrix(N)
    n, r = N.shape[-2], N.shape[-1]
    f = check_max_failures(f, n, parameter="f")
    idx = subsets(n, f) if idx is None else check_subsets(idx, n, f)
    if f > r:
        return np.zeros(N.shape[:-2] + (idx.shape[0],))
    with np.errstate(over="ignore", invalid="ignore"):  # a huge basis: not orthonormal
        G = np.swapaxes(N, -1, -2) @ N
        if np.abs(G - np.eye(r)).max(initial=0.0) <= ORTHONORMAL_TOL:
            return rho_from_orthonormal(N, f, idx)
    # unit columns first: a basis scaled by 1e-200 or 1e200 is still one (stop 37's review)
    peak = np.abs(N).max(axis=-2, keepdims=True)  # first by the largest entry: no underflow
    if np.any(peak == 0):
        raise InputError(f"N has a zero column: it is no basis of a null space of dimension "
                         f"{r}", parameter="N")
    N = N / peak
    N = N / np.linalg.norm(N, axis=-2, keepdims=True)
    G = np.swapaxes(N, -1, -2) @ N
    try:
        # a rank-deficient basis: Cholesky of its Gram matrix fails
        L = np.linalg.cholesky(G)
        if np.any(np.diagonal(L, axis1=-2, axis2=-1) <= 1e-12 * np.sqrt(
                np.abs(np.diagonal(G, axis1=-2, axis2=-1)).max(axis=-1, keepdims=True))):
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError as e:
        raise InputError(f"N's {r} columns are linearly dependent: it is no basis of a "
                         f"null space of dimension {r}", parameter="N") from e
    Q = np.swapaxes(np.linalg.solve(L, np.swapaxes(N, -1, -2)), -1, -2)  # N L^-T, orthonormal
    return rho_from_orthonormal(Q, f, idx)


def rho_from_orthonormal(N: np.ndarray, f: int, idx: np.ndarray) -> np.ndarray:
    """The rho of the subsets ``idx`` (C, f) from an orthonormal N (n, r) or stack, unchecked.

    Only the entries of P_N = N N^T the subsets name are formed: f = 1 its diagonal
    |N_i|^2 (as :func:`analyze` takes it), f >= 2 the projector of the rows of N that
    ``idx`` uses, never an (n, n) matrix for a few of many joints (an (n, n) P of
    n = 10^6 joints was 7 TiB).
    """
    if f == 1:
        rows = N[..., idx[:, 0], :]
        return rho_from_minors(np.einsum("...ia,...ia->...i", rows, rows))
    used = np.unique(idx)
    if 0 < used.size < N.shape[-2]:
        N, idx = N[..., used, :], np.searchsorted(used, idx)
    P = N @ np.swapaxes(N, -1, -2)
    return rho_from_minors(principal_minors(P, f, idx))


def relative_manipulability(J: Any, failed: Sequence[int] | int) -> float:
    """Rho for one set of failed joints (0-based column indices) of a Jacobian (m, n)."""
    arr = _check_matrix(J)
    n = arr.shape[1]
    if isinstance(failed, Iterable) and np.ndim(failed) > 0:
        failed_idx: list[Any] = list(failed)
    else:
        failed_idx = [failed]
    if any(isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer))
           for i in failed_idx):
        raise InputError(f"failed must be whole-number column indices in 0..{n - 1}, got "
                         f"{failed!r}", parameter="failed")
    if len(set(failed_idx)) != len(failed_idx) or any(not 0 <= i < n for i in failed_idx):
        raise InputError(f"failed must be distinct indices in 0..{n - 1}, got {failed}",
                         parameter="failed")
    N = null_space(arr)
    if not failed_idx:  # nothing failed: w(J) / w(J)
        return 1.0
    idx = np.array([sorted(failed_idx)], dtype=int).reshape(1, len(failed_idx))
    return float(rho_from_null_space(N, len(failed_idx), idx)[0])


@overload
def null_spaces_batch(
    jacobians: Any, rtol: float = ..., return_singular_values: Literal[False] = ...
) -> np.ndarray: ...


@overload
def null_spaces_batch(
    jacobians: Any, rtol: float, return_singular_values: Literal[True]
) -> tuple[np.ndarray, np.ndarray]: ...


@overload
def null_spaces_batch(
    jacobians: Any, rtol: float = ..., *, return_singular_values: Literal[True]
) -> tuple[np.ndarray, np.ndarray]: ...


def null_spaces_batch(
    jacobians: Any, rtol: float = RANK_RTOL, return_singular_values: bool = False
) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Null-space matrices of a (B, m, n) stack of Jacobians, shape (B, n, r).

    With ``return_singular_values`` also the (B, m) singular values (same SVD).
    Rank-deficient Jacobians are not rejected here; see :func:`worst_case_batch`.
    """
    arr = check_stack(jacobians)
    m = arr.shape[1]
    _, s, vt = np.linalg.svd(arr, full_matrices=True)
    N = np.swapaxes(vt[:, m:, :], -1, -2)
    return (N, s) if return_singular_values else N


def reduced_sigma_min(J: Any, failed: Sequence[int]) -> float:
    """sigma_min of J without the columns ``failed`` (0 when fewer columns than rows remain)."""
    arr = J if isinstance(J, np.ndarray) and J.flags.c_contiguous and J.dtype == float else (
        np.ascontiguousarray(J, dtype=float))
    m, n = arr.shape
    if n - len(failed) < m:
        return 0.0
    return float(_gesdd(arr[:, _kept_columns(n, tuple(int(i) for i in failed))],
                        full=False)[0][-1])


def manipulability(J: Any) -> float:
    """Yoshikawa manipulability w(J) = sqrt(det(J J^T)) of an (m, n) Jacobian.

    The product of the m singular values: 0 when m > n (J J^T has rank n < m).

    Raises:
        InputError: not a 2-D array of finite real numbers.
    """
    arr = _real_matrix(J)
    if not np.all(np.isfinite(arr)):
        raise InputError("the Jacobian has non-finite entries (NaN or infinity)")
    m, n = arr.shape
    if m > n:
        return 0.0
    return float(np.prod(_gesdd(arr, full=False)[0]))


def bound(n: int, r: int, f: int) -> float:
    """Bound (9) on the worst case (and (10) on the best case): sqrt(C(r, f) / C(n, f)).

    0 when f > r (every f-subset leaves a rank-deficient Jacobian) or f > n.

    Raises:
        InputError: n, r or f not whole numbers, n < 1, r < 0, f < 1 or r > n.
    """
    n, r, f = check_whole(n, "n", 1), check_whole(r, "r", 0), check_whole(f, "f", 1)
    if r > n:
        raise InputError(f"the redundancy r = {r} cannot exceed the number of joints n = {n}",
                         parameter="r")
    if f > n:
        return 0.0
    return math.sqrt(comb(r, f) / comb(n, f)) if f <= r else 0.0


@dataclass(frozen=True, eq=False)
class Report:
    """The complete locked-joint failure analysis of one Jacobian.

    Attributes:
        joint_names: column names, length n.
        jacobian: the analyzed (m, n) Jacobian.
        manipulability: w(J).
        null_space: (n, r) orthonormal null-space matrix N.
        levels: one :class:`FailureLevel` per f = 1..K.
        excluded: the joints that cannot fail (``exclude``): the levels hold only the
            failed sets without them.
        sigma_min: sigma_min(J), task units (each level's ``min_speed_ratio`` is its
            ``min_singular_value`` over this).
        optima: per level, the proven optimal worst rho of any robot with this n, m and
            task (:func:`fault_tolerance.core.theory.optimum`: below the bound (9) where the
            bound cannot be reached, e.g. Theorem 5's 0.0957 for n = 8, f = 2), None where
            unknown; empty when the task is not known (``ft.analyze`` of a bare matrix:
            :func:`ft.analyze_mechanism <fault_tolerance.analyze_mechanism>` fills it).
    """

    joint_names: tuple[str, ...]
    jacobian: np.ndarray
    manipulability: float
    null_space: np.ndarray
    levels: tuple[FailureLevel, ...]
    excluded: tuple[str, ...] = ()
    sigma_min: float = math.nan
    optima: tuple[float | None, ...] = ()

    @property
    def m(self) -> int:
        """Task dimension."""
        return int(self.jacobian.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.jacobian.shape[1])

    @property
    def r(self) -> int:
        """Degree of redundancy."""
        return self.n - self.m

    @property
    def projector(self) -> np.ndarray:
        """P_N = N N^T, shape (n, n)."""
        return self.null_space @ self.null_space.T

    @property
    def condition(self) -> float:
        """The 2-norm condition number of J with its rows scaled to unit norm (>= 1).

        The matrix the rank test reads (scale-free: a change of units of a task row does
        not change it). rho, w and sigma_min are computed with a relative error of up to
        about machine epsilon times it (:data:`~fault_tolerance.core.numerics.ILL_CONDITIONED`).
        """
        E = self.jacobian / np.linalg.norm(self.jacobian, axis=1, keepdims=True)
        s = _gesdd(E, full=False)[0]
        return float(s[0] / s[-1])

    def optimum(self, f: int) -> float | None:
        """The proven optimal worst rho of level f (:attr:`optima`), or None if unknown."""
        return self.optima[f - 1] if f <= len(self.optima) else None

    def _optimum_note(self, f: int) -> str:
        """``"; proven optimum 0.0957"`` where the bound (9) of level f is unattainable."""
        best = self.optimum(f)
        lvl = self.levels[f - 1]
        if best is None or not best < lvl.bound - TIE_TOL:
            return ""
        return f"; proven optimum {best:.4f}, {100 * lvl.worst / best:.1f} % of it"

    def accuracy_warning(self) -> str | None:
        """A sentence on the digits lost where J is ill-conditioned (None: not)."""
        cond = self.condition
        if not cond > ILL_CONDITIONED:
            return None
        return (f"the Jacobian is ill-conditioned here (condition number {cond:.2g} with its "
                f"rows scaled to unit norm; near a singular configuration): rho, w and "
                f"sigma_min carry relative errors up to about {cond * _EPS:.0e} (machine "
                f"epsilon times the condition number)")

    def level(self, f: int) -> FailureLevel:
        """The :class:`FailureLevel` for f failures.

        Raises:
            InputError: f not a whole number (not a bool, not a string) among the analyzed
                levels 1..K.
        """
        K = len(self.levels)
        whole = isinstance(f, (int, np.integer)) or (
            isinstance(f, (float, np.floating)) and math.isfinite(f) and f == int(f))
        if isinstance(f, (bool, np.bool_)) or not whole or not 1 <= f <= K:
            raise InputError(f"f must be a whole number in 1..{K}, got {f!r}", parameter="f")
        for lvl in self.levels:
            if lvl.f == int(f):
                return lvl
        raise InputError(f"no level f = {f}; analyzed f = 1..{K}",  # pragma: no cover
                         parameter="f")

    @property
    def critical_joints(self) -> tuple[str, ...]:
        """Joints whose single failure leaves the robot without full motion (rho = 0).

        Joints that cannot fail (:attr:`excluded`) are never critical.
        """
        first = self.levels[0] if self.levels and self.levels[0].f == 1 else None
        if first is None:
            rho = rho_from_null_space(self.null_space, 1)
            return tuple(name for name, v in zip(self.joint_names, rho)
                         if v <= ZERO_TOL and name not in self.excluded)
        return tuple(self.joint_names[int(s[0])] for s, v in zip(first.subsets, first.rho)
                     if v <= ZERO_TOL)

    def verdict(self) -> str:
        """A one-line summary: critical joints, equal fault tolerance, or the worst case."""
        critical = self.critical_joints
        if critical:
            return "critical joint" + ("s" if len(critical) > 1 else "") + ": " + ", ".join(
                f"{name} (rho = 0.000)" for name in critical
            )
        equal = [lvl.f for lvl in self.levels if lvl.equally_fault_tolerant]
        parts = []
        if equal:
            k = max(equal)
            tol = self.levels[k - 1].tolerance
            parts.append(f"equally fault tolerant to {k} failure" + ("s" if k > 1 else "")
                         + f" (every ρ within {tol:g} of the bound, the tolerance on eq. (13))")
        for lvl in self.levels:
            if lvl.f > self.r:
                parts.append(f"any {lvl.f} failures lose full motion (f > r = {self.r})")
                break
            if not lvl.equally_fault_tolerant:
                parts.append(
                    f"worst {lvl.f}-failure rho = {lvl.worst:.4f} at {', '.join(lvl.worst_joints)} "
                    f"(bound {lvl.bound:.4f}{self._optimum_note(lvl.f)})"
                )
                break
        return "; ".join(parts)

    def to_document(self, indices: bool = True) -> dict:
        """The ``analyze --json`` document of this Jacobian, header included (docs/schema.md).

        The body of :meth:`to_dict`: the Jacobian's analysis only (a Report does not know the
        robot). The document ``analyze --json`` writes, with the robot, the task and the
        configuration, is :meth:`FailureReport.to_document(mech, q)
        <fault_tolerance.failures.report.FailureReport.to_document>`:
        ``ft.analyze_failures(mech.jacobian(q), K, mech.joint_names).to_document(mech, q)``.
        """
        from fault_tolerance.core.schema import document

        return document("analyze", self.to_dict(indices))

    def to_dict(self, indices: bool = True) -> dict:
        """JSON-ready dictionary following the ``analyze --json`` contract.

        ``indices=False``: the levels without their per-subset ``indices`` lists.
        """
        return {
            "joints": list(self.joint_names),
            "n": self.n,
            "m": self.m,
            "r": self.r,
            "manipulability": self.manipulability,
            "sigma_min": self.sigma_min,
            "condition": self.condition,
            "null_space": self.null_space.tolist(),
            "critical_joints": list(self.critical_joints),
            "verdict": self.verdict(),
            "max_failures": len(self.levels),
            "excluded_joints": list(self.excluded),
            "tolerance": self.levels[0].tolerance if self.levels else None,
            "failures": [{**lvl.to_dict(indices), "optimum": self.optimum(lvl.f)}
                         for lvl in self.levels],
        }


#: Levels with at most this many subsets get their statistics in plain Python (numpy's
#: per-call overhead dominates for a handful of numbers).
_TINY = 32


@lru_cache(maxsize=1024)
def _kept_columns(n: int, failed: tuple[int, ...]) -> np.ndarray:
    """The column indices of range(n) not in ``failed`` (an index array, cached)."""
    lost = set(failed)
    return np.array([c for c in range(n) if c not in lost], dtype=np.intp)


def _level(
    arr: np.ndarray,
    names: tuple[str, ...],
    f: int,
    r: int,
    idx: np.ndarray,
    rho: np.ndarray,
    tolerance: float,
    vals: list[float] | None = None,
    sigma_min: float = math.nan,
) -> FailureLevel:
    """The :class:`FailureLevel` of f failures from its subsets and rho.

    ``vals`` is the same rho as a list (tiny levels; else None); ``sigma_min``: sigma_min(J).
    """
    m, n = arr.shape
    C = rho.shape[0]
    small = (rho.tolist() if vals is None else vals) if C <= _TINY else None
    if small is not None:
        worst, best = min(small), max(small)
        tied = [i for i, v in enumerate(small) if v <= worst + TIE_TOL]
        k, ties = tied[0], len(tied)
        mean = sum(small) / C
        sum_squares = sum(v * v for v in small)
    else:
        worst, best = float(rho.min()), float(rho.max())
        tied_mask = rho <= worst + TIE_TOL
        k, ties = int(np.argmax(tied_mask)), int(np.count_nonzero(tied_mask))
        mean = float(rho.mean())
        sum_squares = float(np.einsum("i,i->", rho, rho))
    failed = idx[k].tolist()
    # rho = 0 (the reporting rule: the minors below ZERO_TOL) is a rank-deficient reduced
    # Jacobian: its sigma_min is 0, not the rounding noise an SVD gives (6e-17)
    smin = reduced_sigma_min(arr, failed) if worst > 0.0 else 0.0
    b = bound(n, r, f)
    if f > r:
        equal = False  # eq. (13) is defined for f <= r; for f > r every rho is 0
    elif small is not None:
        equal = all(abs(v - b) <= tolerance for v in small)
    else:
        equal = bool(np.all(np.abs(rho - b) <= tolerance))
    return FailureLevel(
        f=f,
        subsets=idx,
        rho=rho,
        joint_names=names,
        worst=worst,
        worst_subset=tuple(failed),
        best=best,
        mean=mean,
        bound=b,
        sum_squares=sum_squares,
        expected_sum_squares=comb(r, f),
        mean_speed_ratio=float(worst ** (1.0 / m)),
        min_singular_value=smin,
        min_speed_ratio=smin / sigma_min if sigma_min > 0 else math.nan,
        equally_fault_tolerant=equal,
        tolerance=tolerance,
        worst_ties=ties,
    )


@lru_cache(maxsize=256)
def _default_names(n: int) -> tuple[str, ...]:
    """``("q1", ..., "qn")``."""
    return tuple(f"q{i + 1}" for i in range(n))


def _joint_names(joint_names: Any, n: int) -> tuple[str, ...]:
    """The n column names of ``joint_names`` (None: ``q1..qn``).

    One string is split at commas (``"j1,j2,j3"``, as ``ft.load(joints=...)`` and the
    command line take a list), not into its letters.

    Raises:
        InputError: not a string or a sequence of strings, a name given twice, or not n
            names.
    """
    if joint_names is None:
        return _default_names(n)
    if isinstance(joint_names, str):
        names = tuple(p.strip() for p in joint_names.split(",") if p.strip())
    elif type(joint_names) is tuple and all(type(v) is str for v in joint_names):
        names = joint_names  # the common case (a mechanism's names)
    else:
        try:
            given: tuple[Any, ...] | None = tuple(joint_names)
        except TypeError:
            given = None
        if given is None or not all(isinstance(v, str) for v in given):
            raise InputError(f"joint_names must be a list of strings (or one comma-separated "
                             f"string), got {joint_names!r}", parameter="joint_names")
        names = tuple(str(v) for v in given)
    if len(names) != n:
        raise InputError(f"{len(names)} joint names for a Jacobian with {n} columns",
                         parameter="joint_names")
    if len(set(names)) != n:
        twice = sorted({v for v in names if names.count(v) > 1})
        raise InputError(f"joint_names must be distinct; given twice: {', '.join(twice)}",
                         parameter="joint_names")
    return names


def analyze(
    J: Any,
    max_failures: int | None = None,
    joint_names: Sequence[str] | None = None,
    tolerance: float = EQUAL_TOL,
    hint: str = "",
    exclude: Any = (),
) -> Report:
    """Analyze every combination of up to ``max_failures`` locked joints of a Jacobian.

    Args:
        J: full-rank (m, n) Jacobian with m < n.
        max_failures: K; default min(r, 3, the joints that can fail). Levels with f > r are
            reported with rho = 0.
        joint_names: n distinct column names (a sequence of strings, or one string of
            comma-separated names; default ``q1..qn``).
        tolerance: absolute tolerance on rho for equal fault tolerance (eq. 13).
        hint: appended to the singular-configuration error message.
        exclude: joints that cannot fail (names of ``joint_names`` or column indices): each
            level holds only the failed sets without them, so its worst case, mean, sum of
            squares and equal fault tolerance are over those (the identity (8) and the
            bound (9) are statements about every subset, reported for reference).

    Returns:
        A :class:`Report`.

    Raises:
        InputError: J not a 2-D array of finite reals, bad ``max_failures``, ``tolerance``
            or ``exclude``, or ``joint_names`` not n distinct strings.
        NotRedundantError: n <= m.
        SingularConfigurationError: J has rank < m.
    """
    arr = _check_matrix(J)
    m, n = arr.shape
    r = n - m
    names = _joint_names(joint_names, n)
    cannot = check_exclude(exclude, names)
    if max_failures is None:
        K = min(r, 3, n - len(cannot))
    else:
        K = check_max_failures(max_failures, n)
        check_failable(K, n, cannot)
    check_tolerance(tolerance)
    check_problem_size(n, m, K)
    N, w = _null_space_and_singular_values(arr, hint=hint)
    smin = float(_gesdd(arr, full=False)[0][-1])
    levels = []
    # the diagonal without cancellation: P_ii = |N_i|^2
    diag = np.einsum("ia,ia->i", N, N)
    if min(K, r) == 1:
        computed = [(subsets(n, 1), diag)]
    else:
        P = np.einsum("ia,ja->ij", N, N)
        P[np.arange(n), np.arange(n)] = diag
        computed = level_minors(P, min(K, r))
    for f in range(1, K + 1):
        if f <= r:
            idx, minors = computed[f - 1]
            rows = failable_rows(idx, cannot)
            if rows is not None:
                idx, minors = idx[rows], minors[rows]
            rho = rho_from_minors(minors)
            vals = rho.tolist() if rho.shape[0] <= _TINY else None
        else:
            idx = failable_subsets(n, f, cannot)[0]
            rho = np.zeros(idx.shape[0])
            vals = None
        levels.append(_level(arr, names, f, r, idx, rho, tolerance, vals, smin))
    # the report's arrays are its own and read-only: a caller's later writes to J (which
    # np.ascontiguousarray does not copy) or to the report cannot make it contradict itself
    jac = arr.copy() if isinstance(J, np.ndarray) and np.shares_memory(arr, J) else arr
    for a in (jac, N, *(lvl.rho for lvl in levels)):
        a.flags.writeable = False
    return Report(
        joint_names=names,
        jacobian=jac,
        manipulability=w,
        null_space=N,
        levels=tuple(levels),
        excluded=tuple(names[i] for i in cannot),
        sigma_min=smin,
    )
