"""The command line's one progress renderer (cli/progress.py): plain lines and the rich bar."""

from __future__ import annotations

import io

from fault_tolerance.cli.progress import ProgressDisplay, plain_line, progress_display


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


def test_a_total_past_a_float_is_drawn_and_printed():
    """Stop 40's audit: design --synthesis-starts 1e400 ended in OverflowError in the plain
    line (100.0 * done / total) and in rich's time estimate on a terminal."""
    from rich.console import Console

    assert plain_line("design", 3, 10**400, 1.0, {"stage": "jacobian", "unit": "starts"}) == (
        "design: jacobian 3/about 10^400 starts (0 %), 1.0 s")
    buf = io.StringIO()
    show = ProgressDisplay("design", out=Console(file=buf, force_terminal=True, width=200,
                                                 color_system=None), terminal=True)
    for done in range(3):
        show(done, 10**400, unit="starts")
    show.close()
    assert "design" in buf.getvalue()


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


def test_a_search_progress_names_the_objective_it_reports():
    # stop 37's audit: "best rho1=0.0074" was the post-failure w, not rho_1
    from fault_tolerance.cli.progress import describe

    assert describe({"best": (0.25,), "unit": "starts"}) == "best rho1=0.2500"
    assert describe({"best": (0.0074,), "objective": "post-failure"}) == \
        "best post-failure w1=0.0074"
    assert describe({"best": (0.287, 0.1), "objective": "expected"}) == \
        "best expected rho1=0.2870 expected rho2=0.1000"
