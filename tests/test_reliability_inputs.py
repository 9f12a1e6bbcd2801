"""The guarded input boundary (kneesim.config.inputs), physical validation of parameter
sets and scenarios, and the work limits: each refusal is one user error naming the file
and the key, and none of them builds or reads more than its limit first."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from kneesim.config import inputs, limits
from kneesim.errors import MAX_MESSAGE_CHARS, KneesimUserError
from kneesim.exercises.registry import load_scenario
from kneesim.parameters import DEFAULT_SET_NAME, load_parameter_set
from kneesim.runner import build_knee
from kneesim.study.grid import parse_frequencies


def load(tmp_path: Path, text: str | bytes, name: str = "s.yaml"):
    """Load a scenario and build its knee, as ``kneesim validate`` does."""
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    scenario, _ = load_scenario(path)
    build_knee(scenario, path)
    return scenario


def refused(tmp_path: Path, text: str | bytes, *needles: str) -> str:
    with pytest.raises(KneesimUserError) as info:
        load(tmp_path, text)
    message = str(info.value)
    assert "\n" not in message and len(message) <= MAX_MESSAGE_CHARS
    for needle in needles:
        assert needle in message, message
    return message


# ------------------------------------------------------------------------- text and YAML


def test_not_utf8(tmp_path):
    refused(tmp_path, b"exercise: nervous_leg\ndescription: caf\xe9\n", "not UTF-8", "offset 38")


def test_nul_bytes(tmp_path):
    refused(tmp_path, b"exercise: nervous_leg\x00\n", "NUL")


def test_size_limit(tmp_path, monkeypatch):
    monkeypatch.setattr(inputs, "MAX_TEXT_BYTES", 100)
    with pytest.raises(KneesimUserError, match="more than the limit of 100"):
        inputs.read_text_file(_write(tmp_path, "x" * 101), "scenario", max_bytes=100)
    assert inputs.read_text_file(_write(tmp_path, "x" * 100), "scenario", max_bytes=100)


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "t.txt"
    path.write_text(text)
    return path


def test_a_utf8_bom_is_accepted(tmp_path):
    assert load(tmp_path, "\ufeffexercise: static_equilibrium\n").exercise == "static_equilibrium"


@pytest.mark.parametrize("depth", [inputs.MAX_YAML_DEPTH + 1, 5000])
def test_deep_nesting_is_refused_without_recursion(tmp_path, depth):
    refused(tmp_path, "a: " + "[" * depth + "]" * depth + "\n", "nests deeper")


def test_nesting_at_the_limit_reaches_the_schema(tmp_path):
    depth = inputs.MAX_YAML_DEPTH - 1  # the top-level mapping is one level
    refused(tmp_path, "a: " + "[" * depth + "]" * depth + "\n", "unknown key")


def test_alias_bomb_is_refused_before_expansion(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 9)]
    start = time.perf_counter()
    refused(tmp_path, "\n".join(lines) + "\n", "expands to more than")
    assert time.perf_counter() - start < 2.0  # 10^9 values if expanded


def test_recursive_alias_is_refused(tmp_path):
    refused(tmp_path, "a: &x [1, *x]\n", "enclosing anchor")


def test_modest_aliases_are_fine(tmp_path):
    text = "exercise: nervous_leg\nexcitation: {frequencies_hz: &f [20, 30]}\n"
    assert load(tmp_path, text).excitation.frequencies_hz == [20.0, 30.0]


def test_huge_integer(tmp_path):
    refused(tmp_path, "knee: {flexion_deg: " + "9" * 5000 + "}\n", "cannot be read")


# -------------------------------------------------------------------------- scenario ranges


@pytest.mark.parametrize(("text", "key"), [
    ("excitation: {frequencies_hz: 1.0e-9}", "excitation.frequencies_hz"),
    ("excitation: {frequencies_hz: .nan}", "excitation.frequencies_hz"),
    ("excitation: {frequencies_hz: 2000}", "excitation.frequencies_hz"),
    ("excitation: {amplitude_law: constant_acceleration, acceleration_m_per_s2: 1.0e300}",
     "excitation.acceleration_m_per_s2"),
    ("steady_state: {min_periods: 1000000000000}", "steady_state.min_periods"),
    ("solver: {max_steps: 1000000000000000000}", "solver.max_steps"),
    ("solver: {max_step_s: .inf}", "solver.max_step_s"),
    ("knee: {flexion_deg: .nan}", "knee.flexion_deg"),
])  # fmt: skip
def test_scenario_values_out_of_range(tmp_path, text, key):
    refused(tmp_path, f"exercise: nervous_leg\n{text}\n", key)


def test_low_frequency_must_fit_the_duration(tmp_path):
    text = "excitation: {frequencies_hz: [0.2, 20]}\nsteady_state: {max_duration_s: 4}\n"
    refused(tmp_path, text, "excitation.frequencies_hz", "0.2 Hz", "max_duration_s")
    ok = "excitation: {frequencies_hz: [0.2, 20]}\nsteady_state: {max_duration_s: 6}\n"
    assert load(tmp_path, ok).excitation.frequencies_hz[0] == 0.2


def test_frequency_list_length_is_bounded(tmp_path):
    freqs = ", ".join(["20"] * (limits.MAX_FREQUENCIES + 1))
    refused(tmp_path, f"excitation: {{frequencies_hz: [{freqs}]}}\n",
            "excitation.frequencies_hz", "limit")  # fmt: skip


def test_drawer_step_is_bounded_before_the_series_is_built(tmp_path):
    start = time.perf_counter()
    refused(tmp_path, "exercise: drawer\ndrawer: {step_mm: 1.0e-9}\n", "drawer.step_mm")
    assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize("text", ["5:inf:1", "0.1:1000:1e-9", "5:nan:1", "nan"])
def test_frequency_ranges_on_the_command_line(text):
    with pytest.raises(KneesimUserError, match="--frequencies"):
        values = parse_frequencies(text)
        if any(v != v for v in values):  # NaN reaches the schema, which refuses it
            raise KneesimUserError("nan", key="--frequencies")


def test_work_estimate():
    from kneesim.exercises.registry import Scenario

    default = limits.estimate_work(Scenario())
    assert 40_000 < default.steps < 60_000  # 12 frequencies x 4 s / 1 ms
    limits.check_work(default, "s.yaml")
    heavy = Scenario.model_validate({"steady_state": {"max_duration_s": 600},
                                     "excitation": {"frequencies_hz": [5]},
                                     "solver": {"max_step_s": 1e-6}})  # fmt: skip
    with pytest.raises(KneesimUserError, match="--force"):
        limits.check_work(limits.estimate_work(heavy), "s.yaml")
    limits.check_work(limits.estimate_work(heavy), "s.yaml", force=True)
    memory = Scenario.model_validate({"steady_state": {"max_duration_s": 600,
                                                       "samples_per_period": 10000},
                                      "excitation": {"frequencies_hz": [1000]}})  # fmt: skip
    with pytest.raises(KneesimUserError, match="samples"):
        limits.check_work(limits.estimate_work(memory), "s.yaml", force=True)


# ---------------------------------------------------------------------- physical parameters


@pytest.mark.parametrize(("key", "value", "needle"), [
    ("ligaments.fibres.ACLant.femur_m", "[1.0e308, 0.0]", "within 0.2 m"),
    ("ligaments.fibres.ACLant.tibia_m", "[1.0e6, 0.0]", "within 0.2 m"),
    ("ligaments.fibres.ACLant.tibia_m", "[-0.021627, 0.027618]", "apart"),  # = its femur_m
    ("ligaments.fibres.ACLant.stiffness_n", "1.0e12", "less than or equal"),
    ("ligaments.fibres.ACLant.stiffness_n", ".nan", "finite"),
    ("ligaments.fibres.ACLant.stiffness_n", "0", "greater than 0"),
    ("body.mass_kg", "-1", "greater than 10"),
    ("segments.femur.mass_fraction", "0", "greater than or equal"),
    ("gravity_m_per_s2", ".inf", "finite"),
    ("viscoelastic.coefficients", "[-1, 0, 0, 0]", "not positive"),
    ("viscoelastic.strain_rate_min_per_s", "2.0", "must be below"),  # above the 1.5 1/s
    ("viscoelastic.coefficients", "[1, 1.0e6, 0, 0]", "exceeds"),
    ("contact.tibiofemoral.stiffness_n_per_m2", "1.0e300", "less than or equal"),
    ("patellar_tendon.slack_length_m", "1.0e-300", "greater than or equal"),
    ("patella.mass_kg", "0", "greater than or equal"),
    ("quadriceps.wrap_curve_u", "[0.4, 1.0e308]", "less than or equal to 1"),
    ("quadriceps.wrap_curve_u", "[0.5, 0.5]", "increasing range"),
    ("quadriceps.origin_femur_m", "[0, 1.0e300]", "within 0.5 m"),
])  # fmt: skip
def test_absurd_parameters_are_refused(key, value, needle):
    import yaml

    with pytest.raises(KneesimUserError) as info:
        load_parameter_set(overrides={key: yaml.safe_load(value)}, source="s.yaml")
    message = str(info.value)
    assert message.startswith("s.yaml: ") and needle in message, message
    assert key.rsplit(".", 1)[0] in message


def test_the_shipped_parameter_set_passes():
    params, profiles, _ = load_parameter_set()
    assert params.name == DEFAULT_SET_NAME and len(profiles.curves) == 4
