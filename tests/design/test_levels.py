"""Honest design levels: a worst rho of 0 is counted, diagnosed and warned about."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.analysis import subsets
from fault_tolerance.design.null_space import (
    NullSpaceProblem,
    _polar,
    abs_dets_and_gradients,
    level_values,
    numerical_null_space,
)
from fault_tolerance.design.zero_levels import rho_gradients, zero_level
from fault_tolerance.optimize.level import solve_level


def _fd(fun, N, h=1e-6):
    out = np.zeros(N.shape + fun(N).shape)
    for i in range(N.shape[0]):
        for j in range(N.shape[1]):
            E = np.zeros_like(N)
            E[i, j] = h
            out[i, j] = (fun(N + E) - fun(N - E)) / (2 * h)
    return np.moveaxis(out, (0, 1), (-2, -1))


def test_abs_det_gradients_match_finite_differences():
    rng = np.random.default_rng(0)
    N = rng.standard_normal((6, 3))
    idx = subsets(6, 3)
    values, grads = abs_dets_and_gradients(N, idx)
    assert values == pytest.approx(np.abs(np.linalg.det(N[idx])))
    fd = _fd(lambda M: abs_dets_and_gradients(M, idx)[0], N)
    assert np.allclose(grads, fd, atol=1e-7)


def test_rho_gradients_match_finite_differences_and_survive_at_zero():
    rng = np.random.default_rng(1)
    N = rng.standard_normal((7, 4))
    idx = subsets(7, 2)
    fd = _fd(lambda M: np.prod(np.linalg.svd(M[idx], compute_uv=False), axis=1), N)
    assert np.allclose(rho_gradients(N, idx), fd, atol=1e-6)
    # a zero pair (rows 0 and 1 parallel): the one-sided derivative along the gradient is its norm
    N[1] = 2 * N[0]
    g = rho_gradients(N, idx[:1])[0]
    assert np.linalg.norm(g) > 0.1
    h = 1e-7

    def rho01(M):
        return float(np.prod(np.linalg.svd(M[:2], compute_uv=False)))

    assert rho01(N) < 1e-12
    assert (rho01(N + h * g) - rho01(N)) / h == pytest.approx(np.sum(g * g), rel=1e-5)


def test_top_level_leaves_a_zero_start():
    # n = 5, r = 2: two equal rows give rho = 0 for that pair, where d(rho^2) = 0; the top level
    # is optimized on |det N_S| and reaches Theorem 5's (2/n) sin(pi/n).
    phi = np.pi * np.array([0, 0, 1, 2, 3]) / 4
    N0 = _polar(np.sqrt(2 / 5) * np.column_stack([np.cos(phi), np.sin(phi)]))
    assert level_values(N0, 2)[1] == 0.0
    out = solve_level(NullSpaceProblem(5, 2, 2, maxiter=300), N0.ravel(), 1, {})
    assert out.converged and not out.reverted
    N = out.x.reshape(5, 2)
    assert level_values(N, 2)[1] == pytest.approx(2 / 5 * np.sin(np.pi / 5), abs=1e-8)


def test_a_raisable_zero_is_reported_as_raisable():
    phi = np.pi * np.array([0, 0, 1, 2, 3]) / 4
    N0 = _polar(np.sqrt(2 / 5) * np.column_stack([np.cos(phi), np.sin(phi)]))
    z = zero_level(N0, 2)
    assert z is not None and z.raisable and z.zero_subsets == 1 and z.total == 10
    assert "local point" in z.message
    assert zero_level(ft.optimal_null_space(5, 2, 2), 2) is None


@pytest.mark.slow  # a 4-level numerical design of a 10 x 4 null space
def test_n10_r4_top_level_zero_is_diagnosed():
    res = numerical_null_space(10, 4, 4, seed=0, starts=2)  # 2 starts reach the 4-start optimum
    assert res.worst[3] == 0.0 or res.worst[3] < 1e-12
    z = zero_level(res.matrix, 4)
    assert z is not None
    assert (z.zero_subsets, z.total) == (22, 210)
    assert not z.raisable
    assert z.active == {2: 24, 3: 24}
    assert "cannot be raised" in z.message


@pytest.mark.slow
def test_design_warns_about_a_zero_level(run_cli):
    code, out, err = run_cli("design", "--n", "10", "--failures", "4", "--starts", "2",
                             "--synthesis-starts", "2", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["failures"][3]["zero_subsets"] == 22 and d["failures"][3]["worst"] < 1e-12
    assert d["zero_level"]["raisable"] is False
    assert "warning: f = 4: the designed worst rho is 0 (22 of 210" in err
    # a design without zero levels has no warning
    code, out, err = run_cli("design", "--n", "8", "--failures", "2", "--synthesis-starts", "1",
                             "--json")
    assert code == 0
    assert json.loads(out)["warnings"] == [] and "warning" not in err


def test_a_zero_below_the_top_level():
    # n = 6, r = 3: N = [I; I]/sqrt(2) has equal row norms and rho = 0 for the pairs (i, i + 3)
    N = np.vstack([np.eye(3), np.eye(3)]) / np.sqrt(2)
    z = zero_level(N, 2)
    assert z is not None and (z.zero_subsets, z.total) == (3, 15)
    assert z.raisable and "|det" not in z.message


def test_an_iteration_limited_end_stays_an_equal_norm_frame():
    # 3 SLSQP iterations leave the frame constraints violated; the end is retracted onto the
    # equal-norm frames (level 1 exact), and the guard keeps it no worse than the start
    from fault_tolerance.design.null_space import equal_norm_frame, equalize

    problem = NullSpaceProblem(9, 3, 3, maxiter=3)
    N0 = equal_norm_frame(np.random.default_rng(3).standard_normal((9, 3)))
    start = problem.values(N0.ravel())
    out = solve_level(problem, N0.ravel(), 1, {})
    assert out.status == 9 and not out.converged and not out.reverted  # the iteration limit
    N = out.x.reshape(9, 3)
    assert np.allclose(N.T @ N, np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.norm(N, axis=1), np.sqrt(3 / 9), atol=1e-12)
    assert out.values[0] == pytest.approx(ft.bound(9, 3, 1), abs=1e-12)
    assert out.values[1] >= start[1]
    # the polar factor alone would not do: row norms off by far more
    M = np.array(N0) + 0.05 * np.random.default_rng(4).standard_normal((9, 3))
    assert np.ptp(np.linalg.norm(_polar(M), axis=1)) > 1e-3
    assert np.ptp(np.linalg.norm(equalize(M), axis=1)) < 1e-14
