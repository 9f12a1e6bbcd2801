"""Figures shared by the exercises' plots; plots read result files, never live solver
objects (matplotlib, Agg backend)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from kneesim.analysis.resonance import find_resonances

MM_PER_M = 1e3
#: Head room above the highest point of a frequency response (fraction of it).
TOP_MARGIN = 1.12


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


@dataclass(frozen=True)
class ResponseCurve:
    """One frequency response: relative amplitude against frequency, its steadiness, peaks."""

    label: str
    frequency_hz: np.ndarray
    ratio: np.ndarray  # relative amplitude [-]
    colour: str
    linestyle: str = "-"
    steady: np.ndarray | None = None  # per point; False is drawn as an open marker
    peaks: tuple[tuple[float, float], ...] = ()  # (frequency [Hz], height [-])


def response_curve(label: str, frequency_hz, ratio, colour: str, linestyle: str = "-",
                   steady=None, peaks=None) -> ResponseCurve:  # fmt: skip
    """A curve of the finite points; ``peaks`` default: the interior peaks found on it
    (:func:`kneesim.analysis.resonance.find_resonances`)."""
    f, r = np.asarray(frequency_hz, dtype=float), np.asarray(ratio, dtype=float)
    keep = np.isfinite(r)
    s = None if steady is None else np.asarray(steady, dtype=bool)[keep]
    f, r = f[keep], r[keep]
    if peaks is None:
        found = find_resonances(f, r) if len(f) >= 3 else []
        peaks = tuple((p.frequency_hz, p.height) for p in found if not p.at_edge)
    return ResponseCurve(label, f, r, colour, linestyle, s, tuple(peaks))


def plot_frequency_response(curves: list[ResponseCurve], title: str, out: Path) -> Path:
    """Relative amplitude against frequency, one line per curve.

    The y-axis starts at 0 (a ratio; a change of 1 % looks like 1 %). Points whose
    amplitude had not settled (``steady`` False) are open markers; each interior peak is
    marked with a triangle and its frequency.
    """
    plt = _figure()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    draw_frequency_response(ax, curves, title)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def draw_frequency_response(ax, curves: list[ResponseCurve], title: str) -> None:
    """Draw the curves on matplotlib axes ``ax`` (:func:`plot_frequency_response`)."""
    top = 0.0
    unsettled = peaked = False
    for c in curves:
        ax.plot(c.frequency_hz, c.ratio, color=c.colour, ls=c.linestyle, marker="o", ms=4,
                label=c.label)  # fmt: skip
        if c.steady is not None and not c.steady.all():
            bad = ~c.steady
            ax.plot(c.frequency_hz[bad], c.ratio[bad], ls="none", marker="o", ms=7,
                    markerfacecolor="white", markeredgecolor=c.colour, zorder=3)  # fmt: skip
            unsettled = True
        for f_hz, height in c.peaks:
            peaked = True
            ax.plot([f_hz], [height], marker="v", ms=8, color=c.colour, ls="none", zorder=4)
            ax.annotate(f"{f_hz:.3g} Hz", (f_hz, height), textcoords="offset points",
                        xytext=(0, 8), ha="center", fontsize=8, color=c.colour)  # fmt: skip
        if len(c.ratio):
            top = max(top, float(np.max(c.ratio)))
    ax.set_ylim(0.0, top * TOP_MARGIN if top > 0 else 1.0)
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel("relative amplitude (femur CoM Y / ankle Y) [-]")
    notes = (["v: peak"] if peaked else []) + (["open marker: not steady"] if unsettled else [])
    ax.set_title(title + (f"\n({'; '.join(notes)})" if notes else ""), fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def study_title(f: h5py.File) -> str:
    """Parameter set and deficiencies of a single-run file, for figure titles."""
    import yaml

    scenario = yaml.safe_load(f["scenario"][()]) if "scenario" in f else {}
    parameters = yaml.safe_load(f["parameters"][()]) if "parameters" in f else {}
    deficiencies = (scenario or {}).get("deficiencies") or {}
    condition = ", ".join(f"{k} {v:.0%}" for k, v in deficiencies.items()) or "intact"
    model = (scenario or {}).get("ligament_model", "?")
    return f"{(parameters or {}).get('name', '?')} knee, {condition}, {model} ligaments"


def steadiness(steady: bool) -> str:
    return "steady" if steady else "not steady (amplitude still changing)"
