"""Figures of a sensitivity file and of a diagnosis (matplotlib, Agg); each PNG is written
atomically (a temporary file beside it, renamed when complete)."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

import numpy as np

from kneesim.output.sensitivity_results import SensitivityData

#: Percentile pairs shaded as bands [%], outer first.
BAND_PAIRS = ((5.0, 95.0), (25.0, 75.0))
#: The tolerance of "stable" indices drawn on the convergence figure [-].
STABLE_INDEX_CHANGE = 0.05
DPI = 120


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out: Path) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}.png")
    try:
        fig.savefig(tmp, dpi=DPI)
        os.replace(tmp, out)
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        _plt().close(fig)
    return out


def _percentile_index(data: SensitivityData, p: float) -> int | None:
    pct = list(np.asarray(data.analysis.get("percentile", []), float))
    return pct.index(p) if p in pct else None


def draw_bands(ax, data: SensitivityData, conditions: list[int]) -> None:
    """Median and shaded percentile bands of the listed conditions on ``ax``."""
    band = data.analysis["band"]
    f = data.frequencies_hz
    for n, j in enumerate(conditions):
        color = f"C{n % 10}"
        for alpha, (lo, hi) in zip((0.15, 0.3), BAND_PAIRS, strict=True):
            a, b = _percentile_index(data, lo), _percentile_index(data, hi)
            if a is not None and b is not None:
                ax.fill_between(f, band[a, j], band[b, j], color=color, alpha=alpha, lw=0)
        m = _percentile_index(data, 50.0)
        if m is not None:
            ax.plot(f, band[m, j], color=color, marker="o", ms=3, label=data.conditions[j])
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel("relative amplitude [-]")
    ax.grid(alpha=0.3)


def plot_bands(data: SensitivityData, out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    draw_bands(ax, data, list(range(len(data.conditions))))
    n = data.attrs.get("n_complete_samples", "?")
    ax.set_title(f"median, 25-75 % and 5-95 % of {n} sampled knees")
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_indices(data: SensitivityData, out: Path, condition: int = 0) -> Path:
    """First-order and total Sobol' indices per parameter, one panel per output."""
    plt = _plt()
    outputs = data.analysis["outputs"]
    first, total = data.analysis["first_order"], data.analysis["total_order"]
    r2 = data.analysis["surrogate_loo_r2"]
    cols = min(len(outputs), 3)
    rows = int(np.ceil(len(outputs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False)
    x = np.arange(len(data.parameters))
    for o, name in enumerate(outputs):
        ax = axes[o // cols][o % cols]
        ax.bar(x - 0.2, first[o, :, condition], 0.4, label="first order")
        ax.bar(x + 0.2, total[o, :, condition], 0.4, label="total")
        ax.set_title(f"{name} (LOO R2 {r2[o, condition]:.2f})", fontsize=9)
        ax.set_xticks(x, data.parameters, rotation=60, ha="right", fontsize=7)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3, axis="y")
    for o in range(len(outputs), rows * cols):
        axes[o // cols][o % cols].axis("off")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"Sobol' indices, {data.conditions[condition]}")
    fig.tight_layout()
    return _save(fig, out)


def plot_convergence(data: SensitivityData, out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(data.analysis["subset"], data.analysis["max_index_change"], marker="o")
    ax.axhline(STABLE_INDEX_CHANGE, color="0.4", ls="--", lw=1, label="0.05")
    ax.set_xlabel("samples used")
    ax.set_ylabel("largest |index - index(all samples)| [-]")
    ax.set_title("convergence of the Sobol' indices")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_auc(data: SensitivityData, out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4))
    auc = data.analysis["auc"]
    for j, name in enumerate(data.conditions):
        if np.isfinite(auc[j]).any():
            ax.plot(data.frequencies_hz, auc[j], marker="o", label=name)
    ax.axhline(0.5, color="0.4", ls="--", lw=1)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel("ROC area against intact [-]")
    ax.set_title("separability from the intact population (0.5 = none)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)


def plot_sensitivity(data: SensitivityData, out: Path) -> list[Path]:
    """Bands, indices (intact), convergence and ROC areas: ``<stem>_<kind>.png`` each."""
    out = Path(out)
    stem = out.with_suffix("")
    made = [plot_bands(data, out)]
    if "first_order" in data.analysis:
        made.append(plot_indices(data, Path(f"{stem}_indices.png")))
        made.append(plot_convergence(data, Path(f"{stem}_convergence.png")))
        made.append(plot_auc(data, Path(f"{stem}_auc.png")))
    return made


def plot_diagnosis(data: SensitivityData, conditions: list[int], frequency_hz, amplitude,
                   sigma, title: str, out: Path) -> Path:  # fmt: skip
    """The measurement (with 2 sigma bars) over the bands of the best conditions."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    draw_bands(ax, data, conditions)
    ax.errorbar(frequency_hz, amplitude, yerr=2 * np.asarray(sigma), fmt="ks", ms=5,
                capsize=3, label="measured (2 sigma)")  # fmt: skip
    ax.set_title(title, fontsize=10)
    ax.legend()
    fig.tight_layout()
    return _save(fig, out)
