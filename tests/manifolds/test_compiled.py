"""The compiled manifold engine (batch/numba_task, numba_trace, numba_curve) against numpy.

The numpy engine is the reference: the compiled residual and Jacobian agree to rounding
for every task space, the corrector and the IK converge to the same points (to the
corrector's tolerance), and traced curves have the same stations (count, closure, reason)
at the same places to ~1e-8 (both stop Newton at a residual of 1e-12, from iterates that
differ by rounding).
"""

from __future__ import annotations

import numpy as np
import pytest

from fault_tolerance.batch import compiled
from fault_tolerance.manifolds import continuation, ik
from fault_tolerance.manifolds.engine import self_motions
from fault_tolerance.robot.task import task_coordinates, task_residuals, task_targets

pytestmark = [pytest.mark.skipif(not compiled.available(), reason="numba is not installed"),
              pytest.mark.slow]


def _both(fn):
    """(numpy result, compiled result) of ``fn()``."""
    with compiled.use_kernel("numpy"):
        want = fn()
    with compiled.use_kernel("numba"):
        got = fn()
    return want, got


@pytest.mark.parametrize("task", ["spatial", "position", "orientation"])
def test_compiled_residual_is_the_numpy_residual(panda, task):
    mech = panda.with_task(task)
    rng = np.random.default_rng(1)
    Q = rng.uniform(-np.pi, np.pi, size=(300, 7))
    X = task_coordinates(mech, rng.uniform(-np.pi, np.pi, size=(300, 7)))
    tg = task_targets(mech, X)
    (e0, J0), (e1, J1) = _both(lambda: task_residuals(mech, Q, tg))
    np.testing.assert_allclose(e1, e0, atol=1e-12, rtol=0)
    np.testing.assert_allclose(J1, J0, atol=1e-12, rtol=0)
    # near pi the log's axis comes from the symmetric part: the targets rotated by ~pi
    near = task_targets(mech, task_coordinates(mech, Q) + np.r_[[0.0] * (X.shape[1] - 3),
                                                                [np.pi - 1e-3, 0.0, 0.0]])
    (e0, _), (e1, _) = _both(lambda: task_residuals(mech, Q, near))
    np.testing.assert_allclose(e1, e0, atol=1e-10, rtol=0)


def test_compiled_planar_residual():
    import fault_tolerance as ft

    mech = ft.load("planar4r", task="planar")  # the planar task needs a planar arm
    rng = np.random.default_rng(2)
    Q = rng.uniform(-np.pi, np.pi, size=(200, mech.n))
    tg = task_targets(mech, task_coordinates(mech, rng.uniform(-3, 3, size=(200, mech.n))))
    (e0, J0), (e1, J1) = _both(lambda: task_residuals(mech, Q, tg))
    np.testing.assert_allclose(e1, e0, atol=1e-12, rtol=0)
    np.testing.assert_allclose(J1, J0, atol=1e-12, rtol=0)


def test_compiled_ik_and_corrector_reach_the_same_points(panda):
    rng = np.random.default_rng(3)
    X = task_coordinates(panda, rng.uniform(panda.lower, panda.upper, size=(4, 7)))
    tg = task_targets(panda, np.repeat(X, 16, axis=0))
    seeds = rng.uniform(-np.pi, np.pi, size=(64, 7))
    a, b = _both(lambda: ik.solve_ik(panda, seeds, tg))
    np.testing.assert_array_equal(b.converged, a.converged)
    both = a.converged & b.converged
    assert both.mean() > 0.5
    np.testing.assert_allclose(b.q[both], a.q[both], atol=1e-8)
    assert (b.error[both] <= ik.IK_TOL).all()
    # the corrector from a perturbed point on the plane normal to a random direction
    q0 = a.q[both]
    normal = rng.normal(size=q0.shape)
    qp = q0 + 1e-3 * rng.normal(size=q0.shape)
    sub = tg.take(np.flatnonzero(both))
    r0, r1 = _both(lambda: continuation.correct(panda, sub, qp, normal))
    np.testing.assert_array_equal(r1[2], r0[2])
    np.testing.assert_allclose(r1[0], r0[0], atol=1e-9)
    np.testing.assert_allclose(r1[1], r0[1], atol=1e-9)
    np.testing.assert_allclose(r1[3], r0[3], rtol=1e-6, atol=1e-12)


def test_compiled_curves_have_the_numpy_stations(panda):
    """Whole manifolds of Panda pose targets: the same components, the same number of
    stations, closure and reason, the stations within 1e-8, the critical points and
    joint ranges alike."""
    rng = np.random.default_rng(4)
    X = task_coordinates(panda, rng.uniform(panda.lower, panda.upper, size=(3, 7)))
    want, got = _both(lambda: self_motions(panda, X))
    for w, g in zip(want, got):
        assert len(g.components) == len(w.components)
        for cw, cg in zip(w.components, g.components):
            assert cg.points.shape == cw.points.shape
            assert (cg.closed, cg.reason) == (cw.closed, cw.reason)
            d = (cg.points - cw.points + np.pi) % (2 * np.pi) - np.pi
            assert np.abs(d).max() < 1e-8
            np.testing.assert_allclose(cg.arc, cw.arc, atol=1e-8)
            assert len(cg.critical) == len(cw.critical)

            def order(points):  # points of two joints at one arc may swap by rounding
                return sorted(points, key=lambda c: (round(c.arc, 6), c.joint))

            for pg, pw in zip(order(cg.critical), order(cw.critical)):
                assert pg.joint == pw.joint
                assert abs(pg.value - pw.value) < 1e-8
            for rg, rw in zip(cg.ranges, cw.ranges):
                assert rg.full == rw.full
                assert abs(rg.lower - rw.lower) < 1e-8 and abs(rg.upper - rw.upper) < 1e-8


def test_ik_with_locked_joints_and_a_box_is_the_same_with_either_kernel(panda):
    # the compiled solver has no box and no locked joints: such calls must take the numpy
    # loop under either kernel (the failure-tolerant workspace's locked IK depends on it)
    rng = np.random.default_rng(4)
    X = task_coordinates(panda.with_task("position"),
                         rng.uniform(panda.lower, panda.upper, size=(8, 7)))
    mech = panda.with_task("position")
    tg = task_targets(mech, np.repeat(X, 8, axis=0))
    free = np.ones(7, bool)
    free[3] = False  # joint 4 locked at its seed value
    mid = 0.5 * (panda.lower + panda.upper)
    lo, hi = mid - 0.25 * (panda.upper - panda.lower), mid + 0.25 * (panda.upper - panda.lower)
    seeds = rng.uniform(lo, hi, size=(64, 7))  # inside the box, as the FTW's starts are
    lo[3], hi[3] = -np.inf, np.inf
    a, b = _both(lambda: ik.solve_ik(mech, seeds, tg, free=free, lower=lo, upper=hi))
    np.testing.assert_array_equal(b.converged, a.converged)
    assert b.converged.mean() > 0.1
    ok = b.converged  # the residuals compiled: rounding only, where the solves converge
    np.testing.assert_allclose(b.q[ok], a.q[ok], atol=1e-9)
    assert np.array_equal(b.q[:, 3], seeds[:, 3])
    inside = np.delete(np.arange(7), 3)
    assert (b.q[:, inside] >= lo[inside] - 1e-15).all()
    assert (b.q[:, inside] <= hi[inside] + 1e-15).all()


def test_exactly_singular_systems_take_numpys_least_squares(panda):
    # a zero normal makes the corrector's and the tangent's systems exactly singular: the
    # compiled rows (run without numba's runtime) flag them and run again with it, through
    # lstsq as numpy does; the regular rows of the same call are untouched
    rng = np.random.default_rng(5)
    q0 = rng.uniform(panda.lower, panda.upper, size=(6, 7))
    tg = task_targets(panda, task_coordinates(panda, q0))
    normal = rng.normal(size=q0.shape)
    normal[::2] = 0.0
    qp = q0 + 1e-3 * rng.normal(size=q0.shape)
    r0, r1 = _both(lambda: continuation.correct(panda, tg, qp, normal))
    for a, b in zip(r0, r1):
        np.testing.assert_allclose(b, a, atol=1e-9, rtol=1e-6)
    _, J = task_residuals(panda, q0, tg)
    ref = continuation.null_tangents(J)
    ref[1::2] = J[1::2, 0]  # in J's row space: [J; ref^T] is singular
    (t0, s0), (t1, s1) = _both(lambda: continuation.tangents(J, ref))
    assert np.isfinite(t0).all()
    np.testing.assert_allclose(t1, t0, atol=1e-9)
    np.testing.assert_array_equal(s1[::2], s0[::2])


def test_compiled_determinant_is_numpys():
    from fault_tolerance.batch.numba_events import _det

    rng = np.random.default_rng(6)
    for n in (1, 3, 7):
        for _ in range(20):
            A = rng.normal(size=(n, n))
            work = (np.empty((n, n)), np.empty(n), np.empty(n), np.empty(n))
            assert _det(A, *work) == pytest.approx(np.linalg.det(A), rel=1e-12)
    work = (np.empty((4, 4)), np.empty(4), np.empty(4), np.empty(4))
    assert abs(_det(np.ones((4, 4)), *work)) < 1e-15


def test_compiled_events_and_membership_are_numpys(panda):
    """Critical points and limit crossings located on one curve's segments, and which
    solutions lie on it, by both kernels."""
    from fault_tolerance.manifolds import events
    from fault_tolerance.manifolds.engine import _members_all, _members_compiled
    from fault_tolerance.manifolds.torus import inside_limits
    from fault_tolerance.robot.task import compiled_task

    rng = np.random.default_rng(7)
    x = task_coordinates(panda, rng.uniform(panda.lower, panda.upper, size=(1, 7)))
    sm = self_motions(panda, x)[0]
    tg = task_targets(panda, x)
    per = sm.periodic
    curve = continuation.trace(panda, tg, sm.components[0].points[:1], per)[0]
    P, T = curve.points, curve.tangents
    k, j = np.nonzero(np.sign(T[:-1]) * np.sign(T[1:]) < 0)
    assert k.size >= 4
    inside = inside_limits(P, panda.lower, panda.upper, per)
    kl, jl = np.nonzero(inside[:-1] != inside[1:])
    assert kl.size >= 1
    for kk, g in ((k, events.tangent_component(j)),
                  (kl, events.limit_distance(jl, panda.lower, panda.upper, per))):
        rows = tg.take(np.zeros(kk.size, dtype=int))
        a, b = _both(lambda kk=kk, g=g, rows=rows: events.locate(panda, rows, P[kk], P[kk + 1],
                                                                 T[kk], T[kk + 1], g))
        np.testing.assert_array_equal(b.converged, a.converged)
        assert a.converged.all()
        np.testing.assert_allclose(b.q, a.q, atol=1e-9)
        np.testing.assert_allclose(b.s, a.s, atol=1e-9)
        assert (b.value < 1e-9).all()
    # solutions: stations moved along the curve (on it), and moved off it (not on it)
    on_curve = P[5::40] + 1e-3 * T[5::40]
    on_curve = continuation.correct(panda, tg.take(np.zeros(len(on_curve), dtype=int)),
                                    on_curve, T[5::40])[0]
    off = on_curve + 1e-4 * rng.normal(size=on_curve.shape)
    Q = np.concatenate([on_curve, off, *(c.points[:1] for c in sm.components[1:])])
    with compiled.use_kernel("numpy"):
        want = _members_all(panda, tg, np.zeros(len(Q), dtype=int), Q, [curve], np.zeros(1),
                            per)[:, 0]
    with compiled.use_kernel("numba"):
        got = _members_compiled(compiled_task(panda), tg, curve, Q, per)
    np.testing.assert_array_equal(got, want)
    assert want[:len(on_curve)].all() and not want[len(on_curve):2 * len(on_curve)].any()


def _one_row_ik(task, rows, q, args):
    """The one-row compiled IK (numba_trace._ik_rows, no lanes) from seeds q: (q, err, most)."""
    from fault_tolerance.batch import numba_task, numba_trace

    q = q.copy()
    err = np.empty(len(q))
    w = numba_task.work(task, q.shape[1])
    B = len(q)
    most = numba_trace._ik_rows(task, *rows, q, *args, err, w, np.empty(w[16].shape),
                                np.arange(B), (np.full(B, 1e-2), np.zeros(B, dtype=np.int64)))
    return q, err, most


@pytest.mark.parametrize("name, task", [("table2-7r", "spatial"), ("panda", "position"),
                                        ("panda", "orientation"), ("planar4r", "planar"),
                                        ("planar4r", "planar-position")])
def test_ik_on_the_lanes_is_the_one_row_iteration(name, task):
    # numba_ik.ik_lanes: 700 rows (refilled lanes, then the last ones compacted) against
    # the same iteration one row at a time: the same rows converge, to the same points;
    # ik_batch, whose last few rows continue one at a time, the same again
    import fault_tolerance as ft
    from fault_tolerance.batch import numba_ik, numba_trace
    from fault_tolerance.robot.task import compiled_task, target_rows

    mech = ft.load(name, task=task)
    rng = np.random.default_rng(7)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    X = task_coordinates(mech, rng.uniform(lo, hi, size=(700, mech.n)))
    seeds = rng.uniform(-np.pi, np.pi, size=(700, mech.n))
    with compiled.use_kernel("numba"):
        ctask = compiled_task(mech)
    rows = target_rows(task_targets(mech, X), 700)
    args = (ik.IK_TOL, ik.IK_ITERATIONS, ik._NEWTON_ZONE, (ik.IK_STALL, ik.IK_STALL_FLOOR))
    q1, e1, most1 = _one_row_ik(ctask, rows, seeds, args)
    q2, e2 = seeds.copy(), np.empty(700)
    rest = np.zeros(700, dtype=np.int64)
    start = (np.full(700, 1e-2), np.zeros(700, dtype=np.int64))
    most2 = numba_ik.ik_lanes(ctask, *rows, q2, *args, e2, rest, start, 0)  # all on lanes
    assert not rest.any()
    q3, e3 = seeds.copy(), np.empty(700)
    most3 = numba_trace.ik_batch(ctask, *rows, q3, *args, e3, 16)
    c1, c2, c3 = e1 <= ik.IK_TOL, e2 <= ik.IK_TOL, e3 <= ik.IK_TOL
    np.testing.assert_array_equal(c2, c1)
    np.testing.assert_array_equal(c3, c1)
    assert c1.mean() > 0.3 and abs(most2 - most1) <= 2 and abs(most3 - most1) <= 2
    for qx in (q2, q3):
        np.testing.assert_allclose(qx[c1], q1[c1], atol=1e-6)  # apart only along the
        e, _ = task_residuals(mech, qx[c1], task_targets(mech, X[c1]))  # manifold
        assert np.abs(e).max() <= 1e-12


def test_the_last_rows_on_the_lanes_continue_one_row_at_a_time_from_their_state():
    # ik_lanes with tail 3: the rows still running when 3 lanes are left are handed over
    # (marked 2, q their point, start their damping and iterations), and the one-row loop
    # finishes them as if they had stayed on the lanes
    import fault_tolerance as ft
    from fault_tolerance.batch import numba_ik, numba_task, numba_trace
    from fault_tolerance.robot.task import compiled_task, target_rows

    mech = ft.load("table2-7r")
    rng = np.random.default_rng(11)
    X = task_coordinates(mech, rng.uniform(-2, 2, size=(40, 7)))
    seeds = rng.uniform(-np.pi, np.pi, size=(40, 7))
    with compiled.use_kernel("numba"):
        ctask = compiled_task(mech)
    rows = target_rows(task_targets(mech, X), 40)
    args = (ik.IK_TOL, ik.IK_ITERATIONS, ik._NEWTON_ZONE, (ik.IK_STALL, ik.IK_STALL_FLOOR))
    q, err, rest = seeds.copy(), np.full(40, np.nan), np.zeros(40, dtype=np.int64)
    start = (np.full(40, 1e-2), np.zeros(40, dtype=np.int64))
    numba_ik.ik_lanes(ctask, *rows, q, *args, err, rest, start, 3)
    handed = np.flatnonzero(rest == 2)
    assert 1 <= handed.size <= 3 and np.isnan(err[handed]).all()  # not finished on lanes
    assert (start[1][handed] > 0).all() and (q[handed] != seeds[handed]).any()
    w = numba_task.work(ctask, 7)
    numba_trace._ik_rows(ctask, *rows, q, *args, err, w, np.empty(w[16].shape), handed,
                         start)
    q1, e1, _ = _one_row_ik(ctask, rows, seeds, args)
    np.testing.assert_array_equal(err <= ik.IK_TOL, e1 <= ik.IK_TOL)
    c = e1 <= ik.IK_TOL
    np.testing.assert_allclose(q[c], q1[c], atol=1e-6)


def test_a_singular_system_on_the_lanes_is_solved_again_one_row_at_a_time():
    # a planar 3R of zero-length links: J = 0, so a Newton step's J J^T + 1e-14 tr I is 0
    # and its Cholesky factorization breaks down; ik_batch then runs the row's one-row
    # iteration (least squares), which damps out at its seed
    from fault_tolerance.batch import numba_ik, numba_trace

    plan = (np.zeros((4, 3)), np.zeros((3, 3, 3)), np.zeros(3, dtype=np.bool_),
            np.full(3, 2, dtype=np.int64), np.ones(3), np.tile([0.0, 0.0, 1.0], (3, 1)),
            np.ones(3, dtype=np.bool_), np.arange(3, dtype=np.int64), 3)
    task = (plan, np.eye(3), 4, np.array([0, 1], dtype=np.int64))
    tp = np.array([[5e-5, 0.0, 0.0], [0.0, 0.0, 0.0]])  # in the Newton zone; the origin
    tR, ta = np.tile(np.eye(3), (2, 1, 1)), np.zeros(2)
    seeds = np.array([[0.3, 0.4, -0.2], [0.1, 0.2, 0.3]])
    args = (ik.IK_TOL, ik.IK_ITERATIONS, ik._NEWTON_ZONE, (ik.IK_STALL, ik.IK_STALL_FLOOR))
    q, err, rest = seeds.copy(), np.empty(2), np.zeros(2, dtype=np.int64)
    start = (np.full(2, 0.5), np.full(2, 9))
    numba_ik.ik_lanes(task, tp, tR, ta, q, *args, err, rest, start, 0)
    assert rest.tolist() == [1, 0] and err[1] == 0.0  # the origin: reached at the seed
    assert start[0][0] == 1e-2 and start[1][0] == 0  # again from its seed
    np.testing.assert_array_equal(q, seeds)  # a row to redo keeps its seed
    q, err = seeds.copy(), np.empty(2)
    most = numba_trace.ik_batch(task, tp, tR, ta, q, *args, err, 0)
    assert most == 17  # rejected steps until lam = 1e-2 4^17 >= 1e8
    np.testing.assert_array_equal(q, seeds)
    assert err[0] == pytest.approx(5e-5, rel=1e-12)
