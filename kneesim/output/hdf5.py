"""HDF5 writing primitives: units on every dataset, atomic files.

A result file is written to a temporary file in the destination folder and renamed into
place only when complete (``os.replace`` is atomic on POSIX), so an interrupted run never
leaves a truncated file under the final name.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np

from kneesim.errors import KneesimUserError

#: Layout version of the result files. 2: every dataset on named dimensions with
#: coordinates, one unit per dataset (poses as position and angle), int8 flags,
#: resonance peaks by condition and model (docs/hdf5-layout.md).
FORMAT_VERSION = "2"


#: The conventions the result files follow (attribute ``Conventions`` of every file):
#: CF metadata where it fits (``units``, ``long_name``, ``flag_values``/``flag_meanings``),
#: netCDF-4 dimension scales for named dimensions.
CONVENTIONS = "CF-1.10"
#: How a flag (yes/no per sample) is stored in every file: int8 0/1 with CF flag attributes.
FLAG_VALUES = np.array([0, 1], dtype=np.int8)
FLAG_MEANINGS = "false true"


def write(group: h5py.Group, name: str, data, units: str, description: str = "", **attrs):
    """Create dataset ``name`` with ``units`` (``"1"`` if dimensionless) and ``long_name``.

    One unit per dataset: a vector of mixed units (position and angle) is written as
    separate datasets. Booleans are stored as flags (int8 0/1, CF ``flag_values``).
    """
    if "," in units:
        raise ValueError(f"{name}: one unit per dataset, got {units!r}; split the components")
    data = np.asarray(data)
    if data.dtype == np.bool_:
        data = data.astype(np.int8)
        attrs = {"flag_values": FLAG_VALUES, "flag_meanings": FLAG_MEANINGS, **attrs}
    kwargs = {"compression": "gzip", "compression_opts": 4} if data.size > 1024 else {}
    ds = group.create_dataset(name, data=data, **kwargs)
    ds.attrs["units"] = units
    ds.attrs["long_name"] = description or name.rsplit("/", 1)[-1].replace("_", " ")
    if description:
        ds.attrs["description"] = description
    for key, value in attrs.items():
        ds.attrs[key] = value
    return ds


def write_flag(group: h5py.Group, name: str, data, description: str = "", scales=()):
    """A yes/no series as every kneesim file stores flags (int8 0/1, CF flag attributes)."""
    return write_dims(group, name, np.asarray(data).astype(bool), "1", scales, description)


def string_array(values) -> np.ndarray:
    """Variable-length UTF-8 strings for h5py."""
    return np.array(list(values), dtype=h5py.string_dtype())


def write_scale(group: h5py.Group, name: str, values, units: str, description: str = ""):
    """A dataset that is also an HDF5 dimension scale named ``name``."""
    ds = write(group, name, values, units, description)
    ds.make_scale(name)
    return ds


def find_scale(group: h5py.Group, dim: str) -> h5py.Dataset:
    """The dimension scale ``dim`` of ``group`` or of its nearest ancestor holding one.

    netCDF-4 readers (xarray with h5netcdf) see the dimensions of every ancestor group.
    """
    g = group
    while True:
        ds = g.get(dim)
        if isinstance(ds, h5py.Dataset) and ds.is_scale:
            return ds
        if g.name == "/":
            raise KeyError(f"no dimension scale {dim!r} in {group.name} or above")
        g = g.parent


def write_dims(group: h5py.Group, name: str, data, units: str, scales, description: str = "",
                    **attrs):  # fmt: skip
    """A dataset whose axes hang on the dimension scales ``scales``, in order.

    A scale is a dataset, or a dimension name looked up in the dataset's group and its
    ancestors (:func:`find_scale`).
    """
    ds = write(group, name, data, units, description, **attrs)
    home = ds.parent
    for axis, scale in enumerate(scales):
        ds.dims[axis].attach_scale(find_scale(home, scale) if isinstance(scale, str) else scale)
    return ds


def write_text(group: h5py.Group, name: str, text: str, description: str = ""):
    ds = group.create_dataset(name, data=text, dtype=h5py.string_dtype())
    ds.attrs["units"] = "1"
    ds.attrs["long_name"] = description or name
    if description:
        ds.attrs["description"] = description
    return ds


#: Free space kept beyond the size of the file being rewritten [bytes]; below it a write
#: is refused before it starts (HDF5 can crash on a full disk instead of failing cleanly).
FREE_SPACE_MARGIN_BYTES = 8 * 1024 * 1024


def _write_failure(path: Path, exc: OSError) -> KneesimUserError:
    """A one-line error for a failed write; the previous file is untouched."""
    text = str(exc)
    reason = exc.strerror
    for errno_name, known in (("ENOSPC", "No space left on device"),
                              ("EACCES", "Permission denied"), ("EROFS", "Read-only file system"),
                              ("EISDIR", "Is a directory"), ("EDQUOT", "Disk quota exceeded")):
        if exc.errno == getattr(errno, errno_name) or known in text:
            reason = known
    reason = (reason or "write error").lower()
    return KneesimUserError(f"cannot write the result ({reason}); any previous file there is "
                            "intact; free space or choose another output", source=str(path))


def check_free_space(path: Path, needed_bytes: int) -> None:
    """Refuse to start a write that cannot fit on the file system of ``path``."""
    try:
        st = os.statvfs(path.parent)
    except OSError:
        return
    free = st.f_bavail * st.f_frsize
    if free < needed_bytes + FREE_SPACE_MARGIN_BYTES:
        raise KneesimUserError(f"only {free // 1024} kB free beside the output, about "
                               f"{(needed_bytes + FREE_SPACE_MARGIN_BYTES) // 1024} kB needed; "
                               "free space or choose another output; any previous file there "
                               "is intact", source=str(path))  # fmt: skip


@contextlib.contextmanager
def atomic_h5(path: Path, mode: str = "w") -> Iterator[h5py.File]:
    """Open a temporary HDF5 file next to ``path``; rename it to ``path`` on success.

    With ``mode="a"`` the existing file is copied first, so the original stays intact until
    the updated copy is complete. Whatever happens (an error, an interrupt, a full disk),
    the temporary file is removed; a failed write is a one-line
    :class:`~kneesim.errors.KneesimUserError` and the previous file is left as it was.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.is_dir():
            raise IsADirectoryError(errno.EISDIR, "Is a directory", str(path))
        existing = path.stat().st_size if mode == "a" and path.exists() else 0
        check_free_space(path, existing)
        if existing:
            shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a" if mode == "a" else "w") as f:
            yield f
        os.replace(tmp, path)
    except OSError as exc:
        raise _write_failure(path, exc) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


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


def lock_path(path: Path) -> Path:
    """The lock file of an output: ``.<name>.lock`` beside it."""
    path = Path(path)
    return path.with_name(f".{path.name}.lock")


@contextlib.contextmanager
def output_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive lock on writing ``path`` for the whole command.

    A second kneesim process writing the same output gets a one-line user error at once
    instead of interleaving its writes. The lock (``fcntl.flock`` on ``.<name>.lock``)
    is released when the process ends, however it ends; the lock file is removed on exit.
    """
    target = lock_path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd = _acquire(target, path)
    except OSError as exc:
        raise _write_failure(path, exc) from None
    try:
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            target.unlink()
        os.close(fd)


def _acquire(target: Path, path: Path) -> int:
    """An open descriptor of ``target`` holding its exclusive lock."""
    while True:
        fd = os.open(target, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise KneesimUserError("another kneesim process is writing this output; wait for "
                                   "it to finish or choose another -o",
                                   source=str(path)) from None  # fmt: skip
        try:  # the file may have been removed by its previous holder meanwhile
            same = os.fstat(fd).st_ino == os.stat(target).st_ino
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)


def mark_interrupted(path: Path) -> bool:
    """Set ``status = interrupted`` on a result left ``running``; whether it did."""
    path = Path(path)
    if not has_format_any(path) or _status(path) != "running":
        return False
    with atomic_h5(path, mode="a") as f:
        f.attrs["status"] = "interrupted"
        f.attrs["message"] = "interrupted (Ctrl-C); the finished cases are kept"
    return True


def _status(path: Path) -> str | None:
    try:
        with h5py.File(path, "r") as f:
            value = f.attrs.get("status")
    except (OSError, RuntimeError):
        return None
    return value.decode() if isinstance(value, bytes) else value


def has_format_any(path: Path) -> bool:
    """Whether ``path`` is a readable HDF5 file with a kneesim ``format`` attribute."""
    try:
        with h5py.File(path, "r") as f:
            fmt = f.attrs.get("format")
    except (OSError, RuntimeError):
        return False
    return isinstance(fmt, str) and fmt.startswith("kneesim-")
