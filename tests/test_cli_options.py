"""Command-line options: -l/-s pairs, --condition, --set, strict input, --version, help.

Through the real command (typer's runner on the application); nothing here runs a solver.
"""

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from kneesim import __version__
from kneesim.cli import app
from kneesim.cli.study import ligament_strength_pairs
from kneesim.config.inputs import check_yaml_structure, key_lines
from kneesim.config.settings import apply_settings, parse_setting, parse_value
from kneesim.errors import KneesimUserError
from kneesim.study.schema import SweepScenario, paired_conditions, parse_condition

ROOT = Path(__file__).resolve().parent.parent
runner = CliRunner()


def invoke(*args):
    return runner.invoke(app, list(args))


def grid_lines(result) -> str:
    return result.output if result.exit_code else ""


# -- conditions ---------------------------------------------------------------------------

def test_each_ligament_takes_the_strengths_that_follow_it():
    args = "-l ACL -s 0.1,0.05 -l PCL -s 0.5 -s 0 -m elastic".split()
    assert ligament_strength_pairs(args) == [("ACL", ["0.1,0.05"]), ("PCL", ["0.5", "0"])]
    assert ligament_strength_pairs(["--ligament=MCL", "-s0"]) == [("MCL", ["0"])]
    conditions = paired_conditions(ligament_strength_pairs(args))
    assert conditions == [{"ACL": 0.1}, {"ACL": 0.05}, {"PCL": 0.5}, {"PCL": 0.0}]


def test_a_strength_before_any_ligament_or_a_ligament_without_one_is_an_error():
    with pytest.raises(KneesimUserError, match="before any -l"):
        ligament_strength_pairs(["-s", "0.5", "-l", "ACL"])
    with pytest.raises(KneesimUserError, match="-l ACL has no strength"):
        paired_conditions(ligament_strength_pairs(["-l", "ACL", "-l", "PCL", "-s", "0"]))


def test_combined_conditions():
    assert parse_condition("ACL=0.05,MCL=0") == {"ACL": 0.05, "MCL": 0.0}
    assert parse_condition("ACL=5%") == {"ACL": 0.05}
    for bad in ("ACL", "ACL=2", "XYZ=0.5", "ACL=0.1,ACL=0.2", "=0.1"):
        with pytest.raises(KneesimUserError):
            parse_condition(bad)


def test_the_resolved_grid_is_printed(tmp_path):
    out = tmp_path / "grid.h5"
    result = invoke("sweep", "-l", "ACL", "-s", "0.1,0.05", "-l", "PCL", "-s", "0",
                    "-c", "ACL=0.05,MCL=0", "-m", "elastic", "-f", "20", "-o", str(out),
                    "--dry-run")  # fmt: skip
    assert result.exit_code == 0, result.output
    text = result.output
    assert "grid: 5 conditions x 1 models x 1 frequencies = 5 cases" in text
    assert "conditions: intact; ACL 10%; ACL 5%; PCL torn; ACL 5%, MCL torn" in text
    assert not out.exists()  # nothing ran


def test_an_existing_sweep_output_needs_resume_or_force(tmp_path):
    out = tmp_path / "old.h5"
    out.write_bytes(b"")
    result = invoke("sweep", "-l", "ACL", "-s", "0", "-m", "elastic", "-f", "20",
                    "-o", str(out))  # fmt: skip
    assert result.exit_code == 2 and out.read_bytes() == b""
    assert "Traceback" not in result.output


@pytest.mark.parametrize("args, needle", [
    (["-s", "0.1", "-l", "ACL"], "--strength"),
    (["-l", "ACL", "-l", "PCL", "-s", "0"], "-l ACL has no strength"),
    (["-c", "ACL"], "--condition"),
    (["-c", "ACL=0.1", "-c", "ACL=0.1"], "given twice"),
    (["--set", "knee.flexion_deg=10"], "knee.flexion_deg"),
    (["--set", "nonsense"], "--set"),
])  # fmt: skip
def test_bad_grid_options_are_one_line_exit_2(args, needle):
    result = invoke("sweep", *args, "-f", "20")
    assert result.exit_code == 2, result.output
    assert needle in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


# -- --set --------------------------------------------------------------------------------

def test_values_are_read_as_numbers_lists_or_strings():
    assert parse_value("8e7") == 8e7 and parse_value("3") == 3
    assert parse_value("[5, 10]") == [5, 10] and parse_value("true") is True
    assert parse_value("5%") == "5%" and parse_value("ACL") == "ACL"
    assert parse_setting("knee.flexion_deg=80") == ("knee.flexion_deg", 80)
    for bad in ("=1", "knee", "a..b=1", "x=nan", "x=inf"):
        with pytest.raises(KneesimUserError):
            parse_setting(bad)


def test_settings_go_into_the_scenario_or_the_parameter_overrides():
    keys = SweepScenario.model_fields
    raw = {"knee": {"flexion_deg": 90}}
    out = apply_settings(raw, [("knee.flexion_deg", 80),
                               ("contact.tibiofemoral.stiffness_n_per_m2", 8e7),
                               ("parameters.overrides.patella.mass_kg", 0.4)], keys, "f")
    assert out["knee"] == {"flexion_deg": 80} and raw["knee"] == {"flexion_deg": 90}
    assert out["parameters"]["overrides"] == {"contact.tibiofemoral.stiffness_n_per_m2": 8e7,
                                              "patella.mass_kg": 0.4}  # fmt: skip
    with pytest.raises(KneesimUserError, match="not a block"):
        apply_settings({"knee": 5}, [("knee.flexion_deg", 80)], keys, "f")


@given(st.floats(min_value=-1e3, max_value=1e3, allow_nan=False))
@settings(max_examples=40, deadline=None)
def test_a_set_value_is_validated_like_the_file(value):
    """--set knee.flexion_deg=V is accepted exactly when the schema range (30-120) holds."""
    result = invoke("validate", str(ROOT / "scenarios" / "drawer.yaml"),
                    "--set", f"knee.flexion_deg={value!r}")
    assert result.exit_code == (0 if 30 <= value <= 120 else 2), result.output


def test_set_reaches_the_parameter_set():
    drawer = str(ROOT / "scenarios" / "drawer.yaml")
    ok = invoke("validate", drawer, "--set", "contact.tibiofemoral.stiffness_n_per_m2=8e7")
    assert ok.exit_code == 0, ok.output
    for setting, needle in [("contact.tibiofemoral.stiffness_n_per_m2=-1",
                             "contact.tibiofemoral.stiffness_n_per_m2"),
                            ("contact.tibiofemoral.nope=1", "contact.tibiofemoral.nope")]:
        bad = invoke("validate", drawer, "--set", setting)
        assert bad.exit_code == 2 and needle in bad.output


# -- strict input -------------------------------------------------------------------------

def test_duplicate_keys_are_an_error_with_both_lines():
    with pytest.raises(KneesimUserError, match=r"duplicate key 'knee' at line 3 \(first at "
                                               r"line 1\)"):
        check_yaml_structure("knee: {flexion_deg: 80}\nsolver: {}\nknee: {}\n", "f.yaml")
    with pytest.raises(KneesimUserError, match="duplicate key 'ACL' at line 3"):
        check_yaml_structure("deficiencies:\n  ACL: 0.1\n  ACL: 0\n", "f.yaml")
    check_yaml_structure("a: {x: 1}\nb: {x: 1}\nc: [{x: 1}, {x: 2}]\n", "f.yaml")  # no error


def test_key_lines():
    lines = key_lines("a:\n  b: 1\n  c:\n    - 5\n    - 6\n")
    assert lines[("a",)] == 1 and lines[("a", "b")] == 2 and lines[("a", "c", 1)] == 5


def test_validate_reports_every_error_with_its_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("exercise: drawer\nexcitation: {frequencies_hz: [5]}\n"
                   "knee: {flexion_deg: 500}\nsolver:\n  method: nope\n  rtol: 5\n")
    result = invoke("validate", str(bad))
    assert result.exit_code == 2
    found = re.findall(r"line (\d+): ([\w.]+):", result.output)
    assert found == [("2", "excitation"), ("3", "knee.flexion_deg"), ("5", "solver.method"),
                     ("6", "solver.rtol")]  # fmt: skip
    assert "4 errors" in result.output
    bad.write_text("exercise: drawer\nknee: {flexion_deg: 500}\n")
    one = invoke("validate", str(bad)).output.strip().splitlines()
    assert len(one) == 1 and "line 2: knee.flexion_deg" in one[0]


def test_a_block_of_another_exercise_is_refused_by_run(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("exercise: drawer\nexcitation: {frequencies_hz: [5]}\n")
    result = invoke("run", str(bad))
    assert result.exit_code == 2 and "belongs to exercise: nervous_leg" in result.output


# -- version and help ---------------------------------------------------------------------

def test_version():
    result = invoke("--version")
    assert result.exit_code == 0 and result.output.strip() == f"kneesim {__version__}"


@pytest.mark.parametrize("command", ["run", "validate", "schema", "plot", "parameter-sets",
                                     "check", "fit-viscoelastic", "sweep", "modes", "compare"])
def test_every_command_has_examples_and_no_type_placeholders(command):
    result = invoke(command, "--help")
    assert result.exit_code == 0
    assert "Example" in result.output and f"kneesim {command}" in result.output
    assert "<bool>" not in result.output and "<list" not in result.output
