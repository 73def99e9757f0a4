"""Limits and targets given to the manifold engine (stop 36's audit).

A run's ends name the limit that bounds them also where the limit lies outside [-pi, pi)
(a turn away from the wrapped angle); a revolute joint limited on one side only is refused
(on its circle one side bounds nothing); ``self_motion`` takes one target; a single 4x4 pose
matrix is one target; rotations typed to 4 digits are accepted and made exact.
"""

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError
from fault_tolerance.robot.task import task_targets


@pytest.fixture(scope="module")
def planar3r():
    return ft.load("planar3r", task="planar-position")


def _limits(n, joint, lo, hi):
    arr = np.column_stack([np.full(n, -np.inf), np.full(n, np.inf)])
    arr[joint] = lo, hi
    return arr


def _ends(sm):
    return sorted((r.start_limit, r.end_limit) for c in sm.components for r in c.runs)


def test_a_run_names_the_limit_that_bounds_it_outside_minus_pi_pi(planar3r):
    """joint1 in [5, 6] is [5 - 2 pi, 6 - 2 pi] = [-1.2832, -0.2832] on the circle: the same
    runs, each from one limit to the other (it read 'lower to lower' by the straight-line
    distance between the wrapped angle and the unwrapped limit)."""
    far = ft.self_motion(planar3r, [1.5, 0.5], limits=_limits(3, 0, 5.0, 6.0))
    near = ft.self_motion(planar3r, [1.5, 0.5],
                          limits=_limits(3, 0, 5.0 - 2 * np.pi, 6.0 - 2 * np.pi))
    ends = _ends(far)
    assert ends == _ends(near)
    assert ends and all({a[1], b[1]} == {"lower", "upper"} for a, b in ends)


def test_a_revolute_joint_limited_on_one_side_is_refused(planar3r):
    with pytest.raises(InputError, match="joint2 has upper limit 2 rad but no limit on the "
                       "other side") as err:
        ft.self_motion(planar3r, [1.5, 0.5], limits=_limits(3, 1, -np.inf, 2.0))
    assert err.value.parameter == "limits"
    ok = ft.self_motion(planar3r, [1.5, 0.5], limits=_limits(3, 1, -np.pi, 2.0))
    assert ok.components


def test_self_motion_takes_one_target(planar3r):
    with pytest.raises(InputError, match="self_motion takes one target, got 2; "
                       "self_motions traces many"):
        ft.self_motion(planar3r, [[1.5, 0.5], [1.0, 0.2]])
    one = ft.self_motion(planar3r, [[1.5, 0.5]])
    np.testing.assert_array_equal(one.target, [1.5, 0.5])


def test_one_4x4_matrix_is_one_pose_target(panda):
    T = np.eye(4)
    T[:3, 3] = [0.4, 0.1, 0.5]
    T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    a = task_targets(panda, T)
    b = task_targets(panda, [0.4, 0.1, 0.5, np.pi, 0.0, 0.0])
    assert len(a) == 1
    np.testing.assert_allclose(a.rotations, b.rotations, atol=1e-12)
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-12)


def test_rotations_typed_to_four_digits_are_accepted_and_made_exact(panda):
    typed = task_targets(panda, [0.4, 0.1, 0.5, 0.7071, 0.0, 0.0, 0.7071])
    exact = task_targets(panda, [0.4, 0.1, 0.5, np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])
    np.testing.assert_allclose(typed.rotations, exact.rotations, atol=1e-12)
    c = 0.7071
    m = [c, -c, 0, 0.4, c, c, 0, 0.1, 0, 0, 1, 0.5, 0, 0, 0, 1]
    R = task_targets(panda, m).rotations[0]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)  # the nearest rotation
    h = np.sqrt(0.5)
    np.testing.assert_allclose(R, [[h, -h, 0], [h, h, 0], [0, 0, 1]], atol=1e-12)
    with pytest.raises(InputError, match="unit norm"):
        task_targets(panda, [0.4, 0.1, 0.5, 0.7, 0.0, 0.0, 0.7])
    with pytest.raises(InputError, match="orthonormal to 0.001"):
        task_targets(panda, [0.7, -0.7, 0, 0.4, 0.7, 0.7, 0, 0.1, 0, 0, 1, 0.5, 0, 0, 0, 1])
