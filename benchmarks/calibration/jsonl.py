"""Shared by the calibration scans: their output, one JSON line per variant, on stdout and
appended to a file, so that an interrupted scan keeps what it measured; and their comma
lists of values on the command line."""

from __future__ import annotations

import json


def emit(record: dict, out: str | None) -> None:
    """Print ``record`` as one JSON line and append it to ``out`` (if given)."""
    line = json.dumps(record)
    print(line, flush=True)
    if out:
        with open(out, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")


def float_list(text: str) -> list[float]:
    """A command-line comma list of numbers (``"0,-0.5,1"``)."""
    return [float(v) for v in text.split(",") if v.strip()]
