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
from typer.core import TyperCommand

from kneesim.cli.app import (
    EXIT_FAILED,
    app,
    console,
    err_console,
    fail_usage,
    red,
    refuse_existing_output,
    say_created,
)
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


def print_sweep_summary(summary) -> None:
    """The exercise's summary table (the nervous leg: resonances beside the linearised
    modes; a case-by-case exercise: one row per case); then the failed cases."""
    from rich.markup import escape

    if summary.table is not None:
        table = Table(title=escape(summary.table.title))
        for col in summary.table.columns:
            table.add_column(col, overflow="fold")
        for row in summary.table.rows:
            table.add_row(*row)
        console.print(table)
    if summary.failures:
        failed = Table(title=f"{len(summary.failures)} failed cases")
        for col in ("case", "condition, model, frequency", "message"):
            failed.add_column(col, overflow="fold")
        for row in summary.failures:
            failed.add_row(row["case"], row["label"], row["message"])
        console.print(failed)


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
        if refuse_existing_output(out, "-o" if output else "output.path", force=force,
                                  resume=resume, can_resume=True):  # fmt: skip
            say_created(out.parent)
        print_resolved_grid(scenario, source)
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


#: The spellings of the ligament and strength options (their order pairs them).
_LIGAMENT_FLAGS, _STRENGTH_FLAGS = ("-l", "--ligament"), ("-s", "--strength")


def _option_value(args: list[str], i: int, flags: tuple[str, ...]) -> tuple[str | None, int]:
    """The value of option ``flags`` at ``args[i]`` and the index after it (None: not it)."""
    token = args[i]
    short, long_ = flags
    if token == short or token == long_:
        return (args[i + 1], i + 2) if i + 1 < len(args) else (None, i + 1)
    if token.startswith(long_ + "="):
        return token[len(long_) + 1:], i + 1
    if token.startswith(short) and not token.startswith("--") and len(token) > 2:
        return token[2:], i + 1
    return None, i + 1


def ligament_strength_pairs(args: list[str]) -> list[tuple[str, list[str]]]:
    """``-l ACL -s 0.1,0.05 -l PCL -s 0.5 -s 0`` as ``[(ACL, [0.1,0.05]), (PCL, [0.5, 0])]``:
    each ``-l`` takes the ``-s`` values that follow it, up to the next ``-l``."""
    pairs: list[tuple[str, list[str]]] = []
    i = 0
    while i < len(args) and args[i] != "--":
        ligament, j = _option_value(args, i, _LIGAMENT_FLAGS)
        if ligament is not None:
            pairs.append((ligament, []))
            i = j
            continue
        strength, j = _option_value(args, i, _STRENGTH_FLAGS)
        if strength is not None:
            if not pairs:
                raise KneesimUserError(f"-s {strength} comes before any -l; write -l LIGAMENT "
                                       "first, then its strengths", key="--strength")  # fmt: skip
            pairs[-1][1].append(strength)
        i = j
    return pairs


class PairedOptionsCommand(TyperCommand):
    """A command that keeps the order of its ``-l``/``-s`` options (Click does not)."""

    def parse_args(self, ctx, args: list[str]) -> list[str]:
        ctx.meta["kneesim.argv"] = list(args)
        return super().parse_args(ctx, args)


def _pairs_from_command_line(ctx: typer.Context | None) -> list[tuple[str, list[str]]]:
    return ligament_strength_pairs(ctx.meta.get("kneesim.argv", []) if ctx else [])


def _grid_scenario(scenario: Path | None, ligaments, strengths, frequencies, model,
                   no_reference: bool, save_histories: bool | None, output: Path | None,
                   conditions: list[str] | None = None, settings: list[str] | None = None,
                   ctx: typer.Context | None = None, sweep_parameters: list[str] | None = None):
    """Sweep scenario from ``--scenario`` (or defaults) and the grid options.

    ``-l``/``-s`` are paired in their command-line order; ``ligaments`` and ``strengths``
    (as parsed) only check that pairing saw every ``-l``.
    """
    from kneesim.config.settings import parse_settings
    from kneesim.study.grid import parse_frequencies
    from kneesim.study.schema import (
        SweepScenario,
        load_sweep_scenario,
        parse_condition,
        parse_sweep_parameters,
        with_overrides,
    )

    if model is not None and model not in MODEL_CHOICES:
        raise KneesimUserError(f"unknown model {model!r}; use elastic, viscoelastic or both",
                               key="--model")  # fmt: skip
    pairs = _pairs_from_command_line(ctx)
    if strengths and not ligaments:
        raise KneesimUserError("give each --strength after its --ligament, e.g. --ligament "
                               "ACL --strength 0.05", key="--strength")  # fmt: skip
    if len(pairs) != len(ligaments or []):  # called without the command line's order
        pairs = [(lig, list(strengths or [])) for lig in ligaments or []]
    combined = [parse_condition(c) for c in conditions or []]
    parsed_settings = parse_settings(settings)
    swept = parse_sweep_parameters(sweep_parameters)
    if scenario is not None:
        base, _ = load_sweep_scenario(scenario)
        source = str(scenario)
    else:
        base, source = SweepScenario(), "command line"
    if frequencies and base.exercise != "nervous_leg":
        raise KneesimUserError(f"--frequencies applies to the nervous-leg test, not to "
                               f"{base.exercise}; leave it out", key="--frequencies")  # fmt: skip
    return with_overrides(
        base, source, pairs=pairs, conditions=combined,
        frequencies_hz=parse_frequencies(frequencies) if frequencies else None,
        models=model, reference=False if no_reference else None,
        save_histories=save_histories, output=str(output) if output is not None else None,
        settings=parsed_settings, sweep_parameters=swept,
    ), source  # fmt: skip


def print_resolved_grid(scenario, source: str) -> None:
    """The conditions, models and cases a sweep will run, before it starts."""
    from kneesim.study.grid import resolved_conditions
    from kneesim.study.sweep import sweep_shape

    shape, n_cases = sweep_shape(scenario, source)
    labels = [c.label for c in resolved_conditions(scenario, source)]
    err_console.print(f"grid: {shape} = {n_cases} cases", highlight=False)
    err_console.print("  conditions: " + "; ".join(labels), highlight=False)
    err_console.print("  models: " + ", ".join(scenario.sweep.models), highlight=False)
    overrides = dict(scenario.parameters.overrides)
    if overrides:
        err_console.print("  parameter overrides: " + ", ".join(
            f"{k}={v}" for k, v in overrides.items()), highlight=False)  # fmt: skip
    from kneesim.output.sweep_parameters import value_text
    from kneesim.study.grid import swept_parameters

    for p in swept_parameters(scenario):
        unit = "" if p.units == "1" else f" [{p.units}]"
        err_console.print(f"  swept: {p.key}{unit} = " + ", ".join(
            value_text(v) for v in p.values), highlight=False)  # fmt: skip


LigamentOpt = Annotated[list[str] | None, typer.Option(
    "--ligament", "-l", metavar="LIGAMENT",
    help="ligament (ACL, PCL, MCL, LCL, PSCAP) or fibre; repeatable. "
    "Each -l takes the -s values that follow it: -l ACL -s 0.1,0.05 -l PCL -s 0 is ACL 10 %, "
    "ACL 5 %, PCL torn (one ligament per condition; combine with --condition)")]
StrengthOpt = Annotated[list[str] | None, typer.Option(
    "--strength", "-s", metavar="STRENGTH",
    help="strength fraction of the -l before it: 0.05, 5% or a comma "
    "list; repeatable")]
ConditionOpt = Annotated[list[str] | None, typer.Option(
    "--condition", "-c", metavar="LIG=S,...", help="one condition of combined deficiencies, e.g. "
    "\"ACL=0.05,MCL=0\" (ACL at 5 % and MCL torn); repeatable")]
SetOpt = Annotated[list[str] | None, typer.Option(
    "--set", metavar="KEY=VALUE",
    help="KEY=VALUE, repeatable: a dotted scenario key (knee.flexion_deg=80) or a "
    "parameter of the knee (contact.tibiofemoral.stiffness_n_per_m2=8e7), validated like "
    "the file")]
SweepParamOpt = Annotated[list[str] | None, typer.Option(
    "--sweep-param", metavar="KEY=V1,V2",
    help="sweep a dotted key --set accepts (scenario key or parameter of the knee) over "
    "comma-separated values, each validated like --set; repeatable (cross product); each "
    "value builds its own knee; one result dimension per key")]
FrequenciesOpt = Annotated[str | None, typer.Option(
    "--frequencies", "-f", metavar="HZ",
    help="Hz: comma list 5,10,20 or range 5:40:2.5 (default: the "
    "scenario's, else thesis Table 6)")]
ModelOpt = Annotated[str | None, typer.Option(
    "--model", "-m", metavar="MODEL", help="elastic | viscoelastic | both (default: both)")]
ScenarioOpt = Annotated[Path | None, typer.Option(
    "--scenario", metavar="YAML", help="base scenario (run or sweep YAML) for every other setting")]
NoReferenceOpt = Annotated[bool, typer.Option(
    "--no-reference", help="do not add the intact knee")]

SWEEP_EPILOG = """\b
Examples:
  kneesim sweep -l ACL -s 0.1,0.05 -l PCL -s 0.5,0 -f 5:40:5 -o results/acl_pcl.h5
  kneesim sweep -c "ACL=0.05,MCL=0" -m viscoelastic -f 20,30 --dry-run
  kneesim sweep --scenario scenarios/thesis/fig30_acl10_acl5_vs_intact.yaml --resume
  kneesim sweep -l ACL -s 0 --set contact.tibiofemoral.stiffness_n_per_m2=8e7 -f 20
  kneesim sweep -l ACL -s 0 -f 20 --sweep-param contact.tibiofemoral.stiffness_n_per_m2=6e7,1.2e8
"""


@app.command(cls=PairedOptionsCommand, epilog=SWEEP_EPILOG)
def sweep(
    ctx: typer.Context, ligament: LigamentOpt = None, strength: StrengthOpt = None,
    condition: ConditionOpt = None, frequencies: FrequenciesOpt = None,
    model: ModelOpt = None, scenario: ScenarioOpt = None,
    no_reference: NoReferenceOpt = False, setting: SetOpt = None,
    sweep_param: SweepParamOpt = None,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", metavar="H5",
        help="HDF5 output (default: the scenario's output.path, else "
        "results/sweep.h5); an existing file needs --resume or --force")] = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", "-j", metavar="N", min=1,
        help="worker processes (default: all cores; 1: serial)")] = None,
    executor: Annotated[str | None, typer.Option(
        "--executor", metavar="EXECUTOR", help="local (worker processes) | dask")] = None,
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", metavar="ADDRESS",
        help="Dask scheduler address, e.g. tcp://scheduler-host:8786")] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="reuse the finished cases of the output file")] = False,
    save_histories: Annotated[bool, typer.Option(
        "--save-histories", help="store full time histories of every case")] = False,
    force: Annotated[bool, typer.Option(
        "--force", help="replace an existing output file (and run above the work limit)")
    ] = False,
    dry_run: Annotated[bool, typer.Option(
        "--dry-run", help="print the resolved grid and exit without running")] = False,
) -> None:  # fmt: skip
    """Ligament-deficiency x ligament-model sweep: of the nervous-leg test over frequencies,
    or of the knee extension, passive flexion or a laxity test with --scenario.

    The grid is the intact knee (unless --no-reference), one condition per -l/-s strength
    and one per --condition, each under every ligament model, at every point of the
    --sweep-param values; it is printed before the sweep starts (--dry-run: only printed).
    """
    from kneesim.study.sweep import ExecutionSettings

    try:
        histories = True if save_histories else None
        sc, source = _grid_scenario(scenario, ligament, strength, frequencies, model,
                                    no_reference, histories, output, condition,
                                    setting, ctx, sweep_param)  # fmt: skip
        if dry_run:
            print_resolved_grid(sc, source)
            raise typer.Exit(0)
    except KneesimUserError as exc:
        fail_usage(exc)
    execution = ExecutionSettings(executor=executor, workers=workers, scheduler=scheduler)
    _run_sweep_cli(sc, source, output, execution, resume, force)


@app.command(cls=PairedOptionsCommand, epilog="""\b
Examples:
  kneesim modes
  kneesim modes -l ACL -s 0.5,0 -m viscoelastic --linearisation flat
""")
def modes(
    ctx: typer.Context, ligament: LigamentOpt = None, strength: StrengthOpt = None,
    condition: ConditionOpt = None, model: ModelOpt = None,
    scenario: ScenarioOpt = None, no_reference: NoReferenceOpt = False,
    setting: SetOpt = None,
    linearisation: Annotated[str | None, typer.Option(
        "--linearisation", metavar="NAME", help="viscoelastic: describing | flat | loading "
        "(see kneesim.analysis.modes)")] = None,
) -> None:  # fmt: skip
    """Natural frequencies and damping ratios of the linearised model, per condition."""
    from kneesim.analysis.modes import LINEARISATIONS
    from kneesim.exercises.nervous_leg import nervous_leg_modes
    from kneesim.exercises.seated import solve_seated_equilibrium
    from kneesim.study.grid import build_grid

    try:
        sc, source = _grid_scenario(scenario, ligament, strength, None, model, no_reference,
                                    None, None, condition, setting, ctx)  # fmt: skip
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
        knee = grid.knee_of(cond)
        label = cond.label
        if grid.parameters:
            from kneesim.output.sweep_parameters import point_label

            label = f"{label}, {point_label(grid.parameters, cond.point)}"
        try:
            eq = solve_seated_equilibrium(knee, cond.strengths, cond.flexion_rad)
        except Exception as exc:  # noqa: BLE001 - reported per condition
            table.add_row(label, "-", "-", f"no equilibrium: {exc}", "", "", "")
            continue
        for name in grid.models:
            analysis = nervous_leg_modes(knee, cond.strengths, name == "viscoelastic",
                                         eq, lin)  # fmt: skip
            for j, md in enumerate(analysis.modes):
                table.add_row(label, name, str(j + 1), *_mode_cells(md))
    console.print(table)


@app.command(epilog="""\b
Examples:
  kneesim compare results/new.h5 results/reference.h5
  kneesim compare results/new.h5 results/reference.h5 --rtol 1e-4 --atol 1e-8
""")
def compare(
    a: Annotated[Path, typer.Argument(help="result file (sweep or run)")],
    b: Annotated[Path, typer.Argument(help="reference result file")],
    rtol: Annotated[float, typer.Option(metavar="RTOL", show_default=True,
                                        help="relative tolerance [-]")] = 1e-6,
    atol: Annotated[float, typer.Option(metavar="ATOL", show_default=True,
                                        help="absolute tolerance [units of each value]")] = 1e-9,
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
