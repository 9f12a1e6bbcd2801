"""HDF5 layout and plots of the ligament drawer test (thesis 4.6.4, Figs. 13-15).

Layout of the group written by :func:`write_drawer` (``k`` displacements, ``n`` fibres;
every dataset has a ``units`` attribute; forces are global components on the tibia)::

    attrs: exercise="drawer", mode, gravity, standing, relax_rotation, relaxed_coordinates,
           ligament_law, sign_convention, standing_evaluations
    displacement                 (k,)    m       coordinate: tibial origin along femoral AP
    fibre, component             coordinates: fibre names, "x", "y"
    femur_position, standing_position  (2,)  m;  femur_angle, standing_angle  rad
    tibia/pose_position          (k, 2)  m       anatomical-frame origin X, Y
    tibia/pose_angle             (k,)    rad     anatomical-frame angle theta
    tibia/com                    (k, 2)  m
    fibres/force                 (k, n)  N       magnitude
    fibres/force_x, force_y      (k, n)  N       global X, Y components on the tibia
    fibres/moment                (k, n)  N m     about the tibial centre of mass
    fibres/length                (k, n)  m
    fibres/strain                (k, n)  1
    ligament/force               (k, 2)  N       sum over fibres
    ligament/moment              (k,)    N m     sum about the tibial centre of mass
    contact/force_on_tibia       (k, 2)  N
    contact/area                 (k,)    m^2
    contact/point                (k, 2)  m       force-weighted centroid
    contact/regions              (k,)    1
    contact/at_outline_end       (k,)    1       1: an outline end lies inside a bone
    net/force                    (k, 2)  N       all forces on the tibia
    net/moment                   (k,)    N m     about the tibial anatomical origin
    drawer_force                 (k,)    N       AP force the hold applies (-net X)
    evaluations                  (k,)    1       solver residual evaluations (0 if held)

Plots read the file only (matplotlib, Agg backend).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from kneesim.errors import KneesimUserError
from kneesim.model.knee import LIGAMENT_FIBRES
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.layout import (
    Coordinate,
    Field,
    component_coordinate,
    fibre_coordinate,
    pose_fields,
    write_layout,
)
from kneesim.output.plots import study_title

if TYPE_CHECKING:  # the exercise imports this module for its layout
    from kneesim.exercises.drawer import DrawerResult

#: Name of the drawer group in a result file.
DRAWER_GROUP = "drawer"
MM_PER_M = 1e3
#: Plot colour per ligament and line style per fibre within it (order of LIGAMENT_FIBRES).
LIGAMENT_COLOURS = {"ACL": "C0", "PCL": "C3", "MCL": "C2", "LCL": "C1", "PSCAP": "C4"}
FIBRE_LINESTYLES = ("-", "--", ":")
PLOT_DPI = 120


#: The drawer group (``displacement`` is the coordinate; ``fibre``, ``component``).
DRAWER_LAYOUT = (
    *pose_fields("femur", (), "fixed femur, anatomical frame", lambda r: r.femur_pose),
    *pose_fields("standing", (), "tibia at zero displacement, anatomical frame",
                 lambda r: r.standing_pose),
    *pose_fields("tibia/pose", ("displacement",), "tibia anatomical frame",
                 lambda r: r.tibia_pose),
    Field("tibia/com", "m", ("displacement", "component"), "tibial centre of mass",
          lambda r: r.tibia_com_m),
    Field("fibres/force", "N", ("displacement", "fibre"), "fibre force magnitude",
          lambda r: r.fibre_force_n),
    Field("fibres/force_x", "N", ("displacement", "fibre"), "global X component on the tibia",
          lambda r: r.fibre_force_x_n),
    Field("fibres/force_y", "N", ("displacement", "fibre"), "global Y component on the tibia",
          lambda r: r.fibre_force_y_n),
    Field("fibres/moment", "N m", ("displacement", "fibre"),
          "moment on the tibia about its CoM", lambda r: r.fibre_moment_nm),
    Field("fibres/length", "m", ("displacement", "fibre"), "fibre length",
          lambda r: r.fibre_length_m),
    Field("fibres/strain", "1", ("displacement", "fibre"), "(L - L0) / L0",
          lambda r: r.fibre_strain),
    Field("ligament/force", "N", ("displacement", "component"), "sum of fibre forces on tibia",
          lambda r: r.ligament_force_n),
    Field("ligament/moment", "N m", ("displacement",),
          "sum of fibre moments about the tibial centre of mass (thesis Fig. 15)",
          lambda r: r.ligament_moment_nm),
    Field("contact/force_on_tibia", "N", ("displacement", "component"),
          "tibio-femoral contact force on the tibia", lambda r: r.contact_force_n),
    Field("contact/area", "m^2", ("displacement",), "overlap area", lambda r: r.contact_area_m2),
    Field("contact/point", "m", ("displacement", "component"), "force-weighted centroid",
          lambda r: r.contact_point_m),
    Field("contact/regions", "1", ("displacement",), "number of overlap lenses",
          lambda r: r.contact_regions),
    Field("contact/at_outline_end", "1", ("displacement",),
          "an outline end lies inside the other bone (contact not modelled there)",
          lambda r: r.contact_at_outline_end, flag=True),
    Field("net/force", "N", ("displacement", "component"),
          "resultant on the tibia: ligaments, contact (and gravity if on)",
          lambda r: r.net_force_n),
    Field("net/moment", "N m", ("displacement",),
          "resultant moment on the tibia about its anatomical origin", lambda r: r.net_moment_nm),
    Field("drawer_force", "N", ("displacement",),
          "anterior-posterior force the hold applies at the tibial origin",
          lambda r: r.drawer_force_n),
    Field("evaluations", "1", ("displacement",), "residual evaluations per step",
          lambda r: r.evaluations),
)  # fmt: skip


def write_drawer(group: h5py.Group, result: DrawerResult) -> None:
    """Write a :class:`DrawerResult` into ``group`` (:data:`DRAWER_LAYOUT`)."""
    s = result.settings
    group.attrs.update({
        "exercise": "drawer", "mode": s.mode, "gravity": s.gravity,
        "standing": s.standing_pose_kind, "relax_rotation": s.relax_rotation,
        "relaxed_coordinates": ",".join(s.relaxed_coordinates) if s.mode == "relaxed" else "",
        "ligament_law": "elastic, thesis Eqs. 35-37 (quasi-static: alpha = 1)",
        "sign_convention": "displacement > 0 anterior (+X); forces on the tibia, global axes "
        "(+X anterior, +Y proximal); moments counter-clockwise positive",
        "standing_evaluations": result.standing_evaluations,
    })  # fmt: skip
    write_layout(group, result, DRAWER_LAYOUT, (
        Coordinate("displacement", result.displacement_m, "m", "tibial origin displacement "
                   "along the femoral AP axis, anterior positive"),
        fibre_coordinate(result.fibre_names), component_coordinate(),
    ))  # fmt: skip


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _fibre_style(name: str) -> dict:
    """Colour by ligament, line style by fibre within the ligament."""
    for ligament, fibres in LIGAMENT_FIBRES.items():
        if name in fibres:
            return {"color": LIGAMENT_COLOURS.get(ligament, "0.4"),
                    "ls": FIBRE_LINESTYLES[fibres.index(name) % len(FIBRE_LINESTYLES)]}
    return {"color": "0.4", "ls": "-"}


def _shade_outline_end(ax, d_mm: np.ndarray, flagged: np.ndarray) -> None:
    """Grey bands where contact left the modelled outlines (results less reliable)."""
    if not flagged.any():
        return
    half = 0.5 * (np.min(np.diff(d_mm)) if len(d_mm) > 1 else 1.0)
    for i, x in enumerate(d_mm[flagged]):
        ax.axvspan(x - half, x + half, color="0.85", lw=0, zorder=0,
                   label="outline end inside a bone" if i == 0 else None)  # fmt: skip


def _save(plt, fig, ax, out: Path) -> Path:
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=PLOT_DPI)
    plt.close(fig)
    return out


def _plot_fibres(g: h5py.Group, component: str, out: Path) -> Path:
    """One line per fibre: a component of its force on the tibia against displacement."""
    plt = _figure()
    d_mm = g["displacement"][:] * MM_PER_M
    data = g[f"fibres/force_{component}"]
    names = list(g["fibre"].asstr()[:])
    fig, ax = plt.subplots(figsize=(8, 5))
    _shade_outline_end(ax, d_mm, g["contact/at_outline_end"][:].astype(bool))
    for i, name in enumerate(names):
        ax.plot(d_mm, data[:, i], marker="o", ms=3, lw=1.2, label=name, **_fibre_style(name))
    axis = {"x": "X (+ anterior)", "y": "Y (+ proximal)"}[component]
    ax.set_xlabel("tibial displacement relative to the femur [mm] (+ anterior)")
    ax.set_ylabel(f"{axis} component of fibre force on the tibia [{data.attrs['units']}]")
    ax.set_title(f"drawer test ({g.attrs['mode']}): {study_title(g.file)}\nfibre forces, "
                 f"{component.upper()} components")  # fmt: skip
    ax.legend(ncol=2, fontsize=8)
    return _save(plt, fig, ax, out)


def _plot_moment(g: h5py.Group, out: Path) -> Path:
    """Sum of the ligament moments about the tibial centre of mass against displacement."""
    plt = _figure()
    d_mm = g["displacement"][:] * MM_PER_M
    moment = g["ligament/moment"]
    fig, ax = plt.subplots(figsize=(8, 5))
    _shade_outline_end(ax, d_mm, g["contact/at_outline_end"][:].astype(bool))
    ax.plot(d_mm, moment[:], marker="o", ms=3, color="k", label="sum over fibres")
    ax.set_xlabel("tibial displacement relative to the femur [mm] (+ anterior)")
    ax.set_ylabel(f"ligament moment about the tibial CoM [{moment.attrs['units']}] (+ CCW)")
    ax.set_title(f"drawer test ({g.attrs['mode']}): {study_title(g.file)}\nsum of ligament "
                 "moments on the tibia")  # fmt: skip
    ax.legend()
    return _save(plt, fig, ax, out)


def _drawer_group(source: h5py.Group | str | Path) -> tuple[h5py.Group, h5py.File | None]:
    """The drawer group of an open group, or of a file (which the caller must close)."""
    if isinstance(source, h5py.Group):
        return source, None
    path = Path(source)
    f = open_for_reading(path)
    if DRAWER_GROUP not in f:
        f.close()
        raise KneesimUserError(f"no '{DRAWER_GROUP}' group; not a drawer-test result",
                               source=str(path))  # fmt: skip
    return f[DRAWER_GROUP], f


def plot_drawer(h5_group_or_path: h5py.Group | str | Path, out_png_stem: str | Path) -> list[Path]:
    """Draw the thesis's Figs. 13-15 equivalents from a drawer result; return the PNGs.

    Writes ``<stem>_fibre_force_x.png`` (Fig. 13: X components of the fibre forces),
    ``<stem>_fibre_force_y.png`` (Fig. 14: Y components) and ``<stem>_ligament_moment.png``
    (Fig. 15: sum of the ligament moments about the tibia), all against displacement [mm].
    A ``.png`` suffix on ``out_png_stem`` is dropped.
    """
    stem = Path(out_png_stem)
    if stem.suffix == ".png":
        stem = stem.with_suffix("")
    stem.parent.mkdir(parents=True, exist_ok=True)
    g, owned = _drawer_group(h5_group_or_path)
    try:
        return [
            _plot_fibres(g, "x", stem.with_name(f"{stem.name}_fibre_force_x.png")),
            _plot_fibres(g, "y", stem.with_name(f"{stem.name}_fibre_force_y.png")),
            _plot_moment(g, stem.with_name(f"{stem.name}_ligament_moment.png")),
        ]
    finally:
        if owned is not None:
            owned.close()
