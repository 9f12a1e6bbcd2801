"""A study report: one self-contained HTML page per result or sweep file, readable offline.

The page holds (in order): the study (format, exercise, status), failed cases, the
figures (PNG embedded as base64 ``data:`` URIs, no external file or script), the resonance
and summary tables, the scenario (YAML), the parameters (the set actually used, values
differing from the shipped set marked, and the shipped file with its cited sources), the
provenance (versions, commit, time) and the file's contents (every dataset with its
dimensions, units and description). Everything is read from the file; the figures are
drawn by the caller (``kneesim report`` draws them with the plots of ``kneesim plot``).
"""

from __future__ import annotations

import base64
import html
import os
from collections.abc import Iterable
from pathlib import Path

import h5py
import numpy as np
import yaml

from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.result_files import cannot_write_there
from kneesim.output.sweep_parameters import point_index, point_labels, read_parameters
from kneesim.parameters import PARAMETER_SETS, parameter_set_path

#: Marks a page as a kneesim report: an existing file is replaced only if it has it.
GENERATOR = '<meta name="generator" content="kneesim report">'
#: Rows shown of a long table; the rest are counted (the file has them all).
MAX_TABLE_ROWS = 200
#: Significant digits of numbers in tables.
TABLE_DIGITS = 4

STYLE = """
body { font-family: sans-serif; max-width: 70em; margin: 1em auto; padding: 0 1em; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: left; }
th { background: #eee; }
td.failed { color: #a00; font-weight: bold; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 0.85em; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.5em 0; }
"""


def _text(value) -> str:
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, float | np.floating):
        return f"{float(value):.{TABLE_DIGITS}g}"
    if isinstance(value, np.ndarray):
        return ", ".join(_text(v) for v in value.ravel()[:12])
    return str(value)


def table(header: Iterable[str], rows: Iterable[Iterable], failed_column: int | None = None,
          ) -> str:  # fmt: skip
    """An HTML table; cells are escaped; a cell reading ``failed`` in ``failed_column`` is
    marked."""
    rows = list(rows)
    out = ["<table>", "<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"]
    for row in rows[:MAX_TABLE_ROWS]:
        cells = []
        for i, cell in enumerate(row):
            text = _text(cell)
            cls = ' class="failed"' if i == failed_column and text == "failed" else ""
            cells.append(f"<td{cls}>{html.escape(text)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table>")
    if len(rows) > MAX_TABLE_ROWS:
        out.append(f"<p>{len(rows) - MAX_TABLE_ROWS} more rows in the file.</p>")
    return "\n".join(out)


def _strings(ds: h5py.Dataset) -> list[str]:
    return list(ds.asstr()[...]) if h5py.check_string_dtype(ds.dtype) else list(ds[...])


def _dims(ds: h5py.Dataset) -> str:
    names = [d[0].name.rsplit("/", 1)[-1] if len(d) else "?" for d in ds.dims]
    return f"({', '.join(names)})" if names else "scalar"


def _group_tables(g: h5py.Group) -> list[tuple[str, list[str], list[list]]]:
    """The 1-D tables of a group: datasets sharing its one dimension, as columns."""
    by_dim: dict[str, list[str]] = {}
    for name, ds in g.items():
        if isinstance(ds, h5py.Dataset) and ds.ndim == 1 and len(ds.dims[0]):
            by_dim.setdefault(ds.dims[0][0].name.rsplit("/", 1)[-1], []).append(name)
    out = []
    for dim, names in by_dim.items():
        columns = [dim, *[n for n in names if n != dim]] if dim in g else names
        data = [_strings(g[n]) for n in columns]
        header = [f"{n} [{g[n].attrs.get('units', '')}]" for n in columns]
        out.append((dim, header, [list(r) for r in zip(*data, strict=False)]))
    return out


def _failed_cases(f: h5py.File) -> list[list[str]]:
    rows = []

    def visit(name, obj):
        if isinstance(obj, h5py.Group) and obj.attrs.get("status") == "failed":
            rows.append([name, _text(obj.attrs.get("message", ""))])
        if isinstance(obj, h5py.Group) and name.endswith("runs") and "status" in obj:
            status = _strings(obj["status"])
            ids = _strings(obj["case_id"] if "case_id" in obj else obj["case"])
            messages = _strings(obj["message"]) if "message" in obj else [""] * len(status)
            rows.extend([f"{name}/{i}", m] for i, s, m in zip(ids, status, messages,
                                                              strict=True) if s == "failed")

    f.visititems(visit)
    return rows


def _resonance(f: h5py.File) -> str:
    """Resonance: a sweep's highest peaks by condition and model, or a run's response."""
    if "analysis/resonance" in f:
        res = f["analysis/resonance"]
        conditions, models = _strings(f["condition"]), _strings(f["model"])
        parameters = read_parameters(f)
        points = list(enumerate(point_labels(parameters)))
        rows = [[*([label] if parameters else []), c, m,
                 res["peak_frequency"][(*point_index(parameters, p), i, j)],
                 res["peak_height"][(*point_index(parameters, p), i, j)]]
                for p, label in points for i, c in enumerate(conditions)
                for j, m in enumerate(models)]  # fmt: skip
        header = ["condition", "model", "peak frequency [Hz]", "relative amplitude [1]"]
        return table(["parameters"] * bool(parameters) + header,
                     rows) + "<p>NaN: no interior peak on the frequency grid.</p>"
    if "frequency_response" in f:
        return "".join(table(h, r) for _, h, r in _group_tables(f["frequency_response"]))
    return ""


def _summary(f: h5py.File) -> str:
    """Summary tables: the run table of a sweep, the cases of a run, a result's 1-D tables."""
    parts = []
    for name in ("runs", *(f"{k}/runs" for k in f if isinstance(f[k], h5py.Group))):
        if name in f:
            for _, header, rows in _group_tables(f[name]):
                status = next((i for i, h in enumerate(header) if h.startswith("status")), None)
                parts.append(f"<h3>{html.escape(name)}</h3>" + table(header, rows, status))
    if "cases" in f and f.attrs.get("format") == "kneesim-result":
        keys = ("frequency_hz", "amplitude_m", "status", "steady_state_reached",
                "relative_amplitude", "t_reached_s", "peak_contact_force_n")  # fmt: skip
        rows = [[c, *(f["cases"][c].attrs.get(k, "") for k in keys)] for c in sorted(f["cases"])]
        parts.append(table(["case", *keys], rows, 3))
    for name in ("equilibrium",):
        if name in f:
            parts.append(f"<h3>{name}</h3>" + _attribute_table(f[name].attrs))
    for key in f:
        g = f[key]
        if isinstance(g, h5py.Group) and "exercise" in g.attrs:
            parts.append(f"<h3>{html.escape(key)}</h3>" + _attribute_table(g.attrs))
    return "\n".join(parts)


def _attribute_table(attrs) -> str:
    return table(["attribute", "value"], [[k, attrs[k]] for k in sorted(attrs)])


def _flatten(tree, prefix: str = "") -> dict[str, object]:
    if isinstance(tree, dict):
        out = {}
        for key, value in tree.items():
            out.update(_flatten(value, f"{prefix}{key}."))
        return out
    return {prefix.rstrip("."): tree}


def _parameters(f: h5py.File) -> str:
    if "parameters" not in f:
        return "<p>No parameter set stored.</p>"
    text = f["parameters"][()]
    text = text.decode() if isinstance(text, bytes) else str(text)
    used = yaml.safe_load(text) or {}
    name = str(used.get("name", ""))
    parts = [f"<p>Parameter set <b>{html.escape(name or '?')}</b>.</p>"]
    shipped_text, shipped = "", {}
    if name in PARAMETER_SETS:
        shipped_text = parameter_set_path(name).read_text()
        shipped = _flatten(yaml.safe_load(shipped_text) or {})
    rows = []
    for key, value in _flatten(used).items():
        if key == "description":
            continue
        default = shipped.get(key)
        changed = shipped and not _same(default, value)
        rows.append([key, value, f"override (shipped: {_text(default)})" if changed else ""])
    parts.append(table(["parameter", "value used", "note"], rows))
    if shipped_text:
        parts.append("<details><summary>The shipped parameter set with its sources "
                     f"({html.escape(parameter_set_path(name).name)})</summary>"
                     f"<pre>{html.escape(shipped_text)}</pre></details>")  # fmt: skip
    return "\n".join(parts)


def _same(a, b) -> bool:
    try:
        return bool(np.allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                                rtol=1e-12, atol=0.0))  # fmt: skip
    except (TypeError, ValueError):
        return a == b


def _contents(f: h5py.File) -> str:
    rows = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset) and not obj.is_scale and obj.ndim:
            rows.append([name, _dims(obj), obj.attrs.get("units", ""),
                         obj.attrs.get("long_name", "")])  # fmt: skip

    f.visititems(visit)
    return table(["dataset", "dimensions", "units", "description"], rows)


def _figures(figures: Iterable[Path], note: str = "") -> str:
    parts = [f"<p>{html.escape(note)}</p>"] if note else []
    for png in figures:
        data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
        parts.append(f'<figure><img alt="{html.escape(Path(png).stem)}" '
                     f'src="data:image/png;base64,{data}"></figure>')  # fmt: skip
    return "\n".join(parts) or "<p>No figures for this file.</p>"


def _title(f: h5py.File, path: Path) -> str:
    kind = "sweep" if "sweep" in str(f.attrs.get("format", "")) else "run"
    exercise = str(f.attrs.get("exercise", "nervous_leg")).replace("_", " ")
    return f"kneesim {exercise} {kind}: {path.name}"


def render_report(path: Path, figures: Iterable[Path], note: str = "") -> str:
    """The HTML page of the result file at ``path`` with the PNG ``figures`` embedded."""
    path = Path(path)
    with open_for_reading(path) as f:
        if not str(f.attrs.get("format", "")).startswith("kneesim-"):
            raise KneesimUserError("not a kneesim result file", source=str(path))
        title = _title(f, path)
        failed = _failed_cases(f)
        scenario = f["scenario"][()] if "scenario" in f else b""
        scenario = scenario.decode() if isinstance(scenario, bytes) else str(scenario)
        provenance = {k: f.attrs[k] for k in f.attrs}
        sections = [
            ("Study", table(["", "value"], [["file", path.name], ["format", f.attrs.get("format")],
                                       ["exercise", f.attrs.get("exercise", "")],
                                       ["status", f.attrs.get("status", "")]], 1)),
            ("Failed cases", table(["case", "message"], failed) if failed
             else "<p>No case failed.</p>"),
            ("Figures", _figures(figures, note)),
            ("Resonance", _resonance(f) or "<p>Not a frequency response.</p>"),
            ("Summary", _summary(f) or "<p>No summary table.</p>"),
            ("Scenario", f"<pre>{html.escape(scenario)}</pre>"),
            ("Parameters", _parameters(f)),
            ("Provenance", _attribute_table(provenance)),
            ("Contents of the file", _contents(f)),
        ]  # fmt: skip
    body = "\n".join(f'<h2 id="{t.lower().replace(" ", "-")}">{t}</h2>\n{s}'
                     for t, s in sections)  # fmt: skip
    return (f"<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n{GENERATOR}\n"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n"
            f"<h1>{html.escape(title)}</h1>\n{body}\n</body>\n</html>\n")  # fmt: skip


def _head(path: Path, n_bytes: int = 2000) -> str:
    """The first ``n_bytes`` of a file as text (a large file is not read whole)."""
    with open(path, "rb") as handle:
        return handle.read(n_bytes).decode("utf-8", errors="replace")


def check_report_output(output: Path, result: Path) -> None:
    """Refuse to replace anything but an earlier kneesim report (or the result itself), and
    a path the file system refuses (a name too long, a component that is a file)."""
    output = Path(output)
    try:
        _check_report_output(output, result)
    except OSError as exc:
        raise cannot_write_there(exc, output, "-o", "choose another -o") from None


def _check_report_output(output: Path, result: Path) -> None:
    if output.is_dir():
        raise KneesimUserError("the output is a directory; give a file name inside it",
                               source=str(output), key="-o")  # fmt: skip
    if output.exists() and not output.is_file():  # a FIFO or a device: never opened
        raise KneesimUserError("the output exists and is not a regular file; choose another "
                               "-o", source=str(output), key="-o")  # fmt: skip
    if output.exists() and (output.resolve() == Path(result).resolve()
                            or GENERATOR not in _head(output)):
        raise KneesimUserError("the output exists and is not a kneesim report; kneesim does "
                               "not replace it: remove it or choose another -o",
                               source=str(output), key="-o")  # fmt: skip


def write_report(path: Path, figures: Iterable[Path], output: Path, note: str = "") -> Path:
    """Write the report of ``path`` to ``output`` atomically (temporary file, rename)."""
    output = Path(output)
    page = render_report(path, figures, note)
    output.parent.mkdir(parents=True, exist_ok=True)
    tmp = output.with_name(f".{output.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(page, encoding="utf-8")
        os.replace(tmp, output)
    except OSError as exc:
        raise KneesimUserError(f"cannot write the report ({exc.strerror or exc}); choose "
                               "another -o", source=str(output)) from None  # fmt: skip
    finally:
        tmp.unlink(missing_ok=True)
    return output
