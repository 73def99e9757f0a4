"""Figures of a design: the null-space rows (r = 2 on the half circle, Fig. 8) and the levels."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def null_space_axes(ax: Any, N: np.ndarray) -> None:
    """Draw the rows of a null-space matrix N (n, r).

    r = 1: the components (all +-1/sqrt(n) when optimal); r = 2: the rows as points in the
    plane with the circle of radius sqrt(2/n), folded into the upper half plane (sign flips do
    not change rho) as the paper's Fig. 8; r >= 3: a heatmap of the rows.
    """
    n, r = N.shape
    labels = [str(i + 1) for i in range(n)]
    if r == 1:
        ax.bar(labels, N[:, 0], color="tab:blue")
        for s in (1, -1):
            ax.axhline(s / np.sqrt(n), color="tab:red", ls="--", lw=1)
        ax.set_xlabel("joint")
        ax.set_ylabel("null vector component")
        ax.set_title(r"null vector ($\pm 1/\sqrt{n}$ dashed)")
        return
    if r == 2:
        P = N * np.where(N[:, 1:2] < -1e-12, -1.0, 1.0)  # fold into the upper half plane
        rad = np.sqrt(2.0 / n)
        t = np.linspace(0, np.pi, 200)
        ax.plot(rad * np.cos(t), rad * np.sin(t), color="0.7", lw=1)
        for i, (x, y) in enumerate(P):
            ax.plot([0, x], [0, y], color="tab:blue", lw=1)
            ax.annotate(labels[i], (x, y), textcoords="offset points", xytext=(4, 4))
        ax.scatter(P[:, 0], P[:, 1], color="tab:blue", zorder=3)
        ax.set_aspect("equal")
        ax.axhline(0, color="0.5", lw=0.5)
        ax.set_xlabel("$N_{i1}$")
        ax.set_ylabel("$N_{i2}$")
        ax.set_title(r"null-space rows (radius $\sqrt{2/n}$, Fig. 8)")
        return
    im = ax.imshow(N, cmap="coolwarm", vmin=-np.abs(N).max(), vmax=np.abs(N).max(), aspect="auto")
    ax.set_yticks(range(n), labels)
    ax.set_xticks(range(r), [str(k + 1) for k in range(r)])
    ax.set_xlabel("null-space column")
    ax.set_ylabel("joint")
    ax.set_title("null-space rows")
    ax.figure.colorbar(im, ax=ax, shrink=0.8)


def levels_axes(ax: Any, levels: Any) -> None:
    """Bars of the worst rho per level with the bound (9) and the proven optimum."""
    f = [lv.f for lv in levels]
    ax.bar([x - 0.2 for x in f], [lv.worst for lv in levels], width=0.4, label="designed worst")
    ax.bar([x + 0.2 for x in f], [lv.bound for lv in levels], width=0.4, color="0.75",
           label="bound (9)")
    opt = [(lv.f, lv.optimum) for lv in levels if lv.optimum is not None]
    if opt:
        ax.scatter([x - 0.2 for x, _ in opt], [v for _, v in opt], marker="_", s=400,
                   color="tab:red", zorder=3, label="proven optimum")
    for lv in levels:
        ax.annotate(f"{lv.worst:.4f}", (lv.f - 0.2, lv.worst), ha="center", va="bottom",
                    fontsize=8)
    ax.set_xticks(f)
    ax.set_xlabel("failed joints f")
    ax.set_ylabel(r"worst-case $\rho$")
    ax.set_title("fault tolerance per level")
    ax.legend(fontsize=8)


def design_figure(design: Any) -> Figure:
    """The figure of a :class:`~fault_tolerance.design.Design`: null-space rows and levels."""
    fig = Figure(figsize=(10, 4.2))
    ax1, ax2 = fig.subplots(1, 2)
    null_space_axes(ax1, design.null_space.matrix)
    levels_axes(ax2, design.levels)
    fig.suptitle(
        f"optimally fault-tolerant design: n = {design.n}, m = {design.m}, "
        f"K = {design.max_failures}, cond(J) = {design.condition_number:.3f}"
    )
    fig.tight_layout()
    return fig
