"""Map the lenhart2015 ligament strands onto the ten fibres of the sagittal model.

Source: every ``Blankevoort1991Ligament`` strand of the OpenSim-JAM lenhart2015 knee
(Lenhart, Kaiser, Smith and Thelen 2015, Ann Biomed Eng 43:2675; ``lenhart2015.osim`` of
github.com/opensim-jam-org/jam-resources, ``models/knee_healthy/lenhart2015``, commit
bc766721, Apache-2.0), the same knee the bone profiles come from, moved into the Table 5
frame by the profiles' translation (-21.11, +26.51) mm: ``data/lenhart2015_ligaments.csv``.

The mapping (one fibre per bundle, the posterior capsule split by side)::

    ACLant <- ACLam    ACLpos <- ACLpl    PCLant <- PCLal    PCLpos <- PCLpm
    LCL    <- LCL      MCLant <- MCLs     MCLdeep <- MCLd    MCLoblq <- MCLp
    PSCAPmed <- pCAP strands with z < 0 (medial)    PSCAPlat <- pCAP strands with z > 0
    patellar tendon <- PT

* insertions: the mean of the bundle's strand end points, projected on the sagittal (x-y)
  plane (the out-of-plane z is dropped);
* stiffness: the sum of the strands' Blankevoort linear stiffnesses [N per unit strain]
  (strands in parallel);
* slack length: each fibre has, at the default pose (full extension, frames coincident),
  the mean of its strands' 3D strains there (``reference_strain``), so a 2D fibre that
  is shorter than its 3D strands (projection, dropped wraps and via points) is as taut as
  they are; ``L0 = L_2D / (1 + reference_strain)``;
* dropped: the popliteofibular ligament (PFL, a posterolateral corner structure off the
  medial plane), the medial and lateral patello-femoral ligaments (mPFL, lPFL: the
  patella's out-of-plane restraints), every wrap surface and via point (fibres are
  straight lines, as in the thesis).

``python -m kneesim.parameters.lenhart2015`` prints the mapped fibres as the YAML rows of a
parameter set; ``tests/test_parameter_sets.py`` checks the shipped set against it.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kneesim.parameters import data_path

LIGAMENT_CSV = "lenhart2015_ligaments.csv"

#: Thesis fibre -> (lenhart2015 bundle, side of the strands kept: -1 medial z < 0,
#: +1 lateral z > 0, 0 all).
FIBRE_BUNDLES = {
    "ACLant": ("ACLam", 0), "ACLpos": ("ACLpl", 0),
    "PCLant": ("PCLal", 0), "PCLpos": ("PCLpm", 0),
    "LCL": ("LCL", 0), "MCLant": ("MCLs", 0), "MCLdeep": ("MCLd", 0), "MCLoblq": ("MCLp", 0),
    "PSCAPmed": ("pCAP", -1), "PSCAPlat": ("pCAP", +1),
}  # fmt: skip
TENDON_BUNDLE = "PT"
DROPPED_BUNDLES = ("PFL", "mPFL", "lPFL")


@dataclass(frozen=True)
class MappedFibre:
    """One model fibre from a bundle of strands (Table 5 frame, SI units)."""

    name: str
    bundle: str
    strands: tuple[str, ...]
    proximal_m: tuple[float, float]  # femoral (or patellar) insertion
    distal_m: tuple[float, float]  # tibial insertion
    stiffness_n: float  # sum of the strands' linear stiffnesses [N per unit strain]
    reference_strain: float  # mean strand strain at the default pose [-]

    @property
    def length_2d_m(self) -> float:
        return float(np.hypot(*(np.subtract(self.distal_m, self.proximal_m))))

    @property
    def slack_length_m(self) -> float:
        """``L_2D / (1 + reference_strain)`` [m]."""
        return self.length_2d_m / (1.0 + self.reference_strain)


def read_strands(path: Path | None = None) -> list[dict[str, str]]:
    """The strand rows of the lenhart2015 ligament table."""
    with open(path or data_path(LIGAMENT_CSV), newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def map_bundle(rows: list[dict[str, str]], name: str, bundle: str, side: int) -> MappedFibre:
    """Map the strands of ``bundle`` (on ``side``, see :data:`FIBRE_BUNDLES`) to one fibre."""
    strands = [r for r in rows if r["bundle"] == bundle
               and (side == 0 or np.sign(float(r["az_m"])) == side)]  # fmt: skip
    if not strands:
        raise ValueError(f"no strands of bundle {bundle!r} on side {side}")

    def mean_point(end: str) -> tuple[float, float]:
        xy = np.array([[float(r[f"{end}x_m"]), float(r[f"{end}y_m"])] for r in strands])
        return tuple(float(v) for v in xy.mean(axis=0))

    return MappedFibre(
        name=name, bundle=bundle, strands=tuple(r["strand"] for r in strands),
        proximal_m=mean_point("a"), distal_m=mean_point("b"),
        stiffness_n=float(sum(float(r["linear_stiffness_n"]) for r in strands)),
        reference_strain=float(np.mean([float(r["strain_at_default_pose_3d"]) for r in strands])),
    )  # fmt: skip


def mapped_fibres(path: Path | None = None) -> dict[str, MappedFibre]:
    """The ten fibres in Table 4 order."""
    rows = read_strands(path)
    return {name: map_bundle(rows, name, b, side) for name, (b, side) in FIBRE_BUNDLES.items()}


def mapped_patellar_tendon(path: Path | None = None) -> MappedFibre:
    """The patellar tendon from the PT strands (patellar apex -> tibial tuberosity)."""
    return map_bundle(read_strands(path), "patellar_tendon", TENDON_BUNDLE, 0)


def _mm_pair(point: tuple[float, float]) -> str:
    return f"[{point[0]:.5f}, {point[1]:.5f}]"


def main() -> None:
    for f in mapped_fibres().values():
        print(f"    {f.name + ':':<10}{{femur_m: {_mm_pair(f.proximal_m)}, tibia_m: "
              f"{_mm_pair(f.distal_m)}, stiffness_n: {f.stiffness_n:g}, reference_strain: "
              f"{f.reference_strain:.4f}, bundle: {f.bundle}}}")  # fmt: skip
    pt = mapped_patellar_tendon()
    print(f"  patellar tendon: apex {_mm_pair(pt.proximal_m)}, tuberosity "
          f"{_mm_pair(pt.distal_m)}, stiffness {pt.stiffness_n:g} N, reference strain "
          f"{pt.reference_strain:.4f}, slack length {pt.slack_length_m:.5f} m")  # fmt: skip


if __name__ == "__main__":
    main()
