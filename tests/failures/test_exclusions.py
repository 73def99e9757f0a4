"""Joints that cannot fail (--exclude-failures): every worst case is over the other failed sets.

Oracles: the numpy column-deletion reference kernel with the excluded subsets masked by hand,
and the full per-subset lists of an analysis without exclusion filtered by hand.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.batch.kernel import worst_case_jacobians
from fault_tolerance.batch.reference import deletion_rho
from fault_tolerance.core.subsets import failable_subsets, subsets
from fault_tolerance.errors import InputError
from fault_tolerance.failures.model import FailureModel


def _masked_worst(Js, f, exclude):
    """Worst rho over the f-subsets without an excluded joint, by column deletion."""
    w = np.prod(np.linalg.svd(Js, compute_uv=False), axis=1)
    rho = deletion_rho(Js, w, f)
    keep = ~np.isin(subsets(Js.shape[2], f), exclude).any(axis=1)
    return rho[:, keep].min(axis=1), np.flatnonzero(keep)[np.argmin(rho[:, keep], axis=1)]


@pytest.mark.parametrize("exclude", [(3,), (0, 5), (1, 2, 7)])
def test_kernel_worst_case_skips_excluded_subsets(table4, exclude):
    qs = np.random.default_rng(4).uniform(-2, 2, (64, table4.n))
    Js = table4.jacobians(qs)
    wc = worst_case_jacobians(Js, 2, exclude=exclude)
    for f in (1, 2):
        worst, which = _masked_worst(Js, f, exclude)
        np.testing.assert_allclose(wc.worst[:, f - 1], worst, rtol=0, atol=1e-10)
        np.testing.assert_array_equal(wc.worst_subset[:, f - 1], which)
        # the worst subset never holds an excluded joint
        assert not np.isin(subsets(table4.n, f)[wc.worst_subset[:, f - 1]], exclude).any()
    # rho1 keeps every column; the single-level worst case ignores the excluded ones
    assert wc.rho1.shape == (64, table4.n)
    np.testing.assert_array_equal(ft.worst_case_batch(Js, 2, exclude=exclude), wc.worst[:, 1])


def test_worst_case_takes_names_and_the_mechanism_s_own(table4):
    qs = np.random.default_rng(5).uniform(-2, 2, (50, table4.n))
    by_index = ft.worst_case(table4, qs, 2, exclude=(1, 4))
    by_name = ft.worst_case(table4, qs, 2, exclude=["joint2", "joint5"])
    own = ft.worst_case(table4.with_cannot_fail(["joint5", "joint2"]), qs, 2)
    for a in (by_name, own):
        np.testing.assert_array_equal(a.worst, by_index.worst)
        np.testing.assert_array_equal(a.worst_subset, by_index.worst_subset)
    plain = ft.worst_case(table4, qs, 2)
    assert np.all(by_index.worst >= plain.worst - 1e-15)  # fewer sets: never a worse case


def test_failable_subsets_are_rows_of_the_full_list():
    idx, rows = failable_subsets(7, 3, (2, 5))
    np.testing.assert_array_equal(subsets(7, 3)[rows], idx)
    assert len(idx) == 10 and not np.isin(idx, (2, 5)).any()  # C(5, 3)
    full, none = failable_subsets(7, 3)
    assert none is None and full is subsets(7, 3)


def test_analyze_levels_hold_the_failable_sets_only(panda):
    J = panda.jacobian(np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6]))
    full = ft.analyze(J, 3, joint_names=panda.joint_names)
    cut = ft.analyze(J, 3, joint_names=panda.joint_names, exclude=["panda_joint4", 0])
    assert cut.excluded == ("panda_joint1", "panda_joint4")
    for a, b in zip(full.levels, cut.levels):
        keep = ~np.isin(a.subsets, (0, 3)).any(axis=1)
        np.testing.assert_array_equal(b.subsets, a.subsets[keep])
        np.testing.assert_allclose(b.rho, a.rho[keep], rtol=0, atol=1e-15)
        assert b.worst == pytest.approx(a.rho[keep].min(), abs=1e-15)
        assert b.mean == pytest.approx(a.rho[keep].mean(), abs=1e-15)
    doc = cut.to_dict()
    assert doc["excluded_joints"] == ["panda_joint1", "panda_joint4"]


def test_a_joint_that_cannot_fail_is_never_critical(panda):
    J = panda.jacobian(panda.q0)  # joints 2, 4 and 6 are critical here
    assert ft.analyze(J, 1, joint_names=panda.joint_names).critical_joints == (
        "panda_joint2", "panda_joint4", "panda_joint6")
    rep = ft.analyze_mechanism(panda.with_cannot_fail(["panda_joint2", "panda_joint6"]))
    assert rep.critical_joints == ("panda_joint4",)
    assert "panda_joint4" in rep.verdict() and "panda_joint2" not in rep.verdict()


@pytest.mark.parametrize("bad, match", [
    (["nope"], "unknown joint 'nope'"),
    (["joint1", "joint1"], "names a joint twice"),
    ([f"joint{i}" for i in range(1, 8)], "leaves no joint that can fail"),
])
def test_bad_exclusions_are_refused(table2, bad, match):
    with pytest.raises(InputError, match=match):
        table2.with_cannot_fail(bad)


def test_more_failures_than_failable_joints_is_refused(table2):
    mech = table2.with_cannot_fail([f"joint{i}" for i in range(1, 6)])
    with pytest.raises(InputError, match="max_failures must be <= 2: 5 of the 7 joints"):
        ft.worst_case(mech, mech.q0, 3)


def test_failure_model_applies_and_checks_probabilities(table2):
    model = FailureModel.of(exclude_failures=["joint3"])
    assert model.apply(table2).cannot_fail == ("joint3",)
    with pytest.raises(InputError, match="cannot fail has failure probability 0"):
        FailureModel.of(probabilities=[0.1] * 7, exclude_failures="joint3").check(table2)
    FailureModel.of(probabilities=[0.1, 0.1, 0, 0.1, 0.1, 0.1, 0.1],
                    exclude_failures="joint3").check(table2)


def test_cli_analyze_names_the_excluded_joints(run_cli):
    code, out, err = run_cli("analyze", "panda", "--exclude-failures", "panda_joint4",
                             "--q", "0.3,-0.5,0.2,-2.0,0.1,1.8,0.6", "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["excluded_joints"] == ["panda_joint4"]
    listed = [tuple(e["joints"]) for e in doc["failures"][0]["indices"]]
    assert ("panda_joint4",) not in listed and len(listed) == 6
    code, out, err = run_cli("analyze", "panda", "--exclude-failures", "panda_joint9")
    assert code == 2 and "--exclude-failures: unknown joint 'panda_joint9'" in err


@pytest.mark.slow
def test_search_never_reports_an_excluded_joint(load_robot):
    mech = load_robot("planar4r", task="planar-position")
    res = ft.search(mech, max_failures=2, starts=2, screen=256, seed=0,
                    exclude_failures=["joint1"])
    assert res.report.excluded == ("joint1",)
    # stop 37's audit: the document did not say so (analyze, map and rank do)
    assert res.excluded_joints == ("joint1",) and res.to_dict()["excluded_joints"] == ["joint1"]
    for lvl in res.levels:
        assert "joint1" not in lvl.worst_joints
    J = mech.jacobian(res.q)
    for lvl in res.levels:
        worst, _ = _masked_worst(J[None], lvl.f, (0,))
        assert lvl.worst == pytest.approx(worst[0], abs=1e-9)


@pytest.mark.slow
def test_map_worst_case_skips_the_excluded_joint(load_robot):
    res = ft.map("table2-7r", samples=512, max_failures=2, exclude_failures=["joint6"])
    assert res.cannot_fail == ("joint6",)
    assert res.to_dict()["excluded_joints"] == ["joint6"]
    for lvl in res.levels:
        six = np.isin(lvl.subsets, 5).any(axis=1)
        assert lvl.worst_fraction[six].sum() == 0
    plain = ft.map("table2-7r", samples=512, max_failures=2)
    assert res.levels[0].mean >= plain.levels[0].mean


def test_rank_post_failure_measures_skip_the_excluded_joint():
    cut = ft.rank("eq11-jacobian", orders=3, samples=128, exclude_failures=["joint7"])
    full = ft.rank("eq11-jacobian", orders=3, samples=128)
    col = list(full.measure_names).index("post_w_mean")
    pre = list(full.measure_names).index("pre_w_mean")
    np.testing.assert_array_equal(cut.measures[:, pre], full.measures[:, pre])
    assert np.all(cut.measures[:, col] >= full.measures[:, col] - 1e-12)
    with pytest.raises(InputError, match="unknown joint 'joint9'"):
        ft.rank("eq11-jacobian", orders=2, samples=8, exclude_failures=["joint9"])
