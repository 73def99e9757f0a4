"""A map's workspace in meshcat: one coloured point per voxel, where the tip reaches it.

Each non-empty voxel is a point at its centre, in the robot's frame (where it is), coloured by
its best worst-case rho_1 (viridis, 0 to bound (9)) and half transparent, so that the robot,
drawn at its nominal configuration by :func:`.scene.populate`, shows through; the voxels are
one node of the scene, which meshcat's controls hide and show (Scene, ``<robot>_workspace``).
The robot is drawn as its generated chain, not its meshes (a Panda's meshes are 15 MB of the
page; ``meshes=True`` keeps them). Written as one standalone HTML page (meshcat's static
export, no server, no network).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.viewer import colors, export
from fault_tolerance.viewer.marks import compute_marks
from fault_tolerance.viewer.scene import (
    _chain_points,
    _frame_camera,
    node_name,
    populate,
)

#: Legend steps of the voxel colour scale (fractions of bound (9)).
STEPS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: The key's line for the links of a map page (drawn as the generated chain, by design).
MAP_LINKS = ("links: generated chain instead of the robot's meshes (a map page draws no "
             "meshes, to keep the page small)")
#: Opacity of the voxel points, and their size as a fraction of the voxel edge.
VOXEL_OPACITY, VOXEL_POINT = 0.45, 0.45


def _viridis(values: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    return np.asarray(colormaps["viridis"](np.clip(values, 0.0, 1.0)))[:, :3]


def _cloud(centers: np.ndarray, rgb: np.ndarray, size: float) -> Any:
    """A half-transparent point cloud (meshcat's PointsMaterial with opacity)."""
    import meshcat.geometry as g

    class _Material(g.PointsMaterial):
        def lower(self, object_data: Any) -> dict:
            return {**super().lower(object_data), "transparent": True,
                    "opacity": VOXEL_OPACITY, "depthWrite": False}

    return g.Points(g.PointsGeometry(centers.T.astype(np.float32), rgb.T.astype(np.float32)),
                    _Material(size=float(size)))


def workspace_html(result: Any, mech: Any, floor: bool = False, meshes: bool = False) -> str:
    """The standalone page: ``mech`` at q0 and the voxels of ``result`` as coloured points.

    Args:
        result: a :class:`~fault_tolerance.mapping.MapResult`.
        mech: the mapped mechanism.
        floor: colour by the best rho_1 above the dexterity floor instead.
        meshes: draw the robot's meshes (default: its generated chain, a small page).
    """
    ws = result.workspace
    vals = ws.best_floor if floor else ws.best
    keep = ~np.isnan(vals)
    bound = max(result.levels[0].bound, 1e-12)
    centers = ws.centers[keep]
    if ws.dims == 2:
        centers = np.c_[centers, np.zeros(len(centers))]
    if not meshes:
        mech = dataclasses.replace(mech, visual_model=None, collision_model=None)
    q0 = mech.check_q(None)
    marks = compute_marks(mech, q0, (), None)
    vis = export.recording_visualizer()
    info = populate(vis, mech, q0, marks, links="" if meshes else MAP_LINKS)
    root = node_name(str(mech.name))
    if len(centers):
        vis[f"/meshcat/{root}_workspace"].set_object(
            _cloud(centers, _viridis(vals[keep] / bound), VOXEL_POINT * ws.size))
        _frame_camera(vis, np.vstack([_chain_points(mech, q0), centers]), ws.size)
    steps = []
    for k, s in enumerate(STEPS):
        r, gr, b = (float(c) for c in _viridis(np.array([s]))[0][:3])
        steps.append((colors.Role(f"voxel{k}", "", (r, gr, b, 1.0), ""),
                      f"voxel: best rho_1 = {s * bound:.3f} ({s:.0%} of bound (9))"))
    note = (f"voxels where the tip reaches them ({ws.size:g} m, half transparent); hide them "
            f"in the controls: Scene, {root}_workspace")  # a note: no colour of its own
    extra = (*info.extra, *steps)
    return export.finish_html(vis.static_html(), f"{mech.name} map - fault-tolerance",
                              marks.legend_html(extra, notes=(note,)))


def write_workspace_html(result: Any, mech: Any, path: str | os.PathLike) -> Path:
    """Write :func:`workspace_html` to ``path`` atomically."""
    export.check_html_path(path)
    return export.write_html(path, workspace_html(result, mech))
