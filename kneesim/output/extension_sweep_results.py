"""HDF5 layout and plots of a knee-extension sweep (conditions x ligament models).

``/`` (attributes ``format = "kneesim-extension-sweep"``, ``status`` running | ok | failed |
interrupted, ``wall_time_s``, provenance; text datasets ``scenario`` and ``parameters``)
``/extension_sweep``
    ``condition`` (labels), ``model``, ``fibre``, ``flexion`` [rad]: dimension scales;
    ``strength(condition, fibre)`` [1];
    ``runs/``: one row per case (``case_id``, ``hash``, ``condition_index``,
    ``model_index``, ``status``, ``message``, ``reached_full_extension``, ``t_end`` [s],
    ``wall_time`` [s], ``worker``, ``reused`` (1: copied by ``--resume`` from the earlier
    file, matched by the case hash of :mod:`kneesim.study.hashing`));
    ``cases/<case_id>``: the whole run, in the single-run layout of
    :mod:`kneesim.output.extension_results` (raw series; no smoothing);
    on the common flexion grid (the start flexion, then every :data:`FLEXION_STEP_DEG`
    degrees down to 0), each series read at the first time the knee passes each angle, NaN
    where a case did not get there: ``time``, ``patella_flexion``, ``patellar_tendon_force``,
    ``quadriceps_force``, ``tf_contact_force``, ``pf_contact_force`` (condition, model,
    flexion) and ``fibre_force`` (condition, model, flexion, fibre).

Every write goes through :func:`kneesim.output.hdf5.atomic_h5`, so an interrupted sweep
leaves a valid file with every case finished before the interruption.
"""

from __future__ import annotations

import io
from pathlib import Path

import h5py
import numpy as np

from kneesim.errors import KneesimUserError
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.extension_results import save_flexion_figure, write_knee_extension
from kneesim.output.hdf5 import (
    atomic_h5,
    has_format,
    open_for_reading,
    string_array,
    write,
    write_dims,
    write_scale,
)
from kneesim.output.results import write_header

EXTENSION_SWEEP_FORMAT = "kneesim-extension-sweep"
GROUP = "extension_sweep"
#: Spacing of the common knee-flexion grid the cases are compared on [deg].
FLEXION_STEP_DEG = 1.0
#: An angle counts as reached within this much [rad]: above the full-extension event's
#: tolerance (1e-6 rad), so a run that stopped at full extension reaches the grid's 0.
PASSAGE_TOL_RAD = 1e-5
#: Grid series: name, source dataset in a case group, units, description.
GRID_SERIES = (
    ("time", "time", "s", "first time the knee passes the angle"),
    ("patella_flexion", "patella_flexion", "rad", "theta_femur - theta_patella"),
    ("patellar_tendon_force", "patellar_tendon/force", "N", ""),
    ("quadriceps_force", "quadriceps/force", "N", ""),
    ("tf_contact_force", "tf_contact/magnitude", "N", "tibio-femoral contact force"),
    ("pf_contact_force", "pf_contact/magnitude", "N", "patello-femoral contact force"),
    ("fibre_force", "fibres/force", "N", "ligament fibre force, Table 4 order"),
)


def flexion_grid(start_flexion_rad: float) -> np.ndarray:
    """The common grid, decreasing: the start flexion, then every multiple of
    :data:`FLEXION_STEP_DEG` below it down to 0 [rad]."""
    start_deg = float(np.rad2deg(start_flexion_rad))
    below = np.arange(0.0, start_deg - 1e-9, FLEXION_STEP_DEG)
    return np.deg2rad(np.concatenate([[start_deg], below[::-1]]))


def create_extension_sweep_file(path: Path, header: dict, labels, strengths, models,
                                cases: list[tuple[str, str, int, int]]) -> None:  # fmt: skip
    """The file before any case has finished: coordinates and a pending run table."""
    with atomic_h5(path) as f:
        write_header(f, **header)
        f.attrs["format"] = EXTENSION_SWEEP_FORMAT
        f.attrs["status"] = "running"
        g = f.create_group(GROUP)
        write_scale(g, "condition", string_array(labels), "1")
        write_scale(g, "model", string_array(models), "1")
        write_scale(g, "fibre", string_array(FIBRE_NAMES), "1")
        write_dims(g, "strength", strengths, "1", (g["condition"], g["fibre"]),
                        "strength fraction")  # fmt: skip
        runs = g.create_group("runs")
        n = len(cases)
        write(runs, "case_id", string_array(c[0] for c in cases), "1")
        write(runs, "hash", string_array(c[1] for c in cases), "1")
        write(runs, "condition_index", np.array([c[2] for c in cases]), "1")
        write(runs, "model_index", np.array([c[3] for c in cases]), "1")
        write(runs, "status", string_array(["pending"] * n), "1")
        write(runs, "message", string_array([""] * n), "1")
        write(runs, "reached_full_extension", np.zeros(n, dtype=bool), "1")
        write(runs, "t_end", np.full(n, np.nan), "s", "time the run stopped")
        write(runs, "wall_time", np.full(n, np.nan), "s")
        write(runs, "worker", string_array([""] * n), "1")
        write(runs, "reused", np.zeros(n, dtype=np.int8), "1", "taken from --resume")
        g.create_group("cases")


def write_extension_case(path: Path, case_id: str, record) -> None:
    """Add one finished case (an ``ExtensionRecord``) and its run-table row."""
    with atomic_h5(path, "a") as f:
        g = f[GROUP]
        row = list(g["runs/case_id"].asstr()[:]).index(case_id)
        case = g["cases"].create_group(case_id)
        if record.result is not None:
            write_knee_extension(case, record.result, None)
        case.attrs["status"], case.attrs["message"] = record.status, record.message
        runs = g["runs"]
        runs["status"][row], runs["message"][row] = record.status, record.message
        runs["wall_time"][row], runs["worker"][row] = record.wall_time_s, record.worker
        if record.result is not None:
            runs["reached_full_extension"][row] = record.result.reached_full_extension
            runs["t_end"][row] = record.result.time_s[-1]


RUN_ROW_FIELDS = ("status", "message", "reached_full_extension", "t_end", "wall_time", "worker")


def previous_cases(path: Path) -> h5py.File | None:
    """An earlier extension-sweep file at ``path``, read into memory (for ``--resume``).

    In memory, so the new file can replace it on disk while finished cases are copied over.
    None if there is no file; a user error if it is not an extension sweep.
    """
    path = Path(path)
    if not path.exists():
        return None
    if not is_extension_sweep(path):
        raise KneesimUserError("--resume needs an earlier kneesim knee-extension sweep file "
                               "here; remove it or choose another -o", source=str(path))
    return h5py.File(io.BytesIO(path.read_bytes()), "r")


def finished_hashes(previous: h5py.File) -> dict[str, int]:
    """Row of every case with status ok in an earlier file, by case hash."""
    runs = previous[GROUP]["runs"]
    ids, cases = runs["case_id"].asstr()[:], previous[GROUP]["cases"]
    return {h: row for row, h in enumerate(runs["hash"].asstr()[:])
            if runs["status"].asstr()[row] == "ok" and ids[row] in cases}  # fmt: skip


def copy_finished_cases(path: Path, previous: h5py.File, reused: list[tuple[str, int]]) -> None:
    """Copy cases ``(new case_id, row in the earlier file)`` and their run-table rows."""
    if not reused:
        return
    with atomic_h5(path, "a") as f:
        runs, old_runs = f[GROUP]["runs"], previous[GROUP]["runs"]
        new_ids = list(runs["case_id"].asstr()[:])
        for case_id, old_row in reused:
            old_id = old_runs["case_id"].asstr()[old_row]
            previous.copy(previous[GROUP]["cases"][old_id], f[GROUP]["cases"], name=case_id)
            row = new_ids.index(case_id)
            for name in RUN_ROW_FIELDS:
                runs[name][row] = old_runs[name][old_row]
            runs["reused"][row] = 1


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
    for name, source, _, _ in GRID_SERIES:
        data = case[source][:]
        cols = data.reshape(len(data), -1)
        values = np.full((len(grid), cols.shape[1]), np.nan)
        for j in range(cols.shape[1]):
            values[ok, j] = np.interp(t[ok], time_s, cols[:, j])
        out[name] = values.reshape((len(grid),) + data.shape[1:])
    return out


def finish_extension_sweep_file(path: Path, status: str, wall_time_s: float) -> None:
    """The grid arrays from the finished cases, then the final status."""
    with atomic_h5(path, "a") as f:
        g = f[GROUP]
        runs = g["runs"]
        cases = g["cases"]
        starts = [cases[c].attrs["start_flexion_rad"] for c in cases
                  if "start_flexion_rad" in cases[c].attrs]  # fmt: skip
        if starts:
            grid = flexion_grid(float(starts[0]))
            write_scale(g, "flexion", grid, "rad")
            shape = (len(g["condition"]), len(g["model"]), len(grid))
            arrays = {name: np.full(shape + ((len(FIBRE_NAMES),) if name == "fibre_force"
                                             else ()), np.nan)
                      for name, *_ in GRID_SERIES}  # fmt: skip
            for row, case_id in enumerate(runs["case_id"].asstr()[:]):
                if case_id in cases and "time" in cases[case_id]:
                    c, m = int(runs["condition_index"][row]), int(runs["model_index"][row])
                    for name, values in _on_grid(cases[case_id], grid).items():
                        arrays[name][c, m] = values
            for name, _, units, desc in GRID_SERIES:
                dims = ("condition", "model", "flexion") + (("fibre",) if name == "fibre_force"
                                                            else ())  # fmt: skip
                write_dims(g, name, arrays[name], units, [g[d] for d in dims], desc)
        f.attrs["status"] = status
        f.attrs["wall_time_s"] = wall_time_s


def is_extension_sweep(path: Path) -> bool:
    """Whether ``path`` is a readable kneesim extension-sweep file."""
    return has_format(path, EXTENSION_SWEEP_FORMAT)


def extension_rows(path: Path) -> list[dict]:
    """Per-case summary rows: condition, model, status, time to extension, peak forces."""
    rows = []
    with open_for_reading(path) as f:
        g = f[GROUP]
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
            for c, cond in enumerate(conditions):
                for m, model in enumerate(models):
                    style = "--" if model == "elastic" else "-"
                    ax.plot(flex, values[c, m], style, lw=1.2, label=f"{cond}, {model}",
                            color=f"C{c}")  # fmt: skip
            ax.legend(fontsize="small")
            written.append(save_flexion_figure(fig, ax, ylabel, base, tag))
    return written
