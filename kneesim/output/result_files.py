"""Result files read back (``plot``, ``compare``, ``--resume``) and written (``-o``).

Reading: :func:`check_result_file` accepts only a regular file that starts with the HDF5
signature, opens with h5py, carries a kneesim ``format`` attribute of the expected kind and
holds no dataset of more than :data:`MAX_DATASET_ELEMENTS` elements (a crafted file with a
huge declared shape is refused before anything is allocated). :func:`reading_result` turns
what a damaged file can still raise while it is read (a missing dataset or attribute, a
wrong type or shape) into one user error naming the file.

Writing: :func:`check_output` refuses an output path that is a directory, an input of the
run, an existing file that is not a kneesim result of the same kind (unless ``force``), or
a folder that cannot be written; kneesim never replaces a file it did not write.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import h5py

from kneesim.config.inputs import check_regular_file
from kneesim.errors import KneesimUserError
from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_FORMAT
from kneesim.output.quasistatic_sweep_results import CASE_SWEEP_FORMAT
from kneesim.output.sweep_results import SWEEP_FORMAT

#: The eight bytes every HDF5 file without a user block starts with.
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Largest dataset read from a result file [elements] (256 MB of float64); the largest
#: kneesim writes (time histories of a long knee extension) hold about 10^6.
MAX_DATASET_ELEMENTS = 32 * 1024 * 1024
RUN_FORMAT = "kneesim-result"
RESULT_FORMATS = (RUN_FORMAT, SWEEP_FORMAT, EXTENSION_SWEEP_FORMAT, CASE_SWEEP_FORMAT)
FORMAT_NAMES = {RUN_FORMAT: "single-run result", SWEEP_FORMAT: "nervous-leg sweep",
                EXTENSION_SWEEP_FORMAT: "knee-extension sweep",
                CASE_SWEEP_FORMAT: "passive-flexion or laxity sweep"}  # fmt: skip
#: First line of a fibre-curve CSV written by ``kneesim fit-viscoelastic --split``.
FIBRE_CURVES_MARK = "# fibre curves of the"
#: Exceptions a damaged but well-formed HDF5 file raises while its datasets are read.
DAMAGED_FILE_ERRORS = (KeyError, ValueError, TypeError, IndexError, AttributeError, OSError,
                       RuntimeError, ZeroDivisionError)  # fmt: skip


def _text_attr(f: h5py.File, name: str) -> str | None:
    value = f.attrs.get(name)
    if isinstance(value, bytes):
        value = value.decode("utf-8", "replace")
    return value if isinstance(value, str) else None


def _starts_with(path: Path, signature: bytes) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(len(signature)) == signature
    except OSError:
        return False


def result_kind(path: Path) -> str | None:
    """``kneesim-result/<exercise>`` or the sweep format of a kneesim file; else None."""
    path = Path(path)
    if not path.is_file() or not _starts_with(path, HDF5_SIGNATURE):
        return None
    try:
        with h5py.File(path, "r") as f:
            fmt = _text_attr(f, "format")
            if fmt == RUN_FORMAT:
                return f"{RUN_FORMAT}/{_text_attr(f, 'exercise')}"
            return fmt if fmt in RESULT_FORMATS else None
    except (OSError, RuntimeError, ValueError):
        return None


def _oversized(f: h5py.File) -> str | None:
    """Name of the first dataset holding more than :data:`MAX_DATASET_ELEMENTS` elements."""
    found: list[str] = []

    def visit(name: str, obj) -> int | None:
        if isinstance(obj, h5py.Dataset) and (obj.shape is not None
                                              and obj.size > MAX_DATASET_ELEMENTS):  # fmt: skip
            found.append(name)
            return 1
        return None

    f.visititems(visit)
    return found[0] if found else None


def check_result_file(path: Path, formats: Iterable[str] | None = RESULT_FORMATS) -> str | None:
    """Check that ``path`` is a kneesim result file of one of ``formats``; its format.

    With ``formats=None`` any HDF5 file passes the format check (``fit-viscoelastic
    --fibre-forces`` reads fibre forces from any file with kneesim's dataset names).

    Raises
    ------
    KneesimUserError
        Not a regular file, not HDF5, HDF5 of another format, or a dataset too large.
    """
    path = Path(path)
    check_regular_file(path, "result")
    if not _starts_with(path, HDF5_SIGNATURE):
        raise KneesimUserError("not an HDF5 file; give a kneesim result (.h5)", source=str(path))
    try:
        with h5py.File(path, "r") as f:
            fmt = _text_attr(f, "format")
            if formats is not None and fmt not in (formats := tuple(formats)):
                wanted = " or ".join(FORMAT_NAMES[x] for x in formats)
                got = (f"a kneesim {FORMAT_NAMES[fmt]} file" if fmt in FORMAT_NAMES
                       else "an HDF5 file of another format")  # fmt: skip
                raise KneesimUserError(f"{got}, not a kneesim {wanted} file", source=str(path))
            big = _oversized(f)
    except DAMAGED_FILE_ERRORS:
        raise KneesimUserError("not a readable HDF5 file (damaged or truncated?)",
                               source=str(path)) from None  # fmt: skip
    if big is not None:
        raise KneesimUserError(f"dataset {big!r} holds more than {MAX_DATASET_ELEMENTS} "
                               "elements; the file is not a kneesim result", source=str(path))
    return fmt


@contextlib.contextmanager
def reading_result(path: Path) -> Iterator[None]:
    """Turn what a damaged result file raises while it is read into one user error."""
    try:
        yield
    except DAMAGED_FILE_ERRORS as exc:
        raise KneesimUserError(
            f"the file does not have the layout of its format ({type(exc).__name__} while "
            "reading it); regenerate it with kneesim", source=str(path)) from None  # fmt: skip


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return os.path.abspath(a) == os.path.abspath(b)


def _writable_folder(path: Path, key: str) -> None:
    """The nearest existing ancestor of ``path`` must be a writable folder."""
    folder = path.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise KneesimUserError(f"{folder} is not a folder; choose another output",
                               source=str(path), key=key)  # fmt: skip
    if not os.access(folder, os.W_OK | os.X_OK):
        raise KneesimUserError(f"the folder {folder} is not writable; choose another output",
                               source=str(path), key=key)  # fmt: skip


def _describe(kind: str) -> str:
    fmt, _, exercise = kind.partition("/")
    name = FORMAT_NAMES.get(fmt, kind)
    return f"{name} ({exercise})" if exercise else name


def check_output(path: Path, kind: str, inputs: Iterable[Path | None] = (), *,
                 force: bool = False, key: str = "-o") -> None:  # fmt: skip
    """Refuse an output path kneesim must not write; ``kind`` is what will be written.

    ``kind`` is a result kind (``kneesim-result/<exercise>``, ``kneesim-sweep``,
    ``kneesim-extension-sweep``), ``"png"`` or ``"fibre-curves-csv"``. An existing file
    is replaced only if it is of the same kind (or, with ``force``, another kneesim result);
    ``inputs`` (files the run reads) are never replaced.
    """
    path = Path(path)
    try:
        _check_output(path, kind, inputs, force, key)
    except OSError as exc:  # e.g. a file name too long for the file system
        reason = (exc.strerror or type(exc).__name__).lower()
        raise KneesimUserError(f"cannot write there ({reason}); choose another output",
                               source=str(path), key=key) from None  # fmt: skip


def _check_output(path: Path, kind: str, inputs: Iterable[Path | None], force: bool,
                  key: str) -> None:  # fmt: skip
    for source in inputs:
        if source is not None and _same_file(path, Path(source)):
            raise KneesimUserError(f"the output is {source}, an input of this run; choose "
                                   "another output file", source=str(path), key=key)  # fmt: skip
    if path.is_dir():
        raise KneesimUserError("the output is a directory; give a file name inside it",
                               source=str(path), key=key)  # fmt: skip
    if os.path.lexists(path):
        if not path.is_file():
            raise KneesimUserError("the output exists and is not a regular file; choose "
                                   "another output", source=str(path), key=key)  # fmt: skip
        _check_existing(path, kind, force, key)
    _writable_folder(path, key)


def _check_existing(path: Path, kind: str, force: bool, key: str) -> None:
    if kind == "png":
        if not _starts_with(path, PNG_SIGNATURE):
            raise KneesimUserError("the output exists and is not a PNG image; kneesim does not "
                                   "replace it: remove it or choose another output",
                                   source=str(path), key=key)  # fmt: skip
        return
    if kind == "fibre-curves-csv":
        if not _starts_with(path, FIBRE_CURVES_MARK.encode()):
            raise KneesimUserError("the output exists and is not a fibre-curve CSV written by "
                                   "kneesim; remove it or choose another output",
                                   source=str(path), key=key)  # fmt: skip
        return
    existing = result_kind(path)
    if existing is None:
        raise KneesimUserError("the output exists and is not a kneesim result file; kneesim "
                               "does not replace it: remove it or choose another output",
                               source=str(path), key=key)  # fmt: skip
    if existing != kind and not force:
        raise KneesimUserError(f"the output holds a kneesim {_describe(existing)}, not a "
                               f"{_describe(kind)}; choose another output or add --force to "
                               "replace it", source=str(path), key=key)  # fmt: skip


#: Space kept free beside an output while a command writes it [bytes]: released when a
#: write fails (a full disk), so that the result can still be marked failed. A result file
#: larger than this is marked only if the disk has room for a copy of it.
STATUS_RESERVE_BYTES = 4 * 1024 * 1024


def _reserve_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.reserve-{os.getpid()}")


def _remove_stale_reserves(path: Path) -> None:
    """Delete reserves a killed kneesim process left beside ``path`` (their pid is gone)."""
    for old in path.parent.glob(f".{path.name}.reserve-*"):
        try:
            os.kill(int(old.name.rsplit("-", 1)[1]), 0)
        except ProcessLookupError:
            old.unlink(missing_ok=True)
        except (ValueError, PermissionError, OSError):
            continue


@contextlib.contextmanager
def space_reserve(path: Path) -> Iterator[Callable[[], None]]:
    """Hold :data:`STATUS_RESERVE_BYTES` of disk beside ``path``; yields ``release()``.

    The reserve (``.<name>.reserve-<pid>``) is always removed at the end. Where the file
    system cannot allocate it (no room, no ``posix_fallocate``) nothing is reserved.
    """
    path = Path(path)
    reserve = _reserve_path(path)
    with contextlib.suppress(OSError):
        _remove_stale_reserves(path)
    try:
        fd = os.open(reserve, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        try:
            os.posix_fallocate(fd, 0, STATUS_RESERVE_BYTES)
        finally:
            os.close(fd)
    except (OSError, AttributeError):
        with contextlib.suppress(OSError):
            reserve.unlink(missing_ok=True)

    def release() -> None:
        with contextlib.suppress(OSError):
            reserve.unlink(missing_ok=True)

    try:
        yield release
    finally:
        release()


def rewrite_status(path: Path, status: str, message: str) -> bool:
    """Set ``status`` and ``message`` of a kneesim result left ``running``; whether it did.

    Atomic (a copy beside the file, renamed over it) and without the free-space margin of
    normal writes: it runs after a failed write, with the reserve of :func:`space_reserve`
    released. If even that does not fit, the file is left as it was (intact, ``running``).
    """
    path = Path(path)
    if result_kind(path) is None:
        return False
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with h5py.File(path, "r") as f:
            if _text_attr(f, "status") != "running":
                return False
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a") as f:
            f.attrs["status"] = status
            f.attrs["message"] = message
        os.replace(tmp, path)
        return True
    except (OSError, RuntimeError, ValueError):
        return False
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
