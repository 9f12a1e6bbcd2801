"""Sweeps end to end: parallel = serial, failure isolation, file layout, CLI, plots.

The cases are short (30-40 Hz, a fraction of a second of simulated time) so the whole file
runs in seconds; the physics of the nervous-leg run is tested elsewhere.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.cli import study as cli_study
from kneesim.errors import SolverFailure
from kneesim.exercises import nervous_leg_sweep
from kneesim.output.sweep_results import read_sweep
from kneesim.study import worker
from kneesim.study.schema import load_sweep_scenario
from kneesim.study.sweep import ExecutionSettings, run_sweep

TINY = """\
exercise: nervous_leg
excitation: {{frequencies_hz: {frequencies}}}
steady_state: {{min_periods: 4, max_duration_s: 0.3, samples_per_period: 40}}
solver: {{max_steps: {max_steps}, max_step_s: {max_step}}}
output: {{path: {output}, save_histories: {histories}}}
sweep:
  conditions: [{{deficiencies: {{ACL: 0.05}}}}]
  models: {models}
  execution: {{workers: 1}}
"""
#: Columns that legitimately differ between two runs of the same sweep.
VARYING = {"wall_time", "worker"}


def tiny_sweep(tmp_path: Path, name: str = "tiny", frequencies="[30, 40]",
               models="[viscoelastic]", max_steps=5_000_000, max_step=1e-3,
               histories="false") -> Path:  # fmt: skip
    path = tmp_path / f"{name}.yaml"
    path.write_text(TINY.format(frequencies=frequencies, models=models, max_steps=max_steps,
                                max_step=max_step, output=tmp_path / f"{name}.h5",
                                histories=histories))  # fmt: skip
    return path


def run_file(path: Path, output: Path | None = None, **execution):
    sc, _ = load_sweep_scenario(path)
    return run_sweep(sc, path, output, execution=ExecutionSettings(**execution))


def assert_same_results(a: Path, b: Path) -> None:
    """Every stored number and string equal, bit for bit (NaN = NaN), but wall times."""
    da, db = read_sweep(a), read_sweep(b)
    assert da.conditions == db.conditions and da.models == db.models
    for group in ("grid", "runs", "peaks", "modes"):
        ga, gb = getattr(da, group), getattr(db, group)
        assert set(ga) == set(gb)
        for name in set(ga) - VARYING:
            assert np.array_equal(ga[name], gb[name],
                                  equal_nan=ga[name].dtype.kind == "f"), (group, name)  # fmt: skip


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("serial")
    path = tiny_sweep(tmp)
    return path, run_file(path)


def test_serial_sweep_writes_every_case(serial):
    path, summary = serial
    assert summary.n_cases == 2 * 1 * 2 and not summary.failed
    data = read_sweep(summary.output)
    assert data.attrs["status"] == "ok" and data.attrs["n_done"] == 4
    assert data.conditions == ("intact", "ACL 5%")
    ratio = data.grid["relative_amplitude"]
    # about the rigid lever ratio (0.43) at low frequency, rising towards the femur's mode
    # above 40 Hz (0.46-0.63 at 30-40 Hz on the default knee)
    assert ratio.shape == (2, 1, 2) and np.all((ratio > 0.4) & (ratio < 0.8))
    assert set(data.runs["status"]) == {"ok"}


def test_parallel_results_identical_to_serial(serial, tmp_path):
    """Each case is a deterministic function of its inputs wherever it runs: bit for bit.

    Which of the two workers takes which case is the pool's choice: with a cold numba cache
    the first worker to load its kernels can take all four before the other is ready, so
    the spread over workers is not asserted here (``tests/test_watchdog.py`` keeps one
    worker busy to make the other take the rest)."""
    path, summary = serial
    parallel = tmp_path / "parallel.h5"
    result = run_file(path, parallel, workers=2)
    assert result.executor.startswith("2 local worker processes")
    workers = set(read_sweep(parallel).runs["worker"])
    assert 1 <= len(workers) <= 2 and not workers & set(read_sweep(summary.output).runs["worker"])
    assert_same_results(parallel, summary.output)


def test_file_layout_units_and_dimension_scales(serial):
    _, summary = serial
    with h5py.File(summary.output, "r") as f:
        missing = []
        f.visititems(lambda name, obj: missing.append(name) if isinstance(obj, h5py.Dataset)
                     and "units" not in obj.attrs else None)  # fmt: skip
        assert missing == []
        ratio = f["relative_amplitude"]
        assert [d[0].name for d in ratio.dims] == ["/condition", "/model", "/frequency"]
        assert f["frequency"].attrs["units"] == "Hz"
        assert f["runs/peak_fibre_force"].dims[1][0].name == "/runs/fibre"
        assert "equilibrium" in f["conditions/00"]
        assert f["analysis/modes/natural_frequency"].shape == (2, 1, 3, 4)
        assert "quadratic interpolation" in f["analysis/resonance"].attrs["method"]


def test_xarray_reads_the_frequency_response(serial):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    _, summary = serial
    with xr.open_dataset(summary.output, engine="h5netcdf") as ds:
        da = ds["relative_amplitude"]
        assert da.dims == ("condition", "model", "frequency")
        value = float(da.sel(condition="ACL 5%", model="viscoelastic", frequency=40.0))
        assert value == read_sweep(summary.output).grid["relative_amplitude"][1, 0, 1]
    with xr.open_dataset(summary.output, engine="h5netcdf", group="runs") as runs:
        assert runs.sizes["case"] == 4


def test_failed_cases_are_recorded_and_the_others_run(tmp_path):
    """A 2500-step budget of steps of at most 0.2 ms per run: the 40 Hz case (0.3 s, about
    1700 steps) fits, the 5 Hz one (at least its 3 ramp periods, 0.6 s, 3000 steps) not."""
    path = tiny_sweep(tmp_path, frequencies="[5, 40]", models="[elastic]", max_steps=2500,
                      max_step=2e-4)
    result = CliRunner().invoke(app, ["sweep", "--scenario", str(path), "--no-reference",
                                      "-j", "1"])  # fmt: skip
    assert result.exit_code == 1, result.output
    assert "failed" in result.output
    data = read_sweep(tmp_path / "tiny.h5")
    status = dict(zip(data.runs["frequency"], data.runs["status"], strict=True))
    assert status == {5.0: "failed", 40.0: "ok"}
    failed = list(data.runs["status"]).index("failed")
    assert "integrator stopped" in data.runs["message"][failed]
    assert data.attrs["status"] == "failed" and data.attrs["n_failed"] == 1
    assert np.isnan(data.grid["relative_amplitude"][0, 0, 0])
    assert np.isfinite(data.grid["relative_amplitude"][0, 0, 1])


def test_no_equilibrium_fails_that_condition_only(tmp_path, monkeypatch):
    real = nervous_leg_sweep.solve_seated_equilibrium

    def flaky(knee, strengths, flexion_rad):
        if strengths[0] < 1.0:  # the ACL-deficient condition
            raise SolverFailure("seated equilibrium not found (test)")
        return real(knee, strengths, flexion_rad)

    monkeypatch.setattr(nervous_leg_sweep, "solve_seated_equilibrium", flaky)
    summary = run_file(tiny_sweep(tmp_path), workers=1)
    assert summary.n_failed == 2
    data = read_sweep(summary.output)
    assert list(data.runs["status"]) == ["ok", "ok", "failed", "failed"]
    assert "no seated equilibrium" in data.runs["message"][2]
    assert data.condition_status[1][0] == "failed"


def test_histories_plots_and_the_run_integration(tmp_path):
    path = tiny_sweep(tmp_path, frequencies="[40]", histories="true")
    with pytest.raises(typer.Exit) as stop:
        cli_study.exit_if_sweep(path)  # what `kneesim run sweep.yaml` calls
    assert stop.value.exit_code == 0
    out = tmp_path / "tiny.h5"
    with h5py.File(out, "r") as f:
        history = f["cases/case_0000/history"]
        assert history["time"].attrs["units"] == "s"
        assert history["pose/femur_position"].shape[1] == 2
    plotted = CliRunner().invoke(app, ["plot", str(out), "-o", str(tmp_path / "fig.png")])
    assert plotted.exit_code == 0
    pngs = sorted(p.name for p in tmp_path.glob("fig*.png"))
    assert pngs == ["fig.png", "fig_case_0000.png", "fig_case_0001.png"]
    assert cli_study.exit_if_sweep(tmp_path / "not_a_sweep.yaml") is None


def test_cli_sweep_options_and_user_errors(tmp_path):
    runner = CliRunner()
    bad = runner.invoke(app, ["sweep", "--ligament", "ACX", "--strength", "0.05"])
    assert bad.exit_code == 2 and "unknown ligament" in bad.output
    bad = runner.invoke(app, ["sweep", "--ligament", "ACL", "--strength", "0.05",
                              "--frequencies", "5:40"])  # fmt: skip
    assert bad.exit_code == 2 and "--frequencies" in bad.output
    bad = runner.invoke(app, ["sweep", "--model", "plastic"])
    assert bad.exit_code == 2
    base = tiny_sweep(tmp_path)
    out = tmp_path / "cli.h5"
    ok = runner.invoke(app, ["sweep", "--scenario", str(base), "-l", "PCL", "-s", "0", "-f",
                             "40", "-m", "viscoelastic", "-j", "1", "-o", str(out)])  # fmt: skip
    assert ok.exit_code == 0, ok.output
    assert read_sweep(out).conditions == ("intact", "PCL torn")
    assert "modes" in ok.output
    assert "sweep: 2/2 cases done, 0 failed" in ok.output  # plain progress off a terminal


def test_rich_progress_reporter_runs(serial):
    """The terminal display: start, updates, a failure line, stop (smoke test)."""
    _, summary = serial
    reporter = cli_study.SweepConsoleReporter(interactive=True)
    reporter.started(total=3, reused=1, executor="test")
    failed = worker.ExerciseRecord("h", "failed", "boom")
    reporter.case_finished(failed, "intact, elastic, 5 Hz", done=2, failed=1)
    reporter.tick(done=3, failed=1)
    reporter.close()
    cli_study.print_sweep_summary(summary)


def test_modes_command_prints_a_table():
    result = CliRunner().invoke(app, ["modes", "-l", "ACL", "-s", "5%", "-m", "elastic"])
    assert result.exit_code == 0, result.output
    assert "ACL 5%" in result.output and "f_n" in result.output
