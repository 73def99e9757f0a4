"""Figures keep their marks readable: every level shown, legends off the bars, honest axes.

Rendered headless (Agg); the checks are on the drawn extents: a legend's box intersects no
bar, tick labels of one axis do not overlap, keep probabilities sit on an axis named so.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.patches import Rectangle

import fault_tolerance as ft


def _draw(fig):
    FigureCanvasAgg(fig).draw()
    return fig.canvas.get_renderer()


def _bars(ax):
    return [p for p in ax.patches if isinstance(p, Rectangle) and p.get_height() > 0]


def _legend_clear_of_bars(fig):
    r = _draw(fig)
    checked = 0
    for ax in fig.axes:
        leg = ax.get_legend()
        if leg is None or not _bars(ax):
            continue
        box = leg.get_window_extent(r)
        for bar in _bars(ax):
            assert not box.overlaps(bar.get_window_extent(r)), (ax.get_title(), bar)
        checked += 1
    return checked


def _ticks_apart(fig):
    r = _draw(fig)
    for ax in fig.axes:
        boxes = [t.get_window_extent(r) for t in ax.get_xticklabels() if t.get_text()]
        for a, b in itertools.pairwise(boxes):
            assert not a.overlaps(b), ax.get_title()


@pytest.mark.slow
def test_search_plot_shows_every_optimized_level(table4):
    from fault_tolerance.plots.search import search_figure

    res = ft.search(table4, max_failures=2, starts=2, screen=512, seed=0, robust_radius=0)
    fig = search_figure(table4, res)
    titles = [ax.get_title() for ax in fig.axes]
    assert "table4-8r: single failures" in titles and "table4-8r: 2 failures" in titles
    assert "null-space rows on the half circle" in titles
    assert _legend_clear_of_bars(fig) == 2
    _ticks_apart(fig)


@pytest.mark.slow
def test_analysis_and_failure_figures_keep_legends_off_the_bars(panda, load_robot):
    from fault_tolerance.failures import failure_report
    from fault_tolerance.plots.analysis import report_figure
    from fault_tolerance.plots.failures import failure_figure

    q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    rep = ft.analyze(panda.jacobian(q), 1, joint_names=panda.joint_names)
    assert _legend_clear_of_bars(report_figure(rep)) == 1
    fr = failure_report(rep, mass_matrix=panda.mass_matrix(q), failure_mode="both",
                        probabilities=[0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01])
    fig = failure_figure(fr)
    assert _legend_clear_of_bars(fig) == 2
    _ticks_apart(report_figure(ft.analyze(load_robot("table4-8r").jacobian(), 2)))


@pytest.mark.slow
def test_map_plot_puts_keep_probabilities_on_their_own_axis():
    from fault_tolerance.plots.map import map_figure

    res = ft.map("panda", samples=512, failure_mode="locked",
                 probabilities=[0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01], rho_min=0.2)
    fig = map_figure(res)
    _draw(fig)
    cdf = fig.axes[0]
    assert cdf.get_xlabel() == "worst-case ρ"
    keep = [ax for ax in fig.axes if "probability of keeping" in ax.get_xlabel()]
    assert len(keep) == 1
    assert [ln.get_label() for ln in keep[0].get_lines()] == [
        "keep_locked (top axis): mean " + f"{res.failure_models.series[-1].mean:.3f}"]
    assert not any("keep_" in ln.get_label() for ln in cdf.get_lines())
    assert _legend_clear_of_bars(fig) == 1
