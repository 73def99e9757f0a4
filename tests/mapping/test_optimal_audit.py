"""Audit of ``map --optimize``: time limit, refinement, --exclude-failures, joint limits,
--max-work, options of the other mode, a region out of reach."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.engine.options import EngineOptions
from fault_tolerance.errors import ProblemTooLarge
from fault_tolerance.mapping.optimal import OptimalSettings, optimal_map
from fault_tolerance.mapping.optimal.optimum import TargetOptima
from fault_tolerance.mapping.optimal.run import _per_cell, run_optimal_map
from fault_tolerance.robot.spec import RobotSpec
from tests.helpers import DATA

PLANAR3R = str(DATA / "planar3r.csv")
DOWN = (3.1416, 0.0, 0.0)  # the tool pointing down


class FirstTasks(EngineOptions):
    """An engine whose time limit stops it after its first two tasks (deterministically)."""

    def run(self, fn, chunks, **kw):  # type: ignore[override]
        return super().run(fn, list(chunks)[:2], **kw)


def _optima(reachable, value):
    value = np.asarray(value, float)
    return TargetOptima(np.asarray(reachable, bool), value,
                        np.tile(value[:, None], (1, 2)), np.zeros(len(value), np.int64))


def test_per_cell_keeps_the_cells_whose_targets_all_finished():
    # 3 cells of 2 rolls each; the engine returned the first 3 targets only
    cell_of, roll = np.repeat(np.arange(3), 2), np.tile([0.0, 1.0], 3)
    parts = [_optima([False, True], [np.nan, 0.4]), _optima([True], [0.2])]
    reach, best, q, rolls = _per_cell(3, 2, cell_of, roll, parts)
    assert reach.tolist() == [True] and best.tolist() == [0.4] and rolls.tolist() == [1.0]
    assert q.tolist() == [[0.4, 0.4]]
    # cell 1 has one of its rolls in: not counted, neither as unreachable nor as reached
    none = _per_cell(3, 2, cell_of, roll, [])
    assert [len(a) for a in none] == [0, 0, 0, 0]


@pytest.mark.slow
def test_a_time_limit_gives_the_first_cells_of_the_full_map_labelled_timed_out():
    settings = OptimalSettings(cell=0.5, chunk=8)
    spec = RobotSpec.of(PLANAR3R, task="planar")
    full = run_optimal_map(spec, settings)
    part = run_optimal_map(spec, settings, engine=FirstTasks(time_limit=1000.0))
    g, f = part.grid, full.grid
    assert part.timed_out and not full.timed_out
    assert g.cells == 16 and g.requested == f.cells > 16
    np.testing.assert_array_equal(g.centres, f.centres[:16])
    np.testing.assert_array_equal(g.reachable, f.reachable[:16])
    np.testing.assert_array_equal(g.best, f.best[:16])
    d = part.to_dict()
    assert d["timed_out"] is True and d["grids"][0]["requested"] == f.cells


def test_a_time_limit_stops_the_grids_after_the_one_it_cuts():
    settings = OptimalSettings(cell=0.5, refine=2, chunk=8)
    spec = RobotSpec.of(PLANAR3R, task="planar")
    part = run_optimal_map(spec, settings, engine=FirstTasks(time_limit=1000.0))
    coarse = part.grids[0]
    assert part.timed_out and len(part.grids) == 1 and coarse.size == 1.0
    assert coarse.cells == min(16, coarse.requested)


def test_cli_time_limit_no_traceback(run_cli):
    code, out, err = run_cli("map", PLANAR3R, "--task", "planar", "--optimize", "--voxel",
                             "0.1", "--no-progress", "--time-limit", "1e-9")
    assert code == 2 and out == "" and err.count("error:") == 1
    assert "--time-limit" in err and "Traceback" not in err


@pytest.mark.slow
def test_refine_does_not_change_the_finest_grid():
    # the 1.6 m cells' centres are out of reach (the old refinement emptied the map)
    one = optimal_map("panda", cell=0.4, refine=1, slice=("z", 0.4))
    three = optimal_map("panda", cell=0.4, refine=3, slice=("z", 0.4))
    assert [g.size for g in three.grids] == [1.6, 0.8, 0.4]
    assert not three.grids[0].reachable.any()
    a, b = one.grid, three.grid
    assert a.reachable.sum() == 16
    np.testing.assert_array_equal(a.centres, b.centres)
    np.testing.assert_array_equal(a.reachable, b.reachable)
    np.testing.assert_allclose(a.best, b.best, rtol=0, atol=1e-12)
    assert three.fraction == one.fraction


@pytest.fixture(scope="module")
def down_map():
    """Panda, tool down, the plane z = -0.2 (traced method; 12 cells with q6 > pi)."""
    return optimal_map("panda", cell=0.2, orientation=DOWN, slice=("z", -0.2))


@pytest.mark.slow
def test_reported_configurations_lie_inside_the_limits_and_reach_their_cell(down_map):
    import pinocchio as pin

    mech = ft.load("panda")
    g = down_map.grid
    ok = ~np.isnan(g.best)
    q = g.q[ok]
    assert ok.sum() == 44
    assert np.all((q >= mech.lower) & (q <= mech.upper))
    assert np.sum(q[:, 5] > np.pi) == 12  # wrapped to [-pi, pi) these were below the limit
    np.testing.assert_allclose(mech.tip_positions(q), g.centres[ok], atol=1e-9)
    R = pin.rpy.rpyToMatrix(*DOWN)
    for qi in q[:5]:
        np.testing.assert_allclose(mech.tip_pose(qi).rotation, R, atol=1e-9)
    wc = ft.worst_case(mech, q, max_failures=1)
    np.testing.assert_allclose(wc.worst[:, 0], g.best[ok], rtol=0, atol=1e-12)


def _rho1_without(mech, q, excluded):
    """min over the joints that can fail of rho_i = |N_i| (null space of the 6 x 7 J)."""
    out = []
    for qi in q:
        _, _, vt = np.linalg.svd(mech.jacobian(qi))
        rho = np.abs(vt[-1])  # r = 1: the unit null vector
        out.append(np.delete(rho, excluded).min())
    return np.array(out)


@pytest.mark.slow
def test_exclude_failures_takes_the_worst_case_over_the_other_joints(down_map):
    mech = ft.load("panda")
    res = optimal_map("panda", cell=0.2, orientation=DOWN, slice=("z", -0.2),
                      exclude_failures=["panda_joint4"])
    assert res.cannot_fail == ("panda_joint4",)
    assert res.to_dict()["excluded_joints"] == ["panda_joint4"]
    g = res.grid
    ok = ~np.isnan(g.best)
    np.testing.assert_array_equal(g.reachable, down_map.grid.reachable)
    # the value is the worst case over the 6 other joints, computed independently
    np.testing.assert_allclose(g.best[ok], _rho1_without(mech, g.q[ok], [3]), atol=1e-9)
    # and it is a different (higher) optimum: joint 4 no longer limits it
    assert np.all(g.best[ok] >= down_map.grid.best[ok] - 1e-9)
    assert np.median(g.best[ok]) > np.median(down_map.grid.best[ok]) + 1e-3


@pytest.mark.slow
def test_exclude_failures_applies_to_the_ascent_too():
    # the position task (r = 2: ascent and SLSQP polish): the value is over the others only
    kw = dict(cell=0.4, slice=("z", 0.4))
    res = optimal_map("panda", exclude_failures=["panda_joint1"], **kw)
    base = optimal_map("panda", **kw)
    assert res.method == "ascent"
    arm = ft.load("panda", task="position").with_cannot_fail(["panda_joint1"])
    ok = ~np.isnan(res.grid.best)
    assert ok.sum() == 16
    wc = ft.worst_case(arm, res.grid.q[ok], max_failures=1)
    np.testing.assert_allclose(wc.worst[:, 0], res.grid.best[ok], atol=1e-9)
    assert np.median(res.grid.best[ok]) > np.median(base.grid.best[ok]) + 1e-3


@pytest.mark.slow
def test_cli_exclude_failures_is_in_the_document(run_cli):
    code, out, err = run_cli("map", PLANAR3R, "--task", "planar", "--optimize", "--voxel",
                             "0.5", "--exclude-failures", "joint1", "--json", "--no-progress")
    assert code == 0, err
    assert json.loads(out)["excluded_joints"] == ["joint1"]


@pytest.mark.slow
def test_max_work_refuses_up_front():
    with pytest.raises(ProblemTooLarge, match=r"targets .* more than the limit"):
        optimal_map(PLANAR3R, task="planar", cell=0.05, max_work=0.05)


@pytest.mark.slow
def test_cli_max_work_refuses_with_the_estimate(run_cli, tmp_path):
    out = tmp_path / "cells.parquet"
    code, stdout, err = run_cli("map", PLANAR3R, "--task", "planar", "--optimize", "--voxel",
                                "0.02", "--max-work", "0.1", "--out", str(out))
    assert code == 2 and stdout == "" and err.count("error:") == 1
    assert "--max-work 0.1" in err and "--time-limit SECONDS" in err and "targets" in err
    assert not out.exists()


@pytest.mark.parametrize("extra, message", [
    (("--orientation", "0,0,0"), "--orientation is an option of the per-point optimal map"),
    (("--z", "0.3"), "--z is an option of the per-point optimal map"),
    (("--refine", "2"), "--refine is an option of the per-point optimal map"),
    (("--refine", "1", "--seeds", "32"), "--refine, --seeds are options"),
    (("--adapt-workspace",), "--adapt-workspace is an option"),
    (("--optimize", "--rolls", "4"), "--rolls samples the roll about --tool-axis"),
    (("--optimize", "--chunk-size", "5"), "--chunk-size sizes the sampled map's tasks"),
])
def test_cli_options_of_the_other_mode_are_refused(run_cli, extra, message):
    code, out, err = run_cli("map", "panda", "--samples", "100", "--voxel", "0.5", *extra)
    assert code == 2 and out == "" and err.count("error:") == 1
    assert message in err


def test_cli_chunk_size_still_works_on_the_sampled_map(run_cli):
    code, out, err = run_cli("map", "panda", "--samples", "64", "--chunk-size", "16",
                             "--json", "--no-progress")
    assert code == 0, err
    assert json.loads(out)["chunk_size"] == 16


def test_cli_plane_out_of_reach_is_refused(run_cli, tmp_path):
    out = tmp_path / "cells.parquet"
    code, stdout, err = run_cli("map", "panda", "--optimize", "--voxel", "0.2", "--z", "5",
                                "--out", str(out), "--no-progress")
    assert code == 2 and stdout == "" and err.count("error:") == 1
    assert "the plane z = 5 m holds no cell of the reach" in err and "z in [" in err
    assert not out.exists()


def test_an_orientation_reached_nowhere_on_the_plane_is_refused():
    spec = RobotSpec.of(PLANAR3R, task="planar")
    settings = OptimalSettings(cell=0.5, slice=("x", 2.2))  # within the samples' reach
    res = run_optimal_map(spec, settings)
    assert res.grid.cells > 0
    far = replace(settings, slice=("x", 2.45))
    with pytest.raises(ft.FaultToleranceError, match="holds no"):
        run_optimal_map(spec, far)
