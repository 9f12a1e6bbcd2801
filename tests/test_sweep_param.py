"""Sweeps over any parameter (``--sweep-param KEY=v1,v2``, ``sweep.parameters``): parsing and
validation like ``--set``, the schema, units, hashes per value, one knee per value, the grid
dimension in the file (xarray ``.sel``), resume, plot, compare and report.

The runs are short: passive flexion at three angles (quasi-static, a fraction of a second
per case) and a nervous-leg sweep of two cases at one frequency and 0.3 s.
"""

from __future__ import annotations

import html.parser
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import jsonschema
import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

import kneesim
from kneesim.cli import app
from kneesim.errors import KneesimUserError
from kneesim.output.quasistatic_sweep_results import PASSIVE_FLEXION_SWEEP_GROUP
from kneesim.study import engine
from kneesim.study.grid import build_grid, swept_units
from kneesim.study.hashing import condition_hash, knee_fingerprint
from kneesim.study.schema import (
    SweepScenario,
    json_schema_text,
    load_sweep_scenario,
    parse_sweep_parameter,
    parse_sweep_parameters,
    sweep_from_mapping,
    with_overrides,
)
from kneesim.study.sweep import ExecutionSettings, run_sweep

KNEESIM = str(Path(sys.executable).parent / "kneesim")
runner = CliRunner()
#: Terminal width given to the command, so its summary tables are printed whole [columns].
WIDE_TERMINAL_COLUMNS = 400
STIFFNESS = "contact.tibiofemoral.stiffness_n_per_m2"
ACL_STIFFNESS = "ligaments.fibres.ACLant.stiffness_n"
#: Passive flexion at 0 and 30 deg, intact and ACL-torn, elastic law, in-process.
PASSIVE_FLEXION = """\
exercise: passive_flexion
passive_flexion: {{start_deg: 0, stop_deg: 30, step_deg: 30}}
output: {{path: {output}}}
sweep:
  conditions: [{{deficiencies: {{ACL: 0}}}}]
  models: [elastic]
  execution: {{workers: 1}}
{extra}"""
#: A nervous-leg sweep of one condition, one model and one frequency (short run).
NERVOUS_LEG = """\
exercise: nervous_leg
excitation: {frequencies_hz: [40]}
steady_state: {min_periods: 4, max_duration_s: 0.3, samples_per_period: 40}
solver: {max_step_s: 0.001}
sweep:
  conditions: [{deficiencies: {ACL: 0.05}}]
  reference: false
  models: [elastic]
  execution: {workers: 1}
"""


def kneesim_cli(*args, cwd=None):
    """The installed command in a subprocess (for the runs)."""
    env = {**os.environ, "COLUMNS": str(WIDE_TERMINAL_COLUMNS)}  # tables not cut
    return subprocess.run([KNEESIM, *map(str, args)], capture_output=True, text=True,
                          timeout=600, cwd=cwd, env=env)  # fmt: skip


def kneesim_here(*args, cwd: Path | None = None):
    """The same command through typer's runner, in this process (for quick checks);
    ``returncode``, ``stdout`` and ``stderr`` as a finished subprocess has them."""
    old = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        result = runner.invoke(app, [str(a) for a in args],
                               env={"COLUMNS": str(WIDE_TERMINAL_COLUMNS)})  # fmt: skip
    finally:
        os.chdir(old)
    return subprocess.CompletedProcess(args, result.exit_code, result.stdout, result.stderr)


def one_error_line(proc) -> str:
    """The one line a user error prints (exit code 2, no traceback)."""
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


# ------------------------------------------------------------------ parsing and validation


def test_values_are_read_as_set_reads_them():
    assert parse_sweep_parameter(f"{STIFFNESS}=6e7,1.2e8") == (STIFFNESS, [6e7, 1.2e8])
    assert parse_sweep_parameter("knee.flexion_deg=80,90") == ("knee.flexion_deg", [80, 90])
    assert parse_sweep_parameter("parameters.set=lenhart2015,granados2015_table5") == (
        "parameters.set", ["lenhart2015", "granados2015_table5"])
    assert parse_sweep_parameter("solver.max_step_s=1e-3") == ("solver.max_step_s", [1e-3])


@pytest.mark.parametrize("text", ["nokey", "=1,2", f"{STIFFNESS}=", f"{STIFFNESS}=1,,2",
                                  "a..b=1", f"{STIFFNESS}=nan,1"])  # fmt: skip
def test_malformed_options_name_the_option(text):
    with pytest.raises(KneesimUserError) as err:
        parse_sweep_parameter(text)
    assert err.value.key == "--sweep-param"


def test_numbers_in_a_file_are_numbers():
    """YAML 1.1 reads ``1e8`` as text; swept values read it as ``--set`` does."""
    from kneesim.config.inputs import parse_yaml

    data = parse_yaml(f"sweep: {{parameters: {{{STIFFNESS}: [6e7, 1.2e+8], parameters.set: "
                      "[lenhart2015]}}", "f.yaml")  # fmt: skip
    swept = sweep_from_mapping(data, "f.yaml").sweep.parameters
    assert swept == {STIFFNESS: [6e7, 1.2e8], "parameters.set": ["lenhart2015"]}


def test_a_key_swept_twice_is_refused():
    with pytest.raises(KneesimUserError, match="swept twice"):
        parse_sweep_parameters([f"{STIFFNESS}=6e7", f"{STIFFNESS}=1.2e8"])


@pytest.mark.parametrize(("key", "values", "reason"), [
    ("output.path", ["a.h5"], "one file holds every point"),
    ("deficiencies.ACL", [0.5], "sweep.conditions"),
    ("ligament_model", ["elastic"], "sweep.models"),
    ("excitation.frequencies_hz", [20], "frequency dimension"),
    ("sweep.models", ["elastic"], "sweep block"),
    ("condition", [1], "own dimensions"),
    (STIFFNESS, [6e7, 6.0e7], "repeated"),
    (STIFFNESS, [], "at least one value"),
])  # fmt: skip
def test_keys_and_values_a_sweep_cannot_take(key, values, reason):
    with pytest.raises(KneesimUserError, match=reason):
        sweep_from_mapping({"sweep": {"parameters": {key: values}}}, "f.yaml")
    with pytest.raises(KneesimUserError, match=reason) as err:
        with_overrides(SweepScenario(), "command line", sweep_parameters={key: values})
    assert err.value.key == "--sweep-param"


@pytest.mark.parametrize(("key", "units"), [
    (STIFFNESS, "N/m^2"), (f"parameters.overrides.{STIFFNESS}", "N/m^2"),
    ("knee.flexion_deg", "deg"), (ACL_STIFFNESS, "N/strain"),
    ("ligaments.fibres.ACLant.reference_strain", "1"), ("patella.mass_kg", "kg"),
    ("passive_flexion.compressive_load_n", "N"), ("parameters.set", "1"),
    ("body.height_m", "m"),
])  # fmt: skip
def test_units_come_from_the_schemas(key, units):
    assert swept_units(key) == units


@pytest.mark.parametrize(("parameters", "valid"), [
    ({ACL_STIFFNESS: [2000, 8000]}, True),
    ({"passive_flexion.compressive_load_n": [10, 20], ACL_STIFFNESS: [5000]}, True),
    ({"parameters.set": ["lenhart2015", "granados2015_table5"]}, True),
    ({ACL_STIFFNESS: []}, False),
    ({ACL_STIFFNESS: [2000, 2000]}, False),
    ({"not a key": [1]}, False),
    ({ACL_STIFFNESS: [[1, 2]]}, False),
    ({ACL_STIFFNESS: 2000}, False),
])  # fmt: skip
def test_schema_and_validate_agree_on_swept_parameters(tmp_path, parameters, valid):
    data = yaml.safe_load(PASSIVE_FLEXION.format(output="out.h5", extra=""))
    data["sweep"]["parameters"] = parameters
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump(data))
    validator = jsonschema.Draft202012Validator(json.loads(json_schema_text(sweep=True)))
    schema_ok = not list(validator.iter_errors(data))
    proc = kneesim_here("validate", path)
    assert schema_ok == valid
    assert (proc.returncode == 0) == valid, proc.stdout + proc.stderr
    if valid:
        assert "values of" in proc.stdout


def test_a_value_the_parameter_set_refuses_is_one_line_naming_option_key_and_value(tmp_path):
    line = one_error_line(kneesim_here("sweep", "--sweep-param", f"{STIFFNESS}=6e7,-5",
                                       "-f", "20", "--dry-run", cwd=tmp_path))  # fmt: skip
    assert "--sweep-param" in line and f"{STIFFNESS}=-5" in line


def test_a_key_the_parameter_set_lacks_is_one_line(tmp_path):
    line = one_error_line(kneesim_here("sweep", "--sweep-param", "contact.nope=1,2", "-f",
                                       "20", "--dry-run", cwd=tmp_path))  # fmt: skip
    assert "--sweep-param" in line and "contact.nope=1" in line and "no such parameter" in line


def test_a_scenario_value_out_of_range_names_the_file_key(tmp_path):
    path = tmp_path / "sweep.yaml"
    data = yaml.safe_load(PASSIVE_FLEXION.format(output="out.h5", extra=""))
    data["sweep"]["parameters"] = {"passive_flexion.compressive_load_n": [10, -3]}
    path.write_text(yaml.safe_dump(data))
    line = one_error_line(kneesim_here("validate", path))
    assert "sweep.parameters.passive_flexion.compressive_load_n" in line
    assert "compressive_load_n=-3" in line


def test_dry_run_prints_the_swept_dimension(tmp_path):
    proc = kneesim_here("sweep", "-l", "ACL", "-s", "0", "-f", "20", "-m", "elastic",
                       "--sweep-param", f"{STIFFNESS}=6e7,1.2e8", "--sweep-param",
                       "knee.flexion_deg=80,90", "--dry-run", cwd=tmp_path)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert (f"2 values of {STIFFNESS} x 2 values of knee.flexion_deg x 2 conditions x "
            "1 models x 1 frequencies = 8 cases") in proc.stderr
    assert f"swept: {STIFFNESS} [N/m^2] = 6e+07, 1.2e+08" in proc.stderr
    assert "swept: knee.flexion_deg [deg] = 80, 90" in proc.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_help_shows_the_option_and_an_example():
    proc = kneesim_here("sweep", "--help")
    assert "--sweep-param" in proc.stdout and f"--sweep-param {STIFFNESS}=6e7,1.2e8" in proc.stdout


# ------------------------------------------------------------------ grid, knees and hashes


def test_each_value_builds_its_own_knee_and_hashes():
    scenario = with_overrides(SweepScenario(), "command line", frequencies_hz=[20.0],
                              models="elastic", ligaments=["ACL"], strengths=["0"],
                              sweep_parameters={STIFFNESS: [6e7, 1.2e8]})  # fmt: skip
    grid = build_grid(scenario, "command line")
    assert grid.n_points == 2 and len(grid.knees) == 2
    laws = [knee.tibiofemoral_contact.stiffness_n_per_m2 for knee in grid.knees.values()]
    assert laws == [6e7, 1.2e8]
    assert [grid.knee_of(c).tibiofemoral_contact.stiffness_n_per_m2
            for c in grid.conditions] == [6e7, 6e7, 1.2e8, 1.2e8]  # fmt: skip
    hashes = [c.hash for c in grid.cases]
    assert len(set(hashes)) == len(hashes) == 4  # 2 values x (intact, ACL torn)
    assert len({c.hash for c in grid.conditions}) == len(grid.conditions) == 4


def test_a_plain_sweep_keeps_its_hashes():
    """Without swept parameters a condition's hash is the plain one (no swept values)."""
    scenario = with_overrides(SweepScenario(), "command line", frequencies_hz=[20.0])
    grid = build_grid(scenario, "command line")
    cond = grid.conditions[0]
    assert cond.hash == condition_hash(knee_fingerprint(grid.knee, grid.parameters_yaml),
                                       cond.strengths, grid.flexion_rad)  # fmt: skip
    assert grid.parameters == () and len(grid.conditions) == len(grid.labels)


# ------------------------------------------------------------------ the case-by-case engine


@pytest.fixture(scope="module")
def flexion_sweeps(tmp_path_factory):
    """``kneesim sweep --sweep-param`` of the contact stiffness (two values) and the plain
    sweep with ``--set`` of the second value, both through the command line."""
    tmp = tmp_path_factory.mktemp("sweep_param")
    scenario = tmp / "pf.yaml"
    scenario.write_text(PASSIVE_FLEXION.format(output=tmp / "pf.h5", extra=""))
    swept = kneesim_cli("sweep", "--scenario", scenario, "--sweep-param",
                        f"{STIFFNESS}=4e7,8e7", "-o", tmp / "swept.h5")  # fmt: skip
    plain = kneesim_cli("sweep", "--scenario", scenario, "--set", f"{STIFFNESS}=8e7",
                        "-o", tmp / "plain.h5")  # fmt: skip
    assert swept.returncode == 0, swept.stderr
    assert plain.returncode == 0, plain.stderr
    return tmp, tmp / "swept.h5", tmp / "plain.h5", swept


def test_the_file_records_the_dimension_and_xarray_selects_it(flexion_sweeps):
    _, swept, plain, proc = flexion_sweeps
    assert f"{STIFFNESS}=4e+07 N/m^2" in proc.stdout  # the summary table's column
    tree = kneesim.open_result(swept)
    ds = tree[PASSIVE_FLEXION_SWEEP_GROUP].ds
    assert ds["fibre_force"].dims == (STIFFNESS, "condition", "flexion", "fibre")
    assert ds[STIFFNESS].attrs["units"] == "N/m^2"
    np.testing.assert_array_equal(ds[STIFFNESS].values, [4e7, 8e7])
    runs = tree[f"{PASSIVE_FLEXION_SWEEP_GROUP}/runs"].ds
    np.testing.assert_array_equal(runs[f"swept_{STIFFNESS}"].values, [4e7, 4e7, 8e7, 8e7])
    assert len(set(runs["hash"].values)) == 4
    # the value 8e7 of the sweep is the plain sweep run with --set 8e7, bit for bit
    reference = kneesim.open_result(plain)[PASSIVE_FLEXION_SWEEP_GROUP].ds
    assert reference["fibre_force"].dims == ("condition", "flexion", "fibre")
    for name in ("fibre_force", "tibia_position", "contact_magnitude"):
        np.testing.assert_array_equal(ds[name].sel({STIFFNESS: 8e7}).values,
                                      reference[name].values)  # fmt: skip
    # each value its own knee: a stiffer contact moves the tibia; a torn ACL carries nothing
    tibia = ds["tibia_position"].sel(condition="intact")
    assert not np.array_equal(tibia.sel({STIFFNESS: 4e7}), tibia.sel({STIFFNESS: 8e7}))
    torn = ds["fibre_force"].sel(condition="ACL torn", fibre=["ACLant", "ACLpos"])
    np.testing.assert_array_equal(torn, 0.0)


def test_worker_processes_hold_every_knee_and_match_serial(flexion_sweeps, tmp_path):
    """Two local worker processes, each holding both points' knees: bit-for-bit the serial
    file."""
    from kneesim.study.compare import compare_files

    tmp, swept, _, _ = flexion_sweeps
    scenario, _ = load_sweep_scenario(tmp / "pf.yaml")
    sc = with_overrides(scenario, str(tmp / "pf.yaml"), sweep_parameters={STIFFNESS: [4e7, 8e7]})
    summary = run_sweep(sc, tmp / "pf.yaml", tmp_path / "parallel.h5",
                        execution=ExecutionSettings(workers=2))  # fmt: skip
    assert not summary.failed and summary.executor == "2 local worker processes"
    result = compare_files(tmp_path / "parallel.h5", swept, 0.0, 0.0)
    assert result.equal and result.n_compared > 0


def test_a_plain_sweep_has_no_swept_layout(flexion_sweeps):
    _, _, plain, _ = flexion_sweeps
    with h5py.File(plain, "r") as f:
        g = f[PASSIVE_FLEXION_SWEEP_GROUP]
        assert "swept_parameters" not in g.attrs and "parameter_point" not in g["runs"]


class _Tables(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.cells: list[str] = []

    def handle_data(self, data):
        self.cells.append(data.strip())


def test_plot_compare_and_report_read_it(flexion_sweeps):
    tmp, swept, _, _ = flexion_sweeps
    proc = kneesim_here("plot", swept, "-o", tmp / "swept.png")
    assert proc.returncode == 0, proc.stderr
    pngs = sorted(tmp.glob("swept_*.png"))
    assert pngs and all(p.read_bytes().startswith(b"\x89PNG") for p in pngs)
    proc = kneesim_here("compare", swept, swept)
    assert proc.returncode == 0 and "0 beyond tolerance" in proc.stdout, proc.stdout
    proc = kneesim_here("report", swept, "-o", tmp / "swept.html")
    assert proc.returncode == 0, proc.stderr
    parser = _Tables()
    parser.feed((tmp / "swept.html").read_text())
    assert STIFFNESS in parser.cells  # the coordinate is listed among the contents


def test_compare_tells_the_values_apart(flexion_sweeps, tmp_path):
    """Two parameter sweeps that differ at one value differ there, keyed by the value."""
    _, swept, _, _ = flexion_sweeps
    other = tmp_path / "other.h5"
    other.write_bytes(swept.read_bytes())
    with h5py.File(other, "r+") as f:
        force = f[f"{PASSIVE_FLEXION_SWEEP_GROUP}/fibre_force"]
        force[1, 0, 1, 0] = force[1, 0, 1, 0] + 1.0  # value 8e7, intact, 30 deg, ACLant
    proc = kneesim_cli("compare", other, swept)  # a fresh console: the table at full width
    assert proc.returncode == 1, proc.stdout
    assert f"{STIFFNESS}=8e+07 N/m^2, intact, 30 deg, ACLant" in proc.stdout
    assert "1 beyond tolerance" in proc.stdout


class _StopAfter:
    """A reporter that interrupts the sweep (as Ctrl-C does) after ``n`` cases."""

    def __init__(self, n: int):
        self.n = n

    def started(self, total, reused, executor): ...
    def tick(self, done, failed): ...
    def message(self, text): ...

    def case_finished(self, record, label, done, failed):
        if done >= self.n:
            raise KeyboardInterrupt


def test_an_interrupted_parameter_sweep_resumes_by_hash(tmp_path, monkeypatch):
    # every finished case written as it returns, so the third report is the third case
    monkeypatch.setattr(engine, "WRITE_INTERVAL_S", 0.0)
    path = tmp_path / "pf.yaml"
    path.write_text(PASSIVE_FLEXION.format(output=tmp_path / "pf.h5", extra=""))
    base, _ = load_sweep_scenario(path)
    sc = with_overrides(base, str(path), sweep_parameters={ACL_STIFFNESS: [2000, 8000]})
    out = tmp_path / "pf.h5"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sc, path, out, execution=ExecutionSettings(workers=1),
                  reporter=_StopAfter(3))  # fmt: skip
    with h5py.File(out, "r") as f:
        assert f.attrs["status"] == "interrupted"
        status = list(f[f"{PASSIVE_FLEXION_SWEEP_GROUP}/runs/status"].asstr()[:])
    assert status.count("ok") == 3
    summary = run_sweep(sc, path, out, execution=ExecutionSettings(workers=1), resume=True)
    assert summary.n_reused == 3 and not summary.failed
    # more values: the finished points are reused, the new one runs
    more = with_overrides(base, str(path),
                          sweep_parameters={ACL_STIFFNESS: [2000, 8000, 12000]})  # fmt: skip
    summary = run_sweep(more, path, out, execution=ExecutionSettings(workers=1), resume=True)
    assert summary.n_reused == 4 and summary.n_cases == 6 and not summary.failed
    ds = kneesim.open_result(out)[PASSIVE_FLEXION_SWEEP_GROUP].ds
    assert np.all(np.isfinite(ds["fibre_force"].values))


# ------------------------------------------------------------------ the nervous-leg engine


def test_nervous_leg_sweep_over_a_parameter(tmp_path):
    scenario = tmp_path / "nl.yaml"
    scenario.write_text(NERVOUS_LEG)
    out = tmp_path / "nl.h5"
    proc = kneesim_cli("sweep", "--scenario", scenario, "--sweep-param",
                       f"{STIFFNESS}=6e7,1.2e8", "-o", out)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert f"{STIFFNESS}=6e+07 N/m^2" in proc.stdout  # the summary's parameters column
    tree = kneesim.open_result(out)
    ds = tree.ds
    dims = (STIFFNESS, "condition", "model", "frequency")
    assert ds["relative_amplitude"].dims == dims and ds[STIFFNESS].attrs["units"] == "N/m^2"
    assert ds["amplitude"].dims == ("frequency",)
    low, high = (ds["relative_amplitude"].sel({STIFFNESS: v}).item() for v in (6e7, 1.2e8))
    assert np.isfinite(low) and np.isfinite(high) and low != high
    modes = tree["analysis/modes"].ds["natural_frequency"]
    assert modes.dims == (*dims[:3], "linearisation", "mode")
    stiff, soft = (modes.sel({STIFFNESS: v}).isel(linearisation=0).max().item()
                   for v in (1.2e8, 6e7))  # fmt: skip
    assert stiff > soft  # a stiffer contact raises the highest natural frequency
    assert tree["analysis/resonance"].ds["peak_height"].dims == dims[:3]
    runs = tree["runs"].ds
    np.testing.assert_array_equal(runs[f"swept_{STIFFNESS}"].values, [6e7, 1.2e8])
    assert runs["case_hash"].values[0] != runs["case_hash"].values[1]
    with h5py.File(out, "r") as f:
        assert yaml.safe_load(f["scenario"].asstr()[()])["sweep"]["parameters"] == {
            STIFFNESS: [6e7, 1.2e8]}
        assert f["conditions/01"].attrs["parameters"] == f"{STIFFNESS}=1.2e+08 N/m^2"
    png = tmp_path / "nl.png"
    assert kneesim_here("plot", out, "-o", png).returncode == 0
    assert png.read_bytes().startswith(b"\x89PNG")
    assert kneesim_here("compare", out, out).returncode == 0
    proc = kneesim_here("report", out, "-o", tmp_path / "nl.html")
    assert proc.returncode == 0, proc.stderr
    page = (tmp_path / "nl.html").read_text()
    assert f"{STIFFNESS}=1.2e+08 N/m^2" in page  # the resonance table's parameters column
