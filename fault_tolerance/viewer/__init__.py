"""Viewing arms and platforms in the browser with meshcat (``fault-tolerance view``).

- :func:`view`: serve on 127.0.0.1 until Ctrl-C, write a standalone HTML file
  (``html=``), or render inline in a notebook.
- :func:`scene`: the standalone page as a :class:`ViewScene` (no server).
- :func:`serve`: a running :class:`ViewerServer` handle (``url``, ``port``, ``close()``).
- :func:`self_motion_scene`: an arm moving along its self-motion (``smm --html``).
"""

from __future__ import annotations

from fault_tolerance.viewer.animation import self_motion_scene
from fault_tolerance.viewer.marks import JointMarks, compute_marks
from fault_tolerance.viewer.server import ViewerServer, start_server
from fault_tolerance.viewer.view import ViewScene, in_notebook, run_server, scene, serve, view

__all__ = [
    "JointMarks",
    "ViewScene",
    "ViewerServer",
    "compute_marks",
    "in_notebook",
    "run_server",
    "scene",
    "self_motion_scene",
    "serve",
    "start_server",
    "view",
]
