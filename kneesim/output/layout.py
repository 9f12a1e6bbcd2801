"""Declarative result layouts: each result declares its datasets once, as data.

A layout is a tuple of :class:`Field` rows (path in the result group, units, dimension
names, description, how to get the array from the result object); :func:`write_layout`
writes it with the coordinates of its dimensions as HDF5 dimension scales, so that
``xarray.open_dataset(path, group=..., engine="h5netcdf")`` (or ``kneesim.open_result``)
reads named dimensions with coordinates, one unit per variable and a ``long_name``.
The same rows generate the layout tables of ``docs/hdf5-layout.md``
(:mod:`kneesim.output.layout_docs`; a test keeps the document in step).

Dimension names used across kneesim files (coordinates in brackets):

``time`` [s], ``fibre`` (names, Table 4 order), ``component`` ("x", "y": global axes
unless the description names another frame), ``coordinate`` (generalised-coordinate
names), ``body`` (body names), ``period`` (period number after the excitation ramp),
``frequency`` [Hz], ``displacement`` [m], ``flexion`` [rad], ``force`` [N], ``condition``,
``model``, ``case``, ``peak``.

A vector whose components carry different units (a pose X, Y, theta) is never one
dataset: it is written as ``<name>_position`` (…, component) [m] and ``<name>_angle``
[rad] (:func:`pose_fields`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, replace

import h5py
import numpy as np

from kneesim.anatomy import FIBRE_NAMES
from kneesim.output.hdf5 import FLAG_MEANINGS, FLAG_VALUES, string_array, write_dims, write_scale

#: Components of a planar vector, in the order stored.
COMPONENTS = ("x", "y")
#: Pose columns in the model's arrays: X, Y [m], theta [rad].
POSE_POSITION = slice(0, 2)
POSE_ANGLE = 2


@dataclass(frozen=True)
class Field:
    """One dataset of a layout: where, in what unit, along which dimensions, from what.

    ``get(result)`` returns the array (or None to leave the dataset out, e.g. histories
    not asked for); ``flag`` marks a yes/no series (stored as int8 0/1 with CF flag
    attributes in every file).
    """

    path: str
    units: str
    dims: tuple[str, ...]
    description: str
    get: Callable[[object], np.ndarray | None]
    flag: bool = False


@dataclass(frozen=True)
class Coordinate:
    """A dimension of a layout and its coordinate values (a dimension scale)."""

    name: str
    values: np.ndarray
    units: str
    description: str


def fibre_coordinate(names: Iterable[str] = FIBRE_NAMES) -> Coordinate:
    return Coordinate("fibre", string_array(names), "1", "ligament fibre (Table 4 order)")


def component_coordinate() -> Coordinate:
    return Coordinate("component", string_array(COMPONENTS), "1", "vector component")


def label_coordinate(name: str, labels: Iterable[str], description: str) -> Coordinate:
    return Coordinate(name, string_array(labels), "1", description)


def counter_coordinate(name: str, n: int, description: str) -> Coordinate:
    """A dimension without a physical coordinate: its index 0 .. n - 1."""
    return Coordinate(name, np.arange(n, dtype=np.int64), "1", description)


def write_layout(group: h5py.Group, result, fields: Iterable[Field],
                 coordinates: Iterable[Coordinate] = ()) -> None:  # fmt: skip
    """Write the coordinates as dimension scales of ``group``, then every field of ``fields``.

    A field's dimensions are looked up in its own group and above
    (:func:`kneesim.output.hdf5.find_scale`), so a layout nested in a larger file may use
    the dimensions its parents declare.
    """
    for c in coordinates:
        write_scale(group, c.name, c.values, c.units, c.description)
    for field in fields:
        data = field.get(result)
        if data is None:
            continue
        extra = {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS} if field.flag else {}
        data = np.asarray(data).astype(np.int8) if field.flag else data
        write_dims(group, field.path, data, field.units, field.dims, field.description, **extra)


def pose_fields(path: str, lead: tuple[str, ...], description: str,
                get: Callable[[object], np.ndarray | None]) -> tuple[Field, Field]:  # fmt: skip
    """A pose array ``(..., 3)`` (X, Y [m], theta [rad]) as ``<path>_position`` and
    ``<path>_angle``, each in its own unit."""

    def part(index):
        def get_part(result):
            pose = get(result)
            return None if pose is None else np.asarray(pose)[..., index]

        return get_part

    return (
        Field(f"{path}_position", "m", (*lead, "component"), f"{description}: X, Y",
              part(POSE_POSITION)),
        Field(f"{path}_angle", "rad", lead, f"{description}: angle theta", part(POSE_ANGLE)),
    )  # fmt: skip


def renamed(fields: Iterable[Field], old: str, new: str) -> tuple[Field, ...]:
    """The same fields with dimension ``old`` called ``new``."""
    return tuple(replace(f, dims=tuple(new if d == old else d for d in f.dims)) for f in fields)


def layout_table(fields: Iterable[Field]) -> str:
    """A Markdown table of a layout: path, dimensions, units, description."""
    rows = ["| dataset | dimensions | units | description |", "|---|---|---|---|"]
    for f in fields:
        rows.append(f"| `{f.path}` | ({', '.join(f.dims)}) | {f.units} | {f.description} |")
    return "\n".join(rows)

