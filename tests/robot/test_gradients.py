"""Analytic derivatives of rho against central finite differences (and the core's rho)."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.analysis import rho_from_null_space
from fault_tolerance.robot.gradients import (
    jacobian_derivative,
    minor_gradient,
    pose_error,
    pose_error_jacobian,
    projector_derivative,
    rho_squared_gradient,
    rho_squared_jacobian,
)
from tests.helpers import DATA

PLANAR = DATA / "planar4_continuous.urdf"
EPS = 1e-6


def _fd(fun, q: np.ndarray) -> np.ndarray:
    """Central finite differences of a vector function, shape (len(fun(q)), n)."""
    cols = []
    for k in range(q.size):
        dq = np.zeros_like(q)
        dq[k] = EPS
        cols.append((fun(q + dq) - fun(q - dq)) / (2 * EPS))
    return np.array(cols).T


def _random_q(mech, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    return lo + (0.1 + 0.8 * rng.random(mech.n)) * (hi - lo)


@pytest.fixture(scope="module")
def robots():
    return {
        "table2-7r": ft.load("table2-7r", geometry=False),
        "table4-8r": ft.load("table4-8r", geometry=False),
        "panda": ft.load("panda", geometry=False),
        "panda-position": ft.load("panda", task="position", geometry=False),
    }


@pytest.mark.parametrize("name", ["table2-7r", "table4-8r", "panda", "panda-position"])
@pytest.mark.parametrize("reference", ["local_world_aligned", "world", "local"])
def test_jacobian_derivative_matches_finite_differences(robots, name, reference):
    mech = robots[name]
    q = _random_q(mech, 1)
    J, dJ = jacobian_derivative(mech, q, reference)
    np.testing.assert_allclose(J, mech.jacobian(q, reference), atol=1e-12)
    fd = np.stack(
        [
            (mech.jacobian(q + EPS * e, reference) - mech.jacobian(q - EPS * e, reference))
            / (2 * EPS)
            for e in np.eye(mech.n)
        ],
        axis=-1,
    )
    # Without the column-major reinterpretation of Pinocchio's Hessian this is off by O(1).
    np.testing.assert_allclose(dJ, fd, atol=1e-7)


CASES = [
    ("table2-7r", 1),
    ("table4-8r", 1),
    ("table4-8r", 2),
    ("panda", 1),
    ("panda-position", 1),
    ("panda-position", 2),
    ("panda-position", 3),
]


@pytest.mark.parametrize("name,f", CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_rho_squared_gradient_matches_finite_differences(robots, name, f, seed):
    mech = robots[name]
    q = _random_q(mech, seed)

    def rho2(x):
        return rho_squared_gradient(*jacobian_derivative(mech, x), f)[0]

    values, grad = rho_squared_gradient(*jacobian_derivative(mech, q), f)
    # The values are the core's rho squared.
    N = ft.null_space(mech.jacobian(q))
    np.testing.assert_allclose(values, rho_from_null_space(N, f) ** 2, atol=1e-12)
    fd = _fd(rho2, q)
    scale = max(1.0, np.abs(fd).max())
    np.testing.assert_allclose(grad, fd, atol=1e-7 * scale)
    assert np.abs(grad).max() > 1e-3  # not a vacuous comparison


@pytest.mark.parametrize("name,f", [("table2-7r", 1), ("table4-8r", 2), ("panda", 1)])
def test_rho_gradient_matches_finite_differences(robots, name, f):
    mech = robots[name]
    q = _random_q(mech, 3)
    rho, grad = ft.rho_gradient(mech, q, f)
    assert np.all(rho > 1e-3)
    fd = _fd(lambda x: ft.rho_gradient(mech, x, f)[0], q)
    np.testing.assert_allclose(grad, fd, atol=1e-7)
    rho2, grad2 = rho_squared_jacobian(mech, q, f)
    np.testing.assert_allclose(grad2, 2 * rho[:, None] * grad, atol=1e-12)


def test_continuous_joint_robot_gradient():
    mech = ft.load(str(PLANAR), task="planar", geometry=False)
    assert "continuous" in mech.joint_types
    q = np.array([0.3, -0.7, 1.1, 0.4])
    rho2, grad = rho_squared_jacobian(mech, q, 1)
    fd = _fd(lambda x: rho_squared_jacobian(mech, x, 1)[0], q)
    np.testing.assert_allclose(grad, fd, atol=1e-7)
    # Continuous joints are periodic: q + 2 pi gives the same values.
    np.testing.assert_allclose(rho_squared_jacobian(mech, q + 2 * np.pi, 1)[0], rho2,
                               atol=1e-12)


def test_minor_gradient_at_a_singular_minor():
    # A projector with a zero 2x2 minor: rows 0 and 1 of N are parallel.
    N = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]]) / np.sqrt(2)
    P = N @ N.T
    rng = np.random.default_rng(0)
    S = rng.standard_normal((3, 4, 4))
    dP = S + np.swapaxes(S, -1, -2)
    minors, grad = minor_gradient(P, dP, 2)
    assert minors[0] == pytest.approx(0.0, abs=1e-15)

    def det01(t):
        A = P + t * dP[0]
        return np.linalg.det(A[:2, :2])

    fd = (det01(EPS) - det01(-EPS)) / (2 * EPS)
    assert grad[0, 0] == pytest.approx(fd, abs=1e-8)


def test_projector_derivative_is_symmetric_and_keeps_the_projection(robots):
    mech = robots["table4-8r"]
    q = _random_q(mech, 5)
    P, dP = projector_derivative(*jacobian_derivative(mech, q))
    np.testing.assert_allclose(dP, np.swapaxes(dP, -1, -2), atol=1e-12)
    # d(P^2) = dP P + P dP = dP for a projector.
    np.testing.assert_allclose(dP @ P + P @ dP, dP, atol=1e-10)


def test_pose_error_jacobian_matches_finite_differences(robots):
    mech = robots["panda"]
    q = _random_q(mech, 2)
    target = mech.tip_pose(q + 0.05)
    e, de = pose_error_jacobian(mech, q, target)
    np.testing.assert_allclose(e, pose_error(mech, q, target), atol=1e-12)
    fd = _fd(lambda x: pose_error(mech, x, target), q)
    np.testing.assert_allclose(de, fd, atol=1e-7)
    assert np.linalg.norm(pose_error(mech, q, mech.tip_pose(q))) < 1e-12


def test_constant_jacobian_has_no_derivative():
    mech = ft.load("table1-gsp7", geometry=False)
    with pytest.raises(ft.InputError, match="constant Jacobian"):
        jacobian_derivative(mech)
