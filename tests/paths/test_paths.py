"""Fault-tolerant paths (ft.plan_path, issue 24) against closed forms and exact continuation.

- The planar 3R with unit links (built-in ``planar3r``, task planar-position): a locked
  joint leaves a 2R arm whose workspace is an annulus (tests/path_oracles.py), so the event
  table of every motion (plan and baselines) has a closed form; with artificial limits the
  2R branch's closed-form joint values along the path are checked as well.
- The plan is feasible: every station reaches its target to 1e-9, consecutive stations are
  within the joint step, every configuration is inside the limits.
- The documented line (docs/path.md): the null-space gradient of the worst-case rho
  tolerates fewer events than pseudoinverse tracking, which tolerates fewer than half,
  and the plan tolerates at least 99 % (the documented counts: 183, 47 and 45 of 183).
- The planner's per-node tolerance (continuation reused backwards) equals the full
  continuation; the reduced model (buildReducedModel) equals the Jacobian without the
  locked column, and its recovery equals the event table's continuation.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.manifolds.engine import self_motions
from fault_tolerance.paths.events import follow_events
from fault_tolerance.paths.follow import Limits
from fault_tolerance.paths.nodes import sample_nodes
from fault_tolerance.paths.path import arc_path, line_path, values_path
from fault_tolerance.paths.plan import plan_path
from fault_tolerance.paths.tolerance import node_tolerance
from fault_tolerance.robot.reduced import locked_mechanism
from fault_tolerance.robot.task import task_coordinates, task_residuals, task_targets
from fault_tolerance.sampling.box import angle_difference
from tests.path_oracles import event_oracle

#: The documented line of docs/path.md (planar3r, 61 stations).
LINE = ((-1.2, 0.55), (1.75, 0.55))


@pytest.fixture(scope="module")
def planar():
    return ft.load("planar3r", task="planar-position")


def _feasible(mech, res, lower=None, upper=None):
    """Every station on its target to 1e-9, steps within max_step, inside the limits."""
    q = res.plan.q
    e, _ = task_residuals(mech, q, res.path.targets)
    assert np.abs(e).max() < 1e-9
    step = np.abs(angle_difference(q[1:], q[:-1], mech.periodic)).max()
    assert step <= res.max_step + 1e-12
    if lower is not None:
        w = (q + np.pi) % (2 * np.pi) - np.pi
        assert np.all(w >= lower - 1e-12) and np.all(w <= upper + 1e-12)


@pytest.fixture(scope="module")
def plans(planar):
    """Plans on a line, an arc and a path given as values (21 stations, coarse nodes)."""
    paths = {
        "line": line_path(planar, [1.6, 1.4], [-1.4, 1.1], 21),
        "arc": arc_path(planar, [1.8, 0.2], [0.3, 1.6], [-1.6, 0.6], 21),
        "values": values_path(planar, np.column_stack([np.linspace(-0.8, 1.2, 21),
                                                       1.8 - 0.3 * np.linspace(0, 1, 21)])),
    }
    return {name: plan_path(planar, p, spacing=0.1, seeds=24) for name, p in paths.items()}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["line", "arc", "values"])
def test_event_tables_match_the_closed_form_annuli(plans, name):
    res = plans[name]
    X = res.path.targets.positions[:, :2]
    for mo in res.motions:
        assert mo.reached == res.path.stations - 1, mo.stopped
        oracle = event_oracle(mo.q, X)
        assert np.array_equal(mo.events.tolerated, oracle), (mo.method, np.argwhere(
            mo.events.tolerated != oracle))
    # the three motions differ: the table is not trivially all true or all false
    assert 0 < res.baselines[0].events.fraction() < 1


@pytest.mark.slow
def test_event_tables_with_limits_match_the_closed_form(planar):
    limit = 2.6
    limits = np.tile([-limit, limit], (3, 1))
    res = plan_path(planar, line_path(planar, [1.6, 1.4], [-1.4, 1.1], 21), limits=limits,
                    spacing=0.1, seeds=24)
    _feasible(planar, res, -limit, limit)
    X = res.path.targets.positions[:, :2]
    reasons = set()
    for mo in res.motions:
        k = mo.reached + 1
        oracle = event_oracle(mo.q[:k], X[:k], limit)
        if k == res.path.stations:
            assert np.array_equal(mo.events.tolerated, oracle), mo.method
        reasons |= set(mo.events.reason.ravel())
    assert "limit" in reasons  # the limits decide some events
    free = plan_path(planar, res.path, limits="none", spacing=0.1, seeds=24)
    assert free.plan.events.fraction() >= res.plan.events.fraction()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["line", "arc", "values"])
def test_plans_are_feasible_and_predicted_exactly(planar, plans, name):
    res = plans[name]
    _feasible(planar, res)
    assert res.predicted == res.plan.events.tolerated.sum()
    assert res.plan.events.fraction() >= max(b.events.fraction() for b in res.baselines)
    # the planned speeds drive the tip at the path's velocity (stop 37's audit: forward
    # differences missed it by up to 28 %), and their null-space part follows the stations
    for m in (res.plan, *res.baselines):
        k = m.reached + 1
        _, _, J = planar.tip_kinematics(m.q[:k])
        assert np.abs(np.einsum("kmn,kn->km", J, m.qdot[:k]) - res.path.velocity()[:k]).max() \
            < 1e-9
        d = angle_difference(m.q[1:k], m.q[: k - 1], planar.periodic) * (res.path.stations - 1)
        mid = 0.5 * (d[:-1] + d[1:])
        assert np.abs(m.qdot[1: k - 1] - mid).max() < 0.5 * np.abs(mid).max()
        assert np.isnan(m.qdot[k:]).all()


@pytest.mark.slow
def test_documented_line_gradient_below_pseudoinverse_below_plan(planar):
    res = plan_path(planar, line_path(planar, *LINE, 61))
    plan, pinv, grad = (mo.events.fraction() for mo in res.motions)
    assert grad < pinv < 0.5
    assert plan >= 0.99
    # the figures of docs/path.md's table, from the start q0 both baselines share
    assert [int(mo.events.tolerated.sum()) for mo in res.motions] == [183, 47, 45]
    assert [round(mo.min_rho, 4) for mo in res.motions] == [0.4106, 0.0003, 0.4103]
    # the velocity-jump columns (3 significant digits, as printed): they went stale once
    jumps = [[f"{np.nanmax(mo.events.tip_jump):.3g}", f"{np.nanmax(mo.events.speed_jump):.3g}"]
             for mo in res.motions]
    assert jumps == [["16.9", "11.1"], ["5.35", "5.68e+03"], ["14.2", "23.5"]]
    np.testing.assert_allclose(res.baselines[0].q[0], [-3.116, -2.522, 2.522], atol=5e-4)
    _feasible(planar, res)
    # the gradient raises the worst-case rho (its objective), not the tolerated events
    assert np.mean(res.baselines[1].worst) > np.mean(res.baselines[0].worst) + 0.2


@pytest.mark.slow
def test_node_tolerance_equals_the_full_continuation(planar):
    path = line_path(planar, [1.7, 1.3], [-1.5, 1.0], 25)
    lim = Limits(planar.lower, planar.upper, planar.periodic)
    sms = self_motions(planar, path.values, limits="none", seeds=24)
    nodes = sample_nodes(planar, path, sms, 0.1, lim)
    T = node_tolerance(planar, path, nodes, lim)
    pick = np.random.default_rng(3).choice(len(nodes), 400, replace=False)
    node, joint = np.repeat(pick, 3), np.tile(np.arange(3), pick.size)
    exact = follow_events(planar, path, nodes.q[node], nodes.station[node], joint, lim)
    assert np.array_equal(exact.tolerated, T[node, joint])
    assert 0.1 < T.mean() < 0.9


def test_locked_mechanism_is_the_jacobian_without_the_column(planar, load_robot):
    rng = np.random.default_rng(0)
    for mech in (planar, load_robot("table2-7r")):
        for j in range(mech.n):
            q = rng.uniform(-2, 2, mech.n)
            red = locked_mechanism(mech, j, q[j])
            R, p, J = mech.tip_kinematics(q[None])
            Rr, pr, Jr = red.tip_kinematics(np.delete(q, j)[None])
            assert red.n == mech.n - 1 and red.joint_names == tuple(
                n for k, n in enumerate(mech.joint_names) if k != j)
            assert np.abs(np.delete(J, j, axis=2) - Jr).max() < 1e-12
            assert np.abs(p - pr).max() < 1e-12 and np.abs(R - Rr).max() < 1e-12


@pytest.mark.slow
def test_recovery_on_the_reduced_model_is_the_event_continuation(planar):
    path = line_path(planar, [1.6, 1.4], [-1.4, 1.1], 21)
    res = plan_path(planar, path, spacing=0.1, seeds=24, fail=("joint2", 6))
    rec = res.recovery
    ev = res.plan.events
    assert rec.finished == bool(ev.tolerated[6, 1]) and rec.reached == ev.reached[6, 1]
    lim = Limits(res.lower, res.upper, planar.periodic)
    out = follow_events(planar, path, res.plan.q[6][None], np.array([6]), np.array([1]), lim,
                        record=True)
    done = np.isfinite(rec.q).all(axis=1)
    assert np.abs(out.trajectory[0][done] - rec.q[done]).max() < 1e-9
    assert np.all(rec.q[done, 1] == res.plan.q[6, 1])  # the locked joint stays
    e, _ = task_residuals(planar, rec.q[done], path.targets.take(np.flatnonzero(done)))
    assert np.abs(e).max() < 1e-9
    # the velocity jump: dx = -j_i qdot_i, and the recovery's speeds follow the path
    _, _, J = planar.tip_kinematics(res.plan.q[6][None])
    assert np.allclose(rec.tip_jump, -J[0][:, 1] * rec.qdot_planned[1])
    assert np.allclose(J[0] @ rec.qdot_recovery, path.velocity()[6])
    assert rec.qdot_recovery[1] == 0.0


@pytest.mark.slow
def test_tradeoff_front_and_min_rho_objective(planar, plans):
    path = plans["line"].path
    tol = plans["line"]
    best = plan_path(planar, path, spacing=0.1, seeds=24, objective="min-rho")
    front = plan_path(planar, path, spacing=0.1, seeds=24, objective="tradeoff").front
    assert best.plan.min_rho >= tol.plan.min_rho - 1e-9
    assert tol.plan.events.fraction() >= best.plan.events.fraction()
    assert len(front) >= 2
    frac = [p.tolerated for p in front]
    rho = [p.min_rho for p in front]
    assert frac == sorted(frac, reverse=True) and rho == sorted(rho)
    assert frac[0] == pytest.approx(tol.plan.events.fraction())
    assert rho[-1] == pytest.approx(best.plan.min_rho, abs=1e-6)
    # stop 37's audit: held to its node plan's events, the min-rho plan ended at 0.5564,
    # under the 0.5725 of a plan weighted to joint 1 on the same nodes
    one = plan_path(planar, path, spacing=0.1, seeds=24, failure_probability=[1, 0, 0])
    assert best.plan.min_rho >= one.plan.min_rho and best.plan.min_rho > 0.576
    assert [round(p.tolerated, 3) for p in front] == [1.0, 0.683, 0.508, 0.46]


@pytest.mark.slow
def test_a_margin_tolerates_no_more_events(planar, plans):
    path = plans["line"].path
    plain = plans["line"]
    strict = plan_path(planar, path, spacing=0.1, seeds=24, margin=0.3)
    for a, b in zip(plain.motions[1:], strict.motions[1:]):  # the same baseline motions
        assert np.all(b.events.tolerated <= a.events.tolerated)
    assert "margin" in set(strict.baselines[0].events.reason.ravel())
    assert strict.plan.events.fraction() <= plain.plan.events.fraction()


@pytest.mark.slow
def test_a_given_start_is_the_plans_first_station(planar):
    q0 = np.array([1.2, 0.4, -1.9])
    path = line_path(planar, task_coordinates(planar, q0[None])[0], [-1.4, 1.1], 21)
    res = plan_path(planar, path, spacing=0.1, seeds=24, start=q0)
    assert np.abs(angle_difference(res.plan.q[0], q0, planar.periodic)).max() < 1e-9
    for b in res.baselines:
        assert np.abs(angle_difference(b.q[0], q0, planar.periodic)).max() < 1e-9
    _feasible(planar, res)


def test_line_and_arc_stations(planar, load_robot):
    arm = load_robot("table2-7r")
    p = line_path(arm, [0.5, 0, 0.5, 3.1, 0.2, 0.3], [0.4, 0.2, 0.6, -3.0, -0.1, 1.0], 11)
    again = task_targets(arm, p.values)
    assert np.abs(again.rotations - p.targets.rotations).max() < 1e-12
    # constant speed on the geodesic: every segment turns by the same angle
    turn = np.linalg.norm(p.velocity()[:-1, 3:], axis=1)
    assert np.ptp(turn) < 1e-9
    a = arc_path(planar, [1, 0], [0, 1], [-1, 0], 5)
    assert np.allclose(a.values, [[1, 0], [2 ** -0.5, 2 ** -0.5], [0, 1], [-2 ** -0.5,
                                                                           2 ** -0.5], [-1, 0]])
    mid = a.at(np.array([1]), np.array([0.5]))
    assert np.allclose(mid.positions[0, :2], 0.5 * (a.values[1] + a.values[2]))


@pytest.mark.slow
def test_spatial_plan_is_feasible_and_exact(load_robot):
    arm = load_robot("table2-7r")
    q = np.array([0.3, -0.5, 0.2, -1.2, 0.1, 0.9, 0.4])
    x0 = task_coordinates(arm, q[None])[0]
    path = line_path(arm, x0, x0 + [0, 0.06, 0, 0, 0, 0], 5)
    res = plan_path(arm, path, seeds=32, spacing=0.15)
    _feasible(arm, res)
    assert res.predicted == res.plan.events.tolerated.sum()
    assert res.plan.events.fraction() >= max(b.events.fraction() for b in res.baselines)


def test_manifolds_on_dask_workers_give_the_same_plan(planar, reuse_dask_cluster):
    # Before: the stations were traced in 1 batch in process and in 4 x workers chunks on
    # Dask, and the plans differed by ~1e-14 (q, max_tip_jump, the worst rho); now the
    # chunks are MANIFOLD_CHUNK stations on every backend and the plans are the same bits.
    path = line_path(planar, [1.6, 1.4], [-1.4, 1.1], 21)  # two chunks of stations
    local = plan_path(planar, path, spacing=0.1, seeds=24)
    remote = plan_path(planar, path, spacing=0.1, seeds=24, workers=2)
    assert local.nodes == remote.nodes
    for a, b in zip(local.motions, remote.motions, strict=True):  # the baselines too
        assert np.array_equal(a.events.tolerated, b.events.tolerated), a.method
        assert np.array_equal(a.q, b.q), a.method
        assert np.array_equal(a.qdot, b.qdot), a.method
    a, b = local.to_document(), remote.to_document()
    for doc in (a, b):
        doc.pop("timings")
    assert repr(a) == repr(b)  # the --json document, float for float


def test_an_unreachable_station_is_numbered_on_the_path_in_any_chunk(planar):
    from fault_tolerance.paths.plan import UnreachableStation, _manifold_chunk

    values = np.array([[1.0, 1.0], [1.2, 1.0], [1.4, 1.0], [3.5, 0.0], [1.6, 1.0]])
    chunks = [np.array([0, 1]), np.array([2, 3, 4])]
    assert len(_manifold_chunk(planar, values, "none", 8, 0, chunks, 0)) == 2
    with pytest.raises(UnreachableStation, match="station 3 of the path") as info:
        _manifold_chunk(planar, values, "none", 8, 0, chunks, 1)
    assert info.value.station == 3


@pytest.mark.slow
def test_a_front_point_must_raise_the_minimum_rho_by_more_than_rounding(planar):
    # stop 37's audit: "100 % at rho >= 0.4106, 99.5 % at rho >= 0.4106" (a gain of 3e-8);
    # docs/path.md: on this line there is no price, a front of one point
    path = line_path(planar, [-1.2, 0.55], [1.75, 0.55], 61)
    front = plan_path(planar, path, objective="tradeoff").front
    assert len(front) == 1 and front[0].tolerated == 1.0


def test_the_tolerance_stages_report_every_station(planar):
    """Progress per station in the tolerance and edges stages (it was once per pass, so a
    plan could go quiet for 8.5 s), each from 0 to the station count, never backwards."""
    calls = []
    path = line_path(planar, [1.6, 1.4], [-1.4, 1.1], 11)
    plan_path(planar, path, spacing=0.2, seeds=8,
              progress=lambda done, total, **info: calls.append((info.get("stage"), done,
                                                                 total, info.get("unit"))))
    for stage in ("tolerance", "edges"):
        mine = [(d, t, u) for s, d, t, u in calls if s == stage]
        done = [d for d, _, _ in mine]
        assert {(t, u) for _, t, u in mine} == {(11, "stations")}
        assert done[0] == 0 and done[-1] == 11 and len(set(done)) == 12
        assert done == sorted(done)
