"""The f-subsets of range(n) in lexicographic order, generated vectorized and cached.

Every result holding one value per failed set (rho of each subset, the kernel's
``worst_subset`` index, the map's worst-subset counts) is in the order of
:func:`subsets`. The (f + 1)-subsets are the f-subsets, in order, each followed by every
index k > max(F) (:func:`border`); the bordered minors of :mod:`fault_tolerance.core.minors`
walk the same order.
"""

from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np

from fault_tolerance.core.validate import check_whole
from fault_tolerance.errors import ProblemTooLarge

#: Subset arrays up to this many entries are cached (at most 64 of them: <= 512 MB is
#: never reached in practice, a few MB typically); larger ones are built on each call.
_SUBSET_CACHE_ENTRIES = 1 << 20


def border(prev: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(parent row, new index) of the (f + 1)-subsets bordered from the f-subsets ``prev``.

    Args:
        prev: (C, f) f-subsets of range(n), lexicographic.
        n: number of columns.

    Returns:
        (rep, k): for each (f + 1)-subset in lexicographic order, its f-subset's row in
        ``prev`` and the added index k > max(F).
    """
    last = prev[:, -1] if prev.shape[1] else np.full(prev.shape[0], -1)
    counts = n - 1 - last
    rep = np.repeat(np.arange(prev.shape[0]), counts)
    starts = np.cumsum(counts) - counts
    k = np.arange(rep.size) - np.repeat(starts, counts) + np.repeat(last + 1, counts)
    return rep, k


def grow(prev: np.ndarray, n: int, bordered: tuple | None = None) -> np.ndarray:
    """The (f + 1)-subsets of range(n), lexicographic, from the f-subsets ``prev``.

    ``bordered`` is ``border(prev, n)`` when the caller has it already.
    """
    rep, k = bordered if bordered is not None else border(prev, n)
    f = prev.shape[1]
    out = np.empty((rep.size, f + 1), dtype=prev.dtype)
    for a in range(f):
        out[:, a] = np.take(np.ascontiguousarray(prev[:, a]), rep)
    out[:, f] = k
    return out


#: Most entries (C(n, f) f) of one subset array: 1 GiB of indices. Larger requests are
#: refused (:class:`~fault_tolerance.errors.ProblemTooLarge`) before any memory is taken.
MAX_SUBSET_ENTRIES = 1 << 27


def subsets(n: int, f: int) -> np.ndarray:
    """All f-subsets of range(n) in lexicographic order, shape (C(n, f), f), dtype int.

    Built vectorized (each level bordered from the previous one, :func:`grow`); small
    results are cached. The result is read-only (copy it before writing). f > n gives no
    subsets, shape (0, f).

    Raises:
        InputError: n or f not a whole number >= 0.
        ProblemTooLarge: more than :data:`MAX_SUBSET_ENTRIES` entries (C(n, f) f).
    """
    n, f = check_whole(n, "n"), check_whole(f, "f")
    size = comb(n, f) * max(f, 1) if f <= n else 0
    if size > MAX_SUBSET_ENTRIES:
        raise ProblemTooLarge(
            f"the {f}-subsets of {n} joints are C({n}, {f}) = {comb(n, f):,} failed sets "
            f"({size * 8 / 2**30:.3g} GiB of indices), more than the "
            f"{MAX_SUBSET_ENTRIES:,} entries supported; use fewer failures or joints",
            count=size, limit=MAX_SUBSET_ENTRIES, parameter="f")
    if size > _SUBSET_CACHE_ENTRIES:
        return _build_subsets(n, f)
    return _subsets(n, f)


@lru_cache(maxsize=64)
def _subsets(n: int, f: int) -> np.ndarray:
    return _build_subsets(n, f)


def _build_subsets(n: int, f: int) -> np.ndarray:
    if f < 0 or f > n:
        out = np.zeros((0, max(f, 0)), dtype=int)
    elif f == 0:
        out = np.zeros((1, 0), dtype=int)
    else:
        start = f - 1
        while start > 0 and comb(n, start) * start > _SUBSET_CACHE_ENTRIES:
            start -= 1
        out = _subsets(n, start) if start > 0 else np.zeros((1, 0), dtype=int)
        for _ in range(start, f):
            out = grow(out, n)
    out.setflags(write=False)
    return out


def failable_rows(idx: np.ndarray, exclude: tuple[int, ...]) -> np.ndarray | None:
    """Rows of the (C, f) subsets ``idx`` that hold no index of ``exclude`` (None: all rows).

    The joints of ``exclude`` cannot fail (a brake, a joint assumed reliable): a failed set
    that contains one of them is not a possible failure, so it takes no part in a worst case.
    None when ``exclude`` is empty (every row, without building an index array).
    """
    if not exclude:
        return None
    return np.flatnonzero(~np.isin(idx, np.asarray(exclude, dtype=int)).any(axis=1))


@lru_cache(maxsize=64)
def _failable(n: int, f: int, exclude: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    full = subsets(n, f)
    rows = failable_rows(full, exclude)
    rows = np.arange(full.shape[0]) if rows is None else rows
    idx = np.ascontiguousarray(full[rows])
    idx.setflags(write=False)
    rows.setflags(write=False)
    return idx, rows


def failable_subsets(n: int, f: int, exclude: tuple[int, ...] = ()
                     ) -> tuple[np.ndarray, np.ndarray | None]:
    """The f-subsets of range(n) without an index of ``exclude``, and their rows in the full list.

    Returns:
        (idx (C', f), rows (C',)): ``idx = subsets(n, f)[rows]``, lexicographic; with no
        exclusion ``(subsets(n, f), None)`` (the full list itself). Read-only.
    """
    if not exclude:
        return subsets(n, f), None
    return _failable(int(n), int(f), tuple(sorted(int(i) for i in exclude)))


__all__ = ["border", "failable_rows", "failable_subsets", "grow", "subsets"]
