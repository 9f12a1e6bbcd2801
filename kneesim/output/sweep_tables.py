"""Run tables of sweep files, declared as columns, and ``--resume`` by case hash.

Every sweep file (the nervous leg's and every case-by-case layout) keeps one run table,
one row per case, and one group per finished case. Its columns are declared once as
:class:`RunColumn` rows (name, units, value while pending, description, how the value is
read from a record), and the same rows create the pending table, fill a finished row and
generate the run-table sections of ``docs/hdf5-layout.md``
(:mod:`kneesim.output.layout_docs`), so a column cannot be added in one place only.

``--resume`` works the same for every sweep file (:class:`PreviousSweep`): the earlier
file is read into memory, its finished cases (status ok, with a case group) are found by
the hash column, and each reused case's group and result columns are copied into the new
file in the same atomic write that creates it. Where the rows and groups live is the
file's :class:`RunTable`.
"""

from __future__ import annotations

import io
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import h5py
import numpy as np

from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import string_array, write_dims, write_flag

if TYPE_CHECKING:  # the case-by-case layout module builds on this one
    from kneesim.output.case_sweep_results import SummaryTable


@dataclass(frozen=True)
class RunColumn:
    """A run-table column: name, units, value before the case finished, description, how
    to get it from a record, whether it is a yes/no flag, and its dimensions after
    ``case`` (e.g. ``("fibre",)``)."""

    name: str
    units: str
    pending: Any
    description: str
    get: Callable[[Any], Any]
    flag: bool = False
    dims: tuple[str, ...] = ()


def attribute(name: str) -> Callable[[Any], Any]:
    """A column getter reading attribute ``name`` of a record."""
    return lambda record: getattr(record, name)


#: Columns every case-by-case run table fills from the worker's record (status and
#: message first, wall time and worker last, around the layout's own columns).
RECORD_COLUMNS_FIRST = (
    RunColumn("status", "1", "pending", "ok | failed | pending", attribute("status")),
    RunColumn("message", "1", "", "why a case failed", attribute("message")),
)  # fmt: skip
RECORD_COLUMNS_LAST = (
    RunColumn("wall_time", "s", np.nan, "wall time of the case", attribute("wall_time_s")),
    RunColumn("worker", "1", "", "host:pid of the worker that ran the case",
              attribute("worker")),
)  # fmt: skip


def _pending(column: RunColumn, shape: tuple[int, ...]) -> np.ndarray:
    if isinstance(column.pending, str):
        return string_array([column.pending] * int(np.prod(shape))).reshape(shape)
    return np.full(shape, column.pending)


def create_columns(runs: h5py.Group, columns: Iterable[RunColumn], n: int) -> None:
    """Every column of ``columns`` with its pending value, on the ``case`` scale of ``runs``
    (and the scales of its further dimensions)."""
    for column in columns:
        shape = (n, *(len(runs[d]) for d in column.dims))
        scales = ("case", *column.dims)
        if column.flag:
            write_flag(runs, column.name, np.zeros(shape, dtype=bool), column.description,
                       scales)  # fmt: skip
        else:
            write_dims(runs, column.name, _pending(column, shape), column.units, scales,
                       column.description)  # fmt: skip


def write_columns(runs: h5py.Group, columns: Iterable[RunColumn], source) -> None:
    """Columns whose values are known when the file is created (a case's id, hash and grid
    coordinates), every one read from ``source`` whole."""
    for column in columns:
        write_dims(runs, column.name, column.get(source), column.units, ("case", *column.dims),
                   column.description)  # fmt: skip


#: The last column of every run table: 1 for a case copied by ``--resume`` (by case hash).
REUSED_COLUMN = RunColumn("reused", "1", False, "taken from --resume", attribute("reused"),
                          flag=True)


def write_rows(runs: h5py.Group, columns: Iterable[RunColumn], rows: list[tuple[int, object]]
               ) -> None:  # fmt: skip
    """Fill the rows of ``columns`` from ``(row, record)`` pairs, one write per column.

    h5py's cost is per call (about half a millisecond for a dataset write, whatever it
    holds), so a batch of finished cases costs what one case costs.
    """
    rows = sorted(rows, key=lambda pair: pair[0])
    if not rows:
        return
    index = [row for row, _ in rows]
    for column in columns:
        dataset = runs[column.name]
        values = [column.get(record) for _, record in rows]
        if column.flag:
            dataset[index] = np.array([int(v) for v in values], dtype=dataset.dtype)
        elif h5py.check_string_dtype(dataset.dtype) is not None:
            dataset[index] = np.array(values, dtype=object)
        else:
            dataset[index] = np.asarray(values, dtype=dataset.dtype)


def columns_table(columns: Iterable[RunColumn]) -> str:
    """A Markdown table of run-table columns: name, dimensions, units, description."""
    rows = ["| column | dimensions | units | description |", "|---|---|---|---|"]
    for c in columns:
        text = c.description.replace("|", "\\|")  # a literal bar inside a Markdown cell
        rows.append(f"| `{c.name}` | ({', '.join(('case', *c.dims))}) | {c.units} | {text} |")
    return "\n".join(rows)


@dataclass(frozen=True)
class SweepFindings:
    """What a finished sweep file reports: its summary table, and the resonance peaks its
    analysis found (records with ``condition``, ``model``, ``frequency_hz``, ``height``,
    ``at_edge``, ...; none for an exercise without a frequency axis)."""

    table: SummaryTable
    peaks: tuple[dict, ...] = ()


@dataclass(frozen=True)
class SweepCases:
    """The cases of a sweep grid as its file stores them: the conditions of one parameter
    point (labels, strengths (condition, fibre)), the models, the swept parameters and,
    per case, its id, hash, condition, model, axis point and parameter point; per
    condition of every point (point-major) its label, hash, deficiencies and parameter
    label; per parameter point the exercise's settings along its axis."""

    labels: tuple[str, ...]
    strengths: np.ndarray
    models: tuple[str, ...]
    parameters: tuple
    case_ids: tuple[str, ...]
    hashes: tuple[str, ...]
    condition_index: np.ndarray
    model_index: np.ndarray
    axis_index: np.ndarray
    point: np.ndarray
    conditions: tuple[dict, ...]
    axis: tuple[tuple[Any, ...], ...]


@dataclass(frozen=True)
class RunTable:
    """Where a sweep file keeps its rows and cases: the group holding ``runs`` and
    ``cases`` ("" for the file's root), the case-id and hash columns, and the result
    columns a reused case takes from the earlier file."""

    group: str
    id_column: str
    hash_column: str
    result_columns: tuple[str, ...]

    def runs(self, f: h5py.File) -> h5py.Group:
        return f[f"{self.group}/runs" if self.group else "runs"]

    def cases(self, f: h5py.File) -> h5py.Group:
        return f[f"{self.group}/cases" if self.group else "cases"]


#: HDF5 dimension-scale attributes holding object references (valid in their own file).
_SCALE_REFERENCE_ATTRS = ("DIMENSION_LIST", "REFERENCE_LIST")


class PreviousSweep:
    """An earlier sweep file at the output path, in memory (the new file replaces it on
    disk while its finished cases are copied over)."""

    def __init__(self, f: h5py.File, table: RunTable):
        self.file, self.table = f, table
        runs, cases = table.runs(f), table.cases(f)
        ids, status = runs[table.id_column].asstr()[:], runs["status"].asstr()[:]
        #: Row of every finished case (status ok, with a case group), by case hash.
        self.finished: dict[str, int] = {
            h: row for row, h in enumerate(runs[table.hash_column].asstr()[:])
            if status[row] == "ok" and ids[row] in cases}  # fmt: skip

    @classmethod
    def open(cls, path: Path, table: RunTable, is_ours: Callable[[Path], bool],
             what: str) -> PreviousSweep | None:  # fmt: skip
        """The earlier file at ``path`` (None if there is none); a user error if it is not
        a sweep file of this kind (``what`` names the kind)."""
        path = Path(path)
        if not path.exists():
            return None
        if not is_ours(path):
            raise KneesimUserError(f"--resume needs an earlier {what} file here; remove it "
                                   "or choose another -o", source=str(path))  # fmt: skip
        return cls(h5py.File(io.BytesIO(path.read_bytes()), "r"), table)

    def close(self) -> None:
        self.file.close()

    def copy(self, f: h5py.File, reused: Iterable[tuple[str, int]]) -> list[int]:
        """Copy cases ``(new case id, row in the earlier file)``: the case group and the
        result columns of the row, marked reused; returns the new rows."""
        table = self.table
        runs, old_runs = table.runs(f), table.runs(self.file)
        row_of = {case_id: row for row, case_id in enumerate(runs[table.id_column].asstr()[:])}
        old_ids = old_runs[table.id_column].asstr()[:]
        rows = []
        for case_id, old_row in reused:
            _copy_case(table.cases(self.file)[old_ids[old_row]], table.cases(f), case_id)
            row = row_of[case_id]
            for name in table.result_columns:
                runs[name][row] = old_runs[name][old_row]
            runs["reused"][row] = 1
            rows.append(row)
        return rows


def _copy_case(source: h5py.Group, parent: h5py.Group, name: str) -> None:
    """Copy a case group of an earlier file under ``parent`` as ``name``, its datasets
    attached again to the dimension scales of this file.

    A copy keeps the object references of the dimension-scale attributes as they were in
    the earlier file, where they may point elsewhere (a case's ``fibre`` axis hangs on the
    sweep's scale); each axis is re-attached to the scale of the same path here (a scale
    inside the case: its copy). Links (a case's history file) are copied as links.
    """
    source.file.copy(source, parent, name=name)
    target = parent[name]
    axes: list[tuple[str, int, str]] = []

    def collect(rel: str, obj) -> None:
        if isinstance(obj, h5py.Dataset) and "DIMENSION_LIST" in obj.attrs:
            for axis, dim in enumerate(obj.dims):
                if len(dim):
                    scale = dim[0].name
                    inside = scale == source.name or scale.startswith(source.name + "/")
                    where = target.name + scale[len(source.name):] if inside else scale
                    axes.append((rel, axis, where))

    source.visititems(collect)

    def strip(_rel: str, obj) -> None:
        if isinstance(obj, h5py.Dataset):
            for attr in _SCALE_REFERENCE_ATTRS:
                if attr in obj.attrs:
                    del obj.attrs[attr]

    target.visititems(strip)
    for rel, axis, where in axes:
        target[rel].dims[axis].attach_scale(parent.file[where])
