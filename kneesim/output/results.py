"""HDF5 layout of kneesim result files (documented in docs/hdf5-layout.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import h5py
import numpy as np

from kneesim.anatomy import FIBRE_NAMES
from kneesim.model.kernel import (
    CON_AREA,
    CON_FX,
    CON_FY,
    CON_PX,
    CON_PY,
    CON_REGIONS,
    FIB_ALPHA,
    FIB_CLIPPED,
    FIB_ELASTIC,
    FIB_FORCE,
    FIB_LENGTH,
    FIB_STRAIN,
    FIB_STRAIN_RATE,
)  # fmt: skip
from kneesim.output.hdf5 import FORMAT_VERSION, write, write_text

if TYPE_CHECKING:  # the exercises import this module for their layouts
    from kneesim.exercises.nervous_leg import NervousLegResult
    from kneesim.exercises.seated import SeatedEquilibrium


def write_header(f: h5py.File, *, exercise: str, scenario_yaml: str, parameters_yaml: str,
                 provenance: dict[str, str], solver: dict) -> None:  # fmt: skip
    """Root attributes, the resolved scenario and parameter set, provenance."""
    f.attrs["format"] = "kneesim-result"
    f.attrs["format_version"] = FORMAT_VERSION
    f.attrs["exercise"] = exercise
    for key, value in provenance.items():
        f.attrs[key] = value
    write_text(f, "scenario", scenario_yaml, "resolved scenario (YAML), defaults filled in")
    write_text(f, "parameters", parameters_yaml, "parameter set actually used (YAML)")
    g = f.require_group("provenance")
    for key, value in provenance.items():
        g.attrs[key] = value
    for key, value in solver.items():
        g.attrs[f"solver_{key}"] = value


def write_equilibrium(g: h5py.Group, eq: SeatedEquilibrium) -> None:
    """Seated static equilibrium (hip and ankle pinned)."""
    g.attrs["flexion_deg"] = np.degrees(eq.flexion_rad)
    g.attrs["iterations"] = eq.iterations
    write(g, "femur_pose", eq.femur_pose, "m, m, rad", "anatomical-frame pose X, Y, theta")
    write(g, "tibia_pose", eq.tibia_pose, "m, m, rad", "anatomical-frame pose X, Y, theta")
    write(g, "hip_position", eq.hip_m, "m")
    write(g, "ankle_position", eq.ankle_m, "m")
    write(g, "hip_reaction", eq.hip_reaction_n, "N", "force of the hip pin on the femur")
    write(g, "ankle_reaction", eq.ankle_reaction_n, "N", "force of the ankle pin on the tibia")
    write(g, "contact_force", eq.contact_force_n, "N", "tibio-femoral contact force on femur")
    write(g, "fibre_force", eq.fibre_forces_n, "N", fibres=",".join(FIBRE_NAMES))
    write(g, "residual_moment", eq.residual_nm, "N m", "femur about hip, tibia about ankle")


def write_nervous_leg_case(g: h5py.Group, r: NervousLegResult, save_histories: bool) -> None:
    """One nervous-leg case: summary attributes, and time histories if asked."""
    s = r.settings
    g.attrs.update({
        "frequency_hz": s.frequency_hz, "amplitude_m": s.amplitude_m, "status": r.status,
        "message": r.message, "steady_state_reached": r.steady_state_reached,
        "relative_amplitude": r.relative_amplitude,
        "harmonic_relative_amplitude": r.harmonic_relative_amplitude,
        "harmonic_phase_rad": r.harmonic_phase_rad, "t_reached_s": r.t_reached_s,
        "viscoelastic": r.model.viscoelastic,
        "alpha_clipped_fraction": float(np.mean(r.fibre[:, :, FIB_CLIPPED])) if len(r.fibre)
        else 0.0,
        "peak_contact_force_n": float(np.max(np.hypot(r.contact[:, 0, CON_FX],
                                                      r.contact[:, 0, CON_FY]))),
    })  # fmt: skip
    for key, value in r.stats.items():
        g.attrs[f"solver_{key}"] = value
    write(g, "period_amplitude", r.period_amplitudes_m, "m",
          "half peak-to-peak femur CoM Y per period after the ramp")  # fmt: skip
    write(g, "peak_fibre_force", r.fibre[:, :, FIB_FORCE].max(axis=0), "N",
          fibres=",".join(FIBRE_NAMES))  # fmt: skip
    if not save_histories:
        return
    write(g, "time", r.time_s, "s")
    names = ",".join(r.model.layout.names)
    nq = r.model.layout.nq
    write(g, "generalized_coordinates", r.states[:, :nq], "rad", names=names)
    write(g, "generalized_velocities", r.states[:, nq:], "rad/s", names=names)
    for b, body in enumerate(r.model.body_names):
        write(g, f"pose/{body}", r.pose[:, b], "m, m, rad", "CoM X, Y and angle theta")
        write(g, f"velocity/{body}", r.velocity[:, b], "m/s, m/s, rad/s")
    fib = g.create_group("fibres")
    fib.attrs["names"] = ",".join(FIBRE_NAMES)
    for col, name, units in (
        (FIB_LENGTH, "length", "m"), (FIB_STRAIN, "strain", "1"),
        (FIB_STRAIN_RATE, "strain_rate", "1/s"), (FIB_ELASTIC, "elastic_force", "N"),
        (FIB_ALPHA, "alpha", "1"), (FIB_FORCE, "force", "N"),
        (FIB_CLIPPED, "alpha_clipped", "1"),
    ):  # fmt: skip
        write(fib, name, r.fibre[:, :, col], units, columns=",".join(FIBRE_NAMES))
    con = g.create_group("contact/tibiofemoral")
    write(con, "force", r.contact[:, 0, [CON_FX, CON_FY]], "N", "on the femur")
    write(con, "area", r.contact[:, 0, CON_AREA], "m^2", "overlap area")
    write(con, "point", r.contact[:, 0, [CON_PX, CON_PY]], "m", "force-weighted centroid")
    write(con, "regions", r.contact[:, 0, CON_REGIONS], "1", "number of overlap regions")
    write(g, "ankle/position", r.ankle_m, "m")
    write(g, "ankle/reaction", r.reaction[:, r.model.body_names.index("tibia")], "N",
          "force of the ankle pin on the tibia")  # fmt: skip
    write(g, "hip/reaction", r.reaction[:, r.model.body_names.index("femur")], "N",
          "force of the hip pin on the femur")  # fmt: skip


def write_frequency_response(g: h5py.Group, rows: list[dict]) -> None:
    """Relative amplitude against frequency over the cases of one run."""
    rows = sorted(rows, key=lambda r: r["frequency_hz"])
    write(g, "frequency", [r["frequency_hz"] for r in rows], "Hz")
    write(g, "amplitude", [r["amplitude_m"] for r in rows], "m", "ankle amplitude")
    write(g, "relative_amplitude", [r["relative_amplitude"] for r in rows], "1",
          "femur CoM Y amplitude / ankle amplitude (half peak-to-peak, steady state)")
    write(g, "harmonic_relative_amplitude", [r["harmonic_relative_amplitude"] for r in rows],
          "1", "first-harmonic amplitude ratio")
    write(g, "phase", [r["harmonic_phase_rad"] for r in rows], "rad",
          "first-harmonic phase of the femur relative to the ankle")
    write(g, "steady_state_reached", [r["steady_state_reached"] for r in rows], "1")
    write(g, "status", np.array([r["status"] for r in rows], dtype=h5py.string_dtype()), "1")
