"""Figures of a sweep file: frequency responses like the thesis's Figs. 28-33, time responses.

Read from the file only (never from live solver objects). One line per condition and
ligament model: a colour per condition, solid for viscoelastic and dashed for elastic
ligaments, as the thesis contrasts them.
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kneesim.output.plots import MM_PER_M, plot_frequency_response, plot_time_response
from kneesim.output.sweep_results import open_sweep, read_sweep

LINESTYLE = {"viscoelastic": "-", "elastic": "--"}
#: Above this many curves the combined figure is joined by one figure per ligament model.
MAX_CURVES_PER_FIGURE = 6
#: Conditions named in a figure title; more are counted instead (the legend names them).
MAX_CONDITIONS_IN_TITLE = 3


def frequency_response_curves(path: Path, models: tuple[str, ...] | None = None):
    """``(label, frequency [Hz], relative amplitude [-], style)`` per condition and model."""
    data = read_sweep(path)
    curves = []
    for c, cond in enumerate(data.conditions):
        for m, model in enumerate(data.models):
            if models is not None and model not in models:
                continue
            ratio = data.grid["relative_amplitude"][c, m]
            keep = np.isfinite(ratio)
            style = f"C{c % 10}{LINESTYLE.get(model, ':')}"
            curves.append((f"{cond} ({model})", data.frequencies_hz[keep], ratio[keep], style))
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
    title = ("nervous leg: " + ", ".join(data.conditions) if len(data.conditions)
             <= MAX_CONDITIONS_IN_TITLE else f"nervous leg: {len(data.conditions)} conditions")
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
            title = (f"{g.attrs['condition']}, {g.attrs['model']}, "
                     f"{g.attrs['frequency_hz']:g} Hz, ankle amplitude "
                     f"{g.attrs['amplitude_m'] * MM_PER_M:.3g} mm")  # fmt: skip
            out = base.with_name(f"{base.stem}_{case_id}{base.suffix}")
            written.append(plot_time_response(history, title, out))
    return written
