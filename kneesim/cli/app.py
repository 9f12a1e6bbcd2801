"""The one Typer application every kneesim command registers on, and its consoles."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.text import Text

from kneesim.errors import one_line

app = typer.Typer(
    name="kneesim",
    help="Two-dimensional dynamic knee model with viscoelastic ligaments (after Granados 2015).",
    epilog="Examples:\n\n  kneesim run scenarios/nervous_leg.yaml\n\n  kneesim sweep -l ACL -s "
    "0.1,0.05 -f 5:40:5\n\n  kneesim COMMAND --help",
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion (bash, zsh, fish)
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain Click help: flags without "<bool>", epilogs as written
    context_settings={"help_option_names": ["-h", "--help"]},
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


def _print_version(value: bool) -> None:
    if value:
        from kneesim import __version__

        console.print(f"kneesim {__version__}", highlight=False)
        raise typer.Exit(0)


@app.callback()
def _main(
    version: Annotated[bool, typer.Option(
        "--version", callback=_print_version, is_eager=True,
        help="print the kneesim version and exit")] = False,
) -> None:  # fmt: skip
    """Two-dimensional dynamic knee model with viscoelastic ligaments (after Granados 2015)."""


def refuse_existing_output(out: Path, key: str, *, force: bool, resume: bool = False,
                           can_resume: bool = False) -> bool:  # fmt: skip
    """Refuse to replace an existing output file unless ``force`` (or ``resume``).

    Returns whether the output's folder must be created (it is, and the command says so).
    """
    from kneesim.errors import KneesimUserError

    if out.exists() and not (force or resume):
        fix = "--resume to continue it or --force to replace it" if can_resume else (
            "--force to replace it, or another -o")
        raise KneesimUserError(f"{out} exists; give {fix}", key=key)
    return not out.parent.exists()


def say_created(folder: Path) -> None:
    """State that a missing output folder was created."""
    err_console.print(f"created folder {folder} for the output", highlight=False)
