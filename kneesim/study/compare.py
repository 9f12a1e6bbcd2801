"""Compare two result files value by value (CI regression runs): ``kneesim compare A B``.

Both files are reduced to named values keyed by their coordinates, not by position, so two
sweeps whose grids list the same cases in another order still compare:

* sweep files: the frequency response (relative amplitude, first-harmonic amplitude and
  phase, peak contact force, steady-state flag, status) per (condition, model, frequency);
  the peak fibre forces per case and fibre; the resonance peaks and the linearised modes
  (primary linearisation) per (condition, model);
* single-run files (``kneesim run``): their frequency response per frequency, keyed by the
  run's deficiencies and ligament model;
* knee-extension sweeps: per (condition, model) the status, the time the run stopped and
  the peak ACL, PCL, tibio-femoral and patello-femoral forces;
* other case-by-case sweeps (passive flexion, laxity): per case the status, and every
  common-grid value keyed by its coordinates (:func:`kneesim.study.case_sweep.case_sweep_values`).

A numeric value agrees when ``|a - b| <= atol + rtol |b|`` (NaN agrees with NaN); phases
are compared modulo 2 pi; text values (status) must be equal. A value present in only one
file is a difference. Wall times and solver statistics are not compared.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import yaml

from kneesim.errors import KneesimUserError
from kneesim.model.knee import FIBRE_NAMES
from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_FORMAT, extension_rows
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.sweep_results import STATUS_NAMES, SWEEP_FORMAT, read_sweep
from kneesim.study.case_sweep import case_sweep_layout, case_sweep_values
from kneesim.study.schema import condition_label

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-9
#: Quantities compared modulo a full turn [rad].
ANGULAR = ("phase",)
#: Frequency-response arrays of a sweep file that are compared.
SWEEP_GRID = ("relative_amplitude", "harmonic_relative_amplitude", "phase",
              "peak_contact_force", "steady_state_reached")  # fmt: skip
SINGLE_RUN = ("relative_amplitude", "harmonic_relative_amplitude", "phase",
              "steady_state_reached")  # fmt: skip
#: Per-case values of a knee-extension sweep that are compared.
EXTENSION_VALUES = ("t_end_s", "peak_ACL_n", "peak_PCL_n", "peak_tf_n", "peak_pf_n")

Key = tuple[str, ...]


@dataclass(frozen=True)
class Difference:
    """One value that differs between the files (or exists in one only)."""

    quantity: str
    key: Key
    a: float | str | None
    b: float | str | None
    abs_diff: float = float("nan")
    rel_diff: float = float("nan")


@dataclass
class Comparison:
    """Outcome of comparing two files."""

    n_compared: int = 0
    differences: list[Difference] = field(default_factory=list)

    @property
    def equal(self) -> bool:
        return not self.differences


def _freq(f: float) -> str:
    return f"{float(f):g} Hz"


def _sweep_values(path: Path) -> dict[tuple[str, Key], float | str]:
    data = read_sweep(path)
    out: dict[tuple[str, Key], float | str] = {}
    for c, cond in enumerate(data.conditions):
        for m, model in enumerate(data.models):
            for k, f in enumerate(data.frequencies_hz):
                key = (cond, model, _freq(f))
                for name in SWEEP_GRID:
                    out[(name, key)] = float(data.grid[name][c, m, k])
                out[("status", key)] = STATUS_NAMES[int(data.grid["status"][c, m, k])]
            if data.peaks:
                for name in ("peak_frequency", "peak_height"):
                    out[(name, (cond, model))] = float(data.peaks[name][c, m])
            if data.modes:
                _add_modes(out, data, c, m, (cond, model))
    runs = data.runs
    for i in range(len(runs["case"])):
        key = (str(runs["condition"][i]), str(runs["model"][i]), _freq(runs["frequency"][i]))
        for j, fibre in enumerate(FIBRE_NAMES):
            out[("peak_fibre_force", (*key, fibre))] = float(runs["peak_fibre_force"][i, j])
    return out


def _add_modes(out: dict, data, c: int, m: int, key: Key) -> None:
    lins = [str(x) for x in data.modes["linearisation"]]
    li = lins.index(data.linearisation) if data.linearisation in lins else 0
    for j in range(data.modes["natural_frequency"].shape[-1]):
        for name in ("natural_frequency", "damping_ratio"):
            out[(f"mode_{name}", (*key, f"mode {j}"))] = float(data.modes[name][c, m, li, j])


def _single_run_values(f: h5py.File) -> dict[tuple[str, Key], float | str]:
    scenario = yaml.safe_load(f["scenario"].asstr()[()])
    cond = condition_label(scenario.get("deficiencies") or {})
    model = str(scenario.get("ligament_model", ""))
    out: dict[tuple[str, Key], float | str] = {}
    if "frequency_response" not in f:
        return out
    fr = f["frequency_response"]
    for k, freq in enumerate(fr["frequency"][...]):
        key = (cond, model, _freq(freq))
        for name in SINGLE_RUN:
            out[(name, key)] = float(fr[name][k])
        out[("status", key)] = fr["status"].asstr()[k]
    return out


def _extension_sweep_values(path: Path) -> dict[tuple[str, Key], float | str]:
    """Per case of a knee-extension sweep: status, time to extension and peak forces."""
    out: dict[tuple[str, Key], float | str] = {}
    for row in extension_rows(path):
        key = (row["condition"], row["model"])
        out[("status", key)] = row["status"]
        for name in EXTENSION_VALUES:
            if name in row:
                out[(name, key)] = float(row[name])
    return out


def comparable_values(path: Path) -> dict[tuple[str, Key], float | str]:
    """All compared values of a sweep, extension-sweep or single-run result file."""
    path = Path(path)
    f = open_for_reading(path)
    with f:
        fmt = f.attrs.get("format")
        if fmt == "kneesim-result":
            return _single_run_values(f)
    if fmt == SWEEP_FORMAT:
        return _sweep_values(path)
    if fmt == EXTENSION_SWEEP_FORMAT:
        return _extension_sweep_values(path)
    if case_sweep_layout(path) is not None:
        return case_sweep_values(path)
    raise KneesimUserError("not a kneesim result or sweep file", source=str(path))


def _numeric_difference(name: str, a: float, b: float) -> tuple[float, float]:
    diff = a - b
    if name in ANGULAR:
        diff = (diff + np.pi) % (2 * np.pi) - np.pi
    return abs(diff), abs(diff) / abs(b) if b != 0 else float("inf")


def compare_values(a: dict, b: dict, rtol: float = DEFAULT_RTOL,
                   atol: float = DEFAULT_ATOL) -> Comparison:  # fmt: skip
    """Differences between two value maps (see the module docstring for the rule)."""
    result = Comparison()
    for item in sorted(set(a) | set(b)):
        name, key = item
        va, vb = a.get(item), b.get(item)
        result.n_compared += 1
        if va is None or vb is None:
            result.differences.append(Difference(name, key, va, vb))
        elif isinstance(va, str) or isinstance(vb, str):
            if va != vb:
                result.differences.append(Difference(name, key, va, vb))
        elif np.isnan(va) or np.isnan(vb):
            if not (np.isnan(va) and np.isnan(vb)):
                result.differences.append(Difference(name, key, va, vb))
        else:
            abs_diff, rel_diff = _numeric_difference(name, va, vb)
            if abs_diff > atol + rtol * abs(vb):
                result.differences.append(Difference(name, key, va, vb, abs_diff, rel_diff))
    return result


def compare_files(path_a: Path, path_b: Path, rtol: float = DEFAULT_RTOL,
                  atol: float = DEFAULT_ATOL) -> Comparison:  # fmt: skip
    """Compare two result files; ``path_b`` is the reference of the relative tolerance."""
    return compare_values(comparable_values(path_a), comparable_values(path_b), rtol, atol)
