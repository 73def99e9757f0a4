"""The Python snippets of docs/design.md that print a theory summary show its lines."""

from __future__ import annotations

from pathlib import Path

import fault_tolerance as ft

DESIGN_PAGE = Path(__file__).resolve().parents[1] / "docs" / "design.md"


def test_the_theory_summary_line_prints_lines_not_a_list(capsys):
    # summary() is a list of lines: print(...summary()) showed "['n = 9, ..."
    lines = [line for line in DESIGN_PAGE.read_text().splitlines() if ".summary()" in line]
    assert lines
    for line in lines:
        exec(line, {"ft": ft})  # the documented line itself
        out = capsys.readouterr().out
        assert not out.startswith("[")
        assert out.splitlines() == ft.theory(9, 6, 3).summary()
