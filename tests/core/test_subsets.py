"""Many failure subsets: search, map, design and the gradients refuse millions up front, take
the rest in slices (the same bits), and the kernel's levels f >= 4 match column deletion."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.batch import kernel
from fault_tolerance.core import validate
from tests.helpers import expect_error, random_dh_table
from tests.oracles import all_rho_by_deletion


@pytest.fixture(scope="module")
def arm100(tmp_path_factory):
    """A random 100-row DH table (the shape of test_time_limit_bounds_a_100_joint_search)."""
    path = tmp_path_factory.mktemp("arm100") / "arm100.csv"
    path.write_text(random_dh_table(100, seed=0))
    return str(path)


@pytest.mark.parametrize("command", [
    ("search", "--starts", "1"),
    ("search", "--starts", "1", "--explore", "0"),
    ("map", "--samples", "64", "--no-progress"),
])
def test_millions_of_subsets_are_refused_up_front_by_the_cli(run_cli, arm100, command):
    # Before: search a ValueError traceback (1.5 GB), map "out of memory" after ~1 GB
    line = expect_error(run_cli, command[0], arm100, "--failures", "4", *command[1:])
    assert "4,087,975 failure subsets" in line and "C(100, 4) = 3,921,225" in line
    assert line.endswith("use --failures <= 3")


def test_millions_of_subsets_are_refused_by_the_library_in_python_terms(arm100):
    mech = ft.load(arm100)
    count = sum(math.comb(100, f) for f in range(1, 5))
    calls = [lambda: ft.search(mech, max_failures=4, starts=1),
             lambda: ft.map(mech, max_failures=4, samples=64),
             lambda: ft.worst_case(mech, mech.q0, max_failures=4)]
    for call in calls:
        with pytest.raises(ft.ProblemTooLarge, match="use max_failures <= 3") as e:
            call()
        assert e.value.count == count and e.value.parameter == "max_failures"
        assert "--" not in str(e.value)


def test_levels_of_four_and_more_failures_match_column_deletion():
    # f >= 4 takes the batched determinants (before: (B, C) instead of (C, B), a broadcast
    # ValueError for every batch); B = 1 and B = 3
    J = np.random.default_rng(4).standard_normal((3, 3, 9))
    for stack in (J[:1], J):
        wc = kernel.worst_case_jacobians(stack, 6)
        for b in range(len(stack)):
            for f in range(1, 7):
                rho = all_rho_by_deletion(stack[b], f)
                assert wc.worst[b, f - 1] == pytest.approx(rho.min(), abs=1e-9)
                assert rho[wc.worst_subset[b, f - 1]] == pytest.approx(rho.min(), abs=1e-9)


def test_a_hundred_joints_match_column_deletion():
    J = np.random.default_rng(5).standard_normal((1, 6, 100))
    wc = kernel.worst_case_jacobians(J, 2)
    for b in range(1):
        for f in (1, 2):
            rho = all_rho_by_deletion(J[b], f)
            assert wc.worst[b, f - 1] == pytest.approx(rho.min(), abs=1e-9)
            assert wc.worst_subset[b, f - 1] == np.argmin(rho)


def test_subsets_in_slices_give_the_same_bits(monkeypatch):
    J = np.random.default_rng(6).standard_normal((5, 3, 10))
    whole = kernel.worst_case_jacobians(J, 5)
    monkeypatch.setattr(validate, "SUBSET_SLICE_BYTES", 1)  # one subset per slice
    sliced = kernel.worst_case_jacobians(J, 5)
    np.testing.assert_array_equal(whole.worst, sliced.worst)
    np.testing.assert_array_equal(whole.worst_subset, sliced.worst_subset)


def test_a_design_whose_verification_would_be_refused_is_refused_up_front(run_cli):
    # Before: design --n 100 --failures 4 ran silently, to be refused by analyze at the end
    line = expect_error(run_cli, "design", "--n", "100", "--failures", "4")
    assert "4,087,975 failure subsets" in line and line.endswith("use --failures <= 3")
    with pytest.raises(ft.ProblemTooLarge, match="use max_failures <= 3"):
        ft.design_robot(100, max_failures=4)


def test_gradients_refuse_millions_of_subsets_and_slice_the_rest(arm100, monkeypatch):
    from fault_tolerance.robot import gradients

    mech = ft.load(arm100)
    with pytest.raises(ft.ProblemTooLarge, match="use f <= 3"):
        ft.rho_gradient(mech, mech.q0, 4)  # before: a MemoryError for (100, 3921225, 4, 4)
    rng = np.random.default_rng(7)
    J, dJ = rng.standard_normal((3, 8)), rng.standard_normal((3, 8, 8))
    whole = gradients.rho_squared_gradient(J, dJ, 3)
    monkeypatch.setattr(validate, "SUBSET_SLICE_BYTES", 1)  # one subset per slice
    sliced = gradients.rho_squared_gradient(J, dJ, 3)
    np.testing.assert_array_equal(whole[0], sliced[0])
    np.testing.assert_array_equal(whole[1], sliced[1])


def test_map_failure_models_in_slices_give_the_same_statistics(monkeypatch, load_robot):
    # keep_* of every subset per sample: (samples, C) arrays and (samples, C, m, n - f) free
    # Jacobians, taken in slices (before: 6.8 GB for 512 samples of a 100-joint arm, K = 3)
    mech = load_robot("xarm7")
    kwargs = dict(samples=12, chunk_size=12, failure_mode="both", max_failures=2,
                  probabilities=[0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01], rho_min=0.1)
    whole = ft.map(mech, **kwargs).failure_models.series
    monkeypatch.setattr(validate, "SUBSET_SLICE_BYTES", 1)  # one sample, one subset a slice
    sliced = ft.map(mech, **kwargs).failure_models.series
    assert [s.name for s in whole] == [s.name for s in sliced]
    assert {"keep_locked", "keep_free"} <= {s.name for s in whole}
    for a, b in zip(whole, sliced, strict=True):
        assert (a.count, a.min, a.max) == pytest.approx((b.count, b.min, b.max), abs=1e-12)
        assert a.mean == pytest.approx(b.mean, abs=1e-12)
        np.testing.assert_array_equal(a.histogram, b.histogram)
