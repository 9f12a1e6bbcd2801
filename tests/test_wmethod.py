"""The Rosenbrock-W method ROS34PW2: order, the W-property, Jacobian reuse, rejections.

The method's arithmetic (kneesim.solvers.ros34pw2) is driven here at fixed steps on a
linear stiff system with a known solution; the compiled knee loop
(kneesim.model.integrate.integrate_samples_w) is checked for its counters, its Jacobian
reuse, its rejections and its accuracy. Non-finite stops are covered for every integrator
by tests/test_speed_integrators.py.
"""

import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.linalg import expm

from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.knee import resolve_strengths
from kneesim.solvers import ros34pw2 as rw
from kneesim.solvers.rosenbrock23 import lu_factor, lu_solve

# y' = A (y - phi(t)) + phi'(t), phi = (sin t, cos 2t): y = phi + expm(A t) (y0 - phi(0)).
# Eigenvalues of STIFF_A: -1 and -1000 (1/s), so steps of 1/80-1/10 s put h lambda at
# -12..-100; of MILD_A: -1 and -10 (1/s), h lambda between -0.06 and -0.5.
STIFF_A = np.array([[-1.0, 0.0], [999.0, -1000.0]])
MILD_A = np.array([[-1.0, 0.0], [9.0, -10.0]])
START_OFFSET = np.array([0.3, -0.2])
T_END = 1.0


def phi(t):
    return np.array([np.sin(t), np.cos(2.0 * t)])


def dphi(t):
    return np.array([np.cos(t), -2.0 * np.sin(2.0 * t)])


def ddphi(t):
    return np.array([-np.sin(t), -4.0 * np.cos(2.0 * t)])


def fixed_step_run(n_steps, jacobian, use_dfdt=True, a=STIFF_A):
    """ROS34PW2 at a fixed step on the system of matrix ``a`` with the matrix ``jacobian`` in
    place of df/dy; returns the final error and the largest embedded error estimate."""
    h = T_END / n_steps
    y = phi(0.0) + START_OFFSET
    u = np.empty((rw.STAGES, 2))
    w, pivots = np.empty((2, 2)), np.empty(2, dtype=np.int64)
    work, fs, y1, err = np.empty(2), np.empty(2), np.empty(2), np.empty(2)
    largest_estimate = 0.0
    for k in range(n_steps):
        t = k * h
        dfdt = -a @ dphi(t) + ddphi(t) if use_dfdt else np.zeros(2)
        rw.iteration_matrix(jacobian, h, w)
        assert lu_factor(w, pivots)
        for stage in range(rw.STAGES):
            rw.stage_state(y, u, stage, work)
            t_stage = t + rw.STAGE_TIME[stage] * h
            fs[:] = a @ (work - phi(t_stage)) + dphi(t_stage)
            rw.stage_right_side(fs, u, stage, h, dfdt, u[stage])
            lu_solve(w, pivots, u[stage])
        rw.solution_and_error(y, u, y1, err)
        largest_estimate = max(largest_estimate, np.abs(err).max())
        y = y1.copy()
    exact = phi(T_END) + expm(a * T_END) @ START_OFFSET
    return np.abs(y - exact).max(), largest_estimate


def observed_orders(jacobian, use_dfdt=True, a=STIFF_A, steps=(10, 20, 40, 80)):
    errors = np.array([fixed_step_run(n, jacobian, use_dfdt, a)[0] for n in steps])
    return np.log2(errors[:-1] / errors[1:]), errors


def test_coefficients_are_consistent():
    # stiffly accurate: b is the last row of alpha + gamma, and the last stage is at t + h
    np.testing.assert_allclose(rw.B, rw.ALPHA_MATRIX[-1] + rw.GAMMA_MATRIX[-1], atol=1e-15)
    assert rw.STAGE_TIME[-1] == pytest.approx(1.0)
    assert rw.B.sum() == pytest.approx(1.0) and rw.B_HAT.sum() == pytest.approx(1.0)
    # second-order condition sum b_i (alpha_i + gamma_i) = 1/2 for the W-method with any A
    assert rw.B @ (rw.STAGE_TIME + rw.STAGE_GAMMA) == pytest.approx(0.5, abs=1e-12)


def test_third_order_with_the_exact_jacobian():
    orders, errors = observed_orders(STIFF_A)
    assert errors[-1] < 1e-6
    assert np.all(orders > 2.7), orders


WRONG_FACTORS = np.array([[1.1, 0.0], [0.8, 1.2]])  # 10-20 % off, coupling 20 % off


@pytest.mark.parametrize("jacobian", [MILD_A * WRONG_FACTORS, np.zeros((2, 2))],
                         ids=["wrong", "zero"])  # fmt: skip
def test_third_order_with_any_matrix_and_no_time_derivative(jacobian):
    # the W-property: the order holds for any matrix in place of df/dy, even zero, and
    # without df/dt (steps small against the eigenvalues: the non-stiff theory)
    orders, _ = observed_orders(jacobian, use_dfdt=False, a=MILD_A, steps=(20, 40, 80, 160))
    assert np.all(orders > 2.7), orders


def test_a_wrong_jacobian_in_the_stiff_direction_costs_order():
    # the limit of Jacobian reuse: at h lambda = -12..-100 a matrix 20 % off in the stiff
    # eigenvalue reduces the order (the integrator refreshes the Jacobian on rejection)
    orders, errors = observed_orders(STIFF_A * WRONG_FACTORS)
    _, exact_errors = observed_orders(STIFF_A)
    assert np.all(orders < 2.0), orders
    assert np.all(errors > 10 * exact_errors)


def test_error_estimate_is_of_third_order_in_the_step():
    # the embedded estimate (third minus second order solution) per step is O(h^3)
    _, coarse = fixed_step_run(40, MILD_A, a=MILD_A)
    _, fine = fixed_step_run(80, MILD_A, a=MILD_A)
    assert np.log2(coarse / fine) == pytest.approx(3.0, abs=0.5)


def stability_function(z):
    """R(z): one unit step of y' = z y from y = 1 with the exact Jacobian z (complex)."""
    u = np.zeros(rw.STAGES, dtype=complex)
    for stage in range(rw.STAGES):
        y_stage = 1.0 + sum(rw.A_T[stage, j] * u[j] for j in range(stage))
        right = z * y_stage + sum(rw.C_T[stage, j] * u[j] for j in range(stage))
        u[stage] = right / (1.0 / rw.GAMMA - z)
    return 1.0 + rw.M @ u


def test_l_stable():
    # A-stable: |R| <= 1 on the imaginary axis and the negative real axis; R(-inf) = 0
    for z in [1j * x for x in np.logspace(-2, 6, 60)] + list(-np.logspace(-2, 6, 60)):
        assert abs(stability_function(z)) <= 1.0 + 1e-12
    assert abs(stability_function(-1e12)) < 1e-10
    # consistent with exp(z) to third order near 0
    assert abs(stability_function(0.01) - np.exp(0.01)) < 1e-8


def test_hermite_dense_output_is_exact_for_cubics():
    coefficients = np.array([0.5, -1.0, 2.0, 3.0])  # y = 0.5 - t + 2 t^2 + 3 t^3
    y = lambda t: np.array([np.polyval(coefficients[::-1], t)])  # noqa: E731
    dy = lambda t: np.array([np.polyval(np.polyder(coefficients[::-1]), t)])  # noqa: E731
    t0, h = 0.2, 0.7
    out = np.empty(1)
    for theta in (0.0, 0.3, 0.77, 1.0):
        rw.hermite_value(y(t0), dy(t0), y(t0 + h), dy(t0 + h), h, theta, out)
        assert out[0] == pytest.approx(y(t0 + theta * h)[0], rel=1e-13)


@pytest.fixture(scope="module")
def knee_case(knee):
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = NervousLegSettings(40.0, table6_amplitude_m(40.0))
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    return model, y0


def run(knee_case, rtol, duration_s=0.15):
    model, y0 = knee_case
    t_eval = np.linspace(0.0, duration_s, 61)[1:]
    options = SolverOptions(rtol=rtol, atol=rtol * 1e-3, method="ros34pw2")
    return integrate(model.data, model.scratch(), 0.0, y0, t_eval, options)


def test_jacobian_is_reused_and_the_counters_add_up(knee_case):
    seg = run(knee_case, 1e-4)
    n = len(knee_case[1])
    assert seg.ok and seg.n_rejected > 0
    # one Jacobian at the start, one per rejection after a reused one, one per age limit
    assert 1 <= seg.n_jacobians <= 1 + seg.n_rejected + seg.n_accepted // rw.MAX_JACOBIAN_AGE
    assert seg.n_jacobians >= seg.n_accepted // rw.MAX_JACOBIAN_AGE
    assert seg.n_jacobians > 1 + seg.n_accepted // rw.MAX_JACOBIAN_AGE  # refreshed on rejection
    assert seg.n_jacobians < seg.n_accepted / 2  # reused over steps
    # f(y0); n + 1 per Jacobian; three stages per attempted step; f(y1) per accepted step
    expected = 1 + (n + 1) * seg.n_jacobians + 3 * (seg.n_accepted + seg.n_rejected)
    assert seg.n_rhs == expected + seg.n_accepted


def test_agrees_with_a_tight_dopri5_run_despite_rejections(knee_case):
    model, y0 = knee_case
    seg = run(knee_case, 1e-6)
    t_eval = np.linspace(0.0, 0.15, 61)[1:]
    ref = integrate(model.data, model.scratch(), 0.0, y0, t_eval,
                    SolverOptions(rtol=1e-10, atol=1e-13, method="dopri5"))  # fmt: skip
    assert seg.n_rejected > 0
    scale = np.abs(ref.samples).max(axis=0)
    assert np.abs(seg.samples - ref.samples).max(axis=0) / scale == pytest.approx(0, abs=1e-4)
    # and it converges: a looser tolerance is further off
    loose = run(knee_case, 1e-3)
    assert (np.abs(loose.samples - ref.samples).max(axis=0) / scale).max() > (
        np.abs(seg.samples - ref.samples).max(axis=0) / scale).max()


CLI_SCENARIO = """\
exercise: nervous_leg
ligament_model: viscoelastic
excitation: {{frequencies_hz: [40]}}
steady_state: {{max_duration_s: 0.2, min_periods: 4}}
solver: {{method: {method}}}
output: {{path: {out}}}
"""


def test_selectable_through_the_command_line(tmp_path, knee):
    out = tmp_path / "w.h5"
    scenario = tmp_path / "w.yaml"
    scenario.write_text(CLI_SCENARIO.format(method="ros34pw2", out=out))
    proc = subprocess.run([str(Path(sys.executable).parent / "kneesim"), "run", str(scenario)],
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with h5py.File(out) as f:
        assert f.attrs["status"] == "ok"
        assert "ros34pw2" in f["scenario"][()].decode()
        amplitude = f["frequency_response/relative_amplitude"][0]
    # the same case in-process with dopri5 at its (tighter) default tolerances
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = NervousLegSettings(40.0, table6_amplitude_m(40.0), max_duration_s=0.2,
                                  min_periods=4)  # fmt: skip
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    result = run_nervous_leg(model, eq, settings, SolverOptions(rtol=1e-6, atol=1e-9))
    assert amplitude == pytest.approx(result.relative_amplitude, rel=1e-3)
