"""kneesim command line: parse options, call the runner, report. No physics here."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer
import yaml
from rich.console import Console
from rich.text import Text

from kneesim.errors import KneesimUserError, one_line

app = typer.Typer(
    name="kneesim",
    help="Two-dimensional dynamic knee model with viscoelastic ligaments (after Granados 2015).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
# markup=False: paths, keys, labels and messages are user text and print literally
console = Console(soft_wrap=True, markup=False)
err_console = Console(stderr=True, soft_wrap=True, markup=False)

EXIT_FAILED, EXIT_USAGE = 1, 2


def red(text: str, rest: str = "") -> Text:
    """``text`` in red, then ``rest`` (user text) unstyled; never parsed as markup."""
    return Text.assemble((text, "red"), rest)


def fail_usage(exc: Exception) -> None:
    """One clear line on stderr and exit code 2 (user mistakes never show a traceback)."""
    err_console.print(Text.assemble(("error:", "bold red"), " " + one_line(exc)),
                      highlight=False, soft_wrap=True)  # fmt: skip
    raise typer.Exit(EXIT_USAGE)


class ConsoleReporter:
    """A rich progress bar on a terminal; plain log lines otherwise."""

    def __init__(self, interactive: bool):
        self.interactive = interactive
        self._progress = None
        self._task = None
        self._last_line = 0.0

    def case_started(self, index, total, label, t_end_s):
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


@app.command()
def run(
    scenario: Annotated[Path, typer.Argument(help="scenario YAML file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="HDF5 output")] = None,
    force: Annotated[bool, typer.Option(
        "--force", help="replace an existing kneesim result of another kind")] = False,
) -> None:  # fmt: skip
    """Run a scenario (a single run or a sweep) and write an HDF5 result."""
    from kneesim.config.preflight import check_run_output
    from kneesim.interrupts import EXIT_INTERRUPTED, Interrupted, run_interruptible
    from kneesim.output.hdf5 import output_lock
    from kneesim.runner import run_scenario

    cli_study.exit_if_sweep(scenario, output, force)
    reporter = ConsoleReporter(sys.stderr.isatty())
    try:
        out = check_run_output(scenario, output, force)
        with output_lock(out):
            summary = run_interruptible(lambda: run_scenario(scenario, output, reporter), out)
    except KneesimUserError as exc:
        reporter.close()
        fail_usage(exc)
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


@app.command()
def validate(scenario: Annotated[Path, typer.Argument(help="scenario YAML file")]) -> None:
    """Check a scenario (schema, ranges, parameter file) without running it."""
    from kneesim.config.limits import check_work, estimate_work
    from kneesim.config.scenario import load_scenario
    from kneesim.exercises.knee_extension import extension_settings_from_block
    from kneesim.runner import build_knee
    from kneesim.study.schema import is_sweep_file

    if is_sweep_file(scenario):
        _validate_sweep(scenario)
        return
    try:
        sc, _ = load_scenario(scenario)
        check_work(estimate_work(sc), str(scenario))
        build_knee(sc, scenario)
        if sc.exercise == "knee_extension":  # reads and checks the quadriceps table
            extension_settings_from_block(sc.knee_extension, scenario)
    except KneesimUserError as exc:
        fail_usage(exc)
    detail = ("" if sc.exercise in ("knee_extension", "drawer")
              else f", {len(sc.excitation.frequencies_hz)} frequencies")  # fmt: skip
    console.print(f"{scenario}: ok ({sc.exercise}, {sc.ligament_model}{detail})",
                  highlight=False)  # fmt: skip


def _validate_sweep(scenario: Path) -> None:
    """``kneesim validate`` of a sweep file: the grid is resolved, nothing runs."""
    from kneesim.config.preflight import check_sweep_work
    from kneesim.study.extension_sweep import extension_grid
    from kneesim.study.grid import build_grid
    from kneesim.study.schema import load_sweep_scenario

    try:
        sweep, _ = load_sweep_scenario(scenario)
        check_sweep_work(sweep, str(scenario))
        if sweep.exercise == "knee_extension":
            grid = extension_grid(sweep, str(scenario))
            shape = f"{len(grid.labels)} conditions x {len(grid.models)} models"
        else:
            grid = build_grid(sweep, scenario)
            shape = (f"{len(grid.conditions)} conditions x {len(grid.models)} models x "
                     f"{len(grid.frequencies_hz)} frequencies")  # fmt: skip
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(f"{scenario}: ok (sweep of {sweep.exercise}: {shape} = {len(grid.cases)} "
                  "cases)", highlight=False)  # fmt: skip


@app.command()
def schema(
    sweep: Annotated[bool, typer.Option("--sweep", help="the schema of sweep files")] = False,
) -> None:
    """Print the JSON Schema of scenario files (run scenarios, or sweeps with --sweep)."""
    from kneesim.config.scenario import Scenario
    from kneesim.study.schema import SweepScenario

    print(json.dumps((SweepScenario if sweep else Scenario).model_json_schema(), indent=2))


@app.command()
def plot(
    result: Annotated[Path, typer.Argument(help="HDF5 result file")],
    output: Annotated[Path | None, typer.Option("-o", "--output", help="PNG path")] = None,
) -> None:
    """Plot a result file (time response, frequency response, drawer test) as PNG."""
    from kneesim.config.preflight import check_plot
    from kneesim.config.results import reading_result
    from kneesim.output.plots import plot_result

    try:
        check_plot(result, output)
        with reading_result(result):
            written = plot_result(result, output)
    except KneesimUserError as exc:
        fail_usage(exc)
    for p in written:
        console.print(f"wrote {p}", highlight=False)


@app.command("fit-viscoelastic")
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
    from kneesim.config.preflight import check_split_output
    from kneesim.config.results import check_result_file, reading_result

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


def main() -> None:  # pragma: no cover - console-script entry
    app()


# Study commands (sweep, modes, compare) live in their own module and register on `app`.
from kneesim import cli_study  # noqa: E402,F401
