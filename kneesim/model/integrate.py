"""Compiled integrator loops over the knee right-hand side, sampled at given times.

Dormand-Prince 5(4) (explicit), Shampine's Rosenbrock 2(3) (a Jacobian every step) and the
Rosenbrock-W method ROS34PW2 (a Jacobian kept over many steps). Each returns ``(samples,
n_filled, t_reached, y_reached, status, n_rhs, n_accepted, n_rejected, h_next,
n_jacobians)``.

What a first use without a numba cache compiles: the right-hand side once
(``kernel._evaluate``) and each loop once. The loops call the right-hand side through its
address (a :class:`~kneesim.model.kernel.RightSide`), so they do not contain its code (LLVM
would otherwise optimise it again in each) and do not depend on the model's types: one
compiled loop serves the two-body nervous leg and the three-body knee extension alike. The
finite-difference Jacobian, the Rosenbrock start and the derivative helpers
(``kernel.derivative_into``) are therefore compiled once as functions of their own, shared
by the loops: inlined into each call site, as they had to be while every function that
called the right-hand side re-optimised it, they made the loops' own compilation about 7 s
longer (docs/speed.md, "Start-up").
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from kneesim.model.kernel import (
    KernelData,
    Scratch,
    copy_into,
    derivative_into,
    derivative_same_poses,
    right_side,
)
from kneesim.solvers import dopri5 as dp
from kneesim.solvers import ros34pw2 as rw
from kneesim.solvers import rosenbrock23 as rb

INITIAL_STEP_FRACTION = 1e-3  # first trial step as a fraction of the sampling interval
#: Smallest step relative to max(1 s, |t|): ~50 ulp of t, below which t + h == t numerically.
MIN_RELATIVE_STEP = 1e-14
#: Floors of the finite-difference perturbations: 1e-6 in the state (rad, rad/s, m, m/s)
#: and 1e-3 s in time, so a zero coordinate or t = 0 still gets a usable step.
FD_STATE_FLOOR = 1e-6
FD_TIME_FLOOR_S = 1e-3


@numba.njit(cache=True)
def _start(samples, t0, y0, t_eval, h_max, first_step):
    """Common start of both loops: copy of y0, samples at or before t0, first trial step
    (``first_step`` if positive, e.g. the step an earlier segment ended with)."""
    y = y0.copy()
    filled = 0
    while filled < len(t_eval) and t_eval[filled] <= t0:
        copy_into(samples[filled], y)
        filled += 1
    span = t_eval[-1] - t0
    h = min(h_max, INITIAL_STEP_FRACTION * span) if span > 0 else 0.0
    if first_step > 0.0:
        h = min(h_max, first_step)
    return y, t0, t_eval[-1], filled, h


@numba.njit(cache=True)
def integrate_samples(rhs, t0, y0, t_eval, rtol, atol, h_max, max_steps,
                      first_step=0.0):
    """Integrate the model ``rhs`` (a :class:`~kneesim.model.kernel.RightSide`) from ``t0``
    and return the states at ``t_eval`` (increasing, >= t0).

    Returns ``(samples, n_filled, t_reached, y_reached, status, n_rhs, n_accepted, n_rejected,
    h_next, n_jacobians)`` (no Jacobians here: 0). On failure ``samples[:n_filled]`` holds
    what was reached, ``t_reached`` and ``y_reached`` the last finite state. A non-finite
    derivative at a reached state stops at once (``STATUS_RHS_NOT_FINITE``); a non-finite
    trial state is a rejected step, and ``STATUS_NOT_FINITE`` once the step has shrunk to
    the resolution of ``t``.
    """
    n = len(y0)
    samples = np.full((len(t_eval), n), np.nan)
    k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    k5, k6, k7 = np.empty(n), np.empty(n), np.empty(n)
    ytmp, y1, err = np.empty(n), np.empty(n), np.empty(n)
    rcont = np.empty((5, n))
    y, t, t_end, filled, h = _start(samples, t0, y0, t_eval, h_max, first_step)
    derivative_into(rhs, t, y, k1)
    n_rhs, n_acc, n_rej = 1, 0, 0
    status = dp.STATUS_SUCCESS
    if not dp.all_finite(k1):
        status = dp.STATUS_RHS_NOT_FINITE
    while filled < len(t_eval) and status == dp.STATUS_SUCCESS:
        status = dp.step_guard(n_acc + n_rej, max_steps, h, t, MIN_RELATIVE_STEP)
        if status != dp.STATUS_SUCCESS:
            break
        h = min(h, h_max, t_end - t)
        for i in range(n):
            ytmp[i] = y[i] + h * dp.A21 * k1[i]
        derivative_into(rhs, t + dp.C2 * h, ytmp, k2)
        for i in range(n):
            ytmp[i] = y[i] + h * (dp.A31 * k1[i] + dp.A32 * k2[i])
        derivative_into(rhs, t + dp.C3 * h, ytmp, k3)
        for i in range(n):
            ytmp[i] = y[i] + h * (dp.A41 * k1[i] + dp.A42 * k2[i] + dp.A43 * k3[i])
        derivative_into(rhs, t + dp.C4 * h, ytmp, k4)
        for i in range(n):
            ytmp[i] = y[i] + h * (dp.A51 * k1[i] + dp.A52 * k2[i] + dp.A53 * k3[i]
                                  + dp.A54 * k4[i])  # fmt: skip
        derivative_into(rhs, t + dp.C5 * h, ytmp, k5)
        for i in range(n):
            ytmp[i] = y[i] + h * (dp.A61 * k1[i] + dp.A62 * k2[i] + dp.A63 * k3[i]
                                  + dp.A64 * k4[i] + dp.A65 * k5[i])  # fmt: skip
        derivative_into(rhs, t + h, ytmp, k6)
        for i in range(n):
            y1[i] = y[i] + h * (dp.A71 * k1[i] + dp.A73 * k3[i] + dp.A74 * k4[i]
                                + dp.A75 * k5[i] + dp.A76 * k6[i])  # fmt: skip
        derivative_into(rhs, t + h, y1, k7)
        n_rhs += 6
        finite = True
        for i in range(n):
            err[i] = h * (dp.E1 * k1[i] + dp.E3 * k3[i] + dp.E4 * k4[i] + dp.E5 * k5[i]
                          + dp.E6 * k6[i] + dp.E7 * k7[i])  # fmt: skip
            if not np.isfinite(y1[i]) or not np.isfinite(err[i]):
                finite = False
        if not finite:
            n_rej += 1
            h *= dp.FAC_MIN
            if h < MIN_RELATIVE_STEP * max(1.0, abs(t)):
                status = dp.STATUS_NOT_FINITE
                break
            continue
        e = dp.error_norm(err, y, y1, rtol, atol)
        if e > 1.0:
            n_rej += 1
            h *= max(dp.FAC_MIN, dp.SAFETY * e ** (-dp.ERROR_EXPONENT))
            continue
        n_acc += 1
        dp.dense_coefficients(y, y1, h, k1, k3, k4, k5, k6, k7, rcont)
        t_new = t + h
        while filled < len(t_eval) and t_eval[filled] <= t_new:
            dp.dense_value(rcont, (t_eval[filled] - t) / h, samples[filled])
            filled += 1
        t = t_new
        copy_into(y, y1)
        copy_into(k1, k7)
        h *= dp.step_factor(e)
    return samples, filled, t, y, status, n_rhs, n_acc, n_rej, h, 0


@numba.njit(cache=True)
def _jacobian(rhs, t, y, f0, contact0, jac, dfdt, work, fwork):
    """Forward-difference ``df/dy`` and ``df/dt`` at ``(t, y)``.

    ``f0 = f(t, y)`` and ``contact0`` its contact wrench. Columns of the velocities (the
    second half of ``y``) keep the poses, so without contact damping they reuse
    ``contact0`` instead of recomputing the overlap (the costliest part of the RHS).
    """
    n = len(y)
    nq = n // 2
    for j in range(n):
        step = rb.FD_RELATIVE_STEP * max(abs(y[j]), FD_STATE_FLOOR)
        copy_into(work, y)
        work[j] += step
        if rhs.contact_undamped and j >= nq:
            derivative_same_poses(rhs, t, work, contact0, fwork)
        else:
            derivative_into(rhs, t, work, fwork)
        for i in range(n):
            jac[i, j] = (fwork[i] - f0[i]) / step
    step_t = rb.FD_RELATIVE_STEP * max(abs(t), FD_TIME_FLOOR_S)
    derivative_into(rhs, t + step_t, y, fwork)
    for i in range(n):
        dfdt[i] = (fwork[i] - f0[i]) / step_t


@numba.njit(cache=True)
def _linearised_start(rhs, samples, t0, y0, t_eval, h_max, first_step, f0):
    """Common start of the two Rosenbrock loops: :func:`_start`, ``f0 = f(t0, y0)`` with its
    contact wrench (the finite-difference Jacobian reuses it), and the status of ``f0``."""
    y, t, t_end, filled, h = _start(samples, t0, y0, t_eval, h_max, first_step)
    derivative_into(rhs, t, y, f0)
    contact0 = rhs.contact_wrench.copy()
    status = dp.STATUS_SUCCESS if dp.all_finite(f0) else dp.STATUS_RHS_NOT_FINITE
    return y, t, t_end, filled, h, contact0, status


@numba.njit(cache=True)
def _step_status(n_steps, max_steps, h, t, last_not_finite):
    """:func:`kneesim.solvers.dopri5.step_guard`, with a step shrunk to nothing by non-finite stages
    reported as such."""
    status = dp.step_guard(n_steps, max_steps, h, t, MIN_RELATIVE_STEP)
    if status == dp.STATUS_STEP_TOO_SMALL and last_not_finite:
        return dp.STATUS_NOT_FINITE
    return status


@numba.njit(cache=True)
def integrate_samples_stiff(rhs, t0, y0, t_eval, rtol, atol, h_max, max_steps,
                            first_step=0.0):
    """Rosenbrock 2(3) twin of :func:`integrate_samples` (same inputs, outputs and statuses)."""
    n = len(y0)
    samples = np.full((len(t_eval), n), np.nan)
    f0, f1, f2 = np.empty(n), np.empty(n), np.empty(n)
    k1, k2, k3 = np.empty(n), np.empty(n), np.empty(n)
    y1, err, work, fwork, dfdt = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    jac, w = np.empty((n, n)), np.empty((n, n))
    pivots = np.empty(n, dtype=np.int64)
    y, t, t_end, filled, h, contact0, status = _linearised_start(
        rhs, samples, t0, y0, t_eval, h_max, first_step, f0)
    n_rhs, n_acc, n_rej, n_jac = 1, 0, 0, 0
    need_jacobian = True
    last_not_finite = False
    while filled < len(t_eval) and status == dp.STATUS_SUCCESS:
        status = _step_status(n_acc + n_rej, max_steps, h, t, last_not_finite)
        if status != dp.STATUS_SUCCESS:
            break
        h = min(h, h_max, t_end - t)
        if need_jacobian:
            _jacobian(rhs, t, y, f0, contact0, jac, dfdt, work, fwork)
            n_rhs += n + 1
            n_jac += 1
            need_jacobian = False
        for i in range(n):
            for j in range(n):
                w[i, j] = (1.0 if i == j else 0.0) - h * rb.D * jac[i, j]
        if not rb.lu_factor(w, pivots):  # singular W: a smaller step makes it near I
            n_rej += 1
            h *= dp.FAC_MIN
            continue
        for i in range(n):
            k1[i] = f0[i] + h * rb.D * dfdt[i]
        rb.lu_solve(w, pivots, k1)
        for i in range(n):
            work[i] = y[i] + 0.5 * h * k1[i]
        derivative_into(rhs, t + 0.5 * h, work, f1)
        for i in range(n):
            k2[i] = f1[i] - k1[i]
        rb.lu_solve(w, pivots, k2)
        for i in range(n):
            k2[i] += k1[i]
            y1[i] = y[i] + h * k2[i]
        derivative_into(rhs, t + h, y1, f2)
        for i in range(n):
            k3[i] = f2[i] - rb.E32 * (k2[i] - f1[i]) - 2.0 * (k1[i] - f0[i]) + h * rb.D * dfdt[i]
        rb.lu_solve(w, pivots, k3)
        n_rhs += 2
        finite = True
        for i in range(n):
            err[i] = h / 6.0 * (k1[i] - 2.0 * k2[i] + k3[i])
            if not np.isfinite(y1[i]) or not np.isfinite(err[i]):
                finite = False
        e = dp.error_norm(err, y, y1, rtol, atol) if finite else np.inf
        last_not_finite = not finite
        if e > 1.0:
            n_rej += 1
            h *= max(dp.FAC_MIN, dp.SAFETY * e ** (-rb.ERROR_EXPONENT)) if finite else dp.FAC_MIN
            continue
        n_acc += 1
        copy_into(contact0, rhs.contact_wrench)  # the last evaluation was f2 = f(t + h, y1)
        t_new = t + h
        while filled < len(t_eval) and t_eval[filled] <= t_new:
            rb.dense_value(y, k1, k2, h, (t_eval[filled] - t) / h, samples[filled])
            filled += 1
        t = t_new
        copy_into(y, y1)
        copy_into(f0, f2)
        need_jacobian = True
        fac = dp.FAC_MAX if e == 0.0 else min(dp.FAC_MAX, dp.SAFETY * e ** (-rb.ERROR_EXPONENT))
        h *= max(dp.FAC_MIN, fac)
    return samples, filled, t, y, status, n_rhs, n_acc, n_rej, h, n_jac


@numba.njit(cache=True)
def integrate_samples_w(rhs, t0, y0, t_eval, rtol, atol, h_max, max_steps,
                        first_step=0.0):
    """Rosenbrock-W (ROS34PW2) twin of :func:`integrate_samples` (same inputs, outputs and
    statuses), with the forward-difference Jacobian of :func:`_jacobian` kept over steps.

    The Jacobian (and ``df/dt``) is evaluated at the start, after a rejected step if it was
    not evaluated at the current state, and after ``rw.MAX_JACOBIAN_AGE`` accepted steps.
    A step is accepted only if its error is within tolerance and ``f(t + h, y1)`` (the next
    step's first stage and the end slope of the dense output) is finite; the step after a
    rejection does not grow (as in Hairer and Wanner's codes: the RHS's kinks, where the
    error does not scale as ``h^3``, would otherwise be rejected again).
    """
    n = len(y0)
    samples = np.full((len(t_eval), n), np.nan)
    f0, f1, fs = np.empty(n), np.empty(n), np.empty(n)
    u = np.empty((rw.STAGES, n))
    y1, err, work, fwork, dfdt = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    jac, w = np.empty((n, n)), np.empty((n, n))
    pivots = np.empty(n, dtype=np.int64)
    y, t, t_end, filled, h, contact0, status = _linearised_start(
        rhs, samples, t0, y0, t_eval, h_max, first_step, f0)
    n_rhs, n_acc, n_rej, n_jac = 1, 0, 0, 0
    need_jacobian = True
    jacobian_age = 0  # accepted steps since the Jacobian was evaluated
    last_not_finite = False
    last_rejected = False
    while filled < len(t_eval) and status == dp.STATUS_SUCCESS:
        status = _step_status(n_acc + n_rej, max_steps, h, t, last_not_finite)
        if status != dp.STATUS_SUCCESS:
            break
        h = min(h, h_max, t_end - t)
        if need_jacobian:
            _jacobian(rhs, t, y, f0, contact0, jac, dfdt, work, fwork)
            n_rhs += n + 1
            n_jac += 1
            need_jacobian = False
            jacobian_age = 0
        rw.iteration_matrix(jac, h, w)
        if not rb.lu_factor(w, pivots):  # singular W: a smaller step makes it near I/(h g)
            n_rej += 1
            h *= dp.FAC_MIN
            continue
        finite = True
        for stage in range(rw.STAGES):
            if stage == 0:
                copy_into(fs, f0)
            else:
                rw.stage_state(y, u, stage, work)
                derivative_into(rhs, t + rw.STAGE_TIME[stage] * h, work, fs)
                n_rhs += 1
            rw.stage_right_side(fs, u, stage, h, dfdt, u[stage])
            rb.lu_solve(w, pivots, u[stage])
            if not dp.all_finite(u[stage]):
                finite = False
                break
        e = np.inf
        if finite:
            rw.solution_and_error(y, u, y1, err)
            e = dp.error_norm(err, y, y1, rtol, atol)
            finite = np.isfinite(e)
        if finite and e <= 1.0:
            derivative_into(rhs, t + h, y1, f1)
            n_rhs += 1
            finite = dp.all_finite(f1)
        last_not_finite = not finite
        if not finite or e > 1.0:
            n_rej += 1
            last_rejected = True
            if jacobian_age > 0:  # an older Jacobian may be the cause: refresh it here
                need_jacobian = True
            h *= max(dp.FAC_MIN, dp.SAFETY * e ** (-rw.ERROR_EXPONENT)) if finite else dp.FAC_MIN
            continue
        n_acc += 1
        jacobian_age += 1
        if jacobian_age >= rw.MAX_JACOBIAN_AGE:
            need_jacobian = True
        t_new = t + h
        while filled < len(t_eval) and t_eval[filled] <= t_new:
            rw.hermite_value(y, f0, y1, f1, h, (t_eval[filled] - t) / h, samples[filled])
            filled += 1
        t = t_new
        copy_into(y, y1)
        copy_into(f0, f1)
        copy_into(contact0, rhs.contact_wrench)  # the last evaluation was f1 = f(t + h, y1)
        h *= min(1.0, rw.step_factor(e)) if last_rejected else rw.step_factor(e)
        last_rejected = False
    return samples, filled, t, y, status, n_rhs, n_acc, n_rej, h, n_jac


@dataclass(frozen=True)
class SolverOptions:
    """Integrator tolerances and limits (SI)."""

    rtol: float = 1e-6
    atol: float = 1e-9
    max_step_s: float = 1e-3
    max_steps: int = 5_000_000
    #: "dopri5" (explicit), "rosenbrock23" (L-stable, a Jacobian every step) or "ros34pw2"
    #: (L-stable Rosenbrock-W, third order, the Jacobian kept over steps)
    method: str = "dopri5"


INTEGRATORS = {"dopri5": integrate_samples, "rosenbrock23": integrate_samples_stiff,
               "ros34pw2": integrate_samples_w}


@dataclass
class Segment:
    """Result of one call of :func:`integrate`."""

    samples: np.ndarray
    n_filled: int
    t_reached: float
    y_reached: np.ndarray
    status: int
    n_rhs: int
    n_accepted: int
    n_rejected: int
    h_next: float  # step size [s] the integrator would have tried next
    n_jacobians: int = 0  # Jacobian evaluations (each n + 1 right-hand sides, in n_rhs)

    @property
    def ok(self) -> bool:
        return self.status == dp.STATUS_SUCCESS

    @property
    def message(self) -> str:
        return dp.STATUS_MESSAGES[self.status]


def integrate(
    data: KernelData, scratch: Scratch, t0: float, y0: np.ndarray, t_eval: np.ndarray,
    options: SolverOptions, first_step: float = 0.0,
) -> Segment:  # fmt: skip
    """Python entry point of the compiled integrators (``options.method`` picks one).

    ``first_step`` [s], if positive, is the first trial step (pass ``h_next`` of the
    previous segment to continue a trajectory without a fresh start-up of the step size).
    """
    if options.method not in INTEGRATORS:
        raise ValueError(f"unknown integrator {options.method!r}; use one of {list(INTEGRATORS)}")
    compiled, _state = right_side(data, scratch)  # _state: the record ``compiled`` points to
    out = INTEGRATORS[options.method](
        compiled, float(t0), np.ascontiguousarray(y0, dtype=float),
        np.ascontiguousarray(t_eval, dtype=float), options.rtol, options.atol,
        options.max_step_s, options.max_steps, float(first_step),
    )  # fmt: skip
    return Segment(*out)
