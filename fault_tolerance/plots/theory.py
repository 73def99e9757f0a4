"""Figure of a theory report: the bound (9), the proven optimum and the speed retained per f."""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.figure import Figure

#: Bar colour per verdict on equal fault tolerance.
VERDICT_COLORS = {"possible": "tab:green", "impossible": "tab:red", "open": "tab:gray"}
#: Most levels drawn as bars with one tick each; more are drawn as points.
MAX_BARS = 60


def theory_figure(report: Any) -> Figure:
    """The bound (9) per level, coloured by the verdict, with the proven optima and the speed.

    Bars: the bound; diamonds: the proven optima; right axis: the speed retained at the bound
    (rho^(1/m)).

    Args:
        report: a :class:`~fault_tolerance.core.theory.TheoryReport`.
    """
    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    f = np.array([lv.f for lv in report.levels])
    bounds = np.array([lv.bound for lv in report.levels])
    colors = [VERDICT_COLORS[lv.verdict] for lv in report.levels]
    label = "bound (9); green possible, red impossible, grey open"
    if len(f) <= MAX_BARS:
        ax.bar(f, bounds, color=colors, alpha=0.7, label=label)
        ax.set_xticks(f)
    else:  # one collection: 100,000 bars and tick labels took minutes (and ignored Ctrl-C)
        ax.scatter(f, bounds, c=colors, s=4, alpha=0.7, label=label)
    known = [(lv.f, lv.optimum) for lv in report.levels if lv.optimum is not None]
    if known:
        ax.scatter(*zip(*known), color="k", marker="D", zorder=3, label="proven optimum")
    ax.set_xlabel("failures f")
    ax.set_ylabel("worst-case rho")
    ax.set_ylim(0, 1)
    ax2 = ax.twinx()
    ax2.plot(f, 100 * np.array([lv.speed_bound for lv in report.levels]),
             "o--" if len(f) <= MAX_BARS else "--", color="tab:blue",
             label="ρ^(1/m) at the bound")
    ax2.set_ylim(0, 100)
    ax2.set_ylabel("speed ratio ρ^(1/m) (%)")
    ax.legend(loc="upper right", fontsize="small")
    ax.set_title(f"theory: n = {report.n}, m = {report.m} ({report.task}), r = {report.r}")
    return fig
