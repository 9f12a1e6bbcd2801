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


class Interrupted(Exception):
    """The run was interrupted; ``kept`` says whether a partial result was marked."""

    def __init__(self, output: Path, kept: bool):
        self.output, self.kept = output, kept
        super().__init__(f"interrupted; partial result kept in {output} (status: interrupted)"
                         if kept else "interrupted; no result was written")  # fmt: skip


def run_interruptible(run: Callable[[], T], output: Path) -> T:
    """Call ``run``; on Ctrl-C mark the result at ``output`` interrupted, raise Interrupted."""
    hit = threading.Event()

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
    raise Interrupted(output, mark_interrupted(output))
