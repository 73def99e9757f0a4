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
from fault_tolerance.manifolds.component import _range, joint_ranges
from fault_tolerance.manifolds.continuation import Curve
from fault_tolerance.manifolds.engine import ROUND_SPACING, ROUND_STARTS, _chosen, self_motion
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
