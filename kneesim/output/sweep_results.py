"""HDF5 layout of a sweep: one file per sweep, readable by h5py and by xarray (h5netcdf).

Every array hangs on HDF5 dimension scales, so ``xarray.open_dataset(path,
engine="h5netcdf")`` gives ``relative_amplitude(condition, model, frequency)`` with labelled
coordinates, and ``group="runs"`` (or ``"analysis/resonance"``, ``"analysis/modes"``) the
other tables. Every dataset has a ``units`` attribute (``"1"`` if dimensionless).

``/`` (attributes: ``format = "kneesim-sweep"``, ``status`` running | ok | failed, counts,
provenance; text datasets ``scenario`` (resolved sweep YAML) and ``parameters``)
    ``condition``, ``model``, ``frequency`` [Hz], ``fibre``: dimension scales;
    ``relative_amplitude``, ``harmonic_relative_amplitude``, ``phase`` [rad],
    ``steady_state_reached``, ``status`` (0 pending, 1 ok, 2 failed), ``peak_contact_force``
    [N], ``wall_time`` [s]: (condition, model, frequency); ``amplitude(frequency)`` [m];
    ``strength(condition, fibre)``.
``/runs``: the run table, one row per case (dimension ``case``): id, hash, parameters,
    status, message, summaries, solver statistics, worker, ``reused`` (from ``--resume``).
``/cases/<case_id>``: per-case summary attributes (as in single-run files),
    ``period_amplitude`` [m], ``peak_fibre_force`` [N]; with ``--save-histories`` a link
    ``history`` to ``<file stem>.histories/<case hash>.h5`` (written atomically on its own,
    so the main file stays small and cheap to rewrite as cases finish).
``/conditions/<kk>``: label, deficiencies, hash, status; ``equilibrium`` (as in single runs).
``/analysis/resonance``: every peak, ``peaks_frequency``, ``peaks_height``,
    ``peaks_grid_frequency``, ``peaks_grid_height``, ``peaks_prominence``, ``peaks_at_edge``
    (condition, model, peak; by frequency, NaN past the last), and ``peak_frequency``,
    ``peak_height`` (condition, model): the highest interior peak (NaN if none).
``/analysis/modes``: ``natural_frequency``, ``damped_frequency`` [Hz], ``damping_ratio``,
    ``oscillatory`` (condition, model, linearisation, mode).

A sweep over parameters (``sweep.parameters``) adds one dimension scale per swept key
(named by the dotted key, with its units; :mod:`kneesim.output.sweep_parameters`) before
``condition`` in every grid array and analysis table, a run-table column per key and
``parameter_point``, and the point's values as the ``parameters`` attribute of each case
and condition group (``/conditions/<kk>`` then numbers the conditions of every point,
point-major). ``amplitude`` gains the parameter dimensions only if the amplitudes differ
between points. Without swept parameters the layout is exactly the one above.

Writes go through :func:`kneesim.output.hdf5.atomic_h5` (copy, update, rename), so a killed
sweep leaves a valid file holding every case finished before the kill.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import h5py
import numpy as np
import yaml

from kneesim.analysis.modes import LINEARISATIONS
from kneesim.errors import KneesimUserError
from kneesim.model.knee import FIBRE_NAMES
from kneesim.output.hdf5 import (
    CONVENTIONS,
    FORMAT_VERSION,
    atomic_h5,
    has_format,
    open_for_reading,
    string_array,
    write_dims,
    write_flag,
    write_scale,
)
from kneesim.output.layout import (
    Coordinate,
    Field,
    component_coordinate,
    fibre_coordinate,
    label_coordinate,
    pose_fields,
    write_layout,
)
from kneesim.output.results import write_equilibrium, write_header
from kneesim.output.sweep_parameters import (
    SweptParameter,
    grid_shape,
    point_index,
    point_label,
    point_labels,
    read_parameters,
    write_parameter_columns,
    write_parameter_scales,
)
from kneesim.output.sweep_tables import (
    REUSED_COLUMN,
    PreviousSweep,
    RunColumn,
    RunTable,
    attribute,
    create_columns,
    write_columns,
    write_rows,
)

if TYPE_CHECKING:  # what a condition stage gives; the exercises sit above this module
    from kneesim.exercises.seated import SeatedEquilibrium

SWEEP_FORMAT = "kneesim-sweep"
STATUS_OK, STATUS_FAILED = "ok", "failed"
STATUS_CODES = {"pending": 0, "ok": 1, "failed": 2}
STATUS_NAMES = {v: k for k, v in STATUS_CODES.items()}
#: Modes stored per condition and model: 2 nq eigenvalues at most (nq = 2 bone rotations).
MAX_MODES = 4

#: Run-table columns written from a CaseRecord, in order (after the grid coordinates).
RUN_COLUMNS = (
    RunColumn("status", "1", "pending", "ok | failed | pending", attribute("status")),
    RunColumn("message", "1", "", "why a case failed or is not steady", attribute("message")),
    RunColumn("steady_state_reached", "1", False, "amplitude settled (0/1)",
              attribute("steady_state_reached")),
    RunColumn("relative_amplitude", "1", np.nan, "femur CoM Y / ankle amplitude",
              attribute("relative_amplitude")),
    RunColumn("harmonic_relative_amplitude", "1", np.nan, "first harmonic",
              attribute("harmonic_relative_amplitude")),
    RunColumn("phase", "rad", np.nan, "first-harmonic phase of the femur",
              attribute("harmonic_phase_rad")),
    RunColumn("t_reached", "s", np.nan, "simulated time reached", attribute("t_reached_s")),
    RunColumn("wall_time", "s", np.nan, "wall time of the case in its worker",
              attribute("wall_time_s")),
    RunColumn("n_rhs", "1", 0, "right-hand-side evaluations", attribute("n_rhs")),
    RunColumn("n_accepted", "1", 0, "accepted steps", attribute("n_accepted")),
    RunColumn("n_rejected", "1", 0, "rejected steps", attribute("n_rejected")),
    RunColumn("peak_contact_force", "N", np.nan, "largest contact force, whole run",
              attribute("peak_contact_force_n")),
    RunColumn("alpha_clipped_fraction", "1", np.nan,
              "fraction of fibre samples with the strain rate outside the fitted range",
              attribute("alpha_clipped_fraction")),
    RunColumn("worker", "1", "", "host:pid of the worker that ran the case",
              attribute("worker")),
    RunColumn("peak_fibre_force", "N", np.nan, "largest force per fibre, whole run",
              attribute("peak_fibre_force_n"), dims=("fibre",)),
)  # fmt: skip
#: Grid arrays (condition, model, frequency): a run-table column placed on the grid, with
#: its units and description.
GRID_VARIABLES = (
    ("relative_amplitude", "1",
     "femur CoM Y amplitude / ankle amplitude (half peak-to-peak, steady state)"),
    ("harmonic_relative_amplitude", "1", "first-harmonic amplitude ratio"),
    ("phase", "rad", "first-harmonic phase of the femur (vs ankle)"),
    ("peak_contact_force", "N", "largest contact force, whole run"),
    ("wall_time", "s", "wall time of the case"),
)  # fmt: skip


#: History datasets of a case stored with ``--save-histories``: the dictionary the worker
#: hands over (keys as :data:`HISTORY_KEYS`) declared as a layout, in the single-run case
#: layout's names, so the nervous leg's time-response plot reads both.
HISTORY_KEYS = ("time", "generalized_coordinates", "generalized_velocities", "pose/femur",
                "pose/tibia", "ankle/position", "ankle/reaction", "hip/reaction",
                "fibres/force", "fibres/strain_rate", "fibres/alpha",
                "contact/tibiofemoral/force", "contact/tibiofemoral/area")  # fmt: skip
#: Generalised coordinates of the nervous leg: the two pinned bones rotate.
NERVOUS_LEG_COORDINATES = ("femur.theta", "tibia.theta")


def _key(name: str):
    return lambda h: h[name]


HISTORY_LAYOUT = (
    Field("generalized_coordinates", "rad", ("time", "coordinate"), "bone rotations",
          _key("generalized_coordinates")),
    Field("generalized_velocities", "rad/s", ("time", "coordinate"), "bone angular velocities",
          _key("generalized_velocities")),
    *pose_fields("pose/femur", ("time",), "femur centre-of-mass pose", _key("pose/femur")),
    *pose_fields("pose/tibia", ("time",), "tibia centre-of-mass pose", _key("pose/tibia")),
    Field("ankle/position", "m", ("time", "component"), "driven ankle pin",
          _key("ankle/position")),
    Field("ankle/reaction", "N", ("time", "component"), "force of the ankle pin on the tibia",
          _key("ankle/reaction")),
    Field("hip/reaction", "N", ("time", "component"), "force of the hip pin on the femur",
          _key("hip/reaction")),
    Field("fibres/force", "N", ("time", "fibre"), "fibre force", _key("fibres/force")),
    Field("fibres/strain_rate", "1/s", ("time", "fibre"), "fibre strain rate",
          _key("fibres/strain_rate")),
    Field("fibres/alpha", "1", ("time", "fibre"), "viscoelastic factor alpha",
          _key("fibres/alpha")),
    Field("contact/tibiofemoral/force", "N", ("time", "component"),
          "tibio-femoral contact force on the femur", _key("contact/tibiofemoral/force")),
    Field("contact/tibiofemoral/area", "m^2", ("time",), "overlap area",
          _key("contact/tibiofemoral/area")),
)  # fmt: skip


@dataclass
class CaseRecord:
    """Summary (and optional histories) of one case; what the sweep file stores."""

    hash: str
    status: str
    message: str
    frequency_hz: float
    amplitude_m: float
    viscoelastic: bool
    steady_state_reached: bool = False
    relative_amplitude: float = float("nan")
    harmonic_relative_amplitude: float = float("nan")
    harmonic_phase_rad: float = float("nan")
    t_reached_s: float = 0.0
    wall_time_s: float = 0.0
    n_rhs: int = 0
    n_accepted: int = 0
    n_rejected: int = 0
    peak_contact_force_n: float = float("nan")
    alpha_clipped_fraction: float = float("nan")
    peak_fibre_force_n: np.ndarray = field(default_factory=lambda: np.full(10, np.nan))
    period_amplitudes_m: np.ndarray = field(default_factory=lambda: np.zeros(0))
    histories: dict[str, np.ndarray] | None = None
    worker: str = ""
    index: int = -1


def history_path(path: Path, case_hash: str) -> Path:
    """Side file holding one case's time histories."""
    path = Path(path)
    return path.with_name(f"{path.stem}.histories") / f"{case_hash}.h5"


@dataclass(frozen=True)
class SweepLayout:
    """The grid as the file stores it (labels and per-case coordinates)."""

    conditions: tuple[str, ...]
    models: tuple[str, ...]
    frequencies_hz: tuple[float, ...]
    amplitudes_m: tuple[float, ...]
    strengths: np.ndarray  # (n_conditions, n_fibres)
    case_ids: tuple[str, ...]
    case_hashes: tuple[str, ...]
    case_grid_index: np.ndarray  # (n_cases, 3): condition, model, frequency
    #: Swept parameters (none: a plain sweep), each case's parameter point (n_cases,) and
    #: the ankle amplitudes per point (point, frequency) [m].
    parameters: tuple[SweptParameter, ...] = ()
    case_point: np.ndarray | None = None
    point_amplitudes_m: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        """(condition, model, frequency) of one parameter point."""
        return len(self.conditions), len(self.models), len(self.frequencies_hz)

    @property
    def full_shape(self) -> tuple[int, ...]:
        """The grid arrays' shape: (*swept keys, condition, model, frequency)."""
        return (*grid_shape(self.parameters), *self.shape)

    def point_of_case(self, i: int) -> int:
        return 0 if self.case_point is None else int(self.case_point[i])

    def case_index(self, i: int) -> tuple[int, ...]:
        """Index of case ``i`` into the grid arrays."""
        c, m, k = (int(x) for x in self.case_grid_index[i])
        return (*point_index(self.parameters, self.point_of_case(i)), c, m, k)

    def condition_index(self, flat: int) -> tuple[int, ...]:
        """Index into (*swept keys, condition) of a condition counted over all points."""
        n = len(self.conditions)
        return (*point_index(self.parameters, flat // n), flat % n)


def create_sweep_file(path: Path, layout: SweepLayout, header: dict,
                      condition_meta: list[dict], previous: PreviousSweep | None = None,
                      reused: list[tuple[int, int]] = ()) -> None:  # fmt: skip
    """Write a new sweep file: header, coordinates, pending cases and the ``reused`` ones
    (``(case index, row in the previous file)``, copied from ``previous``).

    The reused cases (from ``--resume``) go into the same atomic write, so no moment exists
    at which the file on disk has lost them.
    """
    with atomic_h5(path) as f:
        write_header(f, **header)
        f.attrs["format"] = SWEEP_FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["status"] = "running"
        f.attrs["n_cases"] = len(layout.case_ids)
        _write_coordinates(f, layout)
        _write_run_table(f, layout)
        conds = f.create_group("conditions")
        for k, meta in enumerate(condition_meta):
            g = conds.create_group(f"{k:02d}")
            g.attrs.update(label=meta["label"], hash=meta["hash"], status="pending", message="",
                           deficiencies=yaml.safe_dump(meta["deficiencies"]))  # fmt: skip
            if meta.get("parameters"):
                g.attrs["parameters"] = meta["parameters"]
        f.create_group("cases")
        if reused:
            rows = previous.copy(f, [(layout.case_ids[i], row) for i, row in reused])
            _place_cases(f, layout, list(rows), True)
        _update_counts(f)


#: Where a nervous-leg sweep file keeps its rows and cases (``--resume`` copies the
#: result columns of a reused row).
RUN_TABLE = RunTable("", "case", "case_hash", tuple(c.name for c in RUN_COLUMNS))


def _write_coordinates(f: h5py.File, layout: SweepLayout) -> None:
    swept = write_parameter_scales(f, layout.parameters)
    cond = write_scale(f, "condition", string_array(layout.conditions), "1", "ligament condition")
    model = write_scale(f, "model", string_array(layout.models), "1", "ligament model")
    freq = write_scale(f, "frequency", np.asarray(layout.frequencies_hz), "Hz", "excitation")
    fibre = write_scale(f, "fibre", string_array(FIBRE_NAMES), "1",
                        "ligament fibre (Table 4 order)")  # fmt: skip
    dims = (*swept, cond, model, freq)
    shape = layout.full_shape
    nan = np.full(shape, np.nan)
    for name, units, description in GRID_VARIABLES:
        write_dims(f, name, nan, units, dims, description)
    write_flag(f, "steady_state_reached", np.zeros(shape, dtype=bool),
               "steady state reached", dims)
    write_dims(f, "status", np.zeros(shape, dtype=np.int8), "1", dims, "case status",
         flag_values=np.array(list(STATUS_CODES.values()), dtype=np.int8),
         flag_meanings=" ".join(STATUS_CODES))  # fmt: skip
    per_point = layout.point_amplitudes_m
    if per_point is not None and len(per_point) > 1 and not np.all(per_point == per_point[0]):
        write_dims(f, "amplitude", per_point.reshape((*grid_shape(layout.parameters), -1)),
                   "m", (*swept, freq), "ankle amplitude")  # fmt: skip
    else:
        write_dims(f, "amplitude", np.asarray(layout.amplitudes_m), "m", (freq,),
                   "ankle amplitude")  # fmt: skip
    write_dims(f, "strength", layout.strengths, "1", (cond, fibre), "fibre strength fraction")


def _write_run_table(f: h5py.File, layout: SweepLayout) -> None:
    runs = f.create_group("runs")
    case = write_scale(runs, "case", string_array(layout.case_ids), "1", "case id")
    write_scale(runs, "fibre", string_array(FIBRE_NAMES), "1", "ligament fibre")
    write_columns(runs, GRID_COLUMNS, layout)
    if layout.parameters:
        write_parameter_columns(runs, layout.parameters, layout.case_point, case)
    create_columns(runs, (*RUN_COLUMNS, REUSED_COLUMN), len(layout.case_ids))


def _case_amplitudes(layout: SweepLayout) -> np.ndarray:
    """The ankle amplitude of every case [m] (per parameter point if they differ)."""
    idx = layout.case_grid_index
    if layout.point_amplitudes_m is not None and layout.case_point is not None:
        return layout.point_amplitudes_m[layout.case_point, idx[:, 2]]
    return np.asarray(layout.amplitudes_m)[idx[:, 2]]


#: Run-table columns known when the file is created, read from the ``SweepLayout`` (the
#: case's grid coordinates carry no description in the file: their names say it).
GRID_COLUMNS = (
    RunColumn("case_hash", "1", "", "hash of the resolved inputs and kneesim version "
              "(--resume key)", lambda lay: string_array(lay.case_hashes)),
    RunColumn("condition", "1", "", "",
              lambda lay: string_array(lay.conditions[i] for i in lay.case_grid_index[:, 0])),
    RunColumn("model", "1", "", "",
              lambda lay: string_array(lay.models[i] for i in lay.case_grid_index[:, 1])),
    RunColumn("frequency", "Hz", np.nan, "",
              lambda lay: np.asarray(lay.frequencies_hz)[lay.case_grid_index[:, 2]]),
    RunColumn("amplitude", "m", np.nan, "", _case_amplitudes),
)  # fmt: skip


def _update_counts(f: h5py.File) -> None:
    status = f["runs/status"].asstr()[...]
    f.attrs["n_done"] = int(np.sum(status != "pending"))
    f.attrs["n_failed"] = int(np.sum(status == "failed"))
    f.attrs["n_reused"] = int(np.sum(f["runs/reused"][...]))


def write_condition(path: Path, index: int, status: str, message: str, wall_time_s: float,
                    equilibrium: SeatedEquilibrium | None) -> None:  # fmt: skip
    """A condition's status, message, wall time [s] and seated equilibrium."""
    with atomic_h5(path, mode="a") as f:
        g = f["conditions"][f"{index:02d}"]
        g.attrs["status"] = status
        g.attrs["message"] = message
        g.attrs["wall_time_s"] = wall_time_s
        if equilibrium is not None:
            write_equilibrium(g.create_group("equilibrium"), equilibrium)


def write_cases(path: Path, layout: SweepLayout, records: list[CaseRecord],
                reused: bool = False) -> None:  # fmt: skip
    """Store finished cases (by their ``index`` in the layout) in one atomic update."""
    if not records:
        return
    for r in records:
        if r.histories is not None:
            _write_history(history_path(path, r.hash), r.histories)
    with atomic_h5(path, mode="a") as f:
        write_rows(f["runs"], RUN_COLUMNS, [(r.index, r) for r in records])
        for r in records:
            _write_case(f, layout, r, history_path(path, r.hash))
        _place_cases(f, layout, [r.index for r in records], reused)
        _update_counts(f)


def _write_history(target: Path, histories: dict[str, np.ndarray]) -> None:
    with atomic_h5(target) as h:
        h.attrs["format"] = "kneesim-case-history"
        h.attrs["Conventions"] = CONVENTIONS
        write_layout(h, histories, HISTORY_LAYOUT, (
            Coordinate("time", histories["time"], "s", "time"), fibre_coordinate(),
            component_coordinate(),
            label_coordinate("coordinate", NERVOUS_LEG_COORDINATES, "generalised coordinate"),
        ))  # fmt: skip


def _place_cases(f: h5py.File, layout: SweepLayout, rows: list[int], reused: bool) -> None:
    """Put run-table rows ``rows`` on the grid arrays and stamp their case groups with the
    grid's coordinates (fresh cases and ones copied by ``--resume`` alike). Each column and
    grid array is read and written once for the whole batch."""
    if not rows:
        return
    runs = f["runs"]
    reused_column = runs["reused"][...]
    reused_column[rows] = int(reused)
    runs["reused"][...] = reused_column
    at = tuple(np.array([layout.case_index(i)[d] for i in rows])
               for d in range(len(layout.full_shape)))  # fmt: skip

    def scatter(name: str, values) -> None:
        grid = f[name][...]
        grid[at] = values
        f[name][...] = grid

    for name, _, _ in GRID_VARIABLES:
        scatter(name, runs[name][...][rows])
    scatter("steady_state_reached", runs["steady_state_reached"][...][rows].astype(int))
    labels = runs["status"].asstr()[...]
    scatter("status", [STATUS_CODES[labels[i]] for i in rows])
    for i in rows:
        c, m, _ = (int(x) for x in layout.case_grid_index[i])
        g = f["cases"][layout.case_ids[i]]
        g.attrs.update(condition=layout.conditions[c], model=layout.models[m], reused=reused)
        if layout.parameters:
            g.attrs["parameters"] = point_label(layout.parameters, layout.point_of_case(i))


def _write_case(f: h5py.File, layout: SweepLayout, r: CaseRecord, history: Path) -> None:
    """The case's own group (its run-table row and grid place are written per batch)."""
    case_id = layout.case_ids[r.index]
    if case_id in f["cases"]:
        del f["cases"][case_id]
    g = f["cases"].create_group(case_id)
    g.attrs.update({
        "hash": r.hash, "frequency_hz": r.frequency_hz, "amplitude_m": r.amplitude_m,
        "status": r.status,
        "message": r.message, "steady_state_reached": r.steady_state_reached,
        "relative_amplitude": r.relative_amplitude,
        "harmonic_relative_amplitude": r.harmonic_relative_amplitude,
        "harmonic_phase_rad": r.harmonic_phase_rad, "t_reached_s": r.t_reached_s,
        "viscoelastic": r.viscoelastic, "alpha_clipped_fraction": r.alpha_clipped_fraction,
        "peak_contact_force_n": r.peak_contact_force_n, "solver_n_rhs": r.n_rhs,
        "solver_n_accepted": r.n_accepted, "solver_n_rejected": r.n_rejected,
        "solver_wall_time_s": r.wall_time_s, "worker": r.worker,
    })  # fmt: skip
    write_scale(g, "period", np.arange(len(r.period_amplitudes_m), dtype=np.int64), "1",
                "period number after the excitation ramp")  # fmt: skip
    write_dims(g, "period_amplitude", r.period_amplitudes_m, "m", ("period",),
               "half peak-to-peak femur CoM Y per period after the ramp")  # fmt: skip
    write_dims(g, "peak_fibre_force", r.peak_fibre_force_n, "N", ("fibre",),
               "largest force per fibre, whole run")
    if history.is_file():
        g["history"] = h5py.ExternalLink(os.path.relpath(history, Path(f.filename).parent), "/")


def write_analysis(path: Path, layout: SweepLayout, peaks: list[dict],
                   modes: dict[tuple[int, int, str], list], primary: str,
                   method: str) -> None:  # fmt: skip
    """Resonance peaks and linearised modes (``modes[(cond, model, lin)]`` = Mode list).

    ``cond`` (and a peak's ``condition_index``) counts the conditions of every parameter
    point, point-major (:meth:`SweepLayout.condition_index`).
    """
    with atomic_h5(path, mode="a") as f:
        if "analysis" in f:
            del f["analysis"]
        dims = (*(f[p.key] for p in layout.parameters), f["condition"], f["model"])
        res = f.create_group("analysis/resonance")
        res.attrs["method"] = method
        _write_peak_table(res, layout, peaks)
        top = np.full(layout.full_shape[:-1], np.nan), np.full(layout.full_shape[:-1], np.nan)
        for p in peaks:
            at = (*layout.condition_index(p["condition_index"]), p["model_index"])
            if not p["at_edge"] and not p["height"] <= top[1][at]:
                top[0][at], top[1][at] = p["frequency_hz"], p["height"]
        write_dims(res, "peak_frequency", top[0], "Hz", dims,
                   "highest interior peak (NaN: none)")  # fmt: skip
        write_dims(res, "peak_height", top[1], "1", dims, "its relative amplitude")
        _write_modes(f.create_group("analysis/modes"), layout, modes, primary, dims)


#: Columns of the resonance peaks table: key in a peak record, dataset name, units, text.
PEAK_COLUMNS = (
    ("frequency_hz", "peaks_frequency", "Hz", "peak frequency (quadratic interpolation)"),
    ("height", "peaks_height", "1", "peak relative amplitude (interpolated)"),
    ("grid_frequency_hz", "peaks_grid_frequency", "Hz", "frequency of the highest grid point"),
    ("grid_height", "peaks_grid_height", "1", "relative amplitude at that grid point"),
    ("prominence", "peaks_prominence", "1", "peak prominence"),
)  # fmt: skip


def _write_peak_table(res: h5py.Group, layout: SweepLayout, peaks: list[dict]) -> None:
    """Peaks by (condition, model, peak), in order of frequency; NaN past the last peak.

    So ``open_result(path)["analysis/resonance"].sel(condition="intact")`` selects a
    condition's peaks (swept keys come first, as in the grid arrays).
    """
    shape = layout.full_shape[:-1]
    cells: dict[tuple[int, ...], list[dict]] = {}
    for p in sorted(peaks, key=lambda p: p["frequency_hz"]):
        at = (*layout.condition_index(p["condition_index"]), p["model_index"])
        cells.setdefault(at, []).append(p)
    n_peaks = max((len(v) for v in cells.values()), default=0)
    write_scale(res, "peak", np.arange(n_peaks, dtype=np.int64), "1",
                "peak number, by frequency")  # fmt: skip
    dims = (*(p.key for p in layout.parameters), "condition", "model", "peak")
    for key, name, units, text in PEAK_COLUMNS:
        data = np.full((*shape, n_peaks), np.nan)
        for at, cell in cells.items():
            data[(*at, slice(0, len(cell)))] = [p[key] for p in cell]
        write_dims(res, name, data, units, dims, text)
    edge = np.zeros((*shape, n_peaks), dtype=bool)
    for at, cell in cells.items():
        edge[(*at, slice(0, len(cell)))] = [bool(p["at_edge"]) for p in cell]
    write_flag(res, "peaks_at_edge", edge, "peak at the edge of the frequency grid", dims)


def _write_modes(g: h5py.Group, layout: SweepLayout, modes: dict, primary: str, dims) -> None:
    g.attrs["primary_linearisation"] = primary
    g.attrs["method"] = ("eigenvalues of the central-difference Jacobian of the right-hand "
                         "side at the rest state (kneesim.analysis.modes)")  # fmt: skip
    lin = write_scale(g, "linearisation", string_array(LINEARISATIONS), "1",
                 "viscoelastic linearisation (elastic: all equal)")  # fmt: skip
    mode = write_scale(g, "mode", np.arange(MAX_MODES, dtype=np.int64), "1", "by natural frequency")
    shape = (*layout.full_shape[:-1], len(LINEARISATIONS), MAX_MODES)
    fields = {"natural_frequency": np.full(shape, np.nan), "damped_frequency":
              np.full(shape, np.nan), "damping_ratio": np.full(shape, np.nan),
              "oscillatory": np.zeros(shape, dtype=np.int8)}  # fmt: skip
    for (c, m, name), mode_list in modes.items():
        lins = LINEARISATIONS if name == "exact" else (name,)
        at = (*layout.condition_index(c), m)
        for li in (LINEARISATIONS.index(x) for x in lins):
            for j, md in enumerate(mode_list[:MAX_MODES]):
                fields["natural_frequency"][(*at, li, j)] = md.natural_frequency_hz
                fields["damped_frequency"][(*at, li, j)] = md.damped_frequency_hz
                fields["damping_ratio"][(*at, li, j)] = md.damping_ratio
                fields["oscillatory"][(*at, li, j)] = int(md.oscillatory)
    all_dims = (*dims, lin, mode)
    units = {"natural_frequency": "Hz", "damped_frequency": "Hz", "damping_ratio": "1",
             "oscillatory": "1"}  # fmt: skip
    for name, data in fields.items():
        write_dims(g, name, data, units[name], all_dims)


def finish_sweep_file(path: Path, status: str, wall_time_s: float) -> None:
    """Final status (ok | failed | interrupted) and wall time."""
    with atomic_h5(path, mode="a") as f:
        f.attrs["status"] = status
        f.attrs["wall_time_s"] = wall_time_s
        _update_counts(f)


# ----------------------------------------------------------------------------- reading


@contextlib.contextmanager
def open_sweep(path: Path) -> Iterator[h5py.File]:
    """Open a sweep file for reading; user errors for missing or foreign files."""
    path = Path(path)
    f = open_for_reading(path)
    with f:
        if f.attrs.get("format") != SWEEP_FORMAT:
            raise KneesimUserError("not a kneesim sweep file", source=str(path))
        yield f


def is_sweep_result(path: Path) -> bool:
    """Whether ``path`` is a readable kneesim sweep file."""
    return has_format(path, SWEEP_FORMAT)


@dataclass
class SweepData:
    """A sweep file read into memory (no histories)."""

    path: Path
    attrs: dict
    conditions: tuple[str, ...]
    models: tuple[str, ...]
    frequencies_hz: np.ndarray
    grid: dict[str, np.ndarray]  # name -> (condition, model, frequency)
    runs: dict[str, np.ndarray]  # column -> (case,) or (case, fibre)
    peaks: dict[str, np.ndarray] = field(default_factory=dict)
    modes: dict[str, np.ndarray] = field(default_factory=dict)
    condition_status: tuple[tuple[str, str], ...] = ()
    linearisation: str = ""
    #: Swept parameters: the grid arrays have one leading axis per key (none: a plain sweep).
    parameters: tuple[SweptParameter, ...] = ()

    def points(self) -> list[tuple[tuple[int, ...], str]]:
        """``(index into the leading axes, label)`` of every parameter point; one point
        ``((), "")`` for a sweep without swept parameters."""
        return [(point_index(self.parameters, p), label)
                for p, label in enumerate(point_labels(self.parameters))]  # fmt: skip


def _table(g: h5py.Group) -> dict[str, np.ndarray]:
    out = {}
    for name, ds in g.items():
        if isinstance(ds, h5py.Dataset):
            out[name] = ds.asstr()[...] if h5py.check_string_dtype(ds.dtype) else ds[...]
    return out


def read_sweep(path: Path) -> SweepData:
    """Everything but histories, as numpy arrays."""
    with open_sweep(path) as f:
        grid = {name: f[name][...] for name, _, _ in GRID_VARIABLES}
        grid["steady_state_reached"] = f["steady_state_reached"][...]
        grid["status"] = f["status"][...]
        analysis = f.get("analysis")
        conds = tuple((g.attrs["status"], g.attrs["message"]) for _, g in
                      sorted(f["conditions"].items()))  # fmt: skip
        return SweepData(
            path=Path(path), attrs=dict(f.attrs), conditions=tuple(f["condition"].asstr()[...]),
            models=tuple(f["model"].asstr()[...]), frequencies_hz=f["frequency"][...],
            grid=grid, runs=_table(f["runs"]),
            peaks=_table(analysis["resonance"]) if analysis is not None else {},
            modes=_table(analysis["modes"]) if analysis is not None else {},
            condition_status=conds,
            linearisation=str(analysis["modes"].attrs["primary_linearisation"])
            if analysis is not None else "",
            parameters=read_parameters(f),
        )  # fmt: skip
