"""Scan of one fibre's insertions against P1-P4.

Shifts the fibre's femoral and tibial insertions from the lenhart2015 mapping (its bundle's
strands' mean end points, projected; ``python -m kneesim.parameters.lenhart2015``) by the
given amounts in the Table 5 frame (x anterior, y proximal) and grades the static
physiological targets (``kneesim.study.check``) at each combination. Each line says
whether both points lie within the span of the bundle's strand end points, the footprint
the source gives (docs/calibration.md, "What was calibrated"). ``--set`` adds overrides to
every variant (another fibre's shifted insertion, a reference strain).

One JSON line per variant on stdout (and appended to ``--out``); about 10 s per variant.
A list that starts with a minus sign takes ``=``: ``--femur-dx-mm=-0.5,0``.

    .venv/bin/python benchmarks/calibration/scan_insertions.py --fibre ACLant \
        --femur-dx-mm 0,-0.5,-1 --femur-dy-mm=0,-1.1 --tibia-dy-mm 0,1 \
        --out results/scan_aclant.jsonl
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from jsonl import emit, float_list  # noqa: E402 - the sibling scripts' output and grading
from scan_mcloblq import grade  # noqa: E402

from kneesim.config.settings import parse_settings  # noqa: E402
from kneesim.parameters.lenhart2015 import FIBRE_BUNDLES, read_strands  # noqa: E402

MM_PER_M = 1e3
#: The shipped shifts [mm] of the fibres calibrated this way
#: (kneesim/parameters/data/lenhart2015_knee.yaml): femur (dx, dy), tibia (dx, dy).
SHIPPED_SHIFTS_MM = {
    "ACLant": ((-0.5, -1.1), (0.0, 1.0)),
    "PCLant": ((0.0, -1.2), (-1.0, 3.2)),
    "PCLpos": ((0.0, 0.0), (0.0, -1.2)),
}


def strand_ends(fibre: str, end: str) -> np.ndarray:
    """End points of ``fibre``'s strands (``end`` "a": femoral, "b": tibial) [m], (n, 2)."""
    bundle, side = FIBRE_BUNDLES[fibre]
    return np.array([[float(r[f"{end}x_m"]), float(r[f"{end}y_m"])] for r in read_strands()
                     if r["bundle"] == bundle
                     and (side == 0 or np.sign(float(r["az_m"])) == side)])  # fmt: skip


def shifted(fibre: str, end: str, shift_mm: tuple[float, float]) -> list[float]:
    """The strands' mean end point moved by ``shift_mm`` [mm], rounded to 1 um [m]."""
    mean = strand_ends(fibre, end).mean(axis=0)
    return (mean + np.asarray(shift_mm) / MM_PER_M).round(6).tolist()


def within_span(fibre: str, end: str, point: list[float]) -> bool:
    """Each coordinate within the range of the strands' end points."""
    xy = strand_ends(fibre, end)
    return bool(np.all(xy.min(axis=0) <= point) and np.all(np.asarray(point) <= xy.max(axis=0)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fibre", required=True, choices=sorted(FIBRE_BUNDLES))
    for name in ("femur-dx-mm", "femur-dy-mm", "tibia-dx-mm", "tibia-dy-mm"):
        parser.add_argument(f"--{name}", type=float_list, default=[0.0],
                            help="comma list of shifts from the strands' mean [mm]")  # fmt: skip
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra override for every variant (value as YAML)")  # fmt: skip
    parser.add_argument("--out", default=None, help="JSON-lines file to append to")
    args = parser.parse_args(argv)
    extra = dict(parse_settings(args.set))
    key = f"ligaments.fibres.{args.fibre}"
    for fdx, fdy, tdx, tdy in itertools.product(args.femur_dx_mm, args.femur_dy_mm,
                                                args.tibia_dx_mm, args.tibia_dy_mm):  # fmt: skip
        femur = shifted(args.fibre, "a", (fdx, fdy))
        tibia = shifted(args.fibre, "b", (tdx, tdy))
        start = time.perf_counter()
        result = grade({f"{key}.femur_m": femur, f"{key}.tibia_m": tibia, **extra})
        emit({"fibre": args.fibre, "femur_shift_mm": [fdx, fdy], "tibia_shift_mm": [tdx, tdy],
              "femur_m": femur, "tibia_m": tibia, "extra": extra,
              "within_strand_span": (within_span(args.fibre, "a", femur)
                                     and within_span(args.fibre, "b", tibia)),
              "targets": result, "seconds": round(time.perf_counter() - start, 1)},
             args.out)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
