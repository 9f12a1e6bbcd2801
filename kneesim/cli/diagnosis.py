"""Sensitivity and diagnosis commands (``sensitivity``, ``diagnose``, ``validate-diagnosis``);
registered on :data:`kneesim.cli.app.app`. Commands parse options, delegate to
:mod:`kneesim.study.sensitivity` and :mod:`kneesim.study.diagnose`, and display."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from kneesim.cli.app import EXIT_FAILED, app, console, err_console, fail_usage, red
from kneesim.cli.study import (
    EXIT_INTERRUPTED,
    FrequenciesOpt,
    LigamentOpt,
    StrengthOpt,
    SweepConsoleReporter,
)
from kneesim.errors import KneesimUserError

StudyOpt = Annotated[Path | None, typer.Option(
    "--scenario", help="sensitivity study YAML (a nervous-leg sweep + sensitivity block)")]
WorkersOpt = Annotated[int | None, typer.Option(
    "--workers", "-j", min=1, help="worker processes (default: all cores; 1: serial)")]
ExecutorOpt = Annotated[str | None, typer.Option(
    "--executor", help="local (worker processes) | dask")]
SchedulerOpt = Annotated[str | None, typer.Option(
    "--scheduler", help="Dask scheduler address, e.g. tcp://scheduler-host:8786")]
ResumeOpt = Annotated[bool, typer.Option(
    "--resume", help="reuse the finished tasks of the output file")]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="replace an existing file that is not a sensitivity file")]


def _study(scenario, samples, ligament, strength, frequencies, model, output):
    from kneesim.study.grid import parse_frequencies
    from kneesim.study.sensitivity import load_study, study_from_mapping, with_options

    if scenario is None:
        study, source = study_from_mapping({"exercise": "nervous_leg",
                                            "sweep": {"models": ["viscoelastic"]}},
                                           "command line"), "command line"  # fmt: skip
    else:
        study, source = load_study(scenario), str(scenario)
    study = with_options(study, source, samples=samples, ligaments=ligament or None,
                         strengths=strength or None,
                         frequencies_hz=parse_frequencies(frequencies) if frequencies else None,
                         model=model, output=str(output) if output is not None else None)
    return study, source


def _check_output(out: Path, resume: bool, force: bool) -> None:
    from kneesim.output.sensitivity_results import is_sensitivity_file

    if out.is_dir():
        raise KneesimUserError("the output is a directory; give a file name", source=str(out))
    if out.exists() and not force and not is_sensitivity_file(out):
        raise KneesimUserError("exists and is not a kneesim sensitivity file; choose another "
                               "-o or pass --force", source=str(out))  # fmt: skip


def _run(study, source, output, execution, resume, force, role):
    from kneesim.output.hdf5 import output_lock
    from kneesim.study.interrupts import Interrupted, run_interruptible
    from kneesim.study.sensitivity import run_study, study_output_path

    out = Path(output) if output is not None else study_output_path(study, source, role)
    reporter = SweepConsoleReporter(sys.stderr.isatty())
    try:
        _check_output(out, resume, force)
        with output_lock(out):
            summary = run_interruptible(lambda: run_study(
                study, source, out, execution=execution, resume=resume, reporter=reporter,
                role=role), out)  # fmt: skip
    except KneesimUserError as exc:
        reporter.close()
        fail_usage(exc)
    except (KeyboardInterrupt, Interrupted):
        reporter.close()
        err_console.print(red("interrupted", ": finished tasks are kept; rerun with --resume"))
        raise typer.Exit(EXIT_INTERRUPTED) from None
    reporter.close()
    for label, message in summary.failures:
        err_console.print(red("failed", f": {label}: {message}"), highlight=False)
    err_console.print(f"wrote {summary.output} ({summary.n_tasks} knee x condition tasks, "
                      f"{summary.n_reused} reused, {summary.n_failed} failed, "
                      f"{summary.wall_time_s:.1f} s on {summary.executor})", highlight=False)
    return summary


def print_analysis(path: Path) -> None:
    from kneesim.output.sensitivity_results import read_sensitivity
    from kneesim.study.sensitivity import stable_sample_count

    data = read_sensitivity(path)
    a = data.analysis
    if "band" not in a:
        console.print("no complete sample to analyse", highlight=False)
        return
    pct = list(a["percentile"])
    table = Table(title=f"relative amplitude, median [5 %, 95 %] of "
                  f"{data.attrs.get('n_complete_samples')} knees; ROC area vs intact")
    table.add_column("condition")
    for f in data.frequencies_hz:
        table.add_column(f"{f:g} Hz")
    lo, mid, hi = (pct.index(p) if p in pct else None for p in (5.0, 50.0, 95.0))
    for j, name in enumerate(data.conditions):
        cells = []
        for k in range(len(data.frequencies_hz)):
            text = f"{a['band'][mid, j, k]:.3f}" if mid is not None else ""
            if lo is not None and hi is not None:
                text += f" [{a['band'][lo, j, k]:.3f}, {a['band'][hi, j, k]:.3f}]"
            if np.isfinite(a["auc"][j, k]):
                text += f" AUC {a['auc'][j, k]:.2f}"
            cells.append(text)
        table.add_row(name, *cells)
    console.print(table)
    idx = Table(title=f"Sobol' indices first/total, {data.conditions[0]}; last row: "
                "surrogate leave-one-out R2")  # fmt: skip
    idx.add_column("parameter")
    for name in a["outputs"]:
        idx.add_column(name.removeprefix("amplitude_"), overflow="fold")
    for i, p in enumerate(data.parameters):
        idx.add_row(p, *[f"{a['first_order'][o, i, 0]:.2f}/{a['total_order'][o, i, 0]:.2f}"
                         for o in range(len(a["outputs"]))])  # fmt: skip
    idx.add_row("LOO R2", *[f"{a['surrogate_loo_r2'][o, 0]:.2f}"
                            for o in range(len(a["outputs"]))])  # fmt: skip
    console.print(idx)
    steps = ", ".join(f"{n}: {c:.3f}" for n, c in zip(a["subset"], a["max_index_change"],
                                                       strict=True))  # fmt: skip
    stable = stable_sample_count(a["subset"], a["max_index_change"])
    console.print(f"largest index change against all samples, by samples used: {steps}",
                  highlight=False)
    console.print("indices stable to 0.05 " + (f"from {stable} samples on" if stable else
                  "not reached within these samples (add --samples)"), highlight=False)


@app.command()
def sensitivity(
    scenario: StudyOpt = None,
    samples: Annotated[int | None, typer.Option("--samples", "-n", help="knees drawn")] = None,
    ligament: LigamentOpt = None, strength: StrengthOpt = None,
    frequencies: FrequenciesOpt = None,
    model: Annotated[str | None, typer.Option(
        "--model", "-m", help="elastic | viscoelastic (one model)")] = None,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="HDF5 output")] = None,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="PNG of the bands; _indices, _convergence, _auc beside it")] = None,
    workers: WorkersOpt = None, executor: ExecutorOpt = None, scheduler: SchedulerOpt = None,
    resume: ResumeOpt = False, force: ForceOpt = False,
) -> None:  # fmt: skip
    """Draw knees from the parameter set's uncertainty, run every condition on each, and
    write bands, Sobol' indices and ROC separability."""
    from kneesim.output.sensitivity_plots import plot_sensitivity
    from kneesim.output.sensitivity_results import read_sensitivity
    from kneesim.study.running import ExecutionSettings

    try:
        study, source = _study(scenario, samples, ligament, strength, frequencies, model,
                               output)  # fmt: skip
    except KneesimUserError as exc:
        fail_usage(exc)
    execution = ExecutionSettings(executor=executor, workers=workers, scheduler=scheduler)
    summary = _run(study, source, output, execution, resume, force, "training")
    print_analysis(summary.output)
    if plot is not None:
        data = read_sensitivity(summary.output)
        if "band" in data.analysis:
            for p in plot_sensitivity(data, plot):
                err_console.print(f"wrote {p}", highlight=False)
    if summary.n_failed:
        err_console.print(red("some tasks failed; the others were kept"))
        raise typer.Exit(EXIT_FAILED)


def _model_from(scenario: Path | None, results: Path | None):
    from kneesim.study.diagnose import load_model
    from kneesim.study.sensitivity import load_study, study_output_path

    if results is None:
        if scenario is None:
            raise KneesimUserError("give --scenario (the sensitivity study) or --results (its "
                                   "HDF5 file)", key="--scenario")  # fmt: skip
        results = study_output_path(load_study(scenario), str(scenario))
    return load_model(results), results


def print_diagnosis(model, d) -> None:
    table = Table(title="conditions ranked by posterior probability (equal priors)")
    for col in ("rank", "class", "posterior"):
        table.add_column(col)
    for i, (name, p) in enumerate(zip(d.classes, d.class_posterior, strict=True)):
        table.add_row(str(i + 1), name, f"{p:.3f}")
    console.print(table)
    detail = Table(title="simulated conditions")
    for col in ("condition", "posterior", "log evidence"):
        detail.add_column(col)
    for j in np.argsort(-d.posterior, kind="stable"):
        detail.add_row(model.conditions[j], f"{d.posterior[j]:.3f}", f"{d.log_evidence[j]:.2f}")
    console.print(detail)
    if d.strength is not None:
        lo, hi = d.strength_interval
        console.print(f"strength of the {d.best_class}: {d.strength:.2f} (90 % credible set of "
                      f"the simulated strengths: {lo:g} to {hi:g})", highlight=False)
    console.print(d.statement(), highlight=False)


@app.command()
def diagnose(
    measured: Annotated[Path, typer.Argument(
        help="CSV: frequency_hz,relative_amplitude[,phase_rad][,sigma]")],
    scenario: StudyOpt = None,
    results: Annotated[Path | None, typer.Option(
        "--results", help="sensitivity HDF5 (default: the scenario's output path)")] = None,
    noise: Annotated[float, typer.Option(
        "--noise", min=1e-6, max=1.0,
        help="relative measurement sd when the CSV has no sigma column [-]")] = 0.02,
    output: Annotated[Path | None, typer.Option("-o", "--output", help="HDF5 of the diagnosis")
                      ] = None,
    plot: Annotated[Path | None, typer.Option(
        "--plot", help="PNG: the measurement over the bands of the best conditions")] = None,
) -> None:  # fmt: skip
    """Which simulated condition a measured response most likely comes from, how sure, and
    how strong the deficient ligament is."""
    from kneesim.output.sensitivity_plots import plot_diagnosis
    from kneesim.output.sensitivity_results import write_diagnosis
    from kneesim.study.diagnose import diagnose as run_diagnosis
    from kneesim.study.diagnose import read_measurement

    try:
        m = read_measurement(measured)
        model, results = _model_from(scenario, results)
        d = run_diagnosis(model, m.frequency_hz, m.relative_amplitude, m.sigma, noise,
                          str(measured))  # fmt: skip
    except KneesimUserError as exc:
        fail_usage(exc)
    print_diagnosis(model, d)
    sigma = m.sigma if m.sigma is not None else noise * m.relative_amplitude
    try:
        if output is not None:
            write_diagnosis(output, model.conditions, d, m.frequency_hz, m.relative_amplitude,
                            sigma, str(results))  # fmt: skip
            err_console.print(f"wrote {output}", highlight=False)
        if plot is not None and "band" in model.data.analysis:
            best = [int(j) for j in np.argsort(-d.posterior, kind="stable")[:3]]
            plot_diagnosis(model.data, best, m.frequency_hz, m.relative_amplitude, sigma,
                           d.statement(), plot)  # fmt: skip
            err_console.print(f"wrote {plot}", highlight=False)
    except KneesimUserError as exc:
        fail_usage(exc)


@app.command("validate-diagnosis")
def validate_diagnosis(
    scenario: StudyOpt = None,
    results: Annotated[Path | None, typer.Option(
        "--results", help="training sensitivity HDF5 (default: the scenario's output)")] = None,
    samples: Annotated[int | None, typer.Option(
        "--samples", "-n", help="held-out knees (default sensitivity.validation.samples)")] = None,
    noise: Annotated[str | None, typer.Option(
        "--noise", help="relative noise levels, comma list (default 0.02,0.05)")] = None,
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="HDF5 of the held-out knees and the validation")] = None,
    workers: WorkersOpt = None, executor: ExecutorOpt = None, scheduler: SchedulerOpt = None,
    resume: ResumeOpt = False, force: ForceOpt = False,
) -> None:  # fmt: skip
    """Simulate held-out knees (another seed), add measurement noise, diagnose them blind;
    print the confusion matrix and the strength error."""
    from kneesim.output.sensitivity_results import read_sensitivity, write_validation
    from kneesim.study.diagnose import load_model, validate
    from kneesim.study.running import ExecutionSettings
    from kneesim.study.sensitivity import (
        SensitivitySpec,
        SensitivityStudy,
        load_study,
        study_output_path,
    )

    try:
        if scenario is None:
            raise KneesimUserError("give --scenario, the sensitivity study the diagnosis was "
                                   "built from", key="--scenario")  # fmt: skip
        study, source = load_study(scenario), str(scenario)
        val = study.spec.validation.model_dump()
        if samples is not None:
            val["samples"] = samples
        if noise is not None:
            try:
                val["noise"] = [float(x) for x in noise.split(",") if x.strip()]
            except ValueError:
                raise KneesimUserError("write the noise levels as 0.02,0.05",
                                       key="--noise") from None  # fmt: skip
            if not val["noise"] or min(val["noise"]) <= 0 or max(val["noise"]) >= 1:
                raise KneesimUserError("noise levels must lie in (0, 1)", key="--noise")
        spec = SensitivitySpec.model_validate({**study.spec.model_dump(), "validation": val})
        study = SensitivityStudy(study.sweep, spec, study.raw)
        training = results or study_output_path(study, source)
        model = load_model(training)
    except KneesimUserError as exc:
        fail_usage(exc)
    execution = ExecutionSettings(executor=executor, workers=workers, scheduler=scheduler)
    summary = _run(study, source, output, execution, resume, force, "validation")
    held_out = read_sensitivity(summary.output)
    try:
        result = validate(model, held_out, spec.validation.noise)
    except KneesimUserError as exc:
        fail_usage(exc)
    write_validation(summary.output, result["classes"], spec.validation.noise, result)
    print_validation(result, spec.validation.noise)
    if summary.n_failed:
        err_console.print(red("some held-out tasks failed; the others were diagnosed"))
        raise typer.Exit(EXIT_FAILED)


def print_validation(result: dict, noise: list[float]) -> None:
    classes = result["classes"]
    for a, level in enumerate(noise):
        table = Table(title=f"held-out knees, noise {level * 100:g} %: rows true, columns "
                      "diagnosed")  # fmt: skip
        table.add_column("true \\ diagnosed")
        for c in classes:
            table.add_column(c)
        for i, c in enumerate(classes):
            table.add_row(c, *[str(v) for v in result["confusion"][a, i]])
        console.print(table)
        console.print(f"noise {level * 100:g} %: accuracy {result['accuracy'][a]:.2f} of "
                      f"{result['n_cases']} cases, mean strength error "
                      f"{result['strength_error'][a]:.3f}, called indistinguishable "
                      f"{result['ambiguous'][a]:.2f}", highlight=False)
