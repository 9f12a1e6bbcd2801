"""Solver accuracy: default tolerances against tight references from other integrators.

Requirement: the relative amplitude at the default tolerances agrees with an
rtol = 1e-10 reference computed by a different integrator to 1e-3 (relative).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from kneesim.analysis.steady_state import half_peak_to_peak
from kneesim.config.scenario import Solver
from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)  # fmt: skip
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import rhs
from kneesim.model.knee import resolve_strengths
from kneesim.model.record import record_details

AGREEMENT = 1e-3  # the requirement


def default_options(ligament_model):
    method, rtol, atol = Solver().resolved(ligament_model)
    return SolverOptions(rtol=rtol, atol=atol, method=method)


def fixed_length(frequency, periods):
    """Settings that run exactly ``periods`` periods (the steady-state test never passes)."""
    return NervousLegSettings(frequency, table6_amplitude_m(frequency), steady_rtol=0.0,
                              min_periods=periods, max_duration_s=periods / frequency)  # fmt: skip


def dop853_relative_amplitude(model, eq, settings, periods):
    """The relative amplitude of the last period by scipy's DOP853 at rtol = 1e-10."""
    n = settings.samples_per_period
    f = settings.frequency_hz
    t_last = (periods - 1 + np.arange(1, n + 1) / n) / f
    scratch = model.scratch()
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    ref = solve_ivp(lambda t, y: rhs(model.data, scratch, t, y), (0.0, t_last[-1]), y0,
                    method="DOP853", t_eval=t_last, rtol=1e-10, atol=1e-13)  # fmt: skip
    pose = record_details(model.data, scratch, t_last, np.ascontiguousarray(ref.y.T))[0]
    return half_peak_to_peak(pose[:, 0, 1]) / settings.amplitude_m


@pytest.mark.slow
@pytest.mark.parametrize("method", ["auto", "rosenbrock23", "ros34pw2"])
def test_viscoelastic_default_matches_scipy_dop853(knee, method):
    """Each integrator at its default tolerances (the default method and the stiff ones)."""
    strengths = resolve_strengths({"ACL": 0.1})
    eq = solve_seated_equilibrium(knee, strengths)
    periods = 12
    settings = fixed_length(37.0, periods)
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    chosen, rtol, atol = Solver(method=method).resolved("viscoelastic")
    default = run_nervous_leg(model, eq, settings, SolverOptions(rtol=rtol, atol=atol,
                                                                 method=chosen))  # fmt: skip
    assert default.status == "ok"
    reference = dop853_relative_amplitude(model, eq, settings, periods)
    assert default.relative_amplitude == pytest.approx(reference, rel=AGREEMENT)


@pytest.mark.slow
def test_elastic_default_matches_scipy_dop853(knee):
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    periods, f = 6, 20.0
    settings = fixed_length(f, periods)
    model = nervous_leg_model(knee, strengths, False, eq, settings)
    default = run_nervous_leg(model, eq, settings, default_options("elastic"))
    reference = dop853_relative_amplitude(model, eq, settings, periods)
    assert default.relative_amplitude == pytest.approx(reference, rel=AGREEMENT)


@pytest.mark.parametrize("method", ["dopri5", "rosenbrock23", "ros34pw2"])
def test_tolerance_convergence(knee, method):
    # a decade tighter than the default changes the relative amplitude by far less than
    # the requirement
    strengths = resolve_strengths({"ACL": 0.1})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = fixed_length(30.0, 8)
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    _, rtol, atol = Solver(method=method).resolved("viscoelastic")
    a = run_nervous_leg(model, eq, settings, SolverOptions(rtol=rtol, atol=atol, method=method))
    b = run_nervous_leg(model, eq, settings, SolverOptions(rtol=rtol / 10, atol=atol / 10,
                                                           method=method))  # fmt: skip
    assert a.relative_amplitude == pytest.approx(b.relative_amplitude, rel=AGREEMENT)
