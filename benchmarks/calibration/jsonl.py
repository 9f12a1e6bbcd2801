"""Output of the calibration scans: one JSON line per variant, on stdout and appended to a
file, so that an interrupted scan keeps what it measured."""

from __future__ import annotations

import json


def emit(record: dict, out: str | None) -> None:
    """Print ``record`` as one JSON line and append it to ``out`` (if given)."""
    line = json.dumps(record)
    print(line, flush=True)
    if out:
        with open(out, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")
