"""Figures shared by the exercises' plots; plots read result files, never live solver
objects (matplotlib, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

MM_PER_M = 1e3


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_time_response(case: h5py.Group, title: str, out: Path) -> Path:
    """Femur CoM Y and ankle Y against time, both relative to their starting value."""
    plt = _figure()
    t = case["time"][:]
    femur_y = case["pose/femur_position"][:, 1]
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


def study_title(f: h5py.File) -> str:
    """Parameter set and deficiencies of a single-run file, for figure titles."""
    import yaml

    scenario = yaml.safe_load(f["scenario"][()]) if "scenario" in f else {}
    parameters = yaml.safe_load(f["parameters"][()]) if "parameters" in f else {}
    deficiencies = scenario.get("deficiencies") or {}
    condition = ", ".join(f"{k} {v:.0%}" for k, v in deficiencies.items()) or "intact"
    return f"{parameters.get('name', '?')} knee, {condition}"
