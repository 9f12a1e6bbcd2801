"""What a worker process does: solve a condition, run a case, and never raise.

Tasks and their records are small picklable dataclasses, so the same functions serve the
in-process executor, the process pool and Dask. A worker holds the knee it was started
with (:func:`init_worker`), or the knees of a sweep over parameters by name (a task's
``knee`` names its own; :func:`knee_for`), and loads the compiled kernels once, at
start-up (:func:`warm_up`), from numba's on-disk cache; every later case reuses them.

Failure isolation: :func:`run_task` turns any exception of a task (a solver failure, no
equilibrium, a bug) into a record with ``status="failed"`` and the message, so one bad
case never stops the sweep.

Watchdog: :func:`run_task_limited` runs a task under a wall-clock limit
(:func:`kneesim.study.interrupts.time_limit`); a task that passes it comes back as a failed
record saying so. The limit is set where the task is submitted (:func:`task_time_limit_s`:
:envvar:`KNEESIM_CASE_TIME_LIMIT_S`, or a default from the task's expected cost).
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from kneesim.config.limits import time_limit_s
from kneesim.errors import stopped_by_watchdog
from kneesim.exercises.registry import get_exercise
from kneesim.model.assemble import BODY_ORDER, Fixed, assemble
from kneesim.model.integrate import INTEGRATORS, SolverOptions, integrate
from kneesim.model.knee import KneeModel
from kneesim.model.record import record_details
from kneesim.study.interrupts import time_limit, time_limit_message

STATUS_OK, STATUS_FAILED = "ok", "failed"

#: The knee a worker holds, or the knees of a sweep over parameters by name.
Knees = KneeModel | Mapping[str, KneeModel]
_WORKER_KNEE: Knees | None = None
#: Where a pool worker reports the tasks it starts (``(task key, pid, time.monotonic())``),
#: so the executor knows which process holds a task that overran (see init_worker).
_STARTS: Any = None


class SweepTask(Protocol):
    """What an executor runs: a picklable task that makes its own record."""

    hash: str

    def run(self, knee: KneeModel) -> Any: ...
    def failed(self, message: str) -> Any: ...


class SweepRun(Protocol):
    """What a finished record is delivered to (the engine's running sweep)."""

    def stage_done(self, record: StageRecord) -> None: ...
    def cases_done(self, records: list[ExerciseRecord]) -> None: ...


@dataclass(frozen=True)
class StageTask:
    """The prerequisite stage of one ligament condition (the exercise's
    ``sweep.stage``; the nervous leg: seated equilibrium and linearised modes)."""

    exercise: str
    condition_index: int
    hash: str
    strengths: tuple[float, ...]
    settings: Any
    knee: str = ""

    def run(self, knee: KneeModel) -> StageRecord:
        return run_stage(knee, self)

    def failed(self, message: str) -> StageRecord:
        return StageRecord(self.hash, STATUS_FAILED, message, condition_index=self.condition_index)


@dataclass
class StageRecord:
    """What a stage task produced: status, message, the stage's result (None if failed)."""

    hash: str
    status: str
    message: str
    result: Any = None
    wall_time_s: float = 0.0
    condition_index: int = -1

    def deliver(self, run: SweepRun, batch: list) -> None:
        run.stage_done(self)


@dataclass(frozen=True)
class ExerciseTask:
    """One case of a sweep: run by the exercise's sweep plug-in
    (:meth:`kneesim.exercises.sweeping.SweepPlugin.solve_case`) with its condition stage's
    result, if the exercise has a stage; ``histories``: whether it stores its whole run."""

    exercise: str
    index: int
    hash: str
    strengths: tuple[float, ...]
    viscoelastic: bool
    settings: Any
    options: SolverOptions
    knee: str = ""
    stage: Any = None
    histories: bool = True

    def run(self, knee: KneeModel) -> ExerciseRecord:
        return run_exercise_case(knee, self)

    def failed(self, message: str) -> ExerciseRecord:
        return ExerciseRecord(self.hash, STATUS_FAILED, message, index=self.index)

    def expected_steps(self) -> float:
        """Least integrator steps of the case (the watchdog's work estimate)."""
        return get_exercise(self.exercise).sweep.expected_steps(self.settings, self.options)


@dataclass
class ExerciseRecord:
    """What a case produced: the plug-in's result (None if it failed to start)."""

    hash: str
    status: str
    message: str
    result: Any = None
    wall_time_s: float = 0.0
    worker: str = ""
    index: int = -1

    def deliver(self, run: SweepRun, batch: list) -> None:
        batch.append(self)


def worker_name() -> str:
    """``host:pid`` of this process (stored per case; shows the fan-out)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def knee_for(knees: Knees, task: Any) -> KneeModel:
    """The knee a task runs on: the one knee, or the task's ``knee`` among several."""
    if isinstance(knees, Mapping):
        name = getattr(task, "knee", "")
        if name not in knees:
            raise RuntimeError(f"the worker holds no knee {name!r}")
        return knees[name]
    return knees


def warm_up(knee: Knees) -> float:
    """Load every compiled kernel a case uses (from numba's cache); returns seconds taken.

    Integrates a model with both bones fixed (no state) for zero time with each integrator
    and records its details: the kernels' argument types do not depend on the mounts (nor
    on the knee's values, so one knee of several warms them all up).
    """
    start = time.perf_counter()
    if isinstance(knee, Mapping):
        knee = next(iter(knee.values()))
    model = assemble(knee, {b: Fixed((0.0, 0.0, 0.0)) for b in BODY_ORDER}, None, True)
    scratch = model.scratch()
    for method in INTEGRATORS:
        integrate(model.data, scratch, 0.0, np.zeros(0), np.zeros(1), SolverOptions(method=method))
    record_details(model.data, scratch, np.zeros(1), np.zeros((1, 0)))
    return time.perf_counter() - start


def init_worker(knee: Knees, starts: Any = None) -> None:
    """Process-pool initializer: keep the knee (or knees) and load the kernels once per
    worker.

    ``starts``: a multiprocessing queue on which each task's start is reported.
    """
    global _WORKER_KNEE, _STARTS
    _WORKER_KNEE, _STARTS = knee, starts
    warm_up(knee)


def task_key(task: SweepTask) -> str:
    """A name of the task unique within a sweep (its kind and hash)."""
    return f"{type(task).__name__}-{task.hash}"


def run_task_in_worker(task: SweepTask):
    """:func:`run_task` with the knee given to :func:`init_worker`."""
    if _WORKER_KNEE is None:
        raise RuntimeError("worker not initialised: call init_worker(knee) first")
    return run_task(_WORKER_KNEE, task)


def run_task(knee: Knees, task: SweepTask):
    """Run a task on its knee; its own failures come back as failed records."""
    return task.run(knee_for(knee, task))


def run_task_limited(knee: Knees, task: SweepTask, limit_s: float | None):
    """:func:`run_task` stopped after ``limit_s`` seconds of wall-clock time (None: never).

    A stopped task comes back as a failed record whose message gives the limit.
    """
    start = time.perf_counter()
    knee = knee_for(knee, task)
    try:
        with time_limit(limit_s):
            return task.run(knee)
    except BaseException as exc:
        # the watchdog's exception, or numba's SystemError around it when it landed while
        # a compiled function was returning
        if not stopped_by_watchdog(exc):
            raise
    elapsed = time.perf_counter() - start
    record = task.failed(f"{time_limit_message(float(limit_s))}; ran {elapsed:.1f} s")
    record.wall_time_s = elapsed
    if hasattr(record, "worker"):
        record.worker = worker_name()
    return record


def run_task_limited_in_worker(task: SweepTask, limit_s: float | None):
    """:func:`run_task_limited` with the knee given to :func:`init_worker`."""
    if _WORKER_KNEE is None:
        raise RuntimeError("worker not initialised: call init_worker(knee) first")
    if _STARTS is not None:
        _STARTS.put((task_key(task), os.getpid(), time.monotonic()))
    return run_task_limited(_WORKER_KNEE, task, limit_s)


def task_time_limit_s(task: SweepTask) -> float:
    """Wall-clock limit of a task [s] (``inf``: none); see
    :func:`kneesim.config.limits.time_limit_s`. A task that can estimate its work has
    ``expected_steps()`` (least integrator steps: a sweep case); one without (a condition
    stage: equilibrium and modes, no time integration) counts 0, the floor of the limit."""
    expected = getattr(task, "expected_steps", None)
    return time_limit_s(expected() if expected is not None else 0.0)


def run_exercise_case(knee: KneeModel, task: ExerciseTask) -> ExerciseRecord:
    """One case of the task's exercise; a failure is recorded, never raised."""
    start = time.perf_counter()
    exercise = get_exercise(task.exercise)
    try:
        outcome = exercise.sweep.solve_case(exercise, knee, np.asarray(task.strengths),
                                            task.viscoelastic, task.settings, task.options,
                                            task.stage, task.histories)  # fmt: skip
        record = ExerciseRecord(task.hash, outcome.status, outcome.message, outcome.result)
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
        if stopped_by_watchdog(exc):  # numba's SystemError around the time limit
            raise
        record = ExerciseRecord(task.hash, STATUS_FAILED, f"{type(exc).__name__}: {exc}")
    record.wall_time_s = time.perf_counter() - start
    record.worker = worker_name()
    record.index = task.index
    return record


def run_stage(knee: KneeModel, task: StageTask) -> StageRecord:
    """The stage of one condition; a failure is recorded, never raised."""
    start = time.perf_counter()
    exercise = get_exercise(task.exercise)
    try:
        outcome = exercise.sweep.stage.run(exercise, knee, np.asarray(task.strengths),
                                           task.settings)  # fmt: skip
        record = StageRecord(task.hash, outcome.status, outcome.message, outcome.result)
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
        if stopped_by_watchdog(exc):  # numba's SystemError around the time limit
            raise
        record = StageRecord(task.hash, STATUS_FAILED, f"{type(exc).__name__}: {exc}")
    record.wall_time_s = time.perf_counter() - start
    record.condition_index = task.condition_index
    return record
