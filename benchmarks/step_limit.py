"""What limits dopri5's step in 1 s of the viscoelastic nervous leg at 40 Hz.

The strain-rate factor ``alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3`` (thesis Eq. 41) makes each
taut fibre's force depend on its lengthening rate, ``dF/dv = F_el alpha'(r) / L0``: a viscous
damper whose coefficient grows with the fibre's force. An explicit method is stable only for
steps below about ``3.3 / lambda`` (dopri5's stability boundary on the negative real axis),
``lambda`` the damper's rate over the bones' inertia; when that bound is below the step the
accuracy asks for, the run takes more steps than a rate-independent one.

This script runs the benchmark case of ``run_benchmarks.py`` (default knee, intact, 40 Hz,
Table 6 amplitude, dopri5 at the viscoelastic default tolerance) with the shipped factor,
with the factor held constant (``C1 = C2 = C3 = 0``, so no rate dependence and no clipping
kinks) and with linear factors of growing slope ``C1`` (clipped to the fitted range like the
shipped one), and prints accepted and rejected steps and right-hand-side evaluations.
Usage: ``python benchmarks/step_limit.py``; figures go to stdout (docs/speed.md).
"""

from __future__ import annotations

import time

import numpy as np

from kneesim.config.scenario import DEFAULT_TOLERANCES
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

FREQUENCY_HZ = 40.0
DURATION_S = 1.0
#: Largest step [s]: the default (1 ms) and a looser one that does not bind.
MAX_STEPS_S = (1e-3, 1e-2)
#: Slopes C1 [s] of the linear factors, up to the shipped factor's 1.99 s at r = 0.
LINEAR_SLOPES_S = (0.3, 1.0, 2.0)


def variants(shipped: list[float]) -> list[tuple[str, list[float]]]:
    """(label, C0..C3) of each factor; the linear ones keep the shipped alpha at r = 0."""
    out = [("shipped alpha(r)", shipped), ("alpha constant (C0 only)", [shipped[0], 0, 0, 0])]
    out += [(f"linear, C1 = {c1:g} s", [shipped[0], c1, 0.0, 0.0]) for c1 in LINEAR_SLOPES_S]
    return out


def run(coefficients: list[float], max_step_s: float) -> tuple[int, int, int, float]:
    """Accepted and rejected steps, evaluations and wall time [s] of the benchmark case."""
    params, profiles, _ = load_parameter_set(
        overrides={"viscoelastic.coefficients": coefficients})
    knee = build_knee_model(params, profiles)
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    settings = NervousLegSettings(FREQUENCY_HZ, 0.625 / FREQUENCY_HZ**2, steady_rtol=0.0,
                                  min_periods=40, max_duration_s=DURATION_S)  # fmt: skip
    model = nervous_leg_model(knee, strengths, True, eq, settings)
    scratch = model.scratch()
    y = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    rtol, atol = DEFAULT_TOLERANCES["dopri5"]["viscoelastic"]
    options = SolverOptions(rtol=rtol, atol=atol, method="dopri5", max_step_s=max_step_s)
    end = np.array([DURATION_S])
    integrate(model.data, scratch, 0.0, y, end, options)  # compile, warm
    start = time.perf_counter()
    seg = integrate(model.data, scratch, 0.0, y, end, options)
    return seg.n_accepted, seg.n_rejected, seg.n_rhs, time.perf_counter() - start


def main() -> None:
    params, _, _ = load_parameter_set()
    shipped = list(params.viscoelastic.coefficients)
    print(f"{'factor':<28} {'max step':>9} {'accepted':>9} {'rejected':>9} {'evals':>7} "
          f"{'ms':>6}")  # fmt: skip
    for label, coefficients in variants(shipped):
        for max_step_s in MAX_STEPS_S:
            accepted, rejected, n_rhs, wall_s = run(coefficients, max_step_s)
            print(f"{label:<28} {max_step_s * 1e3:>6.0f} ms {accepted:>9} {rejected:>9} "
                  f"{n_rhs:>7} {wall_s * 1e3:>6.1f}")  # fmt: skip


if __name__ == "__main__":
    main()
