"""Fibre strain rates reached by the exercises, and the share the strain-rate factor clips.

    .venv/bin/python benchmarks/strain_rates.py nervous-leg [--set lenhart2015]
        [--frequencies 5 10 20 40] [--conditions intact ACL5] [--max-duration 3]
        [--law FILE.yaml] [-o rates.json]
    .venv/bin/python benchmarks/strain_rates.py extension SCENARIO.yaml [--law FILE.yaml]

``nervous-leg`` runs the viscoelastic nervous-leg test (Table 6 amplitudes, seated
equilibrium at 90 deg, rosenbrock23 with the settings of ``kneesim check``) at each
frequency and condition; ``extension`` runs a knee-extension scenario. Both print, per run
and pooled per condition, the quantiles of the signed fibre strain rate [1/s] over all
samples and fibres (the patellar tendon excluded), those of the taut fibres only (elastic
force > 0; the factor multiplies zero otherwise), the clipped fraction the kernel recorded
and the relative amplitude. ``--law`` replaces the parameter set's ``viscoelastic`` block by
the one in FILE (a YAML mapping with ``coefficients``, ``strain_rate_min_per_s``,
``strain_rate_max_per_s``, ``source``), to measure a candidate law before it is shipped.
Not part of the test suite: one case takes about a minute on a shared 2-core machine.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml

from kneesim.analysis.strain_rates import strain_rate_quantiles
from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import FIB_CLIPPED, FIB_ELASTIC, FIB_STRAIN_RATE
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set, parameter_set_path
from kneesim.study.check import NERVOUS_LEG_MAX_DURATION_S

CONDITIONS = {"intact": {}, "ACL5": {"ACL": 0.05}, "ACL10": {"ACL": 0.10}}
"""Deficiency of each condition name (strength fractions, as in ``kneesim check``)."""

TABLE6_FREQUENCIES_HZ = (5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
"""Default excitation frequencies [Hz], 5-40 Hz as in thesis Table 6."""

CHECK_SOLVER = SolverOptions(rtol=1e-3, atol=1e-6, method="rosenbrock23")
"""Solver settings of the nervous-leg part of ``kneesim check``."""


def _overrides(law_file: Path | None) -> dict:
    if law_file is None:
        return {}
    law = yaml.safe_load(law_file.read_text(encoding="utf-8"))
    return {f"viscoelastic.{key}": value for key, value in law.items()}


def _fibre_summary(fibre: np.ndarray, n_fibres: int) -> dict:
    rate = fibre[:, :n_fibres, FIB_STRAIN_RATE]
    taut = fibre[:, :n_fibres, FIB_ELASTIC] > 0.0
    return {
        "samples": int(rate.size),
        "all": strain_rate_quantiles(rate),
        "taut": strain_rate_quantiles(rate[taut]),
        "clipped_fraction": float(np.mean(fibre[:, :n_fibres, FIB_CLIPPED])),
        "taut_clipped_fraction": float(np.mean(fibre[:, :n_fibres, FIB_CLIPPED][taut])),
        "rates": rate,
        "clipped": fibre[:, :n_fibres, FIB_CLIPPED],
    }


def _line(label: str, s: dict) -> str:
    sg, mg = s["all"]["signed"], s["all"]["magnitude"]
    return (f"{label:>18}: r q01/q05/q50/q95/q99 = {sg[0.01]:+.3f} {sg[0.05]:+.3f} "
            f"{sg[0.5]:+.3f} {sg[0.95]:+.3f} {sg[0.99]:+.3f} 1/s; |r| q95/q99 = "
            f"{mg[0.95]:.3f} {mg[0.99]:.3f} 1/s; clipped {s['clipped_fraction']:.1%} "
            f"(taut {s['taut_clipped_fraction']:.1%})")  # fmt: skip


def _public(s: dict) -> dict:
    return {k: v for k, v in s.items() if k not in ("rates", "clipped")}


def nervous_leg(args) -> dict:
    params, profiles, _ = load_parameter_set(parameter_set_path(args.set), _overrides(args.law))
    knee = build_knee_model(params, profiles)
    n_fibres = len(knee.fibres)
    out = {"set": args.set, "law": params.viscoelastic.model_dump(mode="json"), "runs": {}}
    for condition in args.conditions:
        strengths = resolve_strengths(CONDITIONS[condition])
        eq = solve_seated_equilibrium(knee, strengths)
        rates, clipped = [], []
        for f in args.frequencies:
            st = NervousLegSettings(f, table6_amplitude_m(f), max_duration_s=args.max_duration)
            r = run_nervous_leg(nervous_leg_model(knee, strengths, True, eq, st), eq, st,
                                CHECK_SOLVER)  # fmt: skip
            s = _fibre_summary(r.fibre, n_fibres)
            rates.append(s["rates"].ravel())
            clipped.append(s["clipped"].ravel())
            s["relative_amplitude"] = float(r.relative_amplitude)
            s["status"] = r.status
            print(_line(f"{condition} {f:g} Hz", s) + f"; rel. amp. {r.relative_amplitude:.4f}",
                  flush=True)  # fmt: skip
            out["runs"][f"{condition} {f:g} Hz"] = _public(s)
        pooled = {"all": strain_rate_quantiles(np.concatenate(rates)),
                  "clipped_fraction": float(np.mean(np.concatenate(clipped)))}  # fmt: skip
        print(f"{condition} pooled: |r| q05/q50/q95/q99 = "
              + " ".join(f"{pooled['all']['magnitude'][q]:.3f}" for q in (0.05, 0.5, 0.95, 0.99))
              + f" 1/s; signed q05/q95 = {pooled['all']['signed'][0.05]:+.3f} "
              f"{pooled['all']['signed'][0.95]:+.3f} 1/s; clipped "
              f"{pooled['clipped_fraction']:.1%}", flush=True)  # fmt: skip
        out["runs"][f"{condition} pooled"] = pooled
    return out


def extension(args) -> dict:
    from kneesim.exercises.knee_extension import (
        extension_settings_from_block,
        knee_extension_model,
        run_knee_extension,
        solve_extension_equilibrium,
    )
    from kneesim.exercises.registry import load_scenario
    from kneesim.runner import build_knee, solver_options

    scenario, _ = load_scenario(args.scenario)
    scenario.parameters.overrides.update(_overrides(args.law))
    knee, _ = build_knee(scenario, args.scenario)
    strengths = resolve_strengths(scenario.deficiencies)
    settings = extension_settings_from_block(scenario.knee_extension, args.scenario)
    eq = solve_extension_equilibrium(knee, strengths, settings)
    model = knee_extension_model(knee, strengths, True, eq, settings)
    r = run_knee_extension(model, eq, settings, solver_options(scenario))
    s = _fibre_summary(r.fibre, len(knee.fibres))
    print(_line("knee extension", s) + f"; {r.status}", flush=True)
    return {"scenario": str(args.scenario), "runs": {"knee extension": _public(s)}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="exercise", required=True)
    nl = sub.add_parser("nervous-leg")
    nl.add_argument("--set", default="lenhart2015")
    nl.add_argument("--frequencies", type=float, nargs="+", default=TABLE6_FREQUENCIES_HZ)
    nl.add_argument("--conditions", nargs="+", choices=tuple(CONDITIONS),
                    default=("intact", "ACL5"))  # fmt: skip
    nl.add_argument("--max-duration", type=float, default=NERVOUS_LEG_MAX_DURATION_S,
                    help="s")  # fmt: skip
    ext = sub.add_parser("extension")
    ext.add_argument("scenario", type=Path)
    for p in (nl, ext):
        p.add_argument("--law", type=Path, default=None)
        p.add_argument("-o", "--output", type=Path, default=None)
    args = parser.parse_args()
    out = nervous_leg(args) if args.exercise == "nervous-leg" else extension(args)
    if args.output is not None:
        args.output.write_text(json.dumps(out, indent=1), encoding="utf-8")


if __name__ == "__main__":
    main()
