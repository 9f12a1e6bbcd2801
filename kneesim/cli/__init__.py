"""kneesim command line: commands parse options, call the runner or the study, report.

``kneesim.cli.app`` is the console-script entry point. The commands live in
:mod:`kneesim.cli.commands` (single runs, files) and :mod:`kneesim.cli.study` (sweep, modes,
compare); both register on the one application of :mod:`kneesim.cli.app`.
"""

from kneesim.cli import commands, diagnosis, report, study
from kneesim.cli.app import app

__all__ = ["app", "commands", "diagnosis", "main", "report", "study"]


def main() -> None:  # pragma: no cover - console-script entry
    app()
