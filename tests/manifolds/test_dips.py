"""Pairs of critical points between two stations (a joint that turns back twice in a step).

The oracle is the same component traced with a step of 0.02, whose stations see the pair as
two sign changes of t_j; the default trace (step 0.25) has the pair inside one segment,
where t_j keeps its sign at both stations, and finds it by the Hermite model's dip
(:mod:`fault_tolerance.manifolds.dips`).
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.batch import compiled
from fault_tolerance.manifolds import dips
from fault_tolerance.manifolds.engine import self_motion
from fault_tolerance.manifolds.stations import Stations

#: A pose of the paper's 7R arm whose first component has a shallow maximum and minimum of
#: joint 4 (index 3) 0.085 rad of arc apart, 8.9e-6 rad apart in value, inside one segment of
#: the default trace.
_POSE = [0.9721540163195078, -2.6772649943983766, -1.5157059271574131, -1.5137581212058135,
         -0.12110030830847908, -2.028303368995804]


def _pair(comp):
    return [c for c in comp.critical if c.joint == 3 and abs(c.value - 1.81257) < 1e-4]


@pytest.mark.slow
@pytest.mark.parametrize("kernel", ["auto", "numpy"])
def test_a_pair_of_critical_points_within_one_step_is_found(kernel, monkeypatch):
    if kernel == "auto" and not compiled.available():
        pytest.skip("numba is not installed")
    arm = ft.load("table2-7r")
    with compiled.use_kernel(kernel):
        comp = self_motion(arm, _POSE, limits="none").components[0]
        fine = self_motion(arm, _POSE, limits="none", step=0.02).components[0]
        monkeypatch.setattr(dips, "DIP_MARGIN", -np.inf)  # no segment tested
        before = self_motion(arm, _POSE, limits="none").components[0]
    got, want = _pair(comp), _pair(fine)
    assert [c.kind for c in got] == [c.kind for c in want] == ["max", "min"]
    for a, b in zip(got, want):
        assert abs(a.value - b.value) < 1e-9 and a.rho < 1e-9
        assert abs(a.arc - b.arc) < 1e-4  # chords corrected by the turn: 1.2e-5 apart
    k = int(np.searchsorted(comp.arc, got[0].arc))
    assert comp.arc[k - 1] < got[0].arc < got[1].arc < comp.arc[k]  # inside one segment
    assert len(comp.critical) == len(fine.critical) == len(before.critical) + 2
    assert _pair(before) == []


def test_the_hermite_dip_of_a_cubic():
    """Stations on q_1(s) = s^3 - 0.3 s^2 + 0.02 s (a maximum at s = 0.0423 and a minimum
    at s = 0.1577, both inside the segment [0, 0.25]), q_0 = s: the dip is predicted there;
    a monotone q_1 (s^3 + s) and a segment between two curves are not tested."""
    def station(s, cubic):
        q1 = s ** 3 - 0.3 * s ** 2 + 0.02 * s if cubic else s ** 3 + s
        dq1 = 3 * s ** 2 - 0.6 * s + 0.02 if cubic else 3 * s ** 2 + 1
        t = np.array([1.0, dq1]) / np.hypot(1.0, dq1)
        return np.array([s, q1]), t

    pts, tans = zip(*[station(0.0, True), station(0.25, True), station(0.0, False),
                      station(0.25, False)])
    st = Stations(points=np.array(pts), tangents=np.array(tans),
                  arc=np.array([0.0, 0.25, 0.0, 0.25]), offsets=np.array([0, 2, 4]))
    rows, joints, u = dips.dip_candidates(st)
    assert rows.tolist() == [0] and joints.tolist() == [1]
    # the model's slope is a quadratic with its extremum halfway between the two zeros
    assert u[0] * 0.25 == pytest.approx(0.1, abs=0.02)


#: An iiwa14 pose (DH table): its self-motion turns the arm about the shoulder-wrist line,
#: the elbow (joint 4, index 3) fixed at 0.1035 rad all along.
_IIWA_POSE = [0.5167212718232841, -0.6259611202876048, 0.3729728759601796, 1.2166078171057615,
              -0.5904252262707628, 2.4469157580782404]


@pytest.mark.slow
def test_a_joint_that_does_not_move_is_stationary_not_critical_at_rounding(run_cli):
    """The elbow's tangent component is rounding (<= 1e-10) at every station: its sign
    changes there are not critical points (they were: 32 with the default step, 145 with a
    step of 0.05, one for each change of the rounding's sign). The component says the
    joint is stationary (rho = 0 all along), and the other joints' critical points are
    those of a finer trace."""
    from tests.helpers import DATA

    iiwa = ft.load(str(DATA / "iiwa14-dh.csv"))
    coarse = self_motion(iiwa, _IIWA_POSE)
    fine = self_motion(iiwa, _IIWA_POSE, step=0.05)
    for sm in (coarse, fine):
        for comp in sm.components:
            assert comp.stationary == (3,)
            assert not [c for c in comp.critical if c.joint == 3]
            assert comp.ranges[3].width < 1e-9 and comp.rho[:, 3].max() <= 1e-10
            assert comp.to_dict(iiwa.joint_names)["stationary"] == [iiwa.joint_names[3]]
    assert sorted(len(c.critical) for c in coarse.components) == \
        sorted(len(c.critical) for c in fine.components)
    target = ",".join(repr(v) for v in _IIWA_POSE)
    code, out, err = run_cli("smm", str(DATA / "iiwa14-dh.csv"), "--target", target)
    assert code == 0, err
    assert "constant along the component: critical everywhere" in out
