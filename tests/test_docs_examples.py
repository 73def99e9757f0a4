"""The command lines of docs/*.md are the CLI's.

Fast lane (argparse only, nothing runs): every ``fault-tolerance ...`` line of a page's sh
and console blocks parses with the CLI's parser, no command hides in a block of another kind,
every option a synopsis names is an option of its command, and every input file an example
names is in the repository or made on the page before it; so does every example of every
``--help``; the Python examples name functions the package has. Slow lane: the commands of
the console blocks, run in page order as written (their budgets are the page's: the numbers
shown are those budgets' numbers), print what the page shows after them, and five pages'
Python examples run.
"""

from __future__ import annotations

import itertools
import json
import re
import subprocess
from functools import lru_cache
from pathlib import Path

import pytest

from tests.helpers import (
    COMMAND_BLOCKS,
    ROOT,
    cli_argv,
    cli_examples,
    command_line,
    fenced_blocks,
    missing_shown,
)

PAGES = sorted((ROOT / "docs").glob("*.md"))
#: (page, argument list) of every example, in page order.
EXAMPLES = [(page, argv) for page in PAGES for argv in cli_examples(page)]
#: Options whose value is a file the command writes (not one it needs).
OUTPUT_OPTIONS = {"--out", "--plot", "--html", "--dh-out", "--struts-out", "--dh-out-dir"}
_INPUT_FILE = re.compile(r"\.(csv|urdf|xacro|json|txt)$")
_OPTION = re.compile(r"(?<![\w-])--[a-z][a-z0-9-]*")


@lru_cache(maxsize=1)
def _parser():
    from fault_tolerance.cli import build_parser

    return build_parser()


def _subcommand(name: str):
    """The subparser of one command (its ``_option_string_actions`` are its options)."""
    (sub,) = [a for a in _parser()._actions if isinstance(getattr(a, "choices", None), dict)]
    return sub.choices[name]


def _id(page: Path, argv: list[str]) -> str:
    return f"{page.stem}: {' '.join(argv)}"[:80]


def test_every_command_has_a_docs_example():
    from fault_tolerance.cli import COMMANDS

    assert len(EXAMPLES) >= 60
    assert {argv[0] for _, argv in EXAMPLES} == set(COMMANDS)


@pytest.mark.parametrize("page,argv", [pytest.param(p, a, id=_id(p, a)) for p, a in EXAMPLES])
def test_every_docs_example_parses(page, argv):
    from fault_tolerance.cli import parse_command_line

    args = parse_command_line(argv, _parser())  # a UsageError names a flag no longer there
    assert args.command == argv[0]


def _synopses(page: Path) -> list[tuple[str, str]]:
    """(command, block) of the page's synopses: a block of another kind whose first line is
    ``fault-tolerance COMMAND`` with placeholders (``SOURCE [--q Q1,...]``)."""
    out = []
    for kind, body in fenced_blocks(page):
        first = body.lstrip().split("\n", 1)[0]
        if kind not in COMMAND_BLOCKS and first.startswith("fault-tolerance "):
            out.append((first.split()[1], body))
    return out


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_no_command_hides_outside_a_command_block(page):
    # a command in a text or unlabeled block would escape the parse test above
    for kind, body in fenced_blocks(page):
        if kind in COMMAND_BLOCKS or kind == "python":
            continue
        for line in body.splitlines():
            assert not line.startswith("$ fault-tolerance"), (page.name, kind, line)
            if line.startswith("fault-tolerance "):  # only a synopsis, with placeholders
                assert "[" in line or re.search(r"\b[A-Z]{4,}\b", line), (page.name, line)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_every_option_of_a_synopsis_is_an_option_of_its_command(page):
    for command, body in _synopses(page):
        known = set(_subcommand(command)._option_string_actions)
        named = set(_OPTION.findall(body))
        assert named <= known, (page.name, command, sorted(named - known))


def _made(page: Path, before: list[list[str]]) -> tuple[set[str], tuple[str, ...]]:
    """The files the page makes: shell redirections (``> NAME``) in its command blocks, and
    the outputs of the examples ``before`` (files, and the directories of --dh-out-dir)."""
    files, dirs = set(), []
    for kind, body in fenced_blocks(page):
        if kind in COMMAND_BLOCKS:
            files |= set(re.findall(r">\s*([\w./-]+)", body))
    for argv in before:
        for option, value in itertools.pairwise(argv):
            if option == "--dh-out-dir":
                dirs.append(value)
            elif option in OUTPUT_OPTIONS:
                files.add(value)
    return files, tuple(dirs)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.stem)
def test_every_input_file_of_an_example_exists_or_is_made_on_the_page(page):
    examples = cli_examples(page)
    for i, argv in enumerate(examples):
        files, dirs = _made(page, examples[:i])
        for prev, arg in zip([""] + argv, argv):
            if prev in OUTPUT_OPTIONS or not _INPUT_FILE.search(arg):
                continue
            assert (ROOT / arg).exists() or arg in files or arg.startswith(dirs), (
                f"{page.name}: {' '.join(argv)}: {arg} is neither in the repository nor "
                "made on the page (printf ... > FILE, or an earlier example's output)")


# ------------------------------------------------------------------------ slow lane

#: What the slow lane leaves out: a Dask cluster, a server that runs until Ctrl-C, a shell
#: redirection of the command's own streams (the CLI runs in process here).
_NOT_RUN = re.compile(r"--workers|--scheduler|--no-open|\s>&?-|\s>\s*/dev/")
#: Shell lines of a console block that make a file for the commands after them.
_SETUP = ("printf ", "(echo ", "ln -s ")


def _console_steps(page: Path) -> list[tuple[str, list[str]]]:
    """(line, the output the page shows after it) of every ``$`` line of the page's console
    blocks, in page order."""
    steps = []
    for _, body in fenced_blocks(page, "console"):
        for line in body.replace("\\\n", " ").splitlines():
            if line.startswith("$ "):
                steps.append((line.removeprefix("$ "), []))
            elif steps:
                steps[-1][1].append(line)
    return steps


def _env(line: str) -> dict[str, str]:
    """The ``NAME=value`` assignments in front of a command."""
    out = {}
    for word in line.split(" "):
        if "=" not in word or word.startswith("-"):
            break
        name, value = word.split("=", 1)
        out[name] = value
    return out


CONSOLE_PAGES = [p for p in PAGES if any(command_line("$ " + s, "console") for s, _ in
                                         _console_steps(p))]


@pytest.mark.slow
@pytest.mark.parametrize("page", CONSOLE_PAGES, ids=lambda p: p.stem)
def test_console_examples_print_what_the_page_shows(run_cli, tmp_path, monkeypatch, page):
    pytest.importorskip("pyarrow")
    monkeypatch.chdir(tmp_path)
    wrong = []
    for line, shown in _console_steps(page):
        command = command_line("$ " + line, "console")
        if command is None:
            if line.startswith(_SETUP):
                subprocess.run(["bash", "-c", line], check=True, cwd=tmp_path)
            continue
        if _NOT_RUN.search(line):
            continue
        with monkeypatch.context() as env:
            for name, value in _env(line).items():
                env.setenv(name, value)
            code, out, err = run_cli(*cli_argv(command))
        expect = 2 if any(s.startswith("error:") for s in shown) else 0
        if code != expect:
            wrong.append(f"{line}: exit {code}, expected {expect}: {err[-300:]}")
        elif "--json" in command:
            wrong += [f"{line}: no field {k}" for k in _fields(shown) - _keys(json.loads(out))]
        else:
            wrong += [f"{line}: not printed: {s}" for s in missing_shown(shown, out + err)]
    assert not wrong, "\n".join(wrong)


def _fields(shown: list[str]) -> set[str]:
    """The field names of a JSON document a page shows (abridged, so not parsed)."""
    return set(re.findall(r'"(\w+)":', "\n".join(shown)))


def _keys(document) -> set[str]:
    """Every key of a JSON document, at any depth."""
    if isinstance(document, dict):
        return set(document).union(*(_keys(v) for v in document.values()))
    if isinstance(document, list):
        return set().union(*(_keys(v) for v in document))
    return set()


#: Every page with a Python example (the README's own is run by tests/test_readme.py).
PYTHON_PAGES = [p for p in PAGES + [ROOT / "README.md"] if fenced_blocks(p, "python")]
#: The Python examples run in the slow lane: page -> its blocks (in order, one namespace).
#: Left out: search (20 s a search), rank (a Dask cluster over 5040 orders), view (serves
#: until Ctrl-C) and the blocks that load the user's own files.
RUNNABLE = {"analyze": (0, 1), "design": (0,), "failure-models": (0,), "path": (0,),
            "robots": (0,)}


def _api_names(tree) -> list[str]:
    """The dotted ``ft.NAME[.NAME...]`` references and ``from M import N`` names of a block."""
    import ast

    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names += [f"{node.module}:{a.name}" for a in node.names]
        elif isinstance(node, ast.Attribute) and not isinstance(node.ctx, ast.Store):
            chain, inner = [node.attr], node.value
            while isinstance(inner, ast.Attribute):
                chain.append(inner.attr)
                inner = inner.value
            if isinstance(inner, ast.Name) and inner.id == "ft":
                names.append("fault_tolerance:" + ".".join(reversed(chain)))
    return names


def _resolves(name: str) -> bool:
    import importlib

    module, dotted = name.split(":")
    obj = importlib.import_module(module)
    for part in dotted.split("."):
        if not hasattr(obj, part):
            try:
                obj = importlib.import_module(f"{obj.__name__}.{part}")
            except (ImportError, AttributeError):
                return False
        else:
            obj = getattr(obj, part)
    return True


@pytest.mark.parametrize("page", PYTHON_PAGES, ids=lambda p: p.stem)
def test_python_examples_name_the_real_api(page):
    import ast

    missing = []
    for _, body in fenced_blocks(page, "python"):
        tree = ast.parse(body)  # a SyntaxError names the page's block
        missing += [n for n in _api_names(tree) if not _resolves(n)]
    assert not missing, (page.name, missing)


def test_the_api_check_finds_a_missing_name():
    import ast

    names = _api_names(ast.parse("from fault_tolerance.batch.kernel import nope\nft.no_such()"))
    assert names == ["fault_tolerance.batch.kernel:nope", "fault_tolerance:no_such"]
    assert not any(_resolves(n) for n in names)
    assert _resolves("fault_tolerance:viewer.serve") and _resolves("fault_tolerance:analyze")


@pytest.mark.slow
@pytest.mark.parametrize("stem", sorted(RUNNABLE))
def test_python_examples_run(tmp_path, monkeypatch, stem):
    page = ROOT / "docs" / f"{stem}.md"
    blocks = fenced_blocks(page, "python")
    monkeypatch.chdir(tmp_path)  # design.md writes arm8.csv
    scope: dict = {"__name__": "__docs__"}
    for i in RUNNABLE[stem]:
        exec(compile(blocks[i][1], f"{page.name}, python block {i + 1}", "exec"), scope)
    assert "ft" in scope


def _help_examples() -> list[tuple[str, str]]:
    """(command, example line) of every ``fault-tolerance ...`` line of every ``--help``."""
    from fault_tolerance.cli import COMMANDS

    out = []
    for name in COMMANDS:
        text = _subcommand(name).format_help().replace("\\\n", " ")
        out += [(name, s.strip()) for s in text.splitlines()
                if s.strip().startswith("fault-tolerance ")]
    return out


def test_every_help_example_parses():
    from fault_tolerance.cli import COMMANDS, parse_command_line

    examples = _help_examples()
    assert {name for name, _ in examples} == set(COMMANDS) and len(examples) >= 60
    for _, line in examples:  # design's help also shows the analyze of its table
        argv = cli_argv(line)
        args = parse_command_line(argv, _parser())  # a UsageError names the flag
        assert args.command == argv[0], line
