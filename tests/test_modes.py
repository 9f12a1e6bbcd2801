"""Linearised modes: exact oscillators, the knee's Jacobian, and free vibration."""

from __future__ import annotations

import numpy as np
import pytest

from kneesim.analysis.modes import (
    central_jacobian,
    linearised_jacobian,
    loading_branch_data,
    modes_from_jacobian,
    rest_state,
)
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, nervous_leg_modes
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import rhs
from kneesim.model.knee import resolve_strengths

UNDRIVEN = NervousLegSettings(frequency_hz=1.0, amplitude_m=0.0)


@pytest.fixture(scope="module")
def equilibria(knee):
    out = {}
    for name, deficiencies in {"intact": {}, "ACL 5%": {"ACL": 0.05},
                               "PCL torn": {"PCL": 0.0}}.items():  # fmt: skip
        strengths = resolve_strengths(deficiencies)
        out[name] = strengths, solve_seated_equilibrium(knee, strengths, np.pi / 2)
    return out


def test_damped_oscillator_natural_frequency_and_damping_ratio():
    mass, stiffness, damping = 2.0, 8.0e4, 40.0  # kg, N/m, N s/m
    jac = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
    (mode,) = modes_from_jacobian(jac, ("x",))
    assert mode.oscillatory
    assert mode.natural_frequency_hz == pytest.approx(np.sqrt(stiffness / mass) / (2 * np.pi))
    assert mode.damping_ratio == pytest.approx(damping / (2 * np.sqrt(stiffness * mass)))
    zeta = mode.damping_ratio
    assert mode.damped_frequency_hz == pytest.approx(mode.natural_frequency_hz
                                                     * np.sqrt(1 - zeta**2))  # fmt: skip


def test_overdamped_oscillator_gives_real_modes():
    jac = np.array([[0.0, 1.0], [-1.0, -10.0]])  # zeta = 5
    modes = modes_from_jacobian(jac, ("x",))
    assert len(modes) == 2 and not any(m.oscillatory for m in modes)
    assert all(m.damping_ratio == pytest.approx(1.0) for m in modes)


def test_jacobian_is_converged_and_the_rest_state_is_at_rest(knee, equilibria):
    strengths, eq = equilibria["intact"]
    model = nervous_leg_model(knee, strengths, False, eq, UNDRIVEN)
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    y_rest, residual = rest_state(model, y0)
    assert residual < 1e-8
    assert np.max(np.abs(y_rest - y0)) < 1e-9  # the elastic seated equilibrium is at rest
    jac = central_jacobian(model.data, model.scratch(), y_rest)
    nq = model.layout.nq
    assert np.array_equal(jac[:nq, nq:], np.eye(nq))  # dq/dt = qdot exactly
    # a one-sided difference with a much smaller step agrees to its own O(h) error
    h = 1e-8
    for j in range(nq):
        plus = y_rest.copy()
        plus[j] += h
        scratch = model.scratch()
        forward = (rhs(model.data, scratch, 0.0, plus) - rhs(model.data, scratch, 0.0, y_rest)) / h
        assert np.allclose(forward, jac[:, j], rtol=1e-4, atol=1e-3 * np.abs(jac[:, j]).max())


def test_elastic_modes_intact_above_40_hz_and_lowered_by_deficiency(knee, equilibria):
    """Target C4 in linear terms (the mode that moves the femur, whose response is measured,
    lies above 40 Hz in the intact knee), and the thesis's finding that deficiency lowers
    the modes. On the default knee the tibia-dominated mode of the intact knee is at 39 Hz
    with a femur component of 0.1, which shows no peak in the femur's response."""
    femur_mode, lowest = {}, {}
    for name, (strengths, eq) in equilibria.items():
        analysis = nervous_leg_modes(knee, strengths, False, eq)
        assert analysis.linearisation == "exact"
        assert all(m.oscillatory and abs(m.damping_ratio) < 1e-6 for m in analysis.modes)
        lowest[name] = analysis.modes[0].natural_frequency_hz
        by_femur = max(analysis.modes, key=lambda m: m.shape["femur.theta"])
        femur_mode[name] = by_femur.natural_frequency_hz
    assert femur_mode["intact"] > 40.0
    for deficient in ("ACL 5%", "PCL torn"):
        assert lowest[deficient] < lowest["intact"]
        assert femur_mode[deficient] < femur_mode["intact"]


def test_viscoelastic_linearisations(knee, equilibria):
    strengths, eq = equilibria["ACL 5%"]
    model = nervous_leg_model(knee, strengths, True, eq, UNDRIVEN)
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    y_rest, residual = rest_state(model, y0)
    assert residual < 1e-8
    # alpha(r_min) != 1 at rest, so the viscoelastic rest state is slightly rotated
    assert 0 < np.max(np.abs(y_rest - y0)) < 1e-3
    jacs = {lin: linearised_jacobian(model, y_rest, lin) for lin in ("flat", "loading",
                                                                       "describing")}  # fmt: skip
    nq = model.layout.nq
    # same stiffness (alpha at rest unchanged); only the velocity columns differ
    assert np.allclose(jacs["flat"][:, :nq], jacs["loading"][:, :nq], rtol=1e-6, atol=1e-6)
    assert np.allclose(jacs["describing"], 0.5 * (jacs["flat"] + jacs["loading"]))
    assert np.allclose(jacs["flat"][nq:, nq:], 0.0, atol=1e-6)  # no viscous term at rest
    assert np.all(np.diag(jacs["loading"][nq:, nq:]) < 0)  # the loading branch dissipates
    flat = nervous_leg_modes(knee, strengths, True, eq, "flat")
    elastic = nervous_leg_modes(knee, strengths, False, eq)
    ratio = flat.modes[0].natural_frequency_hz / elastic.modes[0].natural_frequency_hz
    alpha_rest = knee.viscoelastic.coefficients[0]  # about sqrt(alpha(r_min)) > 1
    assert 1.0 < ratio < 1.1 and alpha_rest > 0


def test_loading_branch_shift_keeps_alpha_and_its_slope(knee, equilibria):
    strengths, eq = equilibria["intact"]
    data = nervous_leg_model(knee, strengths, True, eq, UNDRIVEN).data
    shifted = loading_branch_data(data).fibre_visco[0]
    original = data.fibre_visco[0]
    c, r_min = original[1:5], original[5]
    poly = np.polynomial.Polynomial(c)
    assert shifted[1] == pytest.approx(poly(r_min))  # alpha at rest = alpha(r_min)
    assert shifted[2] == pytest.approx(poly.deriv()(r_min))  # slope = alpha'(r_min)
    assert shifted[5] == -np.inf and shifted[6] == pytest.approx(original[6] - r_min)


def _zero_crossing_frequency(t: np.ndarray, x: np.ndarray) -> float:
    """Mean frequency [Hz] from the linearly interpolated upward zero crossings of x(t)."""
    i = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    crossings = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    return (len(crossings) - 1) / (crossings[-1] - crossings[0])


@pytest.mark.parametrize("condition", ["intact", "PCL torn"])
def test_small_free_vibration_oscillates_at_the_linear_mode(knee, equilibria, condition):
    """Oracle: the nonlinear model released from rest + eps * (mode shape) rings at f_n."""
    strengths, eq = equilibria[condition]
    model = nervous_leg_model(knee, strengths, False, eq, UNDRIVEN)
    analysis = nervous_leg_modes(knee, strengths, False, eq)
    nq = model.layout.nq
    stiffness = -analysis.jacobian[nq:, :nq]  # M^-1 K of the undamped system
    omega2, shapes = np.linalg.eig(stiffness)
    first = int(np.argmin(omega2.real))
    shape = shapes[:, first].real / np.max(np.abs(shapes[:, first].real))
    amplitude_rad = 1e-5  # small enough for the contact law to look linear
    y = analysis.rest_state.copy()
    y[:nq] += amplitude_rad * shape
    f_n = analysis.modes[0].natural_frequency_hz
    t = np.linspace(0.0, 12 / f_n, 1201)
    seg = integrate(model.data, model.scratch(), 0.0, y, t, SolverOptions(rtol=1e-9,
                                                                          atol=1e-13))  # fmt: skip
    assert seg.ok
    projection = (seg.samples[:, :nq] - analysis.rest_state[:nq]) @ shape
    assert _zero_crossing_frequency(t, projection) == pytest.approx(f_n, rel=5e-3)
