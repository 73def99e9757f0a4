"""A Ctrl-C is never lost: an interrupt that Python would drop in a finalizer comes back."""

from __future__ import annotations

import _thread
import contextlib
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
