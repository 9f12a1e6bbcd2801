"""Load -> build -> solve -> write. No maths here; no printing either (a reporter does it).

The scenario names its exercise; the exercise (:mod:`kneesim.exercises.registry`) solves
and writes. Plots find the exercise of a result file the same way.
"""

from __future__ import annotations

import time
from pathlib import Path

import yaml

from kneesim.errors import KneesimUserError
from kneesim.exercises.base import (
    Reporter,
    RunSummary,
    SilentReporter,
    SingleRun,
    build_knee,
    solver_options,
)
from kneesim.exercises.registry import get_exercise, load_scenario
from kneesim.model.knee import resolve_strengths
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.provenance import provenance
from kneesim.output.sensitivity_plots import plot_sensitivity
from kneesim.output.sensitivity_results import is_sensitivity_file, read_sensitivity
from kneesim.output.sweep_plots import plot_sweep
from kneesim.output.sweep_results import is_sweep_result
from kneesim.study.sweep import case_sweep_layout

__all__ = ["Reporter", "RunSummary", "SilentReporter", "build_knee", "plot_result",
           "run_scenario", "solver_options"]  # fmt: skip


def run_scenario(
    scenario_path: Path, output: Path | None = None, reporter: Reporter | None = None
) -> RunSummary:
    """Run a scenario file and write its HDF5 result; returns a summary."""
    start = time.perf_counter()
    scenario_path = Path(scenario_path)
    source = str(scenario_path)
    scenario, _ = load_scenario(scenario_path)
    exercise = get_exercise(scenario.exercise, source)
    knee, parameters_yaml = build_knee(scenario, scenario_path)
    settings = exercise.settings(scenario, source)
    exercise.check_knee(knee, source)
    options = solver_options(scenario)
    header = {
        "exercise": scenario.exercise,
        "scenario_yaml": yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": parameters_yaml,
        "provenance": provenance(),
        "solver": exercise.solver_header(settings, options),
    }  # fmt: skip
    run = SingleRun(
        scenario=scenario, source=source, knee=knee,
        strengths=resolve_strengths(dict(scenario.deficiencies), source), settings=settings,
        options=options, header=header, reporter=reporter or SilentReporter(),
        summary=RunSummary(output=Path(output) if output is not None
                           else Path(scenario.output.path)),
    )  # fmt: skip
    exercise.run(run)
    run.summary.wall_time_s = time.perf_counter() - start
    return run.summary


def plot_result(path: Path, output: Path | None = None) -> list[Path]:
    """Draw the figures a result file supports; returns the PNG paths written.

    The file's ``exercise`` attribute says whose plots they are; a sweep file is drawn by
    its sweep engine's plots.
    """
    path = Path(path)
    if path.is_file() and is_sweep_result(path):
        return plot_sweep(path, output)
    if path.is_file() and is_sensitivity_file(path):  # bands, indices, convergence, ROC areas
        out = Path(output) if output is not None else path.with_suffix(".png")
        out.parent.mkdir(parents=True, exist_ok=True)
        return plot_sensitivity(read_sensitivity(path), out)
    layout = case_sweep_layout(path) if path.is_file() else None
    if layout is not None:
        return layout.plot(path, output)
    base = Path(output) if output is not None else path.with_suffix(".png")
    with open_for_reading(path) as f:
        if f.attrs.get("format") != "kneesim-result":
            raise KneesimUserError("not a kneesim result file", source=str(path))
        exercise = get_exercise(str(f.attrs.get("exercise", "")), str(path))
        base.parent.mkdir(parents=True, exist_ok=True)
        return exercise.plot(f, base)
