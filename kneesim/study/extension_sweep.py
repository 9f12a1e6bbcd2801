"""Sweeps of the knee-extension exercise: ligament conditions x ligament models.

The same sweep scenario as the nervous-leg grid (``sweep.conditions``, ``sweep.models``,
``sweep.execution``), with ``exercise: knee_extension`` and the base scenario's
``knee_extension`` block shared by every case. Each case solves its own starting
equilibrium (the knee differs per condition) and runs to full extension in a worker; the
file is rewritten atomically after every finished case, so an interrupted sweep keeps what
it finished. ``kneesim sweep --scenario knee_extension.yaml --ligament ACL --strength 0.05``
runs the intact reference and the ACL-deficient knee, elastic and viscoelastic.

Cases are compared on a common knee-flexion grid (the start flexion to 0 in 1 degree
steps): each series is read at the first time the knee passes each angle
(:mod:`kneesim.output.extension_sweep_results`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from kneesim.exercises.base import build_knee, solver_options
from kneesim.exercises.registry import get_exercise
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, resolve_strengths
from kneesim.output.extension_sweep_results import (
    copy_finished_cases,
    create_extension_sweep_file,
    extension_rows,
    finish_extension_sweep_file,
    finished_hashes,
    previous_cases,
    write_extension_case,
)
from kneesim.output.provenance import provenance
from kneesim.study.grid import resolved_conditions
from kneesim.study.hashing import case_hash, knee_fingerprint, strengths_hash
from kneesim.study.running import POLL_INTERVAL_S, ExecutionSettings, SweepReporter, SweepSummary
from kneesim.study.schema import SweepScenario
from kneesim.study.worker import STATUS_FAILED, STATUS_OK, ExerciseTask


@dataclass(frozen=True)
class ExtensionCase:
    """One case: a condition under one ligament model."""

    task: ExerciseTask
    case_id: str
    condition_index: int
    model_index: int
    label: str


@dataclass(frozen=True)
class ExtensionGrid:
    """The resolved grid and the knee it runs on."""

    knee: KneeModel
    parameters_yaml: str
    labels: tuple[str, ...]
    strengths: np.ndarray  # (condition, fibre)
    models: tuple[str, ...]
    options: dict[str, SolverOptions]  # per ligament model
    cases: tuple[ExtensionCase, ...]


def extension_grid(scenario: SweepScenario, source: str) -> ExtensionGrid:
    """Conditions x models of a case-by-case sweep (builds the knee once)."""
    base = scenario.base_scenario()
    exercise = get_exercise(base.exercise, source)
    knee, parameters_yaml = build_knee(base, Path(source))
    settings = exercise.settings(base, source)
    exercise.check_knee(knee, source)
    fingerprint = knee_fingerprint(knee, parameters_yaml)
    models = tuple(scenario.sweep.models)
    options = {model: solver_options(base, model) for model in models}
    labels, strengths_of, cases = [], [], []
    for c, spec in enumerate(resolved_conditions(scenario, source)):
        strengths = tuple(float(s) for s in resolve_strengths(dict(spec.deficiencies), source))
        labels.append(spec.label)
        strengths_of.append(strengths)
        digest = strengths_hash(fingerprint, strengths)
        for m, model in enumerate(models):
            index = len(cases)
            # whole runs are stored, hence save_histories=True in the hash
            task = ExerciseTask(
                exercise=scenario.exercise, index=index,
                hash=case_hash(digest, model, settings, options[model], True),
                strengths=strengths, viscoelastic=model == "viscoelastic", settings=settings,
                options=options[model],
            )  # fmt: skip
            cases.append(ExtensionCase(task, f"case_{index:04d}", c, m, f"{spec.label}, {model}"))
    return ExtensionGrid(knee, parameters_yaml, tuple(labels), np.array(strengths_of), models,
                         options, tuple(cases))  # fmt: skip


def case_grid_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """``kneesim validate``'s description of the grid, and its number of cases."""
    grid = extension_grid(scenario, source)
    return f"{len(grid.labels)} conditions x {len(grid.models)} models", len(grid.cases)


def _header(scenario: SweepScenario, grid: ExtensionGrid) -> dict:
    solver = {}
    for model, opts in grid.options.items():
        solver.update({f"{model}_integrator": opts.method, f"{model}_rtol": opts.rtol,
                       f"{model}_atol": opts.atol})  # fmt: skip
    return {
        "exercise": scenario.exercise,
        "scenario_yaml": yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": grid.parameters_yaml, "provenance": provenance(), "solver": solver,
    }  # fmt: skip


def run_extension_sweep(scenario: SweepScenario, source: Path | str, output: Path | None,
                        execution: ExecutionSettings, reporter: SweepReporter,
                        resume: bool = False) -> SweepSummary:  # fmt: skip
    """Run every case and write the extension-sweep file; returns its summary.

    With ``resume``, the cases of an earlier file at the output path whose hash matches and
    whose status is ok are copied instead of run.
    """
    start = time.perf_counter()
    source = str(source)
    grid = extension_grid(scenario, source)
    cases = grid.cases
    out = Path(output) if output is not None else Path(scenario.output.path)
    previous = previous_cases(out) if resume else None
    finished = finished_hashes(previous) if previous is not None else {}
    reused = [(c.case_id, finished[c.task.hash]) for c in cases if c.task.hash in finished]
    executor = execution.make_executor(grid.knee, scenario.sweep.execution)
    by_index = {case.task.index: case for case in cases}
    done, failed, status, created = len(reused), 0, "interrupted", False
    summary = SweepSummary(output=out, n_cases=len(cases), n_reused=len(reused),
                           executor=executor.description, conditions=grid.labels,
                           models=grid.models)  # fmt: skip
    try:
        create_extension_sweep_file(out, _header(scenario, grid), grid.labels, grid.strengths,
                                    grid.models,
                                    [(c.case_id, c.task.hash, c.condition_index, c.model_index)
                                     for c in cases])  # fmt: skip
        created = True
        if previous is not None:
            copy_finished_cases(out, previous, reused)
        reporter.started(len(cases), len(reused), executor.description)
        for case in cases:
            if case.task.hash not in finished:
                executor.submit(case.task)
        while executor.pending:
            for record in executor.wait(POLL_INTERVAL_S):
                case = by_index[record.index]
                write_extension_case(out, case.case_id, record)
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
            finish_extension_sweep_file(out, status, summary.wall_time_s)
            summary.extension_rows = extension_rows(out)
    return summary
