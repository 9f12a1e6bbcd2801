"""Rang and Angermann's Rosenbrock-W method ROS34PW2 (4 stages, order 3, L-stable), compiled.

A Rosenbrock-W method keeps its order for *any* matrix ``A`` in place of the Jacobian
``J = df/dy`` (Hairer and Wanner, *Solving Ordinary Differential Equations II*, 2nd ed.,
1996, section IV.7, "W-methods"; Steihaug and Wolfbrandt 1979), so one Jacobian can serve
many steps: only stability and the error constant suffer when ``A`` drifts from ``J``. The
integrator built on these helpers (``kneesim.model.integrate.integrate_samples_w``) computes
the Jacobian at the start and again only after a rejected step whose Jacobian was not fresh,
or after :data:`MAX_JACOBIAN_AGE` accepted steps.

Method (Hairer and Wanner IV.7, Eq. 7.4 with ``T = df/dt`` for the time dependence)::

    (I - h gamma A) k_i = h f(t + alpha_i h, y + sum_j<i alpha_ij k_j)
                          + h A sum_j<i gamma_ij k_j + h^2 gamma_i T
    y1 = y + sum_i b_i k_i ,  error estimate  sum_i (b_i - bhat_i) k_i  (order 2 embedded)

solved in the transformed variables ``u_i = sum_j gamma_ij k_j`` (Eqs. 7.25-7.26), which
need one LU factorisation of ``W = I / (h gamma) - A`` per step and no products with ``A``::

    W u_i = f(t + alpha_i h, y + sum_j<i a_ij u_j) + sum_j<i (c_ij / h) u_j + h gamma_i T
    y1 = y + sum_i m_i u_i ,   a = alpha Gamma^-1,  c = diag(1/gamma) - Gamma^-1,  m = b Gamma^-1

Coefficients: J. Rang and L. Angermann (2005), "New Rosenbrock W-methods of order 3 for
partial differential algebraic equations of index 1", BIT Numer. Math. 45:761-787, Table
"ROS34PW2" (stiffly accurate, L-stable, W-method of order 3 with an embedded method of
order 2). Dense output: the cubic Hermite interpolant of ``y, f(y)`` at both ends of the
step (third order, like the method; ``f(y1)`` is the next step's first stage anyway).
"""

from __future__ import annotations

import numba
import numpy as np

from kneesim.solvers import dopri5 as dp

STAGES = 4
#: gamma_ii of every stage [-] (Rang and Angermann 2005, ROS34PW2).
GAMMA = 0.43586652150845900
#: alpha_ij, strictly lower triangular [-].
ALPHA_MATRIX = np.array([
    [0.0, 0.0, 0.0, 0.0],
    [0.87173304301691801, 0.0, 0.0, 0.0],
    [0.84457060015369423, -0.11299064236484185, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
])  # fmt: skip
#: gamma_ij, lower triangular with gamma on the diagonal [-].
GAMMA_MATRIX = np.array([
    [GAMMA, 0.0, 0.0, 0.0],
    [-0.87173304301691801, GAMMA, 0.0, 0.0],
    [-0.90338057013044082, 0.054180672388095326, GAMMA, 0.0],
    [0.24212380706095346, -1.2232505839045147, 0.54526025533510214, GAMMA],
])  # fmt: skip
#: Weights of the third-order solution (b_i = alpha_4i + gamma_4i: stiffly accurate) [-].
B = np.array([0.24212380706095346, -1.2232505839045147, 1.54526025533510214, GAMMA])
#: Weights of the embedded second-order solution [-].
B_HAT = np.array([0.37810903145819369, -0.096042292212423178, 0.5, 0.21793326075422950])

_GAMMA_INVERSE = np.linalg.inv(GAMMA_MATRIX)
#: Transformed coefficients (Hairer and Wanner IV.7, Eq. 7.26) [-].
A_T = ALPHA_MATRIX @ _GAMMA_INVERSE
C_T = np.diag(1.0 / np.diag(GAMMA_MATRIX)) - _GAMMA_INVERSE
M = B @ _GAMMA_INVERSE
M_ERROR = (B - B_HAT) @ _GAMMA_INVERSE
#: Stage times as fractions of the step, alpha_i = sum_j alpha_ij [-].
STAGE_TIME = ALPHA_MATRIX.sum(axis=1)
#: gamma_i = sum_j gamma_ij, the weights of df/dt per stage [-].
STAGE_GAMMA = GAMMA_MATRIX.sum(axis=1)

ERROR_EXPONENT = 1.0 / 3.0  # the embedded solution is second order: error O(h^3)
#: Accepted steps after which the Jacobian is re-evaluated even without a rejection [-].
#: A kneesim choice, measured on 1 s of the viscoelastic nervous leg at 40 Hz, rtol 1e-4
#: (docs/speed.md): with a refresh only on the second rejection in a row, ages 5 / 20 / 50
#: took 30,974 / 33,671 / 41,008 right-hand sides on the default knee and 97,553 / 121,594
#: / 152,833 on the stiff granados2015_table5 knee; one Jacobian for the whole run took
#: 38,512 and 368,239.
MAX_JACOBIAN_AGE = 20


@numba.njit(cache=True)
def step_factor(err):
    """Multiplier of the step size after an accepted step with scaled error ``err``: the
    controller of :mod:`kneesim.solvers.dopri5` with this method's exponent."""
    if err == 0.0:
        return dp.FAC_MAX
    return min(dp.FAC_MAX, max(dp.FAC_MIN, dp.SAFETY * err ** (-ERROR_EXPONENT)))


@numba.njit(cache=True)
def iteration_matrix(jac, h, w):
    """``W = I / (h gamma) - A`` into ``w`` (the matrix every stage solves with)."""
    n = jac.shape[0]
    diag = 1.0 / (h * GAMMA)
    for i in range(n):
        for j in range(n):
            w[i, j] = -jac[i, j]
        w[i, i] += diag


@numba.njit(cache=True)
def stage_state(y, u, stage, out):
    """State of stage ``stage``: ``y + sum_j<stage a_ij u_j`` into ``out``."""
    for i in range(len(y)):
        s = y[i]
        for j in range(stage):
            s += A_T[stage, j] * u[j, i]
        out[i] = s


@numba.njit(cache=True)
def stage_right_side(f, u, stage, h, dfdt, out):
    """Right side of stage ``stage``: ``f + sum_j<stage (c_ij / h) u_j + h gamma_i T``."""
    for i in range(len(f)):
        s = f[i] + h * STAGE_GAMMA[stage] * dfdt[i]
        for j in range(stage):
            s += C_T[stage, j] / h * u[j, i]
        out[i] = s


@numba.njit(cache=True)
def solution_and_error(y, u, y1, err):
    """Third-order solution ``y + sum m_i u_i`` and the embedded difference ``y1 - yhat``."""
    for i in range(len(y)):
        s, e = y[i], 0.0
        for j in range(STAGES):
            s += M[j] * u[j, i]
            e += M_ERROR[j] * u[j, i]
        y1[i] = s
        err[i] = e


@numba.njit(cache=True)
def hermite_value(y0, f0, y1, f1, h, theta, out):
    """Cubic Hermite interpolant at the fraction ``theta`` in [0, 1] of the step."""
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + theta
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    for i in range(len(y0)):
        out[i] = h00 * y0[i] + h01 * y1[i] + h * (h10 * f0[i] + h11 * f1[i])
