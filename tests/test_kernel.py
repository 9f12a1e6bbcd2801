"""Equations of motion against analytic limits and conservation laws."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from kneesim.forces.ligament import elastic_fibre_energy_array
from kneesim.model.assemble import Fixed, Pinned, assemble, initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import FIB_LENGTH, evaluate, rhs
from kneesim.model.record import record_details

FAR_AWAY = (10.0, 10.0, 0.0)  # a femur pose far from the tibia: no contact, fibres slack
TIGHT = SolverOptions(rtol=1e-11, atol=1e-13, max_step_s=1e-3)


def tibia_pendulum(knee, strengths, viscoelastic=False, ankle_drop_m=0.0):
    ankle = knee.bodies["tibia"].landmarks_m["ankle"]
    mounts = {
        "femur": Fixed((0.0, 0.0, 0.0)) if ankle_drop_m else Fixed(FAR_AWAY),
        "tibia": Pinned(tuple(ankle), (ankle[0], ankle[1] - ankle_drop_m)),
    }
    return assemble(knee, mounts, strengths, viscoelastic)


def test_small_oscillation_period_of_a_hanging_tibia(knee):
    # no fibres, no contact: a compound pendulum about the ankle, T = 2 pi sqrt(I_P / (m g d))
    model = tibia_pendulum(knee, np.zeros(10))
    body = knee.bodies["tibia"]
    d = np.linalg.norm(body.com_m - body.landmarks_m["ankle"])
    i_pin = body.inertia_kg_m2 + body.mass_kg * d**2
    period = 2 * np.pi * np.sqrt(i_pin / (body.mass_kg * knee.gravity_m_per_s2 * d))
    theta0 = 1e-4
    y0 = np.array([np.pi + theta0, 0.0])  # hanging below the pin
    t = np.linspace(0, 2 * period, 401)
    seg = integrate(model.data, model.scratch(), 0.0, y0, t[1:], TIGHT)
    assert seg.ok
    theta = np.concatenate([[y0[0]], seg.samples[:, 0]]) - np.pi
    np.testing.assert_allclose(theta, theta0 * np.cos(2 * np.pi * t / period), atol=theta0 * 1e-5)


def total_energy(knee, model, times, states, alpha_min=1.0):
    pose, velocity, fibre, *_ = record_details(model.data, model.scratch(), times, states)
    tibia = model.body_names.index("tibia")
    body = knee.bodies["tibia"]
    kinetic = 0.5 * body.mass_kg * (velocity[:, tibia, 0] ** 2 + velocity[:, tibia, 1] ** 2) \
        + 0.5 * body.inertia_kg_m2 * velocity[:, tibia, 2] ** 2  # fmt: skip
    gravity = body.mass_kg * knee.gravity_m_per_s2 * pose[:, tibia, 1]
    strain = sum(
        model.strengths[i] * elastic_fibre_energy_array(fibre[:, i, FIB_LENGTH], f.constants)
        for i, f in enumerate(knee.fibres)
    )
    return kinetic + gravity + alpha_min * strain


def test_elastic_ligaments_conserve_energy(knee):
    # ankle 2 mm below the reference: fibres taut, curves apart; the tibia rocks on its fibres
    model = tibia_pendulum(knee, np.ones(10), ankle_drop_m=2e-3)
    y0 = np.array([3e-3, 0.0])
    t = np.linspace(0, 0.5, 2001)
    seg = integrate(model.data, model.scratch(), 0.0, y0, t[1:], TIGHT)
    assert seg.ok
    states = np.vstack([y0, seg.samples])
    _, _, _, contact, _, _ = record_details(model.data, model.scratch(), t, states)
    assert np.all(contact[:, 0, 2] == 0.0), "the test needs the curves apart"
    energy = total_energy(knee, model, t, states)
    swing = np.ptp(states[:, 0])
    assert swing > 1e-3  # it really moves
    assert np.ptp(energy) < 1e-8 * (abs(energy).max())


def test_viscoelastic_ligaments_only_dissipate(knee):
    # with alpha held at alpha(rate_min) while unloading, E = T + V_g + alpha_min U never rises
    model = tibia_pendulum(knee, np.ones(10), viscoelastic=True, ankle_drop_m=2e-3)
    ve = knee.viscoelastic
    c = ve.coefficients
    r = ve.rate_min_per_s
    alpha_min = c[0] + c[1] * r + c[2] * r**2 + c[3] * r**3
    y0 = np.array([3e-3, 0.0])
    t = np.linspace(0, 0.5, 2001)
    seg = integrate(model.data, model.scratch(), 0.0, y0, t[1:], TIGHT)
    states = np.vstack([y0, seg.samples])
    energy = total_energy(knee, model, t, states, alpha_min)
    assert np.all(np.diff(energy) <= 1e-9 * abs(energy).max())
    assert energy[-1] < energy[0] - 1e-6


def test_pin_reaction_at_rest_balances_gravity(knee):
    model = tibia_pendulum(knee, np.zeros(10))
    scratch = model.scratch()
    evaluate(model.data, scratch, 0.0, np.array([np.pi, 0.0]))
    weight = knee.bodies["tibia"].mass_kg * knee.gravity_m_per_s2
    np.testing.assert_allclose(scratch.reaction[1], [0.0, weight], atol=1e-9)
    assert scratch.qdd[0] == pytest.approx(0.0, abs=1e-12)


def test_compiled_integrator_matches_scipy_dop853(knee):
    model = tibia_pendulum(knee, np.ones(10), ankle_drop_m=2e-3)
    y0 = np.array([3e-3, 0.0])
    t = np.linspace(0, 0.2, 101)
    seg = integrate(model.data, model.scratch(), 0.0, y0, t[1:], SolverOptions(rtol=1e-10,
                                                                              atol=1e-13))
    scratch = model.scratch()
    ref = solve_ivp(lambda tt, yy: rhs(model.data, scratch, tt, yy), (0, 0.2), y0,
                    method="DOP853", t_eval=t[1:], rtol=1e-12, atol=1e-14)  # fmt: skip
    np.testing.assert_allclose(seg.samples[:, 0], ref.y[0], atol=1e-9)


def test_initial_state_uses_named_coordinates(knee):
    model = tibia_pendulum(knee, np.zeros(10))
    assert model.layout.names == ("tibia.theta",)
    y = initial_state(model, {"femur": np.zeros(3), "tibia": np.array([0.0, 0.0, 0.3])})
    assert model.layout.position(y, "tibia.theta") == 0.3


@settings(deadline=None)  # the first example loads the compiled excitation
@given(t=st.lists(st.floats(0.0, 2.0), min_size=1, max_size=20),
       frequency=st.floats(1.0, 80.0),
       ramp=st.one_of(st.just(0.0), st.floats(1e-3, 0.5)))  # a ramp of periods [s]; fmt: skip
def test_vectorised_excitation_is_the_compiled_one(t, frequency, ramp):
    """The ankle path written to a result equals the drive the equations of motion use."""
    from kneesim.model.kernel import excitation, excitation_displacement

    omega = 2 * np.pi * frequency
    expected = [excitation(tk, omega, ramp)[0] for tk in t]
    np.testing.assert_allclose(excitation_displacement(np.array(t), omega, ramp), expected,
                               rtol=0.0, atol=1e-15)  # fmt: skip
