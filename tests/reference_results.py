"""Stored reference results: compare, or regenerate with ``KNEESIM_REGENERATE=1``."""

import json
import os
from pathlib import Path

import pytest


def assert_matches_reference(path: Path, results: dict, rtol: float, atol: float,
                             key_rtol: dict[str, float] | None = None) -> None:  # fmt: skip
    """``results`` (label -> name -> number or list) against the JSON at ``path``, to
    ``rtol`` and ``atol``, or to ``key_rtol[name]`` (relative) for the names it lists.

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
            rel = (key_rtol or {}).get(key, rtol)
            assert results[label][key] == pytest.approx(expected, rel=rel, abs=atol), (label, key)
