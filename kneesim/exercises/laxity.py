"""Clinical laxity tests: Lachman and anterior/posterior drawer under a ramped force.

A clinician holds the knee at a flexion and pulls (anterior) or pushes (posterior) the
tibia at the level of the tibial tuberosity along the tibia's anterior-posterior axis; the
translation at 134 N (the KT-1000 arthrometer's force) is the clinical figure:

* Lachman / KT-1000: 25 deg, 134 N anterior (Daniel et al. 1985, Am J Sports Med 13:401;
  a side-to-side difference of 3 mm or more indicates an ACL rupture);
* posterior drawer: 90 deg, 134 N posterior (grades I-III of 0-5, 5-10 and > 10 mm,
  Harner and Hoher 1998, Am J Sports Med 26:471).

In the sagittal model the femur is fixed in the standing pose, the flexion is held (the
hold takes the moment of the force), and the tibia's two translations relax to equilibrium
(:mod:`kneesim.exercises.loaded_tibia`) under the fibres, the tibio-femoral contact, a small
compressive load along the tibia that keeps the joint closed (default 15 N) and, optionally,
the tibia's weight. The force is ramped from 0 to ``force_n`` in ``steps`` equal steps,
each equilibrium started from the previous one. The reported translation is that of the
tibia relative to the femur along the tibial anterior axis, measured at the femoral
flexion axis (posterior condyle centre) and relative to the unloaded pose of the same test
(force 0), so a pure rotation about the condyle adds none.

This is the force-controlled test; the displacement-controlled drawer test of the thesis
(section 4.6.4) is :mod:`kneesim.exercises.drawer`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field

from kneesim.errors import SolverFailure
from kneesim.exercises.base import Exercise, ScenarioBlock
from kneesim.exercises.loaded_tibia import (
    DEFAULT_COMPRESSIVE_LOAD_N,
    TibialLoad,
    flexion_axis_m,
    relax_tibia_translation,
)
from kneesim.exercises.passive_flexion import flex_through
from kneesim.exercises.seated import StaticProbe
from kneesim.exercises.sweeping import CaseByCaseSweep
from kneesim.model.knee import KneeModel
from kneesim.output.plots import study_title
from kneesim.output.quasistatic_results import plot_laxity, write_laxity
from kneesim.output.quasistatic_sweep_results import LAXITY_SWEEP_LAYOUT

#: Force of the KT-1000 arthrometer's clinical reading [N] (Daniel et al. 1985).
KT1000_FORCE_N = 134.0
#: Lachman test flexion [deg] (Daniel et al. 1985: 20-30 deg; 25 deg the middle).
LACHMAN_FLEXION_DEG = 25.0
#: Posterior drawer flexion [deg] (Harner and Hoher 1998).
POSTERIOR_DRAWER_FLEXION_DEG = 90.0
#: Default number of force steps [-]: 10 N steps up to 134 N resolve the toe region.
DEFAULT_STEPS = 14
#: Flexion step [deg] of the passive flexion that reaches the test's unloaded pose.
PATH_STEP_DEG = 5.0
#: Largest force accepted [N]: a strong examiner pulls a few hundred newtons at most.
MAX_FORCE_N = 500.0
#: Default height of the force below the tibial origin [m]: the tibial tuberosity of the
#: default parameter set lies about 22 mm below the joint line (lenhart2015 PT insertion).
DEFAULT_TUBEROSITY_DEPTH_M = 0.022


class LaxityBlock(BaseModel):
    """``laxity:`` block of a scenario (with ``exercise: laxity``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    flexion_deg: float = Field(LACHMAN_FLEXION_DEG, ge=0.0, le=120.0,
                               description="knee flexion held during the test [deg]")  # fmt: skip
    force_n: float = Field(
        KT1000_FORCE_N, ge=-MAX_FORCE_N, le=MAX_FORCE_N,
        description="final force on the tibia along its anterior axis [N]; anterior "
        "positive (Lachman, anterior drawer), negative posterior (posterior drawer)",
    )  # fmt: skip
    steps: int = Field(DEFAULT_STEPS, ge=1, le=1000, description="equal force steps [-]")
    compressive_load_n: float = Field(
        DEFAULT_COMPRESSIVE_LOAD_N, ge=0.0, le=500.0,
        description="load along the tibial long axis keeping the joint closed [N]",
    )  # fmt: skip
    tuberosity_depth_m: float = Field(
        DEFAULT_TUBEROSITY_DEPTH_M, ge=0.0, le=0.1,
        description="where the force acts: this far below the tibial origin along the "
        "tibial axis [m] (changes only the moment the flexion hold takes)",
    )  # fmt: skip
    gravity: bool = Field(False, description="tibial weight on (femur vertical) [-]")


@dataclass(frozen=True)
class LaxityResult:
    """One row per force step (``k`` rows, the first at zero force, ``n`` fibres)."""

    fibre_names: tuple[str, ...]
    flexion_rad: float
    compressive_load_n: float
    gravity: bool
    force_n: NDArray[np.float64]  # (k,) applied, anterior positive
    translation_m: NDArray[np.float64]  # (k,) anterior tibial translation from force 0
    tibia_pose: NDArray[np.float64]  # (k, 3) anatomical frame [m, m, rad]
    fibre_length_m: NDArray[np.float64]  # (k, n)
    fibre_strain: NDArray[np.float64]  # (k, n)
    fibre_force_n: NDArray[np.float64]  # (k, n)
    contact_force_n: NDArray[np.float64]  # (k, 2) on the tibia, global
    contact_point_on_tibia_m: NDArray[np.float64]  # (k, 2) tibial frame
    hold_moment_nm: NDArray[np.float64]  # (k,) moment of the flexion hold [N m]
    evaluations: NDArray[np.int64]  # (k,)

    @property
    def final_translation_m(self) -> float:
        """Translation at the full force [m] (the clinical reading)."""
        return float(self.translation_m[-1])

    def fibre(self, name: str) -> int:
        return self.fibre_names.index(name)


def run_laxity(knee: KneeModel, strengths: ArrayLike, block: LaxityBlock) -> LaxityResult:
    """Run the laxity test (module docstring).

    The unloaded pose at the test flexion is reached by passive flexion from full extension
    (same compressive load and gravity), then the force is ramped.

    Raises
    ------
    SolverFailure
        When an equilibrium is not found; the message gives the force reached.
    """
    probe = StaticProbe(knee, np.asarray(strengths, dtype=float))
    flexion = np.radians(block.flexion_deg)
    point = (0.0, -block.tuberosity_depth_m)
    unloaded = TibialLoad(block.compressive_load_n, 0.0, block.gravity, point)
    forces = np.linspace(0.0, block.force_n, block.steps + 1)
    axis = flexion_axis_m(knee)
    path = np.append(np.radians(np.arange(0.0, block.flexion_deg, PATH_STEP_DEG)), flexion)
    try:
        states = [flex_through(probe, path, unloaded)[0][-1]]
        for force in forces[1:]:
            load = TibialLoad(block.compressive_load_n, float(force), block.gravity, point)
            guess = states[-1].forces.tibia_pose[:2]
            states.append(relax_tibia_translation(probe, flexion, load, guess, axis))
    except SolverFailure as exc:
        raise SolverFailure(f"laxity test: {exc}") from None
    axis_x = np.array([s.femoral_axis_on_tibia_m[0] for s in states])

    def col(get):
        return np.array([get(s) for s in states])

    return LaxityResult(
        fibre_names=tuple(f.name for f in knee.fibres), flexion_rad=float(flexion),
        compressive_load_n=block.compressive_load_n, gravity=block.gravity,
        force_n=forces, translation_m=-(axis_x - axis_x[0]),
        tibia_pose=col(lambda s: s.forces.tibia_pose),
        fibre_length_m=col(lambda s: s.forces.fibre_length_m),
        fibre_strain=col(lambda s: s.forces.fibre_strain),
        fibre_force_n=col(lambda s: s.forces.fibre_force_n),
        contact_force_n=col(lambda s: s.forces.contact_force_n),
        contact_point_on_tibia_m=col(lambda s: s.contact_point_on_tibia_m),
        hold_moment_nm=col(lambda s: s.hold_moment_nm),
        evaluations=col(lambda s: s.evaluations).astype(np.int64),
    )  # fmt: skip


class Laxity(Exercise):
    """A clinical laxity test (module docstring): a force along the tibial anterior axis."""

    name = "laxity"
    title = "laxity"
    summary = ("a force along the tibial anterior axis at a held flexion (Lachman, anterior "
               "and posterior drawer)")  # fmt: skip
    blocks = (ScenarioBlock("laxity", LaxityBlock, "clinical laxity test (exercise: laxity): "
                            "a force along the tibial anterior axis at a held flexion "
                            "(Lachman, anterior and posterior drawer)"),)  # fmt: skip
    result_group = "laxity"
    #: Swept case by case; elastic law only (quasi-static), so no ligament-model dimension.
    sweep = CaseByCaseSweep(LAXITY_SWEEP_LAYOUT, models=("elastic",))

    def settings(self, scenario, source: str) -> LaxityBlock:
        return scenario.laxity

    def solve(self, knee, strengths, viscoelastic, settings: LaxityBlock,
              options) -> LaxityResult:  # fmt: skip
        return run_laxity(knee, strengths, settings)

    def write(self, group: h5py.Group, result: LaxityResult, scenario) -> None:
        write_laxity(group, result)

    def report(self, result: LaxityResult, settings) -> str:
        return (f"laxity: {result.force_n[-1]:+.1f} N at {np.degrees(result.flexion_rad):g} "
                f"deg -> {result.final_translation_m * 1e3:+.2f} mm anterior translation")

    def solver_header(self, settings, options) -> dict:
        return {"equilibrium": "least_squares lm, continuation"}

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        g = f[self.result_group]
        return plot_laxity(g, base.with_suffix(""), f"laxity test at "
                           f"{np.degrees(g.attrs['flexion_rad']):g} deg, {study_title(f)}")
