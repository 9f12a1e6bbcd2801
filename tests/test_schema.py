"""`kneesim schema` agrees with `kneesim validate`: on every shipped scenario and on invalid
ones; the shipped schema files are the command's output; each shipped scenario names its
schema in a yaml-language-server modeline."""

import json
from pathlib import Path

import jsonschema
import pytest
from typer.testing import CliRunner

from kneesim.cli import app
from kneesim.config.inputs import parse_yaml
from kneesim.study.schema import SCHEMA_FILES, json_schema_text

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((ROOT / "scenarios").glob("*.yaml")) + sorted(
    (ROOT / "scenarios" / "thesis").glob("*.yaml"))
MODELINE = "# yaml-language-server: $schema="
runner = CliRunner()


def schema_of(sweep: bool) -> dict:
    return json.loads(json_schema_text(sweep))


def schema_errors(data, sweep: bool) -> list[str]:
    validator = jsonschema.Draft202012Validator(schema_of(sweep))
    return [e.message for e in validator.iter_errors(data)]


def validate_exit(path: Path) -> int:
    """Exit code of `kneesim validate` on the schema part (the parameter file is valid)."""
    return runner.invoke(app, ["validate", str(path)]).exit_code


@pytest.mark.parametrize("sweep", [False, True])
def test_the_schema_is_a_valid_2020_12_schema_with_an_id(sweep):
    schema = schema_of(sweep)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["$id"].startswith("urn:kneesim:")
    assert '"ge"' not in json.dumps(schema) and '"le"' not in json.dumps(schema)


@pytest.mark.parametrize("sweep", [False, True])
def test_the_shipped_schema_file_is_the_commands_output(sweep):
    result = runner.invoke(app, ["schema", *(["--sweep"] if sweep else [])])
    assert result.exit_code == 0
    shipped = (ROOT / "schema" / SCHEMA_FILES[sweep]).read_text(encoding="utf-8")
    assert result.stdout == shipped, "regenerate with: kneesim schema [--sweep] > schema/..."


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_has_a_modeline_and_passes_both(path):
    text = path.read_text(encoding="utf-8")
    first = text.splitlines()[0]
    assert first.startswith(MODELINE)
    target = (path.parent / first.removeprefix(MODELINE)).resolve()
    data = parse_yaml(text, str(path))
    sweep = "sweep" in data
    assert target == (ROOT / "schema" / SCHEMA_FILES[sweep]).resolve()
    assert schema_errors(data, sweep) == []
    assert validate_exit(path) == 0


VALID = [
    "exercise: nervous_leg\ndeficiencies: {ACL: '5%'}\nexcitation: {frequencies_hz: 20}\n",
    "deficiencies: {PCL: 0.5, MCL: '0'}\n",
    "exercise: drawer\ndeficiencies: {ACL: 0}\n",
    "exercise: nervous_leg\nexcitation: {frequencies_hz: [5, 10]}\nsweep: {models: both}\n",
    "exercise: knee_extension\nsweep: {conditions: [{deficiencies: {ACL: 50%}}]}\n",
]
INVALID = [
    "exercise: drawer\nexcitation: {frequencies_hz: [5]}\n",  # a block of another exercise
    "deficiencies: {ACL: 1.5}\n",
    "deficiencies: {ACL: '150%'}\n",
    "deficiencies: {XYZ: 0.5}\n",
    "knee: {flexion_deg: 10}\n",
    "excitation: {frequencies_hz: []}\n",
    "excitation: {frequencies_hz: [0.01]}\n",
    "solver: {method: euler}\n",
    "solver: {rtol: 5}\n",
    "output: {path: x.h5, colour: red}\n",
    "exercise: walking\n",
    "typo_block: {}\n",
    "exercise: nervous_leg\nsweep: {models: [elastic, elastic]}\n",
    "exercise: nervous_leg\ndeficiencies: {ACL: 0.5}\nsweep: {}\n",  # grid key in a sweep
    "exercise: drawer\nsweep: {}\n",  # a sweep cannot run the drawer test
    "exercise: nervous_leg\nsweep: {conditions: [{deficiencies: {ACL: 2}}]}\n",
]


@pytest.mark.parametrize("text", VALID + INVALID)
def test_schema_and_validate_agree(tmp_path, text):
    path = tmp_path / "scenario.yaml"
    path.write_text(text)
    data = parse_yaml(text, str(path))
    accepted_by_schema = not schema_errors(data, "sweep" in data)
    code = validate_exit(path)
    assert code in (0, 2)
    assert accepted_by_schema == (code == 0) == (text in VALID)
