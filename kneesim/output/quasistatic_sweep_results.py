"""Sweep layouts and plots of the passive-flexion and laxity exercises.

A sweep of either exercise is a case-by-case sweep file
(:mod:`kneesim.output.case_sweep_results`, ``format = "kneesim-case-sweep"``): every case
in its single-run layout (:mod:`kneesim.output.quasistatic_results`) under
``cases/<case_id>``, and the single-run series stacked over the conditions on the points
every case ran (the cases share the exercise block, so the same flexion angles or force
steps)::

    /passive_flexion_sweep                (group; coordinates condition, model, flexion,
                                           fibre, component)
        fibre_length, fibre_strain, fibre_force   (condition, flexion, fibre)      m, 1, N
        contact_force, contact_point_on_tibia, tibia_origin_in_femur,
        femoral_axis_on_tibia, tibia_position     (condition, flexion, component)  N or m
        contact_magnitude, contact_area, tibia_anterior_translation, tibia_angle
                                                  (condition, flexion)
    /laxity_sweep                         (coordinates condition, model, force, fibre,
                                           component)
        translation, hold_moment                  (condition, force)               m, N m
        fibre_length, fibre_strain, fibre_force   (condition, force, fibre)
        contact_force, contact_point_on_tibia, tibia_position  (condition, force, component)

There is no model dimension: both exercises use the elastic law (thesis Eqs. 35-37,
``alpha = 1``; the strain-rate factor has no meaning at equilibrium), so a sweep runs the
elastic model only (``models`` of the exercises' sweep plug-ins). Rows of a condition whose case
failed are NaN. ``xarray.open_dataset(path, group="laxity_sweep", engine="h5netcdf")`` reads
the arrays with named dimensions and coordinates. Run-table columns: ``evaluations`` [1]
(equilibrium residual evaluations of the case) and, for laxity, ``final_translation`` [m].
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kneesim.anatomy import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.case_sweep_results import (
    CaseSweepLayout,
    GridSeries,
    RunColumn,
    Scale,
    SummaryTable,
    fibre_scale,
    grid_of_first_case,
    row_index,
    same_points,
)
from kneesim.output.hdf5 import open_for_reading, string_array
from kneesim.output.layout import COMPONENTS
from kneesim.output.quasistatic_results import (
    LAXITY_LAYOUT,
    MM_PER_M,
    PASSIVE_FLEXION_LAYOUT,
    PLOT_DPI,
    write_laxity,
    write_passive_flexion,
)
from kneesim.output.sweep_parameters import lead_curves, read_parameters, title_suffix

CASE_SWEEP_FORMAT = "kneesim-case-sweep"
PASSIVE_FLEXION_SWEEP_GROUP = "passive_flexion_sweep"
LAXITY_SWEEP_GROUP = "laxity_sweep"
#: Single-run datasets not stacked on the grid: solver statistics, not results.
NOT_ON_GRID = ("evaluations",)
#: Ligaments in the summary tables (fibres summed).
TABLE_LIGAMENTS = ("ACL", "PCL", "MCL", "LCL")


def _grid_series(layout) -> tuple[GridSeries, ...]:
    """Every field of a single-run layout (all along its step), as a series of the same
    name."""
    return tuple(GridSeries(f.path, f.path, f.units, tuple(f.dims[1:]), f.description)
                 for f in layout if f.path not in NOT_ON_GRID)  # fmt: skip


def _scales() -> tuple[Scale, ...]:
    return (fibre_scale("fibre name (Table 4 order)"),
            Scale("component", string_array(COMPONENTS), "1", "vector component"))  # fmt: skip


def _evaluations() -> RunColumn:
    return RunColumn("evaluations", "1", 0, "equilibrium residual evaluations of the case",
                     lambda r: int(np.sum(r.evaluations)))  # fmt: skip


def _ligament_sum(fibre_values: np.ndarray, ligament: str) -> np.ndarray:
    """Sum over the fibres of a ligament (last axis in Table 4 order)."""
    cols = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES[ligament]]
    return fibre_values[..., cols].sum(axis=-1)


def _cell(value: float, scale: float = 1.0, fmt: str = ".1f") -> str:
    return "-" if not np.isfinite(value) else f"{value * scale:{fmt}}"


def _condition_rows(g: h5py.Group):
    """(condition label, status, index into the grid arrays' leading axes) per case of the
    run table (the leading axes: any swept parameters, then the condition)."""
    runs = g["runs"]
    conditions = g["condition"].asstr()[:]
    for row in range(len(runs["case_id"])):
        c = int(runs["condition_index"][row])
        yield conditions[c], runs["status"].asstr()[row], row_index(g, row, model_dim=False)


def passive_flexion_table(g: h5py.Group) -> SummaryTable:
    """Per condition the peak ligament forces and contact, and the last angle's translation."""
    rows = []
    done = "flexion" in g
    for label, status, c in _condition_rows(g):
        cells = ["-"] * (len(TABLE_LIGAMENTS) + 2)
        if done:
            force = g["fibre_force"][c]
            cells = [_cell(np.max(_ligament_sum(force, lig))) for lig in TABLE_LIGAMENTS]
            last = g["tibia_anterior_translation"][(*c, -1)]
            cells += [_cell(np.max(g["contact_magnitude"][c])), _cell(last, MM_PER_M, "+.2f")]
        rows.append((label, status, *cells))
    span = ""
    if done:
        flexion = np.degrees(g["flexion"][:])
        span = f" {flexion[0]:g}-{flexion[-1]:g} deg"
    return SummaryTable(f"passive flexion{span}: peak ligament forces (fibres summed) and "
                        "tibio-femoral contact (TF) [N]; anterior tibial translation at the "
                        "last angle (AP) [mm]",
                        ("condition", "status", *TABLE_LIGAMENTS, "TF", "AP"),
                        tuple(rows))  # fmt: skip


def laxity_table(g: h5py.Group) -> SummaryTable:
    """Per condition the translation and ligament forces at the full force."""
    rows = []
    done = "force" in g
    for label, status, c in _condition_rows(g):
        cells = ["-"] * (len(TABLE_LIGAMENTS) + 1)
        if done:
            force = g["fibre_force"][(*c, -1)]
            cells = [_cell(g["translation"][(*c, -1)], MM_PER_M, "+.2f")]
            cells += [_cell(_ligament_sum(force, lig)) for lig in TABLE_LIGAMENTS]
        rows.append((label, status, *cells))
    at = ""
    if done:
        flexion = [g["cases"][c].attrs["flexion_rad"] for c in g["cases"]
                   if "flexion_rad" in g["cases"][c].attrs]  # fmt: skip
        at = f" at {np.degrees(flexion[0]):g} deg" if flexion else ""
        at += f", {g['force'][-1]:+g} N"
    return SummaryTable(f"laxity test{at}: anterior tibial translation [mm] and ligament "
                        "forces (fibres summed) [N] at the full force",
                        ("condition", "status", "translation", *TABLE_LIGAMENTS), tuple(rows))


# ------------------------------------------------------------------------------------------
# Plots: one curve per condition
# ------------------------------------------------------------------------------------------


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt, fig, base: Path, tag: str) -> Path:
    out = base.with_name(f"{base.name}_{tag}.png")
    fig.tight_layout()
    fig.savefig(out, dpi=PLOT_DPI)
    plt.close(fig)
    return out


def _base(path: Path, output: Path | None) -> Path:
    base = (Path(output) if output is not None else Path(path)).with_suffix("")
    base.parent.mkdir(parents=True, exist_ok=True)
    return base


def _per_fibre(plt, g: h5py.Group, name: str, ylabel: str, flexion, conditions):
    fig, axes = plt.subplots(5, 2, figsize=(9, 12), sharex=True)
    for j, (fibre, ax) in enumerate(zip(FIBRE_NAMES, axes.flat, strict=True)):
        for c, (at, cond) in enumerate(lead_curves(read_parameters(g), conditions)):
            ax.plot(flexion, g[name][(*at, slice(None), j)], color=f"C{c}", lw=1.2, label=cond)
        ax.set_title(fibre, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    for ax in axes[-1]:
        ax.set_xlabel("knee flexion [deg]")
    axes[0, 0].legend(fontsize=7)
    return fig


def plot_passive_flexion_sweep(path: Path, output: Path | None = None) -> list[Path]:
    """Fibre strain, fibre force and the contact against flexion, one curve per condition."""
    plt = _pyplot()
    base = _base(path, output)
    with open_for_reading(path) as f:
        g = f[PASSIVE_FLEXION_SWEEP_GROUP]
        if "flexion" not in g:
            return []
        flexion = np.degrees(g["flexion"][:])
        conditions = g["condition"].asstr()[:]
        written = [
            _save(plt, _per_fibre(plt, g, "fibre_strain", "strain [-]", flexion, conditions),
                  base, "fibre_strain"),
            _save(plt, _per_fibre(plt, g, "fibre_force", "force [N]", flexion, conditions),
                  base, "fibre_force"),
        ]  # fmt: skip
        fig, axes = plt.subplots(3, 1, figsize=(7, 9), sharex=True)
        for c, (at, cond) in enumerate(lead_curves(read_parameters(g), conditions)):
            axes[0].plot(flexion, g["contact_magnitude"][at], color=f"C{c}", label=cond)
            axes[1].plot(flexion, g["contact_point_on_tibia"][(*at, slice(None), 0)] * MM_PER_M,
                         color=f"C{c}")  # fmt: skip
            axes[2].plot(flexion, g["tibia_anterior_translation"][at] * MM_PER_M, color=f"C{c}")
        axes[0].set_ylabel("TF contact force [N]")
        axes[1].set_ylabel("contact point on the tibia, x [mm]")
        axes[2].set_ylabel("anterior tibial translation [mm]")
        axes[2].set_xlabel("knee flexion [deg]")
        axes[0].legend(fontsize=8)
        axes[0].set_title("passive flexion, one curve per ligament condition"
                          + title_suffix(read_parameters(g)))
        for ax in axes:
            ax.grid(alpha=0.3)
        written.append(_save(plt, fig, base, "contact"))
    return written


def plot_laxity_sweep(path: Path, output: Path | None = None) -> list[Path]:
    """Force against translation (the clinical curve) and the ACL and PCL forces against the
    applied force, one curve per condition."""
    plt = _pyplot()
    base = _base(path, output)
    with open_for_reading(path) as f:
        g = f[LAXITY_SWEEP_GROUP]
        if "force" not in g:
            return []
        force = g["force"][:]
        conditions = g["condition"].asstr()[:]
        fig, axes = plt.subplots(2, 1, figsize=(7, 7.5))
        for c, (at, cond) in enumerate(lead_curves(read_parameters(g), conditions)):
            axes[0].plot(g["translation"][at] * MM_PER_M, force, "-o", ms=3, color=f"C{c}",
                         label=cond)  # fmt: skip
            for lig, style in (("ACL", "-"), ("PCL", "--")):
                axes[1].plot(force, _ligament_sum(g["fibre_force"][at], lig), style,
                             color=f"C{c}", label=f"{lig}, {cond}")  # fmt: skip
        axes[0].set_xlabel("anterior tibial translation [mm]")
        axes[0].set_ylabel("anterior force on the tibia [N]")
        axes[0].set_title("laxity test, one curve per ligament condition"
                          + title_suffix(read_parameters(g)))
        axes[1].set_xlabel("anterior force on the tibia [N]")
        axes[1].set_ylabel("ligament force, fibres summed [N]")
        for ax in axes:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
        return [_save(plt, fig, base, "laxity")]


_PASSIVE_FLEXION_SERIES = _grid_series(PASSIVE_FLEXION_LAYOUT)
_LAXITY_SERIES = _grid_series(LAXITY_LAYOUT)

#: Passive flexion, swept case by case (module docstring).
PASSIVE_FLEXION_SWEEP_LAYOUT = CaseSweepLayout(
    title="passive-flexion", format=CASE_SWEEP_FORMAT, group=PASSIVE_FLEXION_SWEEP_GROUP,
    write_case=write_passive_flexion, run_columns=(_evaluations(),), scales=_scales(),
    grid_dim="flexion", grid_units="rad", grid_description="knee flexion",
    grid_values=grid_of_first_case("flexion"),
    on_grid=same_points("flexion", _PASSIVE_FLEXION_SERIES), series=_PASSIVE_FLEXION_SERIES,
    model_dim=False, summary_table=passive_flexion_table, plot=plot_passive_flexion_sweep,
)  # fmt: skip

#: Laxity, swept case by case (module docstring).
LAXITY_SWEEP_LAYOUT = CaseSweepLayout(
    title="laxity", format=CASE_SWEEP_FORMAT, group=LAXITY_SWEEP_GROUP,
    write_case=write_laxity,
    run_columns=(RunColumn("final_translation", "m", np.nan, "anterior tibial translation at "
                           "the full force", lambda r: r.final_translation_m), _evaluations()),
    scales=_scales(), grid_dim="force", grid_units="N",
    grid_description="applied force, anterior positive", grid_values=grid_of_first_case("force"),
    on_grid=same_points("force", _LAXITY_SERIES), series=_LAXITY_SERIES, model_dim=False,
    summary_table=laxity_table, plot=plot_laxity_sweep,
)  # fmt: skip
