"""Stored reference results: compare, or regenerate with ``KNEESIM_REGENERATE=1``."""

import json
import os
from pathlib import Path

import pytest


def assert_matches_reference(path: Path, results: dict, rtol: float, atol: float) -> None:
    """``results`` (label -> name -> number or list) against the JSON at ``path``.

    With ``KNEESIM_REGENERATE`` set, write ``results`` there instead and skip.
    """
    if os.environ.get("KNEESIM_REGENERATE"):
        path.write_text(json.dumps(results, indent=1) + "\n")
        pytest.skip(f"reference regenerated: {path.name}")
    stored = json.loads(path.read_text())
    assert set(stored) == set(results)
    for label, values in stored.items():
        assert set(values) == set(results[label]), label
        for key, expected in values.items():
            assert results[label][key] == pytest.approx(expected, rel=rtol, abs=atol), (label, key)
