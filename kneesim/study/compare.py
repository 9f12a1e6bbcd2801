"""Compare two result files value by value (CI regression runs): ``kneesim compare A B``.

Both files are reduced to named values keyed by their coordinates, not by position, so two
sweeps whose grids list the same cases in another order still compare:

* sweep files: the frequency response (relative amplitude, first-harmonic amplitude and
  phase, peak contact force, steady-state flag, status) per (condition, model, frequency);
  the peak fibre forces per case and fibre; the resonance peaks and the linearised modes
  (primary linearisation) per (condition, model);
* single-run files (``kneesim run``): their frequency response per frequency, keyed by the
  run's deficiencies and ligament model;
* single-run files of every exercise, keyed by the run's deficiencies and ligament model:
  the run status; the seated equilibrium (flexion, poses, pin reactions, contact and fibre
  forces) of the nervous-leg and static-equilibrium exercises; the drawer test's fibre
  forces, ligament moment, contact force and drawer force per displacement; the knee
  extension's status, time it stopped and peak ligament, tendon, contact and quadriceps
  forces;
* knee-extension sweeps: per (condition, model) the status, the time the run stopped and
  the peak ACL, PCL, tibio-femoral and patello-femoral forces;
* other case-by-case sweeps (passive flexion, laxity): per case the status, and every
  common-grid value keyed by its coordinates (:func:`kneesim.study.sweep.case_sweep_values`).

Tolerances must be finite and non-negative; two files that share no compared value (two
files holding nothing comparable) are an error, never "0 values compared" and a pass. A
file is checked against its declared format before it is read
(:func:`kneesim.output.result_files.check_result_file`).

A numeric value agrees when ``|a - b| <= atol + rtol |b|`` (NaN agrees with NaN); phases
are compared modulo 2 pi; text values (status) must be equal. A value present in only one
file is a difference. Wall times and solver statistics are not compared.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
import yaml

from kneesim.errors import KneesimUserError
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.output.drawer_results import DRAWER_GROUP
from kneesim.output.extension_results import EXTENSION_GROUP
from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_FORMAT, extension_rows
from kneesim.output.hdf5 import open_for_reading
from kneesim.output.result_files import check_result_file, reading_result
from kneesim.output.sweep_results import STATUS_NAMES, SWEEP_FORMAT, read_sweep
from kneesim.study.schema import condition_label
from kneesim.study.sweep import case_sweep_layout, case_sweep_values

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
#: Seated-equilibrium datasets compared (nervous-leg and static-equilibrium runs).
EQUILIBRIUM_VALUES = ("femur_position", "femur_angle", "tibia_position", "tibia_angle",
                      "hip_reaction", "ankle_reaction", "contact_force", "fibre_force")  # fmt: skip
#: Drawer datasets compared per displacement (columns: fibres or X, Y).
DRAWER_VALUES = ("fibres/force", "ligament/moment", "contact/force_on_tibia", "drawer_force")
#: Knee-extension series whose peak is compared.
EXTENSION_PEAKS = ("patellar_tendon/force", "tf_contact/magnitude", "pf_contact/magnitude",
                   "quadriceps/force")  # fmt: skip

MM_PER_M = 1e3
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
    for point, swept in data.points():  # one point, ((), ""), without swept parameters
        lead = (swept,) if swept else ()
        for c, cond in enumerate(data.conditions):
            for m, model in enumerate(data.models):
                at = (*point, c, m)
                for k, f in enumerate(data.frequencies_hz):
                    key = (*lead, cond, model, _freq(f))
                    for name in SWEEP_GRID:
                        out[(name, key)] = float(data.grid[name][(*at, k)])
                    out[("status", key)] = STATUS_NAMES[int(data.grid["status"][(*at, k)])]
                if data.peaks:
                    for name in ("peak_frequency", "peak_height"):
                        out[(name, (*lead, cond, model))] = float(data.peaks[name][at])
                if data.modes:
                    _add_modes(out, data, at, (*lead, cond, model))
    runs = data.runs
    labels = [label for _, label in data.points()]
    for i in range(len(runs["case"])):
        lead = (labels[int(runs["parameter_point"][i])],) if data.parameters else ()
        key = (*lead, str(runs["condition"][i]), str(runs["model"][i]),
               _freq(runs["frequency"][i]))  # fmt: skip
        for j, fibre in enumerate(FIBRE_NAMES):
            out[("peak_fibre_force", (*key, fibre))] = float(runs["peak_fibre_force"][i, j])
    return out


def _add_modes(out: dict, data, at: tuple[int, ...], key: Key) -> None:
    """The modes of one (swept parameters,) condition and model (``at``: its index)."""
    lins = [str(x) for x in data.modes["linearisation"]]
    li = lins.index(data.linearisation) if data.linearisation in lins else 0
    for j in range(data.modes["natural_frequency"].shape[-1]):
        for name in ("natural_frequency", "damping_ratio"):
            out[(f"mode_{name}", (*key, f"mode {j}"))] = float(data.modes[name][(*at, li, j)])


def _single_run_values(f: h5py.File) -> dict[tuple[str, Key], float | str]:
    scenario = yaml.safe_load(f["scenario"].asstr()[()])
    cond = condition_label(scenario.get("deficiencies") or {})
    model = str(scenario.get("ligament_model", ""))
    out: dict[tuple[str, Key], float | str] = {("status", (cond, model)): str(f.attrs["status"])}
    if "equilibrium" in f:
        _equilibrium_values(out, f["equilibrium"], (cond, model))
    if DRAWER_GROUP in f:
        _drawer_values(out, f[DRAWER_GROUP], (cond, model))
    if EXTENSION_GROUP in f:
        _extension_values(out, f[EXTENSION_GROUP], (cond, model))
    if "frequency_response" not in f:
        return out
    fr = f["frequency_response"]
    for k, freq in enumerate(fr["frequency"][...]):
        key = (cond, model, _freq(freq))
        for name in SINGLE_RUN:
            out[(name, key)] = float(fr[name][k])
        out[("status", key)] = fr["status"].asstr()[k]
    return out


def _components(out: dict, name: str, values: np.ndarray, key: Key, labels=None) -> None:
    """One value per element of a 1-D array (labelled, or by position)."""
    values = np.atleast_1d(np.asarray(values, dtype=float))
    if values.ndim != 1:
        raise ValueError(f"{name} is not one-dimensional")
    for j, v in enumerate(values):
        label = labels[j] if labels is not None and j < len(labels) else str(j)
        out[(name, (*key, label))] = float(v)


def _equilibrium_values(out: dict, g: h5py.Group, key: Key) -> None:
    out[("equilibrium_flexion_deg", key)] = float(g.attrs["flexion_deg"])
    for name in EQUILIBRIUM_VALUES:
        labels = FIBRE_NAMES if name == "fibre_force" else None
        _components(out, f"equilibrium_{name}", g[name][...], key, labels)


def _drawer_values(out: dict, g: h5py.Group, key: Key) -> None:
    d = np.asarray(g["displacement"][...], dtype=float)
    for name in DRAWER_VALUES:
        data = np.asarray(g[name][...], dtype=float)
        if data.shape[0] != d.shape[0]:
            raise ValueError(f"{name} does not have one row per displacement")
        labels = FIBRE_NAMES if name == "fibres/force" else ("X", "Y")
        for k, dk in enumerate(d):
            where = (*key, f"{dk * MM_PER_M:g} mm")
            if data.ndim == 1:
                out[(f"drawer_{name}", where)] = float(data[k])
            else:
                _components(out, f"drawer_{name}", data[k], where, labels)


def _extension_values(out: dict, g: h5py.Group, key: Key) -> None:
    out[("extension_reached_full_extension", key)] = float(bool(g.attrs["reached_full_extension"]))
    time = np.asarray(g["time"][...], dtype=float)
    out[("extension_t_end_s", key)] = float(time[-1]) if time.size else float("nan")
    fibres = np.asarray(g["fibres/force"][...], dtype=float)
    for lig in ("ACL", "PCL"):
        cols = [FIBRE_NAMES.index(n) for n in LIGAMENT_FIBRES[lig]]
        out[(f"extension_peak_{lig}_n", key)] = float(fibres[:, cols].sum(axis=1).max())
    for name in EXTENSION_PEAKS:
        out[(f"extension_peak_{name}", key)] = float(np.max(g[name][...]))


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
    fmt = check_result_file(path)
    with reading_result(path):
        if fmt == SWEEP_FORMAT:
            return _sweep_values(path)
        if fmt == EXTENSION_SWEEP_FORMAT:
            return _extension_sweep_values(path)
        if case_sweep_layout(path) is not None:
            return case_sweep_values(path)
        with open_for_reading(path) as f:
            return _single_run_values(f)


def check_tolerance(value: float, name: str) -> float:
    """A tolerance must be a finite number >= 0 (NaN or inf would pass every file)."""
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise KneesimUserError(f"the tolerance must be a finite number >= 0 (got {value!r}); "
                               "NaN or infinity would let any difference pass", key=name)
    return float(value)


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
    """Compare two result files; ``path_b`` is the reference of the relative tolerance.

    Raises
    ------
    KneesimUserError
        A tolerance that is negative or not finite; a file that is not a kneesim result
        (or does not have its format's layout); two files with no value to compare.
    """
    rtol, atol = check_tolerance(rtol, "--rtol"), check_tolerance(atol, "--atol")
    a, b = comparable_values(path_a), comparable_values(path_b)
    if not a and not b:
        raise KneesimUserError(f"neither file holds a compared value (also {path_b}); compare "
                               "results of a run or a sweep", source=str(path_a))
    return compare_values(a, b, rtol, atol)
