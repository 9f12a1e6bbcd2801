"""Uncertain parameters, sampling, the surrogate's Sobol' indices, ROC areas, the sensitivity
file layout, and a tiny end-to-end run of sensitivity -> diagnose -> validate-diagnosis."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError
from scipy import stats
from typer.testing import CliRunner

from kneesim.analysis.sobol import fit_surrogate, pick_freeze_indices, roc_auc
from kneesim.cli import app
from kneesim.config.yaml_io import load_yaml_mapping
from kneesim.errors import KneesimUserError
from kneesim.parameters import data_path, load_parameter_set, parameter_set_path
from kneesim.parameters.distributions import (
    LogNormalSpec,
    NormalSpec,
    UncertainParameter,
    UniformSpec,
    load_uncertainty,
    uncertainty_path,
    unit_samples,
)
from kneesim.study.sensitivity import convergence_subsets, load_study, plan_study

ROOT = Path(__file__).resolve().parent.parent
KNEESIM = str(Path(sys.executable).with_name("kneesim"))
TINY = ROOT / "tests" / "data" / "sensitivity_tiny.yaml"

units = st.floats(0.0, 1.0, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(units)
def test_distributions_invert_their_cdf(u):
    normal = NormalSpec(kind="normal", mean=2.0, sd=0.5)
    lognormal = LogNormalSpec(kind="lognormal", median=1.0, sigma_log=0.3)
    uniform = UniformSpec(kind="uniform", lower=-1.0, upper=3.0)
    assert uniform.ppf(u) == pytest.approx(-1 + 4 * u)
    if 1e-9 < u < 1 - 1e-9:
        assert normal.ppf(u) == pytest.approx(stats.norm(2.0, 0.5).ppf(u))
        assert lognormal.ppf(u) == pytest.approx(stats.lognorm(0.3, scale=1.0).ppf(u))


@settings(max_examples=40, deadline=None)
@given(units)
def test_a_truncated_distribution_is_the_conditional_one(u):
    spec = NormalSpec(kind="normal", mean=0.0, sd=0.015, truncate=(-0.03, 0.03))
    x = float(spec.ppf(u))
    assert -0.03 <= x <= 0.03
    dist = stats.norm(0, 0.015)
    lo, hi = dist.cdf(-0.03), dist.cdf(0.03)
    assert (dist.cdf(x) - lo) / (hi - lo) == pytest.approx(u, abs=1e-9)


def test_invalid_distributions_are_rejected():
    with pytest.raises(ValidationError, match="lower"):
        UniformSpec(kind="uniform", lower=1.0, upper=1.0)
    with pytest.raises(ValidationError, match="increasing"):
        NormalSpec(kind="normal", mean=0, sd=1, truncate=(1.0, -1.0))
    with pytest.raises(ValidationError, match="positive"):
        UncertainParameter(keys=["body.mass_kg"], apply="scale", units="1", source="x",
                           distribution={"kind": "normal", "mean": 1.0, "sd": 0.2})
    with pytest.raises(ValidationError):
        NormalSpec(kind="normal", mean=0, sd=-1)


def _default_raw():
    return load_yaml_mapping(parameter_set_path("lenhart2015"))


def test_shipped_uncertainty_applies_to_the_default_set():
    unc = load_uncertainty(uncertainty_path("lenhart2015"), _default_raw())
    assert "acl_stiffness" in unc.names and "body_mass" in unc.names
    for name in unc.names:
        assert unc.spec.parameters[name].source.strip()
    median = unc.values(np.full((1, len(unc.names)), 0.5))[0]
    over = unc.overrides(median)
    nominal = _default_raw()["ligaments"]["fibres"]["ACLant"]["stiffness_n"]
    assert over["ligaments.fibres.ACLant.stiffness_n"] == pytest.approx(nominal)
    # the extremes of every draw still give a valid parameter set
    for u in (1e-6, 1 - 1e-6):
        draw = unc.values(np.full((1, len(unc.names)), u))[0]
        load_parameter_set(None, unc.overrides(draw))


def test_scale_and_offset_move_the_nominal_values():
    unc = load_uncertainty(uncertainty_path("lenhart2015"), _default_raw())
    one = unc.subset(["acl_stiffness", "acl_reference_strain"])
    over = one.overrides(np.array([1.2, 0.01]))
    raw = _default_raw()["ligaments"]["fibres"]["ACLpos"]
    assert over["ligaments.fibres.ACLpos.stiffness_n"] == pytest.approx(1.2 * raw["stiffness_n"])
    assert over["ligaments.fibres.ACLpos.reference_strain"] == pytest.approx(
        raw["reference_strain"] + 0.01)
    with pytest.raises(KneesimUserError, match="unknown uncertain"):
        unc.subset(["no_such"])


def test_uncertainty_file_errors_name_the_key(tmp_path):
    bad = tmp_path / "u.yaml"
    bad.write_text("parameter_set: lenhart2015\nparameters:\n  x:\n    keys: [body.nope]\n"
                   "    apply: scale\n    units: '1'\n    source: s\n"
                   "    distribution: {kind: lognormal, median: 1, sigma_log: 0.1}\n")
    with pytest.raises(KneesimUserError, match="parameters.x.keys") as err:
        load_uncertainty(bad, _default_raw())
    assert str(bad) in str(err.value)
    bad.write_text(bad.read_text().replace("lenhart2015", "other"))
    with pytest.raises(KneesimUserError, match="parameter_set"):
        load_uncertainty(bad, _default_raw())


def test_sobol_prefixes_extend_and_lhs_stratifies():
    a, b = unit_samples(16, 3, "sobol", 4), unit_samples(24, 3, "sobol", 4)
    assert np.array_equal(a, b[:16])
    lhs = unit_samples(10, 2, "lhs", 1)
    for col in lhs.T:
        assert sorted(np.floor(col * 10).astype(int)) == list(range(10))
    with pytest.raises(ValueError):
        unit_samples(4, 2, "grid")


def _known(u):
    """a P1(x1) + b P2(x2) + c P1(x1) P1(x3) on x = 2u - 1; indices in closed form."""
    x = 2 * np.atleast_2d(u) - 1
    return 2.0 * x[:, 0] + 1.5 * 0.5 * (3 * x[:, 1] ** 2 - 1) + 1.0 * x[:, 0] * x[:, 2]


def test_surrogate_indices_match_the_closed_form_and_monte_carlo():
    v1, v2, v13 = 4.0 / 3, 2.25 / 5, 1.0 / 9
    var = v1 + v2 + v13
    u = unit_samples(64, 4, "sobol", 2)
    s = fit_surrogate(u, _known(u))
    assert s.form == "quadratic"
    assert s.loo_r2 > 0.999
    first, total = s.sobol_indices()
    assert first == pytest.approx([v1 / var, v2 / var, 0, 0], abs=1e-3)
    assert total == pytest.approx([(v1 + v13) / var, v2 / var, v13 / var, 0], abs=1e-3)
    mc_first, mc_total = pick_freeze_indices(_known, 4, 40_000, seed=1)
    assert mc_first == pytest.approx(first, abs=0.03)
    assert mc_total == pytest.approx(total, abs=0.03)


def test_a_linear_output_gets_a_linear_surrogate_and_a_constant_none():
    u = unit_samples(16, 2, "sobol", 0)
    s = fit_surrogate(u, 1 + 3 * u[:, 0])
    first, total = s.sobol_indices()
    assert first == pytest.approx([1, 0], abs=1e-6) and total == pytest.approx([1, 0], abs=1e-6)
    const = fit_surrogate(u, np.full(16, 2.0))
    assert np.isnan(const.sobol_indices()[0]).all()


def test_roc_area():
    a = np.array([1.0, 2.0, 3.0])
    assert roc_auc(a, a) == pytest.approx(0.5)
    assert roc_auc(a, a + 10) == 1.0 and roc_auc(a + 10, a) == 0.0
    assert roc_auc([1.0, 3.0], [2.0, 4.0]) == pytest.approx(0.75)  # 3 of 4 pairs
    assert np.isnan(roc_auc([], a))


def test_convergence_steps():
    assert convergence_subsets(32) == [8, 12, 16, 24, 32]
    assert convergence_subsets(20) == [8, 12, 16, 20]


def test_task_hashes_are_stable_and_follow_the_draw():
    study = load_study(TINY)
    one = plan_study(study, str(TINY))
    two = plan_study(study, str(TINY))
    assert np.array_equal(one.layout.task_hashes, two.layout.task_hashes)
    assert len(set(one.layout.task_hashes.ravel())) == one.layout.task_hashes.size
    other = plan_study(study, str(TINY), role="validation")
    assert not set(other.layout.task_hashes.ravel()) & set(one.layout.task_hashes.ravel())


def _kneesim(*args, cwd):
    return subprocess.run([KNEESIM, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=900)  # fmt: skip


def _finished_tasks(path: Path) -> int:
    import h5py

    try:
        with h5py.File(path, "r") as f:
            return int((f["status"][()] == 1).sum())
    except (OSError, KeyError):
        return 0


@pytest.mark.slow
def test_sensitivity_diagnose_and_validation_end_to_end(tmp_path):
    """The tiny study through the real commands, killed mid-way and resumed (the finished
    tasks are reused); the file reads with xarray; the validation counts every held-out
    case; a held-out ACL 5 % response is diagnosed as an ACL deficiency."""
    xr = pytest.importorskip("xarray")
    out, val = tmp_path / "s.h5", tmp_path / "v.h5"
    args = ["sensitivity", "--scenario", str(TINY), "-n", "4", "-o", str(out)]
    first = subprocess.Popen([KNEESIM, *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        for _ in range(3000):  # at most 300 s
            if _finished_tasks(out) >= 2 or first.poll() is not None:
                break
            time.sleep(0.1)
    finally:
        first.kill()
        first.wait()
    kept = _finished_tasks(out)
    assert kept >= 2
    r = _kneesim(*args, "--resume", "--plot", str(tmp_path / "bands.png"), cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"{kept} reused" in r.stderr
    assert (tmp_path / "bands.png").stat().st_size > 0
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["relative_amplitude"].dims == ("sample", "condition", "frequency")
        assert ds.sizes["sample"] == 4 and ds.attrs["status"] == "ok"
        assert np.isfinite(ds["relative_amplitude"].values).all()
        assert ds["band"].dims == ("percentile", "condition", "frequency")
    # kneesim plot and kneesim report read the study like any result
    p = _kneesim("plot", str(out), "-o", str(tmp_path / "study.png"), cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "study.png").stat().st_size > 0
    page = tmp_path / "study.html"
    rep = _kneesim("report", str(out), "-o", str(page), cwd=tmp_path)
    assert rep.returncode == 0, rep.stderr
    html = page.read_text(encoding="utf-8")
    assert html.count("data:image/png;base64,") >= 1 and "kneesim-sensitivity" in html
    v = _kneesim("validate-diagnosis", "--scenario", str(TINY), "--results", str(out),
                 "-o", str(val), cwd=tmp_path)
    assert v.returncode == 0, v.stderr
    assert "accuracy" in v.stdout
    with xr.open_dataset(val, engine="h5netcdf") as held:
        assert int(held["confusion"].sum()) == 2 * 2  # held-out knees x conditions
        acl5 = held["relative_amplitude"].sel(condition="ACL 5%").values[0]
        freq = held["frequency"].values
    csv = tmp_path / "measured.csv"
    csv.write_text("frequency_hz,relative_amplitude\n"
                   + "".join(f"{f:g},{a:.6f}\n" for f, a in zip(freq, acl5, strict=True)))
    d = _kneesim("diagnose", str(csv), "--results", str(out), "--noise", "0.02", "-o",
                 str(tmp_path / "d.h5"), "--plot", str(tmp_path / "d.png"), cwd=tmp_path)
    assert d.returncode == 0, d.stderr
    ranked = [ln for ln in d.stdout.splitlines() if ln.strip().startswith("│ 1")]
    assert ranked and "ACL" in ranked[0]
    assert (tmp_path / "d.png").stat().st_size > 0


def test_sensitivity_command_bad_input_is_one_line(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text(TINY.read_text().replace("samples: 8", "samples: 2"))
    r = CliRunner().invoke(app, ["sensitivity", "--scenario", str(bad)])
    assert r.exit_code == 2 and "Traceback" not in r.output
    assert "sensitivity.samples" in r.output
    r = CliRunner().invoke(app, ["sensitivity", "--scenario", str(TINY), "-m", "both",
                                 "-o", str(tmp_path / "x.h5")])
    assert r.exit_code == 2 and "one ligament model" in r.output
    r = CliRunner().invoke(app, ["validate-diagnosis"])
    assert r.exit_code == 2 and "--scenario" in r.output


def test_data_files_are_packaged():
    assert data_path("lenhart2015_uncertainty.yaml").is_file()


def test_shipped_study_resolves():
    """The shipped study validates and plans (24 knees x 5 conditions); nothing runs."""
    path = ROOT / "scenarios" / "diagnosis" / "sensitivity.yaml"
    plan = plan_study(load_study(path), str(path))
    assert len(plan.tasks) == 24 * 5 and not plan.failed_draws
    assert plan.layout.conditions[0] == "intact"


@pytest.mark.slow
def test_dask_executor_gives_the_serial_results(tmp_path):
    """The study on a local Dask cluster; two of its tasks rerun here agree bit for bit."""
    pytest.importorskip("distributed")
    from kneesim.output.sensitivity_results import read_sensitivity
    from kneesim.study.running import ExecutionSettings
    from kneesim.study.sensitivity import run_sample_task, run_study, with_options

    study = with_options(load_study(TINY), str(TINY), samples=4)
    out = tmp_path / "dask.h5"
    summary = run_study(study, str(TINY), out,
                        execution=ExecutionSettings(executor="dask", workers=2))
    assert summary.n_failed == 0 and "Dask" in summary.executor
    data = read_sensitivity(out)
    plan = plan_study(study, str(TINY))
    n_c = len(plan.layout.conditions)
    for task in (plan.tasks[0], plan.tasks[-1]):
        serial = run_sample_task(task)
        s, j = divmod(task.index, n_c)
        assert np.array_equal(serial.relative_amplitude, data.relative_amplitude[s, j])


def test_the_study_output_path_is_relative_to_the_scenario_file():
    from kneesim.study.sensitivity import load_study, study_output_path

    study = load_study(TINY)
    assert study_output_path(study, str(TINY)) == TINY.parent / "results/sensitivity_tiny.h5"
    assert study_output_path(study, str(TINY), "validation") == (
        TINY.parent / "results/sensitivity_tiny_val.h5")
