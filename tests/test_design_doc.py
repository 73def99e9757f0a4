"""The Python snippets of docs/design.md that print a theory summary show its lines."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import fault_tolerance as ft

DESIGN_PAGE = Path(__file__).resolve().parents[1] / "docs" / "design.md"
#: A residual at the level of rounding (1e-15 and below): its digits are the CPU's and its
#: BLAS's (a residual the page shows as 4.4e-16 is 2.2e-16 on another machine).
ROUNDING = re.compile(r"\b\d\.\de-(1[5-9]|[2-9]\d)\b")


def test_the_theory_summary_line_prints_lines_not_a_list(capsys):
    # summary() is a list of lines: print(...summary()) showed "['n = 9, ..."
    lines = [line for line in DESIGN_PAGE.read_text().splitlines() if ".summary()" in line]
    assert lines
    for line in lines:
        exec(line, {"ft": ft})  # the documented line itself
        out = capsys.readouterr().out
        assert not out.startswith("[")
        assert out.splitlines() == ft.theory(9, 6, 3).summary()


def _block_after(text: str, command: str) -> list[str]:
    """The console lines the page shows after ``$ command``, up to the next '...' or '$'."""
    lines = text.splitlines()
    start = lines.index(f"$ {command}") + 1
    out = []
    for line in lines[start:]:
        if line.startswith(("$", "...", "```")):
            break
        out.append(line)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("argv", [
    ("design", "--n", "7", "--dh-out", "arm7.csv"),
    ("design", "--n", "8", "--failures", "2", "--orthogonal", "--dh-out", "arm8.csv",
     "--struts-out", "gsp8.csv", "--plot", "design8.png"),
])
def test_the_documented_design_tables_are_the_commands_output(run_cli, tmp_path, monkeypatch,
                                                              argv):
    # stop 37's audit: the page still showed joint2 and 40.5 % after the outputs had changed
    monkeypatch.chdir(tmp_path)
    shown = _block_after(DESIGN_PAGE.read_text(), "fault-tolerance " + " ".join(argv))
    code, out, err = run_cli(*argv)
    assert code == 0, err
    got = [ROUNDING.sub("<rounding>", line) for line in out.splitlines()]
    shown = [ROUNDING.sub("<rounding>", line) for line in shown]
    assert shown and all(line in got for line in shown), [s for s in shown if s not in got]
    assert any("line residual <rounding>" in line for line in got)  # and not 1e-12
