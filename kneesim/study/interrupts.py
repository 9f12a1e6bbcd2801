"""Ctrl-C during a single run: stop, keep what was written, mark it, exit 130.

The compiled integrators call back into Python for progress; a ``KeyboardInterrupt``
raised inside such a callback reaches the caller wrapped in a ``SystemError``. So SIGINT
is recorded by a handler, and either exception counts as an interrupt only if it was.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from kneesim.output.hdf5 import mark_interrupted

T = TypeVar("T")
EXIT_INTERRUPTED = 130
#: Set by the SIGINT handler of :func:`run_interruptible` (cleared when it returns).
_REQUESTED = threading.Event()


def check_requested() -> None:
    """Raise KeyboardInterrupt if Ctrl-C was pressed but swallowed on the way.

    A serial sweep runs a case in this process; an interrupt inside its compiled
    integrator comes back as a failed case. Callers in plain Python (the progress
    reporter, between cases) call this to stop the sweep there.
    """
    if _REQUESTED.is_set():
        raise KeyboardInterrupt


class Interrupted(Exception):
    """The run was interrupted; ``kept`` says whether a partial result was marked."""

    def __init__(self, output: Path, kept: bool):
        self.output, self.kept = output, kept
        super().__init__(f"interrupted; partial result kept in {output} (status: interrupted)"
                         if kept else "interrupted; no result was written")  # fmt: skip


def run_interruptible(run: Callable[[], T], output: Path) -> T:
    """Call ``run``; on Ctrl-C mark the result at ``output`` interrupted, raise Interrupted."""
    hit = _REQUESTED
    hit.clear()

    def on_sigint(signum, frame):
        hit.set()
        raise KeyboardInterrupt

    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if in_main else None
    try:
        return run()
    except (KeyboardInterrupt, SystemError):
        if not hit.is_set():
            raise
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
    hit.clear()
    raise Interrupted(output, mark_interrupted(output))
