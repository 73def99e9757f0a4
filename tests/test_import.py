"""``import fault_tolerance`` stays light: heavy modules load only when a command needs them.

One fresh interpreter runs the steps in turn and lists ``sys.modules`` after each: the
import, an ``analyze`` of a DH table, and an in-process ``ft.map``.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: The module's tests share one interpreter run (the fixture): one xdist worker runs them.
pytestmark = pytest.mark.xdist_group("import")

#: Modules that ``import fault_tolerance`` must not load (each costs 0.1 s to 0.6 s).
HEAVY = ("scipy.optimize", "pinocchio", "matplotlib", "meshcat", "example_robot_data",
         "dask", "distributed", "pyarrow", "hypothesis")

STEPS = {
    "import": "import fault_tolerance as ft\nft.analyze, ft.search, ft.load, ft.view",
    "analyze": (
        "import contextlib, io\n"
        "from fault_tolerance.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['analyze', 'table2-7r', '--json']) == 0\n"
    ),
    "map": "assert ft.map('table2-7r', samples=64, voxel=0.5).samples == 64",
}


@pytest.fixture(scope="module")
def loaded() -> dict[str, set[str]]:
    """Step name -> the modules loaded after it (the steps run in order, in one process)."""
    probe = "import json as _json, sys as _sys\n"
    for name, code in STEPS.items():
        probe += f"{code}\nprint({name!r}, _json.dumps(sorted(_sys.modules)))\n"
    # a subprocess: the point is a fresh interpreter's sys.modules
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True, timeout=120)
    out = {}
    for line in proc.stdout.splitlines():
        name, _, mods = line.partition(" ")
        out[name.strip("'")] = set(json.loads(mods))
    assert set(out) == set(STEPS), proc.stdout
    return out


def test_import_leaves_heavy_modules_unloaded(loaded):
    mods = loaded["import"]
    assert "fault_tolerance" in mods and "numpy" in mods
    assert sorted(m for m in HEAVY if m in mods) == []


def test_analyze_of_a_table_does_not_load_the_optimizers(loaded):
    mods = loaded["analyze"]
    assert "pinocchio" in mods  # the DH table is built into a Pinocchio model
    assert sorted(m for m in ("scipy.optimize", "matplotlib", "meshcat") if m in mods) == []


def test_in_process_map_does_not_import_dask(loaded):
    mods = loaded["map"]
    assert sorted(m for m in ("dask", "distributed") if m in mods) == []
