"""``ft.plan_path`` refuses a malformed fail, front_levels or gradient_gain before any work."""

from __future__ import annotations

import math

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.paths.path import line_path
from fault_tolerance.paths.plan import _fail_event


@pytest.fixture(scope="module")
def planar():
    return ft.load("planar3r", task="planar-position")


@pytest.fixture(scope="module")
def path(planar):
    return line_path(planar, [-1.2, 0.55], [1.75, 0.55], 11)


@pytest.mark.parametrize("fail", [(0, "a"), (0, math.nan), (0, 2.5), "zz", "z", (0, 11),
                                  (0, -1), (3, 1), (1.5, 1), (True, 1), (0,), 7, (0, None)])
def test_a_malformed_fail_is_refused(planar, path, fail):
    # (0, "a") and (0, nan) leaked ValueError, (0, 2.5) ran at station 2, and "zz" was
    # unpacked into the joint 'z'
    with pytest.raises(ft.InputError, match=r"^fail must be \(joint, station\) with a "
                       r"whole-number station in 0\.\.10 ") as e:
        ft.plan_path(planar, path, fail=fail)
    assert e.value.parameter == "fail"


def test_a_valid_fail_is_the_same_event(planar, path):
    assert _fail_event(planar, path, ("joint2", 6)) == (1, 6)
    assert _fail_event(planar, path, (1, 6)) == (1, 6)
    assert _fail_event(planar, path, [2, 10.0]) == (2, 10)
    with pytest.raises(ft.JointNotFound):
        ft.plan_path(planar, path, fail=("nope", 1))


@pytest.mark.parametrize("kw, match", [
    (dict(objective="tradeoff", front_levels=0), "front_levels must be a whole number >= 1"),
    (dict(objective="tradeoff", front_levels=-3), "front_levels must be a whole number >= 1"),
    (dict(front_levels=2.5), "front_levels must be a whole number >= 1"),
    (dict(gradient_gain=math.nan), "gradient_gain must be a finite number > 0"),
    (dict(gradient_gain=math.inf), "gradient_gain must be a finite number > 0"),
    (dict(gradient_gain=0.0), "gradient_gain must be a finite number > 0"),
    (dict(gradient_gain=-1), "gradient_gain must be a finite number > 0"),
    (dict(gradient_gain="1"), "gradient_gain must be a finite number > 0"),
])
def test_bad_front_levels_and_gradient_gain_are_refused(planar, path, kw, match):
    with pytest.raises(ft.InputError, match=match) as e:
        ft.plan_path(planar, path, **kw)
    assert e.value.parameter == next(iter(k for k in kw if k != "objective"))


@pytest.mark.parametrize("make", [
    lambda m, k: line_path(m, [-1.2, 0.55], [1.75, 0.55], k),
    lambda m, k: ft.arc_path(m, [-1.0, 0.0], [0.0, 1.0], [1.0, 0.0], k),
])
def test_too_many_stations_are_refused_before_memory_is_taken(planar, make):
    # 10^9 stations raised a raw MemoryError (7.45 GiB), 10^7 took 7 s and 2.2 GB
    with pytest.raises(ft.ProblemTooLarge, match=r"^stations = 1,000,000,000 is more than "
                       r"the 1,000,000 a path supports .*; use stations <= 1,000,000$") as e:
        make(planar, 10**9)
    assert e.value.parameter == "stations" and e.value.limit == 1_000_000
    assert make(planar, 3).stations == 3


@pytest.mark.parametrize("make", [
    lambda m, a: line_path(m, a, [1.0, 1.0], 5),
    lambda m, a: line_path(m, [1.0, 1.0], a, 5),
    lambda m, a: ft.arc_path(m, a, [0.0, 1.0], [1.0, 0.0], 5),
])
def test_a_string_end_gets_the_target_parsers_error(planar, make):
    # float('1,2') leaked a raw ValueError; self_motion's parser says what is wrong
    with pytest.raises(ft.InputError, match=r"^a target must be numbers, got '1,2'$") as e:
        make(planar, "1,2")
    assert e.value.parameter == "target"
    assert line_path(planar, (1.0, 0.5), [1, 1], 3).values.tolist() == [
        [1.0, 0.5], [1.0, 0.75], [1.0, 1.0]]


@pytest.mark.slow  # plans the manifolds of the first station (~1 s)
@pytest.mark.parametrize(("start", "distance"), [([10.0, 10.0, 10.0], 1.49),
                                                 ([3.0, 0.1, 0.1], 1.84)])
def test_a_start_newton_cannot_bring_to_the_path_says_so(planar, path, start, distance):
    # the message said the start was "0 from the nearest configuration that does": the
    # gap was measured to Newton's unconverged iterate
    tip = planar.tip_positions(np.array([start]))[0, :2]
    assert np.linalg.norm(tip - [-1.2, 0.55]) == pytest.approx(distance, abs=0.005)
    with pytest.raises(ft.InputError, match=r"^the start configuration does not reach the "
                       r"first station: Newton from it did not converge to station 0 \(the "
                       rf"tip is {distance} m from it\); give a configuration within 0\.001 ") as e:
        ft.plan_path(planar, path, start=start, seeds=8)
    assert e.value.parameter == "start" and "is 0 from" not in str(e.value)


def test_too_many_manifold_samples_is_problem_too_large(planar, path, monkeypatch):
    # it was a plain InputError, unlike every other "too large" refusal
    from fault_tolerance.paths import plan

    monkeypatch.setattr(plan, "MAX_NODES", 50)
    with pytest.raises(ft.ProblemTooLarge, match=r"manifold samples; the most is 50: give a "
                       r"spacing of at least") as e:
        ft.plan_path(planar, path, spacing=0.1, seeds=24)
    assert e.value.limit == 50 and e.value.count > 50 and e.value.parameter == "spacing"


@pytest.mark.slow  # traces the first chunks of 41 stations' manifolds
def test_a_time_limit_stops_the_plan_inside_a_stage(planar):
    """The time limit is checked at every progress tick, not only when a stage ends: the
    manifolds stage of 41 stations (3 chunks) stops at the first tick past the limit."""
    import time

    from fault_tolerance.paths.plan import PlanTimeout

    ticks = []

    def slow(done, total, **info):
        ticks.append((info.get("stage"), done, total))
        time.sleep(0.4)  # the first tick alone passes the limit

    long = line_path(planar, [-1.2, 0.55], [1.75, 0.55], 41)
    with pytest.raises(PlanTimeout, match="time limit of 0.2 s in the manifolds stage") as e:
        ft.plan_path(planar, long, time_limit=0.2, progress=slow)
    assert e.value.stage == "manifolds"
    assert ticks and all(stage == "manifolds" for stage, _, _ in ticks)
    assert ticks[-1][1] < ticks[-1][2]  # stopped before the stage's last chunk
