"""The figure of a path plan: tolerance maps of the plan and the baselines, rho and sigma_min.

Top row: one map per method, stations (x) by joints (y), green where the joint's locking at
that station is tolerated, red where not, grey where the motion never got there. Bottom
row: the worst-case rho of one failure and sigma_min(J) along the path, one line per
method (and, with the tradeoff objective, the front).
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Line colour of each method.
COLORS = {"plan": "#2ca02c", "pseudoinverse": "#1f77b4", "gradient": "#ff7f0e"}


def tolerance_map(ax: Any, res: Any, motion: Any) -> None:
    """The stations x joints map of one motion's events."""
    from matplotlib.colors import ListedColormap

    ev = motion.events
    grid = np.where(ev.tolerated, 2, np.where(ev.reached >= 0, 1, 0)).T
    cmap = ListedColormap(["#cccccc", "#d62728", "#2ca02c"])
    ax.imshow(grid, aspect="auto", cmap=cmap, vmin=0, vmax=2, interpolation="nearest",
              origin="lower", extent=(-0.5, grid.shape[1] - 0.5, -0.5, grid.shape[0] - 0.5))
    ax.set_yticks(range(res.n), res.joint_names, fontsize=7)
    ax.set_xlabel("station")
    ax.set_title(f"{motion.method}: {100 * ev.fraction():.1f} % tolerated", fontsize=9)


def path_figure(res: Any) -> Any:
    """The figure of a :class:`~fault_tolerance.paths.result.PathPlan` (matplotlib, Agg)."""
    from matplotlib.figure import Figure

    motions = res.motions
    fig = Figure(figsize=(4.2 * len(motions), 7.0), layout="constrained")
    grid = fig.add_gridspec(2, len(motions) * 2)
    for c, mo in enumerate(motions):
        tolerance_map(fig.add_subplot(grid[0, 2 * c: 2 * c + 2]), res, mo)
    half = len(motions)
    ax_rho = fig.add_subplot(grid[1, :half])
    ax_sig = fig.add_subplot(grid[1, half:])
    s = np.arange(res.path.stations)
    for mo in motions:
        color = COLORS.get(mo.method)
        ax_rho.plot(s, mo.worst, color=color, label=f"{mo.method} (min {mo.min_rho:.3f})")
        ax_sig.plot(s, mo.sigma_min, color=color, label=mo.method)
    ax_rho.axhline(np.sqrt(1.0 / res.n), color="k", ls="--", lw=1, label="bound (9)")
    ax_rho.set_xlabel("station")
    ax_rho.set_ylabel("worst-case ρ, one failure")
    ax_rho.legend(fontsize=7)
    ax_sig.set_xlabel("station")
    ax_sig.set_ylabel("σ_min(J)")
    ax_sig.legend(fontsize=7)
    fig.suptitle(f"{res.mechanism}: {res.path.description}", fontsize=10)
    return fig


__all__ = ["path_figure", "tolerance_map"]
