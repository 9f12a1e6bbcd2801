"""Load -> build -> solve -> write. No maths here; no printing either (a reporter does it)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import numpy as np
import yaml

from kneesim.config.scenario import Scenario, load_scenario, resolve_parameter_file
from kneesim.errors import NUMERICAL_FAILURES, KneesimUserError
from kneesim.exercises.drawer import drawer_settings_from_block, run_drawer
from kneesim.exercises.knee_extension import (
    extension_settings_from_block,
    knee_extension_model,
    run_knee_extension,
    solve_extension_equilibrium,
)
from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, run_nervous_leg
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, build_knee_model, resolve_strengths
from kneesim.output.drawer_results import DRAWER_GROUP, write_drawer
from kneesim.output.extension_results import EXTENSION_GROUP, write_knee_extension
from kneesim.output.hdf5 import atomic_h5
from kneesim.output.provenance import provenance
from kneesim.output.results import (
    write_equilibrium,
    write_frequency_response,
    write_header,
    write_nervous_leg_case,
)  # fmt: skip
from kneesim.parameters import load_parameter_set


class Reporter(Protocol):
    def case_started(self, index: int, total: int, label: str, t_end_s: float) -> None: ...
    def progress(self, t_s: float, t_end_s: float) -> None: ...
    def case_finished(self, index: int, summary: dict) -> None: ...
    def message(self, text: str) -> None: ...


class SilentReporter:
    def case_started(self, index, total, label, t_end_s): ...
    def progress(self, t_s, t_end_s): ...
    def case_finished(self, index, summary): ...
    def message(self, text): ...


@dataclass
class RunSummary:
    output: Path
    cases: list[dict] = field(default_factory=list)
    equilibrium: dict = field(default_factory=dict)
    failed: bool = False
    wall_time_s: float = 0.0


def build_knee(scenario: Scenario, scenario_path: Path) -> tuple[KneeModel, str]:
    """Knee model from the scenario's parameter file and overrides; also its YAML."""
    param_file = resolve_parameter_file(scenario, scenario_path)
    params, profiles, _ = load_parameter_set(
        param_file, scenario.parameters.overrides, source=str(scenario_path)
    )
    knee = build_knee_model(params, profiles)
    return knee, yaml.safe_dump(params.model_dump(mode="json"), sort_keys=False)


def solver_options(scenario: Scenario, ligament_model: str | None = None) -> SolverOptions:
    """Integrator settings for a ligament model (defaults to the scenario's)."""
    s = scenario.solver
    method, rtol, atol = s.resolved(ligament_model or scenario.ligament_model)
    return SolverOptions(rtol=rtol, atol=atol, max_step_s=s.max_step_s,
                         max_steps=s.max_steps, method=method)  # fmt: skip


def case_settings(scenario: Scenario, index: int) -> NervousLegSettings:
    st, ex = scenario.steady_state, scenario.excitation
    return NervousLegSettings(
        frequency_hz=ex.frequencies_hz[index], amplitude_m=ex.amplitude_m(index),
        ramp_periods=ex.ramp_periods, samples_per_period=st.samples_per_period,
        steady_rtol=st.rtol, steady_consecutive=st.consecutive_periods,
        min_periods=st.min_periods, max_duration_s=st.max_duration_s,
    )  # fmt: skip


def run_scenario(
    scenario_path: Path, output: Path | None = None, reporter: Reporter | None = None
) -> RunSummary:
    """Run a scenario file and write its HDF5 result; returns a summary."""
    start = time.perf_counter()
    reporter = reporter or SilentReporter()
    scenario_path = Path(scenario_path)
    scenario, _ = load_scenario(scenario_path)
    knee, parameters_yaml = build_knee(scenario, scenario_path)
    out = Path(output) if output is not None else Path(scenario.output.path)
    strengths = resolve_strengths(dict(scenario.deficiencies), str(scenario_path))
    options = solver_options(scenario)
    summary = RunSummary(output=out)
    header = {
        "exercise": scenario.exercise,
        "scenario_yaml": yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False),
        "parameters_yaml": parameters_yaml,
        "provenance": provenance(),
        "solver": {"integrator": options.method, "rtol": options.rtol,
                   "atol": options.atol, "max_step_s": options.max_step_s},
    }  # fmt: skip
    if scenario.exercise == "drawer":
        return _run_drawer(scenario, knee, strengths, header, summary, reporter, start)
    if scenario.exercise == "knee_extension":
        return _run_knee_extension(scenario, scenario_path, knee, strengths, header, summary,
                                   reporter, start)  # fmt: skip
    try:
        eq = solve_seated_equilibrium(knee, strengths, np.radians(scenario.knee.flexion_deg))
    except NUMERICAL_FAILURES as exc:
        return _record_failure(summary, header, "equilibrium", exc, reporter)
    summary.equilibrium = {
        "status": "ok", "ankle_reaction_y_n": float(eq.ankle_reaction_n[1]),
        "hip_reaction_y_n": float(eq.hip_reaction_n[1]),
        "contact_force_n": float(np.hypot(*eq.contact_force_n)),
    }  # fmt: skip
    with atomic_h5(out) as f:
        write_header(f, **header)
        write_equilibrium(f.create_group("equilibrium"), eq)
        f.attrs["status"] = "running" if scenario.exercise == "nervous_leg" else "ok"
    if scenario.exercise == "static_equilibrium":
        summary.wall_time_s = time.perf_counter() - start
        return summary
    n = len(scenario.excitation.frequencies_hz)
    for i in range(n):
        settings = case_settings(scenario, i)
        label = f"{settings.frequency_hz:g} Hz"
        reporter.case_started(i, n, label, settings.max_duration_s)
        model = nervous_leg_model(knee, strengths, scenario.ligament_model == "viscoelastic",
                                  eq, settings)  # fmt: skip
        result = run_nervous_leg(model, eq, settings, options, reporter.progress)
        row = {
            "case": f"case_{i:03d}", "frequency_hz": settings.frequency_hz,
            "amplitude_m": settings.amplitude_m, "status": result.status,
            "message": result.message, "steady_state_reached": result.steady_state_reached,
            "relative_amplitude": result.relative_amplitude,
            "harmonic_relative_amplitude": result.harmonic_relative_amplitude,
            "harmonic_phase_rad": result.harmonic_phase_rad,
            "t_reached_s": result.t_reached_s, "wall_time_s": result.stats["wall_time_s"],
        }  # fmt: skip
        summary.cases.append(row)
        summary.failed |= result.status != "ok"
        with atomic_h5(out, mode="a") as f:
            write_nervous_leg_case(f.create_group(f"cases/{row['case']}"), result,
                                   scenario.output.save_histories)  # fmt: skip
            if "frequency_response" in f:
                del f["frequency_response"]
            write_frequency_response(f.create_group("frequency_response"), summary.cases)
            f.attrs["status"] = "running" if i + 1 < n else ("failed" if summary.failed else "ok")
        reporter.case_finished(i, row)
    summary.wall_time_s = time.perf_counter() - start
    return summary


def _record_failure(summary: RunSummary, header: dict, what: str, exc: Exception,
                    reporter) -> RunSummary:  # fmt: skip
    """Write a result file that says what failed and why; mark the run failed."""
    with atomic_h5(summary.output) as f:
        write_header(f, **header)
        f.attrs["status"] = "failed"
        f.attrs["message"] = f"{what} failed: {exc}"
    summary.failed = True
    if what == "equilibrium":
        summary.equilibrium = {"status": "failed", "message": str(exc)}
    reporter.message(f"{what} failed: {exc}")
    return summary


def _run_drawer(scenario, knee, strengths, header, summary, reporter, start) -> RunSummary:
    """The quasi-static drawer test (thesis 4.6.4): one HDF5 group, no time integration."""
    settings = drawer_settings_from_block(scenario.drawer)
    header["solver"] = {"equilibrium": "least_squares lm, continuation"
                        if settings.mode == "relaxed" else "none (held)"}  # fmt: skip
    try:
        result = run_drawer(knee, strengths, settings)
    except NUMERICAL_FAILURES as exc:
        return _record_failure(summary, header, "drawer", exc, reporter)
    with atomic_h5(summary.output) as f:
        write_header(f, **header)
        write_drawer(f.create_group(DRAWER_GROUP), result)
        f.attrs["status"] = "ok"
    reporter.message(f"drawer: {len(result.displacement_m)} displacements, {settings.mode} mode")
    summary.wall_time_s = time.perf_counter() - start
    return summary


def _run_knee_extension(scenario, scenario_path, knee, strengths, header, summary, reporter,
                        start) -> RunSummary:  # fmt: skip
    """Knee extension (thesis chapter VI): equilibrium, then the run to full extension."""
    block = scenario.knee_extension
    settings = extension_settings_from_block(block, scenario_path)
    if not knee.has_patella or knee.quadriceps is None:
        raise KneesimUserError("knee_extension needs a parameter set with patella, "
                               "patellar_tendon and quadriceps sections",
                               source=str(scenario_path), key="parameters.file")  # fmt: skip
    options = solver_options(scenario)
    try:
        eq = solve_extension_equilibrium(knee, strengths, settings)
        model = knee_extension_model(knee, strengths, scenario.ligament_model == "viscoelastic",
                                     eq, settings)  # fmt: skip
        result = run_knee_extension(model, eq, settings, options)
    except NUMERICAL_FAILURES as exc:
        return _record_failure(summary, header, "knee extension", exc, reporter)
    span = block.smoothing_span if block.smoothing else None
    with atomic_h5(summary.output) as f:
        write_header(f, **header)
        write_knee_extension(f.create_group(EXTENSION_GROUP), result, span)
        f.attrs["status"] = result.status
    row = {"case": "knee_extension", "status": result.status, "message": result.message,
           "reached_full_extension": result.reached_full_extension,
           "t_reached_s": float(result.time_s[-1]),
           "wall_time_s": result.stats["wall_time_s"]}  # fmt: skip
    summary.cases.append(row)
    summary.failed |= result.status != "ok"
    reporter.message(f"knee extension: {result.status}, "
                     f"{'full extension' if result.reached_full_extension else 'stopped'} at "
                     f"t = {row['t_reached_s']:.4g} s ({row['wall_time_s']:.2f} s wall)"
                     + (f" - {result.message}" if result.message else ""))  # fmt: skip
    summary.wall_time_s = time.perf_counter() - start
    return summary
