"""Scenario and parameter-set validation: every mistake names the file and the key."""

import json
from pathlib import Path

import pytest

from kneesim.errors import KneesimUserError
from kneesim.exercises.registry import Scenario, load_scenario
from kneesim.model.knee import resolve_strengths
from kneesim.parameters import load_parameter_set

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"


def write(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    ("text", "key", "fragment"),
    [
        ("excitaton: {}\n", "excitaton", "unknown key"),
        ("deficiencies: {ACL: 1.5}\n", "deficiencies.ACL", "less than or equal to 1"),
        ("deficiencies: {ACL: 'five'}\n", "deficiencies.ACL", "percentage"),
        ("deficiencies: {ACX: 0.5}\n", "(top level)", "unknown ligament"),
        ("excitation: {frequencies_hz: -5}\n", "excitation.frequencies_hz.0",
         "greater than or equal to 0.1"),
        ("excitation: {frequencies_hz: [5, 10], amplitude_law: explicit, amplitudes_m: [0.01]}\n",
         "excitation", "one amplitude"),
        ("ligament_model: plastic\n", "ligament_model", "elastic"),
        ("solver: {rtol: 0}\n", "solver.rtol", "greater than 0"),
    ],
)  # fmt: skip
def test_bad_scenarios_name_file_and_key(tmp_path, text, key, fragment):
    path = write(tmp_path, text)
    with pytest.raises(KneesimUserError) as err:
        load_scenario(path)
    message = str(err.value)
    assert str(path) in message
    assert key in message
    assert fragment in message


def test_malformed_yaml_points_at_the_line(tmp_path):
    path = write(tmp_path, "exercise: nervous_leg\nknee: [1,\n")
    with pytest.raises(KneesimUserError, match=r"line \d+"):
        load_scenario(path)


def test_missing_file(tmp_path):
    with pytest.raises(KneesimUserError, match="not found"):
        load_scenario(tmp_path / "nope.yaml")


def test_percent_strings_and_fibre_overrides(tmp_path):
    sc, _ = load_scenario(write(tmp_path, "deficiencies: {ACL: '5%', ACLant: 0.5}\n"))
    assert sc.deficiencies["ACL"] == pytest.approx(0.05)
    s = resolve_strengths(dict(sc.deficiencies))
    assert s[0] == 0.5 and s[1] == pytest.approx(0.05) and s[2:].tolist() == [1.0] * 8


def test_table6_amplitudes():
    sc = Scenario()
    assert sc.excitation.amplitude_m(0) == pytest.approx(0.025)  # 5 Hz, Table 6
    assert sc.excitation.amplitude_m(len(sc.excitation.frequencies_hz) - 1) == pytest.approx(
        0.000391, rel=1e-3
    )  # 40 Hz


def test_parameter_override_errors_name_the_key():
    with pytest.raises(KneesimUserError, match="parameters.overrides.contact.nope"):
        load_parameter_set(None, {"contact.nope": 1.0}, source="x.yaml")
    with pytest.raises(KneesimUserError, match="contact.coarse_points"):
        load_parameter_set(None, {"contact.coarse_points": 1}, source="x.yaml")


def test_every_default_parameter_validates():
    params, profiles, _ = load_parameter_set()
    assert set(profiles.curves) >= {"femur", "tibia", "patella", "femur_trochlea"}
    assert len(params.ligaments.fibres) == 10


def test_json_schema_is_json():
    schema = Scenario.model_json_schema()
    json.dumps(schema)
    assert "excitation" in schema["properties"]


@pytest.mark.parametrize("path", sorted(SCENARIOS.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_scenarios_validate(path):
    load_scenario(path)
