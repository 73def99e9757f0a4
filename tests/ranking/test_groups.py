"""Rank's defaults and reversed pairs: sigma_min measures by default, twins ranked as one.

A candidate and its reversed arm have the same distributions of w and rho (docs/rank.md), so
under those measures noise alone would pick one of them: they share a rank. Under the default
sigma_min measures (Xie and Maciejewski, RA-L 2017), which tell them apart, they do not.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.ranking.groups import ranking_of, twin_invariant
from fault_tolerance.ranking.settings import DEFAULT_PARETO, DEFAULT_SCORE


@pytest.fixture(scope="module")
def ranked():
    return (ft.rank("eq11-jacobian", orders="all", samples=64),
            ft.rank("eq11-jacobian", orders="all", samples=64, score="post_w_mean"))


@pytest.mark.slow
def test_defaults_are_the_sigma_min_measures(ranked):
    smin, _ = ranked
    assert DEFAULT_SCORE == "post_smin_mean" and DEFAULT_PARETO == ("pre_smin_mean",
                                                                     "post_smin_mean")
    assert smin.score_name == "post_smin_mean" and not smin.grouped
    np.testing.assert_array_equal(smin.ranks[smin.ranking], np.arange(1, len(smin) + 1))


@pytest.mark.slow
def test_every_order_has_its_reversed_arm_as_twin(ranked):
    res, _ = ranked
    t = res.twins
    assert len(res) == 5040 and np.all(t >= 0) and np.array_equal(t[t], np.arange(len(t)))
    for c in (0, 17, 4000):  # the twin is the reversed order (all orders, no signs)
        np.testing.assert_array_equal(res.orders[t[c]], res.orders[c][::-1])
    # the twin's w-based measures are the same distribution: close, unlike sigma_min's
    w = res.column("pre_w_mean")
    s = res.column("pre_smin_mean")
    assert np.median(np.abs(w - w[t]) / w) < 0.5 * np.median(np.abs(s - s[t]) / s)


@pytest.mark.slow
def test_a_w_score_ranks_each_pair_as_one(ranked):
    _, res = ranked
    assert res.grouped and twin_invariant("post_w_mean") and not twin_invariant("pre_smin_q05")
    r, t = res.ranking, res.twins
    assert np.all(t[r[0::2]] == r[1::2])  # pair members next to each other
    assert np.all(res.ranks[r[0::2]] == res.ranks[r[1::2]])
    pair = 0.5 * (res.score + res.score[t])
    assert np.all(np.diff(pair[r[0::2]]) <= 1e-15)  # groups sorted by the pair mean
    rows = res.rows(4)
    assert [row["rank"] for row in rows] == [1, 1, 2, 2] and rows[0]["twin"] == rows[1]["index"]


def test_ranking_of_without_twins_and_with_lone_candidates():
    score = np.array([0.5, np.nan, 0.9, 0.7, 0.6])
    ranking, ranks = ranking_of(score, None, True)
    assert ranking.tolist() == [2, 3, 4, 0, 1] and ranks.tolist() == [4, 5, 1, 2, 3]
    twins = np.array([4, -1, -1, -1, 0])  # 0 and 4 are a pair: mean 0.55
    ranking, ranks = ranking_of(score, twins, True)
    assert ranking.tolist() == [2, 3, 0, 4, 1] and ranks.tolist() == [3, 4, 1, 2, 3]


def test_figure_shows_the_front_and_keeps_labels_apart(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from fault_tolerance.plots.rank import rank_figure

    res = ft.rank("eq11-jacobian", orders=60, samples=64)
    fig = rank_figure(res, top=5)
    FigureCanvasAgg(fig).draw()
    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    front = [c for c in ax.collections if "Pareto front" in str(c.get_label())]
    assert front and front[0].get_zorder() > max(c.get_zorder() for c in ax.collections
                                                 if c is not front[0])
    fb = fig.bbox
    texts = [t for t in ax.texts if t.get_text()]
    boxes = [t.get_window_extent(renderer) for t in ax.texts]
    for b in boxes:  # inside the figure
        assert b.x0 >= fb.x0 - 1 and b.x1 <= fb.x1 + 1 and b.y0 >= fb.y0 - 1 and b.y1 <= fb.y1 + 1
    legend = ax.get_legend().get_window_extent(renderer)
    assert legend.x0 >= ax.get_window_extent(renderer).x1  # outside the axes: covers no point
    assert len(texts) >= 5
