"""The package installs anywhere: a wheel in a fresh venv loads every built-in robot.

The wheel is built from a copy of the sources (pip's own build isolation, so the build
backend comes from the configured index); the throwaway venv gets the package only from
that wheel and sees the dependencies of the running interpreter through a ``.pth`` file,
so nothing is downloaded but the build backend.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

import fault_tolerance as ft
from fault_tolerance.robot.loaders import builtin_robots
from fault_tolerance.robot.loaders.builtin import PACKAGE_ROBOTS
from tests.helpers import ROOT

# One wheel and one venv for the module, also under pytest-xdist (make test: --dist loadgroup).
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("install")]


def _run(cmd, cwd, env=None, timeout=600):
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout, check=False)
    assert proc.returncode == 0, f"{cmd} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """(venv python, venv bin dir, wheel path, a clean environment) for the installed wheel."""
    tmp = tmp_path_factory.mktemp("install")
    src = tmp / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, src / name)
    shutil.copytree(ROOT / "fault_tolerance", src / "fault_tolerance",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    dist = tmp / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
         cwd=tmp)
    (wheel,) = dist.glob("fault_tolerance-*.whl")
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp)
    python = venv / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps",
          "--no-index", str(wheel)], cwd=tmp)
    site = Path(_run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                     cwd=tmp).stdout.strip())
    deps = sysconfig.get_path("purelib")  # numpy, pinocchio, ... of the running interpreter
    (site / "zz_test_dependencies.pth").write_text(f"import site; site.addsitedir({deps!r})\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["PYTHONNOUSERSITE"] = "1"
    env.pop("FAULT_TOLERANCE_ROBOTS", None)
    elsewhere = tmp / "elsewhere"
    elsewhere.mkdir()
    return python, venv / "bin", wheel, env, elsewhere


def test_wheel_ships_the_robot_tables_license_version_and_type_marker(installed):
    _, _, wheel, _, _ = installed
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
        metadata = zf.read(meta).decode()
    tables = sorted(p.name for p in PACKAGE_ROBOTS.glob("*.csv"))
    assert len(tables) >= 7
    for t in tables:
        assert f"fault_tolerance/robot/data/{t}" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    assert "fault_tolerance/py.typed" in names  # PEP 561: type checkers read the hints
    assert f"Version: {ft.__version__}\n" in metadata
    assert "License-Expression: BSD-3-Clause" in metadata
    assert "Requires-Dist: meshcat<0.4,>=0.3.2" in metadata


def test_installed_package_loads_every_builtin_from_another_directory(installed):
    python, _, _, env, elsewhere = installed
    code = (
        "import json, fault_tolerance as ft\n"
        "from fault_tolerance.robot.loaders import builtin_robots\n"
        "out = {'file': ft.__file__, 'version': ft.__version__, 'robots': {}}\n"
        "for name in sorted(builtin_robots()):\n"
        "    m = ft.load(name)\n"
        "    out['robots'][name] = [m.n, m.m, m.source]\n"
        "print(json.dumps(out))\n"
    )
    data = json.loads(_run([str(python), "-c", code], cwd=elsewhere, env=env).stdout)
    assert Path(data["file"]).is_relative_to(python.parents[1])  # the wheel, not the checkout
    assert data["version"] == ft.__version__
    expected = {name: [m.n, m.m, m.source]
                for name, m in ((n, ft.load(n)) for n in sorted(builtin_robots()))}
    assert data["robots"] == expected
    assert set(expected) >= {"table1-gsp7", "table2-7r", "table3-gsp8", "table4-8r",
                             "eq11-jacobian", "eq12-jacobian", "eq26-jacobian"}


def test_installed_command_analyzes_a_builtin_from_another_directory(installed):
    _, bindir, _, env, elsewhere = installed
    proc = _run([str(bindir / "fault-tolerance"), "analyze", "table2-7r", "--json"],
                cwd=elsewhere, env=env)
    data = json.loads(proc.stdout)
    assert data["robot"] == "table2-7r" and data["n"] == 7
    assert abs(data["failures"][0]["worst"] - 0.3775) < 5e-4
    proc = _run([str(bindir / "fault-tolerance"), "robots", "--json"], cwd=elsewhere, env=env)
    assert sorted(json.loads(proc.stdout)["builtin"]) == sorted(builtin_robots())
