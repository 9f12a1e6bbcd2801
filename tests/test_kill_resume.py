"""SIGKILL a small sweep at many random moments, resuming after each kill.

After every kill: the file (if one exists yet) opens and reads (never corrupt), it has a
valid status, and every case finished before is still there with the same values (no
finished case lost). At the end a ``--resume`` completes the sweep, and its results are
identical to those of an uninterrupted run of the same sweep.

The kill moments are drawn uniformly from the span of an uninterrupted run (start-up,
equilibrium, cases, writes, analysis) with a fixed seed. More kills for a soak run:

    KNEESIM_KILL_REPEATS=45 .venv/bin/python -m pytest tests/test_kill_resume.py
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from kneesim.output.sweep_results import read_sweep

pytestmark = pytest.mark.slow

#: Kills per test run [-] (each costs a start-up of kneesim, several seconds).
DEFAULT_REPEATS = 4
REPEATS = int(os.environ.get("KNEESIM_KILL_REPEATS", DEFAULT_REPEATS))
SEED = 12
TIMEOUT_S = 300.0
SCENARIO = """\
exercise: nervous_leg
excitation: {frequencies_hz: [25, 30, 35, 40]}
steady_state: {min_periods: 30, max_duration_s: 0.4, samples_per_period: 40}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  models: [elastic]
  analysis: {modes: false}
"""
#: Per-case values that must be identical between the resumed and the uninterrupted run.
COMPARED = ("status", "relative_amplitude", "phase", "peak_fibre_force", "n_accepted")


def _sweep(scenario: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "from kneesim.cli import app; app()",
                             "sweep", "--scenario", str(scenario), "-o", str(out), "-j", "1",
                             *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)  # fmt: skip


def _finished(out: Path) -> dict[str, dict]:
    """The finished cases of a sweep file by case id, with their compared values."""
    if not out.exists():
        return {}
    data = read_sweep(out)  # raises if the file is corrupt
    assert data.attrs["status"] in ("running", "ok", "failed", "interrupted")
    runs = data.runs
    return {str(runs["case"][i]): {k: np.asarray(runs[k][i]) for k in COMPARED}
            for i in np.flatnonzero(runs["status"] == "ok")}  # fmt: skip


def _same(a: dict, b: dict) -> bool:
    return all(np.array_equal(a[k], b[k]) for k in COMPARED)


def test_kill_at_random_moments_then_resume(tmp_path):
    scenario = tmp_path / "kill.yaml"
    scenario.write_text(SCENARIO)
    clean_out = tmp_path / "clean.h5"
    start = time.monotonic()
    clean = _sweep(scenario, clean_out)
    clean.wait(timeout=TIMEOUT_S)
    span = time.monotonic() - start
    assert clean.returncode == 0
    reference = _finished(clean_out)

    out = tmp_path / "killed.h5"
    rng = random.Random(SEED)
    kept: dict[str, dict] = {}
    for _ in range(REPEATS):
        proc = _sweep(scenario, out, "--resume")
        time.sleep(rng.uniform(0.0, span))
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=TIMEOUT_S)
        now = _finished(out)
        lost = [h for h in kept if h not in now or not _same(kept[h], now[h])]
        assert not lost, f"finished cases lost or changed by a kill: {lost}"
        kept = now
        if proc.returncode == 0:  # it finished before the kill: begin again from nothing
            out.unlink()
            kept = {}
    final = _sweep(scenario, out, "--resume")
    final.wait(timeout=TIMEOUT_S)
    assert final.returncode == 0
    resumed = _finished(out)
    assert resumed.keys() == reference.keys()
    assert all(_same(resumed[h], reference[h]) for h in reference)
    assert not list(tmp_path.glob(".killed.h5.tmp-*"))  # a killed writer's leftovers go
