"""Check the default knee against the calibration targets C1-C4 (README "Calibration").

Targets (Granados 2015, sections 5.4 and 5.5.3-5.5.4):
C1 static ankle reaction of the seated pinned-pinned equilibrium 78.5 N (+-1 %);
C2 ACL at 10 %: peak of the viscoelastic relative amplitude in 5-40 Hz at 37 Hz (+-2 Hz);
C3 ACL at 5 %: peak at about 32 Hz (+-2 Hz) and higher than at 10 %;
C4 intact: no resonance peak in 5-40 Hz.

Run with ``python -m kneesim.study.calibration [OUT.json]`` (``make calibration``).
A peak is an interior maximum of the relative amplitude on the frequency grid, located
between grid points by a parabola through the maximum and its neighbours.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)  # fmt: skip
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

C1_TARGET_N = 78.5
BAND_HZ = (5.0, 40.0)
#: Frequency grid of the check [Hz]: 1 Hz over the band of the thesis's Table 6.
GRID_HZ = np.arange(BAND_HZ[0], BAND_HZ[1] + 0.5, 1.0)
CONDITIONS = {"intact": {}, "ACL 10%": {"ACL": 0.10}, "ACL 5%": {"ACL": 0.05}}
#: Settings of each case: viscoelastic ligaments, default solver, up to 3 s to settle.
MAX_DURATION_S = 3.0


def interior_peak(freqs: np.ndarray, values: np.ndarray) -> tuple[float, float] | None:
    """Frequency and height of the highest interior maximum, parabola-refined, or None."""
    k = int(np.argmax(values))
    if k == 0 or k == len(values) - 1:
        return None
    f0, f1, f2 = freqs[k - 1 : k + 2]
    y0, y1, y2 = values[k - 1 : k + 2]
    # vertex of the parabola through three (not necessarily equally spaced) points
    denom = (f0 - f1) * (f0 - f2) * (f1 - f2)
    a = (f2 * (y1 - y0) + f1 * (y0 - y2) + f0 * (y2 - y1)) / denom
    b = (f2**2 * (y0 - y1) + f1**2 * (y2 - y0) + f0**2 * (y1 - y2)) / denom
    c = (f1 * f2 * (f1 - f2) * y0 + f2 * f0 * (f2 - f0) * y1 + f0 * f1 * (f0 - f1) * y2) / denom
    f_peak = -b / (2 * a)
    return float(f_peak), float(a * f_peak**2 + b * f_peak + c)


def frequency_response(knee: KneeModel, deficiencies: dict, freqs=GRID_HZ) -> np.ndarray:
    strengths = resolve_strengths(deficiencies)
    eq = solve_seated_equilibrium(knee, strengths)
    options = SolverOptions(rtol=1e-3, atol=1e-6, method="rosenbrock23")
    out = []
    for f in freqs:
        st = NervousLegSettings(float(f), table6_amplitude_m(f), max_duration_s=MAX_DURATION_S)
        out.append(run_nervous_leg(nervous_leg_model(knee, strengths, True, eq, st), eq, st,
                                   options).relative_amplitude)  # fmt: skip
    return np.array(out)


def check(knee: KneeModel) -> dict:
    eq = solve_seated_equilibrium(knee, resolve_strengths({}))
    report = {"C1_ankle_reaction_n": float(eq.ankle_reaction_n[1]), "C1_target_n": C1_TARGET_N}
    curves = {}
    for label, deficiencies in CONDITIONS.items():
        curves[label] = frequency_response(knee, deficiencies)
        peak = interior_peak(GRID_HZ, curves[label])
        report[f"peak_{label}"] = None if peak is None else {"frequency_hz": peak[0],
                                                             "relative_amplitude": peak[1]}
    report["grid_hz"] = GRID_HZ.tolist()
    report["relative_amplitude"] = {k: v.tolist() for k, v in curves.items()}
    return report


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("results/calibration.json")
    params, profiles, _ = load_parameter_set()
    report = check(build_knee_model(params, profiles))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps({k: v for k, v in report.items() if k.startswith(("C1", "peak"))}, indent=1))


if __name__ == "__main__":
    main()
