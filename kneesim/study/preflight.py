"""Checks made before a command starts work: where it writes and what it reads back.

The commands call these before any solver runs, so a refused output costs nothing and
never leaves a file behind: ``kneesim run`` and ``kneesim sweep`` check their HDF5 output
(:func:`check_run_output`, :func:`check_sweep_output`), ``kneesim plot`` its PNG and the
result it reads (:func:`check_plot`), ``fit-viscoelastic --split`` its CSV.
"""

from __future__ import annotations

from pathlib import Path

from kneesim.config.inputs import load_yaml_file
from kneesim.config.limits import check_work, configured_time_limit_s, estimate_work, time_limit_s
from kneesim.config.scenario import ScenarioBase
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import resolve_parameter_file
from kneesim.exercises.registry import get_exercise, load_scenario
from kneesim.output.result_files import (
    PLOTTABLE_FORMATS,
    check_output,
    check_result_file,
    reading_result,
)
from kneesim.parameters import DEFAULT_SET_NAME, apply_overrides, data_path, parameter_set_path


def _relative(base: Path, name: str) -> Path:
    p = Path(name)
    return p if p.is_absolute() else base.parent / p


def run_input_files(scenario: ScenarioBase, scenario_path: Path | None) -> list[Path]:
    """Files a run reads: the scenario, its parameter set, bone profiles and tables."""
    files: list[Path] = []
    if scenario_path is not None and Path(scenario_path).is_file():
        files.append(Path(scenario_path))
        param = resolve_parameter_file(scenario, Path(scenario_path))
    else:
        param = None
    param = param or parameter_set_path(DEFAULT_SET_NAME)
    files.append(param)
    try:  # the names a parameter set gives (errors are reported when the knee is built)
        raw = apply_overrides(load_yaml_file(param, "parameter set"),
                              dict(scenario.parameters.overrides), str(param))  # fmt: skip
    except KneesimUserError:
        raw = {}
    if isinstance(raw.get("bone_profiles"), str):
        files.append(_relative(param, raw["bone_profiles"]))
    quadriceps = raw.get("quadriceps")
    if isinstance(quadriceps, dict) and isinstance(quadriceps.get("force_table"), str):
        files.append(data_path(quadriceps["force_table"]))
    extension = getattr(scenario, "knee_extension", None)
    csv = None if extension is None else extension.quadriceps_csv
    if csv is not None and scenario_path is not None:
        files.append(_relative(Path(scenario_path), csv))
    return files


def _output_key(output: Path | None) -> str:
    return "-o" if output is not None else "output.path"


def check_run_output(scenario_path: Path, output: Path | None, force: bool = False) -> Path:
    """The output of ``kneesim run``, checked (see :func:`check_output`), and the run's
    work estimate (refused above the limit unless ``force``); returns the output path."""
    scenario, _ = load_scenario(Path(scenario_path))
    check_work(estimate_work(scenario), str(scenario_path), force)
    configured_time_limit_s()
    out = Path(output) if output is not None else Path(scenario.output.path)
    check_output(out, f"kneesim-result/{scenario.exercise}",
                 run_input_files(scenario, Path(scenario_path)), force=force,
                 key=_output_key(output))  # fmt: skip
    return out


def run_time_limit_s(scenario_path: Path) -> float:
    """Wall-clock limit of ``kneesim run`` on a scenario [s] (``inf``: none): the setting of
    :data:`kneesim.config.limits.TIME_LIMIT_ENV`, else a default from its work estimate."""
    scenario, _ = load_scenario(Path(scenario_path))
    return time_limit_s(estimate_work(scenario).steps)


def check_sweep_output(scenario, source: str, output: Path | None, resume: bool,
                       force: bool = False) -> Path:  # fmt: skip
    """The output of a sweep, checked; with ``resume`` an existing file is validated too."""
    out = Path(output) if output is not None else Path(scenario.output.path)
    check_sweep_work(scenario, source, force)
    configured_time_limit_s()
    kind = sweep_format(scenario.exercise, source)
    source_path = Path(source) if source and Path(source).is_file() else None
    inputs = [file for sc in _point_scenarios(scenario, source)
              for file in run_input_files(sc.base_scenario(), source_path)]  # fmt: skip
    key = _output_key(output)
    if resume and out.exists():
        check_output(out, kind, inputs, force=False, key=key)
        check_result_file(out, (kind,))
        _check_resumable(out, scenario, source)
    else:
        check_output(out, kind, inputs, force=force, key=key)
    return out


def sweep_format(exercise: str, source: str) -> str:
    """The file format of the exercise's sweeps (its sweep plug-in's)."""
    return get_exercise(exercise, source).sweep.format


def _point_scenarios(scenario, source: str) -> list:
    """The sweep scenario of every parameter point (the scenario itself without swept
    parameters)."""
    from kneesim.study.grid import parameter_points

    return [point.scenario for point in parameter_points(scenario, source)]


def check_sweep_work(scenario, source: str, force: bool = False) -> None:
    """A sweep's work estimate: every condition (and the reference) under every model, at
    every parameter point (the largest point's estimate times the number of points)."""
    n_runs = (len(scenario.sweep.conditions) + int(scenario.sweep.reference)) * len(
        scenario.sweep.models)
    points = _point_scenarios(scenario, source)
    estimates = [estimate_work(sc.base_scenario(), max(n_runs, 1) * len(points))
                 for sc in points]  # fmt: skip
    check_work(max(estimates, key=lambda e: e.steps), source, force)


def _check_resumable(path: Path, scenario, source: str) -> None:
    """Read the finished cases an earlier sweep file offers, as ``--resume`` will."""
    with reading_result(path):
        previous = get_exercise(scenario.exercise, source).sweep.previous(path)
        if previous is not None:
            previous.close()


def check_plot(result: Path, output: Path | None) -> None:
    """``kneesim plot``: a kneesim result (or sensitivity study) to read; a PNG path that
    replaces only PNGs."""
    check_result_file(result, PLOTTABLE_FORMATS)
    target = Path(output) if output is not None else Path(result).with_suffix(".png")
    check_output(target, "png", [result], key="-o" if output is not None else "plot")


def check_split_output(target: Path, curves: Path, result: Path | None) -> None:
    """``fit-viscoelastic --split``: the fibre-curve CSV replaces only its own kind."""
    check_output(Path(target), "fibre-curves-csv", [curves, result])
