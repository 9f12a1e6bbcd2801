"""HDF5 layouts and plots of the passive-flexion and laxity exercises.

Each layout is declared once as a table of :class:`Field` rows (path, units, dimension
names, description, how to get it from the result); :func:`write_layout` writes it with
HDF5 dimension scales, so ``xarray.open_dataset(path, group=..., engine="h5netcdf")``
reads named dimensions (``flexion``, ``step``, ``fibre``, ``component``) with coordinates.

Passive flexion, group ``/passive_flexion`` (``k`` angles, ``n`` fibres)::

    flexion                     (flexion,)             rad   knee flexion (coordinate)
    fibre                       (fibre,)               -     fibre names (coordinate)
    component                   (component,)           -     "x", "y" (coordinate)
    fibre_length, fibre_strain, fibre_force  (flexion, fibre)   m, 1, N
    contact_force               (flexion, component)   N     on the tibia, global X, Y
    contact_magnitude           (flexion,)             N
    contact_point_on_tibia      (flexion, component)   m     tibial frame x, y
    contact_area                (flexion,)             m^2
    tibia_origin_in_femur       (flexion, component)   m     femoral frame x, y
    femoral_axis_on_tibia       (flexion, component)   m     posterior condyle centre
    tibia_anterior_translation  (flexion,)             m     from the first angle
    tibia_position              (flexion, component)   m     global X, Y
    tibia_angle                 (flexion,)             rad
    evaluations                 (flexion,)             1

Laxity, group ``/laxity`` (``k`` force steps; coordinates ``force``, ``fibre``,
``component``)::

    force                       (force,)               N     applied, anterior positive
    translation                 (force,)               m     anterior tibial translation
    fibre_length, fibre_strain, fibre_force  (force, fibre)     m, 1, N
    contact_force, contact_point_on_tibia    (force, component) N, m
    hold_moment                 (force,)               N m   moment of the flexion hold
    tibia_position              (force, component)     m
    evaluations                 (force,)               1

Plots read the file only (matplotlib, Agg backend).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import h5py
import numpy as np

from kneesim.anatomy import LIGAMENT_FIBRES
from kneesim.output.drawer_results import FIBRE_LINESTYLES, LIGAMENT_COLOURS
from kneesim.output.layout import (
    Coordinate,
    Field,
    component_coordinate,
    fibre_coordinate,
    renamed,
    write_layout,
)

PASSIVE_FLEXION_GROUP = "passive_flexion"
LAXITY_GROUP = "laxity"
MM_PER_M = 1e3
PLOT_DPI = 120


def _fibre_fields(step: str) -> tuple[Field, ...]:
    return (
        Field("fibre_length", "m", (step, "fibre"), "fibre length", lambda r: r.fibre_length_m),
        Field("fibre_strain", "1", (step, "fibre"), "fibre strain (L - L0) / L0",
              lambda r: r.fibre_strain),
        Field("fibre_force", "N", (step, "fibre"), "fibre tension (elastic law, alpha = 1)",
              lambda r: r.fibre_force_n),
    )  # fmt: skip


PASSIVE_FLEXION_LAYOUT = (
    *_fibre_fields("flexion"),
    Field("contact_force", "N", ("flexion", "component"),
          "tibio-femoral contact force on the tibia, global X, Y", lambda r: r.contact_force_n),
    Field("contact_magnitude", "N", ("flexion",), "tibio-femoral contact force magnitude",
          lambda r: r.contact_magnitude_n),
    Field("contact_point_on_tibia", "m", ("flexion", "component"),
          "contact point (force-weighted overlap centroid) in the tibial frame",
          lambda r: r.contact_point_on_tibia_m),
    Field("contact_area", "m^2", ("flexion",), "overlap area", lambda r: r.contact_area_m2),
    Field("tibia_origin_in_femur", "m", ("flexion", "component"),
          "tibial anatomical origin in the femoral frame", lambda r: r.tibia_origin_in_femur_m),
    Field("femoral_axis_on_tibia", "m", ("flexion", "component"),
          "femoral flexion axis (posterior condyle centre) in the tibial frame",
          lambda r: r.femoral_axis_on_tibia_m),
    Field("tibia_anterior_translation", "m", ("flexion",),
          "anterior tibial translation from the first angle, along the tibial axis",
          lambda r: r.tibia_anterior_m),
    Field("tibia_position", "m", ("flexion", "component"),
          "tibial anatomical origin, global X, Y (femur fixed at the origin)",
          lambda r: r.tibia_pose[:, :2]),
    Field("tibia_angle", "rad", ("flexion",), "tibial anatomical-frame angle (= -flexion)",
          lambda r: r.tibia_pose[:, 2]),
    Field("evaluations", "1", ("flexion",), "equilibrium residual evaluations",
          lambda r: r.evaluations),
)  # fmt: skip

LAXITY_LAYOUT = (
    Field("translation", "m", ("step",), "anterior tibial translation from the unloaded pose, "
          "along the tibial axis at the femoral flexion axis", lambda r: r.translation_m),
    *_fibre_fields("step"),
    Field("contact_force", "N", ("step", "component"),
          "tibio-femoral contact force on the tibia, global X, Y", lambda r: r.contact_force_n),
    Field("contact_point_on_tibia", "m", ("step", "component"),
          "contact point in the tibial frame", lambda r: r.contact_point_on_tibia_m),
    Field("hold_moment", "N m", ("step",), "moment the flexion hold applies to the tibia, "
          "about its origin", lambda r: r.hold_moment_nm),
    Field("tibia_position", "m", ("step", "component"), "tibial anatomical origin, global "
          "X, Y", lambda r: r.tibia_pose[:, :2]),
    Field("evaluations", "1", ("step",), "equilibrium residual evaluations",
          lambda r: r.evaluations),
)  # fmt: skip


def _coordinates(step: str, values, units: str, text: str, fibres) -> tuple[Coordinate, ...]:
    return (Coordinate(step, values, units, text), fibre_coordinate(fibres),
            component_coordinate())  # fmt: skip


def write_passive_flexion(group: h5py.Group, result) -> None:
    """Write a passive-flexion result (``PassiveFlexionResult``; module docstring)."""
    group.attrs.update({
        "exercise": "passive_flexion", "compressive_load_n": result.compressive_load_n,
        "gravity": result.gravity, "ligament_law": "elastic, thesis Eqs. 35-37 (alpha = 1)",
        "sign_convention": "femur fixed, anatomical frame on the global frame (+X anterior, "
        "+Y proximal); flexion positive; forces on the tibia",
    })  # fmt: skip
    coords = _coordinates("flexion", result.flexion_rad, "rad", "knee flexion",
                          result.fibre_names)  # fmt: skip
    write_layout(group, result, PASSIVE_FLEXION_LAYOUT, coords)


def write_laxity(group: h5py.Group, result) -> None:
    """Write a laxity result (``LaxityResult``; layout in the module docstring)."""
    group.attrs.update({
        "exercise": "laxity", "flexion_rad": result.flexion_rad,
        "compressive_load_n": result.compressive_load_n, "gravity": result.gravity,
        "final_translation_m": result.final_translation_m,
        "ligament_law": "elastic, thesis Eqs. 35-37 (alpha = 1)",
        "sign_convention": "force and translation along the tibial anterior axis, anterior "
        "positive; translation relative to the unloaded pose",
    })  # fmt: skip
    coords = _coordinates("step", result.force_n, "N", "applied force, anterior positive",
                          result.fibre_names)  # fmt: skip
    coords = (replace(coords[0], name="force"), *coords[1:])
    write_layout(group, result, renamed(LAXITY_LAYOUT, "step", "force"), coords)


# ------------------------------------------------------------------------------------------
# Plots
# ------------------------------------------------------------------------------------------


def _figure(rows: int, sharex: bool):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, 1, figsize=(7, 3.2 * rows), sharex=sharex)
    return plt, fig, np.atleast_1d(axes)


def _fibre_style(name: str) -> dict:
    """One colour per ligament, one line style per fibre within it (as the drawer plots)."""
    for ligament, fibres in LIGAMENT_FIBRES.items():
        if name in fibres:
            return {"color": LIGAMENT_COLOURS[ligament],
                    "linestyle": FIBRE_LINESTYLES[fibres.index(name)]}  # fmt: skip
    return {}


def _fibre_names(group: h5py.Group) -> list[str]:
    return [n.decode() if isinstance(n, bytes) else str(n) for n in group["fibre"][:]]


def plot_passive_flexion(group: h5py.Group, base: Path, title: str) -> list[Path]:
    """Fibre strain and force, contact force and point, tibial translation against flexion."""
    plt, fig, axes = _figure(4, sharex=True)
    flexion = np.degrees(group["flexion"][:])
    names = _fibre_names(group)
    for j, name in enumerate(names):
        axes[0].plot(flexion, group["fibre_strain"][:, j], label=name, **_fibre_style(name))
        axes[1].plot(flexion, group["fibre_force"][:, j], label=name, **_fibre_style(name))
    axes[0].set_ylabel("fibre strain [-]")
    axes[0].axhline(0.0, color="k", lw=0.5)
    axes[1].set_ylabel("fibre force [N]")
    axes[0].legend(ncol=5, fontsize=7)
    axes[2].plot(flexion, group["contact_magnitude"][:], "k")
    axes[2].set_ylabel("TF contact force [N]")
    axes[3].plot(flexion, group["contact_point_on_tibia"][:, 0] * MM_PER_M,
                 label="contact point on the tibia (x)")
    axes[3].plot(flexion, group["tibia_anterior_translation"][:] * MM_PER_M,
                 label="anterior tibial translation")  # fmt: skip
    axes[3].set_ylabel("[mm]")
    axes[3].legend(fontsize=8)
    axes[-1].set_xlabel("knee flexion [deg]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    out = base.with_name(f"{base.name}_passive_flexion.png")
    fig.tight_layout()
    fig.savefig(out, dpi=PLOT_DPI)
    plt.close(fig)
    return [out]


def plot_laxity(group: h5py.Group, base: Path, title: str) -> list[Path]:
    """Force against translation (the clinical curve) and the fibre forces against force."""
    plt, fig, axes = _figure(2, sharex=False)
    force = group["force"][:]
    axes[0].plot(group["translation"][:] * MM_PER_M, force, "k-o", ms=3)
    axes[0].set_xlabel("anterior tibial translation [mm]")
    axes[0].set_ylabel("anterior force [N]")
    names = _fibre_names(group)
    for j, name in enumerate(names):
        if np.max(group["fibre_force"][:, j]) > 0.0:
            axes[1].plot(force, group["fibre_force"][:, j], label=name, **_fibre_style(name))
    axes[1].set_xlabel("anterior force on the tibia [N]")
    axes[1].set_ylabel("fibre force [N]")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title(title)
    out = base.with_name(f"{base.name}_laxity.png")
    fig.tight_layout()
    fig.savefig(out, dpi=PLOT_DPI)
    plt.close(fig)
    return [out]
