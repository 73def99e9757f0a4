"""One progress protocol, progress(done, total, **info): what map, rank, search and design
report through it, and no rich in the library (the renderer: tests/cli/test_progress.py)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.design import design_robot
from fault_tolerance.engine.progress import check_progress, null_progress
from fault_tolerance.errors import InputError
from fault_tolerance.ranking import rank


class Recorder:
    """A progress callback that keeps its calls."""

    def __init__(self):
        self.calls: list[tuple[int, int, dict]] = []

    def __call__(self, done: int, total: int, **info) -> None:
        self.calls.append((done, total, info))

    def done(self, **match) -> list[int]:
        return [d for d, _, i in self.calls if all(i.get(k) == v for k, v in match.items())]


def _counts_up_to(rec: Recorder, total: int) -> None:
    done = [d for d, _, _ in rec.calls]
    assert done and all(t == total for _, t, _ in rec.calls)
    assert np.all(np.diff(done) > 0) and done[-1] == total


# ----------------------------------------------------------------- the protocol
def test_check_progress():
    assert check_progress(None) is null_progress and check_progress(False) is null_progress
    rec = Recorder()
    assert check_progress(rec) is rec
    for bad in (True, 3, "bar"):
        with pytest.raises(InputError, match=r"progress\(done, total, \*\*info\)"):
            check_progress(bad)
    with pytest.raises(InputError, match="progress must be None or a callable"):
        ft.search("table2-7r", starts=1, progress=True)  # refused before any work


@pytest.mark.slow
def test_map_reports_configurations():
    rec = Recorder()
    ft.map("table2-7r", samples=200, chunk_size=64, voxel=0.5, progress=rec)
    _counts_up_to(rec, 200)
    assert [d for d, _, _ in rec.calls] == [64, 128, 192, 200]
    assert all(i == {"unit": "configurations"} for _, _, i in rec.calls)


@pytest.mark.slow
def test_rank_reports_configurations_and_candidates():
    rec = Recorder()
    res = rank("eq11-jacobian", orders=3, samples=40, sample_block=16, candidate_block=2,
               progress=rec)
    _counts_up_to(rec, 3 * 40)
    cands = [i["candidates"] for _, _, i in rec.calls]
    assert np.all(np.diff(cands) >= 0) and cands[-1] == len(res) == 3
    assert all(i["unit"] == "configurations" for _, _, i in rec.calls)


def test_search_reports_starts_and_the_best_so_far(table2):
    rec = Recorder()
    res = ft.search(table2, starts=3, seed=0, screen=256, explore=0, robust_radius=0,
                    progress=rec)
    _counts_up_to(rec, 3)
    assert all(i["unit"] == "starts" for _, _, i in rec.calls)
    best = [i["best"][0] for _, _, i in rec.calls if i["best"]]
    assert np.all(np.diff(best) >= 0) and best[-1] == pytest.approx(res.level(1).worst)


@pytest.mark.slow
def test_design_reports_its_stages():
    rec = Recorder()
    design_robot(9, 6, 2, starts=2, synthesis_starts=2, method="numerical", progress=rec)
    assert rec.done(stage="null space", unit="runs") == [1, 2]
    assert rec.done(stage="jacobian", unit="starts") == [1, 2]


# ----------------------------------------------------------------- the renderer


# ----------------------------------------------------------------- no rich in the library
@pytest.mark.slow
def test_the_library_never_imports_rich():
    """Every module outside cli/ imported, and map, search, rank and design run: no rich."""
    code = """
import pkgutil, importlib, sys
import fault_tolerance as ft
for m in pkgutil.walk_packages(ft.__path__, "fault_tolerance."):
    if not (m.name.startswith("fault_tolerance.cli") or m.name == "fault_tolerance.__main__"):
        importlib.import_module(m.name)
seen = []
tick = lambda done, total, **info: seen.append(done)
ft.map("table2-7r", samples=64, voxel=0.5, progress=tick)
ft.search("table2-7r", starts=1, screen=64, explore=0, robust_radius=0, progress=tick)
from fault_tolerance.ranking import rank
rank("eq11-jacobian", orders=1, samples=8, progress=tick)
from fault_tolerance.design import design_robot
design_robot(8, 6, 2, starts=1, synthesis_starts=1, method="numerical", progress=tick)
assert seen, "no progress reported"
print(sorted(k for k in sys.modules if k == "rich" or k.startswith("rich.")))
"""
    # a subprocess: the point is a fresh interpreter's sys.modules
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
