"""The engine's small parts against plain references: the event locator's corrector start
and regula falsi factor, a round's starts, the whole-curve joint ranges.

Each part was rewritten for speed (issue 22); each reference here is the definition the
rewrite must keep (the pairwise-distance choice of starts, the per-joint concatenation of
station and critical values), or a property of the construction (the start lies on the
section, a straight curve is predicted exactly).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import fault_tolerance as ft
from fault_tolerance.batch import compiled
from fault_tolerance.manifolds import events
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.engine import ROUND_SPACING, ROUND_STARTS, _chosen, self_motion
from fault_tolerance.manifolds.ranges import _range, joint_ranges
from fault_tolerance.manifolds.torus import difference
from fault_tolerance.robot.task import task_coordinates, task_residuals, task_targets
from tests.helpers import DATA


def _unit(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    v = rng.normal(size=shape)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def test_predicted_start_lies_on_the_section_and_is_exact_on_a_line():
    rng = np.random.default_rng(3)
    B, n = 200, 7
    a, d = rng.normal(size=(B, n)), _unit(rng, (B, n))
    s, se = rng.uniform(0, 0.3, B), rng.uniform(0, 0.3, B)
    qe, te = rng.normal(size=(B, n)), _unit(rng, (B, n))
    x = events.predicted(a, d, s, qe, te, se)
    anchor = a + s[:, None] * d
    np.testing.assert_allclose(np.einsum("bi,bi->b", d, x - anchor), 0.0, atol=1e-14)
    steep = np.abs(np.einsum("bi,bi->b", d, te)) < events.MIN_ALONG
    assert steep.any() and (~steep).any()
    np.testing.assert_array_equal(x[steep], anchor[steep])  # the chord's point
    # on a straight curve through a along d every prediction is the curve's point itself
    on_line = events.predicted(a, d, s, a + se[:, None] * d, d, se)
    np.testing.assert_allclose(on_line, anchor, atol=1e-14)


def test_compiled_prediction_is_numpys():
    if not compiled.available():
        pytest.skip("numba is not installed")
    predicted1 = compiled.event_kernels().predicted
    rng = np.random.default_rng(4)
    n = 7
    for _ in range(50):
        a, d = rng.normal(size=n), _unit(rng, (n,))
        qe, te = rng.normal(size=n), _unit(rng, (n,))
        s, se = rng.uniform(0, 0.3, 2)
        anchor, x = np.empty(n), np.empty(n)
        predicted1(a, d, s, qe, te, se, events.MIN_ALONG, anchor, x)
        want = events.predicted(a[None], d[None], np.array([s]), qe[None], te[None],
                                np.array([se]))[0]
        np.testing.assert_allclose(x, want, atol=1e-14, rtol=0)


@settings(max_examples=500)
@given(st.floats(-10, 10, allow_nan=False), st.floats(-10, 10, allow_nan=False))
@example(4.086981218294762e-162, -1.4708309736792122e-182)  # the product underflows
@example(4.086981218294762e-162, 1.4708309736792122e-182)  # the ratio overflows
def test_anderson_bjorck_factor(g_new, g_old):
    """1 - g_new / g_old where that is in (0, 1] (progress on the same side), else 1/2."""
    if g_old == 0 or np.sign(g_new) != np.sign(g_old):
        return  # the factor is taken only for two values of the same sign (the product of
        # two tiny values of opposite signs underflows to -0.0: compare the signs)
    m = float(events.shrink(np.array([g_new]), np.array([g_old]))[0])
    ratio = g_new / g_old
    assert m == (1.0 - ratio if ratio < 1.0 else 0.5)
    assert 0.0 < m <= 1.0


def test_located_critical_points_are_zeros_of_the_tangent_component(table2):
    """Every located critical point of a 7R pose manifold: |t_j| below 1e-12, on the
    manifold to 1e-10, and between its segment's stations."""
    rng = np.random.default_rng(11)
    q = rng.uniform(-2.5, 2.5, size=(1, 7))
    x = task_coordinates(table2, q)[0]
    sm = self_motion(table2, x, limits="none")
    crit = [c for comp in sm.components for c in comp.critical]
    assert len(crit) >= 14  # every joint turns back at least twice per closed curve
    assert max(c.rho for c in crit) < 1e-12
    Q = np.array([c.q for c in crit])
    e, _ = task_residuals(table2, Q, task_targets(table2, x[None]))
    assert np.abs(e).max() < 1e-10


def _chosen_reference(q: np.ndarray, periodic: np.ndarray) -> list[int]:
    """The definition: rows in order, each kept when far from all kept, at most 4."""
    far = np.linalg.norm(difference(q[:, None], q[None], periodic), axis=-1) >= ROUND_SPACING
    chosen: list[int] = []
    for i in range(q.shape[0]):
        if far[i, chosen].all():
            chosen.append(i)
            if len(chosen) == ROUND_STARTS:
                break
    return chosen


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(0, 40), st.just(4)),
              elements=st.floats(-4.0, 4.0)),
       arrays(np.bool_, 4))
def test_round_starts_are_the_pairwise_definition(q, periodic):
    assert _chosen(q, periodic) == _chosen_reference(q, periodic)


def test_whole_curve_ranges_are_the_per_joint_concatenation(table2):
    """The extremes of every joint at once equal the range of each joint's stations and
    critical values (with a run's end points as extra values)."""
    planar = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    for mech, x in ((table2, task_coordinates(table2, np.full((1, 7), 0.4))[0]),
                    (planar, np.array([0.9, 0.6]))):
        sm = self_motion(mech, x, limits="none")
        for comp in sm.components:
            curve = Curve(points=np.unwrap(comp.points, axis=0) if sm.periodic.all() else
                          comp.points, tangents=np.zeros_like(comp.points), arc=comp.arc,
                          orientation=np.ones(comp.arc.size), closed=comp.closed,
                          reason=comp.reason, rejected=0)
            extra = curve.points[[0, -1]] + 0.01
            for ext in (None, extra):
                got = joint_ranges(curve, comp.critical, sm.periodic, extra=ext)
                for j in range(mech.n):
                    v = [curve.points[:, j], [c.value for c in comp.critical if c.joint == j]]
                    if ext is not None:
                        v.append(ext[:, j])
                    winds = curve.closed and abs(curve.points[-1, j] - curve.points[0, j]) > np.pi
                    want = _range(j, np.concatenate(v), bool(sm.periodic[j]), winds)
                    assert got[j] == want


def _bench_pose(mech, count: int, seed: int = 0) -> np.ndarray:
    """benchmarks/bench_smm.py's pose targets: tip poses of random configurations in limits."""
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    q = lo + (hi - lo) * np.random.default_rng(seed).uniform(0.05, 0.95, (count, mech.n))
    return task_coordinates(mech, q)


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_curve_traced_twice_is_one_component(panda, kernel):
    """A Panda target whose curve comes back within 7e-6 rad of itself near a singular point:
    one IK solution's nearest station is on the other pass (0.073 rad away, across the
    curve), so its membership test missed and it was traced again as a fifth component.
    The repeat is recognized (its stations lie on the earlier curve) and its seed counted
    there: 4 components, no one's stations on another, every regular solution on one."""
    from fault_tolerance.manifolds import continuation
    from fault_tolerance.manifolds.engine import _members_all

    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    x = _bench_pose(panda, 21)[10]
    with compiled.use_kernel(kernel):
        sm = self_motion(panda, x)
    assert len(sm.components) == 4
    assert sum(c.seeds for c in sm.components) == sm.converged - sm.singular_seeds
    tg = task_targets(panda, x[None])
    curves = continuation.trace(panda, tg.take(np.zeros(4, dtype=int)),
                                np.array([c.points[0] for c in sm.components]), sm.periodic)
    for i, ci in enumerate(curves):
        probes = ci.points[:: max(1, ci.points.shape[0] // 8)]
        others = [c for j, c in enumerate(curves) if j != i]
        on = _members_all(panda, tg, np.zeros(len(probes), dtype=int), probes, others,
                          np.zeros(len(others), dtype=int), sm.periodic)
        assert not on.any()


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_tangent_orientation_is_the_determinant_with_the_new_tangent(kernel):
    """``tangents`` reads the sign of det [J; t^T] off det [J; reference^T] (one
    factorization): the same sign as the determinant with t itself, for references on
    either side, and t . reference > 0."""
    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    from fault_tolerance.manifolds.continuation import tangents

    rng = np.random.default_rng(11)
    B, n = 500, 7
    J = rng.normal(size=(B, n - 1, n))
    ref = _unit(rng, (B, n))
    with compiled.use_kernel(kernel):
        t, sign = tangents(J, ref)
    np.testing.assert_allclose(np.einsum("bij,bj->bi", J, t), 0.0, atol=1e-12)
    assert (np.einsum("bi,bi->b", t, ref) > 0).all()
    direct = np.sign(np.linalg.det(np.concatenate([J, t[:, None, :]], axis=1)))
    np.testing.assert_array_equal(sign, direct)
    assert (sign > 0).any() and (sign < 0).any()


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_ik_stagnation_stop_loses_no_converging_seed(table2, kernel, monkeypatch):
    """The IK's stagnation stop (ik.IK_STALL) against the same solver without it (a
    relative reduction of 0 never stops): on the benchmark's 7R pose targets, the same seeds
    converge, to the same points, and (numpy, whose residual evaluations are counted) at
    least 5 % fewer iterations are run in all."""
    from fault_tolerance.manifolds import ik
    from fault_tolerance.manifolds.engine import ik_seeds
    from fault_tolerance.sampling.box import torus_box

    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    X = _bench_pose(table2, 12, seed=1)
    S = 64
    seeds = np.tile(ik_seeds(torus_box(table2), S, 0), (len(X), 1))
    tg = task_targets(table2, np.repeat(X, S, axis=0))
    rows = [0]
    evaluate = ik.task_residuals

    def counted(mech, q, targets):
        rows[0] += q.shape[0]
        return evaluate(mech, q, targets)

    def run():
        rows[0] = 0
        with compiled.use_kernel(kernel):
            return ik.solve_ik(table2, seeds, tg), rows[0]

    monkeypatch.setattr(ik, "task_residuals", counted)
    stop, work_stop = run()
    monkeypatch.setattr(ik, "IK_STALL", 0.0)
    free, work_free = run()
    np.testing.assert_array_equal(stop.converged, free.converged)
    ok = free.converged
    assert ok.mean() > 0.8 and (~ok).any()  # some seeds stagnate (local minima)
    np.testing.assert_allclose(stop.q[ok], free.q[ok], atol=1e-12)
    if kernel == "numpy":
        assert work_stop < 0.95 * work_free


def test_traced_residuals_are_the_evaluated_ones(table2):
    """The compiled tracer keeps each station's residual from its corrector (and the
    start's, for the closing station): the residuals evaluated afresh, bit for bit."""
    if not compiled.available():
        pytest.skip("numba is not installed")
    from fault_tolerance.manifolds import continuation

    X = _bench_pose(table2, 3, seed=2)
    tg = task_targets(table2, X)
    with compiled.use_kernel("numba"):
        sms = ft.self_motions(table2, X)
        starts = np.array([sm.components[0].points[0] for sm in sms])
        curves = continuation.trace(table2, tg, starts, sms[0].periodic)
        for b, cv in enumerate(curves):
            assert cv.closed and cv.residuals is not None
            e, _ = task_residuals(table2, cv.points, tg.take(np.full(len(cv.points), b)))
            np.testing.assert_array_equal(cv.residuals, np.linalg.norm(e, axis=1))
    with compiled.use_kernel("numpy"):
        assert continuation.trace(table2, tg.take([0]), starts[:1],
                                  sms[0].periodic)[0].residuals is None


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_traced_best_levels_are_the_recomputed_ones(table2, kernel):
    """A traced component's best levels come from the kernel pass over all of its stations;
    :func:`with_best_levels` (which runs the kernel again at the chosen stations) gives the
    same levels, and each level is the largest worst case along the component."""
    from fault_tolerance.manifolds.levels import with_best_levels

    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    X = _bench_pose(table2, 3, seed=5)
    with compiled.use_kernel(kernel):
        sms = ft.self_motions(table2, X, max_failures=2)
        again = with_best_levels(table2, sms, 2)
    for sm, sm2 in zip(sms, again):
        for c, c2 in zip(sm.components, sm2.components):
            assert len(c.best_levels) == 2
            for lv, lv2 in zip(c.best_levels, c2.best_levels):
                assert (lv.f, lv.station, lv.worst, lv.worst_joints, lv.inside_limits) == \
                    (lv2.f, lv2.station, lv2.worst, lv2.worst_joints, lv2.inside_limits)
                assert lv.worst == np.nanmax(c.worst[:, lv.f - 1])
                assert lv.worst_joints is not None and len(lv.worst_joints) == lv.f


def _cubic_cases(rng: np.random.Generator, B: int) -> tuple[np.ndarray, ...]:
    """(lo, hi, coefficients (B, 4), the zero of the slope in [lo, hi]) of cubics q(s)."""
    lo = rng.uniform(-1, 1, B)
    hi = lo + rng.uniform(0.01, 0.5, B)
    root = lo + rng.uniform(0.05, 0.95, B) * (hi - lo)
    other = root + rng.choice([-1, 1], B) * rng.uniform(1.0, 3.0, B) * (hi - lo)
    k = rng.choice([-1, 1], B) * rng.uniform(0.5, 2.0, B)
    # q'(s) = 3 k (s - root)(s - other): one zero inside, one outside the bracket
    coef = np.stack([rng.normal(size=B), 3 * k * root * other, -1.5 * k * (root + other),
                     k], axis=1)
    return lo, hi, coef, root


def _q(coef: np.ndarray, s: np.ndarray) -> np.ndarray:
    return coef[:, 0] + coef[:, 1] * s + coef[:, 2] * s**2 + coef[:, 3] * s**3


def _dq(coef: np.ndarray, s: np.ndarray) -> np.ndarray:
    return coef[:, 1] + 2 * coef[:, 2] * s + 3 * coef[:, 3] * s**2


def test_hermite_zero_is_exact_on_a_cubic():
    """The Hermite cubic through a cubic's values and slopes is the cubic: its slope's zero
    in the bracket is found to rounding; slopes of one sign give NaN."""
    rng = np.random.default_rng(21)
    lo, hi, coef, root = _cubic_cases(rng, 400)
    s = events.hermite_zero(lo, hi, _q(coef, lo), _q(coef, hi), _dq(coef, lo), _dq(coef, hi))
    np.testing.assert_allclose(s, root, atol=1e-12)
    assert ((s >= lo) & (s <= hi)).all()
    same = events.hermite_zero(lo, hi, _q(coef, lo), _q(coef, hi), _dq(coef, lo),
                               _dq(coef, lo))
    assert np.isnan(same).all()


def test_compiled_hermite_zero_is_numpys():
    if not compiled.available():
        pytest.skip("numba is not installed")
    zero1 = compiled.event_kernels().hermite_zero1
    rng = np.random.default_rng(22)
    lo, hi, coef, _ = _cubic_cases(rng, 100)
    q0, q1 = _q(coef, lo), _q(coef, hi)
    m0, m1 = _dq(coef, lo) + 1e-3 * rng.normal(size=100), _dq(coef, hi)
    want = events.hermite_zero(lo, hi, q0, q1, m0, m1)
    got = np.array([zero1(*v) for v in zip(lo, hi, q0, q1, m0, m1)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)


def test_regularity_test_is_the_singular_value_ratio():
    """``reach.regular_jacobians`` (one Cholesky certificate per batch, the SVD where it
    fails) against sigma_min / sigma_max > SINGULAR_RATIO, on batches of 6 x 7 Jacobians
    with chosen ratios on both sides of the limit, mixed and alone."""
    from fault_tolerance.manifolds.reach import SINGULAR_RATIO, regular_jacobians

    rng = np.random.default_rng(31)

    def jacobians(ratios: np.ndarray) -> np.ndarray:
        out = []
        for r in ratios:
            U = np.linalg.qr(rng.normal(size=(6, 6)))[0]
            V = np.linalg.qr(rng.normal(size=(7, 7)))[0][:, :6]
            s = np.geomspace(1.0, r, 6) * rng.uniform(0.1, 10.0)
            out.append(U @ np.diag(s) @ V.T)
        return np.array(out)

    limit = SINGULAR_RATIO
    for ratios in (np.geomspace(1e-3, 1.0, 40),  # all regular: the certificate
                   np.array([1e-9, 0.5 * limit, 0.99 * limit, 1.01 * limit, 2 * limit,
                             3 * limit, 1e-4, 0.3]),  # mixed: the SVD
                   np.array([1.01 * limit, 3 * limit, 10 * limit, 1e-4]),  # just regular
                   np.full(5, 1e-10)):  # all singular
        J = jacobians(ratios)
        s = np.linalg.svd(J, compute_uv=False)
        np.testing.assert_array_equal(regular_jacobians(J), s[:, -1] / s[:, 0] > limit)


def _excursion_case(kernel: str, limit_side: str):
    """(component, joint j, its limit, its one run) of a planar 3R target whose joint j has
    limits just below its maximum, traced with ``kernel``.

    "upper": the joint leaves its limits for ~2e-3 rad of arc around its maximum;
    "lower": it is inside them only there.
    """
    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    arm = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    x = np.array([1.2, 0.6])  # no station within 8e-4 rad of the joint's maximum
    with compiled.use_kernel(kernel):
        comp = self_motion(arm, x, limits="none").components[0]
        r = next(r for r in comp.ranges if not r.full and r.width < 5.0)
        cp = next(c for c in comp.critical if c.joint == r.joint and c.kind == "max")
        j, limit = r.joint, cp.value - 1e-6
        limits = np.column_stack([np.full(3, -np.inf), np.full(3, np.inf)])
        limits[j] = (r.lower - 0.5, limit) if limit_side == "upper" else (limit, limit + 0.5)
        c = self_motion(arm, x, limits=limits).components[0]
    assert (c.points[:, j] < limit).all()  # every station on one side: inside ("upper")
    assert len(c.runs) == 1
    run = c.runs[0]
    assert run.start_limit == (j, limit_side) and run.end_limit == (j, limit_side)
    return c, j, limit, run


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_limit_excursion_between_two_stations_is_found(kernel):
    """A joint that turns back just beyond its limit between two stations (every station on
    one side) leaves and re-enters there: the run is cut at two crossings on the limit, a
    few thousandths of a radian of arc apart, both located (the joint's critical point
    splits the segment); the stations alone saw none."""
    c, j, limit, run = _excursion_case(kernel, "upper")
    assert c.closed
    gap = (run.start - run.end) % c.length  # the excursion, from the exit to the re-entry
    assert 1e-4 < gap < 1e-2
    assert abs(run.length + gap - c.length) < 1e-6
    assert abs(run.ranges[j].upper - limit) < 1e-9


@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_short_run_between_two_stations_is_found(kernel):
    """The other way round: every station outside the limits, and the joint comes inside
    only around its maximum, between two stations: one short run, both ends on the limit."""
    c, j, limit, run = _excursion_case(kernel, "lower")
    assert 1e-4 < run.length < 1e-2
    assert abs(run.ranges[j].lower - limit) < 1e-9
    assert run.ranges[j].upper > limit


#: A Panda configuration near the workspace boundary: of 64 seeds, 5 reach its tip pose, on
#: 3 of the pose's 4 components (the configuration's own is missed); found with more rounds.
_THIN_PANDA = [1.4884731325421199, 1.3425191787377657, -1.6461471163429222,
               -0.5175743989796726, -0.02064912512427286, 2.311879499413974,
               -0.2114062562891812]


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_target_with_few_converged_seeds_gets_more(panda, kernel, monkeypatch):
    """The first 64 seeds are too few for this target (5 converge; a component holds one
    of them): the further rounds (64, 128, 256 and 512 more; 116 of the 1024 converge, 62
    regular ones being :func:`covering` of 4 components) find the fourth component, the one
    holding the configuration the target was made from. Without the rounds it is missed."""
    from fault_tolerance.manifolds import engine

    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    q = np.array(_THIN_PANDA)
    x = task_coordinates(panda, q[None])[0]
    with compiled.use_kernel(kernel):
        sm = self_motion(panda, x)
        monkeypatch.setattr(engine, "MAX_SEED_FACTOR", 1)
        first = self_motion(panda, x)
    assert (first.seeds, first.converged, len(first.components)) == (64, 5, 3)
    assert sm.seeds == 1024 and sm.converged == 116 and len(sm.components) == 4
    assert sorted(c.seeds for c in sm.components) == [27, 27, 31, 31]
    # the first round's three are among the four (the same curves: ranges to rounding)
    for c in first.components:
        assert any(all(abs(a.lower - b.lower) < 1e-9 and abs(a.upper - b.upper) < 1e-9
                       for a, b in zip(c.ranges, d.ranges)) for d in sm.components)
    periodic = np.ones(panda.n, dtype=bool)
    near = [np.linalg.norm(difference(c.points, q, periodic), axis=1).min()
            for c in sm.components]
    assert min(near) < 0.1  # a station of the fourth within a step of q
    assert min(np.linalg.norm(difference(c.points, q, periodic), axis=1).min()
               for c in first.components) > 1.0


def test_targets_in_passes_give_the_one_pass_results(monkeypatch):
    """self_motions runs TARGET_CHUNK targets at a time; each target's result is the same
    as in one pass (bit for bit on the compiled engine; to 1e-12 on the numpy one, whose
    batched linear algebra rounds by batch size), the order kept."""
    from fault_tolerance.batch import compiled
    from fault_tolerance.manifolds import engine

    arm = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    rng = np.random.default_rng(4)
    X = rng.uniform(-1.6, 1.6, (20, 2))
    whole = engine.self_motions(arm, X, unreachable="empty")
    monkeypatch.setattr(engine, "TARGET_CHUNK", 7)
    parts = engine.self_motions(arm, X, unreachable="empty")
    assert len(parts) == len(whole) == 20
    for a, b in zip(whole, parts):
        assert np.array_equal(a.target, b.target) and len(a.components) == len(b.components)
        assert (a.seeds, a.converged) == (b.seeds, b.converged)
        for ca, cb in zip(a.components, b.components):
            assert [(c.joint, c.kind) for c in ca.critical] == \
                [(c.joint, c.kind) for c in cb.critical]
            got = [np.array([[c.arc, c.value] for c in x.critical]).reshape(-1, 2)
                   for x in (ca, cb)]
            if compiled.engine_compiled():
                assert np.array_equal(ca.points, cb.points)
                assert np.array_equal(*got)
            else:
                np.testing.assert_allclose(ca.points, cb.points, rtol=0, atol=1e-12)
                np.testing.assert_allclose(*got, rtol=0, atol=1e-12)


def test_refined_bests_are_the_best_of_each_targets_components():
    """refined_bests (all targets in one search) is, per target, the best of best_along
    over its components one at a time, on the component it names."""
    from fault_tolerance.manifolds.best import best_along, refined_bests
    from fault_tolerance.manifolds.engine import self_motions

    arm = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    X = np.array([[0.0, 1.0], [1.8, 0.0], [0.15, 0.1]])  # 2, 1 and 2 components
    motions = self_motions(arm, X, limits="none")
    assert [len(sm.components) for sm in motions] == [2, 1, 2]
    got = refined_bests(arm, motions)
    for sm, x, (i, best) in zip(motions, X, got):
        one = [best_along(arm, task_targets(arm, x), c, 1, sm.lower, sm.upper, sm.periodic)
               for c in sm.components]
        k = int(np.argmax([b.value for b in one]))
        assert i == k and best.value == pytest.approx(one[k].value, abs=1e-12)
        assert best.value >= sm.components[i].best_levels[0].worst


def _unit_planar3r_best_by_brute_force(x: np.ndarray) -> float:
    """Oracle: the largest worst-case rho_1 over the unit planar 3R's self-motion of x.

    The self-motion parametrized by the first joint (40,001 values, both elbows), rho by
    deleting columns of the closed-form planar Jacobian.
    """
    q1 = np.linspace(-np.pi, np.pi, 40001)
    e = np.stack([np.cos(q1), np.sin(q1)], axis=1)  # the elbow of link 1
    d = x - e
    c3 = (np.sum(d * d, axis=1) - 2.0) / 2.0
    ok = np.abs(c3) <= 1
    best = -1.0
    for sign in (1.0, -1.0):
        t3 = sign * np.arccos(np.clip(c3, -1, 1))
        a2 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(np.sin(t3), 1 + np.cos(t3))
        w = e + np.stack([np.cos(a2), np.sin(a2)], axis=1)  # the wrist
        cols = [x - 0 * e, x - e, x - w]
        J = np.stack([np.stack([-c[:, 1], c[:, 0]], axis=1) for c in cols], axis=2)
        full = np.linalg.det(J @ np.swapaxes(J, 1, 2))
        rho = [np.sqrt(np.abs(np.linalg.det(np.delete(J, i, 2) @ np.swapaxes(
            np.delete(J, i, 2), 1, 2))) / full) for i in range(3)]
        best = max(best, float(np.min(rho, axis=0)[ok].max()))
    return best


@pytest.mark.parametrize("x", [(-0.3, 1.1), (0.9, 0.5), (1.1, -0.3)])
def test_refined_best_finds_a_sharp_peak_between_stations(x):
    # stop 37's audit: the 4 best stations alone missed the isotropic peak (rho_1 =
    # 1/sqrt(3)) between two stations of a lower local maximum: 0.5314 at (-0.3, 1.1)
    from fault_tolerance.manifolds.best import refined_bests

    arm = ft.load("planar3r", task="planar-position")
    sm = ft.self_motion(arm, list(x), limits="none")
    (_, best), = refined_bests(arm, [sm])
    want = _unit_planar3r_best_by_brute_force(np.array(x))
    # the grid's best is a lower bound (the peak is a kink between grid points), the
    # bound (9) an upper one; here the peak reaches the bound
    assert want - 1e-9 <= best.value <= np.sqrt(1 / 3) + 1e-12
    assert want > 0.577


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(-9.0, 0.0))
def test_closure_tolerance_is_the_margin_over_the_corrector_accuracy(seed, log_sigma):
    """CLOSURE_TOL where sigma_min(J) >= 1e-3; CLOSURE_MARGIN * CORRECTOR_TOL / sigma_min
    below (J with the singular values 1, ..., 10^log_sigma), the batch's members apart."""
    from fault_tolerance.manifolds.continuation import (
        CLOSURE_MARGIN,
        CLOSURE_TOL,
        CORRECTOR_TOL,
        closure_tolerances,
    )

    rng = np.random.default_rng(seed)
    sig = np.array([1.0, 0.7, 0.5, 0.3, 0.2, 10.0**log_sigma])
    U = np.linalg.qr(rng.normal(size=(6, 6)))[0]
    V = np.linalg.qr(rng.normal(size=(7, 7)))[0]
    J = np.stack([U @ np.diag(sig) @ V[:6], U @ np.diag(sig[:5].tolist() + [0.1]) @ V[:6]])
    got = closure_tolerances(J)
    want = max(CLOSURE_TOL, CLOSURE_MARGIN * CORRECTOR_TOL / sig[-1])
    assert got[0] == pytest.approx(want, rel=1e-6)
    assert got[1] == CLOSURE_TOL  # a well-conditioned start beside it keeps the default


#: An iiwa14 configuration with the elbow nearly straight (4.1e-5 rad): sigma_min(J) ~3e-6
#: on every component of its pose. Its 8 components each turn joints 3 and 5 once round
#: (length 2 pi sqrt 2); with the fixed closure tolerance of 1e-8 (below the corrector's
#: joint-space accuracy there) two never closed and two went round 2 and 8 times.
_STRAIGHT_IIWA = [-2.78304185856004, -1.0723955552804378, 2.359684511865325,
                  4.141609272378943e-05, 1.6774751504928016, -0.10176507000541846,
                  1.6323256466413332]


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_near_singular_target_closes_its_components_once_round(kernel):
    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    iiwa = ft.load(str(DATA / "iiwa14-dh.csv"))
    q = np.array(_STRAIGHT_IIWA)
    with compiled.use_kernel(kernel):
        sm = self_motion(iiwa, task_coordinates(iiwa, q[None])[0])
    assert len(sm.components) == 8
    for c in sm.components:
        assert c.closed and c.arc[-1] == pytest.approx(2 * np.pi * np.sqrt(2), rel=1e-4)
        assert len(c.critical) == 8
    # the elbow's two signs (+-4.1e-5) are different components, found 4 and 4
    assert sorted(np.sign(c.points[0, 3]) for c in sm.components) == [-1] * 4 + [1] * 4
    periodic = np.ones(iiwa.n, dtype=bool)
    assert min(np.linalg.norm(difference(c.points, q, periodic), axis=1).min()
               for c in sm.components) < 0.25


def test_tied_refined_maxima_of_a_component_give_the_smallest_configuration():
    """Two refined picks of one component with equal values (a symmetric arm's component
    holds several): the smaller configuration (wrapped, lexicographic) whichever pick came
    first, so that the choice does not depend on where the trace put its stations."""
    from types import SimpleNamespace

    from fault_tolerance.manifolds.best import TIE, _choose

    arm = ft.load(str(DATA / "planar3r.csv"), task="planar-position")
    qa, qb = np.array([0.4, 0.9, -0.3]), np.array([0.4 - 2 * np.pi, 0.2, 1.0])  # qb wraps to
    comp = SimpleNamespace(worst=np.zeros((3, 1)), points=np.zeros((3, 3)))  # (0.4, 0.2, 1)
    for order in ((qa, qb), (qb, qa)):
        best_q = np.array(order)
        got = _choose(arm, [comp], np.array([0, 0]), [0, 2], np.array([0.5, 0.5 - TIE / 2]),
                      best_q, 1, [None], np.ones(3, dtype=bool))[0]
        assert np.allclose(got.q, qb) and got.value in (0.5, 0.5 - TIE / 2)
    # a pick better by more than TIE wins whatever its configuration
    got = _choose(arm, [comp], np.array([0, 0]), [0, 2], np.array([0.5, 0.5 - 1e-9]),
                  np.array([qa, qb]), 1, [None], np.ones(3, dtype=bool))[0]
    assert np.allclose(got.q, qa) and got.value == 0.5


@pytest.mark.slow
@pytest.mark.parametrize("source, task", [
    (str(DATA / "planar3r.csv"), "planar-position"), ("table2-7r", "spatial")])
def test_traced_curves_are_the_self_motions_stations(load_robot, source, task):
    from fault_tolerance.manifolds.engine import self_motions, traced_curves
    from fault_tolerance.manifolds.torus import wrap

    mech = load_robot(source, task=task) if task != "spatial" else load_robot(source)
    qs = np.random.default_rng(5).uniform(-2, 2, size=(3, mech.n))
    far = task_coordinates(mech, qs[:1]) * 0 + 100.0  # out of reach: no curves
    targets = np.vstack([task_coordinates(mech, qs), far])
    sms = self_motions(mech, targets, limits="none", seeds=16, unreachable="empty")
    curves = traced_curves(mech, targets, seeds=16)
    assert [len(cs) for cs in curves] == [len(sm.components) for sm in sms]
    assert min(len(cs) for cs in curves[:3]) >= 1 and curves[3] == []
    periodic = sms[0].periodic
    for cs, sm in zip(curves, sms):
        for cv, comp in zip(cs, sm.components):
            np.testing.assert_array_equal(wrap(cv.points, periodic), comp.points)
            np.testing.assert_array_equal(cv.arc, comp.arc)
    first = traced_curves(mech, targets, seeds=16, rounds=False)
    for cs, few in zip(curves[:3], first):  # without rounds: the first curves, no others
        assert 1 <= len(few) <= len(cs)
        for cv, f in zip(cs, few):
            np.testing.assert_array_equal(cv.points, f.points)


def test_traced_curves_refuse_a_task_not_redundant_by_one(load_robot):
    from fault_tolerance.errors import InputError
    from fault_tolerance.manifolds.engine import traced_curves

    mech = load_robot("panda", task="position")
    with pytest.raises(InputError, match="r = 4"):
        traced_curves(mech, [[0.4, 0.0, 0.5]])
