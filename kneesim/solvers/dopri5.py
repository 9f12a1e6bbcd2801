"""Dormand-Prince 5(4) explicit Runge-Kutta with dense output, compiled.

The tableau, the error estimate and the continuous extension are those of Dormand and
Prince (1980), "A family of embedded Runge-Kutta formulae", J. Comput. Appl. Math. 6:19-26,
with the 4th-order dense output of Hairer, Norsett and Wanner, *Solving Ordinary
Differential Equations I* (2nd ed., 1993), section II.6. Step control: the standard
``h_new = h * clip(0.9 err^(-1/5), 0.2, 10)`` with ``err`` the RMS of the scaled error
``e / (atol + rtol max(|y_n|, |y_n+1|))``. (The PI controller of Hairer's code DOPRI5,
tried on the default knee, cut the rejected steps by a third but took as many more
accepted ones: docs/speed.md.)

The stepping loop that calls a concrete right-hand side lives with the model
(``kneesim.model.integrate``), because numba compiles and caches a loop only when the
right-hand side is a global function, not an argument.
"""

from __future__ import annotations

import numba
import numpy as np

C2, C3, C4, C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
A64, A65 = 49.0 / 176.0, -5103.0 / 18656.0
A71, A73, A74 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0
A75, A76 = -2187.0 / 6784.0, 11.0 / 84.0
E1, E3, E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
E5, E6, E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
D1, D3 = -12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0
D4, D5 = -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0
D6, D7 = -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0

SAFETY = 0.9  # step-size safety factor (Hairer et al. 1993, II.4)
FAC_MIN, FAC_MAX = 0.2, 10.0  # bounds of the step-size change per step
ERROR_EXPONENT = 0.2  # 1 / (order of the lower embedded formula + 1)

STATUS_SUCCESS, STATUS_MAX_STEPS, STATUS_STEP_TOO_SMALL = 0, 1, 2
STATUS_NOT_FINITE, STATUS_RHS_NOT_FINITE = 3, 4
STATUS_MESSAGES = {
    STATUS_SUCCESS: "reached the end of the interval",
    STATUS_MAX_STEPS: "too many steps (raise solver.max_steps or check the model)",
    STATUS_STEP_TOO_SMALL: "step size fell below the floating-point resolution of t",
    STATUS_NOT_FINITE: "the next state was NaN or infinite at every step size down to the "
    "floating-point resolution of t (a force became non-finite just ahead; check the "
    "parameters)",
    STATUS_RHS_NOT_FINITE: "the right-hand side (accelerations) is NaN or infinite at the "
    "reached state (a force law or the geometry gave no finite value; check the parameters)",
}


@numba.njit(cache=True)
def step_guard(n_steps, max_steps, h, t, min_relative_step):
    """Status that stops a stepping loop before the next step, or STATUS_SUCCESS to go on."""
    if n_steps >= max_steps:
        return STATUS_MAX_STEPS
    if h < min_relative_step * max(1.0, abs(t)):
        return STATUS_STEP_TOO_SMALL
    return STATUS_SUCCESS


@numba.njit(cache=True)
def error_norm(err, y0, y1, rtol, atol):
    """RMS of the error scaled by ``atol + rtol max(|y0|, |y1|)`` (0 for an empty state: a
    model whose bodies are all fixed has nothing to be in error)."""
    if len(err) == 0:
        return 0.0
    total = 0.0
    for i in range(len(err)):
        scale = atol + rtol * max(abs(y0[i]), abs(y1[i]))
        total += (err[i] / scale) ** 2
    return np.sqrt(total / len(err))


@numba.njit(cache=True)
def step_factor(err):
    """Multiplier of the step size after a step with scaled error ``err``."""
    if err == 0.0:
        return FAC_MAX
    return min(FAC_MAX, max(FAC_MIN, SAFETY * err ** (-ERROR_EXPONENT)))


@numba.njit(cache=True)
def all_finite(x):
    """Whether every entry of ``x`` is finite."""
    for i in range(len(x)):
        if not np.isfinite(x[i]):
            return False
    return True


@numba.njit(cache=True)
def dense_coefficients(y0, y1, h, k1, k3, k4, k5, k6, k7, rcont):
    """Coefficients of the continuous extension over the last accepted step."""
    for i in range(len(y0)):
        dy = y1[i] - y0[i]
        bspl = h * k1[i] - dy
        rcont[0, i] = y0[i]
        rcont[1, i] = dy
        rcont[2, i] = bspl
        rcont[3, i] = dy - h * k7[i] - bspl
        rcont[4, i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i]
                           + D7 * k7[i])  # fmt: skip


@numba.njit(cache=True)
def dense_value(rcont, theta, out):
    """State at the fraction ``theta`` in [0, 1] of the last step (4th order)."""
    theta1 = 1.0 - theta
    for i in range(rcont.shape[1]):
        out[i] = rcont[0, i] + theta * (
            rcont[1, i] + theta1 * (rcont[2, i] + theta * (rcont[3, i] + theta1 * rcont[4, i]))
        )
