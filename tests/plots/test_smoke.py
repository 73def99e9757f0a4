"""One figure per plot module (fault_tolerance/plots/*.py) from a tiny real result.

Each test builds the smallest real input its figure takes (a few samples, a planar 3R, a
short path), draws it headless (a matplotlib ``Figure``, no pyplot, no window), writes it as
a PNG, and checks that the figure shows the result: its panels and the plotted values.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from tests.helpers import DATA

PLANAR3R = str(DATA / "planar3r.csv")
PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def planar3r(load_robot):
    """The planar 3R of tests/data (links 1, 0.8, 0.5) in the planar-position task."""
    return load_robot(PLANAR3R, task="planar-position")


def written_png(fig, tmp_path) -> bytes:
    """The figure saved as a small PNG; its bytes (a PNG, not empty)."""
    path = tmp_path / "figure.png"
    fig.savefig(path, dpi=30)
    data = path.read_bytes()
    assert data[:8] == PNG and len(data) > 1000
    return data


def bar_heights(ax) -> np.ndarray:
    return np.array([p.get_height() for p in ax.patches])


def test_analysis_report_figure(table4, tmp_path):
    from fault_tolerance.plots.analysis import pair_matrix, report_figure

    rep = ft.analyze(table4.jacobian(), 2, joint_names=table4.joint_names)
    fig = report_figure(rep, title="table4-8r")
    bars, pairs, colorbar = fig.axes  # r = 2: the single failures, the pair heatmap, its key
    np.testing.assert_array_equal(bar_heights(bars), rep.level(1).rho)
    np.testing.assert_array_equal(pairs.images[0].get_array().filled(np.nan), pair_matrix(rep))
    assert [t.get_text() for t in bars.get_xticklabels()] == list(table4.joint_names)
    written_png(fig, tmp_path)


@pytest.mark.slow  # ft.compare runs a map and a per-point optimal map (IK at every cell) per
# robot: about 0.5 CPU s for two robots at the coarsest useful grid
def test_compare_figure(tmp_path):
    from fault_tolerance.plots.compare import compare_figure

    cmp = ft.compare(["panda", "xarm7"], samples=64, cell=0.8)
    fig = compare_figure(cmp)
    joint_space, cells = fig.axes
    curves = joint_space.get_lines()[:-1:2]  # per robot its CDF and its bound; the level last
    for line, robot in zip(curves, cmp.robots, strict=True):
        np.testing.assert_array_equal(line.get_xdata(), robot.cdf[0])
        np.testing.assert_array_equal(line.get_ydata(), robot.cdf[1])
    steps = [ln for ln in cells.get_lines() if len(ln.get_xdata()) > 2]
    assert [len(ln.get_xdata()) for ln in steps] == [r.cell_values.size + 1 for r in cmp.robots]
    written_png(fig, tmp_path)


def test_design_figure(tmp_path):
    from fault_tolerance.plots.design import design_figure

    design = ft.design_robot(7, starts=1, synthesis_starts=1)
    fig = design_figure(design)
    null_vector, levels = fig.axes
    np.testing.assert_array_equal(bar_heights(null_vector), design.null_space.matrix[:, 0])
    designed, bound = bar_heights(levels)  # one level: the designed worst, then bound (9)
    assert designed == design.levels[0].worst == pytest.approx(1 / np.sqrt(7))
    assert bound == design.levels[0].bound
    written_png(fig, tmp_path)


def test_failures_figure(panda, tmp_path):
    from fault_tolerance.plots.failures import failure_figure

    q = panda.q0
    p = [0.05, 0.05, 0.05, 0.2, 0.05, 0.05, 0.05]
    fr = ft.analyze_failures(panda.jacobian(q), 1, joint_names=panda.joint_names,
                             mass_matrix=panda.mass_matrix(q), failure_mode="both",
                             probabilities=p)
    fig = failure_figure(fr)
    rho, importance = fig.axes  # with probabilities: the importance panel beside
    heights = bar_heights(rho)
    np.testing.assert_array_equal(heights[:7], fr.locked.level(1).rho)
    np.testing.assert_array_equal(heights[7:], fr.free[0].rho)
    np.testing.assert_array_equal(bar_heights(importance)[:7],
                                  fr.locked_probabilities.importance)
    written_png(fig, tmp_path)


def test_ftw_figure(tmp_path):
    from fault_tolerance.plots.ftw import ftw_figure

    res = ft.ftw(PLANAR3R, "-0.6:0.6,0.5:1.6,0.6:1.7", task="planar-position", resolution=0.2)
    fig = ftw_figure(res)
    plane, limits = fig.axes  # planar: one view and the limits panel
    assert len(plane.images) == 2  # W(A) grey, the FTW green
    artificial = [p for p in limits.patches if p.get_height() == pytest.approx(0.4)]
    np.testing.assert_allclose([(p.get_x(), p.get_x() + p.get_width()) for p in artificial],
                               res.artificial)
    written_png(fig, tmp_path)


def test_map_figure(tmp_path):
    from fault_tolerance.plots.map import map_figure

    res = ft.map("table2-7r", samples=64, voxel=0.5, chunk_size=64)
    fig = map_figure(res)
    cdf, joints, top, side, colorbar = fig.axes
    x, F = res.levels[0].cdf()
    np.testing.assert_array_equal(cdf.get_lines()[0].get_xdata(), x)
    np.testing.assert_array_equal(cdf.get_lines()[0].get_ydata(), F)
    heights = bar_heights(joints)
    np.testing.assert_array_equal(heights[:7], res.levels[0].worst_fraction)
    np.testing.assert_array_equal(heights[7:], res.critical_fraction)
    assert np.nanmax(top.images[0].get_array()) == pytest.approx(np.max(res.workspace.best))
    written_png(fig, tmp_path)


def test_optimal_figure(tmp_path):
    from fault_tolerance.plots.optimal import optimal_figure

    res = ft.optimal_map(PLANAR3R, task="planar", cell=1.0, seeds=4, samples=256)
    fig = optimal_figure(res)
    plane, fraction, colorbar = fig.axes
    line = fraction.containers[0].lines[0]  # the error bar's data line
    np.testing.assert_array_equal(line.get_xdata(), [g.size for g in res.grids])
    np.testing.assert_array_equal(line.get_ydata(), [100 * g.fraction for g in res.grids])
    reached = np.isfinite(res.grid.best)
    assert np.isfinite(plane.images[0].get_array().filled(np.nan)).sum() == reached.sum()
    written_png(fig, tmp_path)


def test_optimal_figure_draws_the_adaptive_levels(tmp_path):
    from fault_tolerance.plots.optimal import optimal_figure

    res = ft.optimal_map(PLANAR3R, task="planar", cell=1.0, seeds=4, samples=256, adapt=1)
    fig = optimal_figure(res)
    fraction = fig.axes[1]
    adaptive = fraction.containers[1].lines[0]  # from the finest grid to the adaptive level
    np.testing.assert_array_equal(adaptive.get_xdata(), [1.0, 0.5])
    np.testing.assert_array_equal(adaptive.get_ydata(), [100 * res.grid.fraction,
                                                         100 * res.refinements[0].fraction])
    written_png(fig, tmp_path)


def test_path_figure(planar3r, tmp_path):
    from fault_tolerance.paths.path import line_path
    from fault_tolerance.plots.path import path_figure

    res = ft.plan_path(planar3r, line_path(planar3r, [1.0, 0.3], [1.0, 0.6], 4), max_step=1.0,
                       spacing=1.0, seeds=2)
    fig = path_figure(res)
    motions = len(res.motions)
    assert len(fig.axes) == motions + 2  # a tolerance map per method, rho and sigma_min
    rho, sigma = fig.axes[motions:]
    for mo, r_line, s_line in zip(res.motions, rho.get_lines(), sigma.get_lines()):
        np.testing.assert_array_equal(r_line.get_ydata(), mo.worst)
        np.testing.assert_array_equal(s_line.get_ydata(), mo.sigma_min)
    written_png(fig, tmp_path)


def test_rank_figure(tmp_path):
    from fault_tolerance.plots.rank import rank_figure

    res = ft.rank("eq11-jacobian", orders=6, samples=16)
    fig = rank_figure(res, top=3)
    (ax,) = fig.axes
    everyone = ax.collections[0].get_offsets()
    xname, yname = res.pareto_axes
    np.testing.assert_array_equal(everyone, np.column_stack([res.column(xname),
                                                             res.column(yname)]))
    assert ax.get_xlabel() == xname and ax.get_ylabel() == yname
    written_png(fig, tmp_path)


def test_search_figure(table2, tmp_path):
    from fault_tolerance.plots.search import search_figure

    res = ft.search(table2, starts=1, screen=16, explore=0, robust_radius=0, max_failures=1)
    fig = search_figure(table2, res)
    rho, convergence = fig.axes  # r = 1: no null-space circle
    found = res.report.level(1).rho
    np.testing.assert_array_equal(bar_heights(rho)[-found.size:], found)  # before, then found
    written_png(fig, tmp_path)


def test_smm_figure(planar3r, tmp_path):
    from fault_tolerance.plots.smm import joint_pairs, smm_figure

    sm = ft.self_motion(planar3r, [1.0, 0.3], limits="none")
    fig = smm_figure(sm)
    assert len(fig.axes) == 2 * len(sm.components) + len(joint_pairs(3))
    crit = [c for c in sm.components[0].critical]
    q_axis = fig.axes[0]
    marks = [ln for ln in q_axis.lines if ln.get_marker() == "o"]
    assert len(marks) == len(crit)  # every critical point of the first component drawn
    assert joint_pairs(7) == [(0, 1), (2, 3), (4, 5), (5, 6)] and joint_pairs(3) == [(0, 1),
                                                                                     (1, 2)]
    written_png(fig, tmp_path)


def test_theory_figure(tmp_path):
    from fault_tolerance.plots.theory import theory_figure

    report = ft.theory(8, 6, 2)
    fig = theory_figure(report)
    bounds, speed = fig.axes  # the bound per level; the speed ratio on the twin axis
    np.testing.assert_array_equal(bar_heights(bounds), [lv.bound for lv in report.levels])
    np.testing.assert_allclose(speed.get_lines()[0].get_ydata(),
                               [100 * lv.speed_bound for lv in report.levels])
    written_png(fig, tmp_path)
