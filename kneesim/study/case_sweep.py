"""The ``"cases"`` sweep engine: ligament conditions x ligament models, one solve per case.

The same sweep scenario as the nervous-leg grid (``sweep.conditions``, ``sweep.models``,
``sweep.execution``), with the base scenario's exercise block shared by every case. Each
case is one :meth:`~kneesim.exercises.base.Exercise.solve` in a worker (the knee extension
solves its own starting equilibrium there); the file is rewritten atomically after every
finished case, so an interrupted sweep keeps what it finished, and ``--resume`` copies the
finished cases of an earlier file by their case hash. A failed case is recorded and the
others go on.

The exercise supplies the file layout (``sweep_layout``, a
:class:`~kneesim.output.case_sweep_results.CaseSweepLayout`): how a case is stored, its
run-table columns and the common grid the cases are compared on (the knee extension: its
knee-flexion grid; passive flexion: its flexion angles; laxity: its force steps). An
exercise with one ligament law (``sweep_models``, e.g. the quasi-static exercises, which
use the elastic law) runs only those of ``sweep.models``: the viscoelastic model of the
default ``both`` is left out, and a grid with none of them is a user error.

A sweep over parameters (``sweep.parameters``) runs the grid at every point of the swept
values, each point on its own knee and with its own exercise settings
(:func:`kneesim.study.grid.parameter_points`); the file gains one dimension per swept key.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import yaml

from kneesim.errors import KneesimUserError
from kneesim.exercises.base import Exercise, build_knee, solver_options
from kneesim.exercises.registry import EXERCISES, get_exercise
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, resolve_strengths
from kneesim.output.case_sweep_results import (
    CaseSweepLayout,
    copy_finished_cases,
    create_case_sweep_file,
    finish_case_sweep_file,
    finished_hashes,
    grid_values_by_key,
    previous_cases,
    summary_table,
    write_case,
)
from kneesim.output.hdf5 import has_format
from kneesim.output.provenance import provenance
from kneesim.output.sweep_parameters import SweptParameter, point_label
from kneesim.study.grid import (
    parameter_points,
    point_hash_values,
    point_knee,
    resolved_conditions,
    swept_parameters,
)
from kneesim.study.hashing import case_hash, knee_fingerprint, strengths_hash
from kneesim.study.running import POLL_INTERVAL_S, ExecutionSettings, SweepReporter, SweepSummary
from kneesim.study.schema import SweepScenario
from kneesim.study.worker import STATUS_FAILED, STATUS_OK, ExerciseTask


@dataclass(frozen=True)
class SweepCase:
    """One case: a condition under one ligament model."""

    task: ExerciseTask
    case_id: str
    condition_index: int
    model_index: int
    label: str
    point: int = 0


@dataclass(frozen=True)
class CaseGrid:
    """The resolved grid and the knee it runs on."""

    exercise: Exercise
    knee: KneeModel
    parameters_yaml: str
    labels: tuple[str, ...]
    strengths: np.ndarray  # (condition, fibre)
    models: tuple[str, ...]
    options: dict[str, SolverOptions]  # per ligament model
    cases: tuple[SweepCase, ...]
    parameters: tuple[SweptParameter, ...] = ()
    knees: dict[str, KneeModel] | None = None

    def executor_knees(self) -> KneeModel | dict[str, KneeModel]:
        """What the executor holds: the knee, or every parameter point's knee by name."""
        return self.knees if self.parameters else self.knee


def sweep_models(exercise: Exercise, scenario: SweepScenario, source: str) -> tuple[str, ...]:
    """The ligament models of the grid: ``sweep.models``, less those the exercise has not."""
    models = tuple(scenario.sweep.models)
    if exercise.sweep_models is None:
        return models
    kept = tuple(m for m in models if m in exercise.sweep_models)
    if not kept:
        raise KneesimUserError(f"the {exercise.title} uses the {', '.join(exercise.sweep_models)}"
                               f" ligament law only; set sweep.models (--model) to "
                               f"{exercise.sweep_models[0]} or leave it out", source=source,
                               key="sweep.models")  # fmt: skip
    return kept


def case_grid(scenario: SweepScenario, source: str) -> CaseGrid:
    """Conditions x models of a case-by-case sweep (builds the knee once, or once per
    parameter point)."""
    exercise = get_exercise(scenario.exercise, source)
    models = sweep_models(exercise, scenario, source)
    parameters = swept_parameters(scenario)
    specs = resolved_conditions(scenario, source)
    strengths_of = [tuple(float(s) for s in resolve_strengths(dict(spec.deficiencies), source))
                    for spec in specs]  # fmt: skip
    cases: list[SweepCase] = []
    knees: dict[str, KneeModel] = {}
    first = None
    for point in parameter_points(scenario, source):
        base = point.scenario.base_scenario()
        knee, parameters_yaml = (point_knee(scenario, point, source) if parameters
                                 else build_knee(base, Path(source)))  # fmt: skip
        settings = exercise.settings(base, source)
        exercise.check_knee(knee, source)
        fingerprint = knee_fingerprint(knee, parameters_yaml)
        options = {model: solver_options(base, model) for model in models}
        knee_key = f"point_{point.index}" if parameters else ""
        knees[knee_key] = knee
        first = first or (knee, parameters_yaml, options)
        swept = point_hash_values(parameters, point.index)
        suffix = f", {point_label(parameters, point.index)}" if parameters else ""
        for c, spec in enumerate(specs):
            digest = strengths_hash(fingerprint, strengths_of[c], swept)
            for m, model in enumerate(models):
                index = len(cases)
                # whole runs are stored, hence save_histories=True in the hash
                task = ExerciseTask(
                    exercise=scenario.exercise, index=index,
                    hash=case_hash(digest, model, settings, options[model], True),
                    strengths=strengths_of[c], viscoelastic=model == "viscoelastic",
                    settings=settings, options=options[model], knee=knee_key,
                )  # fmt: skip
                cases.append(SweepCase(task, f"case_{index:04d}", c, m,
                                       f"{spec.label}, {model}{suffix}", point.index))
    knee, parameters_yaml, options = first
    return CaseGrid(exercise, knee, parameters_yaml, tuple(s.label for s in specs),
                    np.array(strengths_of), models, options, tuple(cases), parameters,
                    knees)  # fmt: skip


def case_grid_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """``kneesim validate``'s description of the grid, and its number of cases."""
    grid = case_grid(scenario, source)
    swept = "".join(f"{len(p.values)} values of {p.key} x " for p in grid.parameters)
    return f"{swept}{len(grid.labels)} conditions x {len(grid.models)} models", len(grid.cases)


def _header(scenario: SweepScenario, grid: CaseGrid) -> dict:
    solver = {}
    for model, opts in grid.options.items():
        solver.update({f"{model}_integrator": opts.method, f"{model}_rtol": opts.rtol,
                       f"{model}_atol": opts.atol})  # fmt: skip
    return {
        "exercise": scenario.exercise,
        "scenario_yaml": yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": grid.parameters_yaml, "provenance": provenance(), "solver": solver,
    }  # fmt: skip


def run_case_sweep(scenario: SweepScenario, source: Path | str, output: Path | None,
                        execution: ExecutionSettings, reporter: SweepReporter,
                        resume: bool = False) -> SweepSummary:  # fmt: skip
    """Run every case and write the sweep file of the exercise's layout; returns its summary.

    With ``resume``, the cases of an earlier file at the output path whose hash matches and
    whose status is ok are copied instead of run.
    """
    start = time.perf_counter()
    source = str(source)
    grid = case_grid(scenario, source)
    layout = grid.exercise.sweep_layout
    cases = grid.cases
    out = Path(output) if output is not None else Path(scenario.output.path)
    previous = previous_cases(out, layout) if resume else None
    finished = finished_hashes(previous, layout) if previous is not None else {}
    reused = [(c.case_id, finished[c.task.hash]) for c in cases if c.task.hash in finished]
    executor = execution.make_executor(grid.executor_knees(), scenario.sweep.execution)
    by_index = {case.task.index: case for case in cases}
    done, failed, status, created = len(reused), 0, "interrupted", False
    summary = SweepSummary(output=out, n_cases=len(cases), n_reused=len(reused),
                           executor=executor.description, conditions=grid.labels,
                           models=grid.models)  # fmt: skip
    try:
        create_case_sweep_file(out, layout, _header(scenario, grid), grid.labels,
                               grid.strengths, grid.models,
                               [(c.case_id, c.task.hash, c.condition_index, c.model_index)
                                for c in cases], grid.parameters,
                               [c.point for c in cases])  # fmt: skip
        created = True
        if previous is not None:
            copy_finished_cases(out, layout, previous, reused)
        reporter.started(len(cases), len(reused), executor.description)
        for case in cases:
            if case.task.hash not in finished:
                executor.submit(case.task)
        while executor.pending:
            for record in executor.wait(POLL_INTERVAL_S):
                case = by_index[record.index]
                write_case(out, layout, case.case_id, record)
                done += 1
                if record.status != STATUS_OK:
                    failed += 1
                    summary.failures.append({"case": case.case_id, "label": case.label,
                                             "message": record.message})  # fmt: skip
                reporter.case_finished(record, case.label, done, failed)
            reporter.tick(done, failed)
        status = STATUS_FAILED if failed else STATUS_OK
    finally:
        executor.close()
        if previous is not None:
            previous.close()
        summary.n_failed = failed + (len(cases) - done)
        summary.wall_time_s = time.perf_counter() - start
        if created:
            finish_case_sweep_file(out, layout, status, summary.wall_time_s)
            summary.table = summary_table(out, layout)
    return summary


def case_sweep_layout(path: Path) -> CaseSweepLayout | None:
    """The layout of a case-by-case sweep file (from its ``format`` and ``exercise``), or
    None if ``path`` is not one."""
    for exercise in EXERCISES.values():
        layout = exercise.sweep_layout
        if layout is not None and has_format(path, layout.format):
            with h5py.File(path, "r") as f:
                if f.attrs.get("exercise") == exercise.name and layout.group in f:
                    return layout
    return None


def case_sweep_values(path: Path) -> dict:
    """The compared values of a case-by-case sweep file (``kneesim compare``): every
    common-grid value and case status, keyed by coordinates; a user error if none."""
    layout = case_sweep_layout(path)
    if layout is None:
        raise KneesimUserError("not a kneesim case-by-case sweep file", source=str(path))
    return grid_values_by_key(path, layout)
