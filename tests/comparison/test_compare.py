"""ft.compare: robots compared on one absolute level (fault_tolerance/comparison)."""

from __future__ import annotations

import pytest

import fault_tolerance as ft


def test_pr2_left_arm_spelling_loads_the_arm():
    from fault_tolerance.comparison import robot_of

    mech = robot_of("pr2-left-arm").load()
    assert mech.n == 7 and mech.joint_names[0] == "l_shoulder_pan_joint"
    assert mech.joint_names[-1] == "l_wrist_roll_joint"


def test_compare_without_an_orientation_is_refused_before_any_work():
    with pytest.raises(ft.InputError, match="fixed tool orientation"):
        ft.compare(["panda", "xarm7"], orientation=None, samples=100)


def _summary(name, volume, error):
    import numpy as np

    from fault_tolerance.comparison import RobotSummary

    return RobotSummary(
        name=name, robot=name, n=7, m=6, joint_names=tuple(f"j{i}" for i in range(7)),
        bound=0.378, mean=0.04, q05=0.001, median=0.03, q95=0.1, joint_fraction=0.05,
        best_post_failure=0.007, weak_joint="j3", weak_share=0.6, structural=(),
        cdf=(np.zeros(2), np.zeros(2)), region_fraction=0.2, region_error=0.1,
        reachable_cells=100, region_volume=volume, region_volume_error=error,
        region_median=0.07, best_cell=np.zeros(3), best_value=0.2, cell_values=np.zeros(1),
        seconds=1.0)


@pytest.mark.parametrize("other, error, separated", [
    (0.30, 0.05, True),    # 0.45 - 0.05 > 0.30 + 0.05
    (0.38, 0.05, False),   # 0.40 <= 0.43: the intervals overlap
    (0.41, 0.00, False),
])
def test_verdict_says_when_the_volumes_are_not_separated(other, error, separated):
    from fault_tolerance.comparison import Comparison

    cmp = Comparison(robots=(_summary("a", 0.45, 0.05), _summary("b", other, error)),
                     samples=100, seed=0, level=0.1, cell=0.2, orientation=(3.14, 0.0, 0.0),
                     cells={})
    assert cmp.best().name == "a"
    assert (cmp.runner_up() is None) is separated
    text = cmp.verdict()
    assert text.startswith("a keeps the largest volume") and "0.450 ± 0.050 m³" in text
    assert ("not separated at 0.2 m cells" in text) is not separated
    if not separated:
        assert "b (" in text


def test_no_robot_named_when_no_cell_keeps_the_level():
    from fault_tolerance.comparison import Comparison

    cmp = Comparison(robots=(_summary("a", 0.0, 0.0), _summary("b", 0.0, 0.0)),
                     samples=100, seed=0, level=0.1, cell=0.2, orientation=(3.14, 0.0, 0.0),
                     cells={})
    text = cmp.verdict()
    assert text.startswith("no robot keeps best ρ₁ ≥ 0.1 in any 0.2 m cell")
    assert "highest best ρ₁ of a cell: 0.200" in text and "a keeps" not in text


def test_a_robot_given_twice_is_refused():
    with pytest.raises(ft.InputError, match="xarm7 is given more than once"):
        ft.compare(["xarm7", "panda", "xarm7"], samples=100)


def test_the_cells_table_pads_the_joints_a_robot_lacks():
    """A 7- and an 8-joint robot in one --out table (it raised 'columns of different
    lengths'): the 7-joint robot's q_7 is NaN."""
    import types

    import numpy as np

    from fault_tolerance.cli.compare import _cells_table

    def cells(n, size):
        base = {k: np.arange(size, dtype=float) for k in ("x", "y", "z", "reachable",
                                                          "best_rho1", "sigma_min",
                                                          "manipulability")}
        return {**base, **{f"q_{j}": np.full(size, j + 1.0) for j in range(n)}}

    table = _cells_table(types.SimpleNamespace(cells={"a": cells(7, 3), "b": cells(8, 2)}))
    assert list(table["robot"]) == ["a"] * 3 + ["b"] * 2
    assert {len(v) for v in table.values()} == {5}
    np.testing.assert_array_equal(table["q_7"], [np.nan] * 3 + [8.0, 8.0])
    np.testing.assert_array_equal(table["q_0"], [1.0] * 5)


@pytest.mark.slow
def test_each_robots_maps_report_progress_under_its_name():
    """compare reported only after each robot; its maps' reports now reach the caller, the
    stage prefixed with the robot (and a time limit bounds both maps of a robot)."""
    calls = []
    cmp = ft.compare(["panda", "xarm7"], samples=2000, cell=0.4, time_limit=600,
                     progress=lambda done, total, **info: calls.append((done, total, info)))
    stages = {info.get("stage") for _, _, info in calls}
    assert "panda sampled map" in stages and "xarm7 sampled map" in stages
    assert any(s and s.startswith("xarm7 per-point map") for s in stages)
    assert calls[-1][:2] == (2, 2) and calls[-1][2].get("unit") == "robots"
    assert not cmp.timed_out


@pytest.mark.slow
def test_a_work_estimate_refusal_names_the_robot():
    with pytest.raises(ft.ProblemTooLarge, match=r"^table2-7r: a per-point map of ") as err:
        ft.compare(["table2-7r", "panda"], samples=2000, cell=0.1, max_work=1)
    assert err.value.count > 0 and err.value.parameter == "max_work"
