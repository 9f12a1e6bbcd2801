"""Run a sweep: plan the grid, fan the cases out, write each as it finishes, analyse.

Flow (no maths, no printing; a reporter displays progress):

1. resolve the grid (:func:`kneesim.study.grid.build_grid`), build the knee once (once
   per parameter point in a sweep over parameters: every worker holds each point's knee);
2. with ``resume``, read the finished (status ok) cases of the existing file by hash;
3. write a new file holding the layout and the reused cases (one atomic write);
4. submit one task per condition (seated equilibrium + linearised modes); as each
   finishes, submit its cases that still have to run, or record them failed if there is
   no equilibrium;
5. write every finished case as it arrives (cases arriving together share one write);
6. analyse: resonance peaks per condition and model, the modes table; final status.

That is the ``frequency_response`` engine; exercises swept case by case (``sweep_engine =
"cases"``: the knee extension, passive flexion, laxity) run on
:mod:`kneesim.study.case_sweep`, each with its own file layout.
:func:`run_sweep` picks the engine the scenario's exercise declares.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import yaml

from kneesim.analysis.resonance import METHOD as RESONANCE_METHOD
from kneesim.analysis.resonance import find_resonances
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import solver_options
from kneesim.exercises.registry import get_exercise
from kneesim.output.provenance import provenance
from kneesim.output.sweep_parameters import point_label, point_labels
from kneesim.output.sweep_results import (
    SweepLayout,
    create_sweep_file,
    finish_sweep_file,
    is_sweep_result,
    read_finished_cases,
    write_analysis,
    write_cases,
    write_condition,
)
from kneesim.study.case_sweep import case_grid_shape, run_case_sweep
from kneesim.study.grid import CaseSpec, SweepGrid, build_grid
from kneesim.study.running import (
    POLL_INTERVAL_S,
    ExecutionSettings,
    SilentSweepReporter,
    SweepReporter,
    SweepSummary,
)
from kneesim.study.schema import SweepScenario
from kneesim.study.worker import (
    STATUS_FAILED,
    STATUS_OK,
    CaseRecord,
    CaseTask,
    ConditionRecord,
    ConditionTask,
)


def case_label(grid: SweepGrid, spec: CaseSpec) -> str:
    """``ACL 5%, viscoelastic, 30 Hz`` (then ``, KEY=value unit`` of a swept parameter)."""
    cond = grid.conditions[_flat_condition(spec)]
    label = f"{cond.label}, {spec.model}, {spec.settings.frequency_hz:g} Hz"
    point = point_label(grid.parameters, spec.point) if grid.parameters else ""
    return f"{label}, {point}" if point else label


def _flat_condition(spec: CaseSpec) -> int:
    """Index of a case's condition in ``SweepGrid.conditions`` (over every point)."""
    return spec.grid_condition if spec.grid_condition >= 0 else spec.condition_index


def grid_layout(grid: SweepGrid) -> SweepLayout:
    """The file layout of a grid."""
    return SweepLayout(
        conditions=grid.labels or tuple(c.label for c in grid.conditions), models=grid.models,
        frequencies_hz=grid.frequencies_hz, amplitudes_m=grid.amplitudes_m,
        strengths=np.array([c.strengths for c in grid.conditions[:len(grid.labels) or None]]),
        case_ids=tuple(c.case_id for c in grid.cases),
        case_hashes=tuple(c.hash for c in grid.cases),
        case_grid_index=np.array([(c.condition_index, c.model_index, c.frequency_index)
                                  for c in grid.cases], dtype=np.int64).reshape(-1, 3),
        parameters=grid.parameters,
        case_point=np.array([c.point for c in grid.cases], dtype=np.int64)
        if grid.parameters else None,
        point_amplitudes_m=grid.point_amplitudes_m if grid.parameters else None,
    )  # fmt: skip


def sweep_header(grid: SweepGrid) -> dict:
    """Header of the sweep file: resolved scenario, parameters, provenance, solvers."""
    base = grid.scenario.base_scenario()
    solver = {}
    for model in grid.models:
        opts = solver_options(base, model)
        solver.update({f"{model}_integrator": opts.method, f"{model}_rtol": opts.rtol,
                       f"{model}_atol": opts.atol})
    solver["max_step_s"] = base.solver.max_step_s
    return {
        "exercise": "nervous_leg",
        "scenario_yaml": yaml.safe_dump(grid.scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": grid.parameters_yaml, "provenance": provenance(), "solver": solver,
    }  # fmt: skip


def _case_task(spec: CaseSpec, grid: SweepGrid, record: ConditionRecord) -> CaseTask:
    cond = grid.conditions[_flat_condition(spec)]
    return CaseTask(index=spec.index, hash=spec.hash, strengths=cond.strengths,
                    viscoelastic=spec.viscoelastic, settings=spec.settings,
                    options=spec.options, save_histories=spec.save_histories,
                    equilibrium=record.equilibrium, knee=cond.knee)  # fmt: skip


def _previous_cases(output: Path, resume: bool) -> dict[str, CaseRecord]:
    if not resume or not output.exists():
        return {}
    if not is_sweep_result(output):
        raise KneesimUserError("--resume needs an earlier kneesim sweep file here; remove it "
                               "or choose another -o", source=str(output))
    return read_finished_cases(output)


class _SweepRun:
    """The state of one sweep while it runs."""

    def __init__(self, grid: SweepGrid, output: Path, reporter: SweepReporter):
        self.grid, self.output, self.reporter = grid, output, reporter
        self.layout = grid_layout(grid)
        self.records: dict[int, CaseRecord] = {}
        self.conditions: dict[int, ConditionRecord] = {}
        self.failed = 0

    def store(self, records: list[CaseRecord], reused: bool = False) -> None:
        write_cases(self.output, self.layout, records, reused)
        for r in records:
            self.records[r.index] = r
            self.failed += r.status != STATUS_OK
            spec = self.grid.cases[r.index]
            self.reporter.case_finished(r, case_label(self.grid, spec), len(self.records),
                                        self.failed)

    def condition_done(self, record: ConditionRecord, executor) -> None:
        self.conditions[record.condition_index] = record
        write_condition(self.output, record.condition_index, record)
        specs = [s for s in self.grid.cases if _flat_condition(s) == record.condition_index
                 and s.index not in self.records]  # fmt: skip
        if record.status != STATUS_OK:
            failed = []
            for s in specs:
                r = CaseRecord(s.hash, STATUS_FAILED, record.message, s.settings.frequency_hz,
                               s.settings.amplitude_m, s.viscoelastic, index=s.index)
                failed.append(r)
            self.store(failed)
            return
        for s in specs:
            executor.submit(_case_task(s, self.grid, record))


def run_sweep(
    scenario: SweepScenario, source: Path | str, output: Path | None = None, *,
    execution: ExecutionSettings | None = None, resume: bool = False,
    reporter: SweepReporter | None = None,
) -> SweepSummary:  # fmt: skip
    """Run every case of a sweep and write its HDF5 file; returns a summary.

    Parameters
    ----------
    scenario : SweepScenario
        The validated sweep.
    source : path or str
        Where it came from (relative parameter files are resolved against it).
    output : path, optional
        HDF5 file; default ``scenario.output.path``.
    execution : ExecutionSettings, optional
        Executor overrides (command-line options).
    resume : bool
        Reuse the finished cases of an existing file at ``output`` (matched by hash).
    reporter : SweepReporter, optional
        Progress display.
    """
    reporter = reporter or SilentSweepReporter()
    execution = execution or ExecutionSettings()
    run, _ = ENGINES[get_exercise(scenario.exercise, str(source)).sweep_engine]
    return run(scenario, source, output, execution, reporter, resume)


def run_frequency_sweep(scenario: SweepScenario, source: Path | str, output: Path | None,
                        execution: ExecutionSettings, reporter: SweepReporter,
                        resume: bool = False) -> SweepSummary:  # fmt: skip
    """The nervous-leg engine: conditions x models x frequencies (see the module docstring)."""
    start = time.perf_counter()
    grid = build_grid(scenario, source)
    out = Path(output) if output is not None else Path(scenario.output.path)
    previous = _previous_cases(out, resume)
    run = _SweepRun(grid, out, reporter)
    reused = []
    for spec in grid.cases:
        if spec.hash in previous:
            rec = previous[spec.hash]
            rec.index = spec.index
            reused.append(rec)
    meta = [{"label": c.label, "hash": c.hash, "deficiencies": c.deficiencies,
             "parameters": point_label(grid.parameters, c.point) if grid.parameters else ""}
            for c in grid.conditions]  # fmt: skip
    executor = execution.make_executor(grid.knees if grid.parameters else grid.knee,
                                       scenario.sweep.execution)  # fmt: skip
    status, created = "interrupted", False
    try:
        _remove_stale_temporaries(out)
        create_sweep_file(out, run.layout, sweep_header(grid), meta, reused)
        created = True
        run.records.update({r.index: r for r in reused})
        reporter.started(len(grid.cases), len(reused), executor.description)
        for cond in grid.conditions:
            flexion = grid.flexion_rad if np.isnan(cond.flexion_rad) else cond.flexion_rad
            executor.submit(ConditionTask(cond.index, cond.hash, cond.strengths, flexion,
                                          grid.models, scenario.sweep.analysis.modes,
                                          cond.knee))  # fmt: skip
        while executor.pending:
            done = executor.wait(POLL_INTERVAL_S)
            cases = [r for r in done if isinstance(r, CaseRecord)]
            if cases:
                run.store(cases)
            for r in done:
                if isinstance(r, ConditionRecord):
                    run.condition_done(r, executor)
            reporter.tick(len(run.records), run.failed)
        status = STATUS_FAILED if run.failed else STATUS_OK
    finally:
        executor.close()
        if created:
            summary = _analyse(run, scenario, out, executor.description, len(reused))
            summary.wall_time_s = time.perf_counter() - start
            finish_sweep_file(out, status, summary.wall_time_s)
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


def _grid_array(run: _SweepRun, name: str) -> np.ndarray:
    """(condition over every point, model, frequency) values of the finished cases."""
    grid = run.grid
    values = np.full((len(grid.conditions), len(grid.models), len(grid.frequencies_hz)), np.nan)
    for i, r in run.records.items():
        spec = grid.cases[i]
        values[_flat_condition(spec), spec.model_index, spec.frequency_index] = getattr(r, name)
    return values


def _analyse(run: _SweepRun, scenario: SweepScenario, out: Path, executor: str,
             n_reused: int) -> SweepSummary:  # fmt: skip
    """Resonance peaks and modes of what has finished; stored in the file."""
    grid = run.grid
    ratio = _grid_array(run, "relative_amplitude")
    peaks = []
    for c, cond in enumerate(grid.conditions):
        for m, model in enumerate(grid.models):
            for p in find_resonances(grid.frequencies_hz, ratio[c, m],
                                     scenario.sweep.analysis.min_prominence):  # fmt: skip
                peaks.append({"condition": cond.label, "model": model, "condition_index": c,
                              "point": cond.point,
                              "model_index": m, "frequency_hz": p.frequency_hz,
                              "height": p.height, "grid_frequency_hz": p.grid_frequency_hz,
                              "grid_height": p.grid_height, "prominence": p.prominence,
                              "at_edge": p.at_edge})
    modes: dict[tuple[int, int, str], list] = {}
    for c, record in run.conditions.items():
        for key, analysis in record.modes.items():
            model, lin = key.split("/")
            if model in grid.models:
                modes[(c, grid.models.index(model), lin)] = list(analysis.modes)
    primary = scenario.sweep.analysis.linearisation
    write_analysis(out, run.layout, peaks, modes, primary, RESONANCE_METHOD)
    failures = [{"case": grid.cases[i].case_id, "label": case_label(grid, grid.cases[i]),
                 "message": r.message} for i, r in sorted(run.records.items())
                if r.status != STATUS_OK]  # fmt: skip
    missing = len(grid.cases) - len(run.records)
    return SweepSummary(
        output=out, n_cases=len(grid.cases), n_failed=len(failures) + missing,
        n_reused=n_reused, executor=executor, failures=failures, peaks=peaks, modes=modes,
        conditions=tuple(c.label for c in grid.conditions), models=grid.models,
        linearisation=primary, points=point_labels(grid.parameters),
    )


def frequency_grid_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """``kneesim validate``'s description of the grid, and its number of cases."""
    grid = build_grid(scenario, source)
    return (f"{parameters_shape(grid.parameters)}{len(grid.labels)} conditions x "
            f"{len(grid.models)} models x {len(grid.frequencies_hz)} frequencies",
            len(grid.cases))  # fmt: skip


def parameters_shape(parameters) -> str:
    """``2 values of KEY x `` per swept key ("" without any)."""
    return "".join(f"{len(p.values)} values of {p.key} x " for p in parameters)


#: The sweep engines by the ``sweep_engine`` an exercise declares: how to run a sweep and
#: how to describe its grid.
ENGINES = {
    "frequency_response": (run_frequency_sweep, frequency_grid_shape),
    "cases": (run_case_sweep, case_grid_shape),
}


def sweep_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """The grid of a sweep (resolved; nothing runs): its description and number of cases."""
    return ENGINES[get_exercise(scenario.exercise, source).sweep_engine][1](scenario, source)
