"""Knee-extension sweeps: the same physics as a single run, failure isolation, layout, CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises import knee_extension
from kneesim.exercises.knee_extension import KneeExtensionSettings
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.extension_sweep_results import (
    EXTENSION_SWEEP_FORMAT,
    first_passage,
    flexion_grid,
)
from kneesim.study import worker
from kneesim.study.schema import load_sweep_scenario
from kneesim.study.sweep import ExecutionSettings, run_sweep

ROOT = Path(__file__).resolve().parent.parent
KNEESIM = [str(Path(sys.executable).parent / "kneesim")]
SWEEP = """\
exercise: knee_extension
solver: {{method: dopri5, rtol: 1.0e-6, atol: 1.0e-9}}
knee_extension: {{sample_interval_s: 0.005}}
output: {{path: {output}}}
sweep:
  conditions: [{{deficiencies: {{ACL: 0.05}}}}]
  models: [elastic]
  execution: {{workers: 1}}
"""


def sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "extension_sweep.yaml"
    path.write_text(SWEEP.format(output=tmp_path / "extension_sweep.h5"))
    return path


def run_file(path: Path, output: Path | None = None, **execution):
    sc, _ = load_sweep_scenario(path)
    return run_sweep(sc, path, output, execution=ExecutionSettings(**execution))


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    path = sweep_file(tmp_path_factory.mktemp("extension_sweep"))
    return path, run_file(path)


def test_sweep_runs_each_condition_like_a_single_run(swept, knee):
    path, summary = swept
    assert summary.n_cases == 2 and not summary.failed
    settings = KneeExtensionSettings(sample_interval_s=0.005)
    task = worker.ExerciseTask("knee_extension", 0, "", tuple(np.ones(10)), False, settings,
                               SolverOptions(method="dopri5", rtol=1e-6, atol=1e-9))
    direct = worker.run_exercise_case(knee, task).result
    with h5py.File(summary.output) as f:
        case = f["extension_sweep/cases/case_0000"]  # intact, elastic
        np.testing.assert_array_equal(case["time"][:], direct.time_s)
        np.testing.assert_array_equal(case["fibres/force"][:], direct.fibre[:, :10, 5])


def test_grid_arrays_compare_the_conditions(swept):
    _, summary = swept
    with h5py.File(summary.output) as f:
        assert f.attrs["format"] == EXTENSION_SWEEP_FORMAT and f.attrs["status"] == "ok"
        g = f["extension_sweep"]
        assert list(g["condition"].asstr()[:]) == ["intact", "ACL 5%"]
        flexion = g["flexion"][:]
        np.testing.assert_allclose(np.rad2deg(flexion), np.arange(90, -1, -1), atol=1e-9)
        time_s = g["time"][:]
        assert time_s.shape == (2, 1, 91)
        assert np.all(np.isfinite(time_s)) and np.all(np.diff(time_s, axis=-1) >= 0)
        assert np.all(time_s[..., 0] == 0.0)
        np.testing.assert_allclose(time_s[:, 0, -1], g["runs/t_end"][:], rtol=1e-6)
        acl = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES["ACL"]]
        acl_force = g["fibre_force"][..., acl].sum(axis=-1)
        # 5 % strength: the weakened ACL, stretched further, keeps about a third of the
        # intact peak on the default knee (69 N against 215 N)
        assert acl_force[1].max() < 0.5 * acl_force[0].max()
        missing = []
        f.visititems(lambda name, obj: missing.append(name) if isinstance(obj, h5py.Dataset)
                     and "units" not in obj.attrs else None)  # fmt: skip
        assert not missing


def test_first_passage_by_hand():
    time_s = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    flexion = np.deg2rad([90.0, 80.0, 85.0, 60.0, 40.0])  # backs up between t = 1 and 2
    grid = np.deg2rad([90.0, 85.0, 80.0, 70.0, 40.0, 30.0])
    t = first_passage(flexion, time_s, grid)
    # 85 deg first passed at t = 0.5; after backing up, 70 deg is on the fall from 80 (t = 2)
    # to 60 (t = 3) of the running minimum: t = 2 + 10/20
    np.testing.assert_allclose(t[:5], [0.0, 0.5, 1.0, 2.5, 4.0])
    assert np.isnan(t[5])
    np.testing.assert_allclose(np.rad2deg(flexion_grid(np.deg2rad(2.5))), [2.5, 2, 1, 0])


def test_a_failed_case_is_kept_apart(tmp_path, monkeypatch):
    real = knee_extension.run_knee_extension

    def fails_when_acl_deficient(model, *args):
        if model.strengths[0] < 1.0:
            raise SolverFailure("step size underflow (test)")
        return real(model, *args)

    monkeypatch.setattr(knee_extension, "run_knee_extension", fails_when_acl_deficient)
    summary = run_file(sweep_file(tmp_path))
    assert summary.failed and summary.n_failed == 1
    assert "step size underflow" in summary.failures[0]["message"]
    with h5py.File(summary.output) as f:
        g = f["extension_sweep"]
        assert f.attrs["status"] == "failed"
        assert list(g["runs/status"].asstr()[:]) == ["ok", "failed"]
        assert np.all(np.isfinite(g["time"][0])) and np.all(np.isnan(g["time"][1]))


def kneesim(*args, cwd=None):
    return subprocess.run([*KNEESIM, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)  # fmt: skip


@pytest.mark.slow
def test_cli_sweep_plot_and_compare(tmp_path):
    out = tmp_path / "sweep.h5"
    proc = kneesim("sweep", "--scenario", str(ROOT / "scenarios/knee_extension.yaml"),
                   "--ligament", "PCL", "--strength", "0", "--model", "elastic",
                   "--workers", "1", "-o", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "time to full extension" in proc.stdout.replace("\n", " ") and "PCL torn" in proc.stdout
    proc = kneesim("plot", str(out))
    assert proc.returncode == 0, proc.stderr
    assert len(list(tmp_path.glob("sweep_*.png"))) == 6
    proc = kneesim("compare", str(out), str(out))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_cli_rejects_the_frequency_option(tmp_path):
    proc = kneesim("sweep", "--scenario", str(ROOT / "scenarios/knee_extension.yaml"),
                   "-o", str(tmp_path / "x.h5"), "-f", "10,20")  # fmt: skip
    assert proc.returncode == 2
    assert "--frequencies" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "x.h5").exists()


def test_resume_copies_finished_cases_and_runs_the_rest(swept, tmp_path):
    path, first = swept
    # an earlier file that finished only the intact case: drop the other one
    earlier = tmp_path / "earlier.h5"
    earlier.write_bytes(first.output.read_bytes())
    with h5py.File(earlier, "a") as f:
        del f["extension_sweep/cases/case_0001"]
        f["extension_sweep/runs/status"][1] = "pending"
    sc, _ = load_sweep_scenario(path)
    summary = run_sweep(sc, path, earlier, execution=ExecutionSettings(), resume=True)
    assert summary.n_reused == 1 and not summary.failed
    with h5py.File(earlier) as f, h5py.File(first.output) as ref:
        g, r = f["extension_sweep"], ref["extension_sweep"]
        assert list(g["runs/reused"][:]) == [1, 0]
        for case in ("case_0000", "case_0001"):  # copied, and rerun: the same numbers
            np.testing.assert_array_equal(g[f"cases/{case}/fibres/force"][:],
                                          r[f"cases/{case}/fibres/force"][:])  # fmt: skip
        np.testing.assert_array_equal(g["fibre_force"][:], r["fibre_force"][:])


def test_resume_refuses_a_foreign_file(swept, tmp_path):
    path, _ = swept
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something else"
    sc, _ = load_sweep_scenario(path)
    with pytest.raises(KneesimUserError, match="--resume needs an earlier"):
        run_sweep(sc, path, other, execution=ExecutionSettings(), resume=True)
    with h5py.File(other) as f:  # left as it was
        assert f.attrs["format"] == "something else"


def test_sweep_of_another_exercise_is_a_user_error(tmp_path):
    path = tmp_path / "drawer_sweep.yaml"
    path.write_text("exercise: drawer\nsweep: {models: [elastic]}\n")
    with pytest.raises(KneesimUserError, match="sweep runs one of nervous_leg, knee_extension"):
        load_sweep_scenario(path)


@pytest.mark.slow
def test_dask_and_process_pool_match_the_serial_sweep(swept, tmp_path):
    """The pool's and Dask's results are bitwise the serial sweep's. The serial reference
    runs in a fresh process (``kneesim run``), as their workers do, which loads the kernels
    this process compiled or loaded: a process that compiled them itself runs numba's
    in-memory code, which can differ from the cached code at the rounding level
    (docs/speed.md, "A parallel first build"; the in-process serial run differed by up to
    5e-6 on a cold cache)."""
    pytest.importorskip("distributed")
    path, _ = swept
    reference = tmp_path / "serial.h5"  # the scenario's executor: one process, serial
    subprocess.run([*KNEESIM, "run", str(path), "-o", str(reference)], check=True,
                   capture_output=True)  # fmt: skip
    for name, execution in (("pool", ExecutionSettings(workers=2)),
                            ("dask", ExecutionSettings(executor="dask", workers=2))):  # fmt: skip
        out = tmp_path / f"{name}.h5"
        summary = run_file(path, out, **vars(execution))
        assert not summary.failed
        with h5py.File(out) as f, h5py.File(reference) as ref:
            g, r = f["extension_sweep"], ref["extension_sweep"]
            assert len(set(g["runs/worker"].asstr()[:])) == 2, name  # both workers took one
            for series in ("fibre_force", "tf_contact_force", "time"):
                np.testing.assert_array_equal(g[series][:], r[series][:], err_msg=name)
