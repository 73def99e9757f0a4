"""A failure-tolerant workspace in meshcat: the arm, the FTW cells around it, its limits.

The arm is drawn at the middle of its artificial limits; each FTW cell is a green point at
its node (in place: the tip reaches it), the pre-failure workspace W(A) a sparser grey
cloud. The legend lists each joint's artificial range next to its number (the numbers
drawn at the joints). One standalone HTML page (meshcat's static export).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.viewer import colors, export
from fault_tolerance.viewer.marks import compute_marks
from fault_tolerance.viewer.scene import _chain_points, _frame_camera, node_name, populate

#: Most grey points of W(A) drawn (a random-free thinning: every k-th cell).
PRE_POINTS = 20_000
FTW_ROLE = colors.Role("ftw", "green", (0.17, 0.63, 0.17, 1.0), "FTW cell")
PRE_ROLE = colors.Role("pre", "light grey", (0.75, 0.75, 0.75, 1.0),
                       "pre-failure workspace W(A) cell")


def _cloud(points: np.ndarray, rgba: tuple[float, ...], size: float) -> Any:
    import meshcat.geometry as g

    pts = np.c_[points, np.zeros(len(points))] if points.shape[1] == 2 else points
    col = np.tile(np.asarray(rgba[:3], dtype=np.float32), (len(pts), 1))
    return g.PointCloud(position=pts.T.astype(np.float32), color=col.T, size=size)


def ftw_html(result: Any, mech: Any) -> str:
    """The standalone page of an :class:`~fault_tolerance.workspaces.FTWResult` and its arm."""
    cells = result.cells
    q = np.clip(result.artificial.mean(axis=1), mech.lower, mech.upper)
    vis = export.recording_visualizer()
    info = populate(vis, mech, q, compute_marks(mech, q, (), None))
    root = node_name(str(mech.name))
    step = cells.grid.step
    ftw_pts = cells.grid.points(cells.inside)
    pre_pts = cells.grid.points(cells.pre & ~cells.inside)
    pre_pts = pre_pts[:: max(1, len(pre_pts) // PRE_POINTS)]
    if len(ftw_pts):
        vis[f"/meshcat/{root}_ftw"].set_object(_cloud(ftw_pts, FTW_ROLE.rgba, 0.8 * step))
    if len(pre_pts):
        vis[f"/meshcat/{root}_pre"].set_object(_cloud(pre_pts, PRE_ROLE.rgba, 0.4 * step))
    shown = [p if p.shape[1] == 3 else np.c_[p, np.zeros(len(p))] for p in (ftw_pts, pre_pts)
             if len(p)]
    _frame_camera(vis, np.vstack([_chain_points(mech, q), *shown]), step)
    limits = [(colors.LABEL, f"joint {k + 1} ({name}): artificial range "
                             f"[{a:.3f}, {b:.3f}] rad")
              for k, (name, (a, b)) in enumerate(zip(result.joint_names, result.artificial))]
    unit = result.unit.replace("^2", "²").replace("^3", "³")
    extra = (*info.extra, (FTW_ROLE, f"FTW cell ({result.ftw.value:.4g} {unit} in all)"),
             (PRE_ROLE, "pre-failure workspace W(A) cell"), *limits)
    return export.finish_html(vis.static_html(), f"{mech.name} FTW - fault-tolerance",
                              compute_marks(mech, q, (), None).legend_html(extra))


def write_ftw_html(result: Any, mech: Any, path: str | os.PathLike) -> Path:
    """Write :func:`ftw_html` to ``path`` atomically."""
    export.check_html_path(path)
    return export.write_html(path, ftw_html(result, mech))


__all__ = ["ftw_html", "write_ftw_html"]
