"""Scan of the MCLoblq (posterior oblique ligament) femoral insertion against P1-P4.

Moves the fibre's femoral insertion along the straight line from the lenhart2015
projection (the MCLp strands' mean femoral end point; the shipped insertion is
:data:`SHIPPED_SHIFT_MM` along the line) to the origin of
the posterior oblique ligament that LaPrade et al. 2007 (J Bone Joint Surg Am 89:2000)
place by the adductor tubercle, 22.1 mm proximal and 1.4 mm posterior of it in the
Table 5 frame (docs/calibration.md), with the fibre's reference strain at each given
value, and grades the static physiological targets (``kneesim.study.check``) at each.
Optional extra overrides (dotted parameter keys) apply to every variant, e.g. the
posterior capsule's reference strains or the contact stiffness (secondary restraints).

One JSON line per variant on stdout (and appended to ``--out``); about 1 min per variant.
``--side-to-side`` adds the posterior drawer measured from the intact knee's unloaded pose.

    .venv/bin/python benchmarks/calibration/scan_mcloblq.py --shift-mm 0,4,8,12,16,20,22.1 \
        --reference-strain -0.0002 --out results/scan_mcloblq.jsonl
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from jsonl import emit, float_list  # noqa: E402 - the calibration scripts' output

from kneesim.config.settings import parse_settings
from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises.laxity import (
    KT1000_FORCE_N,
    POSTERIOR_DRAWER_FLEXION_DEG,
    LaxityBlock,
    run_laxity,
)
from kneesim.exercises.loaded_tibia import flexion_axis_m
from kneesim.geometry.frames import rotation
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set
from kneesim.study.check import FLEXION_LOAD_N, check_physiology

#: MCLoblq femoral insertion of the lenhart2015 mapping (MCLp strands' mean, projected),
#: Table 5 frame [m] (``python -m kneesim.parameters.lenhart2015``).
LENHART_FEMUR_M = np.array([-0.02748, 0.01828])
#: Where along the line the shipped insertion lies [mm]
#: (kneesim/parameters/data/lenhart2015_knee.yaml, docs/calibration.md).
SHIPPED_SHIFT_MM = 6.0
#: Posterior oblique ligament origin after LaPrade et al. 2007 (adductor tubercle region,
#: beside the superficial MCL's femoral origin), in the Table 5 frame [m]
#: (docs/calibration.md, "Moving the fibre").
LAPRADE_FEMUR_M = np.array([-0.0289, 0.0404])
MM_PER_M = 1e3


def insertion_at(shift_mm: float) -> list[float]:
    """The point ``shift_mm`` [mm] along the line from the lenhart2015 insertion towards
    the LaPrade 2007 origin [m]."""
    direction = LAPRADE_FEMUR_M - LENHART_FEMUR_M
    unit = direction / np.hypot(*direction)
    return (LENHART_FEMUR_M + unit * shift_mm / MM_PER_M).round(6).tolist()


def side_to_side_mm(knee) -> dict:
    """Posterior drawer at 90 deg, 134 N, measured from the *intact* knee's unloaded pose
    (the PCL-torn knee's sag at rest included, as stress radiographs compare the two
    sides), along the tibial anterior axis at the femoral flexion axis [mm]."""
    axis = np.asarray(flexion_axis_m(knee))
    block = LaxityBlock(flexion_deg=POSTERIOR_DRAWER_FLEXION_DEG, force_n=-KT1000_FORCE_N,
                        compressive_load_n=FLEXION_LOAD_N)  # fmt: skip
    axis_x = {}
    for label, deficiencies in (("intact", {}), ("pcl_torn", {"PCL": 0.0})):
        r = run_laxity(knee, resolve_strengths(deficiencies), block)
        # the flexion axis in the tibial frame: it moves anteriorly as the tibia goes back
        axis_x[label] = [float((rotation(pose[2]).T @ (axis - pose[:2]))[0])
                         for pose in r.tibia_pose]  # fmt: skip
    intact, torn = axis_x["intact"], axis_x["pcl_torn"]
    return {"sag_at_rest_mm": (torn[0] - intact[0]) * MM_PER_M,
            "side_to_side_at_134n_mm": (torn[-1] - intact[-1]) * MM_PER_M}  # fmt: skip


def grade(overrides: dict, side_to_side: bool = False) -> dict:
    """Every static target's figures for one variant (and, if asked, the drawer's
    side-to-side difference)."""
    params, profiles, _ = load_parameter_set(overrides=overrides, source="scan")
    knee = build_knee_model(params, profiles)
    out = {}
    if side_to_side:
        try:
            out["P4b side-to-side"] = side_to_side_mm(knee)
        except SolverFailure as exc:
            out["P4b side-to-side"] = {"error": str(exc)[:200]}
    for t in check_physiology(knee):
        out[t.target_id] = {"passed": bool(t.passed), "value": t.value,
                            "figures": {k: v for k, v in t.figures.items()
                                        if k not in ("contact_x_mm",)}}  # fmt: skip
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shift-mm", type=float_list, required=True,
                        help="comma list of shifts along the line [mm]")  # fmt: skip
    parser.add_argument("--reference-strain", type=float_list, default=[0.0298],
                        help="comma list of MCLoblq reference strains [-]")  # fmt: skip
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra override for every variant (value as YAML)")  # fmt: skip
    parser.add_argument("--side-to-side", action="store_true",
                        help="also the drawer from the intact knee's unloaded pose")  # fmt: skip
    parser.add_argument("--out", default=None, help="JSON-lines file to append to")
    args = parser.parse_args(argv)
    extra = dict(parse_settings(args.set))
    for shift in args.shift_mm:
        for eps_ref in args.reference_strain:
            overrides = {"ligaments.fibres.MCLoblq.femur_m": insertion_at(shift),
                         "ligaments.fibres.MCLoblq.reference_strain": eps_ref, **extra}
            start = time.perf_counter()
            try:
                result = grade(overrides, args.side_to_side)
            except KneesimUserError as exc:
                result = {"error": str(exc)}
            emit({"shift_mm": shift, "reference_strain": eps_ref, "extra": extra,
                  "femur_m": insertion_at(shift), "targets": result,
                  "seconds": round(time.perf_counter() - start, 1)}, args.out)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
