"""The README's examples run as written (after ``pip install 'fault-tolerance[all]'``), its
shown output is what the command prints, and its install section names every user extra.

Every ``fault-tolerance ...`` line of the README's sh and console blocks parses; the cheap ones
run in the fast lane, the others in the slow lane with their budgets scaled down
(:data:`BUDGET`: the flags stay, only the numbers shrink)."""

from __future__ import annotations

import re
import shlex
import sys

import pytest

from tests.helpers import ROOT, cli_examples, fenced_blocks, missing_shown

README = ROOT / "README.md"
PYPROJECT = README.parent / "pyproject.toml"
#: Values given to these options in the test (the README's budgets take minutes).
BUDGET = {"--samples": "64", "--orders": "3"}
#: Options added per command for the same reason.
EXTRA = {"search": ["--starts", "1", "--screen", "256", "--explore", "0"]}
#: Commands that run within the fast lane's 0.3 CPU seconds as written.
CHEAP = {"theory", "robots"}


def _blocks(kind: str) -> list[str]:
    return [body for _, body in fenced_blocks(README, kind)]


def _scaled(argv: list[str]) -> list[str]:
    out = list(argv)
    for i, a in enumerate(out[:-1]):
        if a in BUDGET:
            out[i + 1] = BUDGET[a]
    return out + EXTRA.get(argv[0], [])


#: The argument lists of every ``fault-tolerance`` line (continuations joined).
EXAMPLES = cli_examples(README)


def _params(dask: bool) -> list:
    """The examples on Dask (``--workers``) or the others, the cheap ones in the fast lane."""
    return [pytest.param(argv, marks=[] if argv[0] in CHEAP else [pytest.mark.slow],
                         id=" ".join(argv)[:70])
            for argv in EXAMPLES if ("--workers" in argv) == dask and argv[0] != "--help"]


def test_every_command_has_an_example_and_every_example_parses(run_cli):
    from fault_tolerance.cli import COMMANDS, build_parser, parse_command_line

    parser = build_parser()
    commands = [argv for argv in EXAMPLES if argv[0] != "--help"]
    assert {argv[0] for argv in commands} == set(COMMANDS)
    for argv in commands:
        args = parse_command_line(argv, parser)  # a UsageError names a flag no longer there
        assert args.command == argv[0]
    assert ["--help"] in EXAMPLES
    code, out, _ = run_cli("--help")
    assert code == 0 and "usage: fault-tolerance" in out


def _run_example(run_cli, tmp_path, monkeypatch, argv):
    pytest.importorskip("pyarrow")  # the extras of [all]
    pytest.importorskip("distributed")
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(*_scaled(argv))
    assert code == 0, err
    named = [a for a in argv if re.search(r"\.(png|html|csv|parquet)$", a)]
    for name in named:  # every output file the example names is written
        assert (tmp_path / name).stat().st_size > 0, name
    assert out.strip() or named


@pytest.mark.parametrize("argv", _params(dask=False))
def test_readme_example_runs(run_cli, tmp_path, monkeypatch, argv):
    _run_example(run_cli, tmp_path, monkeypatch, argv)


@pytest.mark.parametrize("argv", _params(dask=True))
def test_readme_dask_example_runs(run_cli, tmp_path, monkeypatch, reuse_dask_cluster, argv):
    """``--workers 2`` runs on the session's shared two-worker cluster (conftest)."""
    _run_example(run_cli, tmp_path, monkeypatch, argv)


def test_console_example_prints_what_the_readme_shows(run_cli):
    (body,) = [b for b in _blocks("console") if "$ fault-tolerance" in b]
    command, *shown = body.splitlines()
    code, out, err = run_cli(*shlex.split(command.removeprefix("$ "))[1:])
    assert code == 0, err
    assert not missing_shown(shown, out)  # rich wraps long lines at the terminal width


@pytest.mark.slow  # ft.load("panda") loads the meshes (~1 s)
def test_python_example_runs_and_shows_what_it_says():
    (body,) = _blocks("python")[:1]
    scope: dict = {}
    exec(compile(body, str(README), "exec"), scope)
    report = scope["report"]
    assert "# (0.0, ('panda_joint2', ...))" in body
    assert report.level(1).worst == 0.0 and report.critical_joints[0] == "panda_joint2"


@pytest.mark.skipif(sys.version_info < (3, 11), reason="tomllib")
def test_install_section_names_every_user_extra():
    import tomllib

    extras = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]
    assert extras["parquet"] == ["pyarrow>=14"]
    assert extras["distributed"] == ["dask[distributed]>=2023.1"]
    assert extras["xacro"] == ["xacro>=2"]
    assert extras["numba"] == ["numba>=0.60"]
    assert extras["all"] == ["fault-tolerance[parquet,distributed,xacro,numba]"]
    assert "fault-tolerance[all]" in extras["dev"]
    text = README.read_text(encoding="utf-8")
    install = text[text.index("## Install"):text.index("## What it does")]
    assert "pip install 'fault-tolerance[all]'" in install
    for extra in extras:
        assert f"| `{extra}` |" in install, extra
