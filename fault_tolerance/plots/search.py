"""Figures of a configuration search: rho before and after, null-space rows, convergence."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.analysis import Report, analyze


def _nominal_report(mech: Any, K: int) -> Report | None:
    """The analysis at the nominal configuration, or None when it is singular."""
    from fault_tolerance.errors import FaultToleranceError

    try:
        return analyze(mech.jacobian(mech.q0), max_failures=K, joint_names=mech.joint_names)
    except FaultToleranceError:
        return None


#: Headroom above the tallest bar (a fraction of the axis) that the legend sits in.
LEGEND_ROOM = 0.32


def legend_above_bars(ax: Any, top: float, ncol: int = 2) -> None:
    """Raise the y limit so the legend, upper right in the headroom, covers no bar."""
    ax.set_ylim(0, max(top, 1e-12) / (1.0 - LEGEND_ROOM))
    ax.legend(fontsize=7, loc="upper right", ncol=ncol, framealpha=0.9)


def rho_bars(ax: Any, before: Report | None, after: Report, f: int = 1) -> None:
    """Grouped bars of rho per subset for f failures: before (nominal) and after (found).

    Joint names label the single failures; larger levels are numbered subsets (their names
    would collide), with a tick every few subsets.
    """
    lvl = after.level(f)
    k = np.arange(len(lvl.rho))
    width = 0.4
    tallest = [float(np.max(lvl.rho)), lvl.bound]
    if before is not None:
        ax.bar(k - width / 2, before.level(f).rho, width, color="#aaaaaa", label="nominal")
        tallest.append(float(np.max(before.level(f).rho)))
    ax.bar(k + width / 2, lvl.rho, width, color="#1f77b4", label="found")
    ax.axhline(lvl.bound, color="k", ls="--", lw=1, label=f"bound (9) = {lvl.bound:.4f}")
    ax.axhline(lvl.worst, color="#d62728", ls=":", lw=1, label=f"worst found = {lvl.worst:.4f}")
    if f == 1:
        ax.set_xticks(k, lvl.joint_names, rotation=45, ha="right", fontsize=8)
    else:
        step = max(1, int(np.ceil(len(k) / 12)))
        ax.set_xticks(k[::step], [str(i + 1) for i in k[::step]], fontsize=8)
        ax.set_xlabel(f"{f}-joint subsets, lexicographic (1 = "
                      f"{', '.join(lvl.names(0))})", fontsize=8)
    ax.set_ylabel(f"ρ, {f} failure" + ("s" if f > 1 else ""))
    legend_above_bars(ax, max(tallest))


def null_space_circle(ax: Any, N: np.ndarray, labels: Any = None) -> None:
    """Rows of an (n, 2) null-space matrix as points on the upper half circle (Fig. 8).

    Rows in the lower half plane are flipped (a sign change of a Jacobian column changes
    no rho); the ideal angles pi k / n (eq. 23) are drawn on the circle of radius sqrt(2/n).
    """
    N = np.asarray(N, dtype=float)
    n = N.shape[0]
    P = np.where((N[:, 1:2] < 0) | ((N[:, 1:2] == 0) & (N[:, 0:1] < 0)), -N, N)
    radius = np.sqrt(2.0 / n)
    t = np.linspace(0, np.pi, 200)
    ax.plot(radius * np.cos(t), radius * np.sin(t), color="#cccccc", lw=1)
    phi0 = np.min(np.arctan2(P[:, 1], P[:, 0]))
    ideal = phi0 + np.pi * np.arange(n) / n
    ax.scatter(radius * np.cos(ideal), radius * np.sin(ideal), marker="x", color="#999999",
               label="π k / n (eq. 23)", zorder=4)  # on top: they coincide at the optimum
    for i, (x, y) in enumerate(P):
        ax.plot([0, x], [0, y], color="#1f77b4", lw=1)
        name = labels[i] if labels is not None else str(i + 1)
        ax.annotate(name, (x, y), textcoords="offset points", xytext=(3, 3), fontsize=7)
    ax.scatter(P[:, 0], P[:, 1], color="#1f77b4", zorder=3, label="rows of N")
    ax.set_aspect("equal")
    ax.set_xlim(-1.15 * radius, 1.15 * radius)
    ax.set_ylim(-0.1 * radius, 1.2 * radius)
    ax.set_title("null-space rows on the half circle", fontsize=9)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
              frameon=False)  # below the tick labels


def convergence(ax: Any, result: Any) -> None:
    """Level-1 worst case reached from each start (sorted) and the best-so-far curve."""
    values = result.start_values[:, 0] if result.start_values.size else np.zeros(0)
    done = np.flatnonzero(np.isfinite(values))
    if done.size:
        best = np.maximum.accumulate(values[done])
        ax.plot(done + 1, values[done], ".", ms=3, color="#aaaaaa", label="from each start")
        ax.plot(done + 1, best, color="#1f77b4", label="best so far")
    ax.axhline(result.levels[0].bound, color="k", ls="--", lw=1, label="bound (9)")
    ax.set_xlabel("start")
    ax.set_ylabel("worst-case ρ, 1 failure")
    ax.set_title(f"{result.starts} starts, {result.seconds:.1f} s", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")


def search_figure(mech: Any, result: Any) -> Any:
    """The ``search --plot`` figure: rho before/after per optimized level, N rows, convergence.

    One panel per level f = 1..K (bars for f <= r; above r, where every rho is 0, a panel
    that says so), the null-space rows on the half circle when r = 2, and the convergence of
    the starts.
    """
    from matplotlib.figure import Figure

    K = len(result.levels)
    before = _nominal_report(mech, K)
    after = result.report
    levels = [lvl.f for lvl in result.levels] or [1]
    circle = after.r == 2
    panels = len(levels) + int(circle) + 1
    fig = Figure(figsize=(5.0 * panels, 4.4), layout="constrained")
    axes = fig.subplots(1, panels, squeeze=False)[0]
    for ax, f in zip(axes, levels):
        ax.set_title(f"{result.robot}: " + ("single failures" if f == 1 else f"{f} failures"),
                     fontsize=9)
        if f > after.r:
            ax.text(0.5, 0.5, f"every ρ = 0: f = {f} > r = {after.r}\n(any {f} failed joints "
                    "lose full motion)", ha="center", va="center", transform=ax.transAxes)
            ax.set_axis_off()
            continue
        rho_bars(ax, before, after, f)
    free = getattr(result, "free", None)
    if free is not None and free.report is not None:  # --failure-mode free|both
        rho = free.report.free[0].rho
        axes[0].plot(np.arange(len(rho)) + 0.2, rho, "D", color="#ff7f0e", ms=5,
                     label="free-swinging (found)")
        legend_above_bars(axes[0], max(axes[0].get_ylim()[1] * (1 - LEGEND_ROOM),
                                       float(np.max(rho))))
    if circle:
        null_space_circle(axes[len(levels)], after.null_space, labels=result.joint_names)
    convergence(axes[-1], result)
    return fig


def tradeoff_figure(curve: Any) -> Any:
    """The ``search --tradeoff --plot`` figure: best worst-case rho1 against the floor on w."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.subplots()
    ax.plot(curve.fractions, curve.worst[:, 0], "o-", color="#1f77b4",
            label="best worst-case ρ1")
    ax.plot(curve.fractions, curve.robust, "s--", color="#d62728", ms=4,
            label=f"sampled worst ρ1 over ±{curve.radius:g} rad")
    ax.set_xlabel("floor on w(J) / w_max")
    ax.set_ylabel("worst-case ρ, 1 failure")
    ax.set_ylim(bottom=0)
    ax.set_title(f"{curve.robot}: fault tolerance against dexterity "
                 f"(w_max = {curve.w_max:.3g})", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return fig
