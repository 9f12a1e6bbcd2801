"""HDF5 writing primitives: units on every dataset, atomic files.

A result file is written to a temporary file in the destination folder and renamed into
place only when complete (``os.replace`` is atomic on POSIX), so an interrupted run never
leaves a truncated file under the final name.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np

from kneesim.errors import KneesimUserError

FORMAT_VERSION = "1"


def write(group: h5py.Group, name: str, data, units: str, description: str = "", **attrs):
    """Create dataset ``name`` with a ``units`` attribute (use ``"1"`` for dimensionless)."""
    data = np.asarray(data)
    kwargs = {"compression": "gzip", "compression_opts": 4} if data.size > 1024 else {}
    ds = group.create_dataset(name, data=data, **kwargs)
    ds.attrs["units"] = units
    if description:
        ds.attrs["description"] = description
    for key, value in attrs.items():
        ds.attrs[key] = value
    return ds


def string_array(values) -> np.ndarray:
    """Variable-length UTF-8 strings for h5py."""
    return np.array(list(values), dtype=h5py.string_dtype())


def write_scale(group: h5py.Group, name: str, values, units: str, description: str = ""):
    """A dataset that is also an HDF5 dimension scale named ``name``."""
    ds = write(group, name, values, units, description)
    ds.make_scale(name)
    return ds


def write_dims(group: h5py.Group, name: str, data, units: str, scales, description: str = "",
                    **attrs):  # fmt: skip
    """A dataset whose axes hang on the dimension-scale datasets ``scales``, in order."""
    ds = write(group, name, data, units, description, **attrs)
    for axis, scale in enumerate(scales):
        ds.dims[axis].attach_scale(scale)
    return ds


def write_text(group: h5py.Group, name: str, text: str, description: str = ""):
    ds = group.create_dataset(name, data=text, dtype=h5py.string_dtype())
    ds.attrs["units"] = "1"
    if description:
        ds.attrs["description"] = description
    return ds


@contextlib.contextmanager
def atomic_h5(path: Path, mode: str = "w") -> Iterator[h5py.File]:
    """Open a temporary HDF5 file next to ``path``; rename it to ``path`` on success.

    With ``mode="a"`` the existing file is copied first, so the original stays intact until
    the updated copy is complete.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    if mode == "a" and path.exists():
        tmp.write_bytes(path.read_bytes())
    try:
        with h5py.File(tmp, "a" if mode == "a" else "w") as f:
            yield f
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def has_format(path: Path, fmt: str) -> bool:
    """Whether ``path`` is a readable HDF5 file whose ``format`` attribute is ``fmt``."""
    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == fmt
    except OSError:
        return False


def open_for_reading(path: Path) -> h5py.File:
    """Open an HDF5 file read-only; a missing or unreadable file is a user error."""
    path = Path(path)
    if not path.is_file():
        raise KneesimUserError("result file not found", source=str(path))
    try:
        return h5py.File(path, "r")
    except OSError:
        raise KneesimUserError("not a readable HDF5 file", source=str(path)) from None
