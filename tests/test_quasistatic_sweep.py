"""Sweeps of the quasi-static exercises (passive flexion, laxity) on the case-by-case engine:
the same numbers as single runs, the common-grid layout, resume, failures, plot, compare."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises import laxity
from kneesim.exercises.laxity import LaxityBlock, run_laxity
from kneesim.exercises.passive_flexion import PassiveFlexionBlock, run_passive_flexion
from kneesim.model.knee import resolve_strengths
from kneesim.output.quasistatic_sweep_results import (
    CASE_SWEEP_FORMAT,
    LAXITY_SWEEP_GROUP,
    PASSIVE_FLEXION_SWEEP_GROUP,
)
from kneesim.runner import plot_result
from kneesim.study.compare import compare_files
from kneesim.study.schema import load_sweep_scenario, with_overrides
from kneesim.study.sweep import ExecutionSettings, run_sweep, sweep_shape

ROOT = Path(__file__).resolve().parent.parent
KNEESIM = [str(Path(sys.executable).parent / "kneesim")]
#: A run scenario of the Lachman test with 3 force steps (the shipped one has 14).
LAXITY_RUN = """\
exercise: laxity
ligament_model: elastic
laxity: {flexion_deg: 25, force_n: 134, steps: 3}
"""
#: A sweep file of passive flexion 0-30 deg in 15 deg steps; models left at "both".
PASSIVE_FLEXION_SWEEP = """\
exercise: passive_flexion
passive_flexion: {start_deg: 0, stop_deg: 30, step_deg: 15}
output: {path: {output}}
sweep:
  conditions: [{deficiencies: {PCL: 0}}]
  execution: {workers: 1}
"""


def kneesim(*args):
    return subprocess.run([*KNEESIM, *args], capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def lachman(tmp_path_factory):
    """``kneesim sweep --scenario lachman.yaml -l ACL -s 0,0.5`` through the command line."""
    tmp = tmp_path_factory.mktemp("laxity_sweep")
    scenario = tmp / "lachman.yaml"
    scenario.write_text(LAXITY_RUN)
    out = tmp / "lachman_sweep.h5"
    proc = kneesim("sweep", "--scenario", str(scenario), "-l", "ACL", "-s", "0,0.5",
                   "--workers", "1", "-o", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return scenario, out, proc


@pytest.fixture(scope="module")
def flexion_sweep(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("passive_flexion_sweep")
    scenario = tmp / "passive_flexion_sweep.yaml"
    out = tmp / "passive_flexion_sweep.h5"
    scenario.write_text(PASSIVE_FLEXION_SWEEP.replace("{output}", str(out)))
    proc = kneesim("sweep", "--scenario", str(scenario))
    assert proc.returncode == 0, proc.stderr
    return scenario, out, proc


def _units_everywhere(f: h5py.File) -> list[str]:
    missing = []
    f.visititems(lambda name, obj: missing.append(name) if isinstance(obj, h5py.Dataset)
                 and "units" not in obj.attrs else None)  # fmt: skip
    return missing


def test_laxity_sweep_equals_single_runs_per_condition(lachman, knee):
    _, out, proc = lachman
    assert "ACL torn" in proc.stdout and "ACL 50%" in proc.stdout
    with h5py.File(out) as f:
        assert f.attrs["format"] == CASE_SWEEP_FORMAT and f.attrs["status"] == "ok"
        assert not _units_everywhere(f)
        g = f[LAXITY_SWEEP_GROUP]
        labels = list(g["condition"].asstr()[:])
        assert labels == ["intact", "ACL torn", "ACL 50%"]
        assert list(g["model"].asstr()[:]) == ["elastic"]
        for c, deficiencies in enumerate(({}, {"ACL": 0.0}, {"ACL": 0.5})):
            single = run_laxity(knee, resolve_strengths(deficiencies), LaxityBlock(steps=3))
            np.testing.assert_array_equal(g["force"][:], single.force_n)
            np.testing.assert_array_equal(g["translation"][c], single.translation_m)
            np.testing.assert_array_equal(g["fibre_force"][c], single.fibre_force_n)
            case = g[f"cases/case_{c:04d}"]  # the single-run layout
            np.testing.assert_array_equal(case["translation"][:], single.translation_m)
            assert g["runs/final_translation"][c] == single.final_translation_m
        translation = g["translation"][:, -1]
        assert translation[1] > translation[2] > translation[0] > 0  # torn > 50 % > intact


def test_xarray_reads_named_dimensions(lachman, flexion_sweep):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    with xr.open_dataset(lachman[1], group=LAXITY_SWEEP_GROUP, engine="h5netcdf") as ds:
        assert ds["translation"].dims == ("condition", "force")
        assert ds["fibre_force"].dims == ("condition", "force", "fibre")
        assert ds["translation"].attrs["units"] == "m"
        assert list(ds["force"].values) == pytest.approx([0, 134 / 3, 268 / 3, 134])
        assert ds["translation"].sel(condition="ACL torn", force=134.0) > 0.005
    with xr.open_dataset(flexion_sweep[1], group=PASSIVE_FLEXION_SWEEP_GROUP,
                         engine="h5netcdf") as ds:  # fmt: skip
        assert ds["fibre_force"].dims == ("condition", "flexion", "fibre")
        assert ds["contact_point_on_tibia"].dims == ("condition", "flexion", "component")
        assert ds["flexion"].attrs["units"] == "rad"
        np.testing.assert_allclose(np.degrees(ds["flexion"].values), [0, 15, 30])
        assert ds["fibre_strain"].sel(condition="PCL torn", fibre="ACLant").size == 3


def test_passive_flexion_sweep_equals_single_runs(flexion_sweep, knee):
    _, out, proc = flexion_sweep
    assert "PCL torn" in proc.stdout
    block = PassiveFlexionBlock(start_deg=0, stop_deg=30, step_deg=15)
    with h5py.File(out) as f:
        assert not _units_everywhere(f)
        g = f[PASSIVE_FLEXION_SWEEP_GROUP]
        # quasi-static: the elastic law only, although the sweep asked for both models
        assert list(g["model"].asstr()[:]) == ["elastic"] and len(g["runs/case_id"]) == 2
        for c, deficiencies in enumerate(({}, {"PCL": 0.0})):
            single = run_passive_flexion(knee, resolve_strengths(deficiencies), block)
            np.testing.assert_array_equal(g["fibre_force"][c], single.fibre_force_n)
            np.testing.assert_array_equal(g["fibre_strain"][c], single.fibre_strain)
            np.testing.assert_array_equal(g["contact_point_on_tibia"][c],
                                          single.contact_point_on_tibia_m)  # fmt: skip
        assert np.all(g["fibre_force"][1, :, 2:4] == 0.0)  # PCL torn carries nothing


def test_plot_draws_one_curve_per_condition(lachman, flexion_sweep, tmp_path):
    # plot_result is what `kneesim plot` runs (tests/test_extension_sweep.py runs the CLI)
    assert [p.name for p in plot_result(lachman[1], tmp_path / "lax.png")] == ["lax_laxity.png"]
    written = plot_result(flexion_sweep[1], tmp_path / "pf.png")
    assert sorted(p.name for p in written) == [
        "pf_contact.png", "pf_fibre_force.png", "pf_fibre_strain.png"]
    assert all(p.stat().st_size > 0 for p in written)


def test_compare_finds_a_changed_value_and_refuses_nothing(lachman, tmp_path):
    _, out, _ = lachman
    same = compare_files(out, out)
    assert same.equal and same.n_compared == 3 + 3 * 4 * (2 + 3 * 10 + 3 * 2)  # statuses, values
    changed = tmp_path / "changed.h5"
    changed.write_bytes(out.read_bytes())
    with h5py.File(changed, "a") as f:
        f[f"{LAXITY_SWEEP_GROUP}/translation"][2, 3] *= 1.0 + 1e-4
    proc = kneesim("compare", str(changed), str(out), "--rtol", "1e-6")
    assert proc.returncode == 1
    assert "translation" in proc.stdout and "ACL 50%" in proc.stdout
    assert "1 beyond tolerance" in proc.stdout
    assert compare_files(changed, out, rtol=1e-3).equal  # within a looser tolerance
    empty = tmp_path / "empty.h5"
    empty.write_bytes(out.read_bytes())
    with h5py.File(empty, "a") as f:  # as if no case had finished
        del f[f"{LAXITY_SWEEP_GROUP}/force"]
    with pytest.raises(KneesimUserError, match="no finished case to compare"):
        compare_files(empty, out)


def test_resume_copies_finished_cases_and_runs_the_rest(lachman, tmp_path):
    scenario, out, _ = lachman
    earlier = tmp_path / "earlier.h5"
    earlier.write_bytes(out.read_bytes())
    with h5py.File(earlier, "a") as f:
        del f[f"{LAXITY_SWEEP_GROUP}/cases/case_0002"]
        f[f"{LAXITY_SWEEP_GROUP}/runs/status"][2] = "pending"
    sc, _ = load_sweep_scenario(scenario)
    sc = with_overrides(sc, str(scenario), ligaments=["ACL"], strengths=["0,0.5"])
    summary = run_sweep(sc, scenario, earlier, execution=ExecutionSettings(workers=1),
                        resume=True)  # fmt: skip
    assert summary.n_reused == 2 and not summary.failed
    with h5py.File(earlier) as f, h5py.File(out) as ref:
        g, r = f[LAXITY_SWEEP_GROUP], ref[LAXITY_SWEEP_GROUP]
        assert list(g["runs/reused"][:]) == [1, 1, 0]
        assert list(g["runs/hash"].asstr()[:]) == list(r["runs/hash"].asstr()[:])
        for name in ("translation", "fibre_force", "contact_point_on_tibia"):
            np.testing.assert_array_equal(g[name][:], r[name][:])


def test_a_failed_case_is_kept_apart(tmp_path, monkeypatch):
    real = laxity.run_laxity

    def fails_without_acl(knee, strengths, block):
        if strengths[0] == 0.0:
            raise SolverFailure("no equilibrium (test)")
        return real(knee, strengths, block)

    monkeypatch.setattr(laxity, "run_laxity", fails_without_acl)
    scenario = tmp_path / "lachman.yaml"
    scenario.write_text(LAXITY_RUN)
    sc, _ = load_sweep_scenario(scenario)
    sc = with_overrides(sc, str(scenario), ligaments=["ACL"], strengths=["0"])
    summary = run_sweep(sc, scenario, tmp_path / "s.h5", execution=ExecutionSettings(workers=1))
    assert summary.n_failed == 1 and "no equilibrium (test)" in summary.failures[0]["message"]
    assert summary.table.rows[1][:3] == ("ACL torn", "failed", "-")
    with h5py.File(summary.output) as f:
        g = f[LAXITY_SWEEP_GROUP]
        assert f.attrs["status"] == "failed"
        assert list(g["runs/status"].asstr()[:]) == ["ok", "failed"]
        assert np.all(np.isfinite(g["translation"][0])) and np.all(np.isnan(g["translation"][1]))


def test_a_viscoelastic_only_grid_is_a_user_error():
    sc, _ = load_sweep_scenario(ROOT / "scenarios/posterior_drawer.yaml")
    source = str(ROOT / "scenarios/posterior_drawer.yaml")
    assert sweep_shape(with_overrides(sc, source, models="both"), source)[1] == 1
    with pytest.raises(KneesimUserError, match="elastic ligament law only"):
        sweep_shape(with_overrides(sc, source, models="viscoelastic"), source)


def test_dask_matches_the_serial_sweep(lachman, tmp_path):
    pytest.importorskip("distributed")
    scenario, serial, _ = lachman
    sc, _ = load_sweep_scenario(scenario)
    sc = with_overrides(sc, str(scenario), ligaments=["ACL"], strengths=["0,0.5"])
    for name, execution in (("dask", ExecutionSettings(executor="dask", workers=1)),):
        out = tmp_path / f"{name}.h5"
        summary = run_sweep(sc, scenario, out, execution=execution)
        assert not summary.failed, name
        with h5py.File(out) as f, h5py.File(serial) as ref:
            g, r = f[LAXITY_SWEEP_GROUP], ref[LAXITY_SWEEP_GROUP]
            assert all(w and not w.endswith(f":{os.getpid()}")
                       for w in g["runs/worker"].asstr()[:]), name  # in worker processes
            for series in ("translation", "fibre_force", "contact_force"):
                np.testing.assert_array_equal(g[series][:], r[series][:], err_msg=name)
