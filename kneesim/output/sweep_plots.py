"""Figures of a sweep file: frequency responses like the thesis's Figs. 28-33, time responses.

Read from the file only (never from live solver objects). One line per condition and
ligament model: a colour per condition, solid for viscoelastic and dashed for elastic
ligaments, as the thesis contrasts them. A sweep over parameters draws one line per value
too (a colour per condition and value, labelled ``KEY=value unit``).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kneesim.output.plots import (
    MM_PER_M,
    plot_frequency_response,
    plot_time_response,
    response_curve,
    steadiness,
)
from kneesim.output.sweep_parameters import title_suffix
from kneesim.output.sweep_results import open_sweep, read_sweep

LINESTYLE = {"viscoelastic": "-", "elastic": "--"}
#: Above this many curves the combined figure is joined by one figure per ligament model.
MAX_CURVES_PER_FIGURE = 6
#: Conditions named in a figure title; more are counted instead (the legend names them).
MAX_CONDITIONS_IN_TITLE = 3


def _peaks(data, at: tuple[int, ...], m: int) -> tuple[tuple[float, float], ...] | None:
    """The interior peaks the sweep's analysis stored for a condition (``at``: its index
    into the leading axes, swept parameters first) and model."""
    if "peaks_frequency" not in data.peaks:
        return None
    f, h = data.peaks["peaks_frequency"][(*at, m)], data.peaks["peaks_height"][(*at, m)]
    edge = data.peaks["peaks_at_edge"][(*at, m)].astype(bool)
    return tuple((float(a), float(b)) for a, b, e in zip(f, h, edge, strict=True)
                 if np.isfinite(a) and not e)  # fmt: skip


def frequency_response_curves(path: Path, models: tuple[str, ...] | None = None):
    """A :class:`ResponseCurve` per condition and model: a colour per condition, a line
    style per ligament model, unsettled points and the analysis's peaks marked."""
    data = read_sweep(path)
    curves = []
    colour = 0
    for point, swept in data.points():
        for c, cond in enumerate(data.conditions):
            at = (*point, c)
            for m, model in enumerate(data.models):
                if models is not None and model not in models:
                    continue
                label = f"{cond} ({model})" + (f", {swept}" if swept else "")
                curves.append(response_curve(
                    label, data.frequencies_hz, data.grid["relative_amplitude"][(*at, m)],
                    f"C{colour % 10}", LINESTYLE.get(model, ":"),
                    steady=data.grid["steady_state_reached"][(*at, m)],
                    peaks=_peaks(data, at, m)))
            colour += 1
    return curves, data


def plot_sweep(path: Path, output: Path | None = None) -> list[Path]:
    """Draw a sweep's frequency responses and, per case with histories, its time response.

    Parameters
    ----------
    path : Path
        Sweep HDF5 file.
    output : Path, optional
        PNG path of the main figure; others are named after it. Default: ``path`` with
        ``.png``.

    Returns
    -------
    list of Path
        The PNG files written.
    """
    path = Path(path)
    base = Path(output) if output is not None else path.with_suffix(".png")
    base.parent.mkdir(parents=True, exist_ok=True)
    curves, data = frequency_response_curves(path)
    conditions = (", ".join(data.conditions) if len(data.conditions) <= MAX_CONDITIONS_IN_TITLE
                  else f"{len(data.conditions)} conditions")  # fmt: skip
    steady = data.grid["steady_state_reached"]
    done = data.grid["status"] == 1
    title = (f"nervous leg sweep: {conditions}; {' and '.join(data.models)} ligaments; "
             f"{int(steady[done].sum())} of {int(done.sum())} cases steady"
             f"{title_suffix(data.parameters)}")  # fmt: skip
    written = [plot_frequency_response(curves, title, base)]
    if len(curves) > MAX_CURVES_PER_FIGURE and len(data.models) > 1:
        for model in data.models:
            sub, _ = frequency_response_curves(path, (model,))
            out = base.with_name(f"{base.stem}_{model}{base.suffix}")
            written.append(plot_frequency_response(sub, f"{title} ({model})", out))
    with open_sweep(path) as f:
        for case_id, g in sorted(f["cases"].items()):
            history = g.get("history")
            if not isinstance(history, h5py.Group) or "time" not in history:
                continue
            title = (f"nervous leg: {g.attrs['condition']}, {g.attrs['model']} ligaments, "
                     f"{g.attrs['frequency_hz']:g} Hz, ankle amplitude "
                     f"{g.attrs['amplitude_m'] * MM_PER_M:.3g} mm, "
                     f"{steadiness(bool(g.attrs['steady_state_reached']))}"
                     + (f", {g.attrs['parameters']}" if "parameters" in g.attrs else ""))
            out = base.with_name(f"{base.stem}_{case_id}{base.suffix}")
            written.append(plot_time_response(history, title, out))
    return written
