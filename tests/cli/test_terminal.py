"""What the terminal shows: on a stream that cannot encode Unicode (LANG=C) tables keep their
columns aligned and stdout degrades to ASCII; names from files (markup, escape sequences) print
literally."""

from __future__ import annotations

import io
import sys

import pytest

from tests.cli.robot_files import ARM7, chain_urdf
from tests.helpers import run_process, write


def run_ascii(run_cli, monkeypatch, *argv: str) -> str:
    """Run the CLI (``run_cli``) with stdout an ASCII text stream; returns what it wrote."""
    raw = io.BytesIO()
    out = io.TextIOWrapper(raw, encoding="ascii", write_through=True)
    monkeypatch.setattr(sys, "stdout", out)
    code, _, err = run_cli(*argv)
    assert code == 0, err
    out.flush()
    return raw.getvalue().decode("ascii")


def table_blocks(text: str) -> list[list[str]]:
    """Runs of consecutive lines that contain a column separator."""
    blocks, cur = [], []
    for line in text.splitlines():
        if "|" in line:
            cur.append(line.rstrip())
        elif cur:
            blocks.append(cur)
            cur = []
    return blocks + ([cur] if cur else [])


@pytest.mark.parametrize("argv", [
    ("map", "table2-7r", "--samples", "64"),
    ("analyze", "table2-7r", "--failures", "2"),
    ("rank", "table2-7r", "--orders", "12", "--samples", "16", "--top", "3"),
])
def test_ascii_tables_are_aligned_and_spelled_out(run_cli, monkeypatch, argv):
    text = run_ascii(run_cli, monkeypatch, *argv)
    assert "?" not in text  # every character the output uses has an ASCII spelling
    blocks = table_blocks(text)
    assert blocks
    for block in blocks:
        bars = {tuple(i for i, c in enumerate(line) if c in "|+") for line in block}
        assert len(bars) == 1, block  # every row puts its separators in the same columns


# ------------------------------------------------------------------ names shown literally
EVIL = "evil[/red][link=http://x]\x1b[31mRED{x}"


@pytest.mark.parametrize("command", ["analyze", "search", "view", "map"])
def test_names_with_markup_and_escapes_print_literally(run_cli, tmp_path, command):
    rows = ARM7.splitlines()[1:]
    names = ["[bold]j1", "j2\x1b]0;title\x07", "[/red]", "j4", "j5", "j6", "j7"]
    text = f"# name: {EVIL}\nalpha,a,theta,d,name\n" + "".join(
        f"{r},{n}\n" for r, n in zip(rows, names))
    path = write(tmp_path, "evil.csv", text)
    argv = {"analyze": ["--q", "0.1,0.2,0.3,0.4,0.5,0.6,0.7"],
            "search": ["--starts", "2", "--quiet", "--time-limit", "30"],
            "view": ["--html", str(tmp_path / "v.html")],
            "map": ["--samples", "64", "--no-progress"]}[command]
    code, out, err = run_cli(command, path, *argv)
    assert code == 0, err
    both = out + err
    assert "\x1b" not in both and "\x07" not in both
    assert "evil[/red][link=http://x]\\x1b[31mRED{x}" in both
    if command != "view":
        assert "[/red]" in out and "[bold]j1" in out and "j2\\x1b]0;title\\x07" in out


def test_urdf_robot_and_joint_names_with_markup(run_cli, tmp_path):
    path = write(tmp_path, "m.urdf", chain_urdf(name="r[/red]", joint="[b]j"))
    code, out, err = run_cli("analyze", path, "--task", "planar", "--q", "0.1,0.2,0.3,0.4")
    assert code == 0, err
    assert "r[/red]" in out and "[b]j1" in out


def test_progress_bar_shows_the_name_literally(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--starts", "1", "--explore", "0",
                             "--failures", "1")
    assert code == 0 and "Traceback" not in err, err
    assert "search table2-7r" in err and "1/1 starts" in err, err  # the bar, drawn on stderr


# ------------------------------------------------------------------ encodings
@pytest.mark.slow
@pytest.mark.parametrize("env", [{"PYTHONIOENCODING": "ascii"},
                                 {"PYTHONIOENCODING": "latin-1"},
                                 {"LANG": "C", "LC_ALL": "C", "PYTHONUTF8": "0"}])
def test_non_utf8_stdout_degrades_to_ascii(env):
    # a subprocess: the interpreter reads PYTHONIOENCODING and the locale when it starts
    res = run_process("analyze", "table4-8r", "--failures", "2", env=env)
    assert res.returncode == 0, res.stderr
    assert b"UnicodeEncodeError" not in res.stderr and res.stderr == b""
    if env.get("PYTHONIOENCODING") == "ascii":
        text = res.stdout.decode("ascii")
        assert "worst rho = 0.4998" in text and "sum rho^2 = 2.000000" in text
