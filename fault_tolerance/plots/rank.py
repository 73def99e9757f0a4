"""Figure of a ranking: every candidate in the Pareto plane, the front and the top designs."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure


def rank_figure(result: Any, top: int = 5) -> Figure:
    """Scatter of the candidates on the two Pareto measures, the front joined, top labelled.

    Args:
        result: a :class:`fault_tolerance.RankResult`.
        top: how many of the best-scored candidates to label with their column order.
    """
    xname, yname = result.pareto_axes
    x, y = result.column(xname), result.column(yname)
    fig = Figure(figsize=(7, 5))
    ax = fig.add_subplot(1, 1, 1)
    ax.scatter(x, y, s=8, color="0.6", label=f"{len(result)} candidates")
    front = np.flatnonzero(result.pareto)
    front = front[np.argsort(x[front])]
    ax.plot(x[front], y[front], "o-", color="tab:red", ms=5, label="Pareto front")
    for c in result.ranking[: max(0, int(top))]:
        ax.annotate(
            f"#{c} {result.order_text(int(c))}", (x[c], y[c]), textcoords="offset points",
            xytext=(4, 4), fontsize=7,
        )
        ax.plot(x[c], y[c], "*", color="tab:blue", ms=9)
    ax.set_xlabel(xname)
    ax.set_ylabel(yname)
    ax.set_title(
        f"{result.source}: {len(result)} robots, {result.samples} samples each "
        f"(score {result.score_name})"
    )
    ax.legend(loc="lower right", fontsize=8)
    return fig
