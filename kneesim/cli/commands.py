"""Run commands (run, validate, schema, plot, fit-viscoelastic): parse options, delegate to
the runner, report. No physics here."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
import yaml

from kneesim.cli.app import (
    EXIT_FAILED,
    EXIT_USAGE,
    app,
    console,
    err_console,
    fail_usage,
    red,
    refuse_existing_output,
    say_created,
)
from kneesim.errors import KneesimUserError, one_line


def _stop_if_interrupted() -> None:
    """A Ctrl-C that Python swallowed on the way (raised inside a callback it ignores)
    stops the run at the next report instead."""
    from kneesim.study.interrupts import check_requested

    check_requested()


class ConsoleReporter:
    """A rich progress bar on a terminal; plain log lines otherwise."""

    def __init__(self, interactive: bool):
        self.interactive = interactive
        self._progress = None
        self._task = None
        self._last_line = 0.0

    def case_started(self, index, total, label, t_end_s):
        _stop_if_interrupted()
        if self.interactive:
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            if self._progress is None:
                self._progress = Progress(
                    TextColumn("{task.description}"), BarColumn(),
                    TextColumn("t = {task.completed:.3f} s"), TimeElapsedColumn(),
                    console=err_console, transient=True,
                )  # fmt: skip
                self._progress.start()
            self._task = self._progress.add_task(f"case {index + 1}/{total} {label}",
                                                 total=t_end_s)  # fmt: skip
        else:
            err_console.print(f"case {index + 1}/{total}: {label}", highlight=False)
        self._last_line = 0.0

    def progress(self, t_s, t_end_s):
        _stop_if_interrupted()
        if self._progress is not None and self._task is not None:
            self._progress.update(self._task, completed=t_s, total=t_end_s)

    def case_finished(self, index, row):
        if self._progress is not None and self._task is not None:
            self._progress.remove_task(self._task)
        state = "steady" if row["steady_state_reached"] else "not steady"
        line = (f"  {row['frequency_hz']:g} Hz: relative amplitude "
                f"{row['relative_amplitude']:.4f} ({state}, {row['status']}, "
                f"{row['wall_time_s']:.2f} s)")  # fmt: skip
        if row["message"]:
            line += f" - {row['message']}"
        err_console.print(line, highlight=False)

    def message(self, text):
        err_console.print(text, highlight=False)

    def close(self):
        if self._progress is not None:
            self._progress.stop()


SetOption = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY=VALUE",
    help="KEY=VALUE, repeatable: a dotted scenario key (knee.flexion_deg=80) or a "
    "parameter of the knee (contact.tibiofemoral.stiffness_n_per_m2=8e7), validated like "
    "the file")]


def _settings(scenario: Path, texts: list[str] | None):
    """The context in which reading ``scenario`` applies the ``--set`` values."""
    from kneesim.config.settings import command_line_settings, parse_settings
    from kneesim.study.schema import SweepScenario

    return command_line_settings(scenario, parse_settings(texts), SweepScenario.model_fields)


@app.command(epilog="""\b
Examples:
  kneesim run scenarios/nervous_leg.yaml -o results/nervous_leg.h5
  kneesim run scenarios/nervous_leg.yaml --set excitation.frequencies_hz=20 --force
  kneesim run scenarios/drawer.yaml --set contact.tibiofemoral.stiffness_n_per_m2=8e7 --force
""")
def run(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML file")],
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", metavar="H5",
        help="HDF5 output (default: the scenario's output.path)")] = None,
    setting: SetOption = None,
    force: Annotated[bool, typer.Option(
        "--force", help="replace an existing output file (and run above the work limit)")
    ] = False,
) -> None:  # fmt: skip
    """Run a scenario (a single run or a sweep) and write an HDF5 result.

    An existing output file is never replaced without --force.
    """
    try:
        context = _settings(scenario, setting)
    except KneesimUserError as exc:
        fail_usage(exc)
    with context:
        _run(scenario, output, force)


def _run(scenario: Path, output: Path | None, force: bool) -> None:
    from kneesim.cli.study import exit_if_sweep
    from kneesim.output.hdf5 import output_lock
    from kneesim.runner import run_scenario
    from kneesim.study.interrupts import (
        EXIT_INTERRUPTED,
        Interrupted,
        TimedOut,
        run_interruptible,
    )
    from kneesim.study.preflight import check_run_output, run_time_limit_s

    exit_if_sweep(scenario, output, force)
    reporter = ConsoleReporter(sys.stderr.isatty())
    try:
        out = check_run_output(scenario, output, force)
        new_folder = refuse_existing_output(out, "-o" if output else "output.path", force=force)
        if new_folder:
            say_created(out.parent)
        limit = run_time_limit_s(scenario)
        with output_lock(out):
            summary = run_interruptible(lambda: run_scenario(scenario, output, reporter), out,
                                        limit)  # fmt: skip
    except KneesimUserError as exc:
        reporter.close()
        fail_usage(exc)
    except TimedOut as exc:
        reporter.close()
        err_console.print(red("failed", f": {exc}"), highlight=False)
        raise typer.Exit(EXIT_FAILED) from None
    except Interrupted as exc:
        reporter.close()
        err_console.print(red("interrupted", f": {exc}"), highlight=False)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    reporter.close()
    if summary.equilibrium.get("status") == "ok":
        err_console.print(
            f"equilibrium: ankle reaction {summary.equilibrium['ankle_reaction_y_n']:.2f} N",
            highlight=False,
        )
    err_console.print(f"wrote {summary.output} ({summary.wall_time_s:.1f} s)", highlight=False)
    if summary.failed:
        err_console.print(red("some cases failed; partial results were kept"))
        raise typer.Exit(EXIT_FAILED)


@app.command(epilog="""\b
Examples:
  kneesim validate scenarios/drawer.yaml
  kneesim validate scenarios/thesis/full_grid.yaml --set knee.flexion_deg=80
""")
def validate(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML file")],
    setting: SetOption = None,
) -> None:  # fmt: skip
    """Check a scenario (schema, ranges, parameter file) without running it.

    Every schema error of the file is listed, each with its line; exit code 2 if any.
    """
    from kneesim.study.schema import is_sweep_file

    try:
        context = _settings(scenario, setting)
    except KneesimUserError as exc:
        fail_usage(exc)
    with context:
        if _is_sensitivity_study(scenario):
            _validate_sensitivity(scenario)
            return
        _report_schema_errors(scenario)
        if is_sweep_file(scenario):
            _validate_sweep(scenario)
            return
        _validate_run(scenario)


def _report_schema_errors(scenario: Path) -> None:
    """Every schema error of the file, one line each with its line number; exit 2 if any."""
    from pydantic import ValidationError

    from kneesim.config.scenario import misplaced_block_errors
    from kneesim.config.yaml_io import (
        all_validation_errors,
        load_yaml_mapping,
        scenario_key_lines,
    )
    from kneesim.exercises.registry import Scenario
    from kneesim.study.schema import SweepScenario, is_sweep_mapping

    try:
        raw = load_yaml_mapping(scenario, "scenario")
    except KneesimUserError as exc:
        fail_usage(exc)
    model = SweepScenario if is_sweep_mapping(raw) else Scenario
    lines = scenario_key_lines(scenario)
    errors = misplaced_block_errors(model, raw, str(scenario), lines)
    misplaced = {k for k, _ in model.misplaced_blocks(raw)}
    try:  # the blocks of other exercises are reported above; the rest is checked here
        model.model_validate({k: v for k, v in raw.items() if k not in misplaced})
    except ValidationError as exc:
        errors += all_validation_errors(exc, str(scenario), lines)
    if errors:
        for error in sorted(errors, key=_line_number):
            err_console.print(red("error:", " " + one_line(error)), highlight=False)
        if len(errors) > 1:
            err_console.print(f"{scenario}: {len(errors)} errors", highlight=False)
        raise typer.Exit(EXIT_USAGE) from None


def _line_number(error: KneesimUserError) -> int:
    """The line an error names (errors without one, e.g. from --set, come last)."""
    _, _, line = (error.source or "").rpartition(": line ")
    return int(line) if line.isdigit() else sys.maxsize


def _validate_run(scenario: Path) -> None:
    from kneesim.config.limits import check_work, estimate_work
    from kneesim.exercises.base import build_knee
    from kneesim.exercises.registry import get_exercise, load_scenario

    try:
        sc, _ = load_scenario(scenario)
        exercise = get_exercise(sc.exercise, str(scenario))
        check_work(estimate_work(sc), str(scenario))
        build_knee(sc, scenario)
        exercise.settings(sc, str(scenario))  # reads and checks any file the block names
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(f"{scenario}: ok ({sc.exercise}, {sc.ligament_model}"
                  f"{exercise.describe(sc)})", highlight=False)  # fmt: skip


def _is_sensitivity_study(scenario: Path) -> bool:
    """A nervous-leg sweep with a ``sensitivity`` block (``kneesim sensitivity``'s input)."""
    from kneesim.config.yaml_io import load_yaml_mapping
    from kneesim.study.sensitivity import SENSITIVITY_KEY

    try:
        return SENSITIVITY_KEY in load_yaml_mapping(scenario, "scenario")
    except KneesimUserError as exc:
        fail_usage(exc)


def _validate_sensitivity(scenario: Path) -> None:
    """``kneesim validate`` of a sensitivity study: the study, its sweep and its uncertainty
    file are validated; nothing runs."""
    from kneesim.study.sensitivity import load_study, study_uncertainty
    from kneesim.study.sweep import sweep_shape

    try:
        study = load_study(scenario)
        uncertainty, _ = study_uncertainty(study, str(scenario))
        shape, n_cases = sweep_shape(study.sweep, str(scenario))
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(f"{scenario}: ok (sensitivity study: {study.spec.samples} knees x {shape} = "
                  f"{study.spec.samples * n_cases} cases, {len(uncertainty.names)} "
                  "uncertain parameters)", highlight=False)  # fmt: skip


def _validate_sweep(scenario: Path) -> None:
    """``kneesim validate`` of a sweep file: the grid is resolved, nothing runs."""
    from kneesim.study.preflight import check_sweep_work
    from kneesim.study.schema import load_sweep_scenario
    from kneesim.study.sweep import sweep_shape

    try:
        sweep, _ = load_sweep_scenario(scenario)
        check_sweep_work(sweep, str(scenario))
        shape, n_cases = sweep_shape(sweep, str(scenario))
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(f"{scenario}: ok (sweep of {sweep.exercise}: {shape} = {n_cases} cases)",
                  highlight=False)  # fmt: skip


@app.command(epilog="""\b
Examples:
  kneesim schema > kneesim-scenario.schema.json
  kneesim schema --sweep
""")
def schema(
    sweep: Annotated[bool, typer.Option("--sweep", help="the schema of sweep files")] = False,
) -> None:
    """Print the JSON Schema of scenario files (run scenarios, or sweeps with --sweep).

    The same schemas ship in the repository's schema/ folder for editors; a
    "# yaml-language-server: $schema=..." first line in a scenario points an editor at one.
    """
    from kneesim.study.schema import json_schema_text

    sys.stdout.write(json_schema_text(sweep=sweep))


@app.command(epilog="""\b
Examples:
  kneesim plot results/nervous_leg.h5
  kneesim plot results/sweep.h5 -o results/figures/sweep.png
""")
def plot(
    result: Annotated[Path, typer.Argument(help="HDF5 result file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", metavar="PNG",
    help="PNG path")] = None,
) -> None:
    """Plot a result file (time response, frequency response, drawer test) as PNG."""
    from kneesim.output.result_files import reading_result
    from kneesim.runner import plot_result
    from kneesim.study.preflight import check_plot

    try:
        check_plot(result, output)
        with reading_result(result):
            written = plot_result(result, output)
    except KneesimUserError as exc:
        fail_usage(exc)
    for p in written:
        console.print(f"wrote {p}", highlight=False)


@app.command("parameter-sets", epilog="""\b
Example:
  kneesim parameter-sets
""")
def parameter_sets() -> None:
    """List the shipped parameter sets (a scenario picks one with parameters.set: NAME)."""
    from kneesim.parameters import describe_parameter_sets

    for name, description, default in describe_parameter_sets():
        console.print(f"{name}{' (default)' if default else ''}: {description}", highlight=False)


@app.command(epilog="""\b
Examples:
  kneesim check --static-only
  kneesim check --set granados2015_table5 -f 10:40:5 -o results/check.md
""")
def check(
    parameter_set: Annotated[str | None, typer.Option(
        "--set", metavar="NAME",
        help="shipped parameter set to check (default: the default set)")] = None,
    parameters: Annotated[Path | None, typer.Option(
        "--parameters", metavar="YAML",
        help="parameter-set YAML file to check instead of a shipped set")] = None,
    output: Annotated[Path, typer.Option(
        "-o", "--output", metavar="FILE", help="report file: .json, .md (Markdown table) or .csv")
    ] = Path("results/check.json"),
    frequencies: Annotated[str | None, typer.Option(
        "--frequencies", "-f", metavar="HZ",
        help="nervous-leg grid [Hz]: comma list or start:stop:step "
        "(default 5:40:1)")] = None,
    static_only: Annotated[bool, typer.Option(
        "--static-only", help="only the static targets P1-P4 and C1 (seconds, not minutes)")
    ] = False,
) -> None:
    """Grade a parameter set against the physiological (P1-P4) and thesis targets (C1-C4, D1).

    Prints a table of target, value and pass/fail, writes it to --output, and exits 1 if a
    target is missed.
    """
    from kneesim.model.knee import build_knee_model
    from kneesim.parameters import DEFAULT_SET_NAME, load_parameter_set, parameter_set_path
    from kneesim.study import check as checking
    from kneesim.study.grid import parse_frequencies

    try:
        if parameter_set is not None and parameters is not None:
            raise KneesimUserError("give --set or --parameters, not both", key="--set")
        if output.suffix not in (".json", ".md", ".csv"):
            raise KneesimUserError("the report file must end in .json, .md or .csv",
                                   key="--output")  # fmt: skip
        path = parameters or parameter_set_path(parameter_set or DEFAULT_SET_NAME, key="--set")
        params, profiles, _ = load_parameter_set(path)
        grid = checking.DEFAULT_GRID_HZ if frequencies is None else parse_frequencies(frequencies)
    except KneesimUserError as exc:
        fail_usage(exc)
    err_console.print(f"checking {params.name} ({path.name})"
                      + ("" if static_only else f", nervous leg at {len(grid)} frequencies "
                         "x 3 conditions (minutes)"), highlight=False)  # fmt: skip
    report = checking.run_check(build_knee_model(params, profiles), params.name, grid,
                                nervous_leg=not static_only)  # fmt: skip
    _print_check(report)
    text = {".json": lambda r: json.dumps(r.as_dict(), indent=1) + "\n",
            ".md": checking.markdown_table, ".csv": checking.csv_table}[output.suffix](report)
    output.parent.mkdir(parents=True, exist_ok=True)
    partial = output.with_name(f".{output.name}.partial")
    partial.write_text(text, encoding="utf-8")
    partial.replace(output)
    err_console.print(f"wrote {output}", highlight=False)
    if not report.all_passed:
        raise typer.Exit(EXIT_FAILED)


def _print_check(report) -> None:
    from rich.table import Table
    from rich.text import Text

    from kneesim.study.check import report_rows

    table = Table(title=f"kneesim check: {report.parameter_set}")
    for column in ("#", "test", "target", "value", "result"):
        table.add_column(column)
    for row in report_rows(report):
        style = {"PASS": "green", "fail": "red"}.get(row[-1], "")
        table.add_row(*(Text(c) for c in row[:-1]), Text(row[-1], style=style))
    console.print(table)


@app.command("fit-viscoelastic", epilog="""\b
Examples:
  kneesim fit-viscoelastic curves.csv --reference-rate 0.01
  kneesim fit-viscoelastic acl_curves.csv --split ACL --fibre-forces results/drawer.h5
""")
def fit_viscoelastic(
    curves: Annotated[Path, typer.Argument(help="multi-rate curves CSV")],
    reference_rate: Annotated[
        float | None, typer.Option(help="strain rate of the reference curve [1/s]")
    ] = None,
    split: Annotated[
        str | None, typer.Option(help="treat the curves as whole ACL, PCL or MCL data and "
                                 "split them into fibre curves (thesis 4.7.3)")
    ] = None,
    fibre_forces: Annotated[
        Path | None, typer.Option(help="kneesim result file with the model's fibre forces")
    ] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output",
                                                help="CSV for the split fibre curves")] = None,
) -> None:
    """Fit alpha(strain rate) = C0 + C1 r + C2 r^2 + C3 r^3 (thesis Eqs. 40-41).

    With --split, instead split whole-ligament curves into fibre curves with factors
    fitted to the fibre forces of a kneesim result (--fibre-forces).
    """
    from kneesim.analysis.viscoelastic_fit import fit_viscoelastic_csv

    if split is not None:
        _split_fibres(curves, split, fibre_forces, output)
        return
    try:
        fit = fit_viscoelastic_csv(curves, reference_rate=reference_rate)
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(str(fit), highlight=False)
    snippet = {"viscoelastic": {
        "coefficients": [float(c) for c in fit.coefficients],
        "strain_rate_min_per_s": float(fit.rate_min_per_s),
        "strain_rate_max_per_s": float(fit.rate_max_per_s),
        "source": fit.source,
    }}  # fmt: skip
    console.print("\nparameter-file block:\n" + yaml.safe_dump(snippet, sort_keys=False),
                  highlight=False)  # fmt: skip


def _split_fibres(curves: Path, ligament: str, result: Path | None, output: Path | None):
    from kneesim.analysis.fibre_split import split_curves, write_fibre_curves
    from kneesim.output.result_files import check_result_file, reading_result
    from kneesim.study.preflight import check_split_output

    target = output or curves.with_name(f"{curves.stem}_{ligament}_fibres.csv")
    try:
        if result is None:
            raise KneesimUserError("--split needs --fibre-forces RESULT.h5", key="--fibre-forces")
        check_split_output(target, curves, result)
        check_result_file(result, formats=None)
        with reading_result(result):
            factors, rows = split_curves(curves, result, ligament)
    except KneesimUserError as exc:
        fail_usage(exc)
    names = {"ACL": ["a1"], "PCL": ["a1"], "MCL": ["a3", "a4"]}[ligament]
    console.print(f"{ligament} split factors: " + ", ".join(
        f"{n} = {a:.6g}" for n, a in zip(names, factors, strict=True)), highlight=False)
    write_fibre_curves(target, rows, ligament, factors, str(result))
    console.print(f"wrote {target}", highlight=False)
