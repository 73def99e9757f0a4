"""``import fault_tolerance`` stays light: heavy modules load only when a command needs them."""

from __future__ import annotations

import json
import subprocess
import sys

#: Modules that ``import fault_tolerance`` must not load (each costs 0.1 s to 0.6 s).
HEAVY = ("scipy.optimize", "pinocchio", "matplotlib", "meshcat", "example_robot_data",
         "dask", "distributed", "pyarrow", "hypothesis")


def loaded_after(code: str) -> set[str]:
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))\n"
    proc = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                          check=True, timeout=120)
    return set(json.loads(proc.stdout.splitlines()[-1]))


def test_import_leaves_heavy_modules_unloaded():
    mods = loaded_after("import fault_tolerance as ft\nft.analyze, ft.search, ft.load, ft.view")
    assert "fault_tolerance" in mods and "numpy" in mods
    assert sorted(m for m in HEAVY if m in mods) == []


def test_analyze_of_a_table_does_not_load_the_optimizers():
    mods = loaded_after(
        "import contextlib, io\n"
        "from fault_tolerance.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['analyze', 'table2-7r', '--json']) == 0\n"
    )
    assert "pinocchio" in mods  # the DH table is built into a Pinocchio model
    assert sorted(m for m in ("scipy.optimize", "matplotlib", "meshcat") if m in mods) == []
