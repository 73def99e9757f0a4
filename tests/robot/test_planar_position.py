"""The planar positioning task (m = 2) and the built-in planar 4R arm of Theorem 5 (n = 4)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.theory import optimum
from fault_tolerance.design.null_space import half_circle
from fault_tolerance.errors import InputError


def planar_position_jacobian(lengths, angles) -> np.ndarray:
    """Oracle: columns perp(p_tip - p_i) of a planar serial arm, shape (2, n)."""
    phi = np.cumsum(angles)
    links = np.column_stack([lengths * np.cos(phi), lengths * np.sin(phi)])
    joints = np.vstack([np.zeros(2), np.cumsum(links, axis=0)])
    v = joints[-1] - joints[:-1]
    return np.vstack([-v[:, 1], v[:, 0]])


def test_planar4r_reproduces_both_levels_of_theorem_5():
    mech = ft.load("planar4r", task="planar-position")
    assert (mech.n, mech.m, mech.r) == (4, 2, 2)
    rep = ft.analyze(mech.jacobian(), max_failures=2)
    assert rep.levels[0].rho == pytest.approx(np.full(4, np.sqrt(0.5)), abs=1e-12)
    assert rep.levels[1].worst == pytest.approx(0.5 * np.sin(np.pi / 4), abs=1e-12)
    assert rep.levels[1].worst == pytest.approx(0.3536, abs=5e-5)
    assert rep.levels[1].worst == pytest.approx(optimum(4, 2, 2), abs=1e-12)
    assert rep.levels[0].worst == pytest.approx(ft.bound(4, 2, 1))


def test_planar4r_null_space_is_eq_24_up_to_signed_row_permutation():
    J = ft.load("planar4r", task="planar-position").jacobian()
    N = ft.null_space(J)
    P = N @ N.T
    P24 = half_circle(4) @ half_circle(4).T
    found = False
    for perm in itertools.permutations(range(4)):
        for signs in itertools.product([1.0, -1.0], repeat=3):
            s = np.r_[1.0, signs]
            Q = (s[:, None] * P24 * s[None, :])[np.ix_(perm, perm)]
            found |= bool(np.allclose(P, Q, atol=1e-12))
    assert found
    assert np.allclose(J @ J.T, (J @ J.T)[0, 0] * np.eye(2), atol=1e-12)  # isotropic


def test_planar_position_jacobian_matches_the_numpy_oracle():
    mech = ft.load("planar4r", task="planar-position")
    lengths = np.array(mech.dh["a"], dtype=float)
    theta = np.array(mech.dh["theta"], dtype=float)
    rng = np.random.default_rng(3)
    for q in [np.zeros(4), *rng.uniform(-np.pi, np.pi, (5, 4))]:
        np.testing.assert_allclose(
            mech.jacobian(q), planar_position_jacobian(lengths, theta + q), atol=1e-12
        )
    # rows x, y of the spatial position Jacobian
    pos = ft.load("planar4r", task="position")
    np.testing.assert_allclose(pos.jacobian(np.ones(4))[:2], mech.jacobian(np.ones(4)))


def test_planar_position_rejects_a_spatial_arm():
    with pytest.raises(InputError, match="planar-position task needs a planar arm.*joint2"):
        ft.load("table2-7r", task="planar-position")


def test_cli_planar_position(run_cli):
    code, out, _ = run_cli("analyze", "planar4r", "--task", "planar-position", "--failures", "2")
    assert code == 0
    assert "worst ρ = 0.3536" in out and "worst ρ = 0.7071" in out
    code, _, err = run_cli("analyze", "table2-7r", "--task", "planar-position")
    assert code == 2
    assert err.startswith("error:") and "planar arm" in err and "Traceback" not in err
    code, _, err = run_cli("analyze", "planar4r", "--task", "position")
    assert code == 2 and "--task planar-position" in err


def test_planar_position_batch_jacobians_match_single():
    mech = ft.load("planar4r", task="planar-position")
    qs = np.random.default_rng(5).uniform(-np.pi, np.pi, (40, 4))
    Js = mech.jacobians(qs)
    assert Js.shape == (40, 2, 4)
    np.testing.assert_allclose(Js, np.stack([mech.jacobian(q) for q in qs]), atol=1e-12)


@pytest.mark.slow
def test_search_reaches_theorem_5_in_the_planar_position_task(run_cli):
    # from random starts only (not the nominal optimum): the optimum is (1/2) sin(pi/4)
    code, out, _ = run_cli("search", "planar4r", "--task", "planar-position", "--failures", "2",
                           "--starts", "20", "--seed", "1", "--no-nominal", "--quiet")
    assert code == 0
    assert "0.70711" in out and "0.35355" in out


@pytest.mark.parametrize("command", [
    ("analyze",), ("smm", "--target", "0.3,0.2,0.5"), ("path", "--line", "0.3,0.2,0.5",
                                                      "0.3,0.3,0.5"),
])
def test_the_planar_task_refuses_a_spatial_arm(run_cli, command):
    """Its angle atan2(R_yx, R_xx) is not the integral of J's z rotation row on a spatial
    arm: the self-motions and paths would have followed the wrong manifold (audit 39 U10)."""
    code, out, err = run_cli(command[0], "table2-7r", "--task", "planar", *command[1:])
    assert code == 2 and out == ""
    assert err.startswith("error: the planar task needs a planar arm") and "joint2" in err
    assert "Traceback" not in err
