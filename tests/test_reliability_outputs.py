"""Outputs are never written over files kneesim did not write, nor over inputs of the run;
errors never quote file contents and print user text literally; ``compare`` cannot pass
by accident (tolerances, files that compare nothing, every exercise compared)."""

from __future__ import annotations

import os
from pathlib import Path

import h5py
import pytest
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.errors import MAX_MESSAGE_CHARS

SECRET = "root:SECRET-LINE:0:0:root:/root:/bin/bash"
STATIC = "exercise: static_equilibrium\nknee: {flexion_deg: %s}\noutput: {path: %s}\n"


def invoke(*args: str):
    result = CliRunner().invoke(app, list(args))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result


def assert_user_error(result, *needles: str) -> str:
    """Exit code 2 and one error line of bounded length holding every needle."""
    assert result.exit_code == 2, result.output
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ")
    assert len(lines[0]) <= MAX_MESSAGE_CHARS + len("error: ")
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.fixture()
def secret_file(tmp_path: Path) -> Path:
    path = tmp_path / "passwd"
    path.write_text(SECRET + "\nother:x:1:1::/:/bin/sh\n")
    return path


@pytest.fixture(scope="module")
def static_results(tmp_path_factory):
    """Two static-equilibrium results, at 90 and 80 degrees of flexion."""
    tmp = tmp_path_factory.mktemp("static")
    out = {}
    for flexion in (90, 80):
        scenario = tmp / f"static{flexion}.yaml"
        scenario.write_text(STATIC % (flexion, tmp / f"static{flexion}.h5"))
        result = invoke("run", str(scenario))
        assert result.exit_code == 0, result.output
        out[flexion] = tmp / f"static{flexion}.h5"
    return tmp, out


def test_run_refuses_to_write_over_its_own_scenario(tmp_path):
    scenario = tmp_path / "s.yaml"
    text = STATIC % (90, tmp_path / "out.h5")
    scenario.write_text(text)
    assert_user_error(invoke("run", str(scenario), "-o", str(scenario)), "input of this run")
    assert scenario.read_text() == text


def test_run_refuses_to_write_over_the_parameter_file(tmp_path):
    from kneesim.parameters import DEFAULT_SET_NAME, data_path, parameter_set_path

    params = tmp_path / "knee.yaml"
    params.write_text(parameter_set_path(DEFAULT_SET_NAME).read_text())
    (tmp_path / "bone_profiles.yaml").write_text(data_path("bone_profiles.yaml").read_text())
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (90, params) + "parameters: {file: knee.yaml}\n")
    before = params.read_bytes()
    assert_user_error(invoke("run", str(scenario)), "input of this run", "output.path")
    assert params.read_bytes() == before


@pytest.mark.parametrize("content", [b"my notes\n", b"\x89HDF\r\n\x1a\nnot really"])
def test_run_never_replaces_a_foreign_file(tmp_path, content):
    target = tmp_path / "notes.h5"
    target.write_bytes(content)
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (90, tmp_path / "x.h5"))
    assert_user_error(invoke("run", str(scenario), "-o", str(target)), "not a kneesim result")
    assert target.read_bytes() == content


def test_run_output_that_is_a_directory(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (90, tmp_path / "x.h5"))
    assert_user_error(invoke("run", str(scenario), "-o", str(tmp_path)), "is a directory")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_run_output_in_a_read_only_folder(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (90, tmp_path / "x.h5"))
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert_user_error(invoke("run", str(scenario), "-o", str(locked / "r.h5")),
                          "not writable")  # fmt: skip
    finally:
        locked.chmod(0o700)


def test_other_kind_of_result_needs_force(static_results, tmp_path):
    """A nervous-leg result is not replaced by a static one unless --force."""
    tmp, results = static_results
    target = tmp_path / "nervous.h5"
    with h5py.File(target, "w") as f:
        f.attrs["format"] = "kneesim-result"
        f.attrs["exercise"] = "nervous_leg"
    scenario = tmp / "static90.yaml"
    assert_user_error(invoke("run", str(scenario), "-o", str(target)), "--force")
    with h5py.File(target) as f:
        assert f.attrs["exercise"] == "nervous_leg"
    assert invoke("run", str(scenario), "-o", str(target), "--force").exit_code == 0
    with h5py.File(target) as f:
        assert f.attrs["exercise"] == "static_equilibrium"


def test_same_kind_is_replaced_only_with_force(static_results):
    tmp, results = static_results
    assert_user_error(invoke("run", str(tmp / "static90.yaml")), "--force")
    result = invoke("run", str(tmp / "static90.yaml"), "--force")
    assert result.exit_code == 0, result.output


def test_sweep_refuses_a_foreign_output(tmp_path):
    target = tmp_path / "data.csv"
    target.write_text("a,b\n1,2\n")
    result = invoke("sweep", "-l", "ACL", "-s", "0.5", "-f", "20", "-m", "elastic",
                    "--no-reference", "-j", "1", "-o", str(target))  # fmt: skip
    assert_user_error(result, "not a kneesim result")
    assert target.read_text() == "a,b\n1,2\n"


def test_sweep_refuses_its_own_scenario(tmp_path):
    scenario = tmp_path / "sweep.yaml"
    text = "exercise: nervous_leg\nexcitation: {frequencies_hz: [20]}\nsweep: {models: elastic}\n"
    scenario.write_text(text)
    result = invoke("sweep", "--scenario", str(scenario), "-o", str(scenario), "-j", "1")
    assert_user_error(result, "input of this run")
    assert scenario.read_text() == text


def test_plot_never_replaces_a_non_png(static_results, tmp_path):
    _, results = static_results
    target = tmp_path / "report.png"
    target.write_text("not an image")
    assert_user_error(invoke("plot", str(results[90]), "-o", str(target)), "not a PNG")
    assert target.read_text() == "not an image"
    assert_user_error(invoke("plot", str(results[90]), "-o", str(results[90])),
                      "input of this run")  # fmt: skip


def test_split_output_never_replaces_its_input(tmp_path):
    curves = tmp_path / "curves.csv"
    curves.write_text("strain_rate_per_s,strain,force_or_stress\n")
    result = invoke("fit-viscoelastic", str(curves), "--split", "ACL", "--fibre-forces",
                    str(tmp_path / "r.h5"), "-o", str(curves))  # fmt: skip
    assert_user_error(result, "input of this run")


# ----------------------------------------------------------------- no file contents quoted


def test_quadriceps_csv_contents_are_never_quoted(tmp_path, secret_file):
    scenario = tmp_path / "ext.yaml"
    scenario.write_text(f"exercise: knee_extension\nknee_extension: {{quadriceps_csv: "
                        f"{secret_file}}}\n")  # fmt: skip
    line = assert_user_error(invoke("validate", str(scenario)), "knee_extension.quadriceps_csv")
    assert "SECRET" not in line and "bin/bash" not in line


def test_force_table_override_contents_are_never_quoted(tmp_path, secret_file):
    scenario = tmp_path / "ext.yaml"
    scenario.write_text("exercise: knee_extension\nparameters:\n  overrides:\n"
                        f"    quadriceps.force_table: {secret_file}\n")  # fmt: skip
    line = assert_user_error(invoke("validate", str(scenario)))
    assert "SECRET" not in line and "bin/bash" not in line


def test_fit_viscoelastic_contents_are_never_quoted(secret_file):
    line = assert_user_error(invoke("fit-viscoelastic", str(secret_file)), "missing column")
    assert "SECRET" not in line and "bin/bash" not in line


@pytest.mark.parametrize("special", ["/dev/zero", "directory"])
def test_non_regular_files_are_refused_before_reading(tmp_path, special):
    path = tmp_path if special == "directory" else Path(special)
    if not path.exists():
        pytest.skip(f"{special} does not exist here")
    kind = "directory" if special == "directory" else "device"
    assert_user_error(invoke("validate", str(path)), kind)
    assert_user_error(invoke("fit-viscoelastic", str(path)), kind)
    scenario = tmp_path / "ext.yaml"
    scenario.write_text(f"exercise: knee_extension\nknee_extension: {{quadriceps_csv: {path}}}\n")
    assert_user_error(invoke("validate", str(scenario)), kind, "knee_extension.quadriceps_csv")


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    assert_user_error(invoke("validate", str(fifo)), "fifo")


# ------------------------------------------------------------------ literal, short messages


def test_markup_in_user_text_prints_literally(tmp_path):
    (tmp_path / "odd[").mkdir()
    scenario = tmp_path / "odd[" / "x][bold].yaml"  # the path holds "[/x][bold]"
    scenario.write_text("exercise: nervous_leg\n'[/x]': 1\n")
    line = assert_user_error(invoke("validate", str(scenario)), "[/x]", "unknown key")
    assert "odd[/x][bold].yaml" in line


def test_long_values_are_cut(tmp_path):
    scenario = tmp_path / "long.yaml"
    scenario.write_text("exercise: nervous_leg\nknee: {flexion_deg: '"
                        + "9" * 200_000 + "'}\n")  # fmt: skip
    line = assert_user_error(invoke("validate", str(scenario)), "knee.flexion_deg")
    assert "..." in line


# ------------------------------------------------------------------------------- compare


@pytest.mark.parametrize(("option", "value"), [("--rtol", "nan"), ("--rtol", "inf"),
                                               ("--rtol", "-1"), ("--atol", "nan"),
                                               ("--atol", "-inf")])  # fmt: skip
def test_compare_tolerances_must_be_finite_and_non_negative(static_results, option, value):
    _, results = static_results
    result = invoke("compare", str(results[90]), str(results[80]), option, value)
    assert_user_error(result, option, "finite")


def test_compare_static_results_compares_the_equilibrium(static_results):
    _, results = static_results
    different = invoke("compare", str(results[90]), str(results[80]))
    assert different.exit_code == 1, different.output
    counts = different.output.strip().splitlines()[-1].split()
    assert int(counts[0]) >= 24 and int(counts[3]) >= 1  # "N values compared, M beyond"
    same = invoke("compare", str(results[90]), str(results[90]))
    assert same.exit_code == 0, same.output
    n = int(same.output.strip().splitlines()[-1].split()[0])
    assert n > 20  # flexion, poses, reactions, contact and ten fibre forces


def test_compare_of_files_that_hold_nothing_comparable(tmp_path):
    for name in ("a.h5", "b.h5"):
        with h5py.File(tmp_path / name, "w") as f:
            f.attrs["format"] = "kneesim-extension-sweep"
            f.attrs["status"] = "ok"
            g = f.create_group("extension_sweep")
            g.create_dataset("condition", data=[b"intact"])
            g.create_dataset("model", data=[b"elastic"])
            g.create_dataset("fibre", data=[b"ACLant"])
            g.create_dataset("strength", data=[[1.0]])
            runs = g.create_group("runs")
            for col in ("case_id", "hash", "status", "message"):
                runs.create_dataset(col, shape=(0,), dtype=h5py.string_dtype())
            for col in ("condition_index", "model_index", "reached_full_extension", "t_end"):
                runs.create_dataset(col, shape=(0,), dtype=float)
            g.create_group("cases")
    result = invoke("compare", str(tmp_path / "a.h5"), str(tmp_path / "b.h5"))
    assert_user_error(result, "neither file holds a compared value")


@pytest.mark.parametrize("damage", ["missing", "huge", "foreign", "text"])
def test_compare_and_plot_of_damaged_files(static_results, tmp_path, damage):
    _, results = static_results
    bad = tmp_path / "bad.h5"
    if damage == "text":
        bad.write_text("hello")
    else:
        with h5py.File(bad, "w") as f:
            f.attrs["format"] = "other-tool" if damage == "foreign" else "kneesim-result"
            if damage == "huge":
                f.create_dataset("scenario", shape=(10**6, 10**5), dtype=float, chunks=(1, 10))
    for args in (("compare", str(bad), str(results[90])), ("plot", str(bad))):
        assert_user_error(invoke(*args), str(bad.name))


def test_compare_drawer_results_compares_the_forces(tmp_path):
    scenario = tmp_path / "drawer.yaml"
    scenario.write_text("exercise: drawer\nligament_model: elastic\n"
                        "drawer: {max_displacement_mm: 4, step_mm: 2}\n"
                        f"output: {{path: {tmp_path / 'd.h5'}}}\n")  # fmt: skip
    assert invoke("run", str(scenario)).exit_code == 0
    copy = tmp_path / "copy.h5"
    copy.write_bytes((tmp_path / "d.h5").read_bytes())
    same = invoke("compare", str(tmp_path / "d.h5"), str(copy))
    assert same.exit_code == 0, same.output
    assert int(same.output.strip().splitlines()[-1].split()[0]) >= 5 * (10 + 4)
    with h5py.File(copy, "a") as f:
        f["drawer/drawer_force"][2] += 1.0
    assert invoke("compare", str(tmp_path / "d.h5"), str(copy)).exit_code == 1


def test_output_name_too_long(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(STATIC % (90, tmp_path / "x.h5"))
    target = tmp_path / ("x" * 300 + ".h5")
    assert_user_error(invoke("run", str(scenario), "-o", str(target)), "too long")
    assert_user_error(invoke("validate", str(target)), "too long")


def test_parameter_file_name_too_long(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(f"exercise: static_equilibrium\nparameters: {{file: {'x' * 300}.yaml}}\n")
    assert_user_error(invoke("validate", str(scenario)), "parameters.file", "too long")
