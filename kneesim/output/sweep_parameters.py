"""Swept parameters in sweep files: one grid dimension per key of ``sweep.parameters``.

A sweep over parameters (``kneesim sweep --sweep-param KEY=v1,v2``) stores one dimension
scale per swept key, named by the dotted key, with its values and ``units``; the grid arrays
gain these dimensions first, in the order the keys were given, so
``open_result(path).ds.relative_amplitude.sel({"contact.tibiofemoral.stiffness_n_per_m2":
6e7})`` selects one value. The keys (in order) are the root attribute
:data:`PARAMETERS_ATTR` (YAML). A sweep without swept parameters has none of this.

Points of the parameter grid are numbered in C order over the keys (the last key varies
fastest); :func:`point_index` turns a point number into the index of the grid arrays. The
run table holds each case's point (``parameter_point``) and value of every key
(``swept_<key>``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import h5py
import numpy as np
import yaml

from kneesim.output.hdf5 import string_array, write_dims, write_scale

#: Root (or sweep-group) attribute listing the swept keys, in order (YAML list).
PARAMETERS_ATTR = "swept_parameters"
#: Units attribute of a dimensionless quantity (and of text coordinates).
DIMENSIONLESS = "1"
#: Prefix of a run-table column holding each case's value of a swept key: the key itself
#: names the dimension, which a tree reader (xarray's DataTree) gives every child group.
RUN_COLUMN_PREFIX = "swept_"


@dataclass(frozen=True)
class SweptParameter:
    """One swept key: its dotted name, its values (numbers, text or true/false), units."""

    key: str
    values: tuple[Any, ...]
    units: str = DIMENSIONLESS
    description: str = ""

    def scale_values(self) -> np.ndarray:
        """The values as a dimension scale: int64 or float64 for numbers, text otherwise."""
        if all(isinstance(v, int) and not isinstance(v, bool) for v in self.values):
            return np.asarray(self.values, dtype=np.int64)
        if all(isinstance(v, int | float) and not isinstance(v, bool) for v in self.values):
            return np.asarray(self.values, dtype=np.float64)
        return string_array(value_text(v) for v in self.values)

    def label(self, value: Any) -> str:
        """``contact.tibiofemoral.stiffness_n_per_m2=6e+07 N/m^2`` (no unit if "1")."""
        unit = "" if self.units in (DIMENSIONLESS, "") else f" {self.units}"
        return f"{self.key}={value_text(value)}{unit}"


def value_text(value: Any) -> str:
    """A swept value as text: ``6e+07``, ``0.5``, ``true``, ``lenhart2015``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float | np.integer | np.floating):
        return f"{value:g}"
    return str(value)


def grid_shape(parameters: tuple[SweptParameter, ...]) -> tuple[int, ...]:
    """The leading shape the swept keys give the grid arrays (``()`` without any)."""
    return tuple(len(p.values) for p in parameters)


def n_points(parameters: tuple[SweptParameter, ...]) -> int:
    """Points of the parameter grid (1 without swept keys)."""
    return int(np.prod(grid_shape(parameters), dtype=np.int64))


def point_index(parameters: tuple[SweptParameter, ...], point: int) -> tuple[int, ...]:
    """The index of point ``point`` into the leading (parameter) axes (``()`` without any)."""
    if not parameters:
        return ()
    return tuple(int(i) for i in np.unravel_index(point, grid_shape(parameters)))


def point_values(parameters: tuple[SweptParameter, ...], point: int) -> tuple[Any, ...]:
    """The value of every swept key at point ``point``."""
    return tuple(p.values[i] for p, i in zip(parameters, point_index(parameters, point),
                                             strict=True))  # fmt: skip


def point_label(parameters: tuple[SweptParameter, ...], point: int) -> str:
    """``key=value unit, ...`` of point ``point`` ("" without swept keys)."""
    return ", ".join(p.label(v) for p, v in zip(parameters, point_values(parameters, point),
                                                strict=True))  # fmt: skip


def point_labels(parameters: tuple[SweptParameter, ...]) -> tuple[str, ...]:
    """The label of every point, in point order (``("",)`` without swept keys)."""
    return tuple(point_label(parameters, p) for p in range(n_points(parameters)))


def write_parameter_scales(group: h5py.Group,
                           parameters: tuple[SweptParameter, ...]) -> list[h5py.Dataset]:
    """One dimension scale per swept key in ``group`` and the key list attribute."""
    if not parameters:
        return []
    group.attrs[PARAMETERS_ATTR] = yaml.safe_dump([p.key for p in parameters])
    return [write_scale(group, p.key, p.scale_values(), p.units,
                        p.description or f"swept {p.key}") for p in parameters]  # fmt: skip


def write_parameter_columns(runs: h5py.Group, parameters: tuple[SweptParameter, ...],
                            points: np.ndarray, case_dim) -> None:  # fmt: skip
    """Run-table columns: the point of each case and its value of every swept key."""
    if not parameters:
        return
    write_dims(runs, "parameter_point", np.asarray(points, dtype=np.int64), DIMENSIONLESS,
               (case_dim,), "point of the parameter grid (C order over the swept keys)")
    for j, p in enumerate(parameters):
        values = p.scale_values()
        column = values[[point_index(parameters, int(k))[j] for k in points]]
        write_dims(runs, RUN_COLUMN_PREFIX + p.key, column, p.units, (case_dim,),
                   f"the case's {p.key}")  # fmt: skip


def read_parameters(group: h5py.Group) -> tuple[SweptParameter, ...]:
    """The swept keys of a sweep file's group (``()`` for a sweep without any)."""
    text = group.attrs.get(PARAMETERS_ATTR)
    if text is None:
        return ()
    out = []
    for key in yaml.safe_load(text) or []:
        ds = group[key]
        raw = ds.asstr()[...] if h5py.check_string_dtype(ds.dtype) else ds[...]
        values = tuple(v.item() if isinstance(v, np.generic) else str(v) for v in raw)
        out.append(SweptParameter(key, values, str(ds.attrs.get("units", DIMENSIONLESS)),
                                  str(ds.attrs.get("description", ""))))  # fmt: skip
    return tuple(out)


def lead_curves(parameters: tuple[SweptParameter, ...],
                conditions) -> list[tuple[tuple[int, ...], str]]:  # fmt: skip
    """One ``(index, label)`` per point and condition, the index into the leading axes
    ``(*parameter axes, condition)``; without swept keys exactly ``((c,), condition)``."""
    out = []
    for point in range(n_points(parameters)):
        at, label = point_index(parameters, point), point_label(parameters, point)
        for c, cond in enumerate(conditions):
            out.append(((*at, c), f"{cond}, {label}" if label else str(cond)))
    return out


def title_suffix(parameters: tuple[SweptParameter, ...]) -> str:
    """A second title line ``swept: key (a, b unit)`` ("" without swept keys)."""
    if not parameters:
        return ""
    parts = []
    for p in parameters:
        unit = "" if p.units in (DIMENSIONLESS, "") else f" {p.units}"
        parts.append(f"{p.key} ({', '.join(value_text(v) for v in p.values)}{unit})")
    return "\nswept: " + ", ".join(parts)
