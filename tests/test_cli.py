"""The real command line, run as a user runs it (a subprocess of the installed script)."""

import subprocess
import sys
from pathlib import Path

import h5py
import pytest

ROOT = Path(__file__).resolve().parent.parent
KNEESIM = [str(Path(sys.executable).parent / "kneesim")]

SMALL = """\
exercise: nervous_leg
ligament_model: viscoelastic
deficiencies: {ACL: "10%%"}
excitation: {frequencies_hz: [20, 40]}
steady_state: {max_duration_s: 0.5, min_periods: 4}
output: {path: %s}
"""


def kneesim(*args, cwd=None):
    return subprocess.run([*KNEESIM, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=600)  # fmt: skip


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cli")
    out = tmp / "small.h5"
    scenario = tmp / "small.yaml"
    scenario.write_text(SMALL % out)
    proc = kneesim("run", str(scenario))
    return proc, out, tmp


def test_run_writes_a_complete_file(small_run):
    proc, out, _ = small_run
    assert proc.returncode == 0, proc.stderr
    assert "relative amplitude" in proc.stderr
    with h5py.File(out) as f:
        assert f.attrs["status"] == "ok"
        assert len(f["cases"]) == 2
        assert f["frequency_response/relative_amplitude"].shape == (2,)
        assert "ACL" in f["scenario"][()].decode()


def test_plot_writes_pngs(small_run):
    _, out, tmp = small_run
    png = tmp / "small.png"
    proc = kneesim("plot", str(out), "-o", str(png))
    assert proc.returncode == 0, proc.stderr
    assert png.stat().st_size > 10_000
    assert (tmp / "small_frequency_response.png").exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("deficiencies: {ACL: 1.5}\n", "deficiencies.ACL"),
        ("excitation: {frequencies_hz: -5}\n", "frequencies_hz"),
        ("exercise: [oops\n", "malformed YAML"),
        ("parameters: {file: missing.yaml}\n", "parameters.file"),
    ],
)
def test_user_mistakes_exit_2_with_one_line(tmp_path, text, needle):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(text)
    for command in ("run", "validate"):
        proc = kneesim(command, str(scenario))
        assert proc.returncode == 2
        assert "Traceback" not in proc.stderr
        assert needle in proc.stderr
        assert str(scenario) in proc.stderr.replace("\n", "")


def test_missing_scenario_file_exit_2(tmp_path):
    proc = kneesim("run", str(tmp_path / "nope.yaml"))
    assert proc.returncode == 2 and "not found" in proc.stderr


def test_solver_failure_keeps_partial_result_and_exits_1(tmp_path):
    out = tmp_path / "fail.h5"
    scenario = tmp_path / "fail.yaml"
    scenario.write_text(
        "ligament_model: elastic\nexcitation: {frequencies_hz: [20]}\n"
        f"solver: {{max_steps: 200}}\noutput: {{path: {out}}}\n"
    )
    proc = kneesim("run", str(scenario))
    assert proc.returncode == 1
    assert "integrator stopped at t =" in proc.stderr
    with h5py.File(out) as f:
        case = f["cases/case_000"]
        assert case.attrs["status"] == "failed"
        assert case["time"].shape[0] > 1  # what was computed is kept
        assert f.attrs["status"] == "failed"


def test_validate_and_schema():
    proc = kneesim("validate", str(ROOT / "scenarios" / "nervous_leg.yaml"))
    assert proc.returncode == 0 and "ok" in proc.stdout
    proc = kneesim("schema")
    assert proc.returncode == 0 and '"excitation"' in proc.stdout


def test_fit_viscoelastic_command():
    csv = ROOT / "kneesim" / "parameters" / "data" / "acl_rate_curves.csv"
    proc = kneesim("fit-viscoelastic", str(csv))
    assert proc.returncode == 0, proc.stderr
    assert "strain_rate_min_per_s: 0.01" in proc.stdout
    assert "coefficients" in proc.stdout


def test_fit_viscoelastic_bad_file(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("rate,strain\n1,2\n")
    proc = kneesim("fit-viscoelastic", str(bad))
    assert proc.returncode == 2 and str(bad) in proc.stderr and "Traceback" not in proc.stderr


@pytest.mark.parametrize("scenario, shape", [
    ("scenarios/thesis/fig30_acl10_acl5_vs_intact.yaml",
     "sweep of nervous_leg: 3 conditions x 1 models x 12 frequencies = 36 cases"),
    ("scenarios/thesis/full_grid.yaml", "= 192 cases"),
])  # fmt: skip
def test_validate_resolves_a_sweep_without_running_it(scenario, shape):
    proc = kneesim("validate", str(ROOT / scenario))
    assert proc.returncode == 0, proc.stderr
    assert shape in proc.stdout.replace("\n", " ")


def test_validate_reports_a_bad_extension_sweep(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("exercise: knee_extension\nknee_extension: {release_s: -1}\n"
                   "sweep: {conditions: [{deficiencies: {ACL: 0.05}}]}\n")  # fmt: skip
    proc = kneesim("validate", str(bad))
    assert proc.returncode == 2
    assert "knee_extension.release_s" in proc.stderr and "Traceback" not in proc.stderr
    bad.write_text(bad.read_text().replace("-1", "0.05"))
    proc = kneesim("validate", str(bad))
    assert proc.returncode == 0, proc.stderr
    assert "sweep of knee_extension: 2 conditions x 2 models = 4 cases" in proc.stdout


def test_schema_of_sweep_files():
    import json

    run, sweep = kneesim("schema"), kneesim("schema", "--sweep")
    assert run.returncode == sweep.returncode == 0
    assert "sweep" not in json.loads(run.stdout)["properties"]
    assert "sweep" in json.loads(sweep.stdout)["properties"]
