"""Side by side: kneesim's compiled integrators against scipy's ``solve_ivp`` on one case.

    .venv/bin/python benchmarks/side_by_side.py

The case: 1 s of the viscoelastic nervous leg at 40 Hz (thesis Table 6 amplitude), intact
default knee (parameter set ``lenhart2015``), from the seated equilibrium. Every integrator
solves the same compiled right-hand side (``kneesim.model.kernel._evaluate``: kneesim's
loops call it through its address, scipy through ``kneesim.model.kernel.rhs`` from Python)
at the same tolerances (the default pair of the default method: rtol 1e-6, atol 1e-9), in
one process, one after the other, and reports its wall time (median of repeats, after a
warm-up), the right-hand-side evaluations (counted by a wrapper for scipy, so the
finite-difference Jacobians of BDF, Radau and LSODA are included), the relative amplitude
of the last period (half peak-to-peak of the femur's vertical motion over the ankle
amplitude, as the nervous-leg exercise reports it), its error against a DOP853 reference
at rtol 1e-10, and the time ratio to kneesim's fastest at the same tolerances. kneesim's
integrators whose default tolerances differ are run once more at those (rows marked
"default"; not used for the ratio). Timings are reported, never asserted.
"""

from __future__ import annotations

import time
from statistics import median

import numpy as np
from scipy.integrate import solve_ivp

from kneesim.analysis.steady_state import half_peak_to_peak
from kneesim.config.scenario import DEFAULT_TOLERANCES
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, table6_amplitude_m
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import INTEGRATORS, SolverOptions, integrate
from kneesim.model.kernel import rhs
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.model.record import record_poses
from kneesim.parameters import load_parameter_set

FREQUENCY_HZ = 40.0
DURATION_S = 1.0
RTOL, ATOL = 1e-6, 1e-9  # the default tolerances of kneesim's default method (dopri5)
REFERENCE_RTOL, REFERENCE_ATOL = 1e-10, 1e-13
SAMPLES_PER_PERIOD = 100  # the exercise's default output sampling
KNEESIM_REPEATS = 5
SCIPY_REPEATS = 1  # scipy runs take seconds each on this case
SCIPY_METHODS = ("LSODA", "BDF", "Radau", "RK45", "DOP853")


def build_case():
    """Model, start state and the sample times of the last period."""
    params, profiles, _ = load_parameter_set()
    knee = build_knee_model(params, profiles)
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = NervousLegSettings(FREQUENCY_HZ, table6_amplitude_m(FREQUENCY_HZ))
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    y0 = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    period = 1.0 / FREQUENCY_HZ
    n_periods = round(DURATION_S / period)
    t_last = (n_periods - 1 + np.arange(1, SAMPLES_PER_PERIOD + 1) / SAMPLES_PER_PERIOD) * period
    return model, settings, y0, t_last


def relative_amplitude(model, settings, t_last, states) -> float:
    """Half peak-to-peak of the femur's vertical CoM motion over the ankle amplitude [-]."""
    femur = model.body_names.index("femur")
    pose = record_poses(model.data, model.scratch(), t_last, np.ascontiguousarray(states))
    return half_peak_to_peak(pose[:, femur, 1]) / settings.amplitude_m


def run_scipy(model, y0, t_last, method, rtol, atol):
    """One ``solve_ivp`` run; returns (states at t_last, RHS evaluations, status message)."""
    scratch = model.scratch()
    calls = [0]

    def fun(t, y):
        calls[0] += 1
        return rhs(model.data, scratch, t, y)

    sol = solve_ivp(fun, (0.0, t_last[-1]), y0, method=method, t_eval=t_last, rtol=rtol,
                    atol=atol)  # fmt: skip
    return sol.y.T, calls[0], sol.message


def run_kneesim(model, y0, t_last, method, rtol, atol):
    seg = integrate(model.data, model.scratch(), 0.0, y0, t_last,
                    SolverOptions(rtol=rtol, atol=atol, method=method))  # fmt: skip
    return seg.samples, seg.n_rhs, seg.message


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return median(times), out


def side_by_side() -> list[dict]:
    """Rows of (integrator, wall time, RHS evaluations, relative amplitude, error, ratio)."""
    model, settings, y0, t_last = build_case()
    ref_states, _, _ = run_scipy(model, y0, t_last, "DOP853", REFERENCE_RTOL, REFERENCE_ATOL)
    reference = relative_amplitude(model, settings, t_last, ref_states)
    rows = []
    candidates = [("kneesim", m, run_kneesim, KNEESIM_REPEATS, RTOL, ATOL) for m in INTEGRATORS]
    candidates += [("scipy", m, run_scipy, SCIPY_REPEATS, RTOL, ATOL) for m in SCIPY_METHODS]
    defaults = {m: DEFAULT_TOLERANCES[m]["viscoelastic"] for m in INTEGRATORS}
    candidates += [("kneesim", m, run_kneesim, KNEESIM_REPEATS, *defaults[m])
                   for m in INTEGRATORS if defaults[m] != (RTOL, ATOL)]  # fmt: skip
    for library, method, runner, repeats, rtol, atol in candidates:
        runner(model, y0, t_last[:1] * 0.01, method, rtol, atol)  # warm-up (compilation)
        wall, (states, n_rhs, message) = timed(
            lambda r=runner, m=method, rt=rtol, at=atol: r(model, y0, t_last, m, rt, at), repeats)
        rel = relative_amplitude(model, settings, t_last, states)
        rows.append({"library": library, "method": method, "rtol": rtol, "wall_s": wall,
                     "n_rhs": n_rhs, "relative_amplitude": rel,
                     "error": abs(rel / reference - 1.0), "message": message})  # fmt: skip
    fastest = min(r["wall_s"] for r in rows if r["library"] == "kneesim" and r["rtol"] == RTOL)
    for r in rows:
        r["ratio_to_kneesim_fastest"] = r["wall_s"] / fastest
    return rows


def print_rows(rows: list[dict]) -> None:
    print(f"1 s viscoelastic nervous leg at {FREQUENCY_HZ:g} Hz, default knee, "
          f"rtol {RTOL:g}, atol {ATOL:g}; reference DOP853 at rtol {REFERENCE_RTOL:g}")
    print(f"{'integrator':<44} {'wall [s]':>9} {'RHS evals':>10} {'rel. ampl.':>11} "
          f"{'rel. error':>10} {'x kneesim':>9}")  # fmt: skip
    for r in rows:
        label = f"{r['library']} {r['method']}" + (
            f" (default rtol {r['rtol']:g})" if r["rtol"] != RTOL else "")
        print(f"{label:<44} {r['wall_s']:9.4f} {r['n_rhs']:10d} "
              f"{r['relative_amplitude']:11.6f} {r['error']:10.2e} "
              f"{r['ratio_to_kneesim_fastest']:9.1f}")  # fmt: skip
    scipy_best = min((r for r in rows if r["library"] == "scipy"), key=lambda r: r["wall_s"])
    print(f"scipy's fastest ({scipy_best['method']}) / kneesim's fastest at rtol {RTOL:g}: "
          f"{scipy_best['ratio_to_kneesim_fastest']:.1f}")


if __name__ == "__main__":
    print_rows(side_by_side())
