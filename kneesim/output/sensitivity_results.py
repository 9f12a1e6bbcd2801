"""HDF5 layout of a sensitivity study (``kneesim sensitivity``, format ``kneesim-sensitivity``).

Everything sits in the root group on HDF5 dimension scales, so
``xarray.open_dataset(path, engine="h5netcdf")`` reads it with named dimensions:

* scales: ``sample`` (index), ``condition`` (label), ``frequency`` [Hz], ``parameter``
  (uncertain-parameter name), ``fibre``, and, once analysed, ``output``, ``percentile``
  [%] and ``subset`` (number of samples of a convergence step);
* the draws: ``unit_sample(sample, parameter)`` (unit-cube point) and
  ``parameter_draw(sample, parameter)`` (in ``parameter_units``);
* per sample and condition: ``status`` (0 pending, 1 ok, 2 failed), ``message``,
  ``task_hash`` (the ``--resume`` key), ``wall_time`` [s], ``peak_height`` [-],
  ``peak_frequency`` [Hz] (largest swept value, quadratic interpolation when interior);
  per frequency too: ``relative_amplitude`` [-], ``phase`` [rad] (first harmonic of the
  femur over the ankle), ``steady_state_reached`` (0/1);
* analysis (:func:`write_analysis`): ``band(percentile, condition, frequency)``,
  ``first_order`` and ``total_order(output, parameter, condition)``, the surrogate's
  ``surrogate_loo_r2`` / ``surrogate_loo_rmse(output, condition)``, ``auc(condition,
  frequency)`` (intact against each condition; NaN on the intact row), and the convergence
  ``first_order_convergence`` / ``total_order_convergence(subset, output, parameter,
  condition)`` with ``max_index_change(subset)`` (largest change of any index against the
  estimate from all samples);
* a held-out validation file (``role = "validation"``) adds ``confusion(noise, true_class,
  predicted_class)`` [count], ``accuracy(noise)``, ``strength_abs_error(noise)`` and
  ``ambiguous_fraction(noise)``.

Root attributes: ``format``, ``format_version``, ``role`` (training | validation),
``status``, ``ligament_model``, ``sampling``, ``seed``, ``n_samples``; text datasets
``scenario_yaml``, ``parameters_yaml`` (nominal set), ``uncertainty_yaml``, ``provenance``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from kneesim.anatomy import FIBRE_NAMES
from kneesim.errors import KneesimUserError
from kneesim.output.hdf5 import (
    FORMAT_VERSION,
    atomic_h5,
    has_format,
    string_array,
    write_dims,
    write_scale,
    write_text,
)

SENSITIVITY_FORMAT = "kneesim-sensitivity"
#: Name of the analysed output that is the swept peak's frequency [Hz] (the others are
#: relative amplitudes [1]; kneesim.study.sensitivity.output_names).
PEAK_FREQUENCY_OUTPUT = "peak_frequency_hz"
STATUS_PENDING, STATUS_OK_CODE, STATUS_FAILED_CODE = 0, 1, 2
STATUS_FLAGS = {"pending": STATUS_PENDING, "ok": STATUS_OK_CODE, "failed": STATUS_FAILED_CODE}


@dataclass
class SampleRecord:
    """What one (sample, condition) task produced: a seated equilibrium and every frequency."""

    hash: str
    status: str
    message: str
    relative_amplitude: np.ndarray  # (frequency,)
    phase_rad: np.ndarray  # (frequency,)
    steady: np.ndarray  # (frequency,) bool
    wall_time_s: float = 0.0
    worker: str = ""
    index: int = -1


@dataclass(frozen=True)
class SensitivityLayout:
    """Coordinates of a sensitivity file."""

    conditions: tuple[str, ...]
    frequencies_hz: tuple[float, ...]
    amplitudes_m: tuple[float, ...]
    parameters: tuple[str, ...]
    parameter_units: tuple[str, ...]
    strengths: np.ndarray  # (condition, fibre)
    unit_sample: np.ndarray  # (sample, parameter)
    parameter_draw: np.ndarray  # (sample, parameter)
    task_hashes: np.ndarray  # (sample, condition) str

    @property
    def n_samples(self) -> int:
        return len(self.unit_sample)


@dataclass
class SensitivityData:
    """A sensitivity file read back."""

    attrs: dict
    conditions: tuple[str, ...]
    frequencies_hz: np.ndarray
    parameters: tuple[str, ...]
    parameter_units: tuple[str, ...]
    strengths: np.ndarray
    unit_sample: np.ndarray
    parameter_draw: np.ndarray
    status: np.ndarray  # (sample, condition)
    relative_amplitude: np.ndarray  # (sample, condition, frequency)
    phase_rad: np.ndarray
    task_hash: np.ndarray
    analysis: dict = field(default_factory=dict)
    steady: np.ndarray | None = None  # (sample, condition, frequency) bool

    def complete_samples(self) -> np.ndarray:
        """Indices of samples whose every condition finished with finite amplitudes."""
        ok = (self.status == STATUS_OK_CODE).all(axis=1)
        ok &= np.isfinite(self.relative_amplitude).all(axis=(1, 2))
        return np.flatnonzero(ok)


def create_sensitivity_file(path: Path, layout: SensitivityLayout, attrs: dict, texts: dict,
                            reused: list[SampleRecord]) -> None:  # fmt: skip
    """A new file with the layout, pending tasks and the ``reused`` records (one write)."""
    with atomic_h5(path) as f:
        f.attrs.update(attrs)
        f.attrs["format"] = SENSITIVITY_FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["status"] = "running"
        for name, text in texts.items():
            write_text(f, name, text)
        n, c, k = layout.n_samples, len(layout.conditions), len(layout.frequencies_hz)
        sample = write_scale(f, "sample", np.arange(n), "1", "sampled knee")
        cond = write_scale(f, "condition", string_array(layout.conditions), "1",
                           "ligament condition")  # fmt: skip
        freq = write_scale(f, "frequency", np.asarray(layout.frequencies_hz), "Hz",
                           "excitation frequency")  # fmt: skip
        par = write_scale(f, "parameter", string_array(layout.parameters), "1",
                          "uncertain parameter")  # fmt: skip
        fib = write_scale(f, "fibre", string_array(FIBRE_NAMES), "1", "ligament fibre")
        write_dims(f, "parameter_units", string_array(layout.parameter_units), "1", (par,),
                   "unit of each parameter's draw")  # fmt: skip
        write_dims(f, "unit_sample", layout.unit_sample, "1", (sample, par),
                   "unit-cube point of each sample")  # fmt: skip
        write_dims(f, "parameter_draw", layout.parameter_draw, "see parameter_units",
                   (sample, par), "draw of each uncertain parameter")  # fmt: skip
        write_dims(f, "strength", layout.strengths, "1", (cond, fib), "fibre strength fraction")
        write_dims(f, "amplitude", np.asarray(layout.amplitudes_m), "m", (freq,),
                   "ankle amplitude")  # fmt: skip
        write_dims(f, "task_hash", string_array(layout.task_hashes.ravel()).reshape(n, c), "1",
                   (sample, cond), "hash of the task's resolved inputs")  # fmt: skip
        write_dims(f, "message", string_array([""] * (n * c)).reshape(n, c), "1",
                   (sample, cond), "failure message")  # fmt: skip
        write_dims(f, "status", np.zeros((n, c), dtype=np.int8), "1", (sample, cond),
                   "task status", flag_values=np.array(list(STATUS_FLAGS.values()), np.int8),
                   flag_meanings=" ".join(STATUS_FLAGS))  # fmt: skip
        write_dims(f, "wall_time", np.full((n, c), np.nan), "s", (sample, cond), "task time")
        for name, units, desc in (("peak_height", "1", "largest swept relative amplitude"),
                                  ("peak_frequency", "Hz", "frequency of the largest one")):
            write_dims(f, name, np.full((n, c), np.nan), units, (sample, cond), desc)
        for name, units, desc in (("relative_amplitude", "1", "femur over ankle amplitude"),
                                  ("phase", "rad", "first-harmonic phase, femur vs ankle")):
            write_dims(f, name, np.full((n, c, k), np.nan), units, (sample, cond, freq), desc)
        write_dims(f, "steady_state_reached", np.zeros((n, c, k), np.int8), "1",
                   (sample, cond, freq), "steady state reached (0/1)")  # fmt: skip
        _store(f, layout, reused)


def peak_of(frequencies_hz: np.ndarray, amplitude: np.ndarray) -> tuple[float, float]:
    """Largest value of a swept response and its frequency (quadratic vertex if interior)."""
    f, a = np.asarray(frequencies_hz, float), np.asarray(amplitude, float)
    if not np.all(np.isfinite(a)):
        return float("nan"), float("nan")
    k = int(np.argmax(a))
    if 0 < k < len(a) - 1:
        coef = np.polyfit(f[k - 1:k + 2], a[k - 1:k + 2], 2)
        if coef[0] < 0:
            fv = -coef[1] / (2 * coef[0])
            return float(np.polyval(coef, fv)), float(fv)
    return float(a[k]), float(f[k])


def _store(f: h5py.File, layout: SensitivityLayout, records: list[SampleRecord]) -> None:
    c = len(layout.conditions)
    for r in records:
        s, j = divmod(r.index, c)
        f["status"][s, j] = STATUS_FLAGS.get(r.status, STATUS_FAILED_CODE)
        f["message"][s, j] = r.message
        f["wall_time"][s, j] = r.wall_time_s
        f["relative_amplitude"][s, j] = r.relative_amplitude
        f["phase"][s, j] = r.phase_rad
        f["steady_state_reached"][s, j] = np.asarray(r.steady, dtype=np.int8)
        height, freq = peak_of(layout.frequencies_hz, r.relative_amplitude)
        f["peak_height"][s, j], f["peak_frequency"][s, j] = height, freq


def write_records(path: Path, layout: SensitivityLayout, records: list[SampleRecord]) -> None:
    """Store finished tasks (atomic rewrite of the file)."""
    with atomic_h5(path, "a") as f:
        _store(f, layout, records)


def _replace(f: h5py.File, name: str, data, units: str, scales, description: str) -> None:
    if name in f:
        del f[name]
    write_dims(f, name, data, units, [f[s] for s in scales], description)


def _scale(f: h5py.File, name: str, values, units: str, description: str) -> None:
    if name in f:
        return
    write_scale(f, name, values, units, description)


def write_analysis(path: Path, analysis: dict, status: str | None = None) -> None:
    """Bands, indices, AUC and convergence (see the module docstring); optional status."""
    with atomic_h5(path, "a") as f:
        if analysis:
            _scale(f, "output", string_array(analysis["outputs"]), "1", "analysed output")
            _scale(f, "percentile", np.asarray(analysis["percentiles"], float), "%",
                   "percentile of the sampled population")  # fmt: skip
            if "subset" in f:
                for name in ("first_order_convergence", "total_order_convergence",
                             "max_index_change"):  # fmt: skip
                    if name in f:
                        del f[name]
                del f["subset"]
            write_scale(f, "subset", np.asarray(analysis["subsets"], np.int64), "1",
                        "samples used for a convergence step")  # fmt: skip
            _replace(f, "band", analysis["band"], "1", ("percentile", "condition", "frequency"),
                     "percentiles of relative amplitude over the samples")
            dims = ("output", "parameter", "condition")
            _replace(f, "first_order", analysis["first_order"], "1", dims,
                     "first-order Sobol' index (surrogate)")
            _replace(f, "total_order", analysis["total_order"], "1", dims,
                     "total Sobol' index (surrogate)")
            _replace(f, "surrogate_loo_r2", analysis["loo_r2"], "1", ("output", "condition"),
                     "leave-one-out R^2 of the surrogate")
            # one unit per dataset: the peak frequency's RMSE [Hz] apart from the others [1]
            rmse = np.array(analysis["loo_rmse"], dtype=float)
            k = list(analysis["outputs"]).index(PEAK_FREQUENCY_OUTPUT)
            _replace(f, "surrogate_loo_rmse_peak_frequency", rmse[k], "Hz", ("condition",),
                     "leave-one-out RMSE of the surrogate of the peak frequency")
            rmse[k] = np.nan
            _replace(f, "surrogate_loo_rmse", rmse, "1", ("output", "condition"),
                     "leave-one-out RMSE of the surrogate (relative amplitudes; the peak "
                     "frequency's is surrogate_loo_rmse_peak_frequency, NaN here)")
            _replace(f, "auc", analysis["auc"], "1", ("condition", "frequency"),
                     "ROC area of the condition against intact, relative amplitude")
            cdims = ("subset", *dims)
            _replace(f, "first_order_convergence", analysis["first_conv"], "1", cdims,
                     "first-order index from the first `subset` samples")
            _replace(f, "total_order_convergence", analysis["total_conv"], "1", cdims,
                     "total index from the first `subset` samples")
            _replace(f, "max_index_change", analysis["max_change"], "1", ("subset",),
                     "largest |index(subset) - index(all)| over outputs, parameters, conditions")
            f.attrs["n_complete_samples"] = int(analysis["n_complete"])
        if status is not None:
            f.attrs["status"] = status


def write_validation(path: Path, classes: list[str], noise: list[float], result: dict) -> None:
    """Confusion matrices and strength errors of a held-out validation."""
    with atomic_h5(path, "a") as f:
        for name in ("confusion", "accuracy", "strength_abs_error", "ambiguous_fraction",
                     "true_class", "predicted_class", "noise"):  # fmt: skip
            if name in f:
                del f[name]
        nz = write_scale(f, "noise", np.asarray(noise, float), "1",
                         "relative measurement noise (sd / amplitude)")  # fmt: skip
        tc = write_scale(f, "true_class", string_array(classes), "1", "simulated condition")
        pc = write_scale(f, "predicted_class", string_array(classes), "1", "diagnosed")
        write_dims(f, "confusion", result["confusion"], "1", (nz, tc, pc),
                   "count of held-out cases")  # fmt: skip
        write_dims(f, "accuracy", result["accuracy"], "1", (nz,), "fraction diagnosed right")
        write_dims(f, "strength_abs_error", result["strength_error"], "1", (nz,),
                   "mean |strength estimate - true| of right deficient diagnoses")
        write_dims(f, "ambiguous_fraction", result["ambiguous"], "1", (nz,),
                   "fraction the diagnosis called indistinguishable")  # fmt: skip


def _strings(ds) -> np.ndarray:
    return np.array([v.decode() if isinstance(v, bytes) else str(v) for v in ds[()].ravel()],
                    dtype=object).reshape(ds.shape)  # fmt: skip


def is_sensitivity_file(path: Path) -> bool:
    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == SENSITIVITY_FORMAT
    except OSError:
        return False


def read_sensitivity(path: Path) -> SensitivityData:
    """Read a sensitivity file; a user error if it is not one or is damaged."""
    path = Path(path)
    if not path.is_file():
        raise KneesimUserError("sensitivity file not found; run kneesim sensitivity first",
                               source=str(path))  # fmt: skip
    if not is_sensitivity_file(path):
        raise KneesimUserError("not a kneesim sensitivity file", source=str(path))
    try:
        with h5py.File(path, "r") as f:
            analysis = {}
            for name in ("band", "first_order", "total_order", "surrogate_loo_r2",
                         "surrogate_loo_rmse", "auc", "first_order_convergence",
                         "total_order_convergence", "max_index_change", "percentile",
                         "subset"):  # fmt: skip
                if name in f:
                    analysis[name] = f[name][()]
            if "output" in f:
                analysis["outputs"] = tuple(_strings(f["output"]))
            if "surrogate_loo_rmse_peak_frequency" in f:
                k = analysis["outputs"].index(PEAK_FREQUENCY_OUTPUT)
                analysis["surrogate_loo_rmse"][k] = f["surrogate_loo_rmse_peak_frequency"][()]
            for name in ("confusion", "accuracy", "strength_abs_error", "ambiguous_fraction",
                         "noise"):  # fmt: skip
                if name in f:
                    analysis[name] = f[name][()]
            if "true_class" in f:
                analysis["classes"] = tuple(_strings(f["true_class"]))
            return SensitivityData(
                attrs={k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()},
                conditions=tuple(_strings(f["condition"])), frequencies_hz=f["frequency"][()],
                parameters=tuple(_strings(f["parameter"])),
                parameter_units=tuple(_strings(f["parameter_units"])),
                strengths=f["strength"][()], unit_sample=f["unit_sample"][()],
                parameter_draw=f["parameter_draw"][()], status=f["status"][()],
                relative_amplitude=f["relative_amplitude"][()], phase_rad=f["phase"][()],
                task_hash=_strings(f["task_hash"]), analysis=analysis,
                steady=f["steady_state_reached"][()].astype(bool),
            )  # fmt: skip
    except (KeyError, ValueError, TypeError, OSError) as exc:
        raise KneesimUserError(f"damaged sensitivity file ({type(exc).__name__}); rerun kneesim "
                               "sensitivity", source=str(path)) from None  # fmt: skip


def finished_records(path: Path) -> dict[str, SampleRecord]:
    """The ok tasks of an earlier file by hash (``--resume``)."""
    data = read_sensitivity(path)
    out = {}
    for s, j in zip(*np.nonzero(data.status == STATUS_OK_CODE), strict=True):
        out[data.task_hash[s, j]] = SampleRecord(
            data.task_hash[s, j], "ok", "", data.relative_amplitude[s, j].copy(),
            data.phase_rad[s, j].copy(), data.steady[s, j].copy())
    return out


DIAGNOSIS_FORMAT = "kneesim-diagnosis"


def write_diagnosis(path: Path, conditions, diagnosis, frequency_hz, amplitude, sigma,
                    training: str) -> None:  # fmt: skip
    """One diagnosis: the measurement, the posterior per condition and per class, the
    strength estimate and the statement (format ``kneesim-diagnosis``)."""
    path = Path(path)
    if path.exists() and not has_format(path, DIAGNOSIS_FORMAT):
        raise KneesimUserError("exists and is not a kneesim diagnosis file; choose another -o",
                               source=str(path))  # fmt: skip
    with atomic_h5(path) as f:
        f.attrs.update(format=DIAGNOSIS_FORMAT, format_version=FORMAT_VERSION,
                       training_file=training, best_class=diagnosis.best_class,
                       decisive=bool(diagnosis.decisive), statement=diagnosis.statement(),
                       bayes_factor=float(diagnosis.bayes_factor))  # fmt: skip
        if diagnosis.strength is not None:
            f.attrs["strength"] = diagnosis.strength
            f.attrs["strength_interval"] = np.asarray(diagnosis.strength_interval)
        freq = write_scale(f, "frequency", np.asarray(frequency_hz, float), "Hz", "measured")
        write_dims(f, "relative_amplitude", np.asarray(amplitude, float), "1", (freq,),
                   "measured relative amplitude")  # fmt: skip
        write_dims(f, "sigma", np.asarray(sigma, float), "1", (freq,), "measurement sd")
        cond = write_scale(f, "condition", string_array(conditions), "1", "simulated condition")
        write_dims(f, "posterior", diagnosis.posterior, "1", (cond,), "posterior probability")
        write_dims(f, "log_evidence", diagnosis.log_evidence, "1", (cond,),
                   "log marginal likelihood ln p(y | condition)")  # fmt: skip
        cls = write_scale(f, "class", string_array(diagnosis.classes), "1", "ranked classes")
        write_dims(f, "class_posterior", diagnosis.class_posterior, "1", (cls,),
                   "posterior probability of each class")  # fmt: skip
