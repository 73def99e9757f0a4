"""``fault-tolerance view``: show a robot in the browser with meshcat, or export HTML."""

from __future__ import annotations

import argparse
from typing import Any

from fault_tolerance.cli.common import (
    add_q_arguments,
    add_source_arguments,
    check_degrees,
    count,
    joint_names,
    load_from_args,
    parse_names,
    q_from_args,
    warn,
)
from fault_tolerance.errors import InputError

EPILOG = """colours:
  red     failed joints (--failed) and the worst-case set of --worst F failures
  orange  critical joints (rho = 0 when one fails alone)
  blue    working joints; grey links; dark grey base; green tool
  (the key with the joint names is printed to stderr)

examples:
  fault-tolerance view table2-7r --failed joint3 --html table2.html
  fault-tolerance view table4-8r --worst 2 --html table4.html
  fault-tolerance view panda --q 0,-0.5,0,-2,0,1.6,0.8 --failed panda_joint4
  fault-tolerance view table1-gsp7 --failed strut2 --no-open --port 7010

Without --html the viewer serves on 127.0.0.1 only (the URL is printed on stdout)
until Ctrl-C. With --html it writes one standalone file (no server, no network needed).
"""


def register(subparsers: Any) -> None:
    """Add the ``view`` subcommand."""
    p = subparsers.add_parser(
        "view",
        help="show a robot in the browser (meshcat), failed and critical joints coloured",
        description="Show a robot in the browser with meshcat: a DH arm with generated "
        "geometry, a URDF robot with its meshes, or a Gough-Stewart platform from its "
        "struts; failed joints red, critical joints orange.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_source_arguments(p)
    add_q_arguments(p)
    p.add_argument("--failed", metavar="NAMES",
                   help="comma-separated failed joints, names or numbers 1..n (drawn red)")
    p.add_argument(
        "--worst", metavar="F", type=count, help="draw the worst-case set of F failures red"
    )
    p.add_argument("--html", metavar="FILE", help="write a standalone HTML file and exit")
    p.add_argument("--no-open", action="store_true", help="do not open a web browser")
    p.add_argument(
        "--port", type=count, help="HTTP port on 127.0.0.1 (default: first free from 7000)"
    )
    p.add_argument("--grid", action="store_true", help="show meshcat's grid")
    p.set_defaults(func=run, needs_stdout=lambda args: args.html is None)  # the URL


def run(args: argparse.Namespace) -> int:
    """Run ``view``; returns the exit code."""
    from fault_tolerance.viewer import view
    from fault_tolerance.viewer.export import check_html_path
    from fault_tolerance.viewer.server import bind_loopback

    check_degrees(args, {"--q Q1,...,Qn": args.q})
    if args.html is not None:
        check_html_path(args.html)
    elif args.port is not None:
        # fail before loading anything when the port is taken
        for s in bind_loopback(args.port):
            s.close()
    failed = _failed_names(args.failed)
    mech = load_from_args(args)
    failed = joint_names(failed, mech.joint_names, "--failed")  # numbers 1..n as names
    q = q_from_args(mech, args)
    if args.html is not None:
        view(mech, q, failed=failed, worst=args.worst, html=args.html, grid=args.grid)
        _warn_structural(mech, args.worst)
        return 0
    import signal
    import sys

    from fault_tolerance.viewer import serve
    from fault_tolerance.viewer.view import run_server

    server = serve(mech, q, failed=failed, worst=args.worst, port=args.port, grid=args.grid)
    _warn_structural(mech, args.worst)
    previous = _stop_on_sigterm()
    try:
        run_server(server, open_browser=not args.no_open, url_stream=sys.stdout)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def _failed_names(text: str | None) -> tuple[str, ...]:
    """--failed as names, each once (a joint named twice is refused)."""
    names = parse_names(text) or []
    twice = sorted({n for n in names if names.count(n) > 1}, key=names.index)
    if twice:
        raise InputError(f"--failed names {', '.join(twice)} more than once; give each failed "
                         "joint once")
    return tuple(names)


def _warn_structural(mech: Any, worst: int | None) -> None:
    """Warn that --worst F with F > r marks one of many sets, every one with rho = 0."""
    if worst is None or not 1 <= mech.r < worst <= mech.n:
        return
    warn(f"every set of {worst} joints has rho = 0 (f = {worst} > r = n - m = {mech.r}): "
         f"the red set is only one of them, not a worst case; give --worst <= {mech.r}")


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def _stop_on_sigterm() -> Any:
    """Let SIGTERM stop the server as cleanly as Ctrl-C does; returns the previous handler."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _raise_interrupt)
