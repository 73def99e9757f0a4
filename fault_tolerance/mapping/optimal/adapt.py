"""Adaptive refinement of a per-point map's boundary cells (``map --optimize --adapt N``).

Each cell of a grid is judged at its centre, so only the cells that a boundary crosses can
be misjudged: the region's boundary (a reachable cell with a reachable face neighbour on
the other side of the level) and the workspace's (a candidate cell with a face neighbour
whose reachability differs; cells that are not candidates are unreachable). A refinement
level splits exactly the region's boundary cells of the previous level (and the
workspace's, with ``adapt_workspace``) into 2^d cells of half the edge,
evaluates the new cells like any grid's, and keeps every other cell whole: the
region fraction of the composite (every cell weighted by its volume) is the fraction the
uniform grid of the finer edge would give wherever the cells kept whole are all on one
side of both boundaries, at the cost of the boundary cells only. After a split, a cell kept
whole that now touches a split neighbour of the other class is on the boundary at the next
level and is split then.

The composite is held as a uniform lattice of the finest edge (:class:`Leaves`): a cell
kept whole stands as its 2^d children, each carrying its value (so the fraction and the
boundary test are those of a uniform grid), and only the evaluated cells' values and
configurations are kept in the :class:`~.result.Refinement`. Each cell remembers how much coarser
the cell its values were judged in is, so that the stated error counts a boundary cell kept
whole with its whole volume (:func:`.lattice.region_fraction`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.mapping.optimal.lattice import children, neighbour_differs, region_fraction

__all__ = ["Leaves", "split_cells"]


@dataclass(frozen=True, eq=False)
class Leaves:
    """The composite lattice of a level: every cell at one edge, evaluated or inherited.

    Attributes:
        size: cell edge, metres.
        index: (V, d) integer cells (:mod:`.lattice`).
        reachable: (V,) reachable (judged at the cell's own centre or its ancestor's).
        above: (V,) best rho_1 >= the level (likewise).
        judged: (V,) halvings between the cell and the cell its values were judged at (0:
            evaluated at its own centre).
    """

    size: float
    index: np.ndarray
    reachable: np.ndarray
    above: np.ndarray
    judged: np.ndarray

    @classmethod
    def of_grid(cls, size: float, index: np.ndarray, reachable: np.ndarray,
                above: np.ndarray) -> Leaves:
        """The leaves of a uniform grid: every cell judged at its own centre."""
        return cls(size=size, index=index, reachable=reachable, above=above,
                   judged=np.zeros(len(index), dtype=np.int64))

    def fraction(self) -> tuple[float, float, int]:
        """(fraction, stated error, boundary cells), as :func:`.lattice.region_fraction`."""
        return region_fraction(self.index, self.reachable, self.above, self.judged)

    def refined(self, split: np.ndarray, reachable: np.ndarray, above: np.ndarray
                ) -> Leaves:
        """The next level: every cell halved.

        The children of the ``split`` cells take the evaluated ``reachable`` and ``above``
        (in :func:`.lattice.children` order); the others take their parent's.
        """
        per = 2 ** self.index.shape[1]
        index = children(self.index)
        parent = np.repeat(np.arange(len(self.index)), per)
        mine = np.repeat(split, per)
        reach = self.reachable[parent].copy()
        up = self.above[parent].copy()
        judged = self.judged[parent] + 1
        reach[mine], up[mine], judged[mine] = reachable, above, 0
        return Leaves(size=0.5 * self.size, index=index, reachable=reach, above=up,
                      judged=judged)


def split_cells(leaves: Leaves, workspace: bool = True) -> np.ndarray:
    """(V,) the cells on the region's boundary, and on the workspace's with ``workspace``.

    Without ``workspace`` the reachable volume (the fraction's denominator) stays as the
    cells it was judged in resolve it, and its share of the stated error with it.
    """
    region_edge = leaves.reachable & neighbour_differs(
        leaves.index, leaves.above & leaves.reachable, among=leaves.reachable)
    if workspace:
        region_edge |= neighbour_differs(leaves.index, leaves.reachable, absent=False)
    return region_edge
