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

from kneesim.analysis.modes import LINEARISATIONS, ModalAnalysis
from kneesim.config.limits import nervous_leg_periods, time_limit_s
from kneesim.exercises.nervous_leg import (
    NervousLegResult,
    NervousLegSettings,
    nervous_leg_model,
    nervous_leg_modes,
    run_nervous_leg,
)
from kneesim.exercises.registry import get_exercise
from kneesim.exercises.seated import SeatedEquilibrium, solve_seated_equilibrium
from kneesim.model.assemble import BODY_ORDER, Fixed, assemble
from kneesim.model.integrate import INTEGRATORS, SolverOptions, integrate
from kneesim.model.kernel import (
    CON_AREA,
    CON_FX,
    CON_FY,
    FIB_ALPHA,
    FIB_CLIPPED,
    FIB_FORCE,
    FIB_STRAIN_RATE,
)
from kneesim.model.knee import KneeModel
from kneesim.model.record import record_details
from kneesim.output.sweep_results import (
    HISTORY_UNITS,
    STATUS_FAILED,
    STATUS_OK,
    CaseRecord,
    ConditionRecord,
)
from kneesim.study.interrupts import TimeLimitExceeded, time_limit, time_limit_message

__all__ = ["HISTORY_UNITS", "STATUS_FAILED", "STATUS_OK", "CaseRecord", "ConditionRecord"]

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


@dataclass(frozen=True)
class ConditionTask:
    """Seated equilibrium (and linearised modes) of one ligament condition."""

    condition_index: int
    hash: str
    strengths: tuple[float, ...]
    flexion_rad: float
    models: tuple[str, ...]
    modes: bool
    knee: str = ""

    def run(self, knee: KneeModel) -> ConditionRecord:
        return solve_condition(knee, self)

    def failed(self, message: str) -> ConditionRecord:
        return ConditionRecord(self.hash, STATUS_FAILED, message, None,
                               condition_index=self.condition_index)  # fmt: skip


@dataclass(frozen=True)
class CaseTask:
    """One nervous-leg run from a solved equilibrium."""

    index: int
    hash: str
    strengths: tuple[float, ...]
    viscoelastic: bool
    settings: NervousLegSettings
    options: SolverOptions
    save_histories: bool
    equilibrium: SeatedEquilibrium
    knee: str = ""

    def run(self, knee: KneeModel) -> CaseRecord:
        return run_case(knee, self)

    def failed(self, message: str) -> CaseRecord:
        return failed_case(self, message)


@dataclass(frozen=True)
class ExerciseTask:
    """One case of an exercise swept case by case: one ``solve`` of the registered exercise
    (its starting equilibrium is solved in the worker)."""

    exercise: str
    index: int
    hash: str
    strengths: tuple[float, ...]
    viscoelastic: bool
    settings: Any
    options: SolverOptions
    knee: str = ""

    def run(self, knee: KneeModel) -> ExerciseRecord:
        return run_exercise_case(knee, self)

    def failed(self, message: str) -> ExerciseRecord:
        return ExerciseRecord(self.hash, STATUS_FAILED, message, index=self.index)


@dataclass
class ExerciseRecord:
    """What an exercise task produced: the whole result (None if it failed to start)."""

    hash: str
    status: str
    message: str
    result: Any = None
    wall_time_s: float = 0.0
    worker: str = ""
    index: int = -1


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
    except TimeLimitExceeded:
        pass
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


def expected_steps(task: SweepTask) -> float:
    """Least integrator steps of a task (the work estimate of :mod:`kneesim.config.limits`).

    A nervous-leg case runs at most its periods' worth of time; an exercise case with a
    ``max_duration_s`` (the knee extension) at most that; equilibria, modes and
    quasi-static exercises count 0 (their limit is the floor of the default).
    """
    if isinstance(task, CaseTask):
        s = task.settings
        periods = nervous_leg_periods(s.frequency_hz, s.ramp_periods, s.max_duration_s)
        return periods / s.frequency_hz / task.options.max_step_s
    duration = getattr(getattr(task, "settings", None), "max_duration_s", None)
    options = getattr(task, "options", None)
    if isinstance(duration, int | float) and options is not None:
        return float(duration) / options.max_step_s
    return 0.0


def task_time_limit_s(task: SweepTask) -> float:
    """Wall-clock limit of a task [s] (``inf``: none); see
    :func:`kneesim.config.limits.time_limit_s`."""
    return time_limit_s(expected_steps(task))


def run_exercise_case(knee: KneeModel, task: ExerciseTask) -> ExerciseRecord:
    """One ``solve`` of the task's exercise; a failure is recorded, never raised."""
    start = time.perf_counter()
    exercise = get_exercise(task.exercise)
    try:
        result = exercise.solve(knee, np.asarray(task.strengths), task.viscoelastic,
                                task.settings, task.options)  # fmt: skip
        record = ExerciseRecord(task.hash, exercise.status(result),
                                getattr(result, "message", ""), result)  # fmt: skip
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
        record = ExerciseRecord(task.hash, STATUS_FAILED, f"{type(exc).__name__}: {exc}")
    record.wall_time_s = time.perf_counter() - start
    record.worker = worker_name()
    record.index = task.index
    return record


def solve_condition(knee: KneeModel, task: ConditionTask) -> ConditionRecord:
    """Seated equilibrium of the condition, then its modes for each ligament model."""
    start = time.perf_counter()
    strengths = np.asarray(task.strengths)
    try:
        eq = solve_seated_equilibrium(knee, strengths, task.flexion_rad)
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
        return ConditionRecord(task.hash, STATUS_FAILED, f"no seated equilibrium: {exc}", None,
                               wall_time_s=time.perf_counter() - start,
                               condition_index=task.condition_index)
    modes: dict[str, ModalAnalysis] = {}
    message = ""
    if task.modes:
        try:
            for model in task.models:
                visco = model == "viscoelastic"
                for lin in LINEARISATIONS if visco else ("flat",):
                    analysis = nervous_leg_modes(knee, strengths, visco, eq, lin)
                    modes[f"{model}/{analysis.linearisation}"] = analysis
        except Exception as exc:  # noqa: BLE001 - modes are analysis; the cases still run
            message = f"modes not computed: {type(exc).__name__}: {exc}"
    return ConditionRecord(task.hash, STATUS_OK, message, eq, modes,
                           time.perf_counter() - start, task.condition_index)


def run_case(knee: KneeModel, task: CaseTask) -> CaseRecord:
    """One nervous-leg run; a failure (solver, exception) is recorded, never raised."""
    start = time.perf_counter()
    try:
        model = nervous_leg_model(knee, np.asarray(task.strengths), task.viscoelastic,
                                  task.equilibrium, task.settings)
        result = run_nervous_leg(model, task.equilibrium, task.settings, task.options)
        record = record_from_result(task, result)
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
        record = failed_case(task, f"{type(exc).__name__}: {exc}")
    record.wall_time_s = time.perf_counter() - start
    record.worker = worker_name()
    record.index = task.index
    return record


def failed_case(task: CaseTask, message: str) -> CaseRecord:
    """Record of a case that did not run to the end."""
    s = task.settings
    return CaseRecord(task.hash, STATUS_FAILED, message, s.frequency_hz, s.amplitude_m,
                      task.viscoelastic, index=task.index)


def record_from_result(task: CaseTask, r: NervousLegResult) -> CaseRecord:
    """Summaries of a run: steady response, peaks over the whole run, solver statistics."""
    s = r.settings
    contact = np.hypot(r.contact[:, 0, CON_FX], r.contact[:, 0, CON_FY])
    record = CaseRecord(
        hash=task.hash, status=r.status, message=r.message, frequency_hz=s.frequency_hz,
        amplitude_m=s.amplitude_m, viscoelastic=task.viscoelastic,
        steady_state_reached=bool(r.steady_state_reached),
        relative_amplitude=float(r.relative_amplitude),
        harmonic_relative_amplitude=float(r.harmonic_relative_amplitude),
        harmonic_phase_rad=float(r.harmonic_phase_rad), t_reached_s=float(r.t_reached_s),
        n_rhs=int(r.stats["n_rhs"]), n_accepted=int(r.stats["n_accepted"]),
        n_rejected=int(r.stats["n_rejected"]),
        peak_contact_force_n=float(np.max(contact)) if len(contact) else float("nan"),
        alpha_clipped_fraction=float(np.mean(r.fibre[:, :, FIB_CLIPPED])) if len(r.fibre)
        else float("nan"),
        peak_fibre_force_n=r.fibre[:, :, FIB_FORCE].max(axis=0),
        period_amplitudes_m=np.asarray(r.period_amplitudes_m, dtype=float),
    )
    if task.save_histories:
        record.histories = case_histories(r)
    return record


def case_histories(r: NervousLegResult) -> dict[str, np.ndarray]:
    """The time histories stored with ``--save-histories`` (see :data:`HISTORY_UNITS`)."""
    nq = r.model.layout.nq
    femur, tibia = BODY_ORDER.index("femur"), BODY_ORDER.index("tibia")
    return {
        "time": r.time_s, "generalized_coordinates": r.states[:, :nq],
        "generalized_velocities": r.states[:, nq:],
        "pose/femur": r.pose[:, femur], "pose/tibia": r.pose[:, tibia],
        "ankle/position": r.ankle_m, "ankle/reaction": r.reaction[:, tibia],
        "hip/reaction": r.reaction[:, femur], "fibres/force": r.fibre[:, :, FIB_FORCE],
        "fibres/strain_rate": r.fibre[:, :, FIB_STRAIN_RATE],
        "fibres/alpha": r.fibre[:, :, FIB_ALPHA],
        "contact/tibiofemoral/force": r.contact[:, 0, [CON_FX, CON_FY]],
        "contact/tibiofemoral/area": r.contact[:, 0, CON_AREA],
    }  # fmt: skip
