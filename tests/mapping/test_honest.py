"""Issue 25, honest map statistics: certified quantiles, structural zero sets, f > r, warnings."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.quantiles import (
    BINS,
    bin_edges,
    certified_quantiles,
    fine_bins,
    fine_histogram,
    format_certified,
)
from fault_tolerance.failures.zero_sets import structural_zeros
from fault_tolerance.mapping import map as ft_map
from fault_tolerance.mapping.result import QUANTILES
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling.points import chunk_configurations
from tests.helpers import DATA

QS = np.array(QUANTILES)


@pytest.mark.parametrize("name", ["small", "tiny", "zeros", "wide", "few", "one"])
def test_certified_quantiles_contain_numpy_quantile(name):
    rng = np.random.default_rng(7)
    values = {
        "small": rng.random(20_000) ** 8,           # down to 1e-30, most below 1e-3
        "tiny": rng.exponential(2e-5, 5_000),       # the free-swinging scale of issue 25
        "zeros": np.r_[np.zeros(300), rng.random(700)],
        "wide": rng.random(3_000) * 40.0,           # free-swinging rho may exceed 1
        "few": rng.random(3),
        "one": np.array([0.25]),
    }[name]
    cq = certified_quantiles(fine_histogram(values), QS, values.min(), values.max())
    exact = np.quantile(values, QS)
    assert np.all(cq.lower <= exact) and np.all(exact <= cq.upper)
    assert np.all(cq.lower <= cq.estimate) and np.all(cq.estimate <= cq.upper)
    inner = (cq.lower > 0) & (exact > 0) & (exact < 2.0 ** 10)
    # a bin is at most 1/512 of its lower edge wide: two bins bound the interval
    assert np.all((cq.upper - cq.lower)[inner] <= 2.5 * exact[inner] / 512 + 1e-300)
    for text, lo, hi in zip(cq.formatted(), cq.lower, cq.upper):
        assert lo <= float(text) <= hi


def test_bins_are_exact_at_their_edges():
    edges = np.ldexp(1.0 + np.arange(512) / 512, -7)
    lo, hi = bin_edges(fine_bins(edges))
    np.testing.assert_array_equal(lo, edges)
    assert np.all(hi > edges)
    assert fine_bins(np.array([0.0, -1.0, np.nan]))[0] == 0
    assert fine_bins(np.array([1e6]))[0] == BINS - 1
    assert format_certified(0.1234, 0.0, 1e-18) == "0"
    assert format_certified(2.29e-4, 2.285e-4, 2.295e-4) == "0.000229"


def test_map_quantiles_hold_the_exact_quantiles_of_its_samples():
    mech = ft.load("panda")
    res = ft_map(mech, samples=4096, chunk_size=4096)
    qs = chunk_configurations(res.lower, res.upper, 0, 0, 4096, 4096)
    wc = worst_case(mech, qs, max_failures=1)
    rho = wc.worst[~wc.singular, 0]
    exact = np.quantile(rho, QS)
    cq = res.levels[0].quantile_bounds
    assert np.all(cq.lower <= exact) and np.all(exact <= cq.upper)
    np.testing.assert_allclose(res.levels[0].quantiles, exact, rtol=4e-3)
    assert res.levels[0].quantiles[QS.tolist().index(0.95)] < res.levels[0].best


def test_free_swinging_series_quantiles_are_certified():
    mech = ft.load("panda")
    res = ft_map(mech, samples=1024, chunk_size=1024, failure_mode="free")
    s = res.failure_models.get("free_worst_kept")
    assert s.quantile_bounds is not None
    assert np.all(s.quantile_bounds.lower <= s.quantiles)
    assert np.all(s.quantiles <= s.quantile_bounds.upper)
    # the small values of issue 25 are resolved to 0.2 %, not to 1e-3
    q05 = s.quantiles[QS.tolist().index(0.05)]
    lo, hi = s.quantile_bounds.lower[1], s.quantile_bounds.upper[1]
    assert hi - lo <= 0.005 * q05


def test_structural_zero_sets_of_ur5_position_and_iiwa_elbow():
    ur5 = structural_zeros(ft.load("ur5", task="position"), 3)
    assert not len(ur5.level(1).zero)
    names = ur5.joint_names
    assert [[names[i] for i in s] for s in ur5.level(2).minimal] == [
        ["shoulder_pan_joint", "wrist_2_joint"]]
    assert len(ur5.level(3).zero) == 11 and ur5.level(3).total == 20
    # kept: the three parallel axes (lift, elbow, wrist 1) move the tool point in a plane,
    # and wrist 3 does not move it: failing pan, wrist 2 and wrist 3 is zero, but not minimal
    zero3 = {tuple(s) for s in ur5.level(3).zero}
    assert (0, 4, 5) in zero3 and (0, 4, 5) not in ur5.level(3).minimal
    assert (0, 4) in ur5.level(2).minimal
    assert ur5.certificate <= 1e-7 and ur5.margin > 0.05  # 1e-7 vs 0.076: a clear gap
    iiwa = structural_zeros(ft.load(str(DATA / "iiwa14-dh.csv")), 2)
    assert iiwa.critical_joints() == ("joint4",)
    assert iiwa.level(2).every  # f = 2 > r = 1
    panda = structural_zeros(ft.load("panda"), 1)
    assert panda.critical_joints() == () and panda.margin > 0.1


def test_structural_zero_sets_match_a_rank_test():
    mech = ft.load("ur5", task="position")
    st = structural_zeros(mech, 3)
    rng = np.random.default_rng(3)
    J = mech.jacobian(rng.uniform(-3, 3, mech.n))
    for f in (2, 3):
        zero = {tuple(s) for s in st.level(f).zero}
        for s in ft.subsets(mech.n, f):
            kept = np.delete(J, s, axis=1)
            rank = np.linalg.matrix_rank(kept, tol=1e-9)
            assert (rank < mech.m) == (tuple(s) in zero)


def test_search_ur5_position_names_the_structural_levels():
    res = ft.search(ft.load("ur5", task="position"), starts=4, screen=256, seed=0)
    lv = {lvl.f: lvl for lvl in res.levels}
    assert lv[1].optimized and not lv[1].structural_zero
    assert not lv[2].optimized and lv[2].structural_zero
    assert not lv[3].optimized and lv[3].structural_zero
    assert lv[2].zero_sets["minimal"] == [["shoulder_pan_joint", "wrist_2_joint"]]
    assert "structural" in res.message and "shoulder_pan_joint, wrist_2_joint" in res.message


def test_map_f_above_r_names_no_worst_subset(run_cli):
    code, out, err = run_cli("map", "table2-7r", "--samples", "2000", "--chunk-size", "1024",
                             "--voxel", "0.3", "--failures", "2", "--json")
    assert code == 0, err
    d = json.loads(out)
    f1, f2 = d["failures"]
    assert f1["worst_joints"] and f1["structural_zero"] is False
    assert f2["worst_joints"] is None and f2["worst_fraction"] is None
    assert f2["structural_zero"] is True and f2["zero_sets"]["every_set"] is True
    assert f2["fraction_at_bound_threshold"] is None
    assert d["critical_joints"] == []
    assert d["structural_zeros"]["levels"][0]["zero_sets"] == 0


def test_map_critical_joints_are_structural_not_sampled():
    res = ft_map(str(DATA / "iiwa14-dh.csv"), samples=2048, chunk_size=1024, voxel=0.3)
    assert res.critical_joints == ("joint4",)
    for seed in (0, 1, 2):
        assert ft_map("panda", samples=2048, chunk_size=1024, seed=seed).critical_joints == ()


def test_undersampled_map_warns_and_reports_intervals(run_cli):
    code, out, err = run_cli("map", "panda", "--samples", "2000", "--chunk-size", "1024",
                             "--json")
    assert code == 0, err
    assert "warning:" in err and "fewer than 10 regular samples" in err
    ws = json.loads(out)["workspace"]
    lo, hi = ws["fraction_interval"]
    assert lo <= ws["fraction_best_at_threshold"] <= hi
    assert ws["undersampled_fraction"] > 0.5
    code, out, err = run_cli("map", str(DATA / "planar4r.csv"), "--task", "planar",
                             "--samples", "50000", "--voxel", "0.5", "--json")
    assert code == 0 and "fewer than" not in err
    assert 0 < json.loads(out)["workspace"]["undersampled_fraction"] < 0.1


def test_analyze_reports_structural_zero_sets(run_cli):
    code, out, err = run_cli("analyze", "ur5", "--task", "position", "--json")
    assert code == 0, err
    st = json.loads(out)["structural_zeros"]
    assert st["levels"][1]["minimal"] == [["shoulder_pan_joint", "wrist_2_joint"]]
    code, out, err = run_cli("analyze", str(DATA / "iiwa14-dh.csv"), "--q",
                             "0.1,0.5,0.2,1.0,0.3,0.4,0.5")
    assert code == 0 and "minimal sets: joint4" in out
