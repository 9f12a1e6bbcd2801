"""Would a compliant hip lower the nervous-leg femur mode? A lumped two-degree-of-freedom check.

The nervous-leg model pins the femur at the hip (Granados 2015, Eq. 52 and section 5.4). In
a seated person the femoral head sits in the pelvis, and the pelvis with the trunk rests on
the seat through the buttocks' soft tissue. This script asks whether that series compliance
could bring the femur mode (67-79 Hz on the default knee, ``kneesim modes``) down to the
thesis's 32-37 Hz (calibration targets C2, C3).

For each condition the seated equilibrium is solved and the elastic nervous-leg model
linearised (``nervous_leg_modes``): its femur mode ``f_pin`` gives the knee's stiffness
against the thigh's rotation about the hip, ``k_theta = (2 pi f_pin)^2 I_hip`` [N m/rad],
lumped as a vertical spring ``K = k_theta / L^2`` [N/m] at the knee centre, ``L`` from the
hip. The hip is then freed vertically (coordinate ``z``) and carried by the upper body (mass
``M``) on a seat spring of stiffness ``k_s = M (2 pi f_s)^2``, the seated body's vertical
resonance ``f_s``. With the thigh's rotation ``phi`` (small), its mass ``m``, CoM at ``a``
from the hip and inertia ``I_G`` about the CoM::

    mass      [[m + M, m a], [m a, m a^2 + I_G]]
    stiffness [[k_s + K, K L], [K L, K L^2]]      (knee displacement z + L phi)

and the femur mode is the upper root of the generalised eigenproblem. The massless limit
(``M`` -> 0, the 5 Hz seat spring kept) is the hip on a soft support alone.

    .venv/bin/python benchmarks/calibration/hip_compliance.py

Sources: upper-body mass, head, arms and trunk 0.678 of body mass (Winter 2009, Biomechanics
and Motor Control of Human Movement, 4th ed., Table 4.1); seated whole-body vertical
resonance 4-6 Hz (Fairley and Griffin 1989, J Biomech 22:81, "The apparent mass of the
seated human body: vertical vibration").
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import eigh

from kneesim.exercises.nervous_leg import nervous_leg_modes
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.knee import KneeModel, build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

CONDITIONS = {"intact": {}, "ACL 10%": {"ACL": 0.10}, "ACL 5%": {"ACL": 0.05}}
UPPER_BODY_MASS_FRACTION = 0.678
"""Head, arms and trunk over body mass [-] (Winter 2009, Table 4.1)."""
SEAT_RESONANCES_HZ = (4.0, 5.0, 6.0)
"""Seated whole-body vertical resonance [Hz] (Fairley and Griffin 1989: 4-6 Hz)."""
MASSLESS_LIMIT_SEAT_HZ = 5.0
"""The massless limit keeps the seat spring of this resonance and drops the upper body [Hz]."""


def thigh(knee: KneeModel) -> tuple[float, float, float, float]:
    """Thigh mass [kg], hip-to-CoM and hip-to-knee distances [m], inertia about the CoM."""
    femur = knee.bodies["femur"]
    hip = femur.landmarks_m["hip"]
    a = float(np.hypot(*(femur.com_m - hip)))
    length = float(np.hypot(*(femur.landmarks_m["knee_centre"] - hip)))
    return femur.mass_kg, a, length, femur.inertia_kg_m2


def femur_mode_hz(m, a, length, inertia, knee_stiffness, upper_mass, seat_stiffness) -> float:
    """Femur mode [Hz] of the lumped model with the hip on the seat (module docstring)."""
    mass = np.array([[m + upper_mass, m * a], [m * a, m * a * a + inertia]])
    stiffness = np.array([[seat_stiffness + knee_stiffness, knee_stiffness * length],
                          [knee_stiffness * length, knee_stiffness * length**2]])  # fmt: skip
    return float(np.sqrt(eigh(stiffness, mass, eigvals_only=True)[-1]) / (2 * np.pi))


def main() -> None:
    params, profiles, _ = load_parameter_set()
    knee = build_knee_model(params, profiles)
    m, a, length, inertia = thigh(knee)
    inertia_hip = inertia + m * a * a
    upper_mass = UPPER_BODY_MASS_FRACTION * params.body.mass_kg
    print(f"thigh {m:.2f} kg, CoM {a * 1e3:.0f} mm and knee {length * 1e3:.0f} mm from the "
          f"hip, I_hip {inertia_hip:.3f} kg m^2; upper body {upper_mass:.1f} kg")  # fmt: skip
    header = ["condition", "pinned hip (kneesim)", "K at the knee [N/m]"]
    header += [f"seat {f:g} Hz" for f in SEAT_RESONANCES_HZ] + ["massless soft hip"]
    print(" | ".join(header))
    for label, deficiencies in CONDITIONS.items():
        strengths = resolve_strengths(deficiencies)
        eq = solve_seated_equilibrium(knee, strengths)
        modes = nervous_leg_modes(knee, strengths, False, eq).oscillatory_modes
        f_pin = next(mode.natural_frequency_hz for mode in modes
                     if max(mode.shape, key=mode.shape.get).startswith("femur"))  # fmt: skip
        knee_stiffness = (2 * np.pi * f_pin) ** 2 * inertia_hip / length**2
        seats = [(upper_mass, upper_mass * (2 * np.pi * f) ** 2) for f in SEAT_RESONANCES_HZ]
        seats.append((0.0, upper_mass * (2 * np.pi * MASSLESS_LIMIT_SEAT_HZ) ** 2))
        row = [label, f"{f_pin:.1f}", f"{knee_stiffness:.3g}"]
        row += [f"{femur_mode_hz(m, a, length, inertia, knee_stiffness, *seat):.1f}"
                for seat in seats]  # fmt: skip
        print(" | ".join(row))


if __name__ == "__main__":
    main()
