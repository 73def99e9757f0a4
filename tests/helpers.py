"""Shared by test modules at any depth of tests/: where the repository's files are, the check
that a command failed with one ``error:`` line, the command as a real process, the command
lines and shown output of the Markdown pages (README.md, docs/*.md)."""

from __future__ import annotations

import os
import re
import shlex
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


#: A fenced block of a Markdown page (also indented, in a list item): its language, its body.
FENCE = re.compile(r"^[ \t]*```([\w-]*)[ \t]*\n(.*?)^[ \t]*```[ \t]*$", re.S | re.M)
#: The blocks whose ``fault-tolerance`` lines are examples to parse and run.
COMMAND_BLOCKS = ("sh", "console")
_ENV = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")
_REDIRECT = re.compile(r"^\d*[<>|&]")


def fenced_blocks(path: Path, kind: str | None = None) -> list[tuple[str, str]]:
    """(language, body) of every fenced block of the page, in order (of ``kind`` only)."""
    found = FENCE.findall(path.read_text(encoding="utf-8"))
    return [(k, body) for k, body in found if kind is None or k == kind]


def command_line(line: str, kind: str) -> str | None:
    """The ``fault-tolerance ...`` command of one line of a ``kind`` block, else None.

    In a console block only a ``$ `` line is a command (the others are its output); in an sh
    block any line. Leading ``NAME=value`` assignments are dropped.
    """
    if kind == "console" and not line.startswith("$ "):
        return None
    words = line.removeprefix("$ ").strip().split(" ")
    while words and _ENV.match(words[0]):
        words = words[1:]
    text = " ".join(words)
    return text if text.startswith("fault-tolerance ") else None


def cli_argv(command: str) -> list[str]:
    """The CLI's argument list of a ``fault-tolerance ...`` command: comments dropped, and
    everything from the first redirection on (``> /dev/full``, ``>&-``, ``| head``)."""
    argv = shlex.split(command, comments=True)[1:]
    cut = next((i for i, a in enumerate(argv) if _REDIRECT.match(a)), len(argv))
    return argv[:cut]


def cli_examples(path: Path) -> list[list[str]]:
    """The argument lists of every ``fault-tolerance`` command of the page's sh and console
    blocks (``\\`` continuations joined), in page order."""
    out = []
    for kind, body in fenced_blocks(path):
        if kind in COMMAND_BLOCKS:
            for line in body.replace("\\\n", " ").splitlines():
                command = command_line(line, kind)
                if command:
                    out.append(cli_argv(command))
    return out


def _flat(text: str) -> str:
    """Whitespace collapsed (rich wraps and pads), times and rounding-level numbers blurred."""
    text = re.sub(r"\b\d+(\.\d+)? s\b", "T s", text)  # wall or CPU seconds
    text = re.sub(r"\b\d(\.\d+)?e-1[3-9]\b", "~0", text)  # 1e-13 and below: rounding
    return " ".join(text.split())


def missing_shown(shown: list[str], output: str) -> list[str]:
    """The lines of ``shown`` (a page's output of a command) that ``output`` does not contain.

    Whitespace counts as one space; ``...`` elides (each part between them must appear);
    a line of ``...`` alone and ``seconds:`` lines are not compared.
    """
    flat = _flat(output)
    missing = []
    for line in shown:
        if line.startswith("seconds:"):
            continue
        parts = [_flat(p) for p in line.split("...")]
        if any(p and p not in flat for p in parts):
            missing.append(line)
    return missing
