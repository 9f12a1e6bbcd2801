"""The sweep engine: one run loop for every sweepable exercise.

Flow (no maths, no printing; a reporter displays progress):

1. resolve the grid through the exercise's sweep plug-in
   (:func:`kneesim.study.grid.build_grid`): parameter points x conditions x models x the
   points of the exercise's axis, every case with its hash;
2. with ``resume``, read the earlier file at the output path into memory and find its
   finished cases by hash (:class:`kneesim.output.sweep_tables.PreviousSweep`; the same
   for every exercise's file);
3. write the new file: its layout and the reused cases, copied from the earlier file, in
   one atomic write;
4. submit every condition's stage (if the exercise has one: the nervous leg's seated
   equilibrium and modes) and every case that needs none; as a stage finishes, store it and
   submit its condition's cases, or record them failed with its message;
5. write the finished cases in one atomic update at most :data:`WRITE_INTERVAL_S` after
   they finish (and at once when nothing else is pending, or when the run is stopped), so
   a file on disk never holds a partly written case and a busy sweep does not spend its
   time rewriting its file;
6. finish the file (the plug-in's analysis, e.g. resonance peaks and modes; the final
   status) and return the summary with the plug-in's summary table.

The plug-in contract is :mod:`kneesim.exercises.sweeping`; nothing here depends on which
exercise runs.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import yaml

from kneesim.output.provenance import provenance
from kneesim.output.sweep_parameters import point_label
from kneesim.output.sweep_tables import SweepCases
from kneesim.study.grid import CaseSpec, SweepGrid, build_grid
from kneesim.study.running import POLL_INTERVAL_S, ExecutionSettings, SweepReporter, SweepSummary
from kneesim.study.schema import SweepScenario
from kneesim.study.worker import (
    STATUS_FAILED,
    STATUS_OK,
    ExerciseRecord,
    ExerciseTask,
    StageRecord,
    StageTask,
)

#: Longest a finished case waits to be written [s]. Each write is an atomic update of the
#: whole file (a copy, then h5py's ~0.3 ms per dataset or attribute written): writing the
#: cases as they arrived, a value per h5py call, took 10.6 s of the 192-case thesis grid's
#: 17.7 s in the writing process, competing with the workers for the cores. A killed sweep
#: loses at most this much finished work.
WRITE_INTERVAL_S = 1.0


def case_label(grid: SweepGrid, spec: CaseSpec) -> str:
    """``ACL 5%, viscoelastic, 30 Hz`` (the axis point, if it has a label; then ``,
    KEY=value unit`` of a swept parameter)."""
    cond = grid.conditions[spec.grid_condition]
    point = point_label(grid.parameters, spec.point) if grid.parameters else ""
    return ", ".join(x for x in (cond.label, spec.model, spec.axis_label, point) if x)


def sweep_cases(grid: SweepGrid) -> SweepCases:
    """The grid as its file stores it."""
    cases = grid.cases
    return SweepCases(
        labels=grid.labels, strengths=np.array([c.strengths for c in grid.conditions[
            :len(grid.labels)]]), models=grid.models, parameters=grid.parameters,
        case_ids=tuple(c.case_id for c in cases), hashes=tuple(c.hash for c in cases),
        condition_index=np.array([c.condition_index for c in cases], dtype=np.int64),
        model_index=np.array([c.model_index for c in cases], dtype=np.int64),
        axis_index=np.array([c.axis_index for c in cases], dtype=np.int64),
        point=np.array([c.point for c in cases], dtype=np.int64),
        conditions=tuple({"label": c.label, "hash": c.hash, "deficiencies": c.deficiencies,
                          "parameters": point_label(grid.parameters, c.point)
                          if grid.parameters else ""} for c in grid.conditions),
        axis=tuple(tuple(p.settings for p in axis) for axis in grid.axis),
    )  # fmt: skip


def sweep_header(grid: SweepGrid) -> dict:
    """Header of the sweep file: resolved scenario, parameters, provenance, solvers."""
    solver = {}
    for model, opts in grid.options.items():
        solver.update({f"{model}_integrator": opts.method, f"{model}_rtol": opts.rtol,
                       f"{model}_atol": opts.atol})  # fmt: skip
    solver.update(grid.exercise.sweep.solver_header(grid.scenario))
    return {
        "exercise": grid.exercise.name,
        "scenario_yaml": yaml.safe_dump(grid.scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": grid.parameters_yaml, "provenance": provenance(), "solver": solver,
    }  # fmt: skip


def _case_task(grid: SweepGrid, spec: CaseSpec, stage=None) -> ExerciseTask:
    cond = grid.conditions[spec.grid_condition]
    return ExerciseTask(exercise=grid.exercise.name, index=spec.index, hash=spec.hash,
                        strengths=cond.strengths, viscoelastic=spec.viscoelastic,
                        settings=spec.settings, options=spec.options, knee=cond.knee,
                        stage=stage, histories=spec.save_histories)  # fmt: skip


class _Run:
    """The state of one sweep while it runs: receives the records (``deliver``)."""

    def __init__(self, grid: SweepGrid, file, executor, reporter: SweepReporter,
                 done: set[int]):  # fmt: skip
        self.grid, self.file, self.executor, self.reporter = grid, file, executor, reporter
        self.done, self.failed, self.failures = done, 0, []

    def start(self) -> None:
        """Submit every stage, and every case that waits for none and has not finished."""
        grid, stage = self.grid, self.grid.exercise.sweep.stage
        if stage is not None:
            for cond in grid.conditions:
                self.executor.submit(StageTask(grid.exercise.name, cond.index, cond.hash,
                                               cond.strengths, cond.stage, cond.knee))
            return
        for spec in grid.cases:
            if spec.index not in self.done:
                self.executor.submit(_case_task(grid, spec))

    def stage_done(self, record: StageRecord) -> None:
        """Store a condition's stage; submit its cases (or record them failed)."""
        self.grid.exercise.sweep.stage.write(self.file, record.condition_index, record)
        specs = [s for s in self.grid.cases if s.grid_condition == record.condition_index
                 and s.index not in self.done]  # fmt: skip
        if record.status != STATUS_OK:
            self.cases_done([ExerciseRecord(s.hash, STATUS_FAILED, record.message, index=s.index)
                             for s in specs])  # fmt: skip
            return
        for s in specs:
            self.executor.submit(_case_task(self.grid, s, record.result))

    def cases_done(self, records: list[ExerciseRecord]) -> None:
        """Write finished cases (one atomic update) and report them."""
        if not records:
            return
        self.file.write_cases(records)
        for r in records:
            spec = self.grid.cases[r.index]
            self.done.add(r.index)
            if r.status != STATUS_OK:
                self.failed += 1
                self.failures.append({"case": spec.case_id, "label": case_label(self.grid, spec),
                                      "message": r.message})  # fmt: skip
            self.reporter.case_finished(r, case_label(self.grid, spec), len(self.done),
                                        self.failed)  # fmt: skip

    def loop(self) -> None:
        """Collect finished work until nothing is pending; write it (module docstring, 5)."""
        batch: list[ExerciseRecord] = []
        written = time.perf_counter()
        try:
            while self.executor.pending:
                for record in self.executor.wait(POLL_INTERVAL_S):
                    record.deliver(self, batch)
                due = time.perf_counter() - written >= WRITE_INTERVAL_S
                if batch and (due or not self.executor.pending):
                    finished, batch = batch, []
                    self.cases_done(finished)
                    written = time.perf_counter()
                self.reporter.tick(len(self.done), self.failed)
        finally:
            self.cases_done(batch)  # what finished before an interrupt or an error


def run_engine(scenario: SweepScenario, source: Path | str, output: Path | None,
               execution: ExecutionSettings, reporter: SweepReporter,
               resume: bool = False) -> SweepSummary:  # fmt: skip
    """Run every case of a sweep and write its file; returns the summary (module docstring).

    With ``resume``, the finished cases of an earlier file at the output path whose hash
    matches are copied instead of run.
    """
    start = time.perf_counter()
    grid = build_grid(scenario, source)
    out = Path(output) if output is not None else Path(scenario.output.path)
    file = grid.exercise.sweep.sweep_file(out, sweep_cases(grid), scenario)
    previous = grid.exercise.sweep.previous(out) if resume else None
    finished = previous.finished if previous is not None else {}
    reused = [(c.index, finished[c.hash]) for c in grid.cases if c.hash in finished]
    executor = execution.make_executor(grid.executor_knees(), scenario.sweep.execution)
    run = _Run(grid, file, executor, reporter, {i for i, _ in reused})
    summary = SweepSummary(output=out, n_cases=len(grid.cases), n_reused=len(reused),
                           executor=executor.description)  # fmt: skip
    status, created = "interrupted", False
    try:
        _remove_stale_temporaries(out)
        file.create(sweep_header(grid), previous, reused)
        created = True
        reporter.started(len(grid.cases), len(reused), executor.description)
        run.start()
        run.loop()
        status = STATUS_FAILED if run.failed else STATUS_OK
    finally:
        executor.close()
        if previous is not None:
            previous.close()
        summary.failures = run.failures
        summary.n_failed = run.failed + (len(grid.cases) - len(run.done))
        summary.wall_time_s = time.perf_counter() - start
        if created:
            findings = file.finish(status, summary.wall_time_s)
            summary.table, summary.peaks = findings.table, list(findings.peaks)
    return summary


def _remove_stale_temporaries(out: Path) -> None:
    """Delete temporary files a killed writer left beside ``out`` (their pid is gone)."""
    for tmp in out.parent.glob(f".{out.name}.tmp-*"):
        try:
            pid = int(tmp.name.rsplit("-", 1)[1])
            os.kill(pid, 0)
        except ProcessLookupError:
            tmp.unlink(missing_ok=True)
        except (ValueError, PermissionError):
            continue


def grid_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """``kneesim validate``'s description of the grid, and its number of cases."""
    grid = build_grid(scenario, source)
    swept = "".join(f"{len(p.values)} values of {p.key} x " for p in grid.parameters)
    axis = grid.exercise.sweep.axis_shape(grid.axis[0])
    return (f"{swept}{len(grid.labels)} conditions x {len(grid.models)} models{axis}",
            len(grid.cases))  # fmt: skip
