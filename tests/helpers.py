"""Shared by test modules at any depth of tests/: where the repository's files are, the check
that a command failed with one ``error:`` line, the command as a real process."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

#: The repository's root (README.md, docs/, notebooks/, robots/, benchmarks/).
ROOT = Path(__file__).resolve().parents[1]
#: The test robots and files (tests/data/).
DATA = ROOT / "tests" / "data"
#: The command line as a process (``python -m fault_tolerance``); :func:`run_process` runs it.
CLI = [sys.executable, "-m", "fault_tolerance"]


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


def write(tmp_path: Path, name: str, text: str | bytes, mode: str = "w") -> str:
    """Write ``text`` (bytes when ``mode`` is ``"wb"``) to ``tmp_path / name``; its path."""
    p = tmp_path / name
    if mode == "wb":
        p.write_bytes(text)
    else:
        p.write_text(text)
    return str(p)


def random_dh_table(rows: int, seed: int) -> str:
    """A random DH table (alpha, a, theta, d) of ``rows`` revolute joints: alpha in
    [-1.6, 1.6] rad, a and d in [0, 0.2] m, four decimals (a long arm for the size limits)."""
    rng = np.random.default_rng(seed)
    body = "".join(f"{rng.uniform(-1.6, 1.6):.4f},{rng.uniform(0, 0.2):.4f},0,"
                   f"{rng.uniform(0, 0.2):.4f}\n" for _ in range(rows))
    return "alpha,a,theta,d\n" + body


def run_process(*argv: str, env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    """The command line in a new process (this checkout first on ``PYTHONPATH``), its output
    captured as bytes: for the tests where the real process is the point."""
    full_env = {**os.environ, "PYTHONPATH": str(ROOT), **(env or {})}
    return subprocess.run([*CLI, *argv], capture_output=True, env=full_env, timeout=180, **kw)
