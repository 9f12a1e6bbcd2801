"""``kneesim compare`` and the golden-sweep regression test.

The golden result ``tests/data/golden_sweep.h5`` is a reduced thesis sweep
(``tests/data/golden_sweep.yaml``). After an intended change of the results, regenerate it:

    KNEESIM_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest tests/test_compare.py -k golden

Tolerances of the regression: ``rtol = 1e-3``, ``atol = 1e-4``. On one machine a rerun is
bit for bit identical. The golden sweep runs at the default Rosenbrock tolerance (rtol
1e-3), whose adaptive step selection amplifies round-off differences (BLAS/LAPACK builds, a
recompiled kernel with differently ordered floating-point operations) to ~5e-4 in peak
fibre forces and ~1e-4 in relative amplitudes (measured after inlining the kernel's
helpers). This test guards the sweep machinery end to end; small physics changes are caught
by ``tests/test_regression.py``, which runs at tight solver tolerances.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.runner import run_scenario
from kneesim.study.compare import compare_files
from kneesim.study.schema import load_sweep_scenario
from kneesim.study.sweep import ExecutionSettings, run_sweep

DATA = Path(__file__).resolve().parent / "data"
ROOT = DATA.parents[1]
GOLDEN = DATA / "golden_sweep.h5"
GOLDEN_SCENARIO = DATA / "golden_sweep.yaml"
REGRESSION_RTOL, REGRESSION_ATOL = "1e-3", "1e-4"


def _copy(tmp_path: Path, name: str = "copy.h5") -> Path:
    target = tmp_path / name
    shutil.copyfile(GOLDEN, target)
    return target


def without_machine_paths(path: Path) -> None:
    """Write the stored scenario's paths relative to the repository: the resolved output
    path is this machine's, and the golden file is shipped."""
    with h5py.File(path, "r+") as f:
        text = f["scenario"].asstr()[()]
        f["scenario"][()] = text.replace(f"{ROOT}/", "")


def test_the_golden_file_names_no_path_of_this_machine():
    with h5py.File(GOLDEN, "r") as f:
        assert str(ROOT) not in f["scenario"].asstr()[()]


def test_golden_sweep_regression(tmp_path):
    sc, _ = load_sweep_scenario(GOLDEN_SCENARIO)
    if os.environ.get("KNEESIM_REGENERATE_GOLDEN"):
        run_sweep(sc, GOLDEN_SCENARIO, GOLDEN, execution=ExecutionSettings(workers=1))
        without_machine_paths(GOLDEN)
        pytest.skip(f"regenerated {GOLDEN}")
    fresh = tmp_path / "fresh.h5"
    summary = run_sweep(sc, GOLDEN_SCENARIO, fresh, execution=ExecutionSettings(workers=1))
    assert not summary.failed
    result = CliRunner().invoke(app, ["compare", str(fresh), str(GOLDEN), "--rtol",
                                      REGRESSION_RTOL, "--atol", REGRESSION_ATOL])  # fmt: skip
    assert result.exit_code == 0, result.output


def test_identical_files_compare_equal():
    result = CliRunner().invoke(app, ["compare", str(GOLDEN), str(GOLDEN)])
    assert result.exit_code == 0, result.output
    assert "0 beyond tolerance" in result.output


def test_a_changed_amplitude_is_reported_and_fails(tmp_path):
    changed = _copy(tmp_path)
    with h5py.File(changed, "r+") as f:
        f["relative_amplitude"][1, 1, 2] *= 1.001
        f["runs/peak_fibre_force"][0, 1] += 1.0
    result = CliRunner().invoke(app, ["compare", str(changed), str(GOLDEN), "--rtol", "1e-5"])
    assert result.exit_code == 1
    assert "2 beyond tolerance" in result.output
    found = {(d.quantity, d.key) for d in compare_files(changed, GOLDEN, rtol=1e-5).differences}
    assert found == {("relative_amplitude", ("ACL 5%", "viscoelastic", "40 Hz")),
                     ("peak_fibre_force", ("intact", "elastic", "30 Hz", "ACLpos"))}
    loose = CliRunner().invoke(app, ["compare", str(changed), str(GOLDEN), "--rtol", "1e-2",
                                     "--atol", "2"])  # fmt: skip
    assert loose.exit_code == 0, loose.output


def test_status_phase_wrap_and_missing_values(tmp_path):
    changed = _copy(tmp_path)
    with h5py.File(changed, "r+") as f:
        phase = f["phase"][0, 0, 0]
        f["phase"][0, 0, 0] = phase + 2 * 3.141592653589793  # the same angle
        f["status"][0, 1, 0] = 2  # failed
    differences = compare_files(changed, GOLDEN).differences
    assert [(d.quantity, d.a, d.b) for d in differences] == [("status", "failed", "ok")]
    assert differences[0].key == ("intact", "viscoelastic", "30 Hz")
    other = compare_files(GOLDEN, _golden_subset(tmp_path))
    assert any(d.b is None for d in other.differences)


def _golden_subset(tmp_path: Path) -> Path:
    """The golden file with its last frequency renamed: those values exist in one file only."""
    target = _copy(tmp_path, "subset.h5")
    with h5py.File(target, "r+") as f:
        f["frequency"][2] = 41.0
    return target


def test_user_errors_exit_2(tmp_path):
    runner = CliRunner()
    assert runner.invoke(app, ["compare", str(tmp_path / "nope.h5"), str(GOLDEN)]).exit_code == 2
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f.attrs["format"] = "other"
    result = runner.invoke(app, ["compare", str(foreign), str(GOLDEN)])
    assert result.exit_code == 2 and "not a kneesim" in result.output


def test_single_run_result_files_compare(tmp_path):
    scenario = tmp_path / "run.yaml"
    scenario.write_text("exercise: nervous_leg\nligament_model: viscoelastic\n"
                        "excitation: {frequencies_hz: [40]}\n"
                        "steady_state: {min_periods: 4, max_duration_s: 0.2, "
                        "samples_per_period: 40}\n"
                        "output: {save_histories: false}\n")  # fmt: skip
    first = run_scenario(scenario, tmp_path / "a.h5").output
    assert compare_files(first, first).equal
    second = tmp_path / "b.h5"
    shutil.copyfile(first, second)
    with h5py.File(second, "r+") as f:
        f["frequency_response/relative_amplitude"][0] *= 1.01
    (diff,) = compare_files(second, first).differences
    assert diff.quantity == "relative_amplitude" and diff.key == ("intact", "viscoelastic",
                                                                  "40 Hz")  # fmt: skip
