"""The exercise protocol: what every exercise module provides, and the run it is handed.

An exercise (dm_control's "task", PyBaMM's "experiment") is what is done to the knee: which
bodies are fixed, pinned or free, what drives them, where a run starts and when it stops. The
knee (:mod:`kneesim.model`) knows nothing of exercises; an exercise knows nothing of the
command line, of sweeps or of other exercises. Each exercise module defines one subclass of
:class:`Exercise` and the registry (:mod:`kneesim.exercises.registry`) lists one instance of
each; the runner, the command line, ``validate``, ``plot``, ``compare`` and the sweep engine
find exercises there and never branch on an exercise's name.

What a subclass provides (``docs/adding-an-exercise.md`` walks through it):

* ``name`` (the scenario's ``exercise:`` value), ``title`` (for messages), ``blocks`` (its
  scenario blocks: key, pydantic model, description), ``result_group`` (HDF5 group of a run);
* :meth:`Exercise.settings`: SI settings from the validated scenario (reads and checks any
  file the scenario names, errors with the file and the key);
* :meth:`Exercise.solve`: one case, ``knee + strengths + ligament model + settings +
  solver options -> result``;
* :meth:`Exercise.write` / :meth:`Exercise.plot`: its HDF5 layout and its figures (plots
  read the file, never the live result);
* optionally :meth:`Exercise.run` (a single run that is more than one solve, like the
  nervous leg's frequencies), :meth:`Exercise.describe`, :meth:`Exercise.status`,
  :meth:`Exercise.summary_row`, :meth:`Exercise.report`, :meth:`Exercise.solver_header`,
  ``needs_patella`` and ``sweep`` (the exercise's plug-in of the sweep engine,
  :mod:`kneesim.exercises.sweeping`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Protocol

import h5py
import numpy as np
import yaml
from pydantic import BaseModel

from kneesim.config.inputs import check_regular_file
from kneesim.config.scenario import ScenarioBase
from kneesim.errors import NUMERICAL_FAILURES, KneesimUserError, SolverFailure
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, build_knee_model
from kneesim.output.hdf5 import atomic_h5
from kneesim.output.results import write_header
from kneesim.parameters import load_parameter_set, parameter_set_path

if TYPE_CHECKING:  # the plug-in contract sits beside this module and imports the output
    from kneesim.exercises.sweeping import SweepPlugin


class Reporter(Protocol):
    """Receives the progress of a single run; the command line displays it."""

    def case_started(self, index: int, total: int, label: str, t_end_s: float) -> None: ...
    def progress(self, t_s: float, t_end_s: float) -> None: ...
    def case_finished(self, index: int, summary: dict) -> None: ...
    def message(self, text: str) -> None: ...


class SilentReporter:
    """A reporter that shows nothing (library use, tests)."""

    def case_started(self, index, total, label, t_end_s): ...
    def progress(self, t_s, t_end_s): ...
    def case_finished(self, index, summary): ...
    def message(self, text): ...


@dataclass
class RunSummary:
    """What a single run did: one row per case, the equilibrium, whether anything failed."""

    output: Path
    cases: list[dict] = field(default_factory=list)
    equilibrium: dict = field(default_factory=dict)
    failed: bool = False
    wall_time_s: float = 0.0


@dataclass(frozen=True)
class ScenarioBlock:
    """A top-level scenario block an exercise reads (``drawer:``, ``knee_extension:``)."""

    key: str
    model: type[BaseModel]
    description: str


def resolve_parameter_file(scenario: ScenarioBase, scenario_path: Path) -> Path | None:
    """Parameter file of the scenario: a named set's, or ``file`` relative to the scenario.

    None means the default set. A ``file`` is checked to exist.
    """
    if scenario.parameters.set is not None:
        return parameter_set_path(scenario.parameters.set, str(scenario_path))
    if scenario.parameters.file is None:
        return None
    p = Path(scenario.parameters.file)
    p = p if p.is_absolute() else Path(scenario_path).parent / p
    check_regular_file(p, "parameter file (relative to the scenario file)",
                       source=str(scenario_path), key="parameters.file")  # fmt: skip
    return p


def build_knee(scenario: ScenarioBase, scenario_path: Path) -> tuple[KneeModel, str]:
    """Knee model from the scenario's parameter file and overrides; also its YAML."""
    param_file = resolve_parameter_file(scenario, scenario_path)
    params, profiles, _ = load_parameter_set(
        param_file, scenario.parameters.overrides, source=str(scenario_path)
    )
    knee = build_knee_model(params, profiles)
    return knee, yaml.safe_dump(params.model_dump(mode="json"), sort_keys=False)


def solver_options(scenario: ScenarioBase, ligament_model: str | None = None) -> SolverOptions:
    """Integrator settings for a ligament model (defaults to the scenario's)."""
    s = scenario.solver
    method, rtol, atol = s.resolved(ligament_model or scenario.ligament_model)
    return SolverOptions(rtol=rtol, atol=atol, max_step_s=s.max_step_s,
                         max_steps=s.max_steps, method=method)  # fmt: skip


def integrator_header(options: SolverOptions) -> dict:
    """The solver attributes of a result file that integrated in time."""
    return {"integrator": options.method, "rtol": options.rtol, "atol": options.atol,
            "max_step_s": options.max_step_s}  # fmt: skip


@dataclass
class SingleRun:
    """Everything one ``kneesim run`` of a scenario hands its exercise, and its writer.

    The exercise solves; this object writes the result file (atomically, the header first)
    and collects the summary the command line prints.
    """

    scenario: ScenarioBase
    source: str
    knee: KneeModel
    strengths: np.ndarray
    settings: Any
    options: SolverOptions
    header: dict
    reporter: Reporter
    summary: RunSummary

    @property
    def viscoelastic(self) -> bool:
        return self.scenario.ligament_model == "viscoelastic"

    def write_new(self, fill: Callable[[h5py.File], None], status: str) -> None:
        """Write the file afresh: the header, then ``fill(file)``, then the run status."""
        with atomic_h5(self.summary.output) as f:
            write_header(f, **self.header)
            fill(f)
            f.attrs["status"] = status

    def append(self, fill: Callable[[h5py.File], None], status: str) -> None:
        """Add to the file written by :meth:`write_new` (atomically) and update its status."""
        with atomic_h5(self.summary.output, mode="a") as f:
            fill(f)
            f.attrs["status"] = status

    def add_case(self, row: dict) -> None:
        """One summary row (``status`` among its keys); a row not ok marks the run failed."""
        self.summary.cases.append(row)
        self.summary.failed |= row["status"] != "ok"

    def fail(self, what: str, exc: SolverFailure) -> None:
        """Write a result file that says what failed and why; mark the run failed."""
        message = f"{what} failed: {exc}"

        def note(f: h5py.File) -> None:
            f.attrs["message"] = message

        self.write_new(note, "failed")
        self.summary.failed = True
        self.reporter.message(f"{what} failed: {exc}")


class Exercise(ABC):
    """Base class of the exercises; see the module docstring for what a subclass provides.

    The default :meth:`run` is one :meth:`solve` written by :meth:`write` into the group
    :attr:`result_group`; a solver failure becomes a failed result file (exit code 1).
    """

    #: The scenario's ``exercise:`` value.
    name: ClassVar[str]
    #: How messages name it ("knee extension").
    title: ClassVar[str]
    #: One line for ``kneesim schema`` and the README table.
    summary: ClassVar[str] = ""
    #: Scenario blocks this exercise reads (each becomes a top-level scenario key).
    blocks: ClassVar[tuple[ScenarioBlock, ...]] = ()
    #: HDF5 group holding the result of a single run.
    result_group: ClassVar[str]
    #: Whether the parameter set must have the patella, tendon and quadriceps sections.
    needs_patella: ClassVar[bool] = False
    #: How the sweep engine runs this exercise (None: not sweepable): its plug-in, e.g.
    #: :class:`~kneesim.exercises.sweeping.CaseByCaseSweep` with the file layout of an
    #: exercise swept one :meth:`solve` per case (``docs/adding-an-exercise.md``).
    sweep: ClassVar[SweepPlugin | None] = None

    # -- settings and checks ------------------------------------------------------------

    @abstractmethod
    def settings(self, scenario: ScenarioBase, source: str) -> Any:
        """SI settings of one case from the validated scenario (files read and checked)."""

    def check_knee(self, knee: KneeModel, source: str) -> None:
        """Reject a parameter set this exercise cannot run on (a user error)."""
        if self.needs_patella and (not knee.has_patella or knee.quadriceps is None):
            raise KneesimUserError(f"{self.name} needs a parameter set with patella, "
                                   "patellar_tendon and quadriceps sections", source=source,
                                   key="parameters.file")  # fmt: skip

    def describe(self, scenario: ScenarioBase) -> str:
        """Extra detail of ``kneesim validate``'s line (", 12 frequencies"), or ""."""
        return ""

    # -- one case -------------------------------------------------------------------------

    def solve(self, knee: KneeModel, strengths: np.ndarray, viscoelastic: bool, settings: Any,
              options: SolverOptions) -> Any:  # fmt: skip
        """Run one case; returns the exercise's result (raises SolverFailure on failure).

        An exercise whose single run is more than one case (the nervous leg's frequencies)
        overrides :meth:`run` instead and has no single-case solve.
        """
        raise TypeError(f"{type(self).__name__} runs its cases in run(), not solve()")

    @abstractmethod
    def write(self, group: h5py.Group, result: Any, scenario: ScenarioBase | None) -> None:
        """Store ``result`` in ``group`` (``scenario`` None inside a sweep file)."""

    def status(self, result: Any) -> str:
        """``ok`` or ``failed`` for a result that came back (default ok)."""
        return "ok"

    def summary_row(self, result: Any) -> dict | None:
        """A summary row of a run for the command line (None: no row)."""
        return None

    def report(self, result: Any, settings: Any) -> str:
        """The line printed after a single run."""
        return f"{self.title}: {self.status(result)}"

    def solver_header(self, settings: Any, options: SolverOptions) -> dict:
        """Solver attributes of the result file (default: the time integrator's)."""
        return integrator_header(options)

    # -- a single run -----------------------------------------------------------------------

    def run(self, run: SingleRun) -> None:
        """Solve once and write the result group (the default single run)."""
        try:
            result = self.solve(run.knee, run.strengths, run.viscoelastic, run.settings,
                                run.options)  # fmt: skip
        except NUMERICAL_FAILURES as exc:
            run.fail(self.title, exc)
            return
        run.write_new(lambda f: self.write(f.create_group(self.result_group), result,
                                           run.scenario), self.status(result))  # fmt: skip
        row = self.summary_row(result)
        if row is not None:
            run.add_case(row)
        run.reporter.message(self.report(result, run.settings))

    # -- figures ------------------------------------------------------------------------------

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        """Draw the figures of a single-run file; ``base`` is the main PNG path."""
        raise KneesimUserError(f"kneesim has no plots of a {self.title} result",
                               source=f.filename)  # fmt: skip

