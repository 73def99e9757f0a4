"""Cells of the task space: a node lattice, nested coarser lattices, measures with an interval.

The nodes are the points k h (k integer) of a box; each node stands for the square (cube)
of side h around it. A set known at the nodes (a boolean array over the lattice) has the
estimate N h^d, and an interval from its boundary cells: the cells inside with a neighbour
outside may be partly outside, the cells outside with a neighbour inside partly inside,
so the set's measure lies in [(N - B_in) h^d, (N + B_out) h^d] when the boundary is
resolved (the interval is an estimate, not a proof: a feature smaller than a cell can
fall between nodes). The nodes with even k form the lattice of step 2h, so the
sequence h, 2h, 4h needs no extra evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Grid:
    """A lattice of nodes k h, k in [first, first + shape) per axis.

    Attributes:
        step: h (m).
        first: (d,) integer index of the first node per axis.
        shape: (d,) nodes per axis.
    """

    step: float
    first: np.ndarray
    shape: tuple[int, ...]

    @property
    def dims(self) -> int:
        """2 (squares) or 3 (cubes)."""
        return len(self.shape)

    def axes(self) -> list[np.ndarray]:
        """The node coordinates along each axis."""
        return [(self.first[i] + np.arange(self.shape[i])) * self.step
                for i in range(self.dims)]

    def points(self, mask: np.ndarray | None = None) -> np.ndarray:
        """(C, d) the nodes (where ``mask``, a boolean array of ``shape``), in C order."""
        mesh = np.meshgrid(*self.axes(), indexing="ij")
        pts = np.stack([m.ravel() for m in mesh], axis=1)
        return pts if mask is None else pts[np.asarray(mask).ravel()]

    def index_of(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(flat index (P,), inside the lattice (P,)) of the nodes nearest to ``points``."""
        k = np.rint(np.asarray(points, float) / self.step).astype(np.int64) - self.first
        ok = np.all((k >= 0) & (k < np.array(self.shape)), axis=1)
        flat = np.ravel_multi_index(tuple(np.clip(k, 0, np.array(self.shape) - 1).T),
                                    self.shape)
        return flat, ok

    def coarse(self, level: int) -> tuple[slice, ...]:
        """The slices of the nodes of the lattice of step 2^level h (even indices...)."""
        f = 2**level
        return tuple(slice(int((-self.first[i]) % f), None, f) for i in range(self.dims))


def box_grid(lower: np.ndarray, upper: np.ndarray, step: float) -> Grid:
    """The lattice of step ``step`` covering the box [lower, upper] (one node of margin)."""
    first = np.floor(np.asarray(lower, float) / step).astype(np.int64) - 1
    last = np.ceil(np.asarray(upper, float) / step).astype(np.int64) + 1
    return Grid(step=float(step), first=first, shape=tuple(int(v) for v in last - first + 1))


def neighbours_differ(inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(boundary cells inside, boundary cells outside): a face neighbour is on the other side.

    Cells beyond the lattice count as outside.
    """
    pad = np.pad(inside, 1, constant_values=False)
    any_out = np.zeros(inside.shape, dtype=bool)
    any_in = np.zeros(inside.shape, dtype=bool)
    core = tuple(slice(1, -1) for _ in inside.shape)
    for axis in range(inside.ndim):
        for shift in (-1, 1):
            nb = np.roll(pad, shift, axis=axis)[core]
            any_out |= ~nb
            any_in |= nb
    return inside & any_out, ~inside & any_in


def cell_measure(inside: np.ndarray, step: float) -> tuple[float, float, float]:
    """(estimate, lower, upper) of the measure of a set known at the nodes (m^d)."""
    cell = step ** inside.ndim
    b_in, b_out = neighbours_differ(inside)
    n = int(inside.sum())
    return n * cell, (n - int(b_in.sum())) * cell, (n + int(b_out.sum())) * cell


__all__ = ["Grid", "box_grid", "cell_measure", "neighbours_differ"]
