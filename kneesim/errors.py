"""The one exception family for mistakes a user can fix (bad scenario, bad table, bad option).

The CLI turns these into one line on stderr and exit code 2; they never show a traceback.
Solver failures are not user errors: they are reported as a run status (see ``runner``).

Every message is one line of at most :data:`MAX_MESSAGE_CHARS` characters: line breaks
and control characters of user text are replaced, long paths are shortened in the middle
and a long message is cut at the end, both with an ellipsis.
"""

from __future__ import annotations

#: Longest message a user error carries [characters], file and key included.
MAX_MESSAGE_CHARS = 300
#: Longest file name kept in a message [characters]; longer ones lose their middle.
MAX_SOURCE_CHARS = 100
#: Longest dotted key kept in a message [characters].
MAX_KEY_CHARS = 80
#: Longest excerpt of an offending value quoted in a message [characters].
MAX_VALUE_CHARS = 60
ELLIPSIS = "..."


def one_line(text: object) -> str:
    """``text`` as a single printable line (line breaks and control characters -> space)."""
    return "".join(ch if ch.isprintable() else " " for ch in str(text))


def cut_end(text: object, limit: int) -> str:
    """One line of at most ``limit`` characters, cut at the end with an ellipsis."""
    line = one_line(text)
    if len(line) <= limit:
        return line
    return line[: max(limit - len(ELLIPSIS), 0)] + ELLIPSIS


def cut_middle(text: object, limit: int) -> str:
    """One line of at most ``limit`` characters, its middle replaced by an ellipsis.

    Used for paths, whose beginning and end (folder and file name) both matter.
    """
    line = one_line(text)
    if len(line) <= limit:
        return line
    keep = max(limit - len(ELLIPSIS), 2)
    head = keep // 2
    return line[:head] + ELLIPSIS + line[len(line) - (keep - head):]


def excerpt(value: object, limit: int = MAX_VALUE_CHARS) -> str:
    """A short ``repr`` of an offending value for a message (long values cut)."""
    if isinstance(value, str | bytes) and len(value) > 4 * limit:
        value = value[: 4 * limit]  # repr of a huge string is never built whole
    return cut_end(repr(value), limit)


class KneesimUserError(Exception):
    """A user-fixable input mistake: says where (file, key) and how to fix it."""

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.source = cut_middle(source, MAX_SOURCE_CHARS) if source else None
        self.key = cut_end(key, MAX_KEY_CHARS) if key else None
        where = ""
        if self.source:
            where = self.source
        if self.key:
            where = f"{where}: {self.key}" if where else self.key
        room = MAX_MESSAGE_CHARS - (len(where) + 2 if where else 0)
        self.detail = cut_end(message, room)
        super().__init__(f"{where}: {self.detail}" if where else self.detail)


class SolverFailure(Exception):
    """The integrator or the equilibrium solver gave up; carries how far it got."""

    def __init__(self, message: str, *, time_reached_s: float | None = None):
        self.time_reached_s = time_reached_s
        super().__init__(message)


#: What a numerical solve of a single run may raise besides :class:`SolverFailure`
#: (non-finite residuals, a singular matrix, an overflow): the case is recorded as failed.
#: ``numpy.linalg.LinAlgError`` is a ``ValueError``.
NUMERICAL_FAILURES = (SolverFailure, ArithmeticError, ValueError)


class WatchdogStop(BaseException):
    """Base of the wall-clock watchdog's exception (``kneesim.study.interrupts``), defined
    here so that every layer can tell a stopped task from a failed one.

    A ``BaseException``, like ``KeyboardInterrupt``, so that library code catching
    ``Exception`` (an optimiser's fallback, a progress printer) cannot swallow it.
    """


#: Links of ``__cause__`` / ``__context__`` followed to find the watchdog's exception.
MAX_EXCEPTION_CHAIN = 8


def stopped_by_watchdog(exc: BaseException) -> bool:
    """Whether ``exc`` is the watchdog's exception, or wraps it (numba's SystemError when it
    landed as a compiled function returned)."""
    seen = 0
    while exc is not None and seen < MAX_EXCEPTION_CHAIN:
        if isinstance(exc, WatchdogStop):
            return True
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return False
