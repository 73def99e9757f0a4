"""The paper's rho^(1/m) under an accurate name, with the worst direction's ratio beside it.

rho^(1/m) is the geometric mean of the singular-value ratios of the reduced Jacobian (the
paper's "speed retained", Section VI); the worst direction keeps sigma_min(reduced J) /
sigma_min(J), which for the README's Panda example is under 1 % where rho^(1/m) is 44 %.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft

Q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])


def test_both_ratios_against_numpy(panda):
    J = panda.jacobian(Q)
    rep = ft.analyze(J, 2, joint_names=panda.joint_names)
    s = np.linalg.svd(J, compute_uv=False)
    assert rep.sigma_min == pytest.approx(s[-1], rel=1e-12)
    for lvl in rep.levels:
        kept = np.delete(J, list(lvl.worst_subset), axis=1)
        sr = np.linalg.svd(kept, compute_uv=False) if kept.shape[1] >= 6 else np.zeros(6)
        assert lvl.mean_speed_ratio == pytest.approx(lvl.worst ** (1 / 6), rel=1e-12)
        if lvl.f <= rep.r:  # rho^(1/m) = the geometric mean of the singular-value ratios
            assert lvl.mean_speed_ratio == pytest.approx(np.prod(sr / s) ** (1 / 6), rel=1e-9)
        assert lvl.min_speed_ratio == pytest.approx(sr[-1] / s[-1], rel=1e-9, abs=1e-15)
        assert lvl.speed_retained == lvl.mean_speed_ratio  # the deprecated alias
    one = rep.level(1)
    assert one.mean_speed_ratio == pytest.approx(0.4424, abs=1e-4)  # the README's 44 %
    assert one.min_speed_ratio < 0.01  # the worst direction keeps under 1 %


def test_json_keys_and_the_deprecated_alias(run_cli):
    code, out, err = run_cli("analyze", "panda", "--q", ",".join(map(str, Q)), "--json")
    assert code == 0, err
    doc = json.loads(out)
    lvl = doc["failures"][0]
    assert lvl["speed_retained"] == lvl["mean_speed_ratio"]
    assert lvl["min_speed_ratio"] == pytest.approx(lvl["min_singular_value"] / doc["sigma_min"])


def test_the_text_names_both(run_cli):
    code, out, err = run_cli("analyze", "panda", "--q", ",".join(map(str, Q)))
    assert code == 0, err
    assert "speed ratio ρ^(1/m) 44.24 % (geometric mean over directions)" in out
    assert "worst direction σ_min 0.19" in out and "speed retained" not in out
    assert "σ_min after / before" in out
