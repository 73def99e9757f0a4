"""Figures of the failure models: locked vs free-swinging rho per joint, joint importance."""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.failures import FailureReport

LOCKED_COLOR = "#1f77b4"
FREE_COLOR = "#ff7f0e"


def failure_figure(fr: FailureReport, title: str = "") -> Any:
    """Single-failure rho per joint (locked and/or free-swinging), and joint importance.

    With failure probabilities a second panel shows each joint's importance: the drop in
    the expected rho if its p_i doubles.
    """
    from matplotlib.figure import Figure

    probs = [(label, rep) for label, rep in (("locked", fr.locked_probabilities),
                                              ("free-swinging", fr.free_probabilities))
             if rep is not None]
    ncols = 2 if probs else 1
    fig = Figure(figsize=(5.8 * ncols, 4.4), layout="constrained")
    axes = fig.subplots(1, ncols, squeeze=False)[0]
    names = fr.joint_names
    x = np.arange(len(names))
    series = []
    if fr.failure_mode.locked:
        series.append(("locked", fr.locked.level(1).rho, LOCKED_COLOR))
    if fr.free is not None:
        series.append(("free-swinging", fr.free[0].rho, FREE_COLOR))
    width = 0.8 / len(series)
    ax = axes[0]
    for k, (label, rho, color) in enumerate(series):
        ax.bar(x + (k - (len(series) - 1) / 2) * width, rho, width, color=color,
               label=f"{label} (worst {np.min(rho):.4f})")
    b = fr.locked.level(1).bound
    ax.axhline(b, color="k", ls="--", lw=1, label=f"locked bound (9) = {b:.4f}")
    ax.set_xticks(x, names, rotation=45, ha="right", fontsize=8)
    top = max(1.0, max(float(np.max(rho)) for _, rho, _ in series))
    ax.set_ylim(0, top * (1.1 + 0.08 * (len(series) + 1)))  # the legend above every bar
    ax.set_ylabel("relative index ρ (one failed joint)")
    ax.set_title("single failures: " + " vs ".join(label for label, _, _ in series))
    ax.legend(loc="upper right", fontsize=8)
    if probs:
        ax2 = axes[1]
        width = 0.8 / len(probs)
        colors = {"locked": LOCKED_COLOR, "free-swinging": FREE_COLOR}
        for k, (label, rep) in enumerate(probs):
            ax2.bar(x + (k - (len(probs) - 1) / 2) * width, rep.importance, width,
                    color=colors[label], label=f"{label}: E[ρ] = {rep.expected_rho:.4f}")
        p = probs[0][1].probabilities
        ax2.set_xticks(x, [f"{n}\np = {v:.3g}" for n, v in zip(names, p, strict=True)],
                       rotation=45, ha="right", fontsize=7)
        ax2.set_ylabel("drop in E[ρ] if p_i doubles")
        ax2.set_title("joint importance under the failure probabilities")
        ax2.legend(loc="upper right", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def add_map_failure_cdfs(ax: Any, summary: Any) -> None:
    """Dotted CDFs of a map's failure-model series on the map's CDF axes (render only).

    The rho-valued series (free-swinging worst, expected rho) share the worst-case rho axis;
    the keep probabilities (``keep_*``, a probability, not a rho) get their own x axis on
    top, labelled so.
    """
    top = ax.get_xlim()[1]
    keep = [s for s in summary.series if s.name.startswith("keep_")]
    for s in summary.series:
        if s in keep:
            continue
        ax.plot(*_series_cdf(s), ls=":", lw=1.6, label=f"{s.name}: mean {s.mean:.3f}")
        top = max(top, min(1.0, 1.1 * float(s.quantiles[-1])))
    ax.set_xlim(0, top)
    handles, labels = ax.get_legend_handles_labels()
    if keep:
        axp = ax.twiny()
        for s in keep:
            line = axp.plot(*_series_cdf(s), ls="-.", lw=1.4, color="#7f7f7f",
                            label=f"{s.name} (top axis): mean {s.mean:.3f}")[0]
            handles.append(line)
            labels.append(line.get_label())
        axp.set_xlim(0, 1)
        axp.set_xlabel("probability of keeping ρ ≥ ρ_min over the mission (keep_*)",
                       fontsize=8)
        axp.tick_params(labelsize=8)
    # below the axes: with the failure-model series the legend would cover curves inside
    ax.legend(handles, labels, fontsize=7.5, loc="upper center", bbox_to_anchor=(0.5, -0.14),
              ncol=2, frameon=False)


def _series_cdf(s: Any) -> tuple[np.ndarray, np.ndarray]:
    """(x, F(x)) of a map series' histogram on [0, 1]."""
    total = max(int(s.histogram.sum()), 1)
    x = np.linspace(0.0, 1.0, s.histogram.size + 1)
    return x, np.concatenate([[0.0], np.cumsum(s.histogram) / total])


def add_map_free_criticality(ax: Any, summary: Any) -> None:
    """Orange markers: the fraction of samples where a joint's free-swinging failure is critical."""
    if summary.free_critical_fraction is None:
        return
    x = np.arange(len(summary.joint_names))
    ax.plot(x, summary.free_critical_fraction, "D", color=FREE_COLOR, ms=6,
            label="critical when free-swinging")
    ax.set_ylim(0, max(ax.get_ylim()[1], 1.45 * float(summary.free_critical_fraction.max())))
    ax.legend(fontsize=8, loc="upper right")  # in the headroom above every bar and marker
