"""Study commands (sweep, modes, compare); registered on :data:`kneesim.cli.app.app`.

Commands parse options and delegate to :mod:`kneesim.study`; this module only displays.
``exit_if_sweep`` lets ``kneesim run`` hand sweep scenarios over to the code here;
``kneesim plot`` recognises sweep files in :func:`kneesim.runner.plot_result`.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from kneesim.cli.app import EXIT_FAILED, app, console, err_console, fail_usage, red
from kneesim.errors import KneesimUserError
from kneesim.study.interrupts import check_requested

#: Seconds between progress lines when stderr is not a terminal.
PLAIN_PROGRESS_INTERVAL_S = 10.0
#: Rows of differences printed by ``kneesim compare`` before "... and N more".
MAX_DIFFERENCE_ROWS = 40
EXIT_INTERRUPTED = 130
MODEL_CHOICES = ("elastic", "viscoelastic", "both")


class SweepConsoleReporter:
    """Rich progress (done/total, failures, elapsed, remaining) on a terminal; plain
    periodic lines otherwise, plus one line per failed case."""

    def __init__(self, interactive: bool):
        self.interactive = interactive
        self._progress = None
        self._task = None
        self._start = time.perf_counter()
        self._last_line = 0.0
        self._total = self._reused = 0
        self._last_done = -1

    def started(self, total: int, reused: int, executor: str) -> None:
        self._total, self._reused = total, reused
        self._start = self._last_line = time.perf_counter()
        err_console.print(f"sweep: {total} cases ({reused} reused) on {executor}",
                          highlight=False)  # fmt: skip
        if self.interactive:
            from rich import progress as rp

            self._progress = rp.Progress(
                rp.TextColumn("cases"), rp.BarColumn(), rp.MofNCompleteColumn(),
                rp.TextColumn("[red]{task.fields[failed]} failed"), rp.TimeElapsedColumn(),
                rp.TextColumn("remaining"), rp.TimeRemainingColumn(), console=err_console,
            )  # fmt: skip
            self._progress.start()
            self._task = self._progress.add_task("sweep", total=total, completed=reused,
                                                 failed=0)  # fmt: skip

    def _remaining_s(self, done: int) -> float:
        ran = done - self._reused
        if ran <= 0:
            return math.nan
        return (time.perf_counter() - self._start) / ran * (self._total - done)

    def case_finished(self, record, label: str, done: int, failed: int) -> None:
        check_requested()  # Ctrl-C inside a case run in this process (-j 1)
        if record.status != "ok":
            err_console.print(red("failed", f": {label}: {record.message}"), highlight=False)
        self.tick(done, failed)

    def tick(self, done: int, failed: int) -> None:
        if self._progress is not None:
            self._progress.update(self._task, completed=done, failed=failed)
            return
        now = time.perf_counter()
        final = done == self._total and self._last_done != done
        if now - self._last_line < PLAIN_PROGRESS_INTERVAL_S and not final:
            return
        self._last_line, self._last_done = now, done
        remaining = self._remaining_s(done)
        rest = f", about {remaining:.0f} s remaining" if math.isfinite(remaining) else ""
        err_console.print(f"sweep: {done}/{self._total} cases done, {failed} failed, "
                          f"{now - self._start:.0f} s elapsed{rest}", highlight=False)  # fmt: skip

    def message(self, text: str) -> None:
        err_console.print(text, highlight=False)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


def _format_modes(modes: list, limit: int = 2) -> str:
    oscillatory = [m for m in modes if m.oscillatory]
    if not modes:
        return "-"
    if not oscillatory:
        return "overdamped"
    return ", ".join(f"{m.natural_frequency_hz:.1f} ({round(m.damping_ratio, 2) + 0.0:.2f})"
                     for m in oscillatory[:limit])  # fmt: skip


def _format_peaks(peaks: list[dict]) -> str:
    """Interior peaks as ``f (height)``; an edge maximum says where the curve still rises."""
    parts = [f"edge max at {p['frequency_hz']:g} ({p['height']:.4f})" if p["at_edge"]
             else f"{p['frequency_hz']:.1f} ({p['height']:.4f})" for p in peaks]  # fmt: skip
    return ", ".join(parts) or "none"


def print_case_table(summary) -> None:
    """Case-by-case sweep: the exercise's per-case table (e.g. the knee extension's time to
    full extension and peak forces)."""
    from rich.markup import escape

    table = Table(title=escape(summary.table.title))
    for col in summary.table.columns:
        table.add_column(col, no_wrap=True)
    for row in summary.table.rows:
        table.add_row(*row)
    console.print(table)
    _print_failures(summary)


def _print_failures(summary) -> None:
    if summary.failures:
        failed = Table(title=f"{len(summary.failures)} failed cases")
        for col in ("case", "condition, model, frequency", "message"):
            failed.add_column(col, overflow="fold")
        for row in summary.failures:
            failed.add_row(row["case"], row["label"], row["message"])
        console.print(failed)


def print_sweep_summary(summary) -> None:
    """Peaks beside the linearised modes per condition and model; then the failures."""
    if summary.table is not None:
        print_case_table(summary)
        return
    table = Table(title="resonances (peaks refined by quadratic interpolation) and "
                  "linearised modes")  # fmt: skip
    for col in ("condition", "model", "swept peak: f [Hz] (height)",
                "modes: f_n [Hz] (zeta)", "visco. linearisation"):  # fmt: skip
        table.add_column(col, overflow="fold")
    for c, cond in enumerate(summary.conditions):
        for m, model in enumerate(summary.models):
            peaks = [p for p in summary.peaks if p["condition_index"] == c
                     and p["model_index"] == m]  # fmt: skip
            text = _format_peaks(peaks)
            lin = summary.linearisation if model == "viscoelastic" else "exact"
            modes = summary.modes.get((c, m, lin), [])
            extra = ""
            if model == "viscoelastic" and lin != "flat":
                extra = f"; flat: {_format_modes(summary.modes.get((c, m, 'flat'), []))}"
            table.add_row(cond, model, text, _format_modes(modes) + extra,
                          lin if model == "viscoelastic" else "-")  # fmt: skip
    console.print(table)
    _print_failures(summary)


def _run_sweep_cli(scenario, source: str, output: Path | None, execution, resume: bool,
                   force: bool = False) -> None:  # fmt: skip
    """Run a validated sweep with progress and the summary; always raises ``typer.Exit``."""
    from kneesim.output.hdf5 import output_lock
    from kneesim.study.interrupts import Interrupted, run_interruptible
    from kneesim.study.preflight import check_sweep_output
    from kneesim.study.sweep import run_sweep

    reporter = SweepConsoleReporter(sys.stderr.isatty())
    try:
        out = check_sweep_output(scenario, source, output, resume, force)
        with output_lock(out):  # SystemError: Ctrl-C inside a compiled serial case
            summary = run_interruptible(lambda: run_sweep(
                scenario, source, output, execution=execution, resume=resume,
                reporter=reporter), out)  # fmt: skip
    except KneesimUserError as exc:
        reporter.close()
        fail_usage(exc)
    except (KeyboardInterrupt, Interrupted):
        reporter.close()
        err_console.print(red("interrupted", ": finished cases are kept; rerun with --resume"))
        raise typer.Exit(EXIT_INTERRUPTED) from None
    reporter.close()
    print_sweep_summary(summary)
    err_console.print(f"wrote {summary.output} ({summary.n_cases} cases, {summary.n_reused} "
                      f"reused, {summary.n_failed} failed, {summary.wall_time_s:.1f} s)",
                      highlight=False)  # fmt: skip
    if summary.failed:
        err_console.print(red("some cases failed; the others were kept"))
        raise typer.Exit(EXIT_FAILED)
    raise typer.Exit(0)


def exit_if_sweep(scenario: Path, output: Path | None = None, force: bool = False) -> None:
    """For ``kneesim run``: if ``scenario`` is a sweep file, run it and exit; else return."""
    from kneesim.study.schema import is_sweep_file, load_sweep_scenario
    from kneesim.study.sweep import ExecutionSettings

    if not is_sweep_file(scenario):
        return
    try:
        sweep, _ = load_sweep_scenario(scenario)
    except KneesimUserError as exc:
        fail_usage(exc)
    _run_sweep_cli(sweep, str(scenario), output, ExecutionSettings(), resume=False, force=force)


def _grid_scenario(scenario: Path | None, ligament, strength, frequencies, model,
                   no_reference: bool, save_histories: bool | None, output: Path | None):
    """Sweep scenario from ``--scenario`` (or defaults) and the grid options."""
    from kneesim.study.grid import parse_frequencies
    from kneesim.study.schema import SweepScenario, load_sweep_scenario, with_overrides

    if model is not None and model not in MODEL_CHOICES:
        raise KneesimUserError(f"unknown model {model!r}; use elastic, viscoelastic or both",
                               key="--model")  # fmt: skip
    if scenario is not None:
        base, _ = load_sweep_scenario(scenario)
        source = str(scenario)
    else:
        base, source = SweepScenario(), "command line"
    if frequencies and base.exercise != "nervous_leg":
        raise KneesimUserError(f"--frequencies applies to the nervous-leg test, not to "
                               f"{base.exercise}; leave it out", key="--frequencies")  # fmt: skip
    return with_overrides(
        base, source, ligaments=ligament or None, strengths=strength or None,
        frequencies_hz=parse_frequencies(frequencies) if frequencies else None,
        models=model, reference=False if no_reference else None,
        save_histories=save_histories, output=str(output) if output is not None else None,
    ), source  # fmt: skip


LigamentOpt = Annotated[list[str] | None, typer.Option(
    "--ligament", "-l", help="ligament (ACL, PCL, MCL, LCL, PSCAP) or fibre; repeatable")]
StrengthOpt = Annotated[list[str] | None, typer.Option(
    "--strength", "-s", help="strength fraction: 0.05, 5% or a comma list; repeatable")]
FrequenciesOpt = Annotated[str | None, typer.Option(
    "--frequencies", "-f", help="Hz: comma list 5,10,20 or range 5:40:2.5 (default Table 6)")]
ModelOpt = Annotated[str | None, typer.Option(
    "--model", "-m", help="elastic | viscoelastic | both (default both)")]
ScenarioOpt = Annotated[Path | None, typer.Option(
    "--scenario", help="base scenario (run or sweep YAML) for every other setting")]
NoReferenceOpt = Annotated[bool, typer.Option(
    "--no-reference", help="do not add the intact knee")]


@app.command()
def sweep(
    ligament: LigamentOpt = None, strength: StrengthOpt = None,
    frequencies: FrequenciesOpt = None, model: ModelOpt = None,
    scenario: ScenarioOpt = None, no_reference: NoReferenceOpt = False,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="HDF5 output")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", "-j", min=1, help="worker processes (default: all cores; 1: serial)")] = None,
    executor: Annotated[str | None, typer.Option(
        "--executor", help="local (worker processes) | dask")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Dask scheduler address, e.g. tcp://scheduler-host:8786")] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="reuse the finished cases of the output file")] = False,
    save_histories: Annotated[bool, typer.Option(
        "--save-histories", help="store full time histories of every case")] = False,
    force: Annotated[bool, typer.Option(
        "--force", help="replace an existing kneesim result of another kind")] = False,
) -> None:  # fmt: skip
    """Ligament-deficiency x ligament-model sweep: of the nervous-leg test over frequencies,
    or of the knee extension, passive flexion or a laxity test with --scenario."""
    from kneesim.study.sweep import ExecutionSettings

    try:
        histories = True if save_histories else None
        sc, source = _grid_scenario(scenario, ligament, strength, frequencies, model,
                                    no_reference, histories, output)  # fmt: skip
    except KneesimUserError as exc:
        fail_usage(exc)
    execution = ExecutionSettings(executor=executor, workers=workers, scheduler=scheduler)
    _run_sweep_cli(sc, source, output, execution, resume, force)


@app.command()
def modes(
    ligament: LigamentOpt = None, strength: StrengthOpt = None, model: ModelOpt = None,
    scenario: ScenarioOpt = None, no_reference: NoReferenceOpt = False,
    linearisation: Annotated[str | None, typer.Option(
        "--linearisation", help="viscoelastic: describing | flat | loading "
        "(see kneesim.analysis.modes)")] = None,
) -> None:  # fmt: skip
    """Natural frequencies and damping ratios of the linearised model, per condition."""
    from kneesim.analysis.modes import LINEARISATIONS
    from kneesim.exercises.nervous_leg import nervous_leg_modes
    from kneesim.exercises.seated import solve_seated_equilibrium
    from kneesim.study.grid import build_grid

    try:
        sc, source = _grid_scenario(scenario, ligament, strength, None, model, no_reference,
                                    None, None)  # fmt: skip
        lin = linearisation or sc.sweep.analysis.linearisation
        if lin not in LINEARISATIONS:
            known = ", ".join(LINEARISATIONS)
            raise KneesimUserError(f"unknown linearisation {lin!r}; use one of {known}",
                                   key="--linearisation")  # fmt: skip
        grid = build_grid(sc, source)
    except KneesimUserError as exc:
        fail_usage(exc)
    table = Table(title=f"linearised nervous-leg modes (viscoelastic: {lin} linearisation)")
    for col in ("condition", "model", "mode", "f_n [Hz]", "zeta", "f_d [Hz]", "shape |q|"):
        table.add_column(col, overflow="fold")
    for cond in grid.conditions:
        try:
            eq = solve_seated_equilibrium(grid.knee, cond.strengths, grid.flexion_rad)
        except Exception as exc:  # noqa: BLE001 - reported per condition
            table.add_row(cond.label, "-", "-", f"no equilibrium: {exc}", "", "", "")
            continue
        for name in grid.models:
            analysis = nervous_leg_modes(grid.knee, cond.strengths, name == "viscoelastic",
                                         eq, lin)  # fmt: skip
            for j, md in enumerate(analysis.modes):
                table.add_row(cond.label, name, str(j + 1), *_mode_cells(md))
    console.print(table)


@app.command()
def compare(
    a: Annotated[Path, typer.Argument(help="result file (sweep or run)")],
    b: Annotated[Path, typer.Argument(help="reference result file")],
    rtol: Annotated[float, typer.Option(help="relative tolerance [-]")] = 1e-6,
    atol: Annotated[float, typer.Option(help="absolute tolerance [units of each value]")] = 1e-9,
) -> None:  # fmt: skip
    """Compare two result files; exit 1 if any value differs beyond the tolerances."""
    from kneesim.study.compare import compare_files

    try:
        result = compare_files(a, b, rtol, atol)
    except KneesimUserError as exc:
        fail_usage(exc)
    if result.differences:
        table = Table(title=f"values of {a} beyond rtol={rtol:g}, atol={atol:g} of {b}")
        for col in ("quantity", "where", "A", "B", "|A-B|", "rel."):
            table.add_column(col, overflow="fold")
        for d in result.differences[:MAX_DIFFERENCE_ROWS]:
            table.add_row(d.quantity, ", ".join(d.key), _cell(d.a), _cell(d.b),
                          _cell(d.abs_diff), _cell(d.rel_diff))  # fmt: skip
        console.print(table)
        more = len(result.differences) - MAX_DIFFERENCE_ROWS
        if more > 0:
            console.print(f"... and {more} more", highlight=False)
    console.print(f"{result.n_compared} values compared, {len(result.differences)} beyond "
                  f"tolerance (rtol={rtol:g}, atol={atol:g})", highlight=False)  # fmt: skip
    if result.differences:
        raise typer.Exit(EXIT_FAILED)


def _mode_cells(md) -> tuple[str, str, str, str]:
    """f_n, zeta, f_d and shape of a mode; a real eigenvalue shows its rate instead."""
    shape = ", ".join(f"{k.removesuffix('.theta')} {v:.2f}" for k, v in md.shape.items())
    if not md.oscillatory:
        return "-", f"real, {md.eigenvalue.real:.4g} 1/s", "-", shape
    zeta = round(md.damping_ratio, 3) + 0.0
    return f"{md.natural_frequency_hz:.2f}", f"{zeta:.3f}", f"{md.damped_frequency_hz:.2f}", shape


def _cell(value) -> str:
    if value is None:
        return "(missing)"
    if isinstance(value, str):
        return value
    return "nan" if math.isnan(value) else f"{value:.6g}"
