"""The viewer's entry points: :func:`view`, :func:`scene` (standalone HTML) and :func:`serve`."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.printable import visible
from fault_tolerance.io.files import pending_outputs
from fault_tolerance.viewer import export
from fault_tolerance.viewer.marks import JointMarks, compute_marks
from fault_tolerance.viewer.scene import SceneInfo, populate
from fault_tolerance.viewer.server import ViewerServer


@dataclass(frozen=True, eq=False)
class ViewScene:
    """A mechanism drawn as one standalone HTML page (meshcat's static export).

    In a notebook, a ViewScene renders inline (an ``<iframe srcdoc>``, no server).

    Attributes:
        mechanism: the mechanism shown.
        q: its configuration, shape (n,) (radians and metres).
        marks: the failed, worst-case and critical joints.
        info: what was drawn and the camera.
        html: the standalone page (the viewer's JavaScript inlined, no network needed).
        path: the file the page was written to, or None.
    """

    mechanism: Any
    q: np.ndarray
    marks: JointMarks
    info: SceneInfo
    html: str
    path: Path | None = None

    @property
    def legend(self) -> str:
        """The colour key (the text printed to stderr)."""
        return self.marks.legend(self.info.extra)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the page to ``path`` (.html) atomically and return the path."""
        return export.write_html(path, self.html)

    def iframe(self, height: int = 420) -> str:
        """The page in an ``<iframe srcdoc>`` for inline display."""
        return export.iframe(self.html, height)

    def _repr_html_(self) -> str:
        return self.iframe()

    def __repr__(self) -> str:
        """A short description (the page itself is large)."""
        red = ", ".join(self.marks.red) or "none"
        return f"<ViewScene {self.mechanism.name}: red {red}; {len(self.html)} bytes of HTML>"


def _mechanism(source_or_mechanism: Any, load_kwargs: dict) -> Any:
    from fault_tolerance.robot.loaders import load
    from fault_tolerance.robot.mechanism import Mechanism
    from fault_tolerance.robot.spec import check_no_load_options

    if isinstance(source_or_mechanism, Mechanism):
        check_no_load_options(source_or_mechanism, **{k: True for k in load_kwargs})
        return source_or_mechanism
    return load(source_or_mechanism, **load_kwargs)


def _prepare(source_or_mechanism: Any, q: Any, failed: Sequence[str | int], worst: int | None,
             load_kwargs: dict) -> tuple[Any, np.ndarray, JointMarks]:
    mech = _mechanism(source_or_mechanism, load_kwargs)
    if mech.source == "jacobian":
        from fault_tolerance.errors import ViewerError

        raise ViewerError(
            f"{mech.name} is a Jacobian matrix and has no geometry to draw; view a DH "
            "table, a strut table, a URDF or an example-robot-data robot"
        )
    qv = mech.check_q(q)
    if isinstance(failed, (str, int)):
        failed = [failed]
    marks = compute_marks(mech, qv, tuple(failed), worst)
    return mech, qv, marks


def scene(source_or_mechanism: Any, q: Any = None, *, failed: Sequence[str | int] = (),
          worst: int | None = None, grid: bool = False, **load_kwargs: Any) -> ViewScene:
    """Draw a mechanism into a standalone HTML page (no server, no network).

    Args:
        source_or_mechanism: a :class:`~fault_tolerance.robot.mechanism.Mechanism`, or a source
            for :func:`~fault_tolerance.robot.loaders.load` (file or robot name).
        q: configuration (n,), radians and metres; None: the nominal one.
        failed: failed joint names (or 0-based column indices), drawn red.
        worst: F: draw the worst-case set of F failures red.
        grid: show meshcat's grid.
        **load_kwargs: options of :func:`~fault_tolerance.robot.loaders.load` (tip, joints, ...).

    Raises:
        JointNotFound: an unknown joint in ``failed``.
        ViewerError: the source has no geometry (a Jacobian matrix).
    """
    mech, qv, marks = _prepare(source_or_mechanism, q, failed, worst, load_kwargs)
    vis = export.recording_visualizer()
    info = populate(vis, mech, qv, marks, grid=grid)
    page = export.finish_html(
        vis.static_html(), f"{mech.name} - fault-tolerance", marks.legend_html(info.extra)
    )
    return ViewScene(mech, qv, marks, info, page)


def serve(source_or_mechanism: Any, q: Any = None, *, failed: Sequence[str | int] = (),
          worst: int | None = None, port: int | None = None, open_browser: bool = False,
          grid: bool = False, **load_kwargs: Any) -> ViewerServer:
    """Serve a mechanism on 127.0.0.1 and return the running server (call ``close()``).

    The port is bound before the mechanism is loaded, so a port in use fails at once.

    Args:
        source_or_mechanism: a Mechanism or a source for :func:`~fault_tolerance.load`.
        q: configuration (n,); None: nominal.
        failed: failed joints (red).
        worst: F: mark the worst-case set of F failures red.
        port: HTTP port on 127.0.0.1 (None: the first free one from 7000; 0: any).
        open_browser: open the page in the default browser.
        grid: show meshcat's grid.
        **load_kwargs: options of :func:`~fault_tolerance.robot.loaders.load`.

    Raises:
        ViewerError: the port is in use, or the source has no geometry.
    """
    server = ViewerServer(port)
    try:
        mech, qv, marks = _prepare(source_or_mechanism, q, failed, worst, load_kwargs)
        server.info = populate(server.visualizer, mech, qv, marks, grid=grid)
        server.mechanism, server.marks = mech, marks
    except BaseException:
        server.close()
        raise
    if open_browser:
        server.open_browser()
    return server


def in_notebook() -> bool:
    """True inside a Jupyter kernel (where :func:`view` renders inline)."""
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    try:
        ip = shell.get_ipython()
    except AttributeError:
        return False
    return ip is not None and "IPKernelApp" in getattr(ip, "config", {})


def view(source_or_mechanism: Any, q: Any = None, *, failed: Sequence[str | int] = (),
         worst: int | None = None, html: str | os.PathLike | None = None,
         open_browser: bool = True, port: int | None = None, grid: bool = False,
         **load_kwargs: Any) -> ViewScene | None:
    """Show a mechanism in the browser with meshcat.

    - ``html=path``: write one standalone HTML file and return its :class:`ViewScene`.
    - In a Jupyter notebook (no ``html``): return a :class:`ViewScene`, which renders
      inline as an ``<iframe srcdoc>`` (no live server).
    - Otherwise: serve on 127.0.0.1 (see :func:`serve`), print the URL, open a browser
      unless ``open_browser`` is False, and block until Ctrl-C; returns None.

    The colour key and the URL are printed to stderr (stdout stays free, for ``--json``).

    Args:
        source_or_mechanism: a Mechanism or a source for :func:`~fault_tolerance.load`.
        q: configuration (n,), radians and metres; None: nominal.
        failed: failed joint names (or 0-based indices), drawn red.
        worst: F: draw the worst-case set of F failures (from the analysis) red.
        html: write a standalone page here instead of serving.
        open_browser: open the served page in the default browser.
        port: HTTP port on 127.0.0.1 (None: the first free one from 7000).
        grid: show meshcat's grid.
        **load_kwargs: options of :func:`~fault_tolerance.robot.loaders.load` (tip, joints, task,
            package_dirs, ...).
    """
    if html is not None:
        target = export.check_html_path(html)
        result = scene(source_or_mechanism, q, failed=failed, worst=worst, grid=grid,
                       **load_kwargs)
        path = result.save(target)
        print(result.legend, file=sys.stderr)
        if pending_outputs() is None:  # else the command line says so once it is renamed
            print(f"wrote {path}", file=sys.stderr)
        return ViewScene(result.mechanism, result.q, result.marks, result.info, result.html,
                         path)
    if in_notebook():
        return scene(source_or_mechanism, q, failed=failed, worst=worst, grid=grid,
                     **load_kwargs)
    server = serve(source_or_mechanism, q, failed=failed, worst=worst, port=port,
                   open_browser=False, grid=grid, **load_kwargs)
    run_server(server, open_browser=open_browser)
    return None


def run_server(server: ViewerServer, *, open_browser: bool = True, url_stream: Any = None
               ) -> None:
    """Print the key and the URL, open a browser, serve until Ctrl-C, then close the server.

    Args:
        server: a server from :func:`serve`.
        open_browser: open the page in the default browser.
        url_stream: where the bare URL line goes (default: stderr, with the messages; the
            ``view`` command prints it on stdout).
    """
    try:
        if server.marks is not None:
            print(server.marks.legend(server.info.extra), file=sys.stderr)
        print(server.url, file=url_stream or sys.stderr, flush=True)
        name = server.mechanism.name if server.mechanism is not None else "the scene"
        print(f"serving {visible(name)} on {server.url} (Ctrl-C to stop)", file=sys.stderr,
              flush=True)
        if open_browser and not server.open_browser():
            print("no web browser found; open the URL above", file=sys.stderr)
        server.serve_forever()
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    finally:
        server.close()
