"""kneesim benchmarks (``make bench``): medians of repeated runs, printed and saved as JSON.

Measured on the default knee, each integrator at its default tolerances: the right-hand
side, 1 s of the nervous leg at 40 Hz, the knee extension, first use with and without a
numba cache, the side-by-side comparison with scipy's ``solve_ivp`` on the same compiled
right-hand side (``benchmarks/side_by_side.py``) and the full thesis grid on 2 workers
(``benchmarks/bench_sweep.py``, in a subprocess). The end of the output compares the
figures with the speed targets (docs/speed.md). Timings are reported, never asserted.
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
from kneesim.forces.contact import overlap_regions_into
from kneesim.model.assemble import initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import derivative_into, rhs, right_side
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

sys.path.insert(0, str(Path(__file__).resolve().parent))
from side_by_side import print_rows, side_by_side  # noqa: E402

REPEATS = 5
RHS_CALLS = 20_000
OUT = Path(__file__).resolve().parent.parent / "results" / "benchmarks.json"
BENCH_SWEEP = Path(__file__).resolve().parent / "bench_sweep.py"
#: The speed targets: (figure, target, unit); a ratio target is a minimum, the others maxima.
TARGETS = (
    ("sweep_192_cases_2_workers_s", 5.0, "s"),
    ("sim_1s_40Hz_viscoelastic_fastest_s", 0.030, "s"),
    ("scipy_fastest_over_kneesim_fastest", 10.0, "x (at least)"),
    ("first_use_without_cache_s", 15.0, "s"),
)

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
t1 = time.perf_counter()
run_nervous_leg(nervous_leg_model(knee, s, True, eq, st), eq, st,
                SolverOptions(method="ros34pw2"))
print(time.perf_counter() - t1)
"""


@numba.njit
def _rhs_loop_compiled(rhs, y, out, n):
    for i in range(n):
        derivative_into(rhs, 1e-3 * i / n, y, out)


def _rhs_loop(data, scratch, y, out, n):
    """``n`` right-hand sides in a compiled loop, called as the integrators call them."""
    compiled, _state = right_side(data, scratch)
    _rhs_loop_compiled(compiled, y, out, n)


@numba.njit
def _contact_loop(data, pose_a, pose_b, scratch, n):
    total = 0
    for _ in range(n):
        total += overlap_regions_into(data.contact_curves_a[0], pose_a, data.contact_curves_b[0],
                                      pose_b, scratch.regions, scratch.intersections,
                                      scratch.candidates)  # fmt: skip
    return total


def first_use_seconds(cached: bool) -> tuple[float, float]:
    """Start-up to a first short run, in a fresh process, with or without a numba cache:
    with dopri5 and rosenbrock23, then the extra time of a first ros34pw2 run."""
    env = dict(os.environ)
    with tempfile.TemporaryDirectory() as cache:
        if not cached:
            env["NUMBA_CACHE_DIR"] = cache
        out = subprocess.run([sys.executable, "-c", COMPILE_SNIPPET], env=env, check=True,
                             capture_output=True, text=True)  # fmt: skip
    lines = out.stdout.strip().splitlines()
    return float(lines[-2]), float(lines[-1])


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

    figures["first_use_without_cache_s"], figures["first_use_ros34pw2_extra_without_cache_s"] = (
        first_use_seconds(cached=False))
    figures["first_use_with_cache_s"], figures["first_use_ros34pw2_extra_with_cache_s"] = (
        first_use_seconds(cached=True))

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
        lambda: [rhs(model.data, scratch, 0.0, y) for _ in range(2000)]) / 2000 * 1e6
    pose_a, pose_b = scratch.pose[0].copy(), scratch.pose[1].copy()
    _contact_loop(model.data, pose_a, pose_b, scratch, 10)
    figures["contact_overlap_us"] = timed(
        lambda: _contact_loop(model.data, pose_a, pose_b, scratch, RHS_CALLS)
    ) / RHS_CALLS * 1e6

    for visco, label in ((True, "viscoelastic"), (False, "elastic")):
        m = nervous_leg_model(knee, strengths, visco, eq, st)
        for method in ("rosenbrock23", "dopri5", "ros34pw2"):
            rtol, atol = DEFAULT_TOLERANCES[method][label]
            options = SolverOptions(rtol=rtol, atol=atol, method=method)
            run_nervous_leg(m, eq, st, options)
            figures[f"sim_1s_40Hz_{label}_{method}_s"] = timed(
                lambda m=m, o=options: run_nervous_leg(m, eq, st, o), repeats=3)
    extension_figures(knee, strengths, figures)
    for method in ("rosenbrock23", "dopri5", "ros34pw2"):
        rtol, atol = DEFAULT_TOLERANCES[method]["viscoelastic"]
        seg = integrate(model.data, scratch, 0.0, y, np.array([1.0]),
                        SolverOptions(rtol=rtol, atol=atol, method=method))  # fmt: skip
        figures[f"steps_1s_40Hz_viscoelastic_{method}"] = seg.n_accepted

    figures["sim_1s_40Hz_viscoelastic_fastest_s"] = min(
        figures[f"sim_1s_40Hz_viscoelastic_{m}_s"] for m in ("rosenbrock23", "dopri5", "ros34pw2"))
    rows = side_by_side()
    print_rows(rows)
    for r in rows:
        key = f"side_by_side_{r['library']}_{r['method']}_rtol_{r['rtol']:g}"
        figures[f"{key}_s"] = r["wall_s"]
        figures[f"{key}_n_rhs"] = r["n_rhs"]
        figures[f"{key}_error"] = r["error"]
    figures["scipy_fastest_over_kneesim_fastest"] = min(
        r["ratio_to_kneesim_fastest"] for r in rows if r["library"] == "scipy")
    figures.update(sweep_figures())

    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(figures, indent=1) + "\n")
    width = max(map(len, figures))
    for key, value in figures.items():
        print(f"{key:<{width}}  {value:10.4g}")
    print("targets:")
    for key, target, unit in TARGETS:
        value = figures[key]
        met = value >= target if unit.startswith("x") else value <= target
        print(f"  {key:<{width}}  {value:10.4g}  target {target:g} {unit}: "
              f"{'met' if met else 'missed'}")  # fmt: skip
    print(f"(saved to {OUT})")


def sweep_figures() -> dict[str, float]:
    """The full thesis grid on 2 workers, with the cache the runs above have filled."""
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, str(BENCH_SWEEP), "-o", str(Path(tmp) / "grid.h5")],
                             check=True, capture_output=True, text=True)  # fmt: skip
    report = json.loads(out.stdout.strip().splitlines()[-1])
    return {"sweep_192_cases_2_workers_s": report["wall_time_s"],
            "sweep_sum_case_wall_time_s": report["sum_case_wall_time_s"],
            "sweep_elastic_case_time_s": report["sum_case_wall_time_elastic_s"],
            "sweep_viscoelastic_case_time_s": report["sum_case_wall_time_viscoelastic_s"],
            "sweep_not_steady": report["not_steady"]}  # fmt: skip


if __name__ == "__main__":
    main()
