"""Principal minors of symmetric matrices: the one routine behind every locked-joint rho.

rho_F^2 = det(P_N[F, F]) (eqs. 3-5 of Roberts et al. 2008). :func:`minors` takes the
minors of any (C, f) subsets of one (n, n) matrix, or of an (n, n, B) stack with the
configurations last (the batch kernel's layout; the result is then (C, B)):

- f = 1 the diagonal, f = 2 P_ii P_jj - P_ij^2, f = 3 the cofactor expansion;
- f = 4, 5 bordered from the leading (f - 1)-block A = P[F', F'], p = P[F', k], k = max(F):

      det P[F, F] = det(A) P_kk - p^T adj(A) p,

  with the adjugate of A in closed form (no division, so exact where det(A) = 0);
- f >= 6 batched LU determinants.

:func:`level_minors` gives every level f = 1..K of one matrix in lexicographic order. Its
f = 4, 5 take each A and adj(A) once for all the subsets bordered from it (the (f + 1)-
subsets are the f-subsets, in order, each followed by every k > max(F)); the arithmetic
is the one of :func:`minors`, so both give the same bits. :func:`principal_minors` is the
public form for (..., n, n) stacks with the batch first. Gradients need adj(A) of general
(C, f, f) blocks (Jacobi's formula): :func:`adjugate`, by cofactors.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from functools import partial
from math import comb

import numpy as np

from fault_tolerance.core.subsets import border, grow, subsets
from fault_tolerance.core.validate import bounded_slices


def _flat(P: np.ndarray) -> np.ndarray:
    """(n * n,) or (n * n, B): P with its two matrix axes merged (a view when possible)."""
    n = P.shape[0]
    return P.reshape((n * n,) + P.shape[2:])


def _diagonal(P: np.ndarray) -> np.ndarray:
    """(n,) or (n, B): the diagonal of an (n, n) or (n, n, B) P (a view)."""
    return np.diagonal(P, axis1=0, axis2=1).T


def _entries(flat: np.ndarray, n: int, idx: np.ndarray) -> dict:
    """Entries P[idx[:, a], idx[:, b]] (a <= b) of the principal blocks of ``idx``."""
    f = idx.shape[1]
    cols = [np.ascontiguousarray(idx[:, a]) for a in range(f)]
    return {(a, b): np.take(flat, cols[a] * n + cols[b], axis=0)
            for a in range(f) for b in range(a, f)}


def _adj3(e: dict) -> dict:
    """Adjugate entries (symmetric, keys (i, j) with i <= j) of 3 x 3 symmetric blocks."""
    a, b, c = e[0, 0], e[1, 1], e[2, 2]
    x, y, z = e[0, 1], e[0, 2], e[1, 2]
    return {
        (0, 0): b * c - z * z,
        (1, 1): a * c - y * y,
        (2, 2): a * b - x * x,
        (0, 1): y * z - x * c,
        (0, 2): x * z - b * y,
        (1, 2): x * y - a * z,
    }


def _det3_expanded(e: dict, adj: dict) -> np.ndarray:
    """Determinants of 3 x 3 symmetric blocks: the first row against its cofactors."""
    return e[0, 0] * adj[0, 0] + e[0, 1] * adj[0, 1] + e[0, 2] * adj[0, 2]


def _det3(m: list[list[np.ndarray]]) -> np.ndarray:
    """Determinant of general 3 x 3 blocks given entry by entry."""
    return (
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    )


def _adj4(e: dict) -> dict:
    """Adjugate entries (symmetric, i <= j) of 4 x 4 symmetric blocks, by cofactors."""

    def g(i: int, j: int) -> np.ndarray:
        return e[min(i, j), max(i, j)]

    out = {}
    for i in range(4):
        for j in range(i, 4):
            rows = [r for r in range(4) if r != j]
            cols = [c for c in range(4) if c != i]
            sign = -1.0 if (i + j) % 2 else 1.0
            out[i, j] = sign * _det3([[g(r, c) for c in cols] for r in rows])
    return out


def _bordered(
    det: np.ndarray, adj: dict, p: list[np.ndarray], pkk: np.ndarray,
    gather: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """det(A) P_kk - p^T adj(A) p of bordered blocks: the one arithmetic of f = 4, 5.

    ``det`` holds det(A) (overwritten with the result), ``p`` the column P[F', k] (one
    array per row of A) and ``pkk`` P_kk, per bordered block. ``adj`` is adj(A) with the
    off-diagonal entries doubled (:func:`_doubled`: p^T adj p counts them twice), per
    block, or per parent block with ``gather`` taking each entry to the bordered blocks.
    """
    quad = None
    for (a, b), v in adj.items():
        if gather is None:
            term = v * p[a]
        else:
            term = gather(v)
            term *= p[a]
        term *= p[b]
        if quad is None:
            quad = term
        else:
            quad += term
    det *= pkk
    det -= quad
    return det


def _doubled(adj: dict) -> dict:
    """``adj`` with the off-diagonal entries doubled (see :func:`_bordered`)."""
    return {(a, b): v if a == b else 2.0 * v for (a, b), v in adj.items()}


def _det3_sym(e: dict) -> np.ndarray:
    """Minors of the leading 3 x 3 blocks of the entries ``e``: the cofactor expansion.

    The first row's cofactors only; the same bits as :func:`_det3_expanded` with
    :func:`_adj3`.
    """
    a, b, c = e[0, 0], e[1, 1], e[2, 2]
    x, y, z = e[0, 1], e[0, 2], e[1, 2]
    return a * (b * c - z * z) + x * (y * z - x * c) + y * (x * z - b * y)


def _det4_sym(e: dict) -> np.ndarray:
    """Minors of the leading 4 x 4 blocks of ``e``, bordered from the 3 x 3 ones."""
    adj = _adj3(e)
    return _bordered(_det3_expanded(e, adj), _doubled(adj), [e[a, 3] for a in range(3)],
                     e[3, 3])


def _det5_sym(e: dict) -> np.ndarray:
    """Minors of the 5 x 5 blocks of ``e``, bordered from the leading 4 x 4 ones."""
    return _bordered(_det4_sym(e), _doubled(_adj4(e)), [e[a, 4] for a in range(4)], e[4, 4])


#: The closed forms of :func:`minors` by f.
_CLOSED = {3: _det3_sym, 4: _det4_sym, 5: _det5_sym}


def _lu_minors(flat: np.ndarray, n: int, idx: np.ndarray) -> np.ndarray:
    """Minors of the (C, f) blocks ``idx`` by batched LU determinants."""
    sub = np.take(flat, idx[:, :, None] * n + idx[:, None, :], axis=0)  # (C, f, f[, B])
    if sub.ndim == 4:
        sub = np.moveaxis(sub, -1, 1)  # (C, B, f, f)
    return np.linalg.det(sub)


def minors(P: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Principal minors det(P[F, F]) of the (C, f) subsets ``idx`` of a symmetric P.

    Args:
        P: (n, n) symmetric matrix, or an (n, n, B) stack (configurations last).
        idx: (C, f) subsets (rows of distinct indices; any order of rows).

    Returns:
        (C,) for one matrix, (C, B) for a stack. f = 0 gives ones.
    """
    n = P.shape[0]
    f = idx.shape[1]
    if f == 0:
        return np.ones((idx.shape[0],) + P.shape[2:])
    if f == 1:
        return np.take(_diagonal(P), idx[:, 0], axis=0)
    flat = _flat(P)
    if f == 2:
        dg = _diagonal(P)
        i, j = idx[:, 0], idx[:, 1]
        return np.take(dg, i, axis=0) * np.take(dg, j, axis=0) - np.take(
            flat, i * n + j, axis=0) ** 2
    if f <= 5:
        return _CLOSED[f](_entries(flat, n, idx))
    return _lu_minors(flat, n, idx)


def _weight(f: int) -> int:
    """Float64 temporaries per (subset, member) of :func:`minors` at level f."""
    if f <= 3:
        return 12
    if f <= 5:
        return 12 * f
    return 2 * f * f + 4


def minor_slices(P: np.ndarray, idx: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
    """(first subset, :func:`minors` of a slice of ``idx``) over all of ``idx``.

    In the slices of :func:`~fault_tolerance.core.validate.bounded_slices`, so that the
    temporaries stay bounded whatever C is; a subset's minor does not depend on the slice.
    """
    members = math.prod(P.shape[2:])
    for sl in bounded_slices(idx.shape[0], 8 * members * _weight(idx.shape[1])):
        yield sl.start, minors(P, idx[sl])


def _sliced(P: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """:func:`minors` of every subset of ``idx``, computed in :func:`minor_slices`.

    No subsets (a (0, f) ``idx``) give no minors: shape (0,) or (0, B).
    """
    parts = [part for _, part in minor_slices(P, idx)]
    if not parts:
        return np.zeros((0,) + P.shape[2:])
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _bordered_level(
    P: np.ndarray, prev: np.ndarray, prev_det: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(subsets, minors) of the (f + 1)-subsets bordered from the f-subsets ``prev`` (f = 3, 4).

    ``prev_det`` are the minors of ``prev``. Each parent's adj(A) is taken once for all
    its children (in bounded slices of parents); the values are those of :func:`minors`.
    """
    n = P.shape[0]
    f = prev.shape[1]
    flat = _flat(P)
    rep, k = border(prev, n)
    out = np.empty(rep.size)
    for sl in bounded_slices(prev.shape[0], 8 * n * _weight(f + 1)):
        lo, hi = (int(i) for i in np.searchsorted(rep, (sl.start, sl.stop)))
        block = prev[sl]
        e = _entries(flat, n, block)
        adj = _doubled(_adj3(e) if f == 3 else _adj4(e))
        r, kk = rep[lo:hi] - sl.start, k[lo:hi]
        rows = block * n
        p = [np.take(flat, np.take(rows[:, a], r) + kk) for a in range(f)]
        out[lo:hi] = _bordered(np.take(prev_det[sl], r), adj, p, np.take(flat, kk * (n + 1)),
                               gather=partial(np.take, indices=r))
    return grow(prev, n, (rep, k)), out


def level_minors(P: np.ndarray, K: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """(subsets (C, f), minors (C,)) for f = 1..K of a symmetric (n, n) matrix.

    Both in lexicographic subset order (:func:`fault_tolerance.core.subsets.subsets`);
    f = 4, 5 bordered from the level below (:func:`_bordered_level`), the others by
    :func:`minors` in bounded slices.
    """
    n = P.shape[0]
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for f in range(1, K + 1):
        if f in (4, 5):
            idx, values = _bordered_level(P, *out[-1])
        else:
            idx = subsets(n, f)
            values = _sliced(P, idx)
        if values.shape[0] != comb(n, f):
            raise RuntimeError("internal error: minors out of step with the subsets")
        out.append((idx, values))
    return out


def principal_minors(P: np.ndarray, f: int, idx: np.ndarray | None = None) -> np.ndarray:
    """Principal minors of a symmetric (..., n, n) matrix for all f-subsets.

    Args:
        P: (n, n) or (B, n, n) matrices.
        f: subset size.
        idx: optional (C, f) subsets; default :func:`~fault_tolerance.core.subsets.subsets`
            (n, f).

    Returns:
        (C,) or (B, C) determinants of P[idx, idx] (:func:`minors`).
    """
    P = np.asarray(P, dtype=float)
    n = P.shape[-1]
    idx = subsets(n, f) if idx is None else np.asarray(idx).reshape(-1, f)
    if P.ndim == 2:
        return _sliced(P, idx)
    lead = P.shape[:-2]
    stack = np.ascontiguousarray(np.moveaxis(P.reshape((-1, n, n)), 0, -1))  # (n, n, B)
    return np.ascontiguousarray(_sliced(stack, idx).T).reshape(lead + (idx.shape[0],))


def adjugate(A: np.ndarray) -> np.ndarray:
    """Adjugates of a (C, f, f) stack of general matrices, by cofactors (exact where det = 0).

    Jacobi's formula d det(A) = tr(adj(A) dA) with this adjugate differentiates the
    principal minors (rho^2) also where a minor is 0, unlike det(A) A^-1. The gradients
    need it for general blocks (not symmetric, any f), so it is not the closed forms of
    :func:`minors`.
    """
    f = A.shape[-1]
    if f == 1:
        return np.ones_like(A)
    if f == 2:
        adj = np.empty_like(A)
        adj[:, 0, 0] = A[:, 1, 1]
        adj[:, 1, 1] = A[:, 0, 0]
        adj[:, 0, 1] = -A[:, 0, 1]
        adj[:, 1, 0] = -A[:, 1, 0]
        return adj
    adj = np.empty_like(A)
    keep = [np.array([k for k in range(f) if k != i]) for i in range(f)]
    for i in range(f):
        for j in range(f):
            minor = A[:, keep[j][:, None], keep[i][None, :]]
            adj[:, i, j] = (-1) ** (i + j) * np.linalg.det(minor)
    return adj


__all__ = ["adjugate", "level_minors", "minor_slices", "minors", "principal_minors"]
