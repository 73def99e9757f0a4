"""``ft.plan_path`` refuses a malformed fail, front_levels or gradient_gain before any work."""

from __future__ import annotations

import math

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
