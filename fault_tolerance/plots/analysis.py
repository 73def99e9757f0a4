"""Figures of an analysis report: single-failure rho per joint, pairwise rho heatmap."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report


def _figure(ncols: int) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(5.5 * ncols, 4.2), layout="constrained")


def pair_matrix(report: Report) -> np.ndarray:
    """Symmetric (n, n) matrix of pairwise rho (diagonal NaN); needs level f = 2."""
    lvl = report.level(2)
    M = np.full((report.n, report.n), np.nan)
    i, j = lvl.subsets[:, 0], lvl.subsets[:, 1]
    M[i, j] = lvl.rho
    M[j, i] = lvl.rho
    return M


def report_figure(report: Report, title: str = "") -> Any:
    """A figure: bars of single-failure rho with the bound (9); for r >= 2 a pair heatmap."""
    has_pairs = report.r >= 2 and any(lvl.f == 2 for lvl in report.levels)
    fig = _figure(2 if has_pairs else 1)
    axes = fig.subplots(1, 2 if has_pairs else 1, squeeze=False)[0]
    ax = axes[0]
    lvl = report.level(1)
    x = np.arange(report.n)
    colors = ["#d62728" if v <= 1e-9 else ("#ff7f0e" if k == lvl.worst_subset[0] else "#1f77b4")
              for k, v in enumerate(lvl.rho)]
    ax.bar(x, lvl.rho, color=colors)
    ax.axhline(lvl.bound, color="k", ls="--", lw=1, label=f"bound (9) = {lvl.bound:.4f}")
    ax.set_xticks(x, report.joint_names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("relative manipulability ρ")
    ax.set_title(f"single failures (worst {lvl.worst:.4f})")
    ax.set_ylim(0, max(1.0, float(np.max(lvl.rho))) * 1.25)  # the legend above every bar
    ax.legend(loc="upper right", fontsize=8)
    if has_pairs:
        M = pair_matrix(report)
        ax2 = axes[1]
        im = ax2.imshow(M, cmap="viridis", vmin=0, vmax=max(np.nanmax(M), 1e-12))
        ax2.set_xticks(x, report.joint_names, rotation=45, ha="right", fontsize=8)
        ax2.set_yticks(x, report.joint_names, fontsize=8)
        lvl2 = report.level(2)
        ax2.set_title(f"pairs (worst {lvl2.worst:.4f}, bound {lvl2.bound:.4f})")
        fig.colorbar(im, ax=ax2, label="ρ for the pair")
    if title:
        fig.suptitle(title)
    return fig
