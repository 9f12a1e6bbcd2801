"""HDF5 result files: units on every dataset, embedded inputs, atomic writes."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from kneesim.output.hdf5 import atomic_h5, write
from kneesim.runner import run_scenario

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("out")
    scenario = tmp / "s.yaml"
    scenario.write_text(
        "ligament_model: viscoelastic\nexcitation: {frequencies_hz: [30]}\n"
        "steady_state: {max_duration_s: 0.4}\n"
        "parameters: {overrides: {contact.tibiofemoral.stiffness_n_per_m2: 1.0e8}}\n"
    )
    return run_scenario(scenario, tmp / "r.h5").output


def test_every_dataset_has_units(result):
    missing = []
    with h5py.File(result) as f:
        f.visititems(lambda name, obj: missing.append(name)
                     if isinstance(obj, h5py.Dataset) and "units" not in obj.attrs else None)
    assert missing == []


def test_inputs_and_provenance_are_embedded(result):
    with h5py.File(result) as f:
        params = yaml.safe_load(f["parameters"][()].decode())
        assert params["contact"]["tibiofemoral"]["stiffness_n_per_m2"] == 1.0e8  # override kept
        scenario = yaml.safe_load(f["scenario"][()].decode())
        assert scenario["excitation"]["frequencies_hz"] == [30.0]
        for key in ("kneesim_version", "git_commit", "numpy_version", "scipy_version"):
            assert f.attrs[key]
        assert f["provenance"].attrs["solver_integrator"] == "dopri5"  # auto, both models
        case = f["cases/case_000"]
        assert case.attrs["solver_n_rhs"] > 0 and case.attrs["solver_wall_time_s"] > 0
        assert case["fibres/force"].shape[1] == 10
        assert case["fibre"].asstr()[0] == "ACLant"  # the fibre coordinate
        assert case["fibres/force"].dims[1][0] == case["fibre"]


def test_history_is_consistent(result):
    with h5py.File(result) as f:
        case = f["cases/case_000"]
        t = case["time"][:]
        assert np.all(np.diff(t) > 0)
        strain = case["fibres/strain"][:]
        length = case["fibres/length"][:]
        slack = length / (1 + strain)
        np.testing.assert_allclose(slack, slack[0] * np.ones_like(slack), rtol=1e-12)


def test_interrupted_write_leaves_no_file(tmp_path):
    target = tmp_path / "x.h5"
    with pytest.raises(RuntimeError), atomic_h5(target) as f:
        write(f, "a", [1.0], "m")
        raise RuntimeError("killed")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_interrupted_append_keeps_the_old_file(tmp_path):
    target = tmp_path / "x.h5"
    with atomic_h5(target) as f:
        write(f, "a", [1.0], "m")
    with pytest.raises(RuntimeError), atomic_h5(target, mode="a") as f:
        write(f, "b", [2.0], "m")
        raise RuntimeError("killed")
    with h5py.File(target) as f:
        assert list(f) == ["a"]
