"""The command line as a new user meets it: --version, "did you mean", honest text.

The version line, the closest spelling for a misspelled robot, subcommand, option, choice,
frame or joint, angles reported as the equivalent of least magnitude, the map's header
naming the tip and the joints, and a correlation over a constant series said in words.
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import did_you_mean
from fault_tolerance.sampling.box import canonical_angles


def test_version(run_cli):
    code, out, err = run_cli("--version")
    assert code == 0 and err == ""
    assert out == f"fault-tolerance {ft.__version__}\n"


@pytest.mark.parametrize("argv, hint", [
    (("analyze", "pand"), "did you mean 'panda'?"),
    (("analyse", "panda"), "did you mean 'analyze'?"),
    (("analyze", "panda", "--failurs", "1"), "did you mean '--failures'?"),
    (("analyze", "panda", "--task", "spatail"), "did you mean 'spatial'?"),
    (("analyze", "panda", "--tip", "panda_hand_tpc"), "did you mean 'panda_hand_tcp'?"),
    (("analyze", "panda", "--joints", "panda_joint1,panda_jiont2"),
     "did you mean 'panda_joint2'?"),
    (("analyze", "panda", "--exclude-failures", "panda_jont4"), "did you mean 'panda_joint4'?"),
])
def test_misspellings_get_the_closest_name(run_cli, argv, hint):
    code, out, err = run_cli(*argv)
    assert code == 2 and out == "" and err.count("\n") == 1
    assert hint in err, err


def test_no_hint_for_a_name_unlike_any():
    assert did_you_mean("zzzz", ["panda", "xarm7"]) == ""
    assert did_you_mean("PANDA", ["panda"]) == "; did you mean 'panda'?"


def test_angles_are_reported_as_the_equivalent_of_least_magnitude():
    types = ("revolute",) * 4 + ("prismatic", "continuous")
    lower = np.array([-2 * np.pi, -np.pi, 0.0, -2 * np.pi, -1.0, -np.inf])
    upper = np.array([2 * np.pi, np.pi, 2 * np.pi, 2 * np.pi, 10.0, np.inf])
    q = np.array([4.893, 3.0, 5.0, -6.0, 7.0, 9.0])
    out = canonical_angles(q, types, lower, upper)
    np.testing.assert_allclose(out, [4.893 - 2 * np.pi, 3.0, 5.0, -6.0 + 2 * np.pi, 7.0,
                                     9.0 - 2 * np.pi])
    assert out[0] == pytest.approx(-1.390, abs=1e-3)  # the example
    # only equivalents inside the limits: joint 3 (limits [0, 2 pi]) keeps 5.0
    # an angle given outside its limits comes back inside when an equivalent is there (the
    # per-point map's traced joint 6 of the Panda, limits [-0.0175, 3.7525]: -2.576 is 3.707)
    panda = [(-0.0175, 3.7525), (-np.pi, 0.5)]
    back = canonical_angles([-2.576, 4.0], ["revolute"] * 2, *np.array(panda).T)
    np.testing.assert_allclose(back, [-2.576 + 2 * np.pi, 4.0 - 2 * np.pi])
    assert canonical_angles([9.0], ["revolute"], [0.0], [1.0])[0] == 9.0  # none inside: kept


@pytest.mark.slow
def test_search_reports_canonical_angles(load_robot):
    ur5 = load_robot("ur5", task="position")  # limits +-2 pi on five joints
    res = ft.search(ur5, starts=2, screen=256, seed=3, robust_radius=0)
    wide = np.isclose(ur5.upper - ur5.lower, 4 * np.pi)
    assert np.all(np.abs(res.q[wide]) <= np.pi + 1e-12)
    np.testing.assert_array_equal(ur5.canonical(res.q), res.q)


def test_map_header_names_tip_and_joints_and_constant_correlations(run_cli, tmp_path):
    # three parallel revolute axes and a slider along them: position task, the slider alone
    # moves the tip along z, so its failure has rho = 0 everywhere: worst rho1 is constant
    path = tmp_path / "slider.csv"
    path.write_text("alpha,a,theta,d,type,lower,upper\n" + "0,0.5,0,0,R,-3,3\n" * 3
                    + "0,0,0,0,P,-0.5,0.5\n")
    code, out, err = run_cli("map", str(path), "--task", "position", "--samples", "256",
                             "--no-progress")
    assert code == 0, err
    assert "tip frame tip; analyzed joints (4): joint1, joint2, joint3, joint4" in out
    assert "corr(worst ρ₁, σ_min) = undefined: ρ₁ constant" in out and "nan" not in out
