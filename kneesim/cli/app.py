"""The one Typer application every kneesim command registers on, and its consoles."""

from __future__ import annotations

import typer
from rich.console import Console
from rich.text import Text

from kneesim.errors import one_line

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
