"""Regression of the knee extension against tests/data/regression_knee_extension.json.

Three runs at tight tolerance (so only model changes move the numbers): the shipped
scenario's set-up (damped contact, gentle start), the same with the ACL at 5 %, and the
thesis's set-up (undamped contact, sudden release). Regenerate after an intended change
with ``KNEESIM_REGENERATE=1`` (see tests/test_regression.py) and say why the numbers moved.
"""

from pathlib import Path

import numpy as np
import pytest
from reference_results import assert_matches_reference

from kneesim.exercises.knee_extension import (
    KneeExtensionSettings,
    knee_extension_model,
    run_knee_extension,
    solve_extension_equilibrium,
)
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import FIB_FORCE, QF_FORCE
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set, parameter_set_path

DATA = Path(__file__).resolve().parent / "data"
#: One stored file per shipped parameter set (as tests/test_regression.py).
REFERENCES = {
    "lenhart2015": DATA / "regression_knee_extension_lenhart2015.json",
    "granados2015_table5": DATA / "regression_knee_extension.json",
}
RTOL, ATOL = 1e-6, 1e-8  # as tests/test_regression.py
DAMPING_S_PER_M = 10.0  # scenarios/knee_extension.yaml
CASES = [
    # (label, deficiencies, viscoelastic, contact damping [s/m], release [s])
    ("shipped_viscoelastic", {}, True, DAMPING_S_PER_M, 0.05),
    ("acl05_elastic", {"ACL": 0.05}, False, DAMPING_S_PER_M, 0.05),
    ("thesis_setup_elastic", {}, False, 0.0, 0.0),
]


def compute(parameter_set: str):
    out = {}
    for label, deficiencies, visco, beta, release in CASES:
        params, profiles, _ = load_parameter_set(parameter_set_path(parameter_set), overrides={
            "contact.tibiofemoral.damping_s_per_m": beta,
            "contact.patellofemoral.damping_s_per_m": beta})  # fmt: skip
        knee = build_knee_model(params, profiles)
        strengths = resolve_strengths(deficiencies)
        settings = KneeExtensionSettings(release_s=release, sample_interval_s=0.005)
        eq = solve_extension_equilibrium(knee, strengths, settings)
        model = knee_extension_model(knee, strengths, visco, eq, settings)
        r = run_knee_extension(model, eq, settings, SolverOptions(rtol=1e-9, atol=1e-12))
        assert r.reached_full_extension, label
        out[label] = {
            "t_full_extension_s": float(r.time_s[-1]),
            "patella_flexion_at_full_extension_rad": float(r.patella_flexion_rad[-1]),
            "peak_fibre_force_n": [float(x) for x in r.fibre[:, :, FIB_FORCE].max(axis=0)],
            "peak_contact_force_n": [float(x) for x in
                                     np.hypot(r.contact[:, :, 0], r.contact[:, :, 1]).max(axis=0)],
            "peak_quadriceps_force_n": float(r.quad[:, QF_FORCE].max()),
        }  # fmt: skip
    return out


@pytest.mark.slow
@pytest.mark.parametrize("parameter_set", sorted(REFERENCES))
def test_matches_stored_reference(parameter_set):
    assert_matches_reference(REFERENCES[parameter_set], compute(parameter_set), RTOL, ATOL)
