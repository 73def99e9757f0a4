"""The FTW of any redundant arm through the manifold engine: lattice, prefilter, measures.

Planar tasks (``planar-position``, ``planar`` at an ``orientation``) use squares, spatial
ones (``position``, ``spatial`` at an orientation) cubes; the lattice step is the
resolution. The measures are cell counts with the boundary-cell interval
(:func:`fault_tolerance.workspaces.result.cells_measure`) and the sequence on the nested
lattices 2h and 4h, which the finest evaluation contains.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.engine.progress import Progress
from fault_tolerance.sampling.box import JointBox
from fault_tolerance.workspaces.cells import evaluate_cells, lattice, prefilter
from fault_tolerance.workspaces.grid import neighbours_differ
from fault_tolerance.workspaces.reach import REACH_STARTS
from fault_tolerance.workspaces.result import PRE_FAILURE, Boundary, Cells, Parts, cells_measure

#: Task-space coordinates of the lattice per task (the rest is the orientation).
LATTICE_COORDS = {"planar-position": 2, "planar": 2, "position": 3, "spatial": 3}
#: Orientation values per task (none where the task has no orientation).
ORIENTATION_VALUES = {"planar-position": 0, "planar": 1, "position": 0, "spatial": 3}


def limits_box(limits: np.ndarray) -> JointBox:
    """A bounded joint box of (n, 2) limits (the prefilter samples inside it)."""
    n = limits.shape[0]
    return JointBox(lower=limits[:, 0].copy(), upper=limits[:, 1].copy(),
                    bounded=np.ones(n, dtype=bool), periodic=np.zeros(n, dtype=bool))


def cells_boundary(cells: Cells) -> Boundary:
    """The inside nodes next to an outside node, labelled by why that neighbour is outside.

    The neighbour is outside W(A) (label 0, pre-failure), or in W(A) and some joints fail
    there: the node is listed once per failing joint i (label i), so the boundary's shares
    count every joint that bounds the FTW there, not just the first.
    """
    inside = cells.inside
    b_in, _ = neighbours_differ(inside)
    fails = np.concatenate([~cells.pre[..., None], cells.pre[..., None] & ~cells.post],
                           axis=-1)  # (shape, n + 1): why a node is outside
    why = np.zeros(inside.shape + fails.shape[-1:], dtype=bool)
    found = np.zeros(inside.shape, dtype=bool)
    pad_in = np.pad(inside, 1, constant_values=False)
    pad_fails = np.pad(fails, [(1, 1)] * inside.ndim + [(0, 0)])
    pad_fails[..., PRE_FAILURE] |= ~np.pad(np.ones(inside.shape, dtype=bool), 1)
    core = tuple(slice(1, -1) for _ in inside.shape)
    for axis in range(inside.ndim):
        for shift in (-1, 1):
            out = ~np.roll(pad_in, shift, axis=axis)[core]
            take = b_in & out & ~found
            why[take] = np.roll(pad_fails, shift, axis=axis)[core][take]
            found |= take
    node, label = np.nonzero(why[b_in])
    return Boundary(points=cells.grid.points(b_in)[node], bound=label.astype(int))


def engine_parts(
    mech: Any, spec: Any, artificial: np.ndarray, physical_limits: np.ndarray,
    physical: str, step: float, orientation: np.ndarray | None, seeds: int, seed: int,
    workers: int | None, scheduler: str | None, progress: Progress | None,
) -> Parts:
    """The FTW, W(A) and post-failure measures at the nodes of the lattice of ``step``."""
    coords = LATTICE_COORDS[mech.task]
    planar = coords == 2
    source = physical_limits if planar else artificial
    box = limits_box(np.where(np.isfinite(source), source, np.sign(source) * np.pi))
    grid = lattice(mech, limits_box(np.where(np.isfinite(physical_limits), physical_limits,
                                             np.sign(physical_limits) * np.pi)),
                   step, coords, seed)
    candidates = prefilter(mech, box, grid, coords, seed)
    cells = evaluate_cells(mech, spec, grid, candidates, artificial[:, 0], artificial[:, 1],
                           physical, orientation, seeds, seed, workers, scheduler, progress)
    use = (f"{seeds} inverse-kinematics seeds per node" if mech.r == 1 else
           f"W(A) and the locked ends by inverse kinematics from {REACH_STARTS} starts per "
           f"node, {seeds} seeds for the sampled manifolds")
    notes = [f"manifold engine at {int(candidates.sum())} nodes of a {step:g} m lattice "
             f"({use})"]
    if mech.r >= 2:
        notes.append(f"r = {mech.r}: the joint ranges Theta_i are inner approximations "
                     "(climbs and sampled manifolds, ends at local extremes), so the FTW is "
                     "conservative")
    if planar and mech.r >= 2:
        notes.append("the post-failure flags are tested at the nodes in W(A) only: the "
                     "post-failure measures cover W(A)")
    if not planar:
        notes.append("nodes outside the sampled pre-failure workspace W(A) are not tested: "
                     "the post-failure measures cover the tested nodes only")
    post = tuple(cells_measure(grid, cells.post[..., i] & cells.reachable)
                 for i in range(mech.n))
    return Parts(ftw=cells_measure(grid, cells.inside), pre=cells_measure(grid, cells.pre),
                 post=post, boundary=cells_boundary(cells), cells=cells, notes=tuple(notes))


__all__ = ["LATTICE_COORDS", "ORIENTATION_VALUES", "cells_boundary",
           "engine_parts", "limits_box"]
