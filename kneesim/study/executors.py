"""Where the tasks of a sweep run: this process, a pool of processes, or a Dask cluster.

All three share one small contract: ``submit(task)``, then ``wait(timeout)`` returns the
records finished so far (possibly none, so a caller can refresh its progress display), and
``pending`` counts what is still out. Tasks and records are the picklable dataclasses of
:mod:`kneesim.study.worker`; a task's own failures come back as failed records.

Each executor is given the knee of the sweep, or the knees of a sweep over parameters by
name (every worker holds all of them; a task names its own, see
:func:`kneesim.study.worker.knee_for`).

* :class:`InProcessExecutor` (``workers=1``): runs each task on ``wait``; the reference for
  "identical to serial".
* :class:`ProcessExecutor` (local, ``workers>1``): long-lived worker processes
  (``forkserver`` start method where the platform has it, with kneesim pre-imported in the
  server; ``spawn`` otherwise); each worker receives the knee once and loads the compiled
  kernels once (:func:`kneesim.study.worker.init_worker`), not per case.
* :class:`DaskExecutor`: an existing cluster (``scheduler="tcp://host:port"``; with
  dask-jobqueue that can be SLURM or PBS) or, without an address, a ``LocalCluster`` of
  single-threaded worker processes bound to 127.0.0.1, its scheduler's HTTP server on a
  free loopback port. The knee is
  scattered to every worker once, and every worker loads the kernels once before the first
  task (``client.run``). Dask is an optional extra: ``pip install kneesim[dask]``.

If a local worker process dies (killed, out of memory) the pool breaks: it is restarted
and every task it still held is submitted again, at most :data:`MAX_TASK_ATTEMPTS` times
per task and :data:`MAX_POOL_RESTARTS` restarts per sweep; past that budget the tasks come
back as failed records saying so, and the sweep goes on where it can (as with Dask, whose
scheduler resubmits the tasks of a lost worker itself).

Every task runs under a wall-clock watchdog (:func:`kneesim.study.worker.run_task_limited`,
limit from :func:`kneesim.study.worker.task_time_limit_s`): past its limit the task is
stopped in its worker at its next Python bytecode and comes back as a failed record. A
local worker process stuck where that cannot reach it (inside one compiled call) is killed
once the task has run :func:`hard_stop_s` (its limit and 300 s): the pool is
restarted, that task is recorded as failed and the others are submitted again.
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import signal
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor
from concurrent.futures import wait as wait_futures
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from kneesim.config.limits import configured_time_limit_s
from kneesim.errors import KneesimUserError
from kneesim.model.knee import KneeModel
from kneesim.study import worker
from kneesim.study.interrupts import time_limit_message
from kneesim.study.worker import Knees
from kneesim.study.worker import SweepTask as Task

#: Loopback address a local Dask cluster binds to (never another interface).
LOOPBACK = "127.0.0.1"
#: Seconds allowed to connect to a Dask scheduler (a refused connection is retried until
#: then) or to a freshly started local cluster.
DASK_CONNECT_TIMEOUT_S = 15
#: Log level of a local Dask cluster's own messages (its INFO lines would drown progress).
DASK_LOG_LEVEL = logging.ERROR
#: Where a local cluster's scheduler serves HTTP: a free port the system picks. With no
#: address the scheduler still serves on Dask's default 8787 and, when two local clusters
#: run at once (two sweeps, two test processes), the second warns that it is taken.
LOCAL_DASHBOARD_ADDRESS = "127.0.0.1:0"
#: Retry budget after a local worker process died: runs of one task (the first included),
#: and restarts of the pool per sweep.
MAX_TASK_ATTEMPTS = 3
MAX_POOL_RESTARTS = 5
#: Time beyond its limit after which a local worker still running a task is killed [s].
#: The watchdog inside the worker normally stops the task within one excitation period; it
#: does not count time numba spends compiling, which this wall-clock backstop does: the
#: first use compiles the kernels in the worker (one to two minutes on a 2-core machine,
#: README), so the grace is 300 s.
HARD_STOP_GRACE_S = 300.0


def hard_stop_s(limit_s: float) -> float:
    """Running time after which a local worker holding a task of limit ``limit_s`` is killed."""
    return limit_s + HARD_STOP_GRACE_S


class Executor(Protocol):
    """The contract every executor implements."""

    description: str

    def submit(self, task: Task) -> None: ...
    def wait(self, timeout_s: float) -> list[Any]: ...
    @property
    def pending(self) -> int: ...
    def close(self) -> None: ...


def default_workers() -> int:
    """Cores this process may use (affinity-aware), at least 1."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except AttributeError:  # pragma: no cover - not Linux
        return max(os.cpu_count() or 1, 1)


def failed_record(task: Task, message: str):
    """The record of a task whose worker did not return it."""
    return task.failed(message)


class InProcessExecutor:
    """Runs each task here, one by one, when :meth:`wait` is called."""

    def __init__(self, knee: Knees):
        configured_time_limit_s()  # a malformed setting is refused before any work
        self.knee = knee
        self.description = "in this process (1 worker)"
        self._queue: deque[Task] = deque()
        worker.warm_up(knee)

    def submit(self, task: Task) -> None:
        self._queue.append(task)

    def wait(self, timeout_s: float) -> list[Any]:
        if not self._queue:
            return []
        task = self._queue.popleft()
        return [worker.run_task_limited(self.knee, task, worker.task_time_limit_s(task))]

    @property
    def pending(self) -> int:
        return len(self._queue)

    def close(self) -> None:
        self._queue.clear()


def _pool_context() -> multiprocessing.context.BaseContext:
    """``forkserver`` (kneesim pre-imported in the server) where available, else spawn."""
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(["kneesim.study.worker"])
        return ctx
    return multiprocessing.get_context("spawn")  # pragma: no cover - not POSIX


class _FutureExecutor:
    """Shared bookkeeping of executors built on futures (concurrent or Dask)."""

    def __init__(self) -> None:
        self._futures: dict[Any, Task] = {}

    @property
    def pending(self) -> int:
        return len(self._futures)

    def _collect(self, done, result: Callable[[Any], Any]) -> list[Any]:
        out = []
        for fut in done:
            task = self._futures.pop(fut)
            try:
                out.append(result(fut))
            except Exception as exc:  # noqa: BLE001 - a dead worker fails its tasks only
                out.append(failed_record(task, f"worker lost: {type(exc).__name__}: {exc}"))
        return out


def _broken(fut: Future) -> bool:
    """Whether a finished future failed because its worker process died."""
    return fut.done() and not fut.cancelled() and isinstance(fut.exception(), BrokenProcessPool)


class ProcessExecutor(_FutureExecutor):
    """A pool of long-lived local worker processes."""

    def __init__(self, knee: Knees, workers: int):
        super().__init__()
        configured_time_limit_s()
        self.description = f"{workers} local worker processes"
        self._knee, self._workers = knee, workers
        self._attempts: dict[int, int] = {}  # id(task) -> runs submitted
        self._limits: dict[Any, float] = {}  # future -> time limit of its task [s]
        self._running: dict[str, tuple[int, float]] = {}  # task key -> (pid, start)
        self._timed_out: dict[int, float] = {}  # id(task) -> limit it overran (worker killed)
        self.restarts = 0
        self._context = _pool_context()
        self._starts = self._context.SimpleQueue()
        self._pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            max_workers=self._workers, mp_context=self._context,
            initializer=worker.init_worker, initargs=(self._knee, self._starts),
        )  # fmt: skip

    def submit(self, task: Task) -> None:
        self._attempts[id(task)] = self._attempts.get(id(task), 0) + 1
        limit = worker.task_time_limit_s(task)
        try:
            fut: Future = self._pool.submit(worker.run_task_limited_in_worker, task, limit)
        except BrokenProcessPool as exc:
            fut = Future()
            fut.set_exception(exc)
        self._futures[fut] = task
        self._limits[fut] = limit

    def wait(self, timeout_s: float) -> list[Any]:
        if not self._futures:
            return []
        done, _ = wait_futures(list(self._futures), timeout=timeout_s,
                               return_when=FIRST_COMPLETED)  # fmt: skip
        self._drain_starts()
        self._kill_overrunning()
        if not done:
            return []
        if any(_broken(f) for f in done) and self.restarts < MAX_POOL_RESTARTS:
            done = self._restart_pool(done)
        tasks = {fut: self._futures[fut] for fut in done if fut in self._futures}
        out = self._collect(done, lambda f: f.result())
        for fut, task in tasks.items():
            self._limits.pop(fut, None)
            self._running.pop(worker.task_key(task), None)
        return out

    def _drain_starts(self) -> None:
        """Read the task starts the workers reported."""
        while not self._starts.empty():
            key, pid, started = self._starts.get()
            self._running[key] = (pid, started)

    def _kill_overrunning(self) -> None:
        """Kill the worker process of a task that has run :func:`hard_stop_s` (the pool
        breaks, is restarted, and the other tasks it held are submitted again)."""
        now = time.monotonic()
        for fut, task in self._futures.items():
            pid, started = self._running.get(worker.task_key(task), (None, now))
            limit = self._limits.get(fut, math.inf)
            if pid is not None and not fut.done() and now - started > hard_stop_s(limit):
                self._timed_out[id(task)] = limit
                with contextlib.suppress(ProcessLookupError):
                    os.kill(pid, signal.SIGKILL)

    def _restart_pool(self, done: set) -> set:
        """A worker died: a new pool; resubmit the lost tasks that have attempts left.

        Returns the futures to collect now: those that finished normally, and the lost
        ones whose task is out of attempts (they become failed records).
        """
        self.restarts += 1
        self._drain_starts()
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()
        keep = set()
        for fut, task in list(self._futures.items()):
            if fut.done() and not fut.cancelled() and not _broken(fut):
                keep.add(fut)  # finished (or failed on its own) before the pool broke
                continue
            del self._futures[fut]
            self._limits.pop(fut, None)
            self._running.pop(worker.task_key(task), None)
            if id(task) in self._timed_out:
                stopped: Future = Future()
                stopped.set_result(task.failed(time_limit_message(
                    self._timed_out.pop(id(task))) + "; its worker process was killed"))
                self._futures[stopped] = task
                keep.add(stopped)
            elif self._attempts.get(id(task), 0) < MAX_TASK_ATTEMPTS:
                self.submit(task)
            else:
                lost: Future = Future()
                lost.set_exception(BrokenProcessPool(
                    f"a worker process died; tried {MAX_TASK_ATTEMPTS} times"))
                self._futures[lost] = task
                keep.add(lost)
        return keep

    def close(self) -> None:
        for fut in self._futures:
            fut.cancel()
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor(_FutureExecutor):
    """Tasks on a Dask distributed cluster (existing, or a local one on loopback)."""

    def __init__(self, knee: Knees, scheduler: str | None, workers: int):
        super().__init__()
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise KneesimUserError("the dask executor needs Dask: pip install 'kneesim[dask]'",
                                   key="--executor") from None  # fmt: skip
        self._cluster = None
        if scheduler:
            try:
                self._client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
            except (OSError, TimeoutError) as exc:
                raise KneesimUserError(f"cannot reach the Dask scheduler {scheduler}: {exc}",
                                       key="--scheduler") from None  # fmt: skip
            self.description = f"Dask cluster at {scheduler}"
        else:
            self._cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host=LOOPBACK,
                dashboard_address=LOCAL_DASHBOARD_ADDRESS, silence_logs=DASK_LOG_LEVEL,
            )  # fmt: skip
            self._client = Client(self._cluster, timeout=DASK_CONNECT_TIMEOUT_S)
            self.description = f"Dask local cluster, {workers} workers on {LOOPBACK}"
        configured_time_limit_s()
        self._client.run(worker.warm_up, knee)
        if isinstance(knee, KneeModel):
            self._knee = self._client.scatter(knee, broadcast=True)
        else:  # the knees as one object (a mapping would be scattered value by value)
            self._knee = self._client.scatter([dict(knee)], broadcast=True)[0]

    def submit(self, task: Task) -> None:
        fut = self._client.submit(worker.run_task_limited, self._knee, task,
                                  worker.task_time_limit_s(task), pure=False,
                                  key=f"kneesim-{type(task).__name__}-{task.hash}")  # fmt: skip
        self._futures[fut] = task

    def wait(self, timeout_s: float) -> list[Any]:
        from distributed import wait as dask_wait

        if not self._futures:
            return []
        try:
            done, _ = dask_wait(list(self._futures), timeout=timeout_s,
                                return_when="FIRST_COMPLETED")  # fmt: skip
        except TimeoutError:
            return []
        return self._collect(done, lambda f: f.result())

    def close(self) -> None:
        for fut in list(self._futures):
            fut.cancel()
        self._futures.clear()
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def make_executor(knee: Knees, kind: str = "local", workers: int | None = None,
                  scheduler: str | None = None) -> Executor:  # fmt: skip
    """The executor for ``kind`` ("local" or "dask") with ``workers`` (default: all cores)."""
    n = workers or default_workers()
    if kind == "dask":
        return DaskExecutor(knee, scheduler, n)
    if kind != "local":
        raise KneesimUserError(f"unknown executor {kind!r}; use local or dask", key="--executor")
    if scheduler:
        raise KneesimUserError("--scheduler needs --executor dask", key="--scheduler")
    return InProcessExecutor(knee) if n == 1 else ProcessExecutor(knee, n)
