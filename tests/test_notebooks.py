"""Execute every notebooks/*.ipynb so the notebooks never rot.

One test case per notebook, named by its file stem (``pytest -k 01_analyze`` selects one).
The kernel is ipykernel's "python3" started with this interpreter (checked first, in the same
kernel), cwd = notebooks/, MPLBACKEND=Agg, and each cell has a timeout. A cell that raises
fails the case with the notebook name, the cell number, its source and the traceback.

One kernel runs every notebook (a kernel start and the imports of numpy, Pinocchio and
matplotlib cost about 1.5 CPU-s, and there are seven notebooks; the module is one
pytest-xdist group, so one worker runs it all). Before each notebook the kernel's namespace
is cleared (``%reset -f``: a notebook that forgets an import or uses a name another defined
still fails, see ``test_names_do_not_leak_between_notebooks``), its cwd is set back and open
matplotlib figures are closed (:func:`fresh_namespace`); a kernel that died is restarted.
The kernel's CPU time is charged, in ``--cpu-durations``, to the test that ends the module.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

from jupyter_core.utils import run_sync  # noqa: E402
from nbclient.exceptions import (  # noqa: E402
    CellExecutionError,
    CellTimeoutError,
    DeadKernelError,
)

from tests.helpers import ROOT  # noqa: E402

# slow: a kernel start and every example; one group: one pytest-xdist worker runs them all in
# its one kernel (see the module docstring)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("notebooks")]

NOTEBOOK_DIR = ROOT / "notebooks"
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


RESET = """\
%reset -f
import os as _os
_os.chdir({cwd!r})
del _os
import sys as _sys
if "matplotlib.pyplot" in _sys.modules:
    _sys.modules["matplotlib.pyplot"].close("all")
del _sys
"""


def _client(nb, km=None, timeout: int = CELL_TIMEOUT, cwd: Path | None = None):
    return nbclient.NotebookClient(
        nb,
        km=km,
        kernel_name=KERNEL_NAME,
        timeout=timeout,
        startup_timeout=STARTUP_TIMEOUT,
        resources={"metadata": {"path": str(cwd)}} if cwd is not None else {},
        allow_errors=False,
    )


#: Kernel starts tried before a notebook test errors (each with fresh ports).
KERNEL_ATTEMPTS = 3


def start_kernel(cwd: Path):
    """A running "python3" kernel (nbclient's asynchronous ``KernelManager``) with cwd ``cwd``.

    nbclient notices a kernel that dies mid-cell only through an asynchronous manager, so
    the kernel is started the way nbclient starts its own.
    """
    for attempt in range(KERNEL_ATTEMPTS):
        client = _client(nbformat.v4.new_notebook(), cwd=cwd)
        km = client.create_kernel_manager()
        try:
            client.start_new_kernel()
            return km
        except RuntimeError:  # "Kernel died before replying": a port it was given was taken
            # by another process before the kernel bound it (jupyter_client picks the ports,
            # then the kernel binds them; seen once beside the Dask tests of the other worker)
            with contextlib.suppress(Exception):
                run_sync(km.shutdown_kernel)(now=True)
            if attempt == KERNEL_ATTEMPTS - 1:
                raise
    raise AssertionError("unreachable: the last attempt returns or raises")


def stop_kernel(km) -> None:
    """Shut the kernel of :func:`start_kernel` down."""
    run_sync(km.shutdown_kernel)(now=True)


def _execute(client) -> None:
    """Execute ``client``'s notebook in its ``km``, then close its channels (the kernel runs on)."""
    try:
        client.execute()
    finally:
        if client.kc is not None:
            client.kc.stop_channels()


def fresh_namespace(km, cwd: Path) -> None:
    """Clear the user namespace of the running kernel ``km`` and set its cwd to ``cwd``.

    A kernel that died (a notebook killed it) is restarted first.
    """
    if not run_sync(km.is_alive)():
        run_sync(km.restart_kernel)(now=True)
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(RESET.format(cwd=str(cwd)))]
    try:
        _execute(_client(nb, km=km, timeout=60))
    except (CellExecutionError, CellTimeoutError, DeadKernelError) as e:
        raise NotebookFailure(f"resetting the kernel failed: {ANSI.sub('', str(e))}") from None


def run_notebook(path: Path, cwd: Path, timeout: int = CELL_TIMEOUT, km=None):
    """Execute the notebook at ``path`` with cwd ``cwd``; return the executed notebook.

    ``km``: a running kernel (:func:`start_kernel`) to execute in, after
    :func:`fresh_namespace`; by default a new kernel is started and shut down.

    Raises:
        NotebookFailure: a cell raised or timed out (message: notebook, cell index, the
            cell's source, error name, value and traceback without colour codes).
    """
    nb = nbformat.read(path, as_version=4)
    if km is not None:
        fresh_namespace(km, cwd)
    client = _client(nb, km=km, timeout=timeout, cwd=cwd)
    try:
        if km is None:
            client.execute()  # starts and shuts down its own kernel
        else:
            _execute(client)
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


@pytest.fixture(scope="module")
def kernel():
    """One running "python3" kernel for the module (cwd notebooks/, MPLBACKEND=Agg)."""
    mp = pytest.MonkeyPatch()
    _kernel_env(mp)
    try:
        km = start_kernel(NOTEBOOK_DIR)
    finally:
        mp.undo()
    try:
        yield km
    finally:
        stop_kernel(km)


@pytest.fixture(scope="module")
def kernel_python(kernel, tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Run one probe notebook first: the kernel is this interpreter, and a broken cell fails.

    The check is on ``sys.prefix`` (the virtualenv), ``sys.executable`` and the kernel's
    cwd and MPLBACKEND, so a "python3" kernelspec that points elsewhere (a user-wide
    kernel.json, a system python) is caught before any notebook runs. The same kernel then
    runs a failing cell (the runner must fail it, naming the cell and the error) and a
    cell after it (which must not run); the failure message is returned as ``"failure"``.
    The notebooks run in this kernel afterwards, each after :func:`fresh_namespace`.
    """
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
    with pytest.raises(NotebookFailure) as failed:  # its environment is the kernel's start
        run_notebook(path, tmp, timeout=120, km=kernel)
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
def test_notebook_runs(path: Path, kernel, kernel_python) -> None:
    try:
        nb = run_notebook(path, NOTEBOOK_DIR, km=kernel)
    except NotebookFailure as e:
        pytest.fail(str(e), pytrace=False)
    executed = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]
    assert executed and all(c.get("execution_count") for c in executed)


def test_names_do_not_leak_between_notebooks(kernel, kernel_python, tmp_path: Path) -> None:
    """The shared kernel is reset: a name one notebook defines is unknown to the next."""
    first = _write_notebook(tmp_path / "first.ipynb", ["leaked = 1", "import os\nos.chdir('/')"])
    run_notebook(first, tmp_path, km=kernel)
    second = _write_notebook(tmp_path / "second.ipynb", ["import os\nprint(os.getcwd())",
                                                          "leaked"])
    with pytest.raises(NotebookFailure) as failed:
        run_notebook(second, tmp_path, km=kernel)
    assert "NameError" in str(failed.value) and "leaked" in str(failed.value)
    assert Path(_stream_text(failed.value.notebook).strip()).resolve() == tmp_path.resolve()


def test_a_dead_kernel_fails_its_notebook_and_is_restarted(kernel, kernel_python,
                                                            tmp_path: Path) -> None:
    """A notebook that kills the shared kernel fails alone; the next one runs."""
    dying = _write_notebook(tmp_path / "dying.ipynb", ["import os\nos._exit(1)"])
    with pytest.raises(NotebookFailure, match="dying.ipynb"):
        run_notebook(dying, tmp_path, timeout=60, km=kernel)
    after = _write_notebook(tmp_path / "after.ipynb", ["print(6 * 7)"])
    assert _stream_text(run_notebook(after, tmp_path, km=kernel)).strip() == "42"
