"""Compiled integrators: non-finite detection, continued step sizes, the undamped window."""

from dataclasses import replace

import numpy as np
import pytest

from kneesim.config.scenario import DEFAULT_TOLERANCES
from kneesim.exercises.nervous_leg import (
    UNDAMPED_WINDOW_PERIODS,
    NervousLegSettings,
    is_undamped,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import INTEGRATORS, SolverOptions, integrate
from kneesim.model.kernel import FIB_LENGTH
from kneesim.model.knee import resolve_strengths
from kneesim.model.record import record_details
from kneesim.solvers import dopri5 as dp

FREQUENCY_HZ = 40.0


@pytest.fixture(scope="module")
def case(knee):
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = NervousLegSettings(FREQUENCY_HZ, table6_amplitude_m(FREQUENCY_HZ))
    model = nervous_leg_model(knee, strengths, False, eq, settings)
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    return model, eq, settings, y0


def options(method):
    rtol, atol = DEFAULT_TOLERANCES[method]["elastic"]  # the case is elastic
    return SolverOptions(rtol=rtol, atol=atol, method=method)


@pytest.mark.parametrize("method", sorted(INTEGRATORS))
def test_non_finite_derivative_at_the_start_stops_at_once(case, method):
    model, _, _, y0 = case
    data = model.data._replace(gravity=np.array([np.nan, np.nan]))
    t0 = 0.3
    seg = integrate(data, model.scratch(), t0, y0, t0 + np.linspace(0.01, 0.1, 10),
                    options(method))  # fmt: skip
    assert seg.status == dp.STATUS_RHS_NOT_FINITE
    assert "right-hand side" in seg.message
    assert seg.n_filled == 0 and seg.t_reached == t0
    assert np.array_equal(seg.y_reached, y0)


@pytest.mark.parametrize("method", sorted(INTEGRATORS))
def test_force_turning_infinite_stops_where_it_happens_keeping_the_samples(case, method):
    # a fibre slack at the start is given an infinite stiffness and a slack length it
    # passes during the run: the force is finite (zero) until the fibre becomes taut
    model, _, _, y0 = case
    t_eval = np.linspace(0.0, 0.2, 201)[1:]
    seg = integrate(model.data, model.scratch(), 0.0, y0, t_eval, options(method))
    lengths = record_details(model.data, model.scratch(), t_eval, seg.samples)[2][:, :,
                                                                               FIB_LENGTH]
    start_lengths = record_details(model.data, model.scratch(), np.zeros(1), y0[None, :])[2][
        0, :, FIB_LENGTH]  # fmt: skip
    growth = lengths.max(axis=0) - start_lengths
    fibre = int(np.argmax(growth))
    slack = start_lengths[fibre] + 0.5 * growth[fibre]
    constants = model.data.fibre_constants.copy()
    constants[fibre, :3] = slack, np.inf, np.inf
    data = model.data._replace(fibre_constants=constants)
    crossing = t_eval[np.argmax(lengths[:, fibre] > slack)]
    bad = integrate(data, model.scratch(), 0.0, y0, t_eval, options(method))
    assert bad.status in (dp.STATUS_NOT_FINITE, dp.STATUS_RHS_NOT_FINITE)
    assert "NaN or infinite" in bad.message
    assert 0.0 < bad.t_reached <= crossing + 1e-3
    assert np.all(np.isfinite(bad.y_reached))
    assert bad.n_filled > 0
    assert np.all(np.isfinite(bad.samples[: bad.n_filled]))  # what was computed is kept
    assert t_eval[bad.n_filled - 1] <= bad.t_reached


@pytest.mark.parametrize("method", sorted(INTEGRATORS))
def test_continuing_with_the_last_step_matches_one_segment(case, method):
    model, _, _, y0 = case
    t_eval = np.linspace(0.0, 0.1, 101)[1:]
    whole = integrate(model.data, model.scratch(), 0.0, y0, t_eval, options(method))
    first = integrate(model.data, model.scratch(), 0.0, y0, t_eval[:50], options(method))
    assert first.h_next > 0.0
    second = integrate(model.data, model.scratch(), first.t_reached, first.y_reached,
                       t_eval[50:], options(method), first_step=first.h_next)  # fmt: skip
    assert whole.ok and first.ok and second.ok
    rtol, _ = DEFAULT_TOLERANCES[method]["elastic"]
    scale = np.abs(whole.samples).max(axis=0)  # per coordinate: rad, rad/s
    assert np.all(np.abs(second.samples - whole.samples[50:]) <= 100 * rtol * scale)


def test_undamped_case_is_measured_over_the_fixed_window(case, knee):
    model, eq, settings, _ = case
    settings = replace(settings, steady_rtol=0.0)  # no early settling by chance
    assert is_undamped(model)
    result = run_nervous_leg(model, eq, settings, options("dopri5"))
    window_end = (settings.ramp_periods + UNDAMPED_WINDOW_PERIODS) / FREQUENCY_HZ
    assert result.status == "ok"
    assert not result.steady_state_reached
    assert "fixed window" in result.message
    assert result.t_reached_s == pytest.approx(window_end, rel=1e-12)
    assert np.isfinite(result.relative_amplitude)
    visco = nervous_leg_model(knee, resolve_strengths({}), True, eq, settings)
    assert not is_undamped(visco)
