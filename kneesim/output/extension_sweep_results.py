"""HDF5 layout and plots of a knee-extension sweep (conditions x ligament models).

The case-by-case sweep file of :mod:`kneesim.output.case_sweep_results` with
:data:`EXTENSION_SWEEP_LAYOUT`: ``format = "kneesim-extension-sweep"``, group
``/extension_sweep``; run-table columns ``reached_full_extension`` and ``t_end`` [s];
``cases/<case_id>`` in the single-run layout of :mod:`kneesim.output.extension_results`
(raw series; no smoothing); on the common flexion grid (the start flexion, then every
:data:`FLEXION_STEP_DEG` degrees down to 0), each series read at the first time the knee
passes each angle, NaN where a case did not get there: ``time``, ``patella_flexion``,
``patellar_tendon_force``, ``quadriceps_force``, ``tf_contact_force``, ``pf_contact_force``
(condition, model, flexion) and ``fibre_force`` (condition, model, flexion, fibre).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.case_sweep_results import (
    CaseSweepLayout,
    GridSeries,
    RunColumn,
    SummaryTable,
    fibre_scale,
    is_case_sweep,
)
from kneesim.output.extension_results import save_flexion_figure, write_knee_extension
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.sweep_parameters import lead_curves, read_parameters, title_suffix

EXTENSION_SWEEP_FORMAT = "kneesim-extension-sweep"
GROUP = "extension_sweep"
#: Spacing of the common knee-flexion grid the cases are compared on [deg].
FLEXION_STEP_DEG = 1.0
#: An angle counts as reached within this much [rad]: above the full-extension event's
#: tolerance (1e-6 rad), so a run that stopped at full extension reaches the grid's 0.
PASSAGE_TOL_RAD = 1e-5
#: Grid series: name, source dataset in a case group, units, description.
GRID_SERIES = (
    GridSeries("time", "time", "s", (), "first time the knee passes the angle"),
    GridSeries("patella_flexion", "patella_flexion", "rad", (), "theta_femur - theta_patella"),
    GridSeries("patellar_tendon_force", "patellar_tendon/force", "N", ()),
    GridSeries("quadriceps_force", "quadriceps/force", "N", ()),
    GridSeries("tf_contact_force", "tf_contact/magnitude", "N", (),
               "tibio-femoral contact force"),
    GridSeries("pf_contact_force", "pf_contact/magnitude", "N", (),
               "patello-femoral contact force"),
    GridSeries("fibre_force", "fibres/force", "N", ("fibre",),
               "ligament fibre force, Table 4 order"),
)  # fmt: skip


def flexion_grid(start_flexion_rad: float) -> np.ndarray:
    """The common grid, decreasing: the start flexion, then every multiple of
    :data:`FLEXION_STEP_DEG` below it down to 0 [rad]."""
    start_deg = float(np.rad2deg(start_flexion_rad))
    below = np.arange(0.0, start_deg - 1e-9, FLEXION_STEP_DEG)
    return np.deg2rad(np.concatenate([[start_deg], below[::-1]]))


def first_passage(flexion: np.ndarray, time_s: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Time the knee first reaches each grid flexion (NaN if it never does) [s].

    The running minimum of the flexion is non-increasing, so the first passage of an angle
    is where it crosses that angle; linear interpolation between the two samples around it.
    An angle within :data:`PASSAGE_TOL_RAD` of the lowest flexion reached counts as reached.
    """
    lowest = np.minimum.accumulate(flexion)
    out = np.full(len(grid), np.nan)
    for k, angle in enumerate(grid):
        if lowest[-1] - PASSAGE_TOL_RAD <= angle < lowest[-1]:
            angle = lowest[-1]  # reached within the tolerance: at the last sample
        i = int(np.searchsorted(-lowest, -angle, side="left"))
        if i >= len(lowest):
            continue
        if i == 0:
            out[k] = time_s[0]
            continue
        f0, f1 = lowest[i - 1], lowest[i]
        w = 0.0 if f1 == f0 else (f0 - angle) / (f0 - f1)
        out[k] = time_s[i - 1] + w * (time_s[i] - time_s[i - 1])
    return out


def _on_grid(case: h5py.Group, grid: np.ndarray) -> dict[str, np.ndarray]:
    time_s = case["time"][:]
    t = first_passage(case["knee_flexion"][:], time_s, grid)
    ok = np.isfinite(t)
    out = {}
    for series in GRID_SERIES:
        name, data = series.name, case[series.source][:]
        cols = data.reshape(len(data), -1)
        values = np.full((len(grid), cols.shape[1]), np.nan)
        for j in range(cols.shape[1]):
            values[ok, j] = np.interp(t[ok], time_s, cols[:, j])
        out[name] = values.reshape((len(grid),) + data.shape[1:])
    return out


def _flexion_grid_of(cases: h5py.Group) -> np.ndarray | None:
    starts = [cases[c].attrs["start_flexion_rad"] for c in cases
              if "start_flexion_rad" in cases[c].attrs]  # fmt: skip
    return flexion_grid(float(starts[0])) if starts else None


def is_extension_sweep(path: Path) -> bool:
    """Whether ``path`` is a readable kneesim extension-sweep file."""
    return is_case_sweep(path, EXTENSION_SWEEP_LAYOUT)


def extension_rows(path: Path) -> list[dict]:
    """Per-case summary rows: condition, model, status, time to extension, peak forces."""
    with open_for_reading(path) as f:
        return _rows(f[GROUP])


def _rows(g: h5py.Group) -> list[dict]:
    rows = []
    runs, cases = g["runs"], g["cases"]
    conditions, models = g["condition"].asstr()[:], g["model"].asstr()[:]
    for row, case_id in enumerate(runs["case_id"].asstr()[:]):
        out = {"case": case_id,
               "condition": conditions[int(runs["condition_index"][row])],
               "model": models[int(runs["model_index"][row])],
               "status": runs["status"].asstr()[row],
               "message": runs["message"].asstr()[row],
               "reached_full_extension": bool(runs["reached_full_extension"][row]),
               "t_end_s": float(runs["t_end"][row])}  # fmt: skip
        case = cases.get(case_id)
        if case is not None and "time" in case:
            fibres = case["fibres/force"][:]
            for lig in ("ACL", "PCL"):
                cols = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES[lig]]
                out[f"peak_{lig}_n"] = float(fibres[:, cols].sum(axis=1).max())
            out["peak_tf_n"] = float(case["tf_contact/magnitude"][:].max())
            out["peak_pf_n"] = float(case["pf_contact/magnitude"][:].max())
        rows.append(out)
    return rows


def extension_summary_table(g: h5py.Group) -> SummaryTable:
    """Per case the time to full extension and the peak forces."""
    cells = []
    for row in _rows(g):
        t = f"{row['t_end_s']:.4g}" if row["reached_full_extension"] else "not reached"
        peaks = [f"{row[k]:.1f}" if k in row else "-"
                 for k in ("peak_ACL_n", "peak_PCL_n", "peak_tf_n", "peak_pf_n")]  # fmt: skip
        cells.append((row["condition"], row["model"], row["status"], t, *peaks))
    return SummaryTable("knee extension: time to full extension t_full [s], peak forces [N] "
                        "of the ACL, PCL, tibio-femoral (TF) and patello-femoral (PF) contact",
                        ("condition", "model", "status", "t_full", "ACL", "PCL", "TF", "PF"),
                        tuple(cells))  # fmt: skip


def plot_extension_sweep(path: Path, output: Path | None = None) -> list[Path]:
    """Figs. 36-41 equivalents with one curve per condition and model; one PNG per figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    base = (Path(output) if output is not None else Path(path)).with_suffix("")
    base.parent.mkdir(parents=True, exist_ok=True)
    written = []
    with open_for_reading(path) as f:
        g = f[GROUP]
        if "flexion" not in g:
            return []
        flex = np.rad2deg(g["flexion"][:])
        conditions, models = g["condition"].asstr()[:], g["model"].asstr()[:]
        acl = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES["ACL"]]
        pcl = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES["PCL"]]
        figures = (
            ("quadriceps", "quadriceps force [N]", g["quadriceps_force"][:]),
            ("patella_flexion", "patellar flexion [deg]", np.rad2deg(g["patella_flexion"][:])),
            ("acl", "ACL force, both fibres [N]", g["fibre_force"][..., acl].sum(axis=-1)),
            ("pcl", "PCL force, both fibres [N]", g["fibre_force"][..., pcl].sum(axis=-1)),
            ("tf_contact", "tibio-femoral contact force [N]", g["tf_contact_force"][:]),
            ("pf_contact", "patello-femoral contact force [N]", g["pf_contact_force"][:]),
        )
        for tag, ylabel, values in figures:
            fig, ax = plt.subplots(figsize=(7, 4))
            for c, (at, cond) in enumerate(lead_curves(read_parameters(g), conditions)):
                for m, model in enumerate(models):
                    style = "--" if model == "elastic" else "-"
                    ax.plot(flex, values[(*at, m)], style, lw=1.2, label=f"{cond}, {model}",
                            color=f"C{c}")  # fmt: skip
            ax.legend(fontsize="small")
            if read_parameters(g):
                ax.set_title(title_suffix(read_parameters(g)).strip(),
                             fontsize="small")  # fmt: skip
            written.append(save_flexion_figure(fig, ax, ylabel, base, tag))
    return written


#: The knee extension's case-by-case sweep layout (module docstring).
EXTENSION_SWEEP_LAYOUT = CaseSweepLayout(
    title="knee-extension", format=EXTENSION_SWEEP_FORMAT, group=GROUP,
    write_case=lambda group, result: write_knee_extension(group, result, None),
    run_columns=(
        RunColumn("reached_full_extension", "1", False, "",
                  lambda r: r.reached_full_extension),
        RunColumn("t_end", "s", np.nan, "time the run stopped", lambda r: r.time_s[-1]),
    ),
    scales=(fibre_scale(),), grid_dim="flexion", grid_units="rad", grid_description="",
    grid_values=_flexion_grid_of, on_grid=_on_grid, series=GRID_SERIES, model_dim=True,
    summary_table=extension_summary_table, plot=plot_extension_sweep,
)  # fmt: skip
