"""Result files read back (``plot``, ``compare``, ``--resume``) and written (``-o``).

Reading: :func:`check_result_file` accepts only a regular file that starts with the HDF5
signature, opens with h5py, carries a kneesim ``format`` attribute of the expected kind and
holds no dataset of more than :data:`MAX_DATASET_ELEMENTS` elements (a crafted file with a
huge declared shape is refused before anything is allocated) and matches the layout of its
format (:func:`check_layout`: required attributes and datasets, their kinds and axes,
stated size limits, run tables, dimension scales, time series). :func:`reading_result`
turns what a damaged file can still raise while it is read into one user error naming
the file.

Failed writes: :func:`space_reserve` holds disk space while a command writes;
:func:`rewrite_status` marks a result left ``running`` as failed once it is released.

Writing: :func:`check_output` refuses an output path that is a directory, an input of the
run, an existing file that is not a kneesim result of the same kind (unless ``force``), or
a folder that cannot be written; kneesim never replaces a file it did not write.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import yaml

from kneesim.config.inputs import check_regular_file
from kneesim.config.limits import (
    MAX_CONDITIONS,
    MAX_FREQUENCIES,
    MAX_SAMPLES_PER_CASE,
    MAX_SWEEP_CASES,
)
from kneesim.errors import KneesimUserError
from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_FORMAT
from kneesim.output.extension_sweep_results import GROUP as EXTENSION_SWEEP_GROUP
from kneesim.output.quasistatic_sweep_results import (
    CASE_SWEEP_FORMAT,
    LAXITY_SWEEP_GROUP,
    PASSIVE_FLEXION_SWEEP_GROUP,
)
from kneesim.output.sensitivity_results import DIAGNOSIS_FORMAT, SENSITIVITY_FORMAT
from kneesim.output.sweep_parameters import PARAMETERS_ATTR
from kneesim.output.sweep_results import SWEEP_FORMAT

#: The eight bytes every HDF5 file without a user block starts with.
HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: Largest dataset read from a result file [elements] (256 MB of float64); the largest
#: kneesim writes (time histories of a long knee extension) hold about 10^6.
MAX_DATASET_ELEMENTS = 32 * 1024 * 1024
RUN_FORMAT = "kneesim-result"
RESULT_FORMATS = (RUN_FORMAT, SWEEP_FORMAT, EXTENSION_SWEEP_FORMAT, CASE_SWEEP_FORMAT)
#: What ``plot`` and ``report`` read: every result, and sensitivity studies (checked by
#: their own reader, :func:`kneesim.output.sensitivity_results.read_sensitivity`).
PLOTTABLE_FORMATS = (*RESULT_FORMATS, SENSITIVITY_FORMAT)
FORMAT_NAMES = {RUN_FORMAT: "single-run result", SWEEP_FORMAT: "nervous-leg sweep",
                EXTENSION_SWEEP_FORMAT: "knee-extension sweep",
                CASE_SWEEP_FORMAT: "passive-flexion or laxity sweep",
                SENSITIVITY_FORMAT: "sensitivity study", DIAGNOSIS_FORMAT: "diagnosis"}  # fmt: skip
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
            if big is not None:
                raise KneesimUserError(f"dataset {big!r} holds more than {MAX_DATASET_ELEMENTS}"
                                       " elements; the file is not a kneesim result",
                                       source=str(path))  # fmt: skip
            if fmt in RESULT_FORMATS:
                check_layout(f, fmt, path)
    except DAMAGED_FILE_ERRORS:
        raise KneesimUserError("not a readable HDF5 file (damaged or truncated?)",
                               source=str(path)) from None  # fmt: skip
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
        raise cannot_write_there(exc, path, key, "choose another output") from None


def cannot_write_there(exc: OSError, path: Path, key: str, fix: str) -> KneesimUserError:
    """The user error for an output path the file system refuses (``exc``)."""
    reason = (exc.strerror or type(exc).__name__).lower()
    return KneesimUserError(f"cannot write there ({reason}); {fix}", source=str(path),
                            key=key)  # fmt: skip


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


# --- per-format layout checks ----------------------------------------------------------------

#: Statuses a kneesim result file (root ``status`` attribute) can carry.
FILE_STATUSES = ("running", "ok", "failed", "interrupted")
#: Largest number of ligament models in a sweep [-] (kneesim has two: elastic, viscoelastic).
MAX_MODELS = 8
#: Largest time series of one case [samples]: the stored samples of a case plus its start.
MAX_SERIES_SAMPLES = MAX_SAMPLES_PER_CASE + 1
#: The group of each case-by-case sweep layout.
CASE_SWEEP_GROUPS = (EXTENSION_SWEEP_GROUP, PASSIVE_FLEXION_SWEEP_GROUP, LAXITY_SWEEP_GROUP)


@dataclass(frozen=True)
class Required:
    """A dataset (``kind`` ``"number"`` or ``"text"``, with ``ndim`` axes) or group a format
    must hold, and the stated limit of its first axis (``limit``, None: none)."""

    path: str
    kind: str
    ndim: int | None = None
    limit: int | None = None


_SWEEP_LAYOUT = (
    Required("condition", "text", 1, MAX_CONDITIONS + 1),  # the conditions and the reference
    Required("model", "text", 1, MAX_MODELS),
    Required("frequency", "number", 1, MAX_FREQUENCIES),
    Required("fibre", "text", 1),
    Required("status", "number", None),  # 3 axes, and one more per swept parameter
    Required("relative_amplitude", "number", None),
    Required("runs", "group"),
    Required("runs/case", "text", 1, MAX_SWEEP_CASES),
    Required("runs/case_hash", "text", 1, MAX_SWEEP_CASES),
    Required("runs/status", "text", 1, MAX_SWEEP_CASES),
    Required("cases", "group"),
    Required("conditions", "group"),
)
_CASE_SWEEP_LAYOUT = (  # inside the layout's group
    Required("condition", "text", 1, MAX_CONDITIONS + 1),
    Required("model", "text", 1, MAX_MODELS),
    Required("fibre", "text", 1),
    Required("strength", "number", 2, MAX_CONDITIONS + 1),
    Required("runs", "group"),
    Required("runs/case_id", "text", 1, MAX_SWEEP_CASES),
    Required("runs/hash", "text", 1, MAX_SWEEP_CASES),
    Required("runs/status", "text", 1, MAX_SWEEP_CASES),
    Required("runs/condition_index", "number", 1, MAX_SWEEP_CASES),
    Required("runs/model_index", "number", 1, MAX_SWEEP_CASES),
    Required("cases", "group"),
)
_RUN_LAYOUT = (Required("scenario", "text", 0), Required("parameters", "text", 0))


def _kind(ds: h5py.Dataset) -> str:
    if ds.dtype.kind in "biuf":
        return "number"
    if ds.dtype.kind in "SU" or h5py.check_string_dtype(ds.dtype) is not None:
        return "text"
    return f"dtype {ds.dtype}"


def _is_series(obj) -> bool:
    """A 1-D ``time`` dataset (a sweep's grid of times per case is not one)."""
    return isinstance(obj, h5py.Dataset) and obj.shape is not None and obj.ndim == 1


class _Layout:
    """Checks of one open file; :meth:`fail` raises the one-line error naming the file."""

    def __init__(self, f: h5py.File, path: Path):
        self.f, self.path = f, path

    def fail(self, problem: str) -> None:
        raise KneesimUserError(f"{problem}; the file does not have the layout of its format "
                               "(damaged, or written by another program)", source=str(self.path))

    def attr(self, name: str, kind: type | tuple[type, ...]) -> Any:
        if name not in self.f.attrs:
            self.fail(f"attribute {name!r} is missing")
        value = self.f.attrs[name]
        if isinstance(value, bytes):
            value = value.decode("utf-8", "replace")
        if isinstance(value, np.generic):
            value = value.item()
        if not isinstance(value, kind) or isinstance(value, bool):
            self.fail(f"attribute {name!r} has the wrong type ({type(value).__name__})")
        return value

    def required(self, base: str, items: Iterable[Required]) -> dict[str, Any]:
        found = {}
        for item in items:
            path = f"{base}/{item.path}" if base else item.path
            obj = self.f.get(path)
            if obj is None:
                self.fail(f"{'group' if item.kind == 'group' else 'dataset'} {path!r} is missing")
            if item.kind == "group":
                if not isinstance(obj, h5py.Group):
                    self.fail(f"{path!r} is not a group")
                continue
            if not isinstance(obj, h5py.Dataset) or obj.shape is None:
                self.fail(f"{path!r} is not a dataset")
            if _kind(obj) != item.kind:
                self.fail(f"dataset {path!r} holds {_kind(obj)}, not {item.kind}")
            if item.ndim is not None and obj.ndim != item.ndim:
                self.fail(f"dataset {path!r} has {obj.ndim} axes, not {item.ndim}")
            if item.limit is not None and obj.ndim and obj.shape[0] > item.limit:
                self.fail(f"dataset {path!r} has {obj.shape[0]} entries, more than the limit "
                          f"of {item.limit}")
            found[item.path] = obj
        return found

    def same_length(self, group: h5py.Group, n: int, what: str) -> None:
        """Every dataset directly in ``group`` (a run table) has ``n`` rows."""
        for name, obj in group.items():
            if isinstance(obj, h5py.Dataset) and obj.ndim and obj.shape[0] != n and (
                    name != "fibre"):  # fmt: skip
                self.fail(f"{group.name}/{name} has {obj.shape[0]} rows, {what} has {n}")

    def swept_lengths(self, group: h5py.Group) -> tuple[int, ...]:
        """Lengths of the swept-parameter scales a sweep group lists (``()``: none)."""
        text = group.attrs.get(PARAMETERS_ATTR)
        if text is None:
            return ()
        try:
            keys = yaml.safe_load(text)
        except (yaml.YAMLError, TypeError, ValueError):
            keys = None
        if not isinstance(keys, list) or not all(isinstance(k, str) for k in keys):
            self.fail(f"attribute {PARAMETERS_ATTR!r} is not a list of keys")
        lengths = []
        for key in keys:
            ds = group.get(key)
            if not isinstance(ds, h5py.Dataset) or ds.ndim != 1:
                self.fail(f"the swept parameter {key!r} has no 1-D coordinate")
            lengths.append(ds.shape[0])
        return tuple(lengths)

    def indices_below(self, ds: h5py.Dataset, n: int) -> None:
        values = ds[()]
        if values.size and (np.min(values) < 0 or np.max(values) >= n):
            self.fail(f"{ds.name} indexes beyond its {n} entries")

    def generic(self) -> None:
        """Every dataset: a number or text, axes as long as their dimension scales; every
        group holding a ``time`` series: its subgroups' series as long as it."""
        problems: list[str] = []

        def visit(name: str, obj) -> int | None:
            if isinstance(obj, h5py.Dataset):
                problems.extend(self._dataset_problems(name, obj))
            elif isinstance(obj, h5py.Group) and _is_series(obj.get("time")):
                problems.extend(self._series_problems(obj))
            return 1 if problems else None

        self.f.visititems(visit)
        if problems:
            self.fail(problems[0])

    @staticmethod
    def _dataset_problems(name: str, ds: h5py.Dataset) -> list[str]:
        if ds.shape is None:
            return []  # an empty attribute-like dataset
        if _kind(ds) not in ("number", "text"):
            return [f"dataset {name!r} holds {_kind(ds)}"]
        for axis in range(ds.ndim):
            for scale in ds.dims[axis].values():
                if scale.shape is None or scale.ndim != 1 or scale.shape[0] != ds.shape[axis]:
                    return [f"axis {axis} of {name!r} has {ds.shape[axis]} entries, its "
                            f"dimension scale {scale.name} {scale.shape}"]
        return []

    @staticmethod
    def _series_problems(group: h5py.Group) -> list[str]:
        n = group["time"].shape[0]
        if n > MAX_SERIES_SAMPLES:
            return [f"{group.name}/time has {n} samples, more than the limit of "
                    f"{MAX_SERIES_SAMPLES}"]
        problems: list[str] = []

        def visit(name: str, obj) -> None:
            if (isinstance(obj, h5py.Dataset) and "/" in name and obj.shape is not None
                    and obj.ndim and obj.shape[0] != n and not problems):  # fmt: skip
                problems.append(f"{group.name}/{name} has {obj.shape[0]} samples, "
                                f"{group.name}/time has {n}")

        for sub in group.values():
            if isinstance(sub, h5py.Group) and not _is_series(sub.get("time")):
                sub.visititems(lambda name, obj, sub=sub: visit(f"{sub.name.rsplit('/', 1)[1]}"
                                                                 f"/{name}", obj))
        return problems


def check_layout(f: h5py.File, fmt: str, path: Path) -> None:
    """Check an open result file against its format before any data is read.

    Root attributes (``status`` one of :data:`FILE_STATUSES`; the exercise of a single
    run; the case count of a sweep), the datasets and groups each format requires with
    their kind (number or text) and number of axes, sizes within the stated limits (of
    :mod:`kneesim.config.limits`), run tables whose columns all have one row per case and
    whose indices stay below the coordinates' lengths, axes as long as the dimension scales
    attached to them, and time series as long as their group's ``time``.

    Raises
    ------
    KneesimUserError
        One line naming the file and the first problem found.
    """
    check = _Layout(f, Path(path))
    status = check.attr("status", str)
    if status not in FILE_STATUSES:
        check.fail(f"status {status[:40]!r} is not one of {', '.join(FILE_STATUSES)}")
    if fmt == RUN_FORMAT:
        check.attr("exercise", str)
        check.required("", _RUN_LAYOUT)
    elif fmt == SWEEP_FORMAT:
        n_cases = check.attr("n_cases", int)
        found = check.required("", _SWEEP_LAYOUT)
        if not 0 <= n_cases <= MAX_SWEEP_CASES:
            check.fail(f"n_cases = {n_cases} is outside 0-{MAX_SWEEP_CASES}")
        check.same_length(f["runs"], n_cases, "n_cases")
        shape = (*check.swept_lengths(f),
                 *(found[k].shape[0] for k in ("condition", "model", "frequency")))
        for name in ("status", "relative_amplitude"):
            if found[name].shape != shape:
                check.fail(f"{name!r} has shape {found[name].shape}, the coordinates {shape}")
    elif fmt in (EXTENSION_SWEEP_FORMAT, CASE_SWEEP_FORMAT):
        groups = [g for g in CASE_SWEEP_GROUPS if isinstance(f.get(g), h5py.Group)]
        if len(groups) != 1:
            check.fail(f"it holds {len(groups)} of the sweep groups {', '.join(CASE_SWEEP_GROUPS)}"
                       ", not one")  # fmt: skip
        found = check.required(groups[0], _CASE_SWEEP_LAYOUT)
        n = found["runs/case_id"].shape[0]
        check.same_length(f[groups[0]]["runs"], n, "runs/case_id")
        check.indices_below(found["runs/condition_index"], found["condition"].shape[0])
        check.indices_below(found["runs/model_index"], found["model"].shape[0])
    check.generic()
