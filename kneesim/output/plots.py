"""Plots read result files, never live solver objects (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from kneesim.errors import KneesimUserError
from kneesim.output.drawer_results import DRAWER_GROUP, plot_drawer
from kneesim.output.extension_results import EXTENSION_GROUP, plot_knee_extension
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.quasistatic_results import (
    LAXITY_GROUP,
    PASSIVE_FLEXION_GROUP,
    plot_laxity,
    plot_passive_flexion,
)

MM_PER_M = 1e3


def _open(path: Path) -> h5py.File:
    f = open_for_reading(path)
    if f.attrs.get("format") != "kneesim-result":
        f.close()
        raise KneesimUserError("not a kneesim result file", source=str(path))
    return f


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_time_response(case: h5py.Group, title: str, out: Path) -> Path:
    """Femur CoM Y and ankle Y against time, both relative to their starting value."""
    plt = _figure()
    t = case["time"][:]
    femur_y = case["pose/femur"][:, 1]
    ankle_y = case["ankle/position"][:, 1]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(t, (ankle_y - ankle_y[0]) * MM_PER_M, color="0.5", lw=1, label="ankle Y")
    ax.plot(t, (femur_y - femur_y[0]) * MM_PER_M, color="C0", lw=1.2, label="femur CoM Y")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("displacement from equilibrium [mm]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_frequency_response(curves: list[tuple[str, np.ndarray, np.ndarray, str]], title: str,
                            out: Path) -> Path:  # fmt: skip
    """Relative amplitude against frequency, one line per (label, f, ratio, linestyle)."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for label, f, ratio, style in curves:
        ax.plot(f, ratio, style, marker="o", ms=4, label=label)
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel("relative amplitude (femur CoM Y / ankle Y) [-]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def plot_result(path: Path, output: Path | None = None) -> list[Path]:
    """Draw the figures a result file supports; returns the PNG paths written."""
    from kneesim.output.extension_sweep_results import is_extension_sweep, plot_extension_sweep
    from kneesim.output.sweep_results import is_sweep_result  # sweep plots import this module
    from kneesim.study.plots import plot_sweep

    path = Path(path)
    if path.is_file() and is_sweep_result(path):
        return plot_sweep(path, output)
    if path.is_file() and is_extension_sweep(path):
        return plot_extension_sweep(path, output)
    base = Path(output) if output is not None else path.with_suffix(".png")
    base.parent.mkdir(parents=True, exist_ok=True)
    written = []
    with _open(path) as f:
        if DRAWER_GROUP in f:
            return plot_drawer(f[DRAWER_GROUP], base.with_suffix(""))
        if EXTENSION_GROUP in f:
            return plot_knee_extension(f[EXTENSION_GROUP], base.with_suffix(""))
        if PASSIVE_FLEXION_GROUP in f or LAXITY_GROUP in f:
            return _plot_quasi_static(f, base.with_suffix(""))
        cases = sorted(f["cases"]) if "cases" in f else []
        with_history = [c for c in cases if "time" in f["cases"][c]]
        if not cases:
            raise KneesimUserError("the file has no cases to plot", source=str(path))
        for i, name in enumerate(with_history):
            g = f["cases"][name]
            out = base if i == 0 else base.with_name(f"{base.stem}_{name}{base.suffix}")
            title = (f"nervous leg, {g.attrs['frequency_hz']:g} Hz, ankle amplitude "
                     f"{g.attrs['amplitude_m'] * MM_PER_M:.3g} mm")  # fmt: skip
            written.append(plot_time_response(g, title, out))
        if "frequency_response" in f and len(cases) > 1:
            fr = f["frequency_response"]
            curve = [("this run", fr["frequency"][:], fr["relative_amplitude"][:], "-")]
            out = base.with_name(f"{base.stem}_frequency_response{base.suffix}")
            written.append(plot_frequency_response(curve, "frequency response", out))
    return written


def _study_title(f: h5py.File) -> str:
    """Parameter set and deficiencies of a single-run file, for figure titles."""
    import yaml

    scenario = yaml.safe_load(f["scenario"][()]) if "scenario" in f else {}
    parameters = yaml.safe_load(f["parameters"][()]) if "parameters" in f else {}
    deficiencies = scenario.get("deficiencies") or {}
    condition = ", ".join(f"{k} {v:.0%}" for k, v in deficiencies.items()) or "intact"
    return f"{parameters.get('name', '?')} knee, {condition}"


def _plot_quasi_static(f: h5py.File, base: Path) -> list[Path]:
    title = _study_title(f)
    if PASSIVE_FLEXION_GROUP in f:
        g = f[PASSIVE_FLEXION_GROUP]
        return plot_passive_flexion(g, base, f"passive flexion, {title}, "
                                    f"{g.attrs['compressive_load_n']:g} N along the tibia")
    g = f[LAXITY_GROUP]
    return plot_laxity(g, base, f"laxity test at {np.degrees(g.attrs['flexion_rad']):g} deg, "
                       f"{title}")
