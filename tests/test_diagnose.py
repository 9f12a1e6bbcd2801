"""Diagnosis from a measured response: likelihood, ranking, strength, ambiguity, validation,
the measurement reader and the command line's errors."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

from kneesim.anatomy import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.cli import app
from kneesim.errors import KneesimUserError
from kneesim.output.sensitivity_results import STATUS_OK_CODE, SensitivityData
from kneesim.parameters.distributions import unit_samples
from kneesim.study.diagnose import DiagnosisModel, diagnose, read_measurement, validate

FIBRE_LIGAMENTS = {f: lig for lig, fibres in LIGAMENT_FIBRES.items() for f in fibres}
FREQUENCIES = np.array([20.0, 40.0, 60.0, 80.0])
#: Synthetic conditions: label, deficient ligament, strength, how much the response rises
#: towards the top of the band (a deficiency lowers the femur's mode).
CONDITIONS = (("intact", None, 1.0, 0.0), ("ACL 50%", "ACL", 0.5, 0.1),
              ("ACL 5%", "ACL", 0.05, 0.4), ("PCL torn", "PCL", 0.0, 0.2))


def response(u: np.ndarray, rise: float) -> np.ndarray:
    """A smooth synthetic response (n, frequency): a knee-dependent resonance shape."""
    u = np.atleast_2d(u)
    stiff = 1 + 0.2 * (u[:, 0] - 0.5)  # a stiffer knee: lower response
    size = 1 + 0.2 * (u[:, 1] - 0.5)
    x = FREQUENCIES / 100.0
    return 0.4 + 0.3 * x[None, :] ** 2 * size[:, None] / stiff[:, None] + rise * x[None, :] ** 4


def synthetic_data(n: int = 32, seed: int = 0, conditions=CONDITIONS) -> SensitivityData:
    u = unit_samples(n, 2, "sobol", seed)
    strengths = np.ones((len(conditions), len(FIBRE_NAMES)))
    amp = np.empty((n, len(conditions), len(FREQUENCIES)))
    for j, (_, lig, s, rise) in enumerate(conditions):
        if lig:
            strengths[j, [FIBRE_NAMES.index(f) for f in LIGAMENT_FIBRES[lig]]] = s
        amp[:, j] = response(u, rise)
    return SensitivityData(
        attrs={}, conditions=tuple(c[0] for c in conditions), frequencies_hz=FREQUENCIES,
        parameters=("stiffness", "size"), parameter_units=("1", "1"), strengths=strengths,
        unit_sample=u, parameter_draw=u, status=np.full((n, len(conditions)), STATUS_OK_CODE),
        relative_amplitude=amp, phase_rad=np.zeros_like(amp),
        task_hash=np.full((n, len(conditions)), "", dtype=object),
    )  # fmt: skip


@pytest.fixture(scope="module")
def model() -> DiagnosisModel:
    return DiagnosisModel.from_data(synthetic_data(), FIBRE_LIGAMENTS)


@pytest.mark.parametrize("j", range(len(CONDITIONS)))
def test_a_response_of_a_known_condition_is_diagnosed(model, j):
    """A held-out knee's response of each condition ranks that condition first."""
    u = np.array([[0.3, 0.7]])  # not a training point
    y = response(u, CONDITIONS[j][3])[0]
    d = diagnose(model, FREQUENCIES, y, noise=0.01)
    label, lig, strength, _ = CONDITIONS[j]
    assert d.best_class == (lig or "intact")
    assert d.decisive
    assert d.class_posterior[0] > 0.75
    assert np.isclose(d.posterior.sum(), 1.0)
    if lig:
        lo, hi = d.strength_interval
        assert lo <= strength <= hi
        assert d.strength == pytest.approx(strength, abs=0.1)
    else:
        assert d.strength is None


def test_a_measurement_between_two_classes_is_called_indistinguishable(model):
    """Half-way between ACL 50 % and intact with a large noise: no decision."""
    u = np.array([[0.5, 0.5]])
    y = 0.5 * (response(u, 0.0)[0] + response(u, 0.1)[0])
    d = diagnose(model, FREQUENCIES, y, noise=0.2)
    assert not d.decisive
    assert "cannot tell" in d.statement()


def test_identical_conditions_cannot_be_told_apart():
    same = (("intact", None, 1.0, 0.0), ("LCL torn", "LCL", 0.0, 0.0))
    m = DiagnosisModel.from_data(synthetic_data(conditions=same), FIBRE_LIGAMENTS)
    d = diagnose(m, FREQUENCIES, response(np.array([[0.4, 0.4]]), 0.0)[0], noise=0.02)
    assert d.bayes_factor == pytest.approx(1.0, rel=1e-6)
    assert not d.decisive


def test_a_subset_of_frequencies_is_accepted_and_an_unsimulated_one_is_not(model):
    y = response(np.array([[0.5, 0.5]]), 0.4)[0]
    d = diagnose(model, FREQUENCIES[2:], y[2:], noise=0.01)
    assert d.best_class == "ACL"
    with pytest.raises(KneesimUserError, match="was not simulated"):
        diagnose(model, [25.0], [0.5])


def test_validation_confusion_matrix_counts_every_held_out_case(model):
    held_out = synthetic_data(n=6, seed=5)
    result = validate(model, held_out, [0.02, 0.05], seed=3)
    conf = result["confusion"]
    assert conf.shape == (2, 3, 3)  # noise x classes intact, ACL, PCL
    assert np.all(conf.sum(axis=(1, 2)) == 6 * len(CONDITIONS))
    assert result["accuracy"][0] >= result["accuracy"][1] - 0.2
    assert result["accuracy"][0] > 0.8  # well separated synthetic classes
    assert np.isfinite(result["strength_error"][0])


def test_measurement_reader(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# a comment\nfrequency_hz,relative_amplitude,phase_rad,sigma\n"
                 "40,0.51,0.1,0.01\n80,1.2,0.4,0.03\n")
    m = read_measurement(p)
    assert np.allclose(m.frequency_hz, [40, 80])
    assert np.allclose(m.sigma, [0.01, 0.03])
    for text, match in (("frequency_hz,amp\n40,1\n", "missing"),
                        ("frequency_hz,relative_amplitude\n40,x\n", "line 2"),
                        ("frequency_hz,relative_amplitude\n40,0.5\n40,0.6\n", "twice"),
                        ("frequency_hz,relative_amplitude,sigma\n40,0.5,0\n", "sigma"),
                        ("frequency_hz,relative_amplitude\n40\n", "line 2")):  # fmt: skip
        p.write_text(text)
        with pytest.raises(KneesimUserError, match=match) as err:
            read_measurement(p)
        assert str(p) in str(err.value)


def test_diagnose_command_user_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("frequency_hz,relative_amplitude\n40,oops\n")
    result = CliRunner().invoke(app, ["diagnose", str(bad), "--results",
                                      str(tmp_path / "none.h5")])  # fmt: skip
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert "line 2" in result.output
    good = tmp_path / "good.csv"
    good.write_text("frequency_hz,relative_amplitude\n40,0.5\n")
    result = CliRunner().invoke(app, ["diagnose", str(good), "--results",
                                      str(tmp_path / "none.h5")])  # fmt: skip
    assert result.exit_code == 2
    assert "run kneesim sensitivity first" in result.output
