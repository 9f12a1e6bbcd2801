"""``kneesim report``: one self-contained HTML page of a result or sweep file."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Annotated

import typer

from kneesim.cli.app import app, console, fail_usage
from kneesim.errors import KneesimUserError


@app.command()
def report(
    result: Annotated[Path, typer.Argument(help="HDF5 result or sweep file")],
    output: Annotated[Path | None, typer.Option(
        "-o", "--output", help="HTML page (default: the result with .html)")] = None,
) -> None:  # fmt: skip
    """Write a study report: figures, resonance and summary tables, scenario, parameters
    with sources, provenance and failed cases, in one HTML page readable offline.

    Example: kneesim report results/sweep.h5 -o results/sweep.html
    """
    from kneesim.output.report import check_report_output, write_report
    from kneesim.output.result_files import PLOTTABLE_FORMATS, check_result_file, reading_result
    from kneesim.runner import plot_result

    target = Path(output) if output is not None else Path(result).with_suffix(".html")
    try:
        check_result_file(result, PLOTTABLE_FORMATS)
        check_report_output(target, result)
        with tempfile.TemporaryDirectory(prefix="kneesim-report-") as tmp:
            with reading_result(result):
                try:
                    figures = plot_result(result, Path(tmp) / "figure.png")
                except KneesimUserError as exc:  # e.g. an exercise without figures
                    figures, note = [], str(exc)
                else:
                    note = ""
                write_report(result, figures, target, note)
    except KneesimUserError as exc:
        fail_usage(exc)
    console.print(f"wrote {target}", highlight=False)
