"""kneesim benchmarks (``make bench``): medians of repeated runs, printed and saved as JSON.

Measured on the default knee, each integrator at its default tolerances. Targets: the
right-hand side < 30 us per evaluation; a 1-s viscoelastic nervous-leg simulation at 40 Hz
< 0.3 s of wall time after compilation; a full knee extension (90 to 0 deg) < 10 s of wall
time. Timings are reported, never asserted (docs/speed.md has the figures).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from statistics import median

import numba
import numpy as np

from kneesim.config.scenario import DEFAULT_TOLERANCES
from kneesim.exercises.knee_extension import (
    KneeExtensionSettings,
    knee_extension_model,
    run_knee_extension,
    solve_extension_equilibrium,
)
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, run_nervous_leg
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import curve_overlap, rhs_into
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

REPEATS = 5
RHS_CALLS = 20_000
OUT = Path(__file__).resolve().parent.parent / "results" / "benchmarks.json"

COMPILE_SNIPPET = """
import time; t0 = time.perf_counter()
import numpy as np
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.config.scenario import DEFAULT_TOLERANCES
from kneesim.exercises.knee_extension import (
    KneeExtensionSettings,
    knee_extension_model,
    run_knee_extension,
    solve_extension_equilibrium,
)
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, run_nervous_leg
from kneesim.model.integrate import SolverOptions
p, prof, _ = load_parameter_set(); knee = build_knee_model(p, prof)
s = resolve_strengths({}); eq = solve_seated_equilibrium(knee, s)
st = NervousLegSettings(40.0, 0.625 / 1600, max_duration_s=0.05, min_periods=1)
for method in ("dopri5", "rosenbrock23"):
    run_nervous_leg(nervous_leg_model(knee, s, True, eq, st), eq, st,
                    SolverOptions(method=method))
print(time.perf_counter() - t0)
"""


@numba.njit
def _rhs_loop(data, scratch, y, out, n):
    for i in range(n):
        rhs_into(data, scratch, 1e-3 * i / n, y, out)


@numba.njit
def _contact_loop(data, pose_a, pose_b, regions, n):
    total = 0
    for _ in range(n):
        total += curve_overlap(data.contact_curves_a[0], pose_a, data.contact_curves_b[0], pose_b,
                               regions)  # fmt: skip
    return total


def first_use_seconds(cached: bool) -> float:
    """Start-up to a first short run, in a fresh process, with or without a numba cache."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if not cached:
            env["NUMBA_CACHE_DIR"] = cache
        out = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET], env=env, check=True,
                             capture_output=True, text=True)  # fmt: skip
    return float(out.stdout.strip().splitlines()[-1])


def timed(fn, repeats=REPEATS):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return median(times)


def extension_figures(knee, strengths, figures: dict[str, float]) -> None:
    """Knee extension: three-body RHS and full 90-0 deg extension wall time."""
    settings = KneeExtensionSettings()
    eq = solve_extension_equilibrium(knee, strengths, settings)
    for visco, label in ((True, "viscoelastic"), (False, "elastic")):
        m = knee_extension_model(knee, strengths, visco, eq, settings)
        if visco:
            sc = m.scratch()
            y = initial_state(m, {"femur": eq.femur_pose, "tibia": eq.tibia_pose,
                                  "patella": eq.patella_pose})  # fmt: skip
            out = np.empty_like(y)
            _rhs_loop(m.data, sc, y, out, 10)
            figures["extension_rhs_in_compiled_loop_us"] = timed(
                lambda m=m, sc=sc, y=y, out=out: _rhs_loop(m.data, sc, y, out, RHS_CALLS)
            ) / RHS_CALLS * 1e6
        options = SolverOptions(rtol=1e-6, atol=1e-9, method="dopri5")
        run_knee_extension(m, eq, settings, options)
        figures[f"full_extension_{label}_dopri5_s"] = timed(
            lambda m=m, o=options: run_knee_extension(m, eq, settings, o), repeats=3)


def main() -> None:
    params, profiles, _ = load_parameter_set()
    knee = build_knee_model(params, profiles)
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    figures: dict[str, float] = {}

    figures["first_use_without_cache_s"] = first_use_seconds(cached=False)
    figures["first_use_with_cache_s"] = first_use_seconds(cached=True)

    st = NervousLegSettings(40.0, 0.625 / 40.0**2, steady_rtol=0.0, min_periods=40,
                            max_duration_s=1.0)  # fmt: skip
    model = nervous_leg_model(knee, strengths, True, eq, st)
    scratch = model.scratch()
    y = initial_state(model, {"femur": eq.femur_pose, "tibia": eq.tibia_pose})
    out = np.empty_like(y)
    _rhs_loop(model.data, scratch, y, out, 10)
    figures["rhs_in_compiled_loop_us"] = timed(
        lambda: _rhs_loop(model.data, scratch, y, out, RHS_CALLS)) / RHS_CALLS * 1e6
    figures["rhs_from_python_us"] = timed(
        lambda: [rhs_into(model.data, scratch, 0.0, y, out) for _ in range(2000)]) / 2000 * 1e6
    pose_a, pose_b = scratch.pose[0].copy(), scratch.pose[1].copy()
    _contact_loop(model.data, pose_a, pose_b, scratch.regions, 10)
    figures["contact_overlap_us"] = timed(
        lambda: _contact_loop(model.data, pose_a, pose_b, scratch.regions, RHS_CALLS)
    ) / RHS_CALLS * 1e6

    for visco, label in ((True, "viscoelastic"), (False, "elastic")):
        m = nervous_leg_model(knee, strengths, visco, eq, st)
        for method in ("rosenbrock23", "dopri5"):
            rtol, atol = DEFAULT_TOLERANCES[method]
            options = SolverOptions(rtol=rtol, atol=atol, method=method)
            run_nervous_leg(m, eq, st, options)
            figures[f"sim_1s_40Hz_{label}_{method}_s"] = timed(
                lambda m=m, o=options: run_nervous_leg(m, eq, st, o), repeats=3)
    extension_figures(knee, strengths, figures)
    for method in ("rosenbrock23", "dopri5"):
        rtol, atol = DEFAULT_TOLERANCES[method]
        seg = integrate(model.data, scratch, 0.0, y, np.array([1.0]),
                        SolverOptions(rtol=rtol, atol=atol, method=method))  # fmt: skip
        figures[f"steps_1s_40Hz_viscoelastic_{method}"] = seg.n_accepted

    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(figures, indent=1) + "\n")
    width = max(map(len, figures))
    for key, value in figures.items():
        print(f"{key:<{width}}  {value:10.4g}")
    print(f"(saved to {OUT})")


if __name__ == "__main__":
    main()
