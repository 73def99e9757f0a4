"""The integer lattice of a per-point map's cells: indices, face neighbours, children.

A cell of edge ``size`` is [i, i + 1) x size on each free axis (the sampled map's voxels);
its integer index is i. The free axes are x, y (a planar task) or x, y, z, without the axis
of a slice (whose cells all lie on one plane). The cells of edge size / 2 inside cell i are
2 i + {0, 1} on each free axis, so the grids of a map (edges cell x 2^k) nest exactly.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fault_tolerance.mapping.optimal.settings import AXES

__all__ = ["cell_centres", "cell_index", "cell_lookup", "children", "free_axes",
           "neighbour_differs", "region_fraction"]

#: Indices per axis a packed key holds (+-2^20, as the sampled map's voxel keys).
_OFFSET = 1 << 20
_SPAN = np.int64(1 << 21)


def free_axes(dims: int, slice_: tuple[str, float] | None) -> np.ndarray:
    """The axes the cells tile: x, y (dims 2) or x, y, z, without a slice's axis."""
    skip = None if slice_ is None else AXES.index(slice_[0])
    return np.array([k for k in range(dims) if k != skip], dtype=np.int64)


def cell_index(centres: np.ndarray, size: float, axes: np.ndarray) -> np.ndarray:
    """(V, len(axes)) integer indices of the cells with these centres (metres)."""
    return np.floor(np.asarray(centres, dtype=float)[:, axes] / size).astype(np.int64)


def cell_centres(index: np.ndarray, size: float, axes: np.ndarray,
                 slice_: tuple[str, float] | None) -> np.ndarray:
    """(V, 3) centres of the cells ``index`` (z = 0 for a planar task; a slice's value)."""
    out = np.zeros((len(index), 3))
    out[:, axes] = (index + 0.5) * size
    if slice_ is not None:
        out[:, AXES.index(slice_[0])] = slice_[1]
    return out


def children(index: np.ndarray) -> np.ndarray:
    """(V * 2^d, d) the cells of half the edge inside each cell, cell by cell."""
    d = index.shape[1]
    corners = np.stack(np.meshgrid(*[np.arange(2)] * d, indexing="ij"), -1).reshape(-1, d)
    return (2 * index[:, None, :] + corners[None]).reshape(-1, d)


def _keys(index: np.ndarray) -> np.ndarray:
    """Packed int64 keys of integer cells (V, d), d <= 3."""
    key = np.zeros(len(index), dtype=np.int64)
    for k in range(index.shape[1]):
        key = key * _SPAN + (index[:, k] + _OFFSET)
    return key


def cell_lookup(index: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The lookup of cells in ``index`` (V, d; distinct integer cells), sorted once.

    ``lookup(query)``: (Q,) the row of ``index`` holding each cell of ``query`` (Q, d), -1
    where none does (packed keys and a binary search).
    """
    keys = _keys(index)
    order = np.argsort(keys, kind="stable")
    ordered = keys[order]

    def lookup(query: np.ndarray) -> np.ndarray:
        if not len(index):
            return np.full(len(query), -1, dtype=np.int64)
        nk = _keys(query)
        pos = np.minimum(np.searchsorted(ordered, nk), len(ordered) - 1)
        return np.where(ordered[pos] == nk, order[pos], -1).astype(np.int64)

    return lookup


def neighbour_differs(index: np.ndarray, value: np.ndarray, among: np.ndarray | None = None,
                      absent: bool | None = None) -> np.ndarray:
    """(V,) True where a face neighbour of a cell has the other ``value``.

    Args:
        index: (V, d) distinct integer cells.
        value: (V,) bool per cell.
        among: (V,) the cells that count as neighbours (None: all).
        absent: the value of a neighbour that is not among them (None: it does not count).
    """
    value = np.asarray(value, dtype=bool)
    among = np.ones(len(index), dtype=bool) if among is None else np.asarray(among, bool)
    out = np.zeros(len(index), dtype=bool)
    if not len(index):
        return out
    find = cell_lookup(index)
    for k in range(index.shape[1]):
        for step in (1, -1):
            moved = index.copy()
            moved[:, k] += step
            at = find(moved)
            j = np.maximum(at, 0)
            found = (at >= 0) & among[j]
            out |= found & (value[j] != value)
            if absent is not None:
                out |= ~found & (value != absent)
    return out


def region_fraction(index: np.ndarray, reachable: np.ndarray, above: np.ndarray,
                    judged: np.ndarray | None = None) -> tuple[float, float, int]:
    """(fraction, stated error, boundary cells) of the reachable cells that are ``above``.

    Cells of one edge, each judged at its centre: only the cells a boundary crosses can be
    misjudged, each by at most its volume. The stated error is half the region's boundary
    cells (reachable, with a reachable face neighbour on the other side; misjudged cells on
    either side partly cancel, so this bounds the error once the boundary is resolved) plus
    the workspace boundary's share: half its cells (a candidate cell whose face neighbour's
    reachability differs, cells off the lattice unreachable) shift the reachable volume,
    which moves the fraction by the fraction times the relative shift. Over the reachable
    cells; NaN without one.

    Args:
        index: (V, d) distinct integer cells (the candidates).
        reachable: (V,) reachable cells.
        above: (V,) cells whose best rho_1 reaches the level (read where reachable).
        judged: (V,) for a composite (:mod:`.adapt`), how many halvings coarser than these
            cells each one's values were judged (0: at its own centre). A boundary cell
            judged coarser counts with the whole cell it was judged in (once, however many
            of its cells lie on the boundary). None: all 0.
    """
    reachable = np.asarray(reachable, dtype=bool)
    R = int(reachable.sum())
    if R == 0:
        return float("nan"), float("nan"), 0
    up = np.asarray(above, dtype=bool) & reachable
    edge = reachable & neighbour_differs(index, up, among=reachable)
    reach_edge = neighbour_differs(index, reachable, absent=False)
    fraction = float(up.sum()) / R
    error = 0.5 * (_judged_volume(index, edge, judged)
                   + fraction * _judged_volume(index, reach_edge, judged)) / R
    return fraction, error, int(edge.sum())


def _judged_volume(index: np.ndarray, edge: np.ndarray, judged: np.ndarray | None) -> float:
    """Volume, in cells of ``index``'s edge, of the distinct judged cells holding an edge cell."""
    if judged is None or not edge.any():
        return float(edge.sum())
    up = np.asarray(judged, dtype=np.int64)[edge]
    ancestors = index[edge] >> up[:, None]  # floor(i / 2^k), negative indices included
    distinct = np.unique(np.column_stack([ancestors, up]), axis=0)
    return float(np.sum(2.0 ** (index.shape[1] * distinct[:, -1])))
