"""Regression against stored reference results, one file per parameter set (tests/data/).

Regenerate after an intended change of the model or its defaults with::

    KNEESIM_REGENERATE=1 .venv/bin/python -m pytest tests/test_regression.py \
        tests/test_regression_extension.py -k lenhart2015

(``-k`` picks the parameter set whose results are meant to move) and commit the new JSON
with a note of why the numbers moved.
"""

from pathlib import Path

import pytest
from reference_results import assert_matches_reference

from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import FIB_FORCE
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set, parameter_set_path

DATA = Path(__file__).resolve().parent / "data"
#: One stored file per shipped parameter set (the Table 5 one keeps the results of
#: kneesim 0.1, so code changes are checked against results computed before them; only
#: ``intact_visco_40`` was recomputed, when a duration of 12 periods stopped being cut to 11
#: by the rounding of 0.3 s / 0.025 s).
REFERENCES = {
    "lenhart2015": DATA / "regression_nervous_leg_lenhart2015.json",
    "granados2015_table5": DATA / "regression_nervous_leg.json",
}
#: Stored results are reproduced to this tolerance: far below any physical effect, above
#: the round-off differences between machines, library builds and contact bracketing
#: resolutions (which move the adaptive step sequence; seen: 5e-9 rad of phase).
RTOL, ATOL = 1e-6, 1e-8
#: Except the peak fibre forces: a sampled maximum of a force with kinks (slack onset, the
#: clipped strain-rate factor) moves with the step sequence more than the amplitudes do.
#: Measured at the test's rtol 1e-8: changing atol by one ulp (1e-11 -> 1.0000000000000001e-11)
#: moved the Table 5 knee's ACL 10 % ACLant peak by 1.4e-6 relative, a change of the contact
#: quadrature at round-off (1e-13 relative in the areas) by 1.5e-5, while at rtol 1e-10 both
#: versions agree to 2e-10; the amplitudes and phases moved by < 2e-7.
PEAK_FORCE_RTOL = 1e-4

CASES = [
    # (label, deficiencies, viscoelastic, frequency [Hz], periods)
    ("intact_visco_20", {}, True, 20.0, 8),
    ("intact_visco_40", {}, True, 40.0, 12),
    ("acl10_visco_37", {"ACL": 0.1}, True, 37.0, 12),
    ("acl05_elastic_32", {"ACL": 0.05}, False, 32.0, 8),
]


def compute(knee):
    out = {}
    for label, deficiencies, visco, f, periods in CASES:
        strengths = resolve_strengths(deficiencies)
        eq = solve_seated_equilibrium(knee, strengths)
        settings = NervousLegSettings(f, table6_amplitude_m(f), steady_rtol=0.0,
                                      min_periods=periods, max_duration_s=periods / f)
        model = nervous_leg_model(knee, strengths, visco, eq, settings)
        options = SolverOptions(rtol=1e-8, atol=1e-11)  # tight: isolates model changes
        r = run_nervous_leg(model, eq, settings, options)
        out[label] = {
            "ankle_reaction_y_n": float(eq.ankle_reaction_n[1]),
            "relative_amplitude": float(r.relative_amplitude),
            "harmonic_phase_rad": float(r.harmonic_phase_rad),
            "peak_fibre_force_n": [float(x) for x in r.fibre[:, :, FIB_FORCE].max(axis=0)],
        }
    return out


@pytest.mark.slow
@pytest.mark.parametrize("parameter_set", sorted(REFERENCES))
def test_matches_stored_reference(parameter_set):
    params, profiles, _ = load_parameter_set(parameter_set_path(parameter_set))
    knee = build_knee_model(params, profiles)
    assert_matches_reference(REFERENCES[parameter_set], compute(knee), RTOL, ATOL,
                             key_rtol={"peak_fibre_force_n": PEAK_FORCE_RTOL})  # fmt: skip
