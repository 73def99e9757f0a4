"""Shared by test modules at any depth of tests/: where the repository's files are, and the
check that a command failed with one ``error:`` line."""

from __future__ import annotations

from pathlib import Path

#: The repository's root (README.md, docs/, notebooks/, robots/, benchmarks/).
ROOT = Path(__file__).resolve().parents[1]
#: The test robots and files (tests/data/).
DATA = ROOT / "tests" / "data"


def expect_error(run_cli, *argv: str, match: str | None = None, code: int = 2) -> str:
    """Run the CLI (the ``run_cli`` fixture); assert exit ``code``, nothing on stdout, one
    ``error:`` line on stderr (containing ``match``) and no traceback; return that line.

    A slow machine may show design's progress lines (``design: ...``) first: they are not
    counted.
    """
    got, out, err = run_cli(*argv)
    assert got == code, (out, err)
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("design: ")]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err and out == ""
    if match:
        assert match in lines[0], lines[0]
    return lines[0]
