"""HDF5 layout of a case-by-case sweep (conditions x ligament models), for any exercise.

An exercise that is swept case by case (``sweep = CaseByCaseSweep(layout)``) hands the engine a
:class:`CaseSweepLayout`: its group and format names, how one case is stored (its
single-run writer), its extra run-table columns, and its common grid (the coordinate the
cases are compared on and the series read onto it). The file::

    /                      attrs format (the layout's), status running | ok | failed |
                           interrupted, wall_time_s, exercise, provenance; text datasets
                           scenario and parameters
    /<group>
        condition, model, fibre (+ the layout's other scales): dimension scales
        strength(condition, fibre)       [1]
        runs/   one row per case: case_id, hash, condition_index, model_index, status,
                message, the layout's columns, wall_time [s], worker, reused (1: copied by
                --resume from the earlier file, matched by the case hash)
        cases/<case_id>                  the case in the exercise's single-run layout
        <grid dim>                       the common grid (dimension scale)
        <series>(condition[, model], <grid dim>, ...)   NaN where a case did not finish

With ``model_dim`` False (exercises with one ligament law, e.g. the quasi-static ones) the
grid arrays have no model dimension. A sweep over parameters (``sweep.parameters``) adds one
dimension scale per swept key in the sweep group (named by the dotted key, with its units;
:mod:`kneesim.output.sweep_parameters`), first in every grid array, and the run-table
columns ``parameter_point`` and one per swept key; without swept parameters the layout is
exactly the one above. Every dataset has a ``units`` attribute and every
write goes through :func:`kneesim.output.hdf5.atomic_h5`, so an interrupted sweep leaves a
valid file with every case finished before the interruption.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from kneesim.anatomy import FIBRE_NAMES
from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import (
    atomic_h5,
    open_for_reading,
    string_array,
    write_dims,
    write_scale,
)
from kneesim.output.results import write_header
from kneesim.output.sweep_parameters import (
    grid_shape,
    point_index,
    point_label,
    read_parameters,
    write_parameter_columns,
    write_parameter_scales,
)
from kneesim.output.sweep_tables import (
    RECORD_COLUMNS_FIRST,
    RECORD_COLUMNS_LAST,
    REUSED_COLUMN,
    PreviousSweep,
    RunColumn,
    RunTable,
    SweepCases,
    SweepFindings,
    create_columns,
    write_columns,
    write_rows,
)

#: The run-table columns every layout fills from the worker's record.
RECORD_COLUMNS = (*RECORD_COLUMNS_FIRST, *RECORD_COLUMNS_LAST)


@dataclass(frozen=True)
class GridSeries:
    """A series on the common grid: its name, the dataset of a case it comes from, units,
    the dimensions after the grid's and a description."""

    name: str
    source: str
    units: str
    dims: tuple[str, ...]
    description: str = ""


@dataclass(frozen=True)
class SummaryTable:
    """The per-case table printed after a sweep (cells already formatted)."""

    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]


@dataclass(frozen=True)
class Scale:
    """A dimension scale of the sweep group besides ``condition`` and ``model``."""

    name: str
    values: Any
    units: str
    description: str = ""


@dataclass(frozen=True)
class CaseSweepLayout:
    """What an exercise swept case by case stores (module docstring)."""

    #: How messages name the sweep ("knee-extension").
    title: str
    #: The file's ``format`` attribute and the group holding the sweep.
    format: str
    group: str
    #: Stores one result in a case group (the single-run layout).
    write_case: Callable[[h5py.Group, Any], None]
    #: Run-table columns after ``status`` and ``message``, read from a case's result
    #: (:class:`kneesim.output.sweep_tables.RunColumn`).
    run_columns: tuple[RunColumn, ...]
    #: Dimension scales written with the file (``fibre`` among them).
    scales: tuple[Scale, ...]
    #: The common grid: name, units, description of its scale.
    grid_dim: str
    grid_units: str
    grid_description: str
    #: The grid from the finished case groups (None: no case has it yet).
    grid_values: Callable[[h5py.Group], np.ndarray | None]
    #: The series of one finished case on the grid, by series name.
    on_grid: Callable[[h5py.Group, np.ndarray], dict[str, np.ndarray]]
    series: tuple[GridSeries, ...]
    #: Whether the grid arrays have a ``model`` dimension.
    model_dim: bool
    #: The summary table of a finished file's sweep group.
    summary_table: Callable[[h5py.Group], SummaryTable]
    #: Figures of a sweep file (path, output base or None) -> PNG paths.
    plot: Callable[[Path, Path | None], list[Path]]

    def all_columns(self) -> tuple[RunColumn, ...]:
        """The result columns of the run table in order: the record's and the layout's."""
        return (*RECORD_COLUMNS_FIRST, *self.run_columns, *RECORD_COLUMNS_LAST)

    def row_fields(self) -> tuple[str, ...]:
        """Run-table fields a finished case fills (copied by ``--resume``)."""
        return tuple(c.name for c in self.all_columns())

    def lead_dims(self) -> tuple[str, ...]:
        """The dimensions before the grid's."""
        return ("condition", "model") if self.model_dim else ("condition",)


class CaseSweepFile:
    """The sweep file of a case-by-case layout at ``path`` for the cases ``cases``: what
    the sweep engine writes (:mod:`kneesim.study.engine`)."""

    def __init__(self, path: Path, layout: CaseSweepLayout, cases: SweepCases):
        self.path, self.layout, self.cases = Path(path), layout, cases

    def create(self, header: dict, previous: PreviousSweep | None,
               reused: list[tuple[int, int]]) -> None:  # fmt: skip
        """The file before any case has run: coordinates, a pending run table and the
        ``reused`` cases ``(case index, row in previous)``, in one atomic write."""
        layout, cases = self.layout, self.cases
        with atomic_h5(self.path) as f:
            write_header(f, **header)
            f.attrs["format"] = layout.format
            f.attrs["status"] = "running"
            g = f.create_group(layout.group)
            write_parameter_scales(g, cases.parameters)
            write_scale(g, "condition", string_array(cases.labels), "1")
            write_scale(g, "model", string_array(cases.models), "1")
            for scale in layout.scales:
                write_scale(g, scale.name, scale.values, scale.units, scale.description)
            write_dims(g, "strength", cases.strengths, "1", (g["condition"], g["fibre"]),
                       "strength fraction")  # fmt: skip
            runs = g.create_group("runs")
            write_scale(runs, "case", string_array(cases.case_ids), "1", "case id")
            write_columns(runs, CASE_COLUMNS, cases)
            create_columns(runs, (*layout.all_columns(), REUSED_COLUMN), len(cases.case_ids))
            write_parameter_columns(runs, cases.parameters, cases.point, "case")
            g.create_group("cases")
            if reused:
                previous.copy(f, [(cases.case_ids[i], row) for i, row in reused])

    def write_cases(self, records: list) -> None:
        """Add finished cases (``ExerciseRecord``\\ s) and their run-table rows."""
        layout = self.layout
        with atomic_h5(self.path, "a") as f:
            g = f[layout.group]
            for record in records:
                case_id = self.cases.case_ids[record.index]
                case = g["cases"].create_group(case_id)
                if record.result is not None:
                    layout.write_case(case, record.result)
                case.attrs["status"], case.attrs["message"] = record.status, record.message
            write_rows(g["runs"], RECORD_COLUMNS, [(r.index, r) for r in records])
            write_rows(g["runs"], layout.run_columns,
                       [(r.index, r.result) for r in records if r.result is not None])

    def finish(self, status: str, wall_time_s: float) -> SweepFindings:
        """The grid arrays from the finished cases, the final status; the summary table."""
        finish_case_sweep_file(self.path, self.layout, status, wall_time_s)
        return SweepFindings(summary_table(self.path, self.layout))


#: The identity columns of a case-by-case run table, written when the file is created.
CASE_COLUMNS = (
    RunColumn("case_id", "1", "", "case id", lambda c: string_array(c.case_ids)),
    RunColumn("hash", "1", "", "hash of the resolved inputs and kneesim version (--resume "
              "key)", lambda c: string_array(c.hashes)),
    RunColumn("condition_index", "1", 0, "index into condition",
              lambda c: np.asarray(c.condition_index)),
    RunColumn("model_index", "1", 0, "index into model", lambda c: np.asarray(c.model_index)),
)  # fmt: skip


def case_run_table(layout: CaseSweepLayout) -> RunTable:
    """Where a sweep file of ``layout`` keeps its rows and cases (for ``--resume``)."""
    return RunTable(layout.group, "case_id", "hash", layout.row_fields())


def is_case_sweep(path: Path, layout: CaseSweepLayout) -> bool:
    """Whether ``path`` is a readable sweep file of ``layout``."""
    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == layout.format and layout.group in f
    except OSError:
        return False


def row_index(g: h5py.Group, row: int, model_dim: bool = True) -> tuple[int, ...]:
    """Index of run-table row ``row`` into the leading axes of the grid arrays: (*swept
    keys, condition[, model]) (no model without ``model_dim``)."""
    runs = g["runs"]
    parameters = read_parameters(g)
    point = int(runs["parameter_point"][row]) if parameters else 0
    c, m = int(runs["condition_index"][row]), int(runs["model_index"][row])
    return (*point_index(parameters, point), c, *((m,) if model_dim else ()))


def row_parameters(g: h5py.Group, row: int) -> str:
    """``key=value unit, ...`` of run-table row ``row`` ("" without swept parameters)."""
    parameters = read_parameters(g)
    if not parameters:
        return ""
    return point_label(parameters, int(g["runs/parameter_point"][row]))


def finish_case_sweep_file(path: Path, layout: CaseSweepLayout, status: str,
                           wall_time_s: float) -> None:  # fmt: skip
    """The grid arrays from the finished cases, then the final status."""
    with atomic_h5(path, "a") as f:
        g = f[layout.group]
        runs, cases = g["runs"], g["cases"]
        grid = layout.grid_values(cases)
        swept = tuple(p.key for p in read_parameters(g))
        if grid is not None:
            write_scale(g, layout.grid_dim, grid, layout.grid_units, layout.grid_description)
            lead = (*grid_shape(read_parameters(g)), *(len(g[d]) for d in layout.lead_dims()))
            arrays = {s.name: np.full(lead + (len(grid),) + tuple(len(g[d]) for d in s.dims),
                                      np.nan) for s in layout.series}  # fmt: skip
            for row, case_id in enumerate(runs["case_id"].asstr()[:]):
                if case_id in cases and len(cases[case_id]) > 0:  # a result was stored
                    at = row_index(g, row, layout.model_dim)
                    for name, values in layout.on_grid(cases[case_id], grid).items():
                        arrays[name][at] = values
            for s in layout.series:
                dims = (*swept, *layout.lead_dims(), layout.grid_dim, *s.dims)
                write_dims(g, s.name, arrays[s.name], s.units, [g[d] for d in dims],
                           s.description)  # fmt: skip
        f.attrs["status"] = status
        f.attrs["wall_time_s"] = wall_time_s


def summary_table(path: Path, layout: CaseSweepLayout) -> SummaryTable:
    """The layout's summary table of the sweep file at ``path`` (one row per case; a sweep
    over parameters gets a first column with each case's parameter values)."""
    with open_for_reading(path) as f:
        g = f[layout.group]
        table = layout.summary_table(g)
        if not read_parameters(g) or len(table.rows) != len(g["runs/case_id"]):
            return table
        return SummaryTable(table.title, ("parameters", *table.columns),
                            tuple((row_parameters(g, i), *row)
                                  for i, row in enumerate(table.rows)))  # fmt: skip


# ------------------------------------------------------------------------------------------
# Helpers for exercises whose cases all run on the same points (the quasi-static ones)
# ------------------------------------------------------------------------------------------

#: Points of two cases are the same grid within this much [units of the grid]: the angles
#: and forces come from the same settings, so they agree to round-off.
SAME_GRID_ATOL = 1e-12


def grid_of_first_case(name: str) -> Callable[[h5py.Group], np.ndarray | None]:
    """A ``grid_values`` that takes the coordinate ``name`` of the first case holding it."""

    def grid_values(cases: h5py.Group) -> np.ndarray | None:
        for case_id in cases:
            if name in cases[case_id]:
                return cases[case_id][name][:]
        return None

    return grid_values


def same_points(name: str, series: tuple[GridSeries, ...]):
    """An ``on_grid`` for cases run on the grid's points: each series copied as stored.

    A case whose coordinate ``name`` is not the grid (other settings) gives NaN.
    """

    def on_grid(case: h5py.Group, grid: np.ndarray) -> dict[str, np.ndarray]:
        own = case[name][:]
        same = own.shape == grid.shape and np.allclose(own, grid, rtol=0, atol=SAME_GRID_ATOL)
        out = {}
        for s in series:
            data = case[s.source][:]
            out[s.name] = data if same else np.full(data.shape, np.nan)
        return out

    return on_grid


def fibre_scale(description: str = "") -> Scale:
    """The ``fibre`` dimension scale (Table 4 order)."""
    return Scale("fibre", string_array(FIBRE_NAMES), "1", description)


def format_grid_key(value: float, units: str) -> str:
    """A grid point as a compare key: radians shown in degrees (``15 deg``), else ``134 N``."""
    if units == "rad":
        return f"{np.degrees(value):.9g} deg"
    return f"{value:.9g} {units}"


def grid_values_by_key(path: Path, layout: CaseSweepLayout) -> dict[tuple[str, tuple], Any]:
    """Every grid value and case status of a sweep file, keyed by its coordinates.

    Keys: ``(series, (condition[, model], grid point, fibre | component ...))`` and
    ``("status", (condition, model))``; so two files whose grids list the cases in another
    order still compare. A user error if no case finished (nothing to compare).
    """
    out: dict[tuple[str, tuple], Any] = {}
    with open_for_reading(path) as f:
        g = f[layout.group]
        runs = g["runs"]
        parameters = read_parameters(g)
        conditions, models = g["condition"].asstr()[:], g["model"].asstr()[:]
        for row in range(len(runs["case_id"])):
            swept = (row_parameters(g, row),) if parameters else ()
            key = (*swept, conditions[int(runs["condition_index"][row])],
                   models[int(runs["model_index"][row])])  # fmt: skip
            out[("status", key)] = runs["status"].asstr()[row]
        if layout.grid_dim not in g:
            raise KneesimUserError(f"no finished case to compare in this {layout.title} sweep",
                                   source=str(path))  # fmt: skip
        labels = {"condition": list(conditions), "model": list(models),
                  layout.grid_dim: [format_grid_key(v, layout.grid_units)
                                    for v in g[layout.grid_dim][:]]}  # fmt: skip
        for p in parameters:
            labels[p.key] = [p.label(v) for v in p.values]
        for s in layout.series:
            for d in s.dims:
                labels[d] = [x.decode() if isinstance(x, bytes) else str(x) for x in g[d][:]]
            dims = (*(p.key for p in parameters), *layout.lead_dims(), layout.grid_dim, *s.dims)
            data = g[s.name][:]
            for index in np.ndindex(data.shape):
                key = tuple(labels[d][i] for d, i in zip(dims, index, strict=True))
                out[(s.name, key)] = float(data[index])
    return out
