"""A singular configuration's error suggests a regular one to try, checked against analyze."""

from __future__ import annotations

import re

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import SingularConfigurationError
from fault_tolerance.robot.evaluate import nearby_regular_configuration


@pytest.fixture(scope="module")
def xarm7():
    """The xArm7 without meshes: straight up at its reference q = 0, a singular configuration.

    (Its nominal configuration q0 is the nearest regular one, robot/nominal.py.)
    """
    mech = ft.load("xarm7", geometry=False)
    return mech.with_nominal(mech.q_reference)


def test_singular_error_names_a_configuration_that_analyze_accepts(xarm7):
    assert np.array_equal(xarm7.q0, np.zeros(7))
    with pytest.raises(SingularConfigurationError) as e:
        ft.analyze_mechanism(xarm7)
    message = str(e.value)
    m = re.search(r"e\.g\. q=(\S+) \(each joint within ([\d.]+) of this one; worst-case rho "
                  r"for one failure ([\d.]+) there\)", message)
    assert m, message
    q = np.array([float(v) for v in m.group(1).split(",")])
    assert q.shape == (7,) and np.all(np.abs(q - xarm7.q0) <= float(m.group(2)) + 1e-12)
    assert np.all(q >= xarm7.lower) and np.all(q <= xarm7.upper)
    rep = ft.analyze_mechanism(xarm7, q)  # the suggestion, typed back, is not singular
    assert rep.level(1).worst == pytest.approx(float(m.group(3)), rel=2e-3)
    # and it is what the search of the suggestion reports, deterministically
    again = nearby_regular_configuration(xarm7, xarm7.q0)
    np.testing.assert_array_equal(again[0], q)


def test_cli_singular_error_is_one_line_with_the_flag(run_cli):
    code, out, err = run_cli("analyze", "xarm7", "--q", "0,0,0,0,0,0,0")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert "e.g. --q " in err and "q=" not in err


def test_no_suggestion_when_every_configuration_is_singular(tmp_path):
    # seven axes through one point, tip at that point: the tip cannot translate (rank 3)
    path = tmp_path / "spherical7.csv"
    rows = "\n".join(f"{a},0,0,0" for a in (0.7, 1.1, 0.4, 1.3, 0.9, 0.5, 1.2))
    path.write_text("alpha,a,theta,d\n" + rows + "\n")
    mech = ft.load(str(path))
    assert nearby_regular_configuration(mech, mech.q0) is None
    with pytest.raises(SingularConfigurationError) as e:
        ft.analyze_mechanism(mech)
    assert "try another configuration q=..." in str(e.value)
