"""Figures of a per-point optimal map: the cells' best rho_1 and the fraction per grid."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.plots.map import projection

__all__ = ["optimal_figure"]

_AXES = "xyz"


def _views(res: Any) -> list[tuple[tuple[int, int], str]]:
    """The planes drawn: the slice's plane, or top and side views (max over the other)."""
    if res.dims == 2:
        return [((0, 1), "plane")]
    if res.slice is not None:
        a, b = (k for k in range(3) if _AXES[k] != res.slice[0])
        return [((a, b), f"slice {res.slice[0]} = {res.slice[1]:g} m")]
    return [((0, 1), "top view (max over z)"), ((0, 2), "side view (max over y)")]


def optimal_figure(res: Any, title: str = "") -> Any:
    """The best worst-case rho_1 per cell (empty: unreachable) and the fraction per grid."""
    from matplotlib.figure import Figure

    views = _views(res)
    fig = Figure(figsize=(5.2 * (len(views) + 1), 4.6), layout="constrained")
    axes = fig.subplots(1, len(views) + 1)
    g = res.grid
    image = None
    for (pair, name), ax in zip(views, axes):
        img, extent = projection(g.centres, g.best, g.size, pair)
        image = ax.imshow(img, origin="lower", extent=extent, vmin=0, vmax=res.bound,
                          cmap="viridis", interpolation="nearest")
        ax.set_xlabel(f"{_AXES[pair[0]]} (m)")
        ax.set_ylabel(f"{_AXES[pair[1]]} (m)")
        ax.set_aspect("equal")
        ax.set_title(f"best worst-case ρ₁ per {g.size:g} m cell, {name}", fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=list(axes[:-1]), label="ρ₁ (top: bound (9)); empty: unreachable",
                     shrink=0.85)
    ax = axes[-1]
    seq = res.sequence
    sizes = np.array([gr.size for gr in seq])
    frac = np.array([gr.fraction for gr in seq])
    err = np.array([gr.error for gr in seq])
    uniform = len(res.grids)
    ax.errorbar(sizes[:uniform], 100 * frac[:uniform], yerr=100 * err[:uniform], marker="o",
                capsize=4, label="uniform grids")
    if len(seq) > uniform:
        k = uniform - 1  # the adaptive levels continue from the finest grid
        ax.errorbar(sizes[k:], 100 * frac[k:], yerr=100 * err[k:], marker="s", capsize=4,
                    linestyle="--", label="adaptive (boundary cells split)")
        ax.legend(fontsize=8, loc="best")
    ax.set_xscale("log")
    ax.invert_xaxis()
    ax.set_xlabel("cell edge (m)")
    ax.set_ylabel(f"% of reachable cells with ρ₁ ≥ {res.threshold:g} × bound")
    ax.set_title("region fraction over the grids (± stated error)", fontsize=9)
    ax.grid(alpha=0.3)
    fig.suptitle(title or f"{res.robot}: per-point optimal map ({res.task}, {res.method})",
                 fontsize=11)
    return fig
