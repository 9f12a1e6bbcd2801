"""HDF5 layout of kneesim result files (documented in docs/hdf5-layout.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import h5py
import numpy as np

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
from kneesim.output.hdf5 import CONVENTIONS, FORMAT_VERSION, string_array, write_text
from kneesim.output.layout import (
    Coordinate,
    Field,
    component_coordinate,
    counter_coordinate,
    fibre_coordinate,
    label_coordinate,
    pose_fields,
    write_layout,
)

if TYPE_CHECKING:  # the exercises import this module for their layouts
    from kneesim.exercises.nervous_leg import NervousLegResult
    from kneesim.exercises.seated import SeatedEquilibrium


def write_header(f: h5py.File, *, exercise: str, scenario_yaml: str, parameters_yaml: str,
                 provenance: dict[str, str], solver: dict) -> None:  # fmt: skip
    """Root attributes, the resolved scenario and parameter set, provenance."""
    f.attrs["format"] = "kneesim-result"
    f.attrs["Conventions"] = CONVENTIONS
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


#: The seated static equilibrium (hip and ankle pinned); dimensions ``component``,
#: ``fibre``, ``body`` declared by the group itself.
EQUILIBRIUM_LAYOUT = (
    *pose_fields("femur", (), "femur anatomical-frame pose", lambda e: e.femur_pose),
    *pose_fields("tibia", (), "tibia anatomical-frame pose", lambda e: e.tibia_pose),
    Field("hip_position", "m", ("component",), "hip pin, global X, Y", lambda e: e.hip_m),
    Field("ankle_position", "m", ("component",), "ankle pin, global X, Y", lambda e: e.ankle_m),
    Field("hip_reaction", "N", ("component",), "force of the hip pin on the femur",
          lambda e: e.hip_reaction_n),
    Field("ankle_reaction", "N", ("component",), "force of the ankle pin on the tibia",
          lambda e: e.ankle_reaction_n),
    Field("contact_force", "N", ("component",), "tibio-femoral contact force on the femur",
          lambda e: e.contact_force_n),
    Field("fibre_force", "N", ("fibre",), "fibre force at equilibrium",
          lambda e: e.fibre_forces_n),
    Field("residual_moment", "N m", ("body",),
          "remaining moment: femur about the hip, tibia about the ankle", lambda e: e.residual_nm),
)  # fmt: skip
#: Bodies of the seated equilibrium's residual moments, in order.
EQUILIBRIUM_BODIES = ("femur", "tibia")


def write_equilibrium(g: h5py.Group, eq: SeatedEquilibrium) -> None:
    """Seated static equilibrium (hip and ankle pinned); :data:`EQUILIBRIUM_LAYOUT`."""
    g.attrs["flexion_deg"] = np.degrees(eq.flexion_rad)
    g.attrs["iterations"] = eq.iterations
    write_layout(g, eq, EQUILIBRIUM_LAYOUT, (
        component_coordinate(), fibre_coordinate(),
        label_coordinate("body", EQUILIBRIUM_BODIES, "body"),
    ))  # fmt: skip


def _body_index(r: NervousLegResult, body: str) -> int:
    return r.model.body_names.index(body)


def _fibre_column(col: int):
    return lambda r: r.fibre[:, :, col]


#: Summary of a nervous-leg case, always written.
CASE_SUMMARY_LAYOUT = (
    Field("period_amplitude", "m", ("period",),
          "half peak-to-peak femur CoM Y per period after the ramp",
          lambda r: r.period_amplitudes_m),
    Field("peak_fibre_force", "N", ("fibre",), "largest force per fibre, whole run",
          lambda r: r.fibre[:, :, FIB_FORCE].max(axis=0)),
)  # fmt: skip


def case_history_layout(bodies: tuple[str, ...]) -> tuple[Field, ...]:
    """Time histories of a nervous-leg case (``bodies``: the model's moving bodies)."""
    poses = tuple(f for b in bodies for f in (
        *pose_fields(f"pose/{b}", ("time",), f"{b} centre-of-mass pose",
                     lambda r, b=b: r.pose[:, _body_index(r, b)]),
        Field(f"velocity/{b}_linear", "m/s", ("time", "component"),
              f"{b} centre-of-mass velocity: X, Y",
              lambda r, b=b: r.velocity[:, _body_index(r, b), :2]),
        Field(f"velocity/{b}_angular", "rad/s", ("time",), f"{b} angular velocity",
              lambda r, b=b: r.velocity[:, _body_index(r, b), 2]),
    ))  # fmt: skip
    nq = lambda r: r.model.layout.nq  # noqa: E731
    return (
        Field("generalized_coordinates", "rad", ("time", "coordinate"), "bone rotations",
              lambda r: r.states[:, :nq(r)]),
        Field("generalized_velocities", "rad/s", ("time", "coordinate"),
              "bone angular velocities", lambda r: r.states[:, nq(r):]),
        *poses,
        Field("fibres/length", "m", ("time", "fibre"), "fibre length", _fibre_column(FIB_LENGTH)),
        Field("fibres/strain", "1", ("time", "fibre"), "fibre strain (L - L0) / L0",
              _fibre_column(FIB_STRAIN)),
        Field("fibres/strain_rate", "1/s", ("time", "fibre"), "fibre strain rate",
              _fibre_column(FIB_STRAIN_RATE)),
        Field("fibres/elastic_force", "N", ("time", "fibre"), "elastic fibre force",
              _fibre_column(FIB_ELASTIC)),
        Field("fibres/alpha", "1", ("time", "fibre"), "viscoelastic factor alpha",
              _fibre_column(FIB_ALPHA)),
        Field("fibres/force", "N", ("time", "fibre"), "fibre force", _fibre_column(FIB_FORCE)),
        Field("fibres/alpha_clipped", "1", ("time", "fibre"),
              "strain rate outside the fitted range of the viscoelastic factor",
              _fibre_column(FIB_CLIPPED), flag=True),
        Field("contact/tibiofemoral/force", "N", ("time", "component"),
              "tibio-femoral contact force on the femur", lambda r: r.contact[:, 0, [CON_FX,
                                                                                    CON_FY]]),
        Field("contact/tibiofemoral/area", "m^2", ("time",), "overlap area",
              lambda r: r.contact[:, 0, CON_AREA]),
        Field("contact/tibiofemoral/point", "m", ("time", "component"),
              "force-weighted overlap centroid", lambda r: r.contact[:, 0, [CON_PX, CON_PY]]),
        Field("contact/tibiofemoral/regions", "1", ("time",), "number of overlap regions",
              lambda r: r.contact[:, 0, CON_REGIONS]),
        Field("ankle/position", "m", ("time", "component"), "driven ankle pin",
              lambda r: r.ankle_m),
        Field("ankle/reaction", "N", ("time", "component"), "force of the ankle pin on the tibia",
              lambda r: r.reaction[:, _body_index(r, "tibia")]),
        Field("hip/reaction", "N", ("time", "component"), "force of the hip pin on the femur",
              lambda r: r.reaction[:, _body_index(r, "femur")]),
    )  # fmt: skip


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
    coords = [fibre_coordinate(), counter_coordinate(
        "period", len(r.period_amplitudes_m), "period number after the excitation ramp")]
    write_layout(g, r, CASE_SUMMARY_LAYOUT, coords)
    if not save_histories:
        return
    bodies = tuple(r.model.body_names)
    write_layout(g, r, case_history_layout(bodies), (
        Coordinate("time", r.time_s, "s", "time"), component_coordinate(),
        label_coordinate("coordinate", r.model.layout.names, "generalised coordinate"),
    ))  # fmt: skip


#: Relative amplitude against frequency over the cases of one run (rows sorted by
#: frequency; ``frequency`` is the coordinate).
FREQUENCY_RESPONSE_LAYOUT = (
    Field("amplitude", "m", ("frequency",), "ankle amplitude",
          lambda rows: [r["amplitude_m"] for r in rows]),
    Field("relative_amplitude", "1", ("frequency",),
          "femur CoM Y amplitude / ankle amplitude (half peak-to-peak, steady state)",
          lambda rows: [r["relative_amplitude"] for r in rows]),
    Field("harmonic_relative_amplitude", "1", ("frequency",), "first-harmonic amplitude ratio",
          lambda rows: [r["harmonic_relative_amplitude"] for r in rows]),
    Field("phase", "rad", ("frequency",),
          "first-harmonic phase of the femur relative to the ankle",
          lambda rows: [r["harmonic_phase_rad"] for r in rows]),
    Field("steady_state_reached", "1", ("frequency",), "steady state reached",
          lambda rows: [r["steady_state_reached"] for r in rows], flag=True),
    Field("status", "1", ("frequency",), "case status: ok | failed",
          lambda rows: string_array(r["status"] for r in rows)),
)  # fmt: skip


def write_frequency_response(g: h5py.Group, rows: list[dict]) -> None:
    """Relative amplitude against frequency over the cases of one run."""
    rows = sorted(rows, key=lambda r: r["frequency_hz"])
    freq = Coordinate("frequency", np.asarray([r["frequency_hz"] for r in rows], dtype=float),
                      "Hz", "excitation frequency")  # fmt: skip
    write_layout(g, rows, FREQUENCY_RESPONSE_LAYOUT, (freq,))
