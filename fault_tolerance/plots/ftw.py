"""Figures of a failure-tolerant workspace (render only: every number comes from ``ft.ftw``).

Planar: the FTW (filled) over the pre-failure workspace W(A) (grey), each joint's
post-failure part outlined in the joint's colour, the boundary points coloured by what
bounds the FTW there. Spatial: the same as top (x-y) and side (x-z) projections. A
second panel draws each joint's artificial range inside its physical range, and the
optima of an optimization.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Colour of the pre-failure workspace and of its part of the boundary.
PRE_COLOUR = "#7f7f7f"
FTW_COLOUR = "#2ca02c"


def joint_colour(i: int) -> str:
    """The colour of joint i (0-based): tab10 after green, which the FTW uses."""
    palette = ["#1f77b4", "#d62728", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
               "#bcbd22", "#7f7f7f"]
    return palette[i % len(palette)]


def _plane(ax: Any, res: Any, axes: tuple[int, int] | None) -> None:
    """One view: W(A) grey, the FTW green, the post-failure outlines, the boundary points."""
    cells = res.cells
    xs = cells.grid.axes()
    if axes is None:  # planar
        pre, ftw = cells.pre, cells.inside
        post = [cells.post[..., i] & cells.reachable for i in range(res.n)]
        a, b = xs
    else:  # a projection of the cubes: any along the collapsed axis
        drop = ({0, 1, 2} - set(axes)).pop()
        pre, ftw = cells.pre.any(axis=drop), cells.inside.any(axis=drop)
        post = [(cells.post[..., i] & cells.reachable).any(axis=drop) for i in range(res.n)]
        a, b = xs[axes[0]], xs[axes[1]]
    extent = (a[0], a[-1], b[0], b[-1])
    ax.imshow(np.where(pre, 0.35, np.nan).T, origin="lower", extent=extent, cmap="Greys",
              vmin=0, vmax=1, interpolation="nearest")
    ax.imshow(np.where(ftw, 1.0, np.nan).T, origin="lower", extent=extent,
              cmap="Greens", vmin=0, vmax=1.2, interpolation="nearest")
    A, B = np.meshgrid(a, b, indexing="ij")
    for i, p in enumerate(post):
        if p.any() and not p.all():
            ax.contour(A, B, p.astype(float), levels=[0.5], colors=[joint_colour(i)],
                       linewidths=1.2)
        ax.plot([], [], color=joint_colour(i), label=f"post-failure, {res.joint_names[i]}")
    bnd = res.boundary
    if axes is None and bnd.points.size:
        cols = [PRE_COLOUR] + [joint_colour(i) for i in range(res.n)]
        ax.scatter(bnd.points[:, 0], bnd.points[:, 1], s=2,
                   c=[cols[k] for k in bnd.bound], zorder=3)
    ax.plot([], [], color=PRE_COLOUR, lw=6, alpha=0.4, label="pre-failure W(A)")
    ax.plot([], [], color=FTW_COLOUR, lw=6, label="FTW")
    ax.set_aspect("equal")


def _limits_panel(ax: Any, res: Any) -> None:
    """Each joint's physical range (grey) and artificial range (its colour), rad."""
    for i in range(res.n):
        lo, hi = res.physical[i]
        ax.barh(i, hi - lo, left=lo, color="#dddddd", height=0.6)
        a, b = res.artificial[i]
        ax.barh(i, max(b - a, 0.02), left=a if b > a else a - 0.01, color=joint_colour(i),
                height=0.4)
        ax.text(b + 0.05, i, f"[{a:.3f}, {b:.3f}]", va="center", fontsize=8)
    opt = res.optimization
    if opt is not None:
        for o in opt.optima[1:6]:
            for i, (a, b) in enumerate(o.limits):
                ax.plot([a, b], [i + 0.35] * 2, color="k", lw=0.8, alpha=0.5)
        ax.set_title(f"artificial limits: best of {len(opt.optima)} optima (colour), "
                     "others thin", fontsize=10)
    else:
        ax.set_title("artificial limits (colour) within the physical ones (grey)", fontsize=10)
    ax.set_yticks(range(res.n), res.joint_names, fontsize=8)
    ax.set_xlabel("joint value (rad)")
    ax.invert_yaxis()


def ftw_figure(res: Any) -> Any:
    """The FTW figure of an :class:`~fault_tolerance.workspaces.FTWResult`."""
    from matplotlib.figure import Figure

    views = [None] if res.dims == 2 else [(0, 1), (0, 2)]
    fig = Figure(figsize=(5.2 * (len(views) + 1), 5.0), layout="constrained")
    axs = fig.subplots(1, len(views) + 1)
    unit = res.unit.replace("^2", "²").replace("^3", "³")
    for ax, axes in zip(axs[:-1], views):
        _plane(ax, res, axes)
        labels = ("x", "y") if axes is None else tuple("xyz"[k] for k in axes)
        ax.set_xlabel(f"{labels[0]} (m)")
        ax.set_ylabel(f"{labels[1]} (m)")
    axs[0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"{res.robot}, {res.task} task ({res.method})", fontsize=11)
    axs[0].set_title(f"FTW {res.ftw.value:.4g} ± {res.ftw.error:.1g} {unit} over W(A) "
                     f"{res.pre.value:.4g} {unit}", fontsize=10)
    _limits_panel(axs[-1], res)
    return fig


__all__ = ["ftw_figure", "joint_colour"]
