"""Stopping work: Ctrl-C during a single run, and the wall-clock watchdog.

Ctrl-C: stop, keep what was written, mark it, exit 130. The compiled integrators call back
into Python for progress; a ``KeyboardInterrupt`` raised inside such a callback reaches the
caller wrapped in a ``SystemError``. So SIGINT is recorded by a handler, and either
exception counts as an interrupt only if it was. A ``KeyboardInterrupt`` raised where
Python cannot propagate it (a weakref or ``__del__`` callback) would be printed as an
"Exception ignored" traceback; during the run such an interrupt is silenced instead, and
the recorded request stops the run at the next progress report (:func:`check_requested`).

Watchdog: :func:`time_limit` stops the work of one thread once it has run a stated
wall-clock time (:mod:`kneesim.config.limits` derives the default from the work estimate).
A sweep gives each case its own limit (:func:`kneesim.study.worker.run_task_limited`); a
single run has one limit for the whole run (:func:`run_interruptible`): the result file
keeps its finished cases and gets ``status: failed`` with the reason, and the command
exits 1.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TypeVar

from numba.core import event as numba_event

from kneesim.config.limits import TIME_LIMIT_ENV
from kneesim.errors import WatchdogStop, stopped_by_watchdog
from kneesim.output.hdf5 import mark_interrupted
from kneesim.output.result_files import rewrite_status, space_reserve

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


class TimedOut(Exception):
    """A single run passed its time limit; ``kept`` says whether a partial result was marked."""

    def __init__(self, output: Path, limit_s: float, kept: bool):
        self.output, self.limit_s, self.kept = output, limit_s, kept
        where = (f"; the finished part is kept in {output} (status: failed)" if kept
                 else "; no result was written")  # fmt: skip
        super().__init__(time_limit_message(limit_s) + where)


def _identity(path: Path) -> tuple[int, int] | None:
    """Inode and modification time of ``path`` (an atomic rewrite changes both)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def run_interruptible(run: Callable[[], T], output: Path, time_limit_s: float | None = None) -> T:
    """Call ``run``; on Ctrl-C mark the result at ``output`` interrupted, raise Interrupted.

    With ``time_limit_s`` the run is stopped by the watchdog once it has run that long
    [s]: the result is marked failed with the reason and :class:`TimedOut` is raised.
    Any other error (a full disk, a failed write) marks a result this run began and left
    ``running`` as failed with the reason, then propagates; some disk space is held back
    while the run writes so that this mark fits on a full disk
    (:func:`kneesim.output.result_files.space_reserve`).
    """
    output = Path(output)
    before = _identity(output)
    with space_reserve(output) as release:
        try:
            with time_limit(time_limit_s):
                return _run_interruptible(run, output)
        except BaseException as exc:
            release()
            if not stopped_by_watchdog(exc):
                if not isinstance(exc, Interrupted | KeyboardInterrupt) and (
                        _identity(output) != before):  # fmt: skip
                    rewrite_status(output, "failed", f"ended early: {exc}; the finished "
                                   "cases are kept")  # fmt: skip
                raise
    limit = float(time_limit_s) if time_limit_s is not None else math.inf
    kept = rewrite_status(output, "failed", time_limit_message(limit) + "; the finished cases "
                          "are kept")  # fmt: skip
    raise TimedOut(output, limit, kept)


def _run_interruptible(run: Callable[[], T], output: Path) -> T:
    hit = _REQUESTED
    hit.clear()

    def on_sigint(signum, frame):
        hit.set()
        raise KeyboardInterrupt

    def requested_interrupt(unraisable) -> bool:
        return hit.is_set() and isinstance(unraisable.exc_value, KeyboardInterrupt)

    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, on_sigint) if in_main else None
    if in_main:
        _UNRAISABLE_HANDLERS.append(requested_interrupt)
        _install_unraisable_hook()
    try:
        return run()
    except (KeyboardInterrupt, SystemError) as exc:
        if not hit.is_set() or stopped_by_watchdog(exc):
            raise
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)
            _UNRAISABLE_HANDLERS.remove(requested_interrupt)
    hit.clear()
    raise Interrupted(output, mark_interrupted(output))


# --- wall-clock watchdog -------------------------------------------------------------------


class TimeLimitExceeded(WatchdogStop):
    """Raised in a thread whose work ran past its time limit (see :func:`time_limit`)."""

    limit_s: float = math.inf

    def __str__(self) -> str:
        return time_limit_message(self.limit_s)


def time_limit_message(limit_s: float) -> str:
    """Why a case or run was stopped."""
    return (f"stopped by the watchdog after its wall-clock time limit of {limit_s:.3g} s "
            f"(set {TIME_LIMIT_ENV} to change it, 0 to turn it off)")  # fmt: skip


def _async_raise(thread_id: int, exc_type: type[BaseException] | None) -> None:
    """Raise ``exc_type`` in thread ``thread_id`` at its next bytecode; None clears it."""
    ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id),
                                               ctypes.py_object(exc_type)
                                               if exc_type is not None else None)  # fmt: skip


#: How often a watchdog due while numba compiles looks again [s]: a limit reached during
#: compilation (a worker's first case loads its kernels) stops the work at most this long
#: after the compiler is done; a look costs a timer thread, tens of microseconds.
COMPILE_POLL_S = 0.01


class _CompileClock(numba_event.Listener):
    """Wall-clock time this process has spent in numba's compiler lock (compiling, or
    loading kernels from the on-disk cache), and whether it is in it now."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth, self._since, self._total_s = 0, 0.0, 0.0

    def on_start(self, event) -> None:
        with self._lock:
            if self._depth == 0:
                self._since = time.perf_counter()
            self._depth += 1

    def on_end(self, event) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0:
                self._total_s += time.perf_counter() - self._since

    def read(self) -> tuple[float, bool]:
        """Seconds spent so far (the current stretch included) and whether compiling now."""
        with self._lock:
            ongoing = time.perf_counter() - self._since if self._depth else 0.0
            return self._total_s + ongoing, self._depth > 0


_COMPILE_CLOCK = _CompileClock()
numba_event.register("numba:compiler_lock", _COMPILE_CLOCK)


def numba_compile_time() -> tuple[float, bool]:
    """Seconds this process has spent in numba's compiler so far, and whether it is in it
    now (for time limits that must not count, or interrupt, compilation)."""
    return _COMPILE_CLOCK.read()


#: Delay before a watchdog's exception that landed in a finaliser is raised again [s]: time
#: for the unraisable hook to return (microseconds); the body runs at most this much longer.
REDELIVER_DELAY_S = 0.01

#: Watchdogs that have fired, by their exception type (each watchdog has its own), for
#: :func:`_on_unraisable`.
_FIRED: dict[type, _Watchdog] = {}
_FIRED_LOCK = threading.Lock()


def _redeliver_watchdog(unraisable) -> bool:
    """A watchdog's exception that landed in a finaliser or weakref callback, where Python
    cannot propagate it (it would print an "Exception ignored" traceback and the run would
    go on), is raised again in its thread; True if ``unraisable`` was one."""
    with _FIRED_LOCK:
        dog = _FIRED.get(type(unraisable.exc_value))
    if dog is None:
        return False
    dog.deliver_later()
    return True


#: What kneesim does with an exception Python could not propagate (``sys.unraisablehook``):
#: each handler returns True if it took the exception; the newest is asked first. The
#: watchdog's is permanent, a run's Ctrl-C handler lasts the run.
_UNRAISABLE_HANDLERS: list[Callable[[object], bool]] = [_redeliver_watchdog]


def _on_unraisable(unraisable) -> None:
    """kneesim's one ``sys.unraisablehook``: the handlers of :data:`_UNRAISABLE_HANDLERS`,
    then the hook that was installed before kneesim's (never kneesim's own, so that nested
    runs and watchdogs cannot chain the hook to itself)."""
    for handler in reversed(list(_UNRAISABLE_HANDLERS)):
        if handler(unraisable):
            return
    _on_unraisable.previous(unraisable)


def _install_unraisable_hook() -> None:
    """Put :func:`_on_unraisable` in place (again, if something replaced it since)."""
    with _FIRED_LOCK:
        if sys.unraisablehook is not _on_unraisable:
            _on_unraisable.previous = sys.unraisablehook
            sys.unraisablehook = _on_unraisable


class _Watchdog:
    """A timer that raises :class:`TimeLimitExceeded` in the thread that started it.

    Time in numba's compiler (compiling or loading a kernel) does not count, and the
    exception is never raised while numba compiles: an exception inside the compiler's
    callbacks would leave numba unable to run the kernel afterwards. An exception that
    lands in a finaliser (``__del__``, a weakref callback) cannot propagate from there; it
    is raised again, from another thread, once the finaliser has returned.
    """

    def __init__(self, limit_s: float):
        self.limit_s = limit_s
        self.fired = False
        self._thread_id = threading.get_ident()
        self._lock = threading.Lock()
        self._active = True
        self._exc = type("TimeLimitExceeded", (TimeLimitExceeded,), {"limit_s": limit_s})
        self._start = time.perf_counter()
        self._compile_at_start, _ = _COMPILE_CLOCK.read()
        _install_unraisable_hook()
        self._arm(limit_s)

    def _arm(self, delay_s: float) -> None:
        self._timer = threading.Timer(delay_s, self._fire)
        self._timer.daemon = True
        self._timer.start()

    def _fire(self) -> None:
        with self._lock:
            if not self._active:
                return
            compiled_s, compiling = _COMPILE_CLOCK.read()
            used = time.perf_counter() - self._start - (compiled_s - self._compile_at_start)
            if compiling or used < self.limit_s:
                self._arm(COMPILE_POLL_S if compiling else self.limit_s - used)
                return
            self.fired = True
            with _FIRED_LOCK:
                _FIRED[self._exc] = self
            _async_raise(self._thread_id, self._exc)

    def deliver_later(self) -> None:
        """Raise the exception again in the watchdog's thread, :data:`REDELIVER_DELAY_S`
        from now, from a timer thread: the caller (the unraisable hook, in that thread)
        returns first."""
        timer = threading.Timer(REDELIVER_DELAY_S, self._deliver)
        timer.daemon = True
        timer.start()

    def _deliver(self) -> None:
        with self._lock:
            if self._active:
                _async_raise(self._thread_id, self._exc)

    def stop(self) -> None:
        with self._lock:
            self._active = False
            self._timer.cancel()
            if self.fired:  # raised but perhaps not yet delivered: never let it escape later
                _async_raise(self._thread_id, None)
        with _FIRED_LOCK:
            _FIRED.pop(self._exc, None)


@contextlib.contextmanager
def time_limit(limit_s: float | None) -> Iterator[_Watchdog | None]:
    """Stop the body with :class:`TimeLimitExceeded` once it has run ``limit_s`` seconds.

    Works in any thread (the main thread, a process-pool worker, a Dask worker thread):
    the exception is raised in the thread at its next Python bytecode, so a compiled
    integrator is stopped when its current segment (one excitation period) returns; a
    segment is itself bounded by ``solver.max_steps``. Time numba spends compiling or
    loading kernels is not counted. ``None`` or ``inf``: no limit.
    """
    if limit_s is None or not math.isfinite(limit_s):
        yield None
        return
    dog = _Watchdog(max(float(limit_s), 0.0))
    try:
        yield dog
    finally:
        dog.stop()
