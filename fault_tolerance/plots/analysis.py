"""Figures of an analysis report: single-failure rho per joint, pairwise rho heatmap."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report
from fault_tolerance.core.numerics import ZERO_TOL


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


#: Colours of the single-failure bars: critical (rho = 0), the worst case, the others.
CRITICAL_COLOR, WORST_COLOR, OTHER_COLOR = "#d62728", "#ff7f0e", "#1f77b4"
#: Joints named in a title before "..." is used.
TITLE_NAMES = 3


def _names(names: list[str]) -> str:
    shown = names[:TITLE_NAMES]
    more = f" +{len(names) - len(shown)} more" if len(names) > len(shown) else ""
    return ", ".join(shown) + more


def _single_failures(ax: Any, report: Report) -> None:
    """Bars of single-failure rho: critical joints red (a marker at 0), the worst orange."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    lvl = report.level(1)
    x = np.array([int(s[0]) for s in lvl.subsets])
    rho = np.asarray(lvl.rho, dtype=float)
    critical = rho <= ZERO_TOL
    worst = ~critical & (rho <= lvl.worst + 1e-12)
    colors = np.where(critical, CRITICAL_COLOR, np.where(worst, WORST_COLOR, OTHER_COLOR))
    ax.bar(x, rho, color=list(colors))
    handles: list[Any] = []
    if critical.any():  # a bar of height 0 is invisible: a marker on the axis instead
        ax.plot(x[critical], np.zeros(int(critical.sum())), "X", color=CRITICAL_COLOR, ms=9,
                clip_on=False, zorder=5)
        handles.append(Line2D([], [], marker="X", ls="", color=CRITICAL_COLOR, ms=8,
                              label="critical (ρ = 0 when it fails)"))
    if worst.any():
        handles.append(Patch(color=WORST_COLOR, label="worst case"))
    if (~critical & ~worst).any():
        handles.append(Patch(color=OTHER_COLOR, label="other joints"))
    handles.append(ax.axhline(lvl.bound, color="k", ls="--", lw=1,
                              label=f"bound (9) = {lvl.bound:.4f}"))
    all_x = np.arange(report.n)
    ax.set_xticks(all_x, report.joint_names, rotation=45, ha="right", fontsize=8)
    ticks = ax.get_xticklabels()
    for k, color in zip(x, colors):
        if color != OTHER_COLOR:
            ticks[k].set_color(color)
            ticks[k].set_fontweight("bold")
    ax.set_ylabel("relative manipulability ρ")
    named = [report.joint_names[k] for k in x[critical | worst]]
    ax.set_title(f"single failures (worst {lvl.worst:.4f}: {_names(named)})", fontsize=10)
    ax.set_ylim(0, max(1.0, float(np.max(rho))) * (1.15 + 0.08 * len(handles)))
    ax.legend(handles=handles, loc="upper right", fontsize=8)


def report_figure(report: Report, title: str = "") -> Any:
    """A figure: bars of single-failure rho with the bound (9); for r >= 2 a pair heatmap.

    Critical joints (rho = 0) are red, with a red marker at 0 and a red tick label; the
    worst case (when no joint is critical) is orange; the title names the worst joint(s).
    """
    has_pairs = report.r >= 2 and any(lvl.f == 2 for lvl in report.levels)
    fig = _figure(2 if has_pairs else 1)
    axes = fig.subplots(1, 2 if has_pairs else 1, squeeze=False)[0]
    _single_failures(axes[0], report)
    if has_pairs:
        x = np.arange(report.n)
        M = pair_matrix(report)
        ax2 = axes[1]
        im = ax2.imshow(M, cmap="viridis", vmin=0, vmax=max(np.nanmax(M), 1e-12))
        ax2.set_xticks(x, report.joint_names, rotation=45, ha="right", fontsize=8)
        ax2.set_yticks(x, report.joint_names, fontsize=8)
        lvl2 = report.level(2)
        ax2.set_title(f"pairs (worst {lvl2.worst:.4f} at {', '.join(lvl2.worst_joints)}, "
                      f"bound {lvl2.bound:.4f})", fontsize=10)
        fig.colorbar(im, ax=ax2, label="ρ for the pair")
    if title:
        fig.suptitle(title)
    return fig
