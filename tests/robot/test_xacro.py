"""Xacro robot descriptions without ROS: ``$(find pkg)`` answered by the package directories.

Oracle: tests/data/xacro/iiwa_description/urdf/iiwa14.urdf.xacro (an include through
``$(find iiwa_description)``, a macro per link, a property) describes the robot of
tests/data/iiwa14.urdf; both load to the same Jacobians and inertias.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import InputError, ModelError
from tests.helpers import DATA

PKGS = DATA / "xacro"
XACRO = PKGS / "iiwa_description" / "urdf" / "iiwa14.urdf.xacro"


def test_xacro_is_the_urdf(load_robot):
    pytest.importorskip("xacro")
    a = ft.load(XACRO, package_dirs=[str(PKGS)], geometry=False)
    b = load_robot(str(DATA / "iiwa14.urdf"))
    assert a.joint_names == b.joint_names and a.tip_frame == "tool0"
    qs = np.random.default_rng(0).uniform(b.lower, b.upper, (10, 7))
    np.testing.assert_array_equal(a.jacobians(qs), b.jacobians(qs))
    np.testing.assert_allclose(a.mass_matrix(qs[0]), b.mass_matrix(qs[0]), atol=1e-15)
    np.testing.assert_array_equal(a.q0, b.q0)


def test_a_package_dir_named_as_the_package_works_too():
    pytest.importorskip("xacro")
    mech = ft.load(XACRO, package_dirs=[str(PKGS / "iiwa_description")], geometry=False)
    assert mech.n == 7


def test_missing_package_names_the_directories(run_cli, tmp_path):
    pytest.importorskip("xacro")
    with pytest.raises(InputError, match=r"\$\(find iiwa_description\): no package directory"):
        ft.load(XACRO, package_dirs=[str(tmp_path)], geometry=False)
    code, out, err = run_cli("analyze", str(XACRO), "--package-dir", str(tmp_path))
    assert code == 2 and "add its parent directory to --package-dir" in err


def test_broken_xacro_is_a_model_error(tmp_path):
    pytest.importorskip("xacro")
    bad = tmp_path / "bad.xacro"
    bad.write_text('<robot xmlns:xacro="http://www.ros.org/wiki/xacro">'
                   '<xacro:nope/></robot>')
    with pytest.raises(ModelError, match="xacro cannot expand"):
        ft.load(bad, geometry=False)


def test_without_the_xacro_package_the_cli_names_the_extra(run_cli, monkeypatch):
    monkeypatch.setitem(sys.modules, "xacro", None)
    code, out, err = run_cli("analyze", str(XACRO), "--package-dir", str(PKGS))
    assert code == 2 and "pip install 'fault-tolerance[xacro]'" in err
    # and the library says it too, as a ModelError (stop 37's audit: a bare
    # ModuleNotFoundError)
    with pytest.raises(ModelError, match=r"needs the xacro package: pip install "
                       r"'fault-tolerance\[xacro\]'"):
        ft.load(XACRO, package_dirs=[str(PKGS)], geometry=False)
