"""The trustworthy search: dexterity floor, its gradients, robustness, length scale, trade-off."""

from __future__ import annotations

import json

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.configsearch.floor import DexterityFloor, default_floor
from fault_tolerance.configsearch.objective import lexicographic_merit
from fault_tolerance.configsearch.robust import perturbations, robust_worst
from fault_tolerance.configsearch.screen import climb, screen
from fault_tolerance.configsearch.tradeoff import tradeoff
from fault_tolerance.core.floor import SEARCH_FLOOR_FRACTION
from fault_tolerance.io.documents import to_json
from fault_tolerance.robot.gradients import (
    jacobian_derivative,
    log_manipulability_gradient,
    sigma_min_gradient,
)
from fault_tolerance.sampling import joint_box
from tests.helpers import random_dh_table
from tests.oracles import rho_by_deletion


# panda is the session fixture of conftest.py; tiago is kinematics only (load_robot).
@pytest.fixture(scope="module")
def tiago(load_robot):
    return load_robot("tiago_no_hand")


def _fd(fun, q, h=1e-6):
    """Central finite differences of a scalar function."""
    g = np.zeros(q.size)
    for k in range(q.size):
        e = np.zeros(q.size)
        e[k] = h
        g[k] = (fun(q + e) - fun(q - e)) / (2 * h)
    return g


def _log_w(mech, q):
    return 0.5 * np.linalg.slogdet(mech.jacobian(q) @ mech.jacobian(q).T)[1]


def _sigma(mech, q):
    return np.linalg.svd(mech.jacobian(q), compute_uv=False)[-1]


# ----------------------------------------------------------------- gradients
@pytest.mark.parametrize("name,L", [("panda", 1.0), ("tiago_no_hand", 1.0),
                                    ("tiago_no_hand", 0.1), ("table4-8r", 1.0)])
def test_log_manipulability_and_sigma_gradients_match_finite_differences(load_robot, name, L):
    mech = load_robot(name).with_length_scale(L)
    rng = np.random.default_rng(3)
    space = joint_box(mech)
    for _ in range(3):
        q = space.lower + rng.random(mech.n) * (space.upper - space.lower)
        J, dJ = jacobian_derivative(mech, q)
        np.testing.assert_allclose(J, mech.jacobian(q), atol=1e-12)
        log_w, g = log_manipulability_gradient(J, dJ)
        assert log_w == pytest.approx(_log_w(mech, q), abs=1e-10)
        np.testing.assert_allclose(g, _fd(lambda x: _log_w(mech, x), q), atol=1e-6, rtol=1e-5)
        s, gs = sigma_min_gradient(J, dJ)
        assert s == pytest.approx(_sigma(mech, q), abs=1e-12)
        np.testing.assert_allclose(gs, _fd(lambda x: _sigma(mech, x), q), atol=1e-6, rtol=1e-5)


def test_log_manipulability_of_a_singular_jacobian_is_minus_inf():
    J = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    log_w, g = log_manipulability_gradient(J, np.ones((2, 3, 3)))
    assert log_w == -np.inf and np.all(g == 0)


# ----------------------------------------------------------------- length scale
def test_length_scale_multiplies_the_prismatic_columns(tiago, panda):
    q = tiago.q0 + 0.3
    J = tiago.jacobian(q)
    scaled = tiago.with_length_scale(1e-3)
    Js = scaled.jacobian(q)
    np.testing.assert_allclose(Js[:, 0], 1e-3 * J[:, 0])  # torso_lift_joint (prismatic)
    np.testing.assert_allclose(Js[:, 1:], J[:, 1:])
    for method in ("pinocchio", "chain"):  # both batch paths (and the kernel) see L
        np.testing.assert_allclose(scaled.jacobians(np.stack([q, q]), method=method)[1], Js,
                                   atol=1e-12)
    # rho depends on the unit of the prismatic column (the TIAGo example) ...
    assert ft.analyze(Js, 1).levels[0].worst != pytest.approx(ft.analyze(J, 1).levels[0].worst)
    # ... and equals rho of the matrix with that column scaled (an independent oracle).
    D = np.diag([1e-3] + [1.0] * 7)
    np.testing.assert_allclose(ft.analyze(J @ D, 1).levels[0].rho,
                               ft.analyze(Js, 1).levels[0].rho, atol=1e-12)
    assert "torso_lift_joint" in tiago.unit_warning()
    assert tiago.mixed_units and not panda.mixed_units
    assert panda.unit_warning() is None
    with pytest.raises(ft.InputError, match="length_scale"):
        tiago.with_length_scale(0.0)


def test_search_takes_the_length_scale(tiago):
    result = ft.search(tiago, max_failures=1, starts=3, seed=0, screen=1024, length_scale=0.5,
                       robust_radius=0)
    assert result.length_scale == 0.5
    assert result.warnings and "prismatic" in result.warnings[0]
    J = tiago.with_length_scale(0.5).jacobian(result.q)
    assert result.level(1).worst == pytest.approx(ft.analyze(J, 1).levels[0].worst, abs=1e-12)


# ----------------------------------------------------------------- floor
def test_default_floor_is_a_fraction_of_the_median():
    w = np.array([1.0, 2.0, 3.0, np.nan, 4.0, 5.0])
    floor = default_floor(w)
    assert floor.min_manipulability == pytest.approx(0.1 * 3.0)
    assert "median" in floor.source and "5 screened" in floor.source
    assert floor.satisfied(np.array([0.31, 0.29]), np.array([1.0, 1.0])).tolist() == [True, False]
    assert not DexterityFloor().active
    with pytest.raises(ft.InputError):
        DexterityFloor(min_manipulability=-1.0)


def test_search_default_floor_is_a_fraction_of_the_largest_screened_w():
    w = np.array([1.0, 2.0, 3.0, np.nan, 4.0, 5.0])
    floor = DexterityFloor(None).resolve(w, fraction=SEARCH_FLOOR_FRACTION, statistic="largest")
    assert floor.min_manipulability == pytest.approx(SEARCH_FLOOR_FRACTION * 5.0)
    assert floor.defaulted and f"{SEARCH_FLOOR_FRACTION:g} x the largest w(J), 5, of 5 " \
        "screened" in floor.source
    assert not DexterityFloor(0.2).defaulted
    with pytest.raises(ft.InputError, match="unknown floor statistic"):
        DexterityFloor(None).resolve(w, statistic="mean")


@pytest.mark.slow
def test_default_search_gives_a_usable_pose_and_the_price_of_the_floor(panda):
    # the median rule (0.1 x the median w) left the Panda on its floor at condition ~119
    # with post-failure w = rho1 w(J) 0.00097 (docs/search.md has the table)
    res = ft.search(panda, seed=0, robust_radius=0)
    d, u = res.dexterity, res.unconstrained
    assert res.floor.defaulted and "largest" in res.floor.source
    assert d.condition < 50 and d.post_failure[0] > 0.0035
    assert u is not None and u.dexterity.manipulability < res.floor.min_manipulability
    assert u.worst[0] > res.levels[0].worst  # the floor costs worst-case rho ...
    assert u.dexterity.condition > 2 * d.condition  # ... and buys conditioning
    assert res.to_dict()["unconstrained"]["worst"] == list(u.worst)
    given = ft.search(panda, seed=0, robust_radius=0, starts=2, min_manipulability=0.02)
    assert given.unconstrained is None  # a given floor is the user's choice


@pytest.mark.slow  # three searches
def test_value_without_a_floor_is_a_short_search_never_below_the_floored_one(panda):
    # audit 39 R: the line read as the paper's optimum (xArm7 0.3088 from 4 starts against
    # 0.31892); it is the best of a short search, a lower bound, and never below the
    # floored result (feasible without the floor)
    from fault_tolerance.configsearch.driver import _at_least

    res = ft.search(panda, starts=2, screen=512, seed=0, robust_radius=0)
    u = res.unconstrained
    assert u is not None and u.starts in (0, 1, 2)
    assert u.worst >= tuple(lvl.worst for lvl in res.levels if lvl.optimized)
    d = res.to_dict()["unconstrained"]
    assert d["lower_bound"] is True and d["starts"] == u.starts
    low = ft.search(panda, starts=1, screen=0, seed=0, robust_radius=0, min_manipulability=0.1)
    assert low.worst[0] < res.worst[0]  # a higher floor: a lower value
    assert _at_least(low, res) is res and _at_least(res, low) is res
    assert _at_least(None, res) is res and _at_least(low, None) is low


def test_default_search_keeps_the_floor_and_reports_dexterity(panda):
    result = ft.search(panda, starts=12, seed=1, screen=2048)
    floor = result.floor
    assert floor.active and floor.min_manipulability > 0
    d = result.dexterity
    sv = np.linalg.svd(panda.jacobian(result.q), compute_uv=False)
    assert d.manipulability == pytest.approx(np.prod(sv))
    assert d.sigma_min == pytest.approx(sv[-1]) and d.condition == pytest.approx(sv[0] / sv[-1])
    assert d.manipulability >= floor.min_manipulability * (1 - 1e-6)
    assert not d.singular
    # The floor binds: the unconstrained optimum (w = 8.6e-4) is below it.
    assert floor.min_manipulability > 2e-3
    out = json.loads(to_json(result.to_dict()))
    for key in ("sigma_min", "manipulability", "condition", "floor", "robust"):
        assert key in out
    assert out["robust"]["method"] == "sampled"


def test_min_sigma_floor_is_kept(panda):
    result = ft.search(panda, starts=6, seed=0, screen=1024, min_manipulability=0,
                       min_sigma=0.05, robust_radius=0)
    assert result.dexterity.sigma_min >= 0.05 * (1 - 1e-6)
    free = ft.search(panda, starts=6, seed=0, screen=1024, min_manipulability=0,
                     robust_radius=0)
    assert free.level(1).worst >= result.level(1).worst - 1e-3


# The unconstrained Panda optimum next to a singularity: test_search.py's
# test_panda_unconstrained_search_reaches_the_reference (one search for both files' checks).


# ----------------------------------------------------------------- robustness
def test_robust_worst_is_the_minimum_over_the_sampled_box(panda):
    space = joint_box(panda)
    q = np.array([0.3, -0.4, 0.2, -1.8, 0.1, 1.5, 0.4])
    rob = robust_worst(panda, space, q, 1, radius=0.02, samples=25, seed=4)
    Q = perturbations(space, q, 0.02, 25, 4)
    assert np.all(np.abs(Q - q) <= 0.02 + 1e-12)
    oracle = min(ft.analyze(panda.jacobian(x), 1).levels[0].worst for x in Q)
    assert rob.worst[0] == pytest.approx(oracle, abs=1e-9)
    assert rob.samples == 25 and rob.radius == 0.02
    again = robust_worst(panda, space, q, 1, radius=0.02, samples=25, seed=4)
    assert again.worst[0] == rob.worst[0]  # seeded


@pytest.mark.slow  # one chunk is ~2e6 subset evaluations, twice (the oracle)
def test_robust_worst_stops_at_the_deadline_after_one_chunk(tmp_path):
    # A 100-joint arm with three failure levels: 161,700 triples per configuration, so the
    # default 2000 perturbations would take ~20 s; a past deadline evaluates one chunk only,
    # and that chunk is the first perturbations of the seed (the same minimum over them).
    from fault_tolerance.configsearch.screen import _chunk

    path = tmp_path / "arm100.csv"
    path.write_text(random_dh_table(100, seed=0))
    mech = ft.load(str(path))
    space = joint_box(mech)
    q = mech.q0
    chunk = _chunk(mech, (1, 2, 3))
    rob = robust_worst(mech, space, q, 3, samples=2000, seed=1, deadline=0.0)
    assert rob.samples == chunk < 2000
    Q = perturbations(space, q, 0.01, 2000, 1)[:chunk]
    oracle = ft.worst_case(mech, Q, 3).worst.min(axis=0)
    np.testing.assert_allclose(rob.worst, oracle, atol=1e-12)


@pytest.mark.slow
def test_robust_objective_prefers_a_robust_optimum(panda):
    rho = ft.search(panda, starts=20, seed=2, screen=2048, min_manipulability=0)
    rob = ft.search(panda, starts=20, seed=2, screen=2048, min_manipulability=0,
                    objective="robust")
    assert rob.objective == "robust"
    # The rho optimum (0.3135, next to a singularity) keeps about 0.14 under +-0.01 rad;
    # the scenario refinement trades a little rho for about twice the sampled worst case.
    assert rho.level(1).worst > rob.level(1).worst
    assert rob.robust.worst[0] > 1.5 * rho.robust.worst[0]


# ----------------------------------------------------------------- post-failure
def test_post_failure_objective_is_rho_times_w(panda):
    result = ft.search(panda, starts=10, seed=0, screen=2048, objective="post-failure",
                       min_manipulability=0, robust_radius=0)
    J = panda.jacobian(result.q)
    w = np.sqrt(np.linalg.det(J @ J.T))
    by_deletion = min(rho_by_deletion(J, [i]) * w for i in range(7))
    assert result.dexterity.post_failure[0] == pytest.approx(by_deletion, rel=1e-8)
    plain = ft.search(panda, starts=10, seed=0, screen=2048, min_manipulability=0,
                      robust_radius=0)
    assert result.dexterity.post_failure[0] > plain.dexterity.post_failure[0]


# ----------------------------------------------------------------- screening
def test_lexicographic_merit_ranks_level_one_first():
    bounds = [0.5, 0.25]
    # level 1 decides beyond one tolerance step, whatever level 2 is
    m = lexicographic_merit(np.array([[0.3002, 0.0], [0.3000, 0.25]]), bounds, 1e-4)
    assert m[0] > m[1]
    # within one step (both in [0.3001, 0.3002)) level 2 decides
    m = lexicographic_merit(np.array([[0.30019, 0.01], [0.30011, 0.09]]), bounds, 1e-4)
    assert m[1] > m[0]
    # a sum over the levels prefers the second row; the merit does not
    m = lexicographic_merit(np.array([[0.40, 0.02], [0.35, 0.20]]), bounds, 1e-4)
    assert m[0] > m[1]
    # one level: the value itself
    np.testing.assert_array_equal(lexicographic_merit(np.array([[0.3], [0.2]]), [0.5]),
                                  [0.3, 0.2])


def test_screen_of_two_levels_ranks_level_one_first(table4):
    # audit 39 R: the screen ranked by worst1/b1 + worst2/b2, so its best start was not
    # the best at level 1
    space = joint_box(table4)
    sc = screen(table4, space, 512, 0, (1, 2))
    wc = ft.worst_case(table4, sc.q, max_failures=2)
    ok = ~wc.singular
    top = sc.ranked()[0]
    assert wc.worst[top, 0] >= np.max(wc.worst[ok, 0]) - 1e-4
    q, v = climb(table4, space, sc.q[[top]], sc.merit[[top]], 0, (1, 2), rounds=3)
    climbed = ft.worst_case(table4, q, max_failures=2).worst[0, 0]
    assert climbed >= wc.worst[top, 0] - 1e-4  # never trades level 1 for level 2


def test_screen_ranks_by_the_kernel_and_climb_never_worsens(panda):
    space = joint_box(panda)
    sc = screen(panda, space, 512, 0, (1,))
    order = sc.ranked()
    assert len(sc) == 512 and np.all(np.diff(sc.merit[order]) <= 0)
    i = order[0]
    assert sc.merit[i] == pytest.approx(ft.analyze(panda.jacobian(sc.q[i]), 1).levels[0].worst)
    Q, v = climb(panda, space, sc.q[order[:16]], sc.merit[order[:16]], 0, (1,), rounds=3)
    assert np.all(v >= sc.merit[order[:16]])
    np.testing.assert_allclose(
        v, [ft.analyze(panda.jacobian(x), 1).levels[0].worst for x in Q], atol=1e-9)


def test_singular_configurations_are_never_results():
    # Table II at q = 0 with a singular-capable arm: the search only returns rank-full J.
    mech = ft.load("table2-7r")
    result = ft.search(mech, starts=4, seed=0, screen=512, min_manipulability=0)
    assert not ft.singular_mask(mech.jacobian(result.q)[None])[0]
    assert not result.dexterity.singular


# ----------------------------------------------------------------- trade-off
@pytest.mark.slow
def test_tradeoff_curve_is_monotone_and_keeps_each_floor(panda):
    curve = tradeoff(panda, fractions=(0.0, 0.2, 0.5), starts=4, seed=0, screen=1024,
                     robust_radius=0.01)
    assert curve.w_max > 0.1  # the Panda's best w(J) (about 0.13)
    assert np.all(np.diff(curve.worst[:, 0]) <= 1e-12)
    assert np.all(curve.manipulability >= curve.floors * (1 - 1e-6))
    d = json.loads(to_json(curve.to_dict()))
    assert len(d["points"]) == 3 and d["points"][1]["fraction"] == 0.2
    with pytest.raises(ft.InputError, match="fractions"):
        tradeoff(panda, fractions=(1.5,))
