"""Figures of a map: CDFs against bound (9), criticality, workspace views (render only).

The workspace panels are projections: each cell shows the best worst-case rho_1 of the
voxels that project to it (max over the collapsed axis).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def projection(centers: np.ndarray, values: np.ndarray, size: float, axes: tuple[int, int]
               ) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """Max of ``values`` over the voxels that project to each cell of the plane ``axes``.

    Returns:
        (image (rows = second axis, cols = first axis), NaN where empty; extent for imshow).
    """
    a, b = axes
    ia = np.round(centers[:, a] / size - 0.5).astype(int)
    ib = np.round(centers[:, b] / size - 0.5).astype(int)
    if ia.size == 0:
        return np.full((1, 1), np.nan), (0.0, 1.0, 0.0, 1.0)
    img = np.full((ib.max() - ib.min() + 1, ia.max() - ia.min() + 1), np.nan)
    np.fmax.at(img, (ib - ib.min(), ia - ia.min()), values)
    extent = (ia.min() * size, (ia.max() + 1) * size, ib.min() * size, (ib.max() + 1) * size)
    return img, extent


def map_figure(result: Any, title: str = "") -> Any:
    """2 x 2 panels: CDFs per f with bound (9); criticality per joint; two workspace views."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8.4), layout="constrained")
    ax_cdf, ax_joint, ax_top, ax_side = fig.subplots(2, 2).ravel()
    for lvl in result.levels:
        x, F = lvl.cdf()
        line = ax_cdf.plot(x, F, lw=1.4, label=f"f = {lvl.f}: mean {lvl.mean:.3f}")[0]
        ax_cdf.axvline(lvl.bound, color=line.get_color(), ls="--", lw=1)
    ax_cdf.set_xlabel("worst-case ρ")
    ax_cdf.set_ylabel("fraction of configurations ≤ ρ")
    ax_cdf.set_xlim(0, max(0.05, max(lvl.bound for lvl in result.levels) * 1.1))
    ax_cdf.set_title("CDF of the worst-case ρ (dashed: bound (9))", fontsize=10)
    ax_cdf.legend(fontsize=8, loc="lower right")
    if getattr(result, "failure_models", None) is not None:
        from fault_tolerance.plots.failures import add_map_failure_cdfs

        add_map_failure_cdfs(ax_cdf, result.failure_models)

    n = result.n
    x = np.arange(n)
    worst1 = result.levels[0].worst_fraction
    ax_joint.bar(x - 0.2, worst1, width=0.4, color="#1f77b4", label="worst single failure")
    ax_joint.bar(x + 0.2, result.critical_fraction, width=0.4, color="#d62728",
                 label="critical (ρ = 0 alone)")
    ax_joint.set_xticks(x, result.joint_names, rotation=45, ha="right", fontsize=8)
    ax_joint.set_ylabel("fraction of configurations")
    ax_joint.set_title("which joint is the weak one", fontsize=10)
    tallest = max(float(np.max(worst1)), float(np.max(result.critical_fraction)), 1e-12)
    ax_joint.set_ylim(0, tallest * 1.45)  # the legend above every bar
    ax_joint.legend(fontsize=8, loc="upper right")
    if getattr(result, "failure_models", None) is not None:
        from fault_tolerance.plots.failures import add_map_free_criticality

        add_map_free_criticality(ax_joint, result.failure_models)

    ws = result.workspace
    vmax = max(result.levels[0].bound, 1e-9)
    if ws.dims == 3:
        views = [((0, 1), ax_top, "x (m)", "y (m)", ws.best, "best", "top view (max over z)"),
                 ((0, 2), ax_side, "x (m)", "z (m)", ws.best, "best", "side view (max over y)")]
    else:
        views = [((0, 1), ax_top, "x (m)", "y (m)", ws.best, "best", "plane"),
                 ((0, 1), ax_side, "x (m)", "y (m)", ws.mean, "mean", "plane")]
    image = None
    for axes, ax, xl, yl, values, what, name in views:
        img, extent = projection(ws.centers, values, ws.size, axes)
        image = ax.imshow(img, origin="lower", extent=extent, vmin=0, vmax=vmax,
                          cmap="viridis", interpolation="nearest")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_aspect("equal")
        ax.set_title(f"{what} worst-case ρ₁ per voxel, {name}", fontsize=10)
    if image is not None:
        fig.colorbar(image, ax=[v[1] for v in views], label="ρ₁ (top: bound (9))", shrink=0.8)
    fig.suptitle(title or f"{result.robot}: {result.samples} configurations", fontsize=11)
    return fig
