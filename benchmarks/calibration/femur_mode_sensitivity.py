"""Sensitivity of the nervous-leg femur mode to the calibratable estimates.

For each variant (a set of dotted parameter overrides of the default knee) the seated
equilibrium is solved and the elastic nervous-leg model (femur pinned at the hip, tibia
pinned at the ankle, Granados 2015 section 5.4) linearised about it, intact, ACL 10 % and
ACL 5 % (``kneesim.exercises.nervous_leg.nervous_leg_modes``). The femur mode is the
oscillatory mode whose shape is femur-dominated. Prints one JSON line per variant (and
appends it to ``--out``); a few seconds per variant.

    .venv/bin/python benchmarks/calibration/femur_mode_sensitivity.py --preset ranges \
        --out results/femur_mode.jsonl

``--preset ranges`` runs each estimate at the ends of its allowed range (docs/calibration.md,
"C2 and C3"), ``--preset combined`` them together and the thigh-inertia variants;
``--set KEY=VALUE`` (repeatable) runs one variant with those overrides.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from jsonl import emit  # noqa: E402 - the calibration scripts' output

from kneesim.config.settings import parse_settings
from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises.nervous_leg import nervous_leg_modes
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import data_path, load_parameter_set
from kneesim.parameters.lenhart2015 import mapped_fibres

CONDITIONS = {"intact": {}, "ACL 10%": {"ACL": 0.10}, "ACL 5%": {"ACL": 0.05}}
#: Cartilage contact stiffness range [N/m^2] (reference parameters.md section 4, derived
#: from the lenhart2015 cartilage: E = 5 MPa, nu = 0.45, h = 3-6 mm, width 20-60 mm).
CONTACT_RANGE_N_PER_M2 = (0.6e8, 4.0e8)
#: Reference-strain allowance about the mapped lenhart2015 value [-] (the calibration rule).
REFERENCE_STRAIN_ALLOWANCE = 0.03
#: Published stiffness spread per fibre [N per unit strain]: lenhart2015 bundle sums,
#: AnyBody AMMR KneeSimulator and J Exp Orthop 2022 Table 2 (reference parameters.md
#: section 1), lowest and highest of the matching bundles.
STIFFNESS_SPREAD_N = {
    "ACLant": (4920, 5000), "ACLpos": (4920, 5000), "PCLant": (4500, 9000),
    "PCLpos": (1500, 9000), "LCL": (2000, 4000), "MCLant": (2750, 3000),
    "MCLdeep": (1000, 2500), "MCLoblq": (2500, 2750), "PSCAPmed": (1000, 2500),
    "PSCAPlat": (1000, 2500),
}  # fmt: skip
#: Body masses of the C1 sensitivity [kg] (C1 fixes 75.5 kg; the others break C1).
BODY_MASS_KG = (60.0, 90.0)


def femur_modes(overrides: dict) -> dict:
    """Femur- and tibia-mode frequencies [Hz] per condition for one variant."""
    params, profiles, _ = load_parameter_set(overrides=overrides, source="sensitivity")
    knee = build_knee_model(params, profiles)
    out = {}
    for label, deficiencies in CONDITIONS.items():
        strengths = resolve_strengths(deficiencies)
        try:
            eq = solve_seated_equilibrium(knee, strengths)
            modes = nervous_leg_modes(knee, strengths, False, eq).oscillatory_modes
        except SolverFailure as exc:
            out[label] = {"error": str(exc)[:200]}
            continue
        by_body = {}
        for mode in modes:
            coordinate = max(mode.shape, key=mode.shape.get)  # e.g. "femur_theta"
            body = "femur" if coordinate.startswith("femur") else "tibia"
            by_body.setdefault(body, mode.natural_frequency_hz)
        out[label] = {"femur_hz": by_body.get("femur"), "tibia_hz": by_body.get("tibia"),
                      "contact_n": float(abs(complex(*eq.contact_force_n))),
                      "ankle_reaction_n": float(eq.ankle_reaction_n[1])}  # fmt: skip
    return out


def preset_ranges() -> list[tuple[str, dict]]:
    """Each estimate at the ends of its allowed range, one at a time."""
    variants = [("default", {})]
    for value in CONTACT_RANGE_N_PER_M2:
        variants.append((f"contact {value:.2g}",
                         {"contact.tibiofemoral.stiffness_n_per_m2": value,
                          "contact.patellofemoral.stiffness_n_per_m2": value}))  # fmt: skip
    for name, fibre in mapped_fibres(data_path("lenhart2015_ligaments.csv")).items():
        for sign in (-1, 1):
            value = round(fibre.reference_strain + sign * REFERENCE_STRAIN_ALLOWANCE, 4)
            variants.append((f"{name} eps_ref {value:+.4f}",
                             {f"ligaments.fibres.{name}.reference_strain": value}))
    for name, (low, high) in STIFFNESS_SPREAD_N.items():
        for value in (low, high):
            variants.append((f"{name} k {value}",
                             {f"ligaments.fibres.{name}.stiffness_n": value}))
    for mass in BODY_MASS_KG:
        variants.append((f"body mass {mass:g} kg", {"body.mass_kg": mass}))
    return variants


#: The estimates that each lowered the ACL 5 % femur mode (``--preset ranges``), together.
SOFTEST_IN_RANGE = {
    "ligaments.fibres.ACLant.reference_strain": -0.1417,
    "ligaments.fibres.PCLpos.reference_strain": -0.1240,
    "ligaments.fibres.MCLdeep.reference_strain": -0.0140,
    "ligaments.fibres.MCLdeep.stiffness_n": 1000,
}  # fmt: skip
#: Thigh segment of de Leva 1996 (male, HJC-KJC: mass 0.1416 M, CoM 0.4095 L, Rg 0.329 L;
#: reference parameters.md section 3), and a uniform rod with its CoM at mid-length, the
#: form of the thesis's hip-pin constraint (Eq. 52: V_x = (l_f / 2) omega cos theta).
THIGH_DE_LEVA = {"segments.femur.mass_fraction": 0.1416,
                 "segments.femur.com_fraction_from_proximal": 0.4095,
                 "segments.femur.radius_of_gyration_fraction": 0.329}  # fmt: skip
THIGH_UNIFORM_ROD = {"segments.femur.com_fraction_from_proximal": 0.5,
                     "segments.femur.radius_of_gyration_fraction": round(12**-0.5, 4)}  # fmt: skip


def preset_combined() -> list[tuple[str, dict]]:
    """The in-range estimates together, the thigh's inertia sources, and (outside the
    allowed range, to show what the thesis's frequencies would need) softer cartilage."""
    return [
        ("softest in range", SOFTEST_IN_RANGE),
        ("softest in range, 90 kg", {**SOFTEST_IN_RANGE, "body.mass_kg": 90.0}),
        ("thigh de Leva 1996", THIGH_DE_LEVA),
        ("thigh uniform rod (thesis Eq. 52)", THIGH_UNIFORM_ROD),
        ("softest, de Leva thigh, 90 kg",
         {**SOFTEST_IN_RANGE, **THIGH_DE_LEVA, "body.mass_kg": 90.0}),
        *[(f"contact {value:.2g} (outside the range)",
           {"contact.tibiofemoral.stiffness_n_per_m2": value}) for value in (1.5e7, 6e6, 3e6)],
    ]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=["ranges", "combined"], default=None)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--label", default="custom")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    presets = {"ranges": preset_ranges, "combined": preset_combined}
    variants = presets[args.preset]() if args.preset else []
    if args.set:
        variants.append((args.label, dict(parse_settings(args.set))))
    for label, overrides in variants:
        start = time.perf_counter()
        try:
            result = femur_modes(overrides)
        except KneesimUserError as exc:
            result = {"error": str(exc)}
        emit({"variant": label, "overrides": overrides, "modes": result,
              "seconds": round(time.perf_counter() - start, 1)}, args.out)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
