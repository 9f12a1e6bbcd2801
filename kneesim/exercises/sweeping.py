"""How an exercise plugs into the sweep engine (:mod:`kneesim.study.engine`).

The engine is the same for every exercise: it resolves the grid (swept parameter points x
ligament conditions x ligament models x the points of the exercise's axis), hashes every
case, reuses the finished cases of an earlier file by hash (``--resume``), fans the cases
out to the executor, writes the finished cases (atomically, within a second) and prints a
summary table.
What differs between exercises is supplied by the exercise's ``sweep`` attribute, a
:class:`SweepPlugin`:

* the ligament models it has (:attr:`SweepPlugin.models`);
* its axis: the settings of the cases of one condition and model, one per point (the
  nervous leg: one per excitation frequency; a case-by-case exercise: one,
  :meth:`SweepPlugin.axis`), and the inputs they share that enter a condition's hash;
* an optional prerequisite stage per condition (:class:`ConditionStage`, the nervous leg's
  seated equilibrium and linearised modes), whose result the condition's cases are handed;
* how one case runs in a worker (:meth:`SweepPlugin.solve_case`);
* the sweep file (:meth:`SweepPlugin.sweep_file`, a :class:`SweepFile`): its layout, its
  run table (declared columns, :mod:`kneesim.output.sweep_tables`) and the analysis and
  summary table written when the sweep ends.

:class:`CaseByCaseSweep` is the plug-in of an exercise run once per case
(``Exercise.solve``) with a :class:`~kneesim.output.case_sweep_results.CaseSweepLayout`;
the nervous leg's is :class:`kneesim.exercises.nervous_leg_sweep.FrequencyResponseSweep`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel
from kneesim.output.case_sweep_results import (
    CaseSweepFile,
    CaseSweepLayout,
    case_run_table,
    is_case_sweep,
)
from kneesim.output.sweep_tables import PreviousSweep, SweepCases, SweepFindings


@dataclass(frozen=True)
class AxisPoint:
    """One point of an exercise's sweep axis: the settings of its cases (a frozen,
    picklable object: it goes to workers and into case hashes) and how a case label
    names the point (``"30 Hz"``; ``""`` for an exercise with one point)."""

    settings: Any
    label: str = ""


@dataclass(frozen=True)
class CaseOutcome:
    """What one case gave: its status (``ok`` | ``failed``), message and result (what the
    sweep file stores; None if there is none)."""

    status: str
    message: str
    result: Any


class SweepFile(Protocol):
    """The sweep file of one grid at one path, as the engine writes it: created with the
    cases reused from an earlier file (``(case index, row in previous)``), then finished
    cases (``ExerciseRecord``\\ s) as they arrive, then the end (analysis, final status),
    which gives the summary table and any resonance peaks found."""

    def create(self, header: dict, previous: PreviousSweep | None,
               reused: list[tuple[int, int]]) -> None: ...  # fmt: skip

    def write_cases(self, records: list) -> None: ...

    def finish(self, status: str, wall_time_s: float) -> SweepFindings: ...


class ConditionStage(ABC):
    """A prerequisite computed once per ligament condition (and parameter point) before its
    cases run; each case is handed the stage's result. A condition whose stage fails
    records all its cases failed with the stage's message."""

    @abstractmethod
    def settings(self, scenario, models: tuple[str, ...], sweep) -> Any:
        """The stage's settings at a parameter point (``scenario``: the point's base
        scenario; ``sweep``: its sweep scenario); picklable."""

    @abstractmethod
    def run(self, exercise, knee: KneeModel, strengths: np.ndarray,
            settings: Any) -> CaseOutcome:  # fmt: skip
        """Run the stage of ``exercise`` in a worker; a failure is an outcome with status
        ``failed``."""

    @abstractmethod
    def write(self, file: SweepFile, condition_index: int, record) -> None:
        """Store a finished stage (a ``StageRecord``) in the sweep file."""


class SweepPlugin(ABC):
    """What an exercise supplies to the sweep engine (module docstring)."""

    #: Ligament models a sweep runs (None: any of ``sweep.models``); an exercise with one
    #: ligament law (the quasi-static ones: elastic) names it and the others are left out.
    models: tuple[str, ...] | None = None
    #: The prerequisite per condition (None: the cases run on their own).
    stage: ConditionStage | None = None
    #: The file's ``format`` attribute.
    format: str
    #: The case-by-case layout ``kneesim plot`` and ``compare`` read (None: another file).
    case_layout: CaseSweepLayout | None = None

    def axis(self, exercise, scenario, source: str) -> tuple[AxisPoint, ...]:
        """The points of the axis at a parameter point (``scenario``: its base scenario);
        default one point, the exercise's settings."""
        return (AxisPoint(exercise.settings(scenario, source)),)

    def condition_inputs(self, scenario) -> dict[str, Any]:
        """Inputs of a condition's hash besides the knee, the strengths and the swept
        values (default none)."""
        return {}

    def axis_shape(self, axis: tuple[AxisPoint, ...]) -> str:
        """How ``kneesim validate`` names the axis after ``N conditions x M models``
        (default "": one point)."""
        return ""

    def solver_header(self, sweep) -> dict:
        """Solver attributes of the file besides each model's integrator (default none)."""
        return {}

    def stores_histories(self, sweep) -> bool:
        """Whether a case stores its whole run (enters the case hash); default yes."""
        return True

    def solve_case(self, exercise, knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
                   settings: Any, options: SolverOptions, stage: Any,
                   histories: bool) -> CaseOutcome:  # fmt: skip
        """One case in a worker (``stage``: the condition stage's result, or None;
        ``histories``: :meth:`stores_histories`); default one
        :meth:`~kneesim.exercises.base.Exercise.solve` (which keeps the whole run)."""
        result = exercise.solve(knee, strengths, viscoelastic, settings, options)
        return CaseOutcome(exercise.status(result), getattr(result, "message", ""), result)

    def expected_steps(self, settings: Any, options: SolverOptions) -> float:
        """Least integrator steps of a case (the work estimate of the watchdog,
        :mod:`kneesim.config.limits`): ``max_duration_s`` of settings that have one over
        the largest step; 0 for a quasi-static case."""
        duration = getattr(settings, "max_duration_s", None)
        if isinstance(duration, int | float):
            return float(duration) / options.max_step_s
        return 0.0

    @abstractmethod
    def sweep_file(self, path: Path, cases: SweepCases, sweep) -> SweepFile:
        """The sweep file of the grid ``cases`` at ``path`` (``sweep``: the sweep scenario)."""

    @abstractmethod
    def is_sweep(self, path: Path) -> bool:
        """Whether ``path`` is a readable sweep file of this exercise."""

    @abstractmethod
    def previous(self, path: Path) -> PreviousSweep | None:
        """The earlier sweep file at ``path`` for ``--resume`` (None if there is none; a
        user error if it is not a sweep file of this exercise)."""


class CaseByCaseSweep(SweepPlugin):
    """The plug-in of an exercise swept case by case: one ``solve`` per condition and
    model, stored in the layout's file (``docs/adding-an-exercise.md``)."""

    def __init__(self, layout: CaseSweepLayout, models: tuple[str, ...] | None = None):
        self.case_layout, self.models, self.format = layout, models, layout.format

    def sweep_file(self, path: Path, cases: SweepCases, sweep) -> CaseSweepFile:
        return CaseSweepFile(path, self.case_layout, cases)

    def is_sweep(self, path: Path) -> bool:
        return is_case_sweep(path, self.case_layout)

    def previous(self, path: Path) -> PreviousSweep | None:
        return PreviousSweep.open(path, case_run_table(self.case_layout), self.is_sweep,
                                  f"kneesim {self.case_layout.title} sweep")  # fmt: skip
