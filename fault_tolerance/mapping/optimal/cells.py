"""The cells of a per-point optimal map and their task targets.

Candidate cells are the cells (the sampled map's voxels, or squares for a planar task)
that hold the tip of at least one of ``samples`` joint-space samples (the map's Sobol
samples of the same seed), grown by one cell across each face so that a thin part of the
workspace is not lost between samples; whether a cell is reachable (with the orientation)
is decided later by inverse kinematics. With a slice the cells are those of one plane,
their centres on it. A cell's target is its centre and, per task, the orientation: fixed,
or one per sampled roll about a tool axis.
"""

from __future__ import annotations

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.mapping.optimal.settings import AXES, OptimalSettings
from fault_tolerance.mapping.voxels import voxel_keys
from fault_tolerance.robot.mechanism import Mechanism
from fault_tolerance.robot.task import target_numbers
from fault_tolerance.sampling.box import joint_box
from fault_tolerance.sampling.points import CHUNK_SIZE, chunk_configurations, chunk_count

__all__ = ["candidate_cells", "cell_targets", "region_tips", "tool_rotations"]


def region_tips(mech: Mechanism, samples: int, seed: int) -> np.ndarray:
    """(samples, 3) tip positions of the map's joint-space samples (seed, chunks of 2^15)."""
    box = joint_box(mech)
    parts = [mech.tip_positions(chunk_configurations(box.lower, box.upper, seed, c,
                                                     CHUNK_SIZE, samples))
             for c in range(chunk_count(samples, CHUNK_SIZE))]
    return np.concatenate(parts)


def _grow(index: np.ndarray, faces: bool = True) -> np.ndarray:
    """The integer cells (K, d) and their neighbours, without repeats, sorted.

    ``faces``: the 2d neighbours across a face; else all 3^d - 1.
    """
    d = index.shape[1]
    if faces:
        steps = np.vstack([np.zeros((1, d), dtype=np.int64),
                           np.eye(d, dtype=np.int64), -np.eye(d, dtype=np.int64)])
    else:
        steps = np.stack(np.meshgrid(*[np.arange(-1, 2)] * d, indexing="ij"),
                         -1).reshape(-1, d)
    return np.unique((index[:, None, :] + steps[None]).reshape(-1, d), axis=0)


def candidate_cells(tips: np.ndarray, size: float, dims: int,
                    slice_: tuple[str, float] | None = None) -> np.ndarray:
    """(V, 3) centres of the candidate cells, metres (z = 0 for a planar task).

    Args:
        tips: (B, 3) sampled tip positions.
        size: cell edge, metres.
        dims: 3 (cubes) or 2 (squares in x, y).
        slice_: (axis, value): the cells of that plane (tips within half a cell of it),
            centred on it.
    """
    tips = np.asarray(tips, dtype=float)[:, :dims]
    keep = np.arange(dims)
    if slice_ is not None:
        axis = AXES.index(slice_[0])
        near = np.abs(tips[:, axis] - slice_[1]) <= 0.5 * size
        keep = np.array([k for k in range(dims) if k != axis])
        tips = tips[near]
    index = np.floor(tips[:, keep] / size).astype(np.int64)
    cells = _grow(np.unique(index, axis=0)) if len(index) else index
    centres = np.zeros((len(cells), 3))
    centres[:, keep] = (cells + 0.5) * size
    if slice_ is not None:
        centres[:, AXES.index(slice_[0])] = slice_[1]
    order = np.argsort(voxel_keys(centres[:, :dims], size), kind="stable")
    return centres[order]


def tool_rotations(axis: np.ndarray, rolls: int) -> np.ndarray:
    """(rolls, 3, 3) rotations whose z axis is ``axis``, at rolls 0, 2 pi / rolls, ..."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    base = np.column_stack([x, y, z])
    psi = 2 * np.pi * np.arange(rolls) / rolls
    c, s = np.cos(psi), np.sin(psi)
    Rz = np.zeros((rolls, 3, 3))
    Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1], Rz[:, 2, 2] = c, -s, s, c, 1.0
    return base[None] @ Rz


def cell_targets(centres: np.ndarray, task: str, settings: OptimalSettings
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(targets (T, k), cell of each target (T,), roll of each target (T,), rad).

    One target per cell, or ``settings.rolls`` per cell with a tool axis.
    """
    V = len(centres)
    cell = np.arange(V)
    roll = np.zeros(V)
    if task in ("position", "planar-position"):
        return centres[:, : 3 if task == "position" else 2].copy(), cell, roll
    if task == "planar":
        phi = present(settings.orientation, "a planar-pose cell has its orientation")[0]
        return np.column_stack([centres[:, :2], np.full(V, phi)]), cell, roll
    if settings.orientation is not None:
        return np.column_stack([centres, np.tile(settings.orientation, (V, 1))]), cell, roll
    k = settings.rolls
    rots = np.tile(tool_rotations(np.asarray(settings.tool_axis), k), (V, 1, 1))
    psi = 2 * np.pi * np.arange(k) / k
    targets = target_numbers("spatial", np.repeat(centres, k, axis=0), rots, np.zeros(V * k))
    return targets, np.repeat(cell, k), np.tile(psi, V)
