"""The Python API and the declared layouts: every kind of kneesim file opens in xarray with
named dimensions, coordinates, one parseable unit per variable, and no warning.

Warnings are errors (pyproject), so a ``phony_dim`` warning of h5netcdf fails these tests.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr

import kneesim
from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import write

#: Units as UDUNITS / pint read them: products of SI symbols with optional powers
#: (``m``, ``N m``, ``m^2``, ``1/s``, ``rad/s``, ``1``); never a list of units.
UNIT = re.compile(r"^(1|(1/)?[A-Za-z]+(\^-?\d+)?( [A-Za-z]+(\^-?\d+)?)*(/[A-Za-z]+(\^\d+)?)?)$")

NERVOUS_LEG = {"exercise": "nervous_leg", "ligament_model": "viscoelastic",
               "excitation": {"frequencies_hz": [30.0, 35.0]},
               "steady_state": {"max_duration_s": 0.3}}  # fmt: skip
DRAWER = {"exercise": "drawer", "drawer": {"max_displacement_mm": 4, "step_mm": 2}}
PASSIVE = {"exercise": "passive_flexion",
           "passive_flexion": {"start_deg": 0, "stop_deg": 30, "step_deg": 15}}
LAXITY = {"exercise": "laxity", "ligament_model": "elastic",
          "laxity": {"flexion_deg": 25, "force_n": 134, "steps": 3}}
STATIC = {"exercise": "static_equilibrium", "knee": {"flexion_deg": 90}}


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("api")
    out = {}
    for name, scenario in (("nervous_leg", NERVOUS_LEG), ("drawer", DRAWER),
                           ("passive_flexion", PASSIVE), ("laxity", LAXITY),
                           ("static_equilibrium", STATIC)):  # fmt: skip
        out[name] = tmp / f"{name}.h5"
        kneesim.run({**scenario, "output": {"path": str(out[name]), "save_histories": True}}
                    if name == "nervous_leg" else scenario, output=out[name])  # fmt: skip
    out["sweep"] = tmp / "sweep.h5"
    kneesim.sweep({"excitation": {"frequencies_hz": [30.0]},
                   "steady_state": {"max_duration_s": 0.3}, "output": {"save_histories": True},
                   "sweep": {"conditions": [{"deficiencies": {"ACL": 0.05}}],
                             "models": ["viscoelastic"], "execution": {"workers": 1}}},
                  output=out["sweep"])  # fmt: skip
    out["history"] = next((tmp / "sweep.histories").glob("*.h5"))
    out["case_sweep"] = tmp / "passive_sweep.h5"
    kneesim.sweep({**PASSIVE, "sweep": {"conditions": [{"deficiencies": {"PCL": 0}}],
                                        "execution": {"workers": 1}}},
                  output=out["case_sweep"])  # fmt: skip
    return out


def _groups(path: Path) -> list[str]:
    names = ["/"]
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: names.append(name)
                     if isinstance(obj, h5py.Group) else None)  # fmt: skip
    return names


KINDS = ("nervous_leg", "drawer", "passive_flexion", "laxity", "static_equilibrium", "sweep",
         "history", "case_sweep")  # fmt: skip


@pytest.mark.slow  # the module's files: about a minute on a shared machine
@pytest.mark.parametrize("kind", KINDS)
def test_every_group_opens_without_phony_dimensions_or_warnings(files, kind):
    path = files[kind]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for group in _groups(path):
            with xr.open_dataset(path, group=group, engine="h5netcdf") as ds:
                phony = [d for d in ds.dims if str(d).startswith("phony_dim")]
                assert phony == [], f"{kind} {group}: {phony}"
                for name, var in ds.variables.items():
                    units = var.attrs.get("units")
                    assert units is not None, f"{kind} {group}/{name} has no units"
                    assert UNIT.match(units), f"{kind} {group}/{name}: units {units!r}"
                    if var.ndim:
                        assert var.attrs.get("long_name"), f"{kind} {group}/{name}"


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_every_file_states_its_conventions_and_flags_are_int8(files, kind):
    with h5py.File(files[kind], "r") as f:
        assert f.attrs["Conventions"] == "CF-1.10"
        flags = []
        f.visititems(lambda name, obj: flags.append(obj) if isinstance(obj, h5py.Dataset)
                     and "flag_values" in obj.attrs else None)  # fmt: skip
        for ds in flags:
            assert ds.dtype == np.int8, ds.name
            assert list(ds.attrs["flag_values"]) == [0, 1] or ds.name.endswith("status")


@pytest.mark.slow
def test_open_result_gives_a_tree_with_coordinates(files):
    tree = kneesim.open_result(files["nervous_leg"])
    assert tree.attrs["exercise"] == "nervous_leg"
    case = tree["cases/case_000"]
    assert case.ds["time"].attrs["units"] == "s"
    fibres = tree["cases/case_000/fibres"].ds
    force = fibres["force"]
    assert force.dims == ("time", "fibre")
    assert str(force["fibre"].values[0]) == "ACLant"
    assert float(force.sel(fibre="ACLant").max()) >= 0.0
    pose = tree["cases/case_000/pose"].ds
    assert pose["femur_position"].attrs["units"] == "m"
    assert pose["femur_angle"].attrs["units"] == "rad"
    assert list(pose["component"].values) == ["x", "y"]
    fr = tree["frequency_response"].ds
    np.testing.assert_array_equal(fr["frequency"].values, [30.0, 35.0])
    assert fr["steady_state_reached"].dtype == np.int8


@pytest.mark.slow
def test_resonance_and_grid_select_by_condition(files):
    tree = kneesim.open_result(files["sweep"])
    assert tree.ds["relative_amplitude"].dims == ("condition", "model", "frequency")
    conditions = [str(c) for c in tree.ds["condition"].values]
    res = tree["analysis/resonance"].ds
    for condition in conditions:
        peaks = res.sel(condition=condition)
        assert peaks["peak_frequency"].dims == ("model",)
        assert peaks["peaks_frequency"].dims == ("model", "peak")
    assert tree["runs"].ds["peak_fibre_force"].dims == ("case", "fibre")


@pytest.mark.slow
def test_sweep_history_has_the_single_run_names(files):
    with xr.open_dataset(files["history"], group="pose", engine="h5netcdf") as ds:
        assert ds["femur_position"].dims == ("time", "component")


def test_open_result_refuses_other_files(tmp_path):
    with pytest.raises(KneesimUserError, match="not found"):
        kneesim.open_result(tmp_path / "missing.h5")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = 1.0
    with pytest.raises(KneesimUserError, match="not a kneesim result"):
        kneesim.open_result(other)


def test_run_rejects_a_bad_scenario_mapping_with_a_user_error(tmp_path):
    with pytest.raises(KneesimUserError, match="^scenario mapping: exercise"):
        kneesim.run({"exercise": "no_such_exercise"}, output=tmp_path / "x.h5")
    assert list(tmp_path.iterdir()) == []


def test_run_never_replaces_a_file_that_is_not_a_kneesim_result(tmp_path):
    notes = tmp_path / "notes.h5"
    notes.write_text("my notes")
    with pytest.raises(KneesimUserError, match="not a kneesim result"):
        kneesim.run(STATIC, output=notes)
    assert notes.read_text() == "my notes"


def test_mixed_units_are_refused_at_write(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f, pytest.raises(ValueError, match="one unit"):
        write(f, "pose", np.zeros(3), "m, m, rad")


def test_booleans_are_written_as_flags(tmp_path):
    with h5py.File(tmp_path / "x.h5", "w") as f:
        ds = write(f, "ok", np.array([True, False]), "1", "a flag")
        assert ds.dtype == np.int8 and ds.attrs["flag_meanings"] == "false true"


def test_the_layout_document_holds_every_declared_layout():
    from kneesim.output.layout import layout_table
    from kneesim.output.layout_docs import documented_layouts

    text = (Path(__file__).resolve().parent.parent / "docs" / "hdf5-layout.md").read_text()
    for heading, fields in documented_layouts().items():
        assert f"### `{heading}`\n\n{layout_table(fields)}\n" in text, (
            f"docs/hdf5-layout.md: regenerate {heading} with "
            "`python -m kneesim.output.layout_docs`")
