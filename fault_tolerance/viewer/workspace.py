"""A map's workspace in meshcat: one coloured point per voxel, beside the robot at q0.

Each non-empty voxel is a point at its centre coloured by its best worst-case rho_1
(viridis, 0 to bound (9)). The robot is drawn by :func:`.scene.populate` at its nominal
configuration; the voxel cloud is shifted along +y by the workspace width plus a margin
(printed in the legend), so that neither hides the other. Written as one standalone HTML
page (meshcat's static export, no server, no network).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.viewer import colors, export
from fault_tolerance.viewer.marks import compute_marks
from fault_tolerance.viewer.scene import _chain_points, _frame_camera, node_name, populate

#: Legend steps of the voxel colour scale (fractions of bound (9)).
STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)


def _viridis(values: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    return np.asarray(colormaps["viridis"](np.clip(values, 0.0, 1.0)))[:, :3]


def workspace_html(result: Any, mech: Any, floor: bool = False) -> str:
    """The standalone page: ``mech`` at q0 and the voxels of ``result`` as coloured points.

    Args:
        result: a :class:`~fault_tolerance.mapping.MapResult`.
        mech: the mapped mechanism (its geometry is drawn).
        floor: colour by the best rho_1 above the dexterity floor instead.
    """
    import meshcat.geometry as g

    ws = result.workspace
    vals = ws.best_floor if floor else ws.best
    keep = ~np.isnan(vals)
    bound = max(result.levels[0].bound, 1e-12)
    centers = ws.centers[keep]
    if ws.dims == 2:
        centers = np.c_[centers, np.zeros(len(centers))]
    q0 = mech.check_q(None)
    marks = compute_marks(mech, q0, (), None)
    vis = export.recording_visualizer()
    info = populate(vis, mech, q0, marks)
    root = node_name(str(mech.name))
    shift = np.zeros(3)
    if len(centers):
        chain = _chain_points(mech, q0)
        lo, hi = centers.min(axis=0), centers.max(axis=0)
        margin = 0.15 * float(np.max(hi - lo)) + ws.size
        shift[1] = max(chain[:, 1].max(), 0.0) - lo[1] + margin
        centers = centers + shift
        cloud = g.PointCloud(position=centers.T.astype(np.float32),
                             color=_viridis(vals[keep] / bound).T.astype(np.float32),
                             size=float(0.6 * ws.size))
        vis[f"/meshcat/{root}_workspace"].set_object(cloud)
        _frame_camera(vis, np.vstack([chain, centers]), ws.size)
    steps = []
    for k, s in enumerate(STEPS):
        r, gr, b = (float(c) for c in _viridis(np.array([s]))[0][:3])
        steps.append((colors.Role(f"voxel{k}", "", (r, gr, b, 1.0), ""),
                      f"voxel: best rho_1 = {s * bound:.3f} ({s:.0%} of bound (9))"))
    steps.append((colors.LABEL, f"voxels drawn beside the robot: shifted {shift[1]:.2f} m "
                                "along +y from where the tip reaches them"))
    extra = (*info.extra, *steps)
    return export.finish_html(vis.static_html(), f"{mech.name} map - fault-tolerance",
                              marks.legend_html(extra))


def write_workspace_html(result: Any, mech: Any, path: str | os.PathLike) -> Path:
    """Write :func:`workspace_html` to ``path`` atomically."""
    export.check_html_path(path)
    return export.write_html(path, workspace_html(result, mech))
