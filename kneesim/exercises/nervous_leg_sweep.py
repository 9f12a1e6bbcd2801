"""The nervous leg's sweep plug-in: conditions x models x excitation frequencies.

Each ligament condition (at each parameter point) first solves its seated equilibrium and
the linearised modes of each ligament model (:class:`SeatedModesStage`); its frequency
cases then run from that equilibrium, one per frequency of the scenario's excitation
(:class:`FrequencyResponseSweep`). The file is the ``kneesim-sweep`` layout of
:mod:`kneesim.output.sweep_results`; when the sweep ends, the resonance peaks of every
condition and model and the modes table are written beside the grid
(:class:`FrequencyResponseFile`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from kneesim.analysis.modes import LINEARISATIONS, ModalAnalysis
from kneesim.analysis.resonance import METHOD as RESONANCE_METHOD
from kneesim.analysis.resonance import find_resonances
from kneesim.config.limits import nervous_leg_periods
from kneesim.errors import stopped_by_watchdog
from kneesim.exercises.seated import SeatedEquilibrium, solve_seated_equilibrium
from kneesim.exercises.sweeping import AxisPoint, CaseOutcome, ConditionStage, SweepPlugin
from kneesim.model.assemble import BODY_ORDER
from kneesim.model.kernel import (
    CON_AREA,
    CON_FX,
    CON_FY,
    FIB_ALPHA,
    FIB_CLIPPED,
    FIB_FORCE,
    FIB_STRAIN_RATE,
)
from kneesim.output.case_sweep_results import SummaryTable
from kneesim.output.sweep_parameters import point_labels
from kneesim.output.sweep_results import (
    RUN_TABLE,
    SWEEP_FORMAT,
    CaseRecord,
    SweepLayout,
    create_sweep_file,
    finish_sweep_file,
    is_sweep_result,
    write_analysis,
    write_cases,
    write_condition,
)
from kneesim.output.sweep_tables import PreviousSweep, SweepCases, SweepFindings

if TYPE_CHECKING:  # the exercise module declares this plug-in and hands itself to it
    from kneesim.exercises.nervous_leg import NervousLegResult

STATUS_OK, STATUS_FAILED = "ok", "failed"


@dataclass(frozen=True)
class SeatedStageSettings:
    """A condition's stage: the seated knee flexion [rad], the ligament models whose
    modes are computed, and whether to compute them."""

    flexion_rad: float
    models: tuple[str, ...]
    modes: bool


@dataclass
class SeatedStageResult:
    """A condition's seated equilibrium and its modes by ``"model/linearisation"``."""

    equilibrium: SeatedEquilibrium
    modes: dict[str, ModalAnalysis] = field(default_factory=dict)


class SeatedModesStage(ConditionStage):
    """Seated equilibrium of a condition, then its linearised modes per ligament model."""

    def settings(self, scenario, models: tuple[str, ...], sweep) -> SeatedStageSettings:
        return SeatedStageSettings(float(np.radians(scenario.knee.flexion_deg)), models,
                                   sweep.sweep.analysis.modes)  # fmt: skip

    def run(self, exercise, knee, strengths: np.ndarray,
            settings: SeatedStageSettings) -> CaseOutcome:  # fmt: skip
        try:
            eq = solve_seated_equilibrium(knee, strengths, settings.flexion_rad)
        except Exception as exc:  # noqa: BLE001 - isolation: recorded, the sweep goes on
            if stopped_by_watchdog(exc):  # numba's SystemError around the time limit
                raise
            return CaseOutcome(STATUS_FAILED, f"no seated equilibrium: {exc}", None)
        result = SeatedStageResult(eq)
        message = ""
        if settings.modes:
            try:
                for model in settings.models:
                    visco = model == "viscoelastic"
                    for lin in LINEARISATIONS if visco else ("flat",):
                        analysis = exercise.modes(knee, strengths, visco, eq, lin)
                        result.modes[f"{model}/{analysis.linearisation}"] = analysis
            except Exception as exc:  # noqa: BLE001 - modes are analysis; the cases still run
                if stopped_by_watchdog(exc):
                    raise
                message = f"modes not computed: {type(exc).__name__}: {exc}"
        return CaseOutcome(STATUS_OK, message, result)

    def write(self, file: FrequencyResponseFile, condition_index: int, record) -> None:
        file.write_condition(condition_index, record)


class FrequencyResponseSweep(SweepPlugin):
    """The nervous leg's plug-in (module docstring)."""

    format = SWEEP_FORMAT
    stage = SeatedModesStage()

    def axis(self, exercise, scenario, source: str) -> tuple[AxisPoint, ...]:
        return tuple(AxisPoint(s, f"{s.frequency_hz:g} Hz")
                     for s in exercise.settings(scenario, source))  # fmt: skip

    def axis_shape(self, axis: tuple[AxisPoint, ...]) -> str:
        return f" x {len(axis)} frequencies"

    def solver_header(self, sweep) -> dict:
        """The largest step, shared by the models [s]."""
        return {"max_step_s": sweep.base_scenario().solver.max_step_s}

    def condition_inputs(self, scenario) -> dict:
        """The seated flexion: each condition solves its equilibrium there."""
        return {"flexion_rad": float(np.radians(scenario.knee.flexion_deg))}

    def stores_histories(self, sweep) -> bool:
        return sweep.output.save_histories

    def solve_case(self, exercise, knee, strengths, viscoelastic, settings, options,
                   stage: SeatedStageResult, histories: bool) -> CaseOutcome:  # fmt: skip
        result = exercise.frequency_case(knee, strengths, viscoelastic, stage.equilibrium,
                                         settings, options)  # fmt: skip
        summary = case_summary(result, viscoelastic, histories)
        return CaseOutcome(summary.status, summary.message, summary)

    def expected_steps(self, settings, options) -> float:
        """A case runs at most its periods' worth of time."""
        periods = nervous_leg_periods(settings.frequency_hz, settings.ramp_periods,
                                      settings.max_duration_s)  # fmt: skip
        return periods / settings.frequency_hz / options.max_step_s

    def sweep_file(self, path: Path, cases: SweepCases, sweep) -> FrequencyResponseFile:
        return FrequencyResponseFile(path, cases, sweep.sweep.analysis)

    def is_sweep(self, path: Path) -> bool:
        return is_sweep_result(path)

    def previous(self, path: Path) -> PreviousSweep | None:
        return PreviousSweep.open(path, RUN_TABLE, is_sweep_result, "kneesim sweep")


def case_summary(r: NervousLegResult, viscoelastic: bool, histories: bool) -> CaseRecord:
    """Summaries of a run: steady response, peaks over the whole run, solver statistics;
    with ``histories`` the time histories."""
    s = r.settings
    contact = np.hypot(r.contact[:, 0, CON_FX], r.contact[:, 0, CON_FY])
    return CaseRecord(
        hash="", status=r.status, message=r.message, frequency_hz=s.frequency_hz,
        amplitude_m=s.amplitude_m, viscoelastic=viscoelastic,
        steady_state_reached=bool(r.steady_state_reached),
        relative_amplitude=float(r.relative_amplitude),
        harmonic_relative_amplitude=float(r.harmonic_relative_amplitude),
        harmonic_phase_rad=float(r.harmonic_phase_rad), t_reached_s=float(r.t_reached_s),
        n_rhs=int(r.stats["n_rhs"]), n_accepted=int(r.stats["n_accepted"]),
        n_rejected=int(r.stats["n_rejected"]),
        peak_contact_force_n=float(np.max(contact)) if len(contact) else float("nan"),
        alpha_clipped_fraction=float(np.mean(r.fibre[:, :, FIB_CLIPPED])) if len(r.fibre)
        else float("nan"),
        peak_fibre_force_n=r.fibre[:, :, FIB_FORCE].max(axis=0),
        period_amplitudes_m=np.asarray(r.period_amplitudes_m, dtype=float),
        histories=case_histories(r) if histories else None,
    )  # fmt: skip


def case_histories(r: NervousLegResult) -> dict[str, np.ndarray]:
    """The time histories stored with ``--save-histories`` (keys as
    :data:`kneesim.output.sweep_results.HISTORY_KEYS`, written by its ``HISTORY_LAYOUT``)."""
    nq = r.model.layout.nq
    femur, tibia = BODY_ORDER.index("femur"), BODY_ORDER.index("tibia")
    return {
        "time": r.time_s, "generalized_coordinates": r.states[:, :nq],
        "generalized_velocities": r.states[:, nq:],
        "pose/femur": r.pose[:, femur], "pose/tibia": r.pose[:, tibia],
        "ankle/position": r.ankle_m, "ankle/reaction": r.reaction[:, tibia],
        "hip/reaction": r.reaction[:, femur], "fibres/force": r.fibre[:, :, FIB_FORCE],
        "fibres/strain_rate": r.fibre[:, :, FIB_STRAIN_RATE],
        "fibres/alpha": r.fibre[:, :, FIB_ALPHA],
        "contact/tibiofemoral/force": r.contact[:, 0, [CON_FX, CON_FY]],
        "contact/tibiofemoral/area": r.contact[:, 0, CON_AREA],
    }  # fmt: skip


class FrequencyResponseFile:
    """The ``kneesim-sweep`` file of one grid (:mod:`kneesim.output.sweep_results`), with
    the analysis written when the sweep ends: resonance peaks per condition and model
    (``min_prominence`` of ``sweep.analysis``) and the linearised modes of every condition
    whose stage finished."""

    def __init__(self, path: Path, cases: SweepCases, analysis):
        self.path, self.cases, self.analysis = Path(path), cases, analysis
        self.layout = sweep_layout(cases)
        self.modes: dict[tuple[int, int, str], list] = {}

    def create(self, header: dict, previous: PreviousSweep | None,
               reused: list[tuple[int, int]]) -> None:  # fmt: skip
        create_sweep_file(self.path, self.layout, header, list(self.cases.conditions),
                          previous, reused)  # fmt: skip

    def write_condition(self, index: int, record) -> None:
        """A condition's status, equilibrium and modes (its stage record)."""
        stage = record.result
        write_condition(self.path, index, record.status, record.message, record.wall_time_s,
                        None if stage is None else stage.equilibrium)  # fmt: skip
        for key, analysis in ({} if stage is None else stage.modes).items():
            model, lin = key.split("/")
            if model in self.layout.models:
                self.modes[(index, self.layout.models.index(model), lin)] = list(analysis.modes)

    def write_cases(self, records: list) -> None:
        """Store finished cases (``ExerciseRecord``\\ s; a case without a result keeps the
        pending values of its grid point)."""
        write_cases(self.path, self.layout, [self._summary(r) for r in records])

    def _summary(self, record) -> CaseRecord:
        i = record.index
        summary = record.result
        if summary is None:
            c, m, k = (int(x) for x in self.layout.case_grid_index[i])
            settings = self.cases.axis[int(self.cases.point[i])][k]
            summary = CaseRecord("", record.status, record.message, settings.frequency_hz,
                                 settings.amplitude_m, self.layout.models[m] == "viscoelastic")
        summary.hash, summary.index = self.cases.hashes[i], i
        summary.status, summary.message = record.status, record.message
        summary.wall_time_s, summary.worker = record.wall_time_s, record.worker
        return summary

    def finish(self, status: str, wall_time_s: float) -> SweepFindings:
        """Resonance peaks of what finished and the modes; the final status; the table."""
        peaks = self._peaks()
        primary = self.analysis.linearisation
        write_analysis(self.path, self.layout, peaks, self.modes, primary, RESONANCE_METHOD)
        finish_sweep_file(self.path, status, wall_time_s)
        return SweepFindings(resonance_table(self.layout, peaks, self.modes, primary),
                             tuple(peaks))  # fmt: skip

    def _peaks(self) -> list[dict]:
        import h5py

        with h5py.File(self.path, "r") as f:
            ratio = f["relative_amplitude"][...].reshape(-1, *self.layout.shape[1:])
        layout, n = self.layout, len(self.layout.conditions)
        peaks = []
        for c in range(ratio.shape[0]):
            for m, model in enumerate(layout.models):
                for p in find_resonances(layout.frequencies_hz, ratio[c, m],
                                         self.analysis.min_prominence):  # fmt: skip
                    peaks.append({"condition": layout.conditions[c % n], "model": model,
                                  "condition_index": c, "point": c // n, "model_index": m,
                                  "frequency_hz": p.frequency_hz, "height": p.height,
                                  "grid_frequency_hz": p.grid_frequency_hz,
                                  "grid_height": p.grid_height, "prominence": p.prominence,
                                  "at_edge": p.at_edge})  # fmt: skip
        return peaks


def sweep_layout(cases: SweepCases) -> SweepLayout:
    """The file layout of a nervous-leg grid."""
    first = cases.axis[0]
    amplitudes = np.array([[s.amplitude_m for s in axis] for axis in cases.axis], dtype=float)
    return SweepLayout(
        conditions=cases.labels, models=cases.models,
        frequencies_hz=tuple(s.frequency_hz for s in first),
        amplitudes_m=tuple(s.amplitude_m for s in first), strengths=cases.strengths,
        case_ids=cases.case_ids, case_hashes=cases.hashes,
        case_grid_index=np.stack([cases.condition_index, cases.model_index, cases.axis_index],
                                 axis=1).astype(np.int64).reshape(-1, 3),
        parameters=cases.parameters,
        case_point=np.asarray(cases.point, dtype=np.int64) if cases.parameters else None,
        point_amplitudes_m=amplitudes if cases.parameters else None,
    )  # fmt: skip


def _format_modes(modes: list, limit: int = 2) -> str:
    oscillatory = [m for m in modes if m.oscillatory]
    if not modes:
        return "-"
    if not oscillatory:
        return "overdamped"
    return ", ".join(f"{m.natural_frequency_hz:.1f} ({round(m.damping_ratio, 2) + 0.0:.2f})"
                     for m in oscillatory[:limit])  # fmt: skip


def _format_peaks(peaks: list[dict]) -> str:
    """Interior peaks as ``f (height)``; an edge maximum says where the curve still rises."""
    parts = [f"edge max at {p['frequency_hz']:g} ({p['height']:.4f})" if p["at_edge"]
             else f"{p['frequency_hz']:.1f} ({p['height']:.4f})" for p in peaks]  # fmt: skip
    return ", ".join(parts) or "none"


def resonance_table(layout: SweepLayout, peaks: list[dict], modes: dict,
                    primary: str) -> SummaryTable:  # fmt: skip
    """Peaks beside the linearised modes per condition and model (and parameter point)."""
    points = point_labels(layout.parameters)
    swept = bool(layout.parameters)
    n = len(layout.conditions)
    rows = []
    for c in range(n * len(points)):
        for m, model in enumerate(layout.models):
            text = _format_peaks([p for p in peaks if p["condition_index"] == c
                                  and p["model_index"] == m])  # fmt: skip
            lin = primary if model == "viscoelastic" else "exact"
            extra = ""
            if model == "viscoelastic" and lin != "flat":
                extra = f"; flat: {_format_modes(modes.get((c, m, 'flat'), []))}"
            rows.append((*((points[c // n],) if swept else ()), layout.conditions[c % n], model,
                         text, _format_modes(modes.get((c, m, lin), [])) + extra,
                         lin if model == "viscoelastic" else "-"))  # fmt: skip
    columns = ("parameters",) * swept + ("condition", "model", "swept peak: f [Hz] (height)",
                                         "modes: f_n [Hz] (zeta)", "visco. linearisation")
    return SummaryTable("resonances (peaks refined by quadratic interpolation) and "
                        "linearised modes", columns, tuple(rows))  # fmt: skip
