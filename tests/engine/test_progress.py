"""One progress protocol, progress(done, total, **info), and the command line's one renderer."""

from __future__ import annotations

import io
import subprocess
import sys

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.cli.progress import ProgressDisplay, plain_line, progress_display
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
class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_plain_line_format():
    line = plain_line("map", 40_960, 100_000, 3.21, {"unit": "configurations"})
    assert line == "map: 40,960/100,000 configurations (41 %), 3.2 s"
    line = plain_line("search panda", 2, 100, 1.0, {"unit": "starts", "best": (0.31, 0.05)})
    assert line == "search panda: 2/100 starts (2 %), 1.0 s, best rho1=0.3100 rho2=0.0500"
    line = plain_line("design", 1, 4, 0.0, {"stage": "jacobian", "unit": "starts"})
    assert line == "design: jacobian 1/4 starts (25 %), 0.0 s"
    assert plain_line("rank", 8, 80, 2.0, {"unit": "configurations", "candidates": 1234}) == (
        "rank: 8/80 configurations (10 %), 2.0 s, candidates 1,234")


def test_plain_lines_every_period_and_the_final_state(capsys):
    clock = Clock()
    show = ProgressDisplay("map [bold]x", terminal=False, period=5.0, clock=clock)
    for k in range(1, 11):
        clock.t += 1.0
        show(k * 10, 100, unit="configurations")
    show.close()
    lines = capsys.readouterr().err.splitlines()
    # 5 s and 10 s after the start, then the final state; the label shown literally
    assert lines == ["map [bold]x: 50/100 configurations (50 %), 5.0 s",
                     "map [bold]x: 100/100 configurations (100 %), 10.0 s"]


def test_plain_lines_per_stage_and_nothing_after_a_failure(capsys):
    clock = Clock()
    show = ProgressDisplay("design", terminal=False, period=5.0, clock=clock)
    show(1, 2, stage="null space", unit="runs")
    clock.t += 1.0
    show(2, 2, stage="null space", unit="runs")
    show(1, 8, stage="jacobian", unit="starts")  # the finished stage's last state first
    show.close(success=False)
    assert capsys.readouterr().err.splitlines() == ["design: null space 2/2 runs (100 %), 1.0 s"]


def test_the_bar_on_a_terminal_shows_names_literally():
    from rich.console import Console

    buf = io.StringIO()
    out = Console(file=buf, force_terminal=True, width=200, color_system=None)
    show = ProgressDisplay("search [/red]{x}", terminal=None, out=out)
    assert show.terminal
    show(3, 10, unit="starts", best=(0.25,))
    show.close()
    text = buf.getvalue()
    assert "search [/red]{x}" in text and "3/10" in text and "best rho1=0.2500" in text


def test_disabled_display_is_none():
    with progress_display("map", enabled=False) as show:
        assert show is None


def test_cli_lines_when_stderr_is_not_a_terminal(run_cli):
    # eight voxels of 100 m (the octants) hold the samples: no under-sampling warning (issue 25)
    code, out, err = run_cli("map", "table2-7r", "--samples", "1024", "--voxel", "100")
    assert code == 0, err
    assert "map: 1,024/1,024 configurations (100 %)" in err
    code, out, err = run_cli("map", "table2-7r", "--samples", "1024", "--voxel", "100",
                             "--no-progress")
    assert code == 0 and err == "", err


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
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
