"""Figure of a ranking: every candidate in the Pareto plane, the front and the top designs.

The front is drawn as the staircase of the non-dominated set with large outlined markers
above every other mark, so it stays visible under the labelled candidates; the top
candidates are marked with their rank number at the point and listed beside the axes (order
and score), so no label covers another or leaves the figure; the legend sits outside the
axes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def _front_line(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The boundary of the region the front dominates (x ascending, y descending): (xs, ys).

    Between two front points it drops from the first to the second's y, then runs to it.
    """
    order = np.lexsort((-y, x))
    xs, ys = [], []
    for i, k in enumerate(order):
        if i:
            xs.append(x[order[i - 1]])
            ys.append(y[k])
        xs.append(x[k])
        ys.append(y[k])
    return np.array(xs), np.array(ys)


def rank_figure(result: Any, top: int = 5) -> Figure:
    """Scatter of the candidates on the two Pareto measures, the front, the top listed.

    Args:
        result: a :class:`fault_tolerance.RankResult`.
        top: how many of the best-scored candidates to mark (with their rank) and list.
    """
    xname, yname = result.pareto_axes
    x, y = result.column(xname), result.column(yname)
    fig = Figure(figsize=(9.5, 5.2), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    ax.scatter(x, y, s=8, color="0.65", label=f"{len(result)} candidates", zorder=1)
    front = np.flatnonzero(result.pareto)
    if front.size:
        fx, fy = _front_line(x[front], y[front])
        ax.plot(fx, fy, "-", color="tab:red", lw=1.5, zorder=3)
        ax.scatter(x[front], y[front], s=60, facecolor="none", edgecolor="tab:red", lw=1.8,
                   zorder=5, label=f"Pareto front ({front.size})")
    shown = [int(c) for c in result.ranking[: max(0, int(top))]]
    lines = []
    for k, c in enumerate(shown, start=1):
        ax.scatter(x[c], y[c], s=30, marker="*", color="tab:blue", zorder=4,
                   label="top by score" if k == 1 else None)
        ax.annotate(str(k), (x[c], y[c]), textcoords="offset points", xytext=(5, 3),
                    fontsize=8, color="tab:blue", zorder=6, annotation_clip=True)
        rank = int(result.ranks[c]) if getattr(result, "ranks", None) is not None else k
        lines.append(f"{k}. #{c} (rank {rank}) {result.order_text(c)}: "
                     f"{result.score[c]:.4g}")
    ax.set_xlabel(xname)
    ax.set_ylabel(yname)
    ax.margins(0.06)
    ax.set_title(f"{result.source}: {len(result)} robots, {result.samples} samples each",
                 fontsize=10)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0)
    if lines:
        ax.text(1.02, 0.62, f"top by {result.score_name}:\n" + "\n".join(lines),
                transform=ax.transAxes, fontsize=7.5, va="top", ha="left", family="monospace")
    return fig
