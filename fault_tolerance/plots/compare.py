"""The figure of a comparison: the robots' CDFs of the worst rho_1 overlaid, and their maps."""

from __future__ import annotations

from typing import Any

__all__ = ["compare_figure"]


def compare_figure(cmp: Any, title: str = "") -> Any:
    """Left: CDFs of the worst-case rho_1 over joint space (dashed: each bound (9)).

    Right: the CDFs of the per-point optimum over the reachable cells (the same tool
    orientation and cells), the level dotted. rho_1 on a common axis.
    """
    import numpy as np
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.6), layout="constrained")
    ax, cells = fig.subplots(1, 2)
    top = max(1.1 * max(r.bound for r in cmp.robots), 0.05)
    for k, r in enumerate(cmp.robots):
        x, F = r.cdf
        ax.plot(x, F, lw=1.5, color=f"C{k}", label=f"{r.name}: mean {r.mean:.3f}")
        ax.axvline(r.bound, color=f"C{k}", ls="--", lw=1)
        v = r.cell_values
        if v.size:
            cells.step(np.r_[0.0, v], np.r_[0.0, np.arange(1, v.size + 1) / v.size],
                       where="post", color=f"C{k}",
                       label=f"{r.name}: {r.region_volume:.3f} m³ ≥ {cmp.level:g}")
    for a, what in ((ax, "configurations (sampled joint space)"),
                    (cells, f"reachable cells ({cmp.cell:g} m, best configuration)")):
        a.set_xlim(0, top)
        a.axvline(cmp.level, color="0.4", ls=":", lw=1)
        a.set_xlabel("worst-case ρ₁")
        a.set_ylabel(f"fraction of {what} ≤ ρ₁", fontsize=9)
        a.legend(fontsize=8, loc="lower right")
    ax.set_title("CDF over joint space (dashed: bound (9))", fontsize=10)
    cells.set_title("CDF of the per-point optimum (dotted: the level)", fontsize=10)
    fig.suptitle(title or "robots side by side", fontsize=11)
    return fig
