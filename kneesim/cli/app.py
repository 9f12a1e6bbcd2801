"""The one Typer application every kneesim command registers on, and its consoles."""

from __future__ import annotations

import typer
from rich.console import Console

app = typer.Typer(
    name="kneesim",
    help="Two-dimensional dynamic knee model with viscoelastic ligaments (after Granados 2015).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
console = Console(soft_wrap=True)
err_console = Console(stderr=True, soft_wrap=True)

EXIT_FAILED, EXIT_USAGE = 1, 2


def fail_usage(exc: Exception) -> None:
    """One clear line on stderr and exit code 2 (user mistakes never show a traceback)."""
    err_console.print(f"[bold red]error:[/] {exc}", highlight=False, soft_wrap=True)
    raise typer.Exit(EXIT_USAGE)
