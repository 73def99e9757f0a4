"""rank: candidates, equivalences, exact partial measures, Pareto front, paper designs, engine."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.ranking.candidates import (
    candidate_jacobian,
    equivalence_key,
    line_gram,
    make_candidates,
    random_orders,
)
from fault_tolerance.ranking.measures import (
    finalize,
    keep_count,
    merge,
    quantity_names,
    reduce_block,
    sample_quantities,
)
from fault_tolerance.ranking.pareto import pareto_front
from fault_tolerance.ranking.source import resolve_source
from fault_tolerance.robot.worst_case import worst_case
from fault_tolerance.sampling import chunk_configurations


@pytest.fixture(scope="module")
def eq11():
    return resolve_source("eq11-jacobian")


@pytest.fixture(scope="module")
def design7():
    return resolve_source(7)


def _arm(J, order, signs=None):
    signs = np.ones(J.shape[1]) if signs is None else signs
    return ft.dh_from_jacobian(candidate_jacobian(J, signs), order=order).mechanism()


def test_batched_arms_are_the_pinocchio_models_of_their_tables(eq11):
    """ArmBatch (rank's hot path) against a freshly built pin.Model per arm, to 1e-12.

    The chain data equal what chain.build_chain reads from each arm's model, and the
    Jacobians at random configurations and at q = 0 equal Pinocchio's computeFrameJacobian.
    The batch of tables is dh_from_jacobian row by row, bit for bit, in any grouping.
    """
    from fault_tolerance.design import dh_tables
    from fault_tolerance.ranking.arms import ArmBatch
    from fault_tolerance.robot.chain import build_chain

    J = eq11.jacobian
    orders = random_orders(7, 8, seed=11)
    orders = np.concatenate([orders, orders[:, ::-1]])
    signs = np.where(np.random.default_rng(4).random(orders.shape) < 0.5, -1.0, 1.0)
    tables = dh_tables(J, orders, signs=signs, tip_length=0.35)
    arms = ArmBatch.from_tables(tables)
    qs = np.random.default_rng(5).uniform(-np.pi, np.pi, (6, 7))
    Jb = arms.jacobians(np.vstack([np.zeros((1, 7)), qs]))
    for c in range(len(orders)):
        single = ft.dh_from_jacobian(candidate_jacobian(J, signs[c]), order=orders[c],
                                     tip_length=0.35)
        for key in ("alpha", "a", "theta", "d", "base", "frames"):
            np.testing.assert_array_equal(getattr(tables.table(c), key), getattr(single, key))
        mech = single.mechanism()
        chain = build_chain(mech.model, mech.frame_id, mech.joint_ids, mech.base_q)
        np.testing.assert_allclose(arms.rotations[c], chain.rotations, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arms.translations[c], chain.translations, rtol=0, atol=1e-12)
        np.testing.assert_allclose(arms.tip_translation[c], chain.tip_translation, atol=1e-12)
        np.testing.assert_allclose(Jb[c, 0], mech.jacobian(np.zeros(7)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(Jb[c, 1:], mech.jacobians(qs, method="pinocchio"),
                                   rtol=0, atol=1e-12)
    part = dh_tables(J, orders[5:7], signs=signs[5:7], tip_length=0.35)
    np.testing.assert_array_equal(part.frames, tables.frames[5:7])


def test_results_do_not_depend_on_the_candidate_block(eq11):
    # 5 candidates in blocks of 2 (the default here), 1 and 3 (an uneven last block)
    kw = dict(orders=5, samples=20, seed=1, sample_block=10, max_failures=1)
    a = ft.rank(eq11.jacobian, **kw)
    for block in (1, 3):
        b = ft.rank(eq11.jacobian, candidate_block=block, **kw)
        np.testing.assert_array_equal(a.measures, b.measures)
        np.testing.assert_array_equal(a.design_rho, b.design_rho)
        np.testing.assert_array_equal(a.design_error, b.design_error)


def test_partials_give_exact_mean_and_quantile():
    rng = np.random.default_rng(1)
    S = 333
    vals = rng.normal(size=(2, S, 3))
    vals[0, rng.choice(S, 20, replace=False), 2] = np.nan  # singular rows: rho undefined
    sing = np.zeros((2, S), dtype=bool)
    k = keep_count(S)
    parts = [reduce_block(vals[:, a:b], sing[:, a:b], k) for a, b in ((0, 50), (50, 51), (51, S))]
    got = finalize(merge(parts))
    whole = finalize(reduce_block(vals, sing, k))
    for c in range(2):
        for q in range(3):
            v = vals[c, :, q]
            v = v[~np.isnan(v)]
            assert got[c, 2 * q] == pytest.approx(v.mean(), rel=1e-12)
            assert got[c, 2 * q + 1] == pytest.approx(np.quantile(v, 0.05), rel=1e-12)
    np.testing.assert_allclose(got, whole, rtol=1e-13)


def test_pareto_front_matches_brute_force():
    rng = np.random.default_rng(2)
    x = rng.integers(0, 8, 200).astype(float)
    y = rng.integers(0, 8, 200).astype(float)
    x[3] = np.nan
    front = pareto_front(x, y)
    for i in range(200):
        if not np.isfinite(x[i]):
            assert not front[i]
            continue
        dominated = np.any((x >= x[i]) & (y >= y[i]) & ((x > x[i]) | (y > y[i])))
        assert front[i] == (not dominated)


def test_candidates_all_orders_distinct_and_signs_equivalent(eq11):
    allc = make_candidates(eq11.jacobian, "all")
    assert len(allc) == 5040 and allc.generated == 5040  # no order is congruent to another
    assert len({tuple(o) for o in allc.orders}) == 5040
    sc = make_candidates(eq11.jacobian, 3, signs=True, seed=4)
    assert sc.generated == 3 * 2**6 and len(sc) == 3
    assert np.all(sc.duplicates == 2**6 - 1)
    raw = make_candidates(eq11.jacobian, 3, signs=True, seed=4, dedupe=False)
    assert len(raw) == 192
    np.testing.assert_array_equal(random_orders(7, 5, seed=9)[0], np.arange(7))


def test_equivalence_key_congruent_mirror_and_different(eq11):
    d, m = eq11.jacobian[:3].T, eq11.jacobian[3:].T
    rng = np.random.default_rng(3)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = Q * np.sign(np.linalg.det(Q))
    t = rng.normal(size=3)
    d2, m2 = d @ R.T, m @ R.T + np.cross(t, d @ R.T)  # a rigid motion of the lines
    s = np.array([1, -1, 1, 1, -1, -1, 1.0])
    key = equivalence_key(*line_gram(d, m))
    assert key is not None
    assert equivalence_key(*line_gram(d2 * s[:, None], m2 * s[:, None])) == key
    P = np.diag([1.0, 1.0, -1.0])  # mirror image: directions reflected, moments -P m
    assert equivalence_key(*line_gram(d @ P, -(m @ P))) == key
    o = [1, 0, 2, 3, 4, 5, 6]
    assert equivalence_key(*line_gram(d[o], m[o])) != key


@pytest.mark.slow
def test_sign_pattern_is_the_same_robot_at_flipped_joints(design7):
    J = design7.jacobian
    order = [2, 0, 6, 1, 5, 3, 4]
    s = np.array([1, -1, -1, 1, 1, -1, 1.0])
    qs = chunk_configurations(np.full(7, -np.pi), np.full(7, np.pi), 5, 0, 64, 64)
    v0, _ = sample_quantities(_arm(J, order).jacobians(qs), 1)
    s_arm = s[order]  # joint k turns about column order[k]
    v1, _ = sample_quantities(_arm(J, order, s).jacobians(qs * s_arm), 1)
    # every quantity, post_smin included (one factorization and a QR row deletion per
    # joint: accurate to ~eps ||J|| also where it is small, 7.6e-5 on these samples)
    assert v0[:, quantity_names(1).index("post_smin")].min() < 1e-4
    np.testing.assert_allclose(v1, v0, rtol=1e-9, atol=1e-12)


@pytest.mark.slow
def test_reversed_order_same_rho_distribution_different_sigma(design7):
    J = design7.jacobian
    order = [3, 6, 0, 5, 1, 4, 2]
    a, b = _arm(J, order), _arm(J, order[::-1])
    N_a, N_b = ft.null_space(a.jacobian(a.q0)), ft.null_space(b.jacobian(b.q0))
    np.testing.assert_allclose(
        np.sort(ft.rho_from_null_space(N_a, 1)), np.sort(ft.rho_from_null_space(N_b, 1)),
        atol=1e-12,
    )
    qs = chunk_configurations(np.full(7, -np.pi), np.full(7, np.pi), 7, 0, 128, 128)
    va, _ = sample_quantities(a.jacobians(qs), 1)
    vb, _ = sample_quantities(b.jacobians(-qs[:, ::-1]), 1)  # the inverse kinematics map
    for q in (0, 2, 4):  # pre_w, post_w, rho1: the same at corresponding configurations
        np.testing.assert_allclose(vb[:, q], va[:, q], rtol=1e-8)
    assert np.max(np.abs(vb[:, 1] - va[:, 1])) > 1e-2  # sigma_min depends on the tip
    res = ft.rank(J, orders=[order, order[::-1]], samples=256, seed=7)
    assert res.order_text(1) == ",".join(str(c + 1) for c in order[::-1])
    np.testing.assert_allclose(res.design_rho[0], res.design_rho[1], atol=1e-12)
    assert abs(res.column("pre_smin_mean")[0] - res.column("pre_smin_mean")[1]) > 1e-2
    assert res.column("post_w_mean")[0] != res.column("post_w_mean")[1]  # sampling noise


@pytest.mark.slow
def test_design_point_7r_every_candidate(design7):
    res = ft.rank(7, orders=40, samples=16, seed=2)
    assert len(res) == 40
    assert np.max(res.design_error) <= 1e-9
    np.testing.assert_allclose(res.design_rho[:, 0], 1 / math.sqrt(7), atol=1e-9)


@pytest.mark.slow
def test_design_point_8r_sampled_orders():
    res = ft.rank(8, orders=12, samples=8, max_failures=2, seed=3)
    assert np.max(res.design_error) <= 1e-9
    np.testing.assert_allclose(res.design_rho[:, 0], 0.5, atol=1e-9)
    np.testing.assert_allclose(res.design_rho[:, 1], 2 * math.sin(math.pi / 8) / 8, atol=1e-9)


def test_table2_is_the_identity_order_of_eq11(eq11):
    t2 = resolve_source("table2-7r")
    A2, K2 = line_gram(t2.jacobian[:3].T, t2.jacobian[3:].T)
    A, K = line_gram(eq11.jacobian[:3].T, eq11.jacobian[3:].T)
    dist = []
    for p in itertools.permutations(range(7)):
        ix = np.ix_(p, p)
        # signs of columns are free: compare magnitudes of the Gram entries
        dist.append(max(np.abs(np.abs(A[ix]) - np.abs(A2)).max(),
                        np.abs(np.abs(K[ix]) - np.abs(K2)).max()))
    dist = np.array(dist)
    assert np.argmin(dist) == 0  # lexicographic index 0 = the identity order
    assert dist[0] < 5e-3  # the 3-decimal rounding of the paper's tables
    assert np.partition(dist, 1)[1] > 0.1  # every other order is a different robot
    # without sign changes: Table II's axes are eq. (11)'s columns as printed
    assert np.abs(A - A2).max() < 5e-3 and np.abs(K - K2).max() < 5e-3
    # and the realization of that order is Table II's DH table, rows 1-6 (theta_1 is in our
    # base transform; row 7 is the tip, which Table II places 0.875 off the last axis)
    tab = ft.rank("eq11-jacobian", orders=1, samples=4).table(0)
    t2dh = ft.load("table2-7r").dh
    for key in ("alpha", "a", "d"):
        np.testing.assert_allclose(getattr(tab, key)[:6], t2dh[key][:6], atol=5e-3)
    np.testing.assert_allclose(tab.theta[1:6], t2dh["theta"][1:6], atol=5e-3)


def test_rank_measures_match_map_and_kernel_on_table2():
    from fault_tolerance.mapping.run import map as ft_map

    S, seed = 256, 3
    res = ft.rank("table2-7r", orders=4, samples=S, seed=seed)
    assert res.order_text(0) == "1,2,3,4,5,6,7"
    mp = ft_map("table2-7r", samples=S, seed=seed)
    assert res.column("rho1_mean")[0] == pytest.approx(mp.levels[0].mean, rel=1e-9)
    assert res.column("singular_fraction")[0] == mp.singular_fraction
    mech = ft.load("table2-7r")
    qs = chunk_configurations(np.full(7, -np.pi), np.full(7, np.pi), seed, 0, S, S)
    wc = worst_case(mech, qs)
    w6 = wc.manipulability ** (1 / 6)
    post = (wc.manipulability * wc.worst[:, 0]) ** (1 / 6)
    for name, v in (("pre_w", w6), ("post_w", post), ("rho1", wc.worst[:, 0])):
        assert res.column(f"{name}_mean")[0] == pytest.approx(v.mean(), rel=1e-9)
        assert res.column(f"{name}_q05")[0] == pytest.approx(np.quantile(v, 0.05), rel=1e-9)
    # sigma_min depends on the tip point: oracle on the realized arm, by column deletion
    arm = res.mechanism(0)
    Js = arm.jacobians(qs)
    smin = np.linalg.svd(Js, compute_uv=False)[:, -1]
    post_s = np.min([np.linalg.svd(np.delete(Js, i, axis=2), compute_uv=False)[:, -1]
                     for i in range(7)], axis=0)
    assert res.column("pre_smin_mean")[0] == pytest.approx(smin.mean(), rel=1e-9)
    assert res.column("post_smin_mean")[0] == pytest.approx(post_s.mean(), rel=1e-9)
    assert res.column("post_smin_q05")[0] == pytest.approx(np.quantile(post_s, 0.05), rel=1e-9)
    # eq. (11) as printed realizes the same arm up to the tables' 3-decimal rounding
    r11 = ft.rank("eq11-jacobian", orders=1, samples=S, seed=seed)
    assert r11.column("rho1_mean")[0] == pytest.approx(mp.levels[0].mean, rel=0.02)
    assert r11.column("pre_w_mean")[0] == pytest.approx(w6.mean(), rel=0.01)


@pytest.mark.slow
@pytest.mark.xdist_group("dask")
def test_workers_2_identical_to_in_process(eq11, reuse_dask_cluster):
    # workers=2 runs on the session's two-worker cluster (conftest.reuse_dask_cluster)
    kw = dict(orders=6, samples=48, seed=1, sample_block=32)
    a = ft.rank(eq11.jacobian, **kw)
    b = ft.rank(eq11.jacobian, workers=2, **kw)
    np.testing.assert_array_equal(a.measures, b.measures)
    np.testing.assert_array_equal(a.ranking, b.ranking)
    c = ft.rank(eq11.jacobian, candidate_block=1, **kw)
    np.testing.assert_array_equal(a.measures, c.measures)


def test_errors():
    with pytest.raises(ft.InputError, match="unknown measure"):
        ft.rank(7, orders=2, samples=4, score="nope")
    with pytest.raises(ft.InputError, match=r"max_failures must be <= 1 \(n - m = 1: more "
                       r"failures leave every candidate rho = 0\), got 2"):
        ft.rank("eq11-jacobian", orders=2, samples=4, max_failures=2)
    with pytest.raises(ft.InputError, match="orders must be"):
        ft.rank("eq11-jacobian", orders="some", samples=4)
    with pytest.raises(ft.FaultToleranceError):
        ft.rank("table1-gsp7", orders=2, samples=4)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    samples=st.integers(1, 120),
    cuts=st.lists(st.integers(1, 119), max_size=4),
    nan_fraction=st.sampled_from([0.0, 0.1, 1.0]),
)
def test_property_partials_independent_of_blocking(seed, samples, cuts, nan_fraction):
    rng = np.random.default_rng(seed)
    vals = rng.exponential(size=(1, samples, 2))
    vals[0, rng.random(samples) < nan_fraction, 1] = np.nan
    sing = np.isnan(vals[..., 1])
    k = keep_count(samples)
    edges = [0, *sorted({c for c in cuts if c < samples}), samples]
    parts = [reduce_block(vals[:, a:b], sing[:, a:b], k) for a, b in itertools.pairwise(edges)]
    got = finalize(merge(parts))[0]
    for q in range(2):
        v = vals[0, :, q]
        v = v[~np.isnan(v)]
        if v.size == 0:
            assert np.isnan(got[2 * q]) and np.isnan(got[2 * q + 1])
            continue
        assert got[2 * q] == pytest.approx(v.mean(), rel=1e-12)
        assert got[2 * q + 1] == pytest.approx(np.quantile(v, 0.05), rel=1e-12, abs=1e-15)
    assert got[-1] == pytest.approx(sing.mean())


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), flips=st.lists(st.booleans(), min_size=7, max_size=7))
def test_property_equivalence_key_invariant_under_motion_and_signs(seed, flips):
    J = resolve_source("eq11-jacobian").jacobian
    d, m = J[:3].T, J[3:].T
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    R = Q * np.sign(np.linalg.det(Q))
    t = rng.normal(size=3) * 3
    s = np.where(flips, -1.0, 1.0)[:, None]
    d2 = (d @ R.T) * s
    m2 = (m @ R.T + np.cross(t, d @ R.T)) * s
    assert equivalence_key(*line_gram(d2, m2)) == equivalence_key(*line_gram(d, m))


# ------------------------------------------------------------------ a rank-deficient design
def test_a_rank_deficient_design_is_not_ranked(run_cli, tmp_path):
    # Before: ranked, with "every candidate keeps the design's rho to 6.0e-01"
    rng = np.random.default_rng(1)
    d = rng.normal(size=(7, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    m = np.cross(d, [0.3, 0.0, 0.0])  # seven lines through one point: rank 3
    path = tmp_path / "flat.json"
    path.write_text(json.dumps({"jacobian": np.vstack([d.T, m.T]).tolist(), "m": 6}))
    code, out, err = run_cli("rank", str(path), "--orders", "3", "--samples", "20",
                             "--no-progress")
    assert code == 2 and out == ""
    assert "the Jacobian has rank 3 < 6" in err and "rho is undefined" in err
    with pytest.raises(InputError, match="rank 3 < 6"):
        ft.rank(np.vstack([d.T, m.T]), orders=2, samples=20)


@pytest.mark.parametrize("samples", ["x", "2000", None, math.nan, math.inf, True, 0, 2.5])
def test_rank_settings_refuse_samples_that_are_no_count(samples):
    # a string or None leaked int()'s ValueError (not a FaultToleranceError)
    from fault_tolerance.ranking.settings import RankSettings

    with pytest.raises(ft.InputError, match=r"^samples must be an integer >= 1, got "):
        RankSettings(samples=samples)
