"""``search --objective expected``: maximize the expected rho given one failure."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.failures import failure_probabilities

P = [0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01]


@pytest.fixture
def panda(load_robot):
    """The Panda without meshes (the inertias and kinematics are the same)."""
    return load_robot("panda")


def _expected_at(mech, q, p):
    rep = ft.analyze(mech.jacobian(q), 1, mech.joint_names)
    return failure_probabilities(rep.levels, p, rep.joint_names).levels[0].expected_rho


def test_expected_objective_beats_the_worst_case_optimum(panda):
    mech = panda
    kw = dict(max_failures=1, starts=4, seed=0, explore=0, screen=1024, robust_radius=0)
    res = ft.search(mech, objective="expected", probabilities=P, **kw)
    assert res.objective == "expected"
    assert res.expected_rho == pytest.approx(_expected_at(mech, res.q, P), abs=1e-12)
    plain = ft.search(mech, **kw)
    # the worst-case optimum is a feasible point of the expected problem, not its optimum
    assert res.expected_rho >= _expected_at(mech, plain.q, P) - 1e-9
    assert res.expected_rho >= _expected_at(mech, mech.q0, P)
    # weighting joint 4 up pushes rho_4 above the worst-case optimum's rho_4
    rho4 = ft.analyze(mech.jacobian(res.q), 1).level(1).rho[3]
    assert rho4 > ft.analyze(mech.jacobian(plain.q), 1).level(1).rho[3]
    d = res.to_dict()
    assert d["expected_rho"] == res.expected_rho and d["probabilities"] == P


def test_expected_objective_errors(panda):
    with pytest.raises(InputError, match="needs per-joint failure probabilities"):
        ft.search(panda, objective="expected", starts=1)
    with pytest.raises(InputError, match="expected objective only"):
        ft.search(panda, probabilities=P, starts=1)
    with pytest.raises(InputError, match="3 failure probabilities for 7 joints"):
        ft.search(panda, objective="expected", probabilities=[0.1] * 3, starts=1)


def test_search_cli_expected(run_cli):
    code, out, err = run_cli("search", "panda", "--failures", "1", "--starts", "2",
                             "--objective", "expected", "--failure-probability",
                             ",".join(map(str, P)), "--json", "--quiet", "--explore", "0")
    assert code == 0, err
    data = json.loads(out)
    assert data["objective"] == "expected" and 0 < data["expected_rho"] <= 1
    code, _, err = run_cli("search", "panda", "--objective", "expected", "--quiet")
    assert code == 2 and "--objective expected needs --failure-probability" in err
    code, _, err = run_cli("search", "panda", "--failure-probability", ",".join(map(str, P)),
                           "--quiet")
    assert code == 2 and "--failure-probability is used by --objective expected only" in err
    code, _, err = run_cli("search", "panda", "--objective", "expected", "--failure-probability",
                           "0.1,0.2", "--quiet")
    assert code == 2 and "error: --failure-probability: 2 failure probabilities" in err


# ------------------------------------------------------------ free-swinging search
def _near(mech, rng, spread=0.5):
    return np.clip(mech.q0 + rng.uniform(-spread, spread, mech.n), mech.lower, mech.upper)


def _fd(fn, q, h=1e-6):
    """Central differences of fn (array-valued) along each joint: (..., n)."""
    return np.stack([(fn(q + h * e) - fn(q - h * e)) / (2 * h) for e in np.eye(q.size)], -1)


def test_mass_matrix_derivative_matches_finite_differences(panda):
    from fault_tolerance.failures.gradients import mass_matrix_derivative

    q = _near(panda, np.random.default_rng(3))
    M, dM = mass_matrix_derivative(panda, q)
    np.testing.assert_array_equal(M, panda.mass_matrix(q))
    np.testing.assert_allclose(dM, _fd(panda.mass_matrix, q), atol=1e-8)
    assert np.abs(dM).max() > 0.1  # not a zero that passes trivially


@pytest.mark.parametrize("task, f", [("spatial", 1), ("position", 1), ("position", 2)])
def test_free_rho_gradient_matches_finite_differences(panda, load_robot, task, f):
    """d(rho_free^2)/dq (Hessian + RNEA derivatives) against central differences."""
    from fault_tolerance.failures import free_swinging_rho
    from fault_tolerance.failures.gradients import (
        free_rho_squared_gradient,
        mass_matrix_derivative,
    )
    from fault_tolerance.robot.gradients import jacobian_derivative

    for k, base in enumerate((panda, load_robot("xarm7"))):
        mech = base.with_task(task)
        q = _near(mech, np.random.default_rng(10 + k))

        def value(x, mech=mech):
            J, dJ = jacobian_derivative(mech, x)
            return free_rho_squared_gradient(J, dJ, *mass_matrix_derivative(mech, x), f)[0]

        J, dJ = jacobian_derivative(mech, q)
        M, dM = mass_matrix_derivative(mech, q)
        rho2, grad = free_rho_squared_gradient(J, dJ, M, dM, f)
        np.testing.assert_allclose(np.sqrt(rho2), free_swinging_rho(J, M, f), atol=1e-10)
        fd = _fd(value, q)
        np.testing.assert_allclose(grad, fd, atol=1e-7 * max(1.0, np.abs(fd).max()))
        assert np.abs(grad).max() > 1e-3


def _free_worst(mech, q, keep):
    """Oracle: min over the kept joints of w(J_free,i) / w(J) by SVD."""
    from fault_tolerance.failures import free_swinging_jacobian

    J, M = mech.jacobian(q), mech.mass_matrix(q)
    w = np.prod(np.linalg.svd(J, compute_uv=False))
    return min(np.prod(np.linalg.svd(free_swinging_jacobian(J, M, i), compute_uv=False)) / w
               for i in keep)


@pytest.mark.slow
def test_search_free_maximizes_the_worst_free_rho_without_the_last_joint(panda):
    kw = dict(max_failures=1, starts=3, seed=0, explore=0, screen=256, robust_radius=0)
    res = ft.search(panda, failure_mode="free", **kw)
    assert res.failure_mode == "free"
    assert res.free.excluded_joints == ("panda_joint7",)
    assert "free last joint has zero torque" in res.free.reason
    keep = range(6)
    lvl = res.free.levels[0]
    assert lvl["worst"] == pytest.approx(_free_worst(panda, res.q, keep), rel=1e-9)
    assert lvl["worst_all"] == 0.0 and lvl["worst"] > 0
    assert res.free.objective[0] == pytest.approx(lvl["worst"], rel=1e-9)
    # the nominal start is refined: the result is at least as good as q0
    assert lvl["worst"] >= _free_worst(panda, panda.q0, keep) - 1e-12
    # a local max-min: no small perturbation raises the worst case (beyond second order)
    rng = np.random.default_rng(1)
    for _ in range(10):
        q = np.clip(res.q + rng.uniform(-1e-3, 1e-3, panda.n), panda.lower, panda.upper)
        assert _free_worst(panda, q, keep) <= lvl["worst"] * (1 + 1e-3)
    d = res.to_dict()
    assert d["failure_mode"] == "free" and d["free_swinging"]["excluded_joints"] == [
        "panda_joint7"]
    assert "worst free-swinging rho1" in res.message
    from fault_tolerance.plots.search import search_figure

    ax = search_figure(panda, res).axes[0]
    (line,) = [ln for ln in ax.lines if ln.get_label() == "free-swinging (found)"]
    np.testing.assert_allclose(line.get_ydata(), res.free.report.free[0].rho)


def test_search_both_maximizes_the_worse_of_locked_and_free(panda):
    kw = dict(max_failures=1, starts=2, seed=1, explore=0, screen=256, robust_radius=0)
    res = ft.search(panda, failure_mode="both", **kw)
    locked = ft.analyze(panda.jacobian(res.q), 1).level(1).worst
    free = _free_worst(panda, res.q, range(6))
    assert res.free.objective[0] == pytest.approx(min(locked, free), rel=1e-9)
    assert res.levels[0].worst == pytest.approx(locked, rel=1e-12)  # both are reported
    q0 = panda.q0
    assert res.free.objective[0] >= min(ft.analyze(panda.jacobian(q0), 1).level(1).worst,
                                        _free_worst(panda, q0, range(6))) - 1e-12


def test_structural_zeros_are_found_by_sampling(panda):
    """The last joint is excluded for the spatial task only (position: its free rho is not 0)."""
    from fault_tolerance.failures.structural import structural_free_critical
    from fault_tolerance.sampling import joint_box, start_points

    qs = start_points(joint_box(panda), 32, 0)
    assert structural_free_critical(panda, qs) == (6,)
    assert structural_free_critical(panda.with_task("position"), qs) == ()


def test_search_free_errors(panda):
    with pytest.raises(InputError, match="works with objective 'rho' or 'expected'"):
        ft.search(panda, failure_mode="free", objective="post-failure", starts=1)
    with pytest.raises(InputError, match="works with objective 'rho', not objective='expected'"):
        ft.search(panda, failure_mode="both", objective="expected", probabilities=P, starts=1)
    with pytest.raises(InputError, match="unknown failure mode"):
        ft.search(panda, failure_mode="swinging", starts=1)
    with pytest.raises(ft.errors.ModelError, match="no link masses or inertias"):
        ft.search("table2-7r", failure_mode="free", starts=1)


def test_search_cli_free(run_cli):
    code, out, err = run_cli("search", "panda", "--failures", "1", "--starts", "1",
                             "--screen", "64", "--explore", "0", "--robust-radius", "0",
                             "--failure-mode", "both", "--json", "--quiet")
    assert code == 0, err
    data = json.loads(out)
    assert data["failure_mode"] == "both"
    assert data["free_swinging"]["excluded_joints"] == ["panda_joint7"]
    assert data["free_swinging"]["failures"][0]["worst"] > 0
    code, out, err = run_cli("search", "table2-7r", "--failure-mode", "free", "--quiet")
    assert code == 2 and out == "" and "needs link masses and inertias" in err
    code, out, err = run_cli("search", "panda", "--failure-mode", "free", "--objective",
                             "robust", "--quiet")
    assert code == 2 and "cannot be combined with --objective robust" in err
    code, out, err = run_cli("search", "panda", "--failure-mode", "both", "--objective",
                             "expected", "--failure-probability", ",".join(map(str, P)),
                             "--quiet")
    assert code == 2 and err == ("error: --failure-mode both works with --objective rho; it "
                                 "cannot be combined with --objective expected\n")


def test_search_expected_free_swinging_rho(panda):
    """--objective expected --failure-mode free: E1 weighs the free-swinging rho_i."""
    from fault_tolerance.configsearch.evaluator import Evaluator
    from fault_tolerance.configsearch.objective import ExpectedObjective
    from fault_tolerance.failures import analyze_failures
    from fault_tolerance.failures.mapstats import single_failure_weights

    def e_free(q):
        fr = analyze_failures(panda.jacobian(q), 1, panda.joint_names,
                              mass_matrix=panda.mass_matrix(q), failure_mode="free",
                              probabilities=P)
        return fr.free_probabilities.levels[0].expected_rho

    # the evaluator's E1 and its gradient (d rho = d rho^2 / 2 rho) against differences
    weights = single_failure_weights(P, panda.n)
    ev = Evaluator(panda, (1,), "free")
    q = _near(panda, np.random.default_rng(4))
    value, grad = ExpectedObjective(weights).merit(ev, ev(q), 1)
    assert value[0] == pytest.approx(e_free(q), abs=1e-12)
    fd = _fd(lambda x: np.array([e_free(x)]), q)
    np.testing.assert_allclose(grad, fd, atol=1e-7)
    res = ft.search(panda, objective="expected", probabilities=P, failure_mode="free",
                    max_failures=1, starts=2, seed=0, explore=0, screen=256, robust_radius=0)
    assert res.expected_rho == pytest.approx(e_free(res.q), abs=1e-12)
    assert res.expected_rho >= e_free(panda.q0) - 1e-12
    assert res.message.startswith("expected free-swinging rho given one failure")


def test_failure_mode_is_one_enum_with_the_library_error(panda):
    from fault_tolerance.failures import FAILURE_MODES
    from fault_tolerance.failures.model import FailureMode

    assert FailureMode.names() == FAILURE_MODES == ("locked", "free", "both")
    assert FailureMode.parse("free") is FailureMode.FREE == "free"
    assert FailureMode.parse(FailureMode.BOTH) is FailureMode.BOTH
    assert str(FailureMode.BOTH) == f"{FailureMode.BOTH}" == "both"
    assert [(m.locked, m.free) for m in FailureMode] == [(True, False), (False, True), (True, True)]
    message = r"unknown failure mode 'stuck'; valid: locked, free, both"
    with pytest.raises(ft.InputError, match=message):
        FailureMode.parse("stuck")
    with pytest.raises(ft.InputError, match="unknown failure mode"):
        ft.search(panda, starts=1, failure_mode="stuck")
