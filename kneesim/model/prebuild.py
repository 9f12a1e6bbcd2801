"""Compiling kneesim's numba kernels in parallel processes, at the first use of a version.

Without a numba cache, the first run of a version compiles about seventy specialisations,
one after the other: 40-50 s on the 2-core machine (docs/speed.md, "Start-up"). Most of that
work falls into two independent parts (:mod:`kneesim.model.prebuild_parts`):

* the right-hand side (:func:`kneesim.model.kernel._evaluate`, with the contact search it
  inlines and calls) of the two-body knee (the nervous leg, the drawer test, the static
  equilibria) and of the three-body knee with the patella (the knee extension);
* the integrator loops, the record functions and the model records' constructors, which
  call the right-hand side through its address (:mod:`kneesim.model.state`), so they
  compile without it.

:func:`ensure_built` runs when a process builds its first model record. If this version's
kernels were never built here, it compiles the parts in child processes at once, at most
one per core, each writing numba's cache. The process then loads every kernel from the
cache, as every later process does. A marker beside the cache (:data:`MARKER`) says the
build was done. A lock file (:data:`LOCK`) makes processes that start together (test
workers, a sweep's workers) wait for one build instead of each compiling everything.

On one core, on a platform without ``fcntl`` (Windows), or with ``KNEESIM_PARALLEL_BUILD=0``,
numba compiles each kernel when it is first called, as before. A failed or interrupted build
costs only time: what it did not compile is compiled when first called, and the marker
records what failed.

The build also makes results the same in every process. numba's in-memory machine code of
a function compiled together with its callees is not always the object code it writes to
the cache: a knee-extension sweep run by a process that had compiled the kernels itself
differed from the same sweep run by processes that loaded them, by 1e-12 relative in its
first samples and up to 5e-6 in its fibre forces. With the build, every process loads the
kernels from the cache, including the first, so a sweep gives the same numbers whichever
executor runs it on a machine's first run too.
"""

from __future__ import annotations

import logging
import os
import subprocess
import sys
import time
from pathlib import Path

from kneesim._cache import PACKAGE_ROOT, kernel_cache_dir, kneesim_version, source_digest

ENVIRONMENT = "KNEESIM_PARALLEL_BUILD"
"""Set to ``0`` to leave every kernel to numba's compilation at its first call."""
MARKER = "parallel-build.done"
"""File beside the cache written when a build has run (its text: what it took, what failed)."""
LOCK = "parallel-build.lock"
"""File whose lock (``fcntl.flock``) one building process holds."""
TIMEOUT_S = 900.0
"""Longest wait for the child processes [s] (they take ~30 s on the 2-core machine); past it
they are stopped and the kernels they did not compile are compiled when first called."""

#: The parts of the build (:mod:`kneesim.model.prebuild_parts`), each compiled in a child
#: process of its own.
UNITS = ("right-hand sides", "loops and records")

_LOG = logging.getLogger(__name__)
_checked = False


def cache_directory() -> Path:
    """Where the marker and the lock are kept: kneesim's kernel cache directory, or, when
    ``NUMBA_CACHE_DIR`` is set (numba then caches everything there), a directory in it
    named after kneesim's version and source digest."""
    from numba.core import config  # imported already: a model record is being built

    if config.CACHE_DIR:
        return Path(config.CACHE_DIR) / f"kneesim-{kneesim_version()}-{source_digest()}"
    return kernel_cache_dir()


def ensure_built() -> None:
    """Compile the kernels in parallel processes if this version has never been built here
    (module docstring); the first call in a process checks, later calls return at once."""
    global _checked
    if _checked:
        return
    _checked = True
    if os.environ.get(ENVIRONMENT, "1") == "0" or (os.cpu_count() or 1) < 2:
        return
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        return
    directory = cache_directory()
    marker = directory / MARKER
    if marker.exists():
        return
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock = open(directory / LOCK, "a")  # noqa: SIM115 - held across the build
    except OSError:  # an unwritable cache: numba compiles as it can
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not marker.exists():
            marker.write_text(_build_in_parallel())


def _build_in_parallel() -> str:
    """Run every part in a child process of its own, at most one per core at a time;
    returns the marker's text."""
    workers = min(len(UNITS), os.cpu_count() or 1)
    if sys.stderr.isatty():
        print(f"kneesim: first use of this version: compiling its numba kernels in {workers} "
              "processes (about half a minute; later runs load them)", file=sys.stderr)  # fmt: skip
    environment = {**os.environ, ENVIRONMENT: "0"}
    start = time.perf_counter()
    pending, running, failures = list(UNITS), [], []
    try:
        while pending or running:
            while pending and len(running) < workers:
                name = pending.pop(0)
                code = (f"import sys; sys.path.insert(0, {str(PACKAGE_ROOT.parent)!r}); "
                        "from kneesim.model.prebuild_parts import build; "
                        f"build({name!r})")  # fmt: skip
                running.append((name, subprocess.Popen(
                    [sys.executable, "-c", code], env=environment,
                    stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)))  # fmt: skip
            name, process = running[0]  # kept in the list, so an interrupt stops it too
            left = max(TIMEOUT_S - (time.perf_counter() - start), 1.0)
            try:
                _, errors = process.communicate(timeout=left)
            except subprocess.TimeoutExpired:
                process.kill()
                _, errors = process.communicate()
                errors = f"stopped after {TIMEOUT_S:.0f} s"
            running.pop(0)
            if process.returncode:
                last = (errors or "").strip().splitlines()[-1:] or ["no message"]
                failures.append(f"{name}: exit {process.returncode}: {last[0]}")
    finally:
        for _, process in running:
            if process.poll() is None:
                process.kill()
                process.wait()
    took = time.perf_counter() - start
    for failure in failures:
        _LOG.warning("parallel kernel build: %s (compiled at first call instead)", failure)
    summary = f"built in {took:.1f} s by {workers} processes"
    return "\n".join([summary, *failures]) + "\n"
