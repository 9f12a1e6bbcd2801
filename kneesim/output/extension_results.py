"""HDF5 layout and plots of the knee-extension exercise (thesis chapter VI, Figs. 36-41).

Layout of the group written by :func:`write_knee_extension` (``n`` samples; every dataset
has a ``units`` attribute; forces are global components)::

    attrs: exercise="knee_extension", reached_full_extension, status, message,
           start_flexion_rad, preload_n, wall_time_s
    time                        (n,)    s       coordinate; fibre, component: coordinates
    knee_flexion                (n,)    rad     theta_femur - theta_tibia (0 = full extension)
    patella_flexion             (n,)    rad     theta_femur - theta_patella
    pose/<body>_position        (n, 2)  m       centre of mass X, Y (femur, tibia, patella)
    pose/<body>_angle           (n,)    rad     body angle theta
    fibres/force                (n, 10) N       ligament fibres (Table 4 order)
    patellar_tendon/force       (n,)    N
    tf_contact/force            (n, 2)  N       on the femur
    tf_contact/magnitude        (n,)    N
    tf_contact/point            (n, 2)  m       force-weighted centroid (NaN without contact)
    pf_contact/force            (n, 2)  N       on the patella (trochlea + condyle pairs)
    pf_contact/magnitude        (n,)    N
    pf_contact/point            (n, 2)  m       force-weighted centroid (NaN without contact)
    quadriceps/force            (n,)    N       magnitude
    quadriceps/wrapped          (n,)    1       1 while wrapped over the femur
    quadriceps/wrap_point       (n, 2)  m       tangent point (the origin when not wrapped)
    smoothed/...                                (optional) robust LOESS of the scalar series
                                                above against time; attrs method, span

Plots read the file only (matplotlib, Agg backend).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np

from kneesim.analysis.smoothing import robust_loess, robust_loess_on_support
from kneesim.model.kernel import (
    CON_FX,
    CON_FY,
    CON_PX,
    CON_PY,
    FIB_FORCE,
    QF_FORCE,
    QF_WRAP_X,
    QF_WRAP_Y,
    QF_WRAPPED,
)
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.hdf5 import write_dims
from kneesim.output.layout import (
    Coordinate,
    Field,
    component_coordinate,
    fibre_coordinate,
    pose_fields,
    write_layout,
)

if TYPE_CHECKING:  # the exercise imports this module for its layout
    from kneesim.exercises.knee_extension import KneeExtensionResult

EXTENSION_GROUP = "knee_extension"
SMOOTHED_SERIES = ("patella_flexion", "fibres/force", "patellar_tendon/force",
                   "tf_contact/magnitude", "pf_contact/magnitude", "quadriceps/force")  # fmt: skip
#: The smoothed series that cannot be negative (tensions, contact magnitudes): smoothed on
#: their support, so a force that is zero in the raw series stays zero.
TENSION_SERIES = SMOOTHED_SERIES[1:]


def _pair_sum(contact: np.ndarray, pairs: list[int]):
    """Summed force, magnitude and force-weighted point over contact pairs."""
    force = contact[:, pairs][:, :, [CON_FX, CON_FY]].sum(axis=1)
    mags = np.hypot(contact[:, pairs, CON_FX], contact[:, pairs, CON_FY])
    weight = mags.sum(axis=1)
    point = np.full((len(contact), 2), np.nan)
    ok = weight > 0
    for k, col in enumerate((CON_PX, CON_PY)):
        point[ok, k] = (mags[ok] * contact[ok][:, pairs, col]).sum(axis=1) / weight[ok]
    return force, np.hypot(force[:, 0], force[:, 1]), point


def _pair_field(name: str, pairs_of, on: str) -> tuple[Field, ...]:
    def part(k):
        return lambda r: _pair_sum(r.contact, pairs_of(r))[k]

    return (
        Field(f"{name}/force", "N", ("time", "component"), f"contact force {on}", part(0)),
        Field(f"{name}/magnitude", "N", ("time",), "contact force magnitude", part(1)),
        Field(f"{name}/point", "m", ("time", "component"),
              "force-weighted centroid (NaN without contact)", part(2)),
    )


def extension_layout(bodies: tuple[str, ...]) -> tuple[Field, ...]:
    """The knee-extension group (``time`` the coordinate; ``bodies`` the moving bodies)."""
    nl = len(FIBRE_NAMES)
    return (
        Field("knee_flexion", "rad", ("time",), "theta_femur - theta_tibia (0 = full extension)",
              lambda r: r.flexion_rad),
        Field("patella_flexion", "rad", ("time",), "theta_femur - theta_patella",
              lambda r: r.patella_flexion_rad),
        *(f for b, body in enumerate(bodies) for f in pose_fields(
            f"pose/{body}", ("time",), f"{body} centre-of-mass pose", lambda r, b=b: r.pose[:, b])),
        Field("fibres/force", "N", ("time", "fibre"), "ligament fibre force",
              lambda r: r.fibre[:, :nl, FIB_FORCE]),
        Field("patellar_tendon/force", "N", ("time",), "patellar tendon force",
              lambda r: r.fibre[:, nl, FIB_FORCE]),
        *_pair_field("tf_contact", lambda r: [0], "on the femur"),
        *_pair_field("pf_contact", lambda r: list(range(1, r.contact.shape[1])),
                     "on the patella (trochlea + condyle pairs)"),
        Field("quadriceps/force", "N", ("time",), "quadriceps force magnitude",
              lambda r: r.quad[:, QF_FORCE]),
        Field("quadriceps/wrapped", "1", ("time",), "quadriceps wrapped over the femur",
              lambda r: r.quad[:, QF_WRAPPED], flag=True),
        Field("quadriceps/wrap_point", "m", ("time", "component"),
              "tangent point (the origin when not wrapped)",
              lambda r: r.quad[:, [QF_WRAP_X, QF_WRAP_Y]]),
    )  # fmt: skip


def write_knee_extension(g: h5py.Group, r: KneeExtensionResult, smoothing_span: float | None):
    """Write one extension run into ``g`` (:func:`extension_layout`)."""
    g.attrs["exercise"] = "knee_extension"
    g.attrs["reached_full_extension"] = bool(r.reached_full_extension)
    g.attrs["status"], g.attrs["message"] = r.status, r.message
    g.attrs["start_flexion_rad"] = r.equilibrium.flexion_rad
    g.attrs["preload_n"] = r.equilibrium.preload_n
    g.attrs["release_s"] = r.settings.release_s  # withdrawal of the starting support [s]
    g.attrs["wall_time_s"] = r.stats.get("wall_time_s", np.nan)
    write_layout(g, r, extension_layout(tuple(r.model.body_names)), (
        Coordinate("time", r.time_s, "s", "time"), fibre_coordinate(), component_coordinate(),
    ))  # fmt: skip
    if smoothing_span is not None:
        s = g.create_group("smoothed")
        s.attrs["method"] = ("robust LOESS (local quadratic, tricube, bisquare), against time; "
                             "forces on their support only (zero stays zero)")  # fmt: skip
        s.attrs["span"] = smoothing_span
        s.attrs["label"] = "smoothed"
        for name in SMOOTHED_SERIES:
            data = g[name][:]
            cols = data.reshape(len(data), -1)
            smooth = robust_loess_on_support if name in TENSION_SERIES else robust_loess
            out = np.column_stack([smooth(r.time_s, c, smoothing_span) for c in cols.T])
            dims = [d[0].name.rsplit("/", 1)[-1] for d in g[name].dims]
            write_dims(s, name, out.reshape(data.shape), g[name].attrs["units"], dims,
                       f"{g[name].attrs['long_name']}, smoothed (robust LOESS)")


def plot_knee_extension(g: h5py.Group, base: Path) -> list[Path]:
    """Thesis Figs. 36-41 equivalents against knee flexion angle; one PNG per figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    flex = np.rad2deg(g["knee_flexion"][:])
    smoothed = g.get("smoothed")
    fibres = list(g["fibre"].asstr()[:])
    figures = [
        ("quadriceps", "quadriceps force [N]", [("quadriceps", "quadriceps/force", None)]),
        ("patella_flexion", "patellar flexion [deg]",
         [("patella", "patella_flexion", "deg")]),
        ("acl", "ACL fibre force [N]",
         [(f, "fibres/force", fibres.index(f)) for f in LIGAMENT_FIBRES["ACL"]]),
        ("pcl", "PCL fibre force [N]",
         [(f, "fibres/force", fibres.index(f)) for f in LIGAMENT_FIBRES["PCL"]]),
        ("tf_contact", "tibio-femoral contact force [N]",
         [("TF contact", "tf_contact/magnitude", None)]),
        ("pf_contact", "patello-femoral contact force [N]",
         [("PF contact", "pf_contact/magnitude", None)]),
    ]  # fmt: skip
    written = []
    title = extension_title(g)
    for tag, ylabel, lines in figures:
        fig, ax = plt.subplots(figsize=(7, 4))
        for i, (label, name, col) in enumerate(lines):
            colour = f"C{i}"  # raw and smoothed of one quantity share its colour
            with_smooth = smoothed is not None and name in smoothed
            for src, suffix in ((g, " (raw)" if with_smooth else ""), (smoothed, " (smoothed)")):
                if src is None or name not in src:
                    continue
                y = src[name][:]
                y = np.rad2deg(y) if col == "deg" else (y[:, col] if isinstance(col, int) else y)
                raw = src is g
                ax.plot(flex, y, "-", color=colour, lw=0.8 if raw and with_smooth else 1.4,
                        alpha=0.45 if raw and with_smooth else 1.0, label=label + suffix)
        ax.set_title(title)
        ax.legend()
        written.append(save_flexion_figure(fig, ax, ylabel, base, tag))
    return written


def extension_title(g: h5py.Group) -> str:
    """The study of a knee-extension group: condition, ligament model, smoothing."""
    f = g.file
    import yaml

    scenario = yaml.safe_load(f["scenario"][()]) if "scenario" in f else {}
    deficiencies = (scenario or {}).get("deficiencies") or {}
    condition = ", ".join(f"{k} {v:.0%}" for k, v in deficiencies.items()) or "intact"
    model = (scenario or {}).get("ligament_model", "?")
    smoothing = (f", raw and robust-LOESS smoothed (span {g['smoothed'].attrs['span']:g})"
                 if "smoothed" in g else "")  # fmt: skip
    reached = "" if g.attrs.get("reached_full_extension", True) else ", full extension not reached"
    return f"knee extension: {condition}, {model} ligaments{smoothing}{reached}"


def save_flexion_figure(fig, ax, ylabel: str, base: Path, tag: str) -> Path:
    """Label an against-knee-flexion figure, save it as ``<base>_<tag>.png`` and close it."""
    import matplotlib.pyplot as plt

    ax.set_xlabel("knee flexion [deg]")
    ax.set_ylabel(ylabel)
    ax.invert_xaxis()  # extension runs from the start flexion to 0
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = base.with_name(f"{base.name}_{tag}.png")
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
