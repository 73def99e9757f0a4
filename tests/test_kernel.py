"""The batch kernel ft.worst_case against the column-deletion oracle."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft

from conftest import all_rho_by_deletion


@pytest.mark.parametrize("name,K", [("panda", 1), ("table4-8r", 2)])
def test_worst_case_matches_deletion_oracle(name, K):
    mech = ft.load(name, geometry=False)
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    qs = rng.uniform(lo, hi, size=(60, mech.n))
    wc = ft.worst_case(mech, qs, max_failures=K, chunk_size=17)
    for b, q in enumerate(qs):
        J = mech.jacobian(q)
        for f in range(1, K + 1):
            rho = all_rho_by_deletion(J, f)
            assert wc.worst[b, f - 1] == pytest.approx(rho.min(), abs=1e-9)
            assert rho[wc.worst_subset[b, f - 1]] == pytest.approx(rho.min(), abs=1e-9)
        np.testing.assert_allclose(wc.rho1[b], all_rho_by_deletion(J, 1), atol=1e-9)
        s = np.linalg.svd(J, compute_uv=False)
        assert wc.sigma_min[b] == pytest.approx(s[-1], rel=1e-9)
        assert wc.manipulability[b] == pytest.approx(np.prod(s), rel=1e-9)
    assert not wc.singular.any()


def test_chunk_size_does_not_change_results():
    mech = ft.load("table2-7r", geometry=False)
    qs = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(101, 7))
    a = ft.worst_case(mech, qs, 1, chunk_size=7)
    b = ft.worst_case(mech, qs, 1, chunk_size=1000)
    np.testing.assert_array_equal(a.worst, b.worst)
    np.testing.assert_array_equal(a.worst_subset, b.worst_subset)


def test_singular_members_are_nan_and_scale_free():
    J = np.random.default_rng(3).normal(size=(4, 6, 8))
    J[1, 5] = 0.0  # a lost row: rank 5
    J[2, :3] *= 1e-9  # tiny lengths are not a singularity
    J[3, 3:] *= 1e8
    wc = ft.kernel.worst_case_jacobians(J, 2)
    assert wc.singular.tolist() == [False, True, False, False]
    assert np.isnan(wc.worst[1]).all() and wc.worst_subset[1].tolist() == [-1, -1]
    assert np.isfinite(wc.worst[[0, 2, 3]]).all()
