"""Sensitivity of the nervous-leg frequency response to the uncertain knee.

A sensitivity study is a nervous-leg sweep scenario (conditions, one ligament model, the
base scenario's frequencies) plus a ``sensitivity:`` block::

    sensitivity:
      samples: 32              # knees drawn
      sampling: sobol          # sobol | lhs
      seed: 0
      uncertainty: null        # file; default: the parameter set's shipped one
      parameters: null         # names of the file's parameters to vary; default all
      validation: {samples: 8, seed: 1, noise: [0.02, 0.05]}

Flow (no printing; a reporter shows progress): draw ``samples`` unit-cube points
(:func:`kneesim.parameters.distributions.unit_samples`), map them to parameter overrides,
and submit one task per (sample, condition) to the sweep executors (local processes or
Dask): each builds its knee, solves the seated equilibrium and runs every frequency. Each
finished task is written to the file as it arrives (atomically); a task's failure is
recorded and the others go on; ``--resume`` reuses the finished tasks of an earlier file by
the hash of their resolved inputs (knee, strengths, settings, solver, kneesim version and
source digest). At the end the study is analysed (:func:`analyse`): percentile bands,
surrogate-based Sobol' indices with their convergence against the number of samples, and
the ROC separability of each condition from the intact knee.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from kneesim.analysis.sobol import fit_surrogate, roc_auc
from kneesim.config.yaml_io import load_yaml_mapping, validation_error_to_user_error
from kneesim.errors import KneesimUserError, stopped_by_watchdog
from kneesim.exercises.base import build_knee, resolve_parameter_file, solver_options
from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    case_settings,
    nervous_leg_model,
    run_nervous_leg,
)
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, build_knee_model, resolve_strengths
from kneesim.output.provenance import provenance
from kneesim.output.sensitivity_results import (
    PEAK_FREQUENCY_OUTPUT,
    SampleRecord,
    SensitivityLayout,
    create_sensitivity_file,
    finished_records,
    is_sensitivity_file,
    read_sensitivity,
    write_analysis,
    write_records,
)
from kneesim.parameters import DEFAULT_SET_NAME, apply_overrides, load_parameter_set
from kneesim.parameters.distributions import (
    Uncertainty,
    load_uncertainty,
    uncertainty_path,
    unit_samples,
)
from kneesim.parameters.schema import BoneProfiles, ParameterSet
from kneesim.study.grid import resolved_conditions
from kneesim.study.hashing import case_hash, knee_fingerprint, strengths_hash
from kneesim.study.running import POLL_INTERVAL_S, ExecutionSettings, SweepReporter
from kneesim.study.schema import SweepScenario, sweep_from_mapping
from kneesim.study.worker import worker_name

SENSITIVITY_KEY = "sensitivity"
DEFAULT_OUTPUT = "results/sensitivity.h5"
#: Percentiles of the bands [%]: the median, the quartiles and the central 90 %.
DEFAULT_PERCENTILES = (5.0, 25.0, 50.0, 75.0, 95.0)
#: Smallest number of samples a convergence step (and an index estimate) uses.
MIN_CONVERGENCE_SAMPLES = 8


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ValidationSpec(_Strict):
    """Held-out knees for ``kneesim validate-diagnosis``."""

    samples: int = Field(8, ge=1, le=4096, description="held-out knees")
    seed: int = Field(1, ge=0, description="seed of their draw (differs from the training's)")
    noise: list[Annotated[float, Field(gt=0, lt=1)]] = Field([0.02, 0.05], min_length=1,
                               description="relative measurement noise levels [-]")
    output: str = Field("results/sensitivity_validation.h5", description="HDF5 file")


class SensitivitySpec(_Strict):
    """How many knees, how they are drawn, from which distributions."""

    samples: int = Field(32, ge=4, le=4096, description="knees drawn")
    sampling: str = Field("sobol", pattern="^(sobol|lhs)$", description="sobol | lhs")
    seed: int = Field(0, ge=0, description="seed of the scrambling / hypercube")
    uncertainty: str | None = Field(None, description="uncertainty file (relative to the "
                                    "scenario); default: the parameter set's shipped file")
    parameters: list[str] | None = Field(None, description="uncertain parameters to vary")
    percentiles: list[Annotated[float, Field(ge=0, le=100)]] = Field(
        list(DEFAULT_PERCENTILES), min_length=1,
                                     description="percentiles of the bands [%]")
    validation: ValidationSpec = Field(default_factory=ValidationSpec)


@dataclass(frozen=True)
class SensitivityStudy:
    """A validated study: the sweep it repeats on every knee and the sampling."""

    sweep: SweepScenario
    spec: SensitivitySpec
    raw: dict


def study_from_mapping(raw: dict[str, Any], source: str) -> SensitivityStudy:
    """Validate a study mapping (a nervous-leg sweep or run mapping + ``sensitivity``)."""
    data = dict(raw)
    try:
        spec = SensitivitySpec.model_validate(data.pop(SENSITIVITY_KEY, None) or {})
    except ValidationError as exc:
        err = validation_error_to_user_error(exc, source)
        raise KneesimUserError(err.detail, source=source,
                               key=f"sensitivity.{err.key}") from None  # fmt: skip
    if "sweep" not in data:
        deficiencies = data.pop("deficiencies", {}) or {}
        model = data.pop("ligament_model", None)
        data["sweep"] = {"conditions": [{"deficiencies": deficiencies}] if deficiencies else []}
        if model is not None:
            data["sweep"]["models"] = [model]
    output = dict(data.get("output") or {})
    output.setdefault("path", DEFAULT_OUTPUT)
    data["output"] = output
    sweep = sweep_from_mapping(data, source)
    if sweep.exercise != "nervous_leg":
        raise KneesimUserError("a sensitivity study runs the nervous-leg test; set exercise: "
                               "nervous_leg", source=source, key="exercise")  # fmt: skip
    if sweep.sweep.parameters:
        raise KneesimUserError("a sensitivity study draws its parameters from the "
                               "uncertainty file; remove sweep.parameters", source=source,
                               key="sweep.parameters")  # fmt: skip
    return SensitivityStudy(sweep, spec, raw)


def load_study(path: Path) -> SensitivityStudy:
    return study_from_mapping(load_yaml_mapping(Path(path), "scenario"), str(path))


def with_options(study: SensitivityStudy, source: str, *, samples: int | None = None,
                 ligaments: list[str] | None = None, strengths: list[str] | None = None,
                 frequencies_hz: list[float] | None = None, model: str | None = None,
                 output: str | None = None) -> SensitivityStudy:  # fmt: skip
    """The study with command-line options applied (re-validated)."""
    from kneesim.study.schema import with_overrides

    sweep = with_overrides(study.sweep, source, ligaments=ligaments, strengths=strengths,
                           frequencies_hz=frequencies_hz, models=model, output=output)
    spec = study.spec
    if samples is not None:
        try:
            spec = SensitivitySpec.model_validate({**spec.model_dump(), "samples": samples})
        except ValidationError:
            raise KneesimUserError("--samples must be between 4 and 4096",
                                   key="--samples") from None  # fmt: skip
    return SensitivityStudy(sweep, spec, study.raw)


def _digest(payload: dict) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]


@dataclass(frozen=True)
class SampleTask:
    """One sampled knee under one condition: equilibrium, then every frequency."""

    index: int  # sample * n_conditions + condition
    hash: str
    params: ParameterSet
    profiles: BoneProfiles
    strengths: tuple[float, ...]
    flexion_rad: float
    viscoelastic: bool
    settings: tuple[NervousLegSettings, ...]
    options: SolverOptions

    def run(self, knee: KneeModel) -> SampleRecord:  # the worker's knee is the nominal one
        return run_sample_task(self)

    def failed(self, message: str) -> SampleRecord:
        n = len(self.settings)
        return SampleRecord(self.hash, "failed", message, np.full(n, np.nan),
                            np.full(n, np.nan), np.zeros(n, bool), index=self.index)


def run_sample_task(task: SampleTask) -> SampleRecord:
    """Build the sampled knee, solve its seated equilibrium, run each frequency; never raises."""
    start = time.perf_counter()
    n = len(task.settings)
    amp, phase, steady = np.full(n, np.nan), np.full(n, np.nan), np.zeros(n, bool)
    status, message = "ok", ""
    try:
        knee = build_knee_model(task.params, task.profiles)
        strengths = np.asarray(task.strengths)
        eq = solve_seated_equilibrium(knee, strengths, task.flexion_rad)
        for k, st in enumerate(task.settings):
            model = nervous_leg_model(knee, strengths, task.viscoelastic, eq, st)
            r = run_nervous_leg(model, eq, st, task.options)
            if r.status != "ok":
                status, message = "failed", f"{st.frequency_hz:g} Hz: {r.message}"
                break
            amp[k], phase[k] = r.relative_amplitude, r.harmonic_phase_rad
            steady[k] = bool(r.steady_state_reached)
    except Exception as exc:  # noqa: BLE001 - isolation: recorded, the study goes on
        if stopped_by_watchdog(exc):  # numba's SystemError around the time limit
            raise
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    return SampleRecord(task.hash, status, message, amp, phase, steady,
                        time.perf_counter() - start, worker_name(), task.index)  # fmt: skip


@dataclass
class StudyPlan:
    """The resolved study: knees, conditions, tasks."""

    layout: SensitivityLayout
    tasks: list[SampleTask]
    nominal_knee: KneeModel
    attrs: dict
    texts: dict
    uncertainty: Uncertainty
    condition_deficiencies: list[dict]
    failed_draws: dict[int, str]


def study_uncertainty(study: SensitivityStudy, source: str) -> tuple[Uncertainty, Path]:
    """The uncertainty of the study's parameter set (subset as asked)."""
    base = study.sweep.base_scenario()
    param_file = resolve_parameter_file(base, Path(source))
    from kneesim.parameters import parameter_set_path

    param_file = param_file or parameter_set_path(DEFAULT_SET_NAME)
    raw = load_yaml_mapping(param_file, "parameter set")
    if base.parameters.overrides:
        raw = apply_overrides(raw, base.parameters.overrides, source)
    if study.spec.uncertainty is not None:
        path = Path(study.spec.uncertainty)
        path = path if path.is_absolute() else Path(source).parent / path
    else:
        path = uncertainty_path(str(raw.get("name")), source)
    return load_uncertainty(path, raw).subset(study.spec.parameters), param_file


def plan_study(study: SensitivityStudy, source: str, role: str = "training") -> StudyPlan:
    """Draw the knees and resolve every (sample, condition) task (nothing runs)."""
    base = study.sweep.base_scenario()
    models = study.sweep.sweep.models
    if len(models) != 1:
        raise KneesimUserError("a sensitivity study uses one ligament model; set sweep.models "
                               "(or --model) to elastic or viscoelastic", source=source,
                               key="sweep.models")  # fmt: skip
    model = models[0]
    uncertainty, param_file = study_uncertainty(study, source)
    nominal_knee, nominal_yaml = build_knee(base, Path(source))
    spec = study.spec
    n, seed = ((spec.validation.samples, spec.validation.seed) if role == "validation"
               else (spec.samples, spec.seed))  # fmt: skip
    unit = unit_samples(n, len(uncertainty.names), spec.sampling, seed)
    draws = uncertainty.values(unit)
    conditions = resolved_conditions(study.sweep, source)
    strengths = [tuple(float(s) for s in resolve_strengths(dict(c.deficiencies), source))
                 for c in conditions]  # fmt: skip
    settings = tuple(case_settings(base, k) for k in range(len(base.excitation.frequencies_hz)))
    options = solver_options(base, model)
    flexion = float(np.radians(base.knee.flexion_deg))
    tasks, hashes, failed = [], np.empty((n, len(conditions)), dtype=object), {}
    for s in range(n):
        overrides = {**base.parameters.overrides, **uncertainty.overrides(draws[s])}
        try:
            params, profiles, _ = load_parameter_set(param_file, overrides, source)
        except KneesimUserError as exc:  # a draw outside the set's physical ranges
            params = profiles = None
            failed[s] = f"drawn knee rejected: {exc}"
        fingerprint = knee_fingerprint(nominal_knee, yaml.safe_dump(
            params.model_dump(mode="json") if params else overrides, sort_keys=False))
        for j, st_strengths in enumerate(strengths):
            cond = strengths_hash(fingerprint, st_strengths)
            digest = _digest({"flexion_rad": repr(flexion), "cases": [
                case_hash(cond, model, st, options, False) for st in settings]})
            hashes[s, j] = digest
            if params is not None:
                tasks.append(SampleTask(s * len(conditions) + j, digest, params, profiles,
                                        st_strengths, flexion, model == "viscoelastic",
                                        settings, options))  # fmt: skip
    layout = SensitivityLayout(
        conditions=tuple(c.label for c in conditions),
        frequencies_hz=tuple(st.frequency_hz for st in settings),
        amplitudes_m=tuple(st.amplitude_m for st in settings), parameters=uncertainty.names,
        parameter_units=uncertainty.units, strengths=np.array(strengths), unit_sample=unit,
        parameter_draw=draws, task_hashes=hashes,
    )  # fmt: skip
    attrs = {"role": role, "ligament_model": model, "sampling": spec.sampling, "seed": seed,
             "n_samples": n, "exercise": "nervous_leg"}  # fmt: skip
    texts = {
        "scenario_yaml": yaml.safe_dump(study.raw, sort_keys=False),
        "parameters_yaml": nominal_yaml,
        "uncertainty_yaml": yaml.safe_dump(uncertainty.spec.model_dump(mode="json"),
                                           sort_keys=False),
        "provenance": yaml.safe_dump(provenance(), sort_keys=False),
    }  # fmt: skip
    return StudyPlan(layout, tasks, nominal_knee, attrs, texts, uncertainty,
                     [dict(c.deficiencies) for c in conditions], failed)  # fmt: skip


@dataclass
class StudySummary:
    output: Path
    n_tasks: int
    n_failed: int
    n_reused: int
    wall_time_s: float
    executor: str
    failures: list[tuple[str, str]]


def study_output_path(study: SensitivityStudy, source: str, role: str = "training") -> Path:
    """The HDF5 file the study names for ``role`` ("training" or "validation"), relative to
    the scenario file ``source`` as every path a scenario names."""
    named = Path(study.spec.validation.output if role == "validation"
                 else study.sweep.output.path)  # fmt: skip
    return named if named.is_absolute() else Path(source).parent / named


def run_study(study: SensitivityStudy, source: str, output: Path | None = None, *,
              execution: ExecutionSettings | None = None, resume: bool = False,
              reporter: SweepReporter | None = None, role: str = "training") -> StudySummary:
    """Run every (sample, condition) task, write the file, analyse (module docstring)."""
    from kneesim.study.running import SilentSweepReporter

    start = time.perf_counter()
    reporter = reporter or SilentSweepReporter()
    execution = execution or ExecutionSettings()
    plan = plan_study(study, source, role)
    out = Path(output) if output is not None else study_output_path(study, source, role)
    reused, todo = _split_finished(plan, _previous_records(out, resume))
    failed_draws = _failed_draw_records(plan)
    c = len(plan.layout.conditions)
    create_sensitivity_file(out, plan.layout, plan.attrs, plan.texts, reused + failed_draws)
    total = plan.layout.n_samples * c
    failures = [(f"sample {r.index // c}, {plan.layout.conditions[r.index % c]}", r.message)
                for r in failed_draws]  # fmt: skip
    executor = execution.make_executor(plan.nominal_knee, study.sweep.sweep.execution)
    done, status = len(reused) + len(failed_draws), "interrupted"
    try:
        reporter.started(total, len(reused), executor.description)
        for t in todo:
            executor.submit(t)
        while executor.pending:
            records = executor.wait(POLL_INTERVAL_S)
            if records:
                write_records(out, plan.layout, records)
            for r in records:
                done += 1
                label = f"sample {r.index // c}, {plan.layout.conditions[r.index % c]}"
                if r.status != "ok":
                    failures.append((label, r.message))
                reporter.case_finished(r, label, done, len(failures))
            reporter.tick(done, len(failures))
        status = "failed" if failures else "ok"
    finally:
        executor.close()
        try:
            analysis = analyse(out, study.spec.percentiles)
        except ValueError:
            analysis = {}
        write_analysis(out, analysis, status)
    return StudySummary(out, total, len(failures) + (total - done), len(reused),
                        time.perf_counter() - start, executor.description, failures)


# --- analysis -------------------------------------------------------------------------

OUTPUT_PEAK_HEIGHT = "peak_height"
OUTPUT_PEAK_FREQUENCY = PEAK_FREQUENCY_OUTPUT



def _previous_records(out: Path, resume: bool) -> dict[str, SampleRecord]:
    """The finished records of an earlier file at ``out`` by task hash (``--resume``)."""
    if not (resume and out.exists()):
        return {}
    if not is_sensitivity_file(out):
        raise KneesimUserError("--resume needs an earlier kneesim sensitivity file here",
                               source=str(out))  # fmt: skip
    return finished_records(out)


def _split_finished(plan: StudyPlan, previous: dict[str, SampleRecord]) -> tuple[list, list]:
    """The plan's tasks as (records reused from ``previous``, tasks still to run)."""
    reused, todo = [], []
    for t in plan.tasks:
        if t.hash in previous:
            rec = previous[t.hash]
            rec.index = t.index
            reused.append(rec)
        else:
            todo.append(t)
    return reused, todo


def _failed_draw_records(plan: StudyPlan) -> list[SampleRecord]:
    """A failed record for every condition of each sample whose parameters could not be
    drawn (``plan.failed_draws``: sample -> reason)."""
    c, n_f = len(plan.layout.conditions), len(plan.layout.frequencies_hz)
    return [SampleRecord(plan.layout.task_hashes[s, j], "failed", msg, np.full(n_f, np.nan),
                         np.full(n_f, np.nan), np.zeros(n_f, bool), index=s * c + j)
            for s, msg in plan.failed_draws.items() for j in range(c)]  # fmt: skip

def output_names(frequencies_hz) -> list[str]:
    """Analysed outputs: amplitude at each frequency, then the swept peak's height and
    frequency."""
    return [f"amplitude_{f:g}hz" for f in frequencies_hz] + [OUTPUT_PEAK_HEIGHT,
                                                             OUTPUT_PEAK_FREQUENCY]


def _outputs(data, samples: np.ndarray, j: int) -> np.ndarray:
    """(n, n_outputs) of condition ``j`` at ``samples``."""
    from kneesim.output.sensitivity_results import peak_of

    amp = data.relative_amplitude[samples, j]
    peaks = np.array([peak_of(data.frequencies_hz, a) for a in amp]).reshape(-1, 2)
    return np.column_stack([amp, peaks[:, 0], peaks[:, 1]])


def indices_of(u: np.ndarray, y: np.ndarray):
    """First and total indices, LOO R^2 and RMSE of one output from its samples."""
    d = u.shape[1]
    if len(y) < MIN_CONVERGENCE_SAMPLES or np.ptp(y) <= 0:
        nan = np.full(d, np.nan)
        return nan, nan, float("nan"), float("nan")
    s = fit_surrogate(u, y)
    first, total = s.sobol_indices()
    return first, total, s.loo_r2, s.loo_rmse


def convergence_subsets(n: int) -> list[int]:
    """Sample counts of the convergence steps: 8, 12, 16, 24, 32, 48, ... up to n."""
    steps, k = [], MIN_CONVERGENCE_SAMPLES
    while k < n:
        steps.append(k)
        k = k + k // 2 if (k & (k - 1)) == 0 else 2 ** int(np.ceil(np.log2(k)))
    return [*steps, n] if n >= MIN_CONVERGENCE_SAMPLES else [n]


def analyse(path: Path, percentiles) -> dict:
    """Bands, Sobol' indices (and their convergence) and ROC separability of a study file.

    Uses the complete samples (every condition finished); raises ValueError if none.
    """
    data = read_sensitivity(path)
    samples = data.complete_samples()
    if not len(samples):
        raise ValueError("no complete sample")
    names = output_names(data.frequencies_hz)
    n_c, n_o, d = len(data.conditions), len(names), len(data.parameters)
    amp = data.relative_amplitude[samples]
    band = np.percentile(amp, percentiles, axis=0)  # (p, c, f)
    intact = [j for j in range(n_c) if not data.strengths[j].min() < 1]
    auc = np.full((n_c, len(data.frequencies_hz)), np.nan)
    if intact:
        for j in range(n_c):
            if j != intact[0]:
                for k in range(len(data.frequencies_hz)):
                    auc[j, k] = roc_auc(amp[:, intact[0], k], amp[:, j, k])
    subsets = convergence_subsets(len(samples))
    first_conv = np.full((len(subsets), n_o, d, n_c), np.nan)
    total_conv = np.full_like(first_conv, np.nan)
    loo_r2, loo_rmse = np.full((n_o, n_c), np.nan), np.full((n_o, n_c), np.nan)
    for j in range(n_c):
        y_all = _outputs(data, samples, j)
        for o in range(n_o):
            for i, m in enumerate(subsets):
                first, total, r2, rmse = indices_of(data.unit_sample[samples[:m]], y_all[:m, o])
                first_conv[i, o, :, j], total_conv[i, o, :, j] = first, total
            loo_r2[o, j], loo_rmse[o, j] = r2, rmse
    change = np.abs(np.r_[first_conv - first_conv[-1:], total_conv - total_conv[-1:]])
    max_change = np.array([np.nanmax(np.r_[change[i], change[len(subsets) + i]])
                           if np.isfinite(change[i]).any() else np.nan
                           for i in range(len(subsets))])  # fmt: skip
    return {"outputs": names, "percentiles": list(percentiles), "subsets": subsets,
            "band": band, "first_order": first_conv[-1], "total_order": total_conv[-1],
            "loo_r2": loo_r2, "loo_rmse": loo_rmse, "auc": auc, "first_conv": first_conv,
            "total_conv": total_conv, "max_change": max_change,
            "n_complete": len(samples)}  # fmt: skip


def stable_sample_count(subsets, max_change, tolerance: float = 0.05) -> int | None:
    """Fewest samples from which every later convergence step stays within ``tolerance``
    of the final indices (None if only the last step does; judged against the final)."""
    ok = np.asarray(max_change) <= tolerance
    for i in range(len(subsets) - 1):
        if ok[i:].all():
            return int(subsets[i])
    return None
