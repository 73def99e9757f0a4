"""``mech.rho(q)`` and ``mech.worst_rho(qs)``: the Robotics Toolbox style one-liners."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import JointNotFound, SingularConfigurationError

Q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])


def test_rho_is_the_analysis_of_the_jacobian(panda):
    rep = ft.analyze(panda.jacobian(Q), 2, joint_names=panda.joint_names)
    np.testing.assert_allclose(panda.rho(Q), rep.level(1).rho, rtol=0, atol=1e-15)
    np.testing.assert_allclose(panda.rho(Q, f=2), rep.level(2).rho, rtol=0, atol=1e-15)
    # one failed set by name or index: column deletion, w(J_-F) / w(J)
    J = panda.jacobian(Q)
    s = np.prod(np.linalg.svd(np.delete(J, 3, axis=1), compute_uv=False))
    expect = s / np.prod(np.linalg.svd(J, compute_uv=False))
    assert panda.rho(Q, "panda_joint4") == pytest.approx(expect, rel=1e-10)
    assert panda.rho(Q, [3]) == panda.rho(Q, "panda_joint4")
    assert panda.rho(None, 0) == pytest.approx(rep_at_q0(panda), abs=1e-15)


def rep_at_q0(mech):
    return float(ft.analyze(mech.jacobian(mech.q0), 1).level(1).rho[0])


def test_worst_rho_is_the_kernel_bit_for_bit(panda):
    qs = np.random.default_rng(0).uniform(panda.lower, panda.upper, (300, 7))
    np.testing.assert_array_equal(panda.worst_rho(qs), ft.worst_case(panda, qs).worst[:, 0])
    np.testing.assert_array_equal(panda.worst_rho(qs, 2), ft.worst_case(panda, qs, 2).worst[:, 1])
    assert panda.worst_rho(Q) == ft.worst_case(panda, Q).worst[0, 0]
    cut = panda.with_cannot_fail("panda_joint4")
    np.testing.assert_array_equal(cut.worst_rho(qs), ft.worst_case(cut, qs).worst[:, 0])


def test_errors(panda, load_robot):
    with pytest.raises(JointNotFound, match="did you mean 'panda_joint4'"):
        panda.rho(Q, "panda_jiont4")
    xarm = load_robot("xarm7")
    with pytest.raises(SingularConfigurationError):
        xarm.rho(xarm.q_reference)
    assert np.isnan(xarm.worst_rho(xarm.q_reference))
