"""``search --objective expected``: maximize the expected rho given one failure."""

from __future__ import annotations

import json

import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.failures import failure_probabilities

P = [0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01]


def _expected_at(mech, q, p):
    rep = ft.analyze(mech.jacobian(q), 1, mech.joint_names)
    return failure_probabilities(rep.levels, p, rep.joint_names).levels[0].expected_rho


def test_expected_objective_beats_the_worst_case_optimum():
    mech = ft.load("panda")
    kw = dict(max_failures=1, starts=4, seed=0, explore=0)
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


def test_expected_objective_errors():
    with pytest.raises(InputError, match="needs per-joint failure probabilities"):
        ft.search("panda", objective="expected", starts=1)
    with pytest.raises(InputError, match="expected objective only"):
        ft.search("panda", probabilities=P, starts=1)
    with pytest.raises(InputError, match="3 failure probabilities for 7 joints"):
        ft.search("panda", objective="expected", probabilities=[0.1] * 3, starts=1)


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
