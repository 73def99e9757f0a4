"""Execute every notebooks/*.ipynb so the notebooks never rot.

One test case per notebook, named by its file stem (``pytest -k 01_analyze`` selects one).
The kernel is ipykernel's "python3" started with this interpreter (checked once per session),
cwd = notebooks/, MPLBACKEND=Agg, and each cell has a timeout. A cell that raises fails the
case with the notebook name, the cell number, its source and the traceback.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from nbclient.exceptions import (  # noqa: E402
    CellExecutionError,
    CellTimeoutError,
    DeadKernelError,
)

pytestmark = pytest.mark.slow  # each notebook starts a kernel and runs its examples

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
KERNEL_NAME = "python3"
CELL_TIMEOUT = 600  # seconds per cell
STARTUP_TIMEOUT = 120  # seconds for the kernel to start
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


class NotebookFailure(Exception):
    """A notebook cell raised, timed out or killed the kernel; the message says which and why.

    ``notebook`` is the notebook as executed up to the failure (outputs included).
    """

    def __init__(self, message: str, notebook=None) -> None:
        super().__init__(message)
        self.notebook = notebook


def _kernel_env(monkeypatch: pytest.MonkeyPatch) -> None:
    """Environment inherited by the kernel: headless matplotlib, no debugger noise."""
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")


def run_notebook(path: Path, cwd: Path, timeout: int = CELL_TIMEOUT):
    """Execute the notebook at ``path`` with cwd ``cwd``; return the executed notebook.

    Raises:
        NotebookFailure: a cell raised or timed out (message: notebook, cell index, the
            cell's source, error name, value and traceback without colour codes).
    """
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        kernel_name=KERNEL_NAME,
        timeout=timeout,
        startup_timeout=STARTUP_TIMEOUT,
        resources={"metadata": {"path": str(cwd)}},
        allow_errors=False,
    )
    try:
        client.execute()
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as e:
        raise NotebookFailure(_describe_failure(path, nb, e), nb) from None
    return nb


def _describe_failure(path: Path, nb, error: Exception) -> str:
    """Name the failing cell (index among all cells); nbclient's message has its source."""
    code_cells = [(i, c) for i, c in enumerate(nb.cells) if c.cell_type == "code"]
    failing = [i for i, c in code_cells
               if any(out.get("output_type") == "error" for out in c.get("outputs", []))]
    if not failing:  # a timeout or a dead kernel (segfault): the last cell that started
        failing = [i for i, c in code_cells if c.get("execution_count") is not None]
    where = f"cell {failing[-1]}" if failing else "a cell"
    return f"{path.name}: {where} failed\n" + ANSI.sub("", str(error))


def _write_notebook(path: Path, sources: list[str]) -> Path:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(s) for s in sources]
    nbformat.write(nb, path)
    return path


def _stream_text(nb) -> str:
    return "".join(
        out.get("text", "")
        for cell in nb.cells
        for out in cell.get("outputs", [])
        if out.get("output_type") == "stream"
    )


@pytest.fixture(scope="session")
def kernel_python(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Run one probe notebook once: the kernel is this interpreter, and a broken cell fails.

    The check is on ``sys.prefix`` (the virtualenv), ``sys.executable`` and the kernel's
    cwd and MPLBACKEND, so a "python3" kernelspec that points elsewhere (a user-wide
    kernel.json, a system python) is caught before any notebook runs. The same kernel start
    then runs a failing cell (the runner must fail it, naming the cell and the error) and a
    cell after it (which must not run); the failure message is returned as ``"failure"``.
    """
    mp = pytest.MonkeyPatch()
    _kernel_env(mp)
    try:
        tmp = tmp_path_factory.mktemp("kernel_check")
        path = _write_notebook(
            tmp / "broken.ipynb",
            [
                "import os, sys\n"
                "print('prefix=' + sys.prefix)\n"
                "print('executable=' + sys.executable)\n"
                "print('cwd=' + os.getcwd())\n"
                "print('mpl=' + os.environ.get('MPLBACKEND', ''))",
                "x = 1",
                "assert x == 2, 'x is not two'",
                "print('never runs')",
            ],
        )
        with pytest.raises(NotebookFailure) as failed:
            run_notebook(path, tmp, timeout=120)
    finally:
        mp.undo()
    nb = failed.value.notebook
    assert not nb.cells[3].get("outputs") and nb.cells[3].get("execution_count") is None
    info = dict(
        line.split("=", 1) for line in _stream_text(nb).splitlines() if "=" in line
    )
    assert os.path.realpath(info["prefix"]) == os.path.realpath(sys.prefix), (
        f"the {KERNEL_NAME!r} kernel runs {info['executable']} (prefix {info['prefix']}), "
        f"not this interpreter {sys.executable} (prefix {sys.prefix})"
    )
    assert os.path.realpath(info["executable"]) == os.path.realpath(sys.executable)
    assert Path(info["cwd"]).resolve() == tmp.resolve()
    assert info["mpl"] == "Agg"
    info["failure"] = str(failed.value)
    return info


def test_kernel_is_this_python(kernel_python: dict[str, str]) -> None:
    assert os.path.realpath(kernel_python["prefix"]) == os.path.realpath(sys.prefix)


def test_failing_cell_fails_with_its_error(kernel_python: dict[str, str]) -> None:
    """The runner cannot pass a broken notebook: the error names the cell and the exception."""
    message = kernel_python["failure"]
    assert "broken.ipynb: cell 2 failed" in message
    assert "AssertionError" in message and "x is not two" in message
    assert "assert x == 2" in message  # the failing cell's source
    assert "\x1b[" not in message


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path: Path, monkeypatch, kernel_python) -> None:
    _kernel_env(monkeypatch)
    try:
        nb = run_notebook(path, NOTEBOOK_DIR)
    except NotebookFailure as e:
        pytest.fail(str(e), pytrace=False)
    executed = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]
    assert executed and all(c.get("execution_count") for c in executed)
