"""A Ctrl-C is never lost, and SIGTERM and SIGHUP stop a command as cleanly as Ctrl-C.

An interrupt that Python would drop in a finalizer comes back (:func:`keep_interrupts`).
By default SIGTERM and SIGHUP kill the process where it stands (exit status -15), leaving
a local Dask cluster's worker processes and semaphores to ``multiprocessing``'s resource
tracker ("leaked semaphore objects"); :func:`terminate_as_interrupt` raises
:class:`Terminated` (a KeyboardInterrupt) instead, so the command's ``finally`` blocks
close what it started, and the command line exits with 128 + the signal number.
"""

from __future__ import annotations

import _thread
import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from typing import Any

#: Seconds after a dropped interrupt at which it is delivered again (by then the finalizer
#: it landed in has returned; if it lands in another one, it is dropped and comes back again).
REDELIVER_AFTER = 0.05


@contextlib.contextmanager
def keep_interrupts() -> Iterator[None]:
    """While the command runs, deliver again a KeyboardInterrupt raised in a finalizer.

    A SIGINT whose Python handler happens to run inside a finalizer (a ``__del__`` or a
    weakref callback: numpy's ``NpzFile.__del__`` when the file scipy's Sobol sampler
    reads its direction numbers from is closed, say) raises KeyboardInterrupt there, and
    Python does not propagate an exception out of a finalizer: it hands it to
    ``sys.unraisablehook`` ("Exception ignored in ...") and goes on. The command then ran
    on, and ``search --starts 1e9`` for hours after a Ctrl-C. This hook drops the
    traceback and interrupts the main thread again :data:`REDELIVER_AFTER` seconds later
    (``_thread.interrupt_main``, as if the signal came once more: not from the hook
    itself, which runs inside the finalizer too). An interrupt still pending when the
    command ends is raised at the end of the block. Other unraisable exceptions go to the
    previous hook.
    """
    previous = sys.unraisablehook
    timers: list[threading.Timer] = []

    def hook(unraisable: Any) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            timer = threading.Timer(REDELIVER_AFTER, _thread.interrupt_main)
            timer.daemon = True
            timers.append(timer)
            timer.start()
            return
        previous(unraisable)

    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous
        for timer in timers:
            timer.cancel()
    if timers:  # the command ended before a dropped interrupt came back
        raise KeyboardInterrupt


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP arrived (raised like Ctrl-C's KeyboardInterrupt).

    Attributes:
        signum: the signal number.
    """

    def __init__(self, signum: int):
        self.signum = int(signum)
        super().__init__(signal.Signals(self.signum).name)

    @property
    def exit_code(self) -> int:
        """The shell's convention for a process ended by a signal: 128 + its number."""
        return 128 + self.signum


#: The signals that stop a command like Ctrl-C (those this platform has).
TERMINATING = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP")
                    if hasattr(signal, name))


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM and SIGHUP raise :class:`Terminated`.

    Only in the main thread (Python installs signal handlers there only); elsewhere, and
    for a signal whose handler is not the default (ignored with ``nohup``), nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, _frame: Any) -> None:
        raise Terminated(signum)

    saved = {}
    for sig in TERMINATING:
        if signal.getsignal(sig) is signal.SIG_DFL:
            saved[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, previous in saved.items():
            signal.signal(sig, previous)
