"""``map --failure-mode`` / ``--failure-probability``: the series against a per-sample oracle."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.failures import free_swinging_jacobian
from fault_tolerance.mapping import map as run_map
from fault_tolerance.sampling import chunk_configurations, chunk_count, joint_box

P = [0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01]


def _oracle(mech, samples, chunk_size, p):
    """Per sample, one at a time: worst free rho_1 and the expected rho given one failure."""
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    qs = np.vstack([chunk_configurations(lo, hi, 0, c, chunk_size, samples)
                    for c in range(chunk_count(samples, chunk_size))])
    wc = ft.worst_case(mech, qs, max_failures=1)
    p = np.array(p)
    P1 = np.array([p[i] * np.prod(np.delete(1 - p, i)) for i in range(mech.n)])
    weights = P1 / P1.sum()
    free_worst, kept, exp_locked, exp_free, critical = [], [], [], [], np.zeros(mech.n)
    for q, sing, rho1 in zip(qs, wc.singular, wc.rho1, strict=True):
        if sing:
            continue
        J, M = mech.jacobian(q), mech.mass_matrix(q)
        w = np.prod(np.linalg.svd(J, compute_uv=False))
        rho = []
        for i in range(mech.n):  # w(J_free) by SVD (a Gram determinant squares the noise)
            Jf = free_swinging_jacobian(J, M, i)
            rho.append(np.prod(np.linalg.svd(Jf, compute_uv=False)) / w)
        rho = np.where(np.array(rho) < 1e-7, 0.0, rho)
        free_worst.append(rho.min())
        kept.append(rho[:-1].min())  # without the last joint (free-critical everywhere)
        exp_locked.append(rho1 @ weights)
        exp_free.append(rho @ weights)
        critical += rho < 1e-7
    R = len(free_worst)
    return (np.array(free_worst), np.array(kept), np.array(exp_locked), np.array(exp_free),
            critical / R)


def test_map_failure_series_match_the_oracle(load_robot):
    mech = load_robot("xarm7")
    samples, chunk = 160, 64
    res = run_map("xarm7", samples=samples, chunk_size=chunk, failure_mode="both",
                  probabilities=P)
    fm = res.failure_models
    free_worst, kept, exp_locked, exp_free, critical = _oracle(mech, samples, chunk, P)
    assert fm.free_excluded_joints == ("joint7",)
    assert kept.max() > 0.01  # the kept series is informative where free_worst is 0
    for name, values in (("free_worst", free_worst), ("free_worst_kept", kept),
                         ("expected_locked", exp_locked),
                         ("expected_free", exp_free)):
        s = fm.get(name)
        assert s.count == values.size == res.stats.regular
        assert s.mean == pytest.approx(values.mean(), abs=1e-9)
        assert s.min == pytest.approx(values.min(), abs=1e-9)
        assert s.max == pytest.approx(values.max(), abs=1e-9)
        assert s.std == pytest.approx(values.std(), abs=1e-7)
    np.testing.assert_allclose(fm.free_critical_fraction, critical)
    assert fm.free_critical_fraction[-1] == 1.0  # a free last joint is always critical
    d = res.to_dict()
    assert d["failure_mode"] == "both" and d["probabilities"] == P
    assert set(d["failure_models"]) >= {"free_worst", "free_worst_kept", "expected_locked",
                                        "expected_free", "free_critical_fraction"}
    assert d["failure_models"]["free_excluded_joints"] == ["joint7"]
    # the locked statistics are those of a map without failure models
    plain = run_map("xarm7", samples=samples, chunk_size=chunk)
    assert plain.failure_models is None and plain.to_dict()["failure_models"] is None
    assert plain.levels[0].mean == res.levels[0].mean


@pytest.mark.slow
def test_map_free_series_leave_out_the_joints_that_cannot_fail(load_robot):
    """Stop 37's audit: --exclude-failures changed the locked level but the free series
    still took the excluded joint's rho (free_worst 0 everywhere, joint7 critical 100 %)."""
    mech = load_robot("xarm7")
    samples, chunk = 96, 48
    res = run_map("xarm7", samples=samples, chunk_size=chunk, failure_mode="free",
                  exclude_failures=["joint7"])
    fm = res.failure_models
    _, kept, _, _, _ = _oracle(mech, samples, chunk, P)  # kept: without joint7
    s = fm.get("free_worst")
    assert s.min == pytest.approx(kept.min(), abs=1e-9) and s.min > 0
    assert s.mean == pytest.approx(kept.mean(), abs=1e-9)
    assert fm.free_critical_fraction[-1] == 0.0 and fm.free_worst_fraction[-1] == 0.0
    assert fm.free_worst_fraction.sum() == pytest.approx(1.0)


def test_map_probabilities_only_and_equal_p(load_robot):
    """Equal p_i: the expected locked rho given one failure is the mean of rho_i per sample."""
    samples, chunk = 256, 128
    res = run_map("table2-7r", samples=samples, chunk_size=chunk, probabilities=[0.05] * 7)
    mech = load_robot("table2-7r")
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    qs = np.vstack([chunk_configurations(lo, hi, 0, c, chunk, samples) for c in range(2)])
    wc = ft.worst_case(mech, qs, max_failures=1)
    means = wc.rho1[~wc.singular].mean(axis=1)
    s = res.failure_models.get("expected_locked")
    assert s.mean == pytest.approx(means.mean(), abs=1e-12)
    assert [x.name for x in res.failure_models.series] == ["expected_locked", "keep_locked"]


def test_map_cli(run_cli):
    code, out, err = run_cli("map", "panda", "--samples", "256", "--chunk-size", "128",
                             "--failure-mode", "free", "--failure-probability",
                             ",".join(map(str, P)), "--json", "--no-progress")
    assert code == 0, err
    data = json.loads(out)
    assert data["failure_mode"] == "free"
    assert set(data["failure_models"]) >= {"free_worst", "expected_free"}
    assert "expected_locked" not in data["failure_models"]
    code, out, _ = run_cli("map", "panda", "--samples", "256", "--chunk-size", "128",
                           "--failure-mode", "both", "--no-progress")
    assert code == 0 and "failure models over the sampled joint space (both)" in out
    assert "panda_joint7 100.00 %" in out


@pytest.mark.parametrize("argv, message", [
    (["table2-7r", "--failure-mode", "free"], "--failure-mode free needs link masses and inertias"),
    (["panda", "--failure-probability", "0.1,0.1"], "2 failure probabilities for 7 joints"),
    (["panda", "--failure-probability", "0,0,0,0,0,0,0"], "probability of exactly one failure"),
])
def test_map_cli_errors(run_cli, argv, message):
    code, out, err = run_cli("map", *argv, "--samples", "64", "--no-progress")
    assert code == 2 and out == "" and err.startswith("error:") and message in err


@pytest.mark.slow
def test_map_plot_with_failure_models(run_cli, tmp_path):
    png = tmp_path / "map.png"
    code, _, err = run_cli("map", "panda", "--samples", "128", "--chunk-size", "64",
                           "--failure-mode", "both", "--failure-probability",
                           ",".join(map(str, P)), "--plot", str(png), "--no-progress")
    assert code == 0, err
    assert png.stat().st_size > 20_000


def test_map_keep_probability_and_voxel_columns_match_analyze(load_robot, tmp_path):
    """keep_* per sample is analyze's keep_probability (K = 2, rho_min); --out has the
    per-voxel mean_/best_ columns of every series (oracle: group the samples by voxel)."""
    from fault_tolerance.failures import analyze_failures
    from fault_tolerance.mapping.output import read, write
    from fault_tolerance.mapping.voxels import voxel_keys

    mech = load_robot("xarm7")
    samples, chunk, K, rho_min = 48, 16, 2, 0.1
    res = run_map("xarm7", samples=samples, chunk_size=chunk, failure_mode="both",
                  probabilities=P, max_failures=K, rho_min=rho_min)
    box = joint_box(mech)
    lo, hi = box.lower, box.upper
    qs = np.vstack([chunk_configurations(lo, hi, 0, c, chunk, samples)
                    for c in range(chunk_count(samples, chunk))])
    wc = ft.worst_case(mech, qs, max_failures=1)
    keep_l, keep_f, exp_l, keys = [], [], [], []
    for q, sing in zip(qs, wc.singular, strict=True):
        if sing:
            continue
        fr = analyze_failures(mech.jacobian(q), K, mech.joint_names,
                              mass_matrix=mech.mass_matrix(q), failure_mode="both",
                              probabilities=P, rho_min=rho_min)
        keep_l.append(fr.locked_probabilities.keep_probability)
        keep_f.append(fr.free_probabilities.keep_probability)
        exp_l.append(fr.locked_probabilities.levels[0].expected_rho)
        keys.append(voxel_keys(mech.tip_positions(q[None]), res.workspace.size)[0])
    fm = res.failure_models
    assert fm.rho_min == (rho_min, rho_min)
    for name, values in (("keep_locked", keep_l), ("keep_free", keep_f)):
        s = fm.get(name)
        assert s.count == len(values)
        assert s.mean == pytest.approx(np.mean(values), abs=1e-12)
        assert s.min == pytest.approx(min(values), abs=1e-12)
        assert s.max == pytest.approx(max(values), abs=1e-12)
    out = tmp_path / "m.npz"
    write(res, out)
    cols, stats = read(out)
    assert stats["failure_models"]["rho_min"] == [rho_min, rho_min]
    col_keys = voxel_keys(np.column_stack([cols[a] for a in "xyz"]), res.workspace.size)
    keys, exp_l, keep_l = np.array(keys), np.array(exp_l), np.array(keep_l)
    for k in np.unique(keys):
        row = int(np.flatnonzero(col_keys == k)[0])
        mine = keys == k
        assert cols["mean_expected_locked"][row] == pytest.approx(exp_l[mine].mean(), abs=1e-12)
        assert cols["best_keep_locked"][row] == pytest.approx(keep_l[mine].max(), abs=1e-12)
    assert {f"{a}_{s}" for a in ("mean", "best") for s in
            ("free_worst", "expected_free", "keep_free")} <= set(cols)


def test_map_rho_min_errors(run_cli):
    code, out, err = run_cli("map", "xarm7", "--samples", "8", "--rho-min", "1.5",
                             "--failure-probability", ",".join(map(str, P)), "--no-progress")
    assert code == 2 and out == "" and "--rho-min must be a number in [0, 1]" in err
    with pytest.raises(ft.errors.InputError, match="needs failure probabilities"):
        run_map("xarm7", samples=8, rho_min=0.2)
    code, out, err = run_cli("map", "xarm7", "--samples", "64", "--chunk-size", "32",
                             "--failure-probability", ",".join(map(str, P)), "--rho-min", "0.2",
                             "--no-progress")
    assert code == 0, err
    assert "keep_locked" in out and "ρ_min = 0.2000 (f = 1)" in out
