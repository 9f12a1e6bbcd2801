"""Passive flexion: the knee flexed quasi-statically, femur fixed, tibia relaxed.

The clinical and cadaveric passive-flexion protocol (e.g. the bundle-function studies of
Girgis, Marshall and Monajem 1975, Clin Orthop 106:216, and Amis and Dawkins 1991, J Bone
Joint Surg Br 73:260): with no muscle force, the knee is flexed from full extension while
the tibia is free to find its place on the femur under a small compressive load along its
long axis. In the sagittal model the femur is fixed in the standing pose, the knee flexion
(the tibia's rotation) is prescribed from ``start`` to ``stop`` in steps, and at every
angle the tibia's two translations relax to equilibrium (:mod:`kneesim.exercises.loaded_tibia`)
under the fibres, the tibio-femoral contact, the compressive load (default 15 N) and,
optionally, the tibia's weight. Continuation goes in sub-steps of at most
:data:`MAX_CONTINUATION_STEP_DEG`, each started from the previous pose rolled about the
posterior condyle centre.

Output against flexion: each fibre's length, strain and force; the tibio-femoral contact
force and the contact point in the tibia's frame; the tibial origin relative to the femur
and the femoral flexion axis in the tibial frame, which gives the tibia's
anterior-posterior translation (physiological targets P2, P3).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from kneesim.errors import SolverFailure
from kneesim.exercises.base import Exercise, ScenarioBlock
from kneesim.exercises.drawer import TIBIA_REFERENCE_POSE
from kneesim.exercises.loaded_tibia import (
    DEFAULT_COMPRESSIVE_LOAD_N,
    LoadedTibiaState,
    TibialLoad,
    flexion_axis_m,
    relax_tibia_translation,
)
from kneesim.exercises.seated import StaticProbe
from kneesim.exercises.sweeping import CaseByCaseSweep
from kneesim.geometry.frames import rotation
from kneesim.model.knee import KneeModel
from kneesim.output.plots import study_title
from kneesim.output.quasistatic_results import plot_passive_flexion, write_passive_flexion
from kneesim.output.quasistatic_sweep_results import PASSIVE_FLEXION_SWEEP_LAYOUT

#: Largest continuation sub-step [deg]; 1 deg converges in about 10 evaluations.
MAX_CONTINUATION_STEP_DEG = 1.0
#: Flexion range of the protocol [deg] (physiological target P2: 0-120 deg).
DEFAULT_START_DEG, DEFAULT_STOP_DEG, DEFAULT_STEP_DEG = 0.0, 120.0, 5.0
#: Flexion accepted [deg]: slight hyperextension to deep flexion, where the default
#: profiles still describe the joint (the posterior arc ends near 140 deg).
MIN_FLEXION_DEG, MAX_FLEXION_DEG = -10.0, 140.0


class PassiveFlexionBlock(BaseModel):
    """``passive_flexion:`` block of a scenario (with ``exercise: passive_flexion``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start_deg: float = Field(DEFAULT_START_DEG, ge=MIN_FLEXION_DEG, le=MAX_FLEXION_DEG,
                             description="first knee flexion [deg]")  # fmt: skip
    stop_deg: float = Field(DEFAULT_STOP_DEG, ge=MIN_FLEXION_DEG, le=MAX_FLEXION_DEG,
                            description="last knee flexion [deg]")  # fmt: skip
    step_deg: float = Field(DEFAULT_STEP_DEG, gt=0.0, le=30.0, description="flexion step [deg]")
    compressive_load_n: float = Field(
        DEFAULT_COMPRESSIVE_LOAD_N, ge=0.0, le=500.0,
        description="load along the tibial long axis, pushing it onto the femur [N]",
    )  # fmt: skip
    gravity: bool = Field(False, description="tibial weight on (femur vertical, standing) [-]")

    @model_validator(mode="after")
    def _ordered(self) -> PassiveFlexionBlock:
        if self.stop_deg <= self.start_deg:
            raise ValueError("stop_deg must be larger than start_deg")
        return self

    def flexion_deg(self) -> NDArray[np.float64]:
        """The flexion angles run [deg]: start, start + step, ..., and stop."""
        n = math.floor((self.stop_deg - self.start_deg) / self.step_deg + 1e-9)
        angles = self.start_deg + self.step_deg * np.arange(n + 1)
        if angles[-1] < self.stop_deg - 1e-9:
            angles = np.append(angles, self.stop_deg)
        return angles


@dataclass(frozen=True)
class PassiveFlexionResult:
    """One row per flexion angle (``k`` angles, ``n`` fibres); forces on the tibia."""

    fibre_names: tuple[str, ...]
    compressive_load_n: float
    gravity: bool
    flexion_rad: NDArray[np.float64]  # (k,)
    tibia_pose: NDArray[np.float64]  # (k, 3) anatomical frame [m, m, rad]
    tibia_origin_in_femur_m: NDArray[np.float64]  # (k, 2)
    femoral_axis_on_tibia_m: NDArray[np.float64]  # (k, 2) posterior condyle centre
    fibre_length_m: NDArray[np.float64]  # (k, n)
    fibre_strain: NDArray[np.float64]  # (k, n) [-]
    fibre_force_n: NDArray[np.float64]  # (k, n)
    contact_force_n: NDArray[np.float64]  # (k, 2) on the tibia, global
    contact_point_on_tibia_m: NDArray[np.float64]  # (k, 2) tibial frame
    contact_area_m2: NDArray[np.float64]  # (k,)
    evaluations: NDArray[np.int64]  # (k,)

    @property
    def tibia_anterior_m(self) -> NDArray[np.float64]:
        """Anterior tibial translation from the first angle [m], along the tibial axis.

        Measured at the femoral flexion axis (posterior condyle centre): the tibia moving
        anteriorly under the femur moves the axis posteriorly in the tibial frame.
        """
        x = self.femoral_axis_on_tibia_m[:, 0]
        return -(x - x[0])

    @property
    def contact_magnitude_n(self) -> NDArray[np.float64]:
        return np.hypot(self.contact_force_n[:, 0], self.contact_force_n[:, 1])

    def index_of(self, flexion_deg: float) -> int:
        """Row of a flexion angle [deg] (within 1e-6 deg)."""
        i = int(np.argmin(np.abs(np.degrees(self.flexion_rad) - flexion_deg)))
        if abs(np.degrees(self.flexion_rad[i]) - flexion_deg) > 1e-6:
            raise KeyError(f"flexion {flexion_deg} deg was not run")
        return i

    def fibre(self, name: str) -> int:
        return self.fibre_names.index(name)


def rolled_guess(origin_m: ArrayLike, axis_m: ArrayLike, delta_rad: float) -> NDArray:
    """Tibial origin after flexing by ``delta_rad`` about ``axis_m`` (clockwise) [m]."""
    axis = np.asarray(axis_m, dtype=float)
    return axis + rotation(-delta_rad) @ (np.asarray(origin_m, dtype=float) - axis)


def _sub_steps(previous: float, target: float) -> NDArray[np.float64]:
    """Continuation angles from ``previous`` (excluded) to ``target`` (included) [rad]."""
    if target == previous:
        return np.array([target])
    n_sub = math.ceil(abs(target - previous) / np.radians(MAX_CONTINUATION_STEP_DEG) - 1e-9)
    return np.linspace(previous, target, max(1, n_sub) + 1)[1:]


def flex_through(
    probe: StaticProbe, angles_rad: ArrayLike, load: TibialLoad
) -> tuple[list[LoadedTibiaState], list[int]]:
    """Equilibria at ``angles_rad`` (ascending) by continuation from the reference pose.

    Returns the states and the residual evaluations each angle took (its sub-steps).
    """
    axis = flexion_axis_m(probe.knee)
    previous = float(angles_rad[0])
    guess = rolled_guess(TIBIA_REFERENCE_POSE[:2], axis, previous)
    states, evaluations = [], []
    for target in angles_rad:
        used = 0
        for angle in _sub_steps(previous, float(target)):
            guess = rolled_guess(guess, axis, angle - previous)
            state = relax_tibia_translation(probe, float(angle), load, guess, axis)
            guess, previous = state.forces.tibia_pose[:2], float(angle)
            used += state.evaluations
        states.append(state)
        evaluations.append(used)
    return states, evaluations


def run_passive_flexion(
    knee: KneeModel, strengths: ArrayLike, block: PassiveFlexionBlock
) -> PassiveFlexionResult:
    """Run the passive-flexion exercise (module docstring).

    Raises
    ------
    SolverFailure
        When an equilibrium is not found; the message gives the flexion reached.
    """
    probe = StaticProbe(knee, np.asarray(strengths, dtype=float))
    load = TibialLoad(compressive_n=block.compressive_load_n, gravity=block.gravity)
    angles = np.radians(block.flexion_deg())
    try:
        states, evaluations = flex_through(probe, angles, load)
    except SolverFailure as exc:
        raise SolverFailure(f"passive flexion: {exc}") from None

    def col(get):
        return np.array([get(s) for s in states])

    return PassiveFlexionResult(
        fibre_names=tuple(f.name for f in knee.fibres),
        compressive_load_n=block.compressive_load_n, gravity=block.gravity,
        flexion_rad=angles, tibia_pose=col(lambda s: s.forces.tibia_pose),
        tibia_origin_in_femur_m=col(lambda s: s.tibia_origin_in_femur_m),
        femoral_axis_on_tibia_m=col(lambda s: s.femoral_axis_on_tibia_m),
        fibre_length_m=col(lambda s: s.forces.fibre_length_m),
        fibre_strain=col(lambda s: s.forces.fibre_strain),
        fibre_force_n=col(lambda s: s.forces.fibre_force_n),
        contact_force_n=col(lambda s: s.forces.contact_force_n),
        contact_point_on_tibia_m=col(lambda s: s.contact_point_on_tibia_m),
        contact_area_m2=col(lambda s: s.forces.contact_area_m2),
        evaluations=np.array(evaluations, dtype=np.int64),
    )  # fmt: skip


class PassiveFlexion(Exercise):
    """Passive flexion (module docstring): the tibia relaxed to equilibrium at each angle."""

    name = "passive_flexion"
    title = "passive flexion"
    summary = ("femur fixed, the knee flexed quasi-statically, the tibia relaxed under a "
               "small compressive load")  # fmt: skip
    blocks = (ScenarioBlock("passive_flexion", PassiveFlexionBlock, "passive flexion "
                            "(exercise: passive_flexion): femur fixed, the knee flexed "
                            "quasi-statically, the tibia relaxed under a small compressive "
                            "load"),)  # fmt: skip
    result_group = "passive_flexion"
    #: Swept case by case; elastic law only (quasi-static), so no ligament-model dimension.
    sweep = CaseByCaseSweep(PASSIVE_FLEXION_SWEEP_LAYOUT, models=("elastic",))

    def settings(self, scenario, source: str) -> PassiveFlexionBlock:
        return scenario.passive_flexion

    def solve(self, knee, strengths, viscoelastic, settings: PassiveFlexionBlock,
              options) -> PassiveFlexionResult:  # fmt: skip
        return run_passive_flexion(knee, strengths, settings)

    def write(self, group: h5py.Group, result: PassiveFlexionResult, scenario) -> None:
        write_passive_flexion(group, result)

    def report(self, result: PassiveFlexionResult, settings) -> str:
        first, last = np.degrees(result.flexion_rad[0]), np.degrees(result.flexion_rad[-1])
        return f"passive flexion: {len(result.flexion_rad)} angles, {first:g}-{last:g} deg"

    def solver_header(self, settings, options) -> dict:
        return {"equilibrium": "least_squares lm, continuation"}

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        g = f[self.result_group]
        return plot_passive_flexion(g, base.with_suffix(""), f"passive flexion, "
                                    f"{study_title(f)}, {g.attrs['compressive_load_n']:g} N "
                                    "along the tibia")  # fmt: skip
