"""Smoke run of every shipped single-run scenario, as `kneesim run` would do it."""

from pathlib import Path

import h5py
import pytest

from kneesim.runner import run_scenario

#: The group each exercise's result is written to.
RESULT_GROUP = {
    "nervous_leg": "equilibrium", "static_equilibrium": "equilibrium", "drawer": "drawer",
    "knee_extension": "knee_extension", "passive_flexion": "passive_flexion",
    "laxity": "laxity",
}  # fmt: skip
SCENARIOS = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_shipped_scenario_runs(path, tmp_path):
    summary = run_scenario(path, tmp_path / "out.h5")
    assert not summary.failed
    with h5py.File(summary.output) as f:
        assert f.attrs["status"] == "ok"
        assert RESULT_GROUP[f.attrs["exercise"]] in f
