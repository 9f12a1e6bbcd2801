"""Kill a sweep mid-way (SIGKILL, in a subprocess), check the file, resume it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from kneesim.output.sweep_results import read_sweep
from kneesim.study.schema import load_sweep_scenario
from kneesim.study.sweep import ExecutionSettings, run_sweep

#: Cases of about half a second each: the sweep writes its finished cases within a second
#: (kneesim.study.engine.WRITE_INTERVAL_S), so the kill must come before the last is done.
SCENARIO = """\
exercise: nervous_leg
excitation: {frequencies_hz: [25, 30, 35, 40]}
steady_state: {min_periods: 120, max_duration_s: 4.8, samples_per_period: 40}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  models: [viscoelastic]
"""
N_CASES = 8
KILL_AFTER_CASES = 2
TIMEOUT_S = 60.0
POLL_S = 0.02


def _done(path: Path) -> int:
    try:
        with h5py.File(path, "r") as f:
            return int(f.attrs["n_done"])
    except (OSError, KeyError):
        return 0


def test_killed_sweep_keeps_finished_cases_and_resumes(tmp_path):
    scenario = tmp_path / "resume.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "resume.h5"
    command = [sys.executable, "-c", "from kneesim.cli import app; app()", "sweep",
               "--scenario", str(scenario), "-o", str(out), "-j", "1"]  # fmt: skip
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + TIMEOUT_S
        while _done(out) < KILL_AFTER_CASES and proc.poll() is None:
            assert time.monotonic() < deadline, "the sweep did not start in time"
            time.sleep(POLL_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it was killed"

    killed = read_sweep(out)  # a valid file with the finished cases
    assert killed.attrs["status"] == "running"
    finished = killed.runs["status"] == "ok"
    assert KILL_AFTER_CASES <= finished.sum() < N_CASES
    assert set(killed.runs["status"][~finished]) == {"pending"}

    sc, _ = load_sweep_scenario(scenario)
    summary = run_sweep(sc, scenario, out, execution=ExecutionSettings(workers=1), resume=True)
    assert summary.n_reused == finished.sum() and not summary.failed
    resumed = read_sweep(out)
    assert resumed.attrs["status"] == "ok" and resumed.attrs["n_done"] == N_CASES
    assert np.array_equal(resumed.runs["reused"].astype(bool), finished)
    for name in ("relative_amplitude", "phase", "peak_fibre_force", "case_hash"):
        assert np.array_equal(resumed.runs[name][finished], killed.runs[name][finished])
    assert np.all(np.isfinite(resumed.grid["relative_amplitude"]))
    assert not list(tmp_path.glob(".resume.h5.tmp-*"))  # a killed writer's leftovers go


def test_resume_refuses_a_foreign_file(tmp_path):
    from kneesim.errors import KneesimUserError

    scenario = tmp_path / "resume.yaml"
    scenario.write_text(SCENARIO)
    out = tmp_path / "other.h5"
    with h5py.File(out, "w") as f:
        f.attrs["format"] = "something-else"
    sc, _ = load_sweep_scenario(scenario)
    with pytest.raises(KneesimUserError, match="--resume"):
        run_sweep(sc, scenario, out, resume=True)
