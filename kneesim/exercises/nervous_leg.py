"""The "nervous leg" test (Granados 2015, chapter V).

Seated, knee at 90 degrees: the femur is pinned at the hip and free to rotate; the tibia is
pinned at the ankle, whose horizontal position is held and whose vertical position is driven,
``y_a(t) = y_a0 + A e(t) sin(2 pi f t)`` (``e`` a short C2 ramp from the equilibrium at rest).
The response is the femur centre-of-mass vertical motion; its steady-state amplitude over the
ankle amplitude is the relative amplitude (thesis section 5.5). Default amplitudes follow
thesis Table 6, ``A(f) = 0.625 m Hz^2 / f^2`` (constant acceleration amplitude 24.7 m/s^2).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import h5py
import numpy as np

from kneesim.analysis.modes import Linearisation, ModalAnalysis, modal_analysis
from kneesim.analysis.steady_state import SteadyStateTracker, first_harmonic, half_peak_to_peak
from kneesim.config.scenario import Excitation, ScenarioBase, SteadyState
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import Exercise, ScenarioBlock, SingleRun
from kneesim.exercises.nervous_leg_sweep import FrequencyResponseSweep
from kneesim.exercises.seated import SeatedEquilibrium, seated_start
from kneesim.model.assemble import AssembledModel, Pinned, assemble, initial_state
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import contact_undamped, excitation_displacement
from kneesim.model.knee import KneeModel
from kneesim.model.record import record_details, record_poses
from kneesim.output.plots import (
    MM_PER_M,
    plot_frequency_response,
    plot_time_response,
    response_curve,
    steadiness,
    study_title,
)
from kneesim.output.results import write_frequency_response, write_nervous_leg_case

#: Table 6 of the thesis: A f^2 is constant, 0.025 m x (5 Hz)^2 = 0.625 m Hz^2.
TABLE6_AMPLITUDE_CONSTANT_M_HZ2 = 0.625


#: Excitation frequency given to the undriven model of the modes [Hz]; irrelevant at zero
#: amplitude.
UNDRIVEN_FREQUENCY_HZ = 1.0

#: Periods after the ramp over which an undamped case (elastic ligaments, undamped contact)
#: is measured [-]. Without damping the free oscillation started by the ramp never decays,
#: so the period amplitudes beat and no steady state exists; such a case is run for this
#: fixed window, as a fixed-duration simulation would be, its relative amplitude taken from
#: the window's last period, and it is flagged not steady. Ten periods cover several beats
#: of the free response at the 5-40 Hz excitation; the choice is kneesim's (the thesis does
#: not state its simulated duration).
UNDAMPED_WINDOW_PERIODS = 10
#: Rounding allowance when counting the whole periods in ``max_duration_s`` [periods]: a
#: duration of exactly k periods in decimal (0.3 s at 20 Hz) is k periods, although the
#: floating-point quotient may fall just below k (0.3 / 0.05 = 5.999999999999999).
WHOLE_PERIOD_SLACK = 1e-9


def table6_amplitude_m(frequency_hz: float) -> float:
    """Ankle amplitude of thesis Table 6, ``A = 0.625 / f^2`` [m]."""
    return TABLE6_AMPLITUDE_CONSTANT_M_HZ2 / frequency_hz**2


@dataclass(frozen=True)
class NervousLegSettings:
    """How one nervous-leg case is excited and when it stops."""

    frequency_hz: float
    amplitude_m: float
    ramp_periods: float = 2.0
    samples_per_period: int = 100
    steady_rtol: float = 1e-4
    steady_consecutive: int = 3
    min_periods: int = 6
    max_duration_s: float = 4.0
    undamped_window_periods: int = UNDAMPED_WINDOW_PERIODS


@dataclass
class NervousLegResult:
    """Time histories and the steady-state response of one case."""

    settings: NervousLegSettings
    model: AssembledModel
    time_s: np.ndarray
    states: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    fibre: np.ndarray
    contact: np.ndarray
    reaction: np.ndarray
    ankle_m: np.ndarray
    period_amplitudes_m: np.ndarray
    steady_state_reached: bool
    relative_amplitude: float
    harmonic_relative_amplitude: float
    harmonic_phase_rad: float
    status: str  # "ok" or "failed"
    message: str
    t_reached_s: float
    stats: dict[str, float] = field(default_factory=dict)


def nervous_leg_model(
    knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
    equilibrium: SeatedEquilibrium, settings: NervousLegSettings,
) -> AssembledModel:  # fmt: skip
    """Femur pinned at the hip; tibia pinned at the vertically driven ankle."""
    omega = 2 * np.pi * settings.frequency_hz
    mounts = {
        "femur": Pinned(tuple(knee.bodies["femur"].landmarks_m["hip"]), tuple(equilibrium.hip_m)),
        "tibia": Pinned(
            tuple(knee.bodies["tibia"].landmarks_m["ankle"]), tuple(equilibrium.ankle_m),
            amplitude_m=(0.0, settings.amplitude_m), omega_rad_per_s=omega,
            ramp_s=settings.ramp_periods / settings.frequency_hz,
        ),
    }  # fmt: skip
    return assemble(knee, mounts, strengths, viscoelastic)


def run_nervous_leg(
    model: AssembledModel,
    equilibrium: SeatedEquilibrium,
    settings: NervousLegSettings,
    options: SolverOptions,
    progress: Callable[[float, float], None] | None = None,
) -> NervousLegResult:
    """Integrate period by period until the steady state or ``max_duration_s``.

    An undamped model (:func:`is_undamped`) stops after the ramp and
    ``settings.undamped_window_periods`` more periods (:data:`UNDAMPED_WINDOW_PERIODS`), or
    after ``min_periods`` if more, unless it has settled before; it is flagged not steady.
    """
    start = time.perf_counter()
    period = 1.0 / settings.frequency_hz
    n = settings.samples_per_period
    y = initial_state(model, {"femur": equilibrium.femur_pose, "tibia": equilibrium.tibia_pose})
    scratch = model.scratch()
    femur = model.body_names.index("femur")
    tracker = SteadyStateTracker.start(settings.steady_rtol, settings.steady_consecutive)
    undamped = is_undamped(model)
    ramp_periods, max_periods = _period_budget(settings, undamped)
    times, states = [np.zeros(1)], [y[None, :]]
    stats = {"n_rhs": 0, "n_accepted": 0, "n_rejected": 0}
    status, message, t = "ok", "", 0.0
    for p in range(max_periods):
        t_eval = (p + np.arange(1, n + 1) / n) * period
        steps_left = options.max_steps - stats["n_accepted"] - stats["n_rejected"]
        seg = integrate(model.data, scratch, t, y, t_eval, replace(options, max_steps=steps_left))
        for key in stats:
            stats[key] += getattr(seg, key)
        times.append(t_eval[: seg.n_filled])
        states.append(seg.samples[: seg.n_filled])
        t, y = seg.t_reached, seg.y_reached
        if progress is not None:
            progress(t, max_periods * period)
        if not seg.ok:
            status, message = "failed", f"integrator stopped at t = {t:.6g} s: {seg.message}"
            break
        if p >= ramp_periods:
            femur_y = record_poses(model.data, scratch, t_eval, seg.samples)[:, femur, 1]
            if tracker.add(half_peak_to_peak(femur_y)) and p + 1 >= settings.min_periods:
                break
    time_s = np.concatenate(times)
    states_arr = np.concatenate(states)
    pose, velocity, fibre, contact, reaction, _ = record_details(
        model.data, scratch, time_s, states_arr
    )
    rel, h_rel, phase = _measured_amplitude(pose[:, femur, 1], time_s, tracker, settings)
    if status == "ok" and not tracker.reached:
        message = _not_steady_message(settings, tracker, undamped, max_periods - ramp_periods, t)
    stats["wall_time_s"] = time.perf_counter() - start
    return NervousLegResult(
        settings=settings, model=model, time_s=time_s, states=states_arr, pose=pose,
        velocity=velocity, fibre=fibre, contact=contact, reaction=reaction,
        ankle_m=_ankle_path(model, settings, time_s),
        period_amplitudes_m=np.array(tracker.amplitudes), steady_state_reached=tracker.reached,
        relative_amplitude=rel, harmonic_relative_amplitude=h_rel, harmonic_phase_rad=phase,
        status=status, message=message, t_reached_s=t, stats=stats,
    )  # fmt: skip


def _period_budget(settings: NervousLegSettings, undamped: bool) -> tuple[int, int]:
    """Whole periods of the ramp, and the most periods to integrate: ``max_duration_s``, or
    for an undamped model the ramp and its measuring window (``min_periods`` if more)."""
    ramp_periods = int(np.ceil(settings.ramp_periods))
    whole = np.floor(settings.max_duration_s * settings.frequency_hz + WHOLE_PERIOD_SLACK)
    max_periods = max(int(whole), ramp_periods + 1)
    if undamped:
        window = max(ramp_periods + settings.undamped_window_periods, settings.min_periods)
        max_periods = min(max_periods, window)
    return ramp_periods, max_periods


def _ankle_path(model: AssembledModel, settings: NervousLegSettings,
                time_s: np.ndarray) -> np.ndarray:  # fmt: skip
    """The driven ankle's position at ``time_s`` [m], shape (n, 2)."""
    period = 1.0 / settings.frequency_hz
    omega = 2 * np.pi * settings.frequency_hz
    ankle_base = model.data.pin_base[model.body_names.index("tibia")]
    s = excitation_displacement(time_s, omega, settings.ramp_periods * period)
    return np.stack([np.full_like(s, ankle_base[0]), ankle_base[1] + settings.amplitude_m * s],
                    1)  # fmt: skip


def _measured_amplitude(femur_y: np.ndarray, time_s: np.ndarray, tracker: SteadyStateTracker,
                        settings: NervousLegSettings) -> tuple[float, float, float]:  # fmt: skip
    """Relative amplitude (half peak-to-peak of the last period over the drive amplitude),
    its first-harmonic counterpart and the harmonic's phase [rad]; NaN if not measured."""
    if len(tracker.amplitudes) == 0 or settings.amplitude_m <= 0:
        return np.nan, np.nan, np.nan
    last = slice(len(time_s) - settings.samples_per_period, len(time_s))
    omega = 2 * np.pi * settings.frequency_hz
    rel = tracker.amplitudes[-1] / settings.amplitude_m
    h_amp, h_phase = first_harmonic(time_s[last], femur_y[last] - femur_y[last].mean(), omega)
    return rel, h_amp / settings.amplitude_m, h_phase


def _not_steady_message(settings: NervousLegSettings, tracker: SteadyStateTracker,
                        undamped: bool, window_periods: int, t: float) -> str:  # fmt: skip
    """Why a case that ended without error is flagged not steady."""
    if undamped:
        return (f"undamped: no steady state; measured over the fixed window of "
                f"{window_periods} periods after the ramp (t = {t:.4g} s)")  # fmt: skip
    return (f"steady state not reached within {settings.max_duration_s} s "
            f"(last change {_last_change(tracker):.2e} > {settings.steady_rtol})")  # fmt: skip


def is_undamped(model: AssembledModel) -> bool:
    """Whether nothing in ``model`` dissipates: no viscoelastic fibre, no contact damping."""
    return contact_undamped(model.data) and not np.any(model.data.fibre_visco[:, 0] > 0.0)


def _last_change(tracker: SteadyStateTracker) -> float:
    a = tracker.amplitudes
    if len(a) < 2:
        return float("nan")
    return abs(a[-1] - a[-2]) / max(abs(a[-1]), np.finfo(float).tiny)


def nervous_leg_modes(
    knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
    equilibrium: SeatedEquilibrium, linearisation: Linearisation = "describing",
) -> ModalAnalysis:  # fmt: skip
    """Modes of the nervous-leg model of ``knee`` about its rest state.

    Parameters
    ----------
    knee : KneeModel
        The knee.
    strengths : ndarray, shape (10,)
        Fibre strength fractions [-].
    viscoelastic : bool
        Ligament model.
    equilibrium : SeatedEquilibrium
        Seated equilibrium of this knee and condition (fixes the pins).
    linearisation : {"flat", "loading", "describing"}
        How the clipped viscoelastic factor is linearised (:mod:`kneesim.analysis.modes`).
    """
    settings = NervousLegSettings(frequency_hz=UNDRIVEN_FREQUENCY_HZ, amplitude_m=0.0)
    model = nervous_leg_model(knee, strengths, viscoelastic, equilibrium, settings)
    start = initial_state(model, {"femur": equilibrium.femur_pose,
                                  "tibia": equilibrium.tibia_pose})  # fmt: skip
    return modal_analysis(model, start, linearisation)


def case_settings(scenario: ScenarioBase, index: int) -> NervousLegSettings:
    """Settings of the scenario's ``index``-th frequency."""
    st, ex = scenario.steady_state, scenario.excitation
    return NervousLegSettings(
        frequency_hz=ex.frequencies_hz[index], amplitude_m=ex.amplitude_m(index),
        ramp_periods=ex.ramp_periods, samples_per_period=st.samples_per_period,
        steady_rtol=st.rtol, steady_consecutive=st.consecutive_periods,
        min_periods=st.min_periods, max_duration_s=st.max_duration_s,
    )  # fmt: skip


def case_row(index: int, result: NervousLegResult) -> dict:
    """The summary row of one frequency of a single run."""
    s = result.settings
    return {
        "case": f"case_{index:03d}", "frequency_hz": s.frequency_hz,
        "amplitude_m": s.amplitude_m, "status": result.status,
        "message": result.message, "steady_state_reached": result.steady_state_reached,
        "relative_amplitude": result.relative_amplitude,
        "harmonic_relative_amplitude": result.harmonic_relative_amplitude,
        "harmonic_phase_rad": result.harmonic_phase_rad,
        "t_reached_s": result.t_reached_s, "wall_time_s": result.stats["wall_time_s"],
    }  # fmt: skip


class NervousLeg(Exercise):
    """The nervous-leg frequency response (thesis chapter V); one case per frequency."""

    name = "nervous_leg"
    title = "nervous leg"
    summary = ("hip pinned, ankle driven vertically; relative amplitude of the femur per "
               "frequency (thesis chapter V)")  # fmt: skip
    blocks = (
        ScenarioBlock("excitation", Excitation, "ankle drive of the nervous-leg test"),
        ScenarioBlock("steady_state", SteadyState, "when a nervous-leg case is steady"),
    )
    result_group = "cases"
    sweep = FrequencyResponseSweep()

    def settings(self, scenario: ScenarioBase, source: str) -> tuple[NervousLegSettings, ...]:
        """One settings record per frequency of the scenario."""
        return tuple(case_settings(scenario, i)
                     for i in range(len(scenario.excitation.frequencies_hz)))  # fmt: skip

    def describe(self, scenario: ScenarioBase) -> str:
        return f", {len(scenario.excitation.frequencies_hz)} frequencies"

    def frequency_case(self, knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
                       equilibrium: SeatedEquilibrium, settings: NervousLegSettings,
                       options: SolverOptions) -> NervousLegResult:  # fmt: skip
        """One frequency from the seated equilibrium (a case of the sweep plug-in)."""
        model = nervous_leg_model(knee, strengths, viscoelastic, equilibrium, settings)
        return run_nervous_leg(model, equilibrium, settings, options)

    def modes(self, knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
              equilibrium: SeatedEquilibrium, linearisation: str) -> ModalAnalysis:
        """Linearised modes at the seated equilibrium (:func:`nervous_leg_modes`)."""
        return nervous_leg_modes(knee, strengths, viscoelastic, equilibrium, linearisation)

    def write(self, group: h5py.Group, result: NervousLegResult, scenario) -> None:
        write_nervous_leg_case(group, result, scenario is None or
                               scenario.output.save_histories)  # fmt: skip

    def run(self, run: SingleRun) -> None:
        """The seated equilibrium, then each frequency in turn, written as it finishes."""
        eq = seated_start(run, "running")
        if eq is None:
            return
        n = len(run.settings)
        for i, settings in enumerate(run.settings):
            run.reporter.case_started(i, n, f"{settings.frequency_hz:g} Hz",
                                      settings.max_duration_s)  # fmt: skip
            model = nervous_leg_model(run.knee, run.strengths, run.viscoelastic, eq, settings)
            result = run_nervous_leg(model, eq, settings, run.options, run.reporter.progress)
            row = case_row(i, result)
            run.add_case(row)

            def fill(f: h5py.File, row=row, result=result) -> None:
                self.write(f.create_group(f"cases/{row['case']}"), result, run.scenario)
                if "frequency_response" in f:
                    del f["frequency_response"]
                write_frequency_response(f.create_group("frequency_response"),
                                         run.summary.cases)  # fmt: skip

            last = "failed" if run.summary.failed else "ok"
            run.append(fill, "running" if i + 1 < n else last)
            run.reporter.case_finished(i, row)

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        """Time response of every case with histories; the frequency response of several."""
        cases = sorted(f["cases"]) if "cases" in f else []
        if not cases:
            raise KneesimUserError("the file has no cases to plot", source=f.filename)
        written = []
        with_history = [c for c in cases if "time" in f["cases"][c]]
        for i, name in enumerate(with_history):
            g = f["cases"][name]
            out = base if i == 0 else base.with_name(f"{base.stem}_{name}{base.suffix}")
            title = (f"nervous leg: {study_title(f)}\n{g.attrs['frequency_hz']:g} Hz, ankle "
                     f"amplitude {g.attrs['amplitude_m'] * MM_PER_M:.3g} mm, "
                     f"{steadiness(bool(g.attrs['steady_state_reached']))}")  # fmt: skip
            written.append(plot_time_response(g, title, out))
        if "frequency_response" in f and len(cases) > 1:
            fr = f["frequency_response"]
            steady = fr["steady_state_reached"][:].astype(bool)
            curve = [response_curve("this run", fr["frequency"][:], fr["relative_amplitude"][:],
                                    "C0", steady=steady)]  # fmt: skip
            title = (f"nervous leg: {study_title(f)}; {int(steady.sum())} of {len(steady)} "
                     "frequencies steady")  # fmt: skip
            out = base.with_name(f"{base.stem}_frequency_response{base.suffix}")
            written.append(plot_frequency_response(curve, title, out))
        return written
