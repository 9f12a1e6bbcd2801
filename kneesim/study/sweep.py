"""Run a sweep of any sweepable exercise, and find the layout of a sweep file.

:func:`run_sweep` runs the sweep engine (:mod:`kneesim.study.engine`) on the scenario's
exercise: its sweep plug-in (:mod:`kneesim.exercises.sweeping`) supplies the axis, the
condition stage, the case, the file layout and the analysis. :func:`case_sweep_layout` and
:func:`case_sweep_values` read the files of exercises swept case by case (``kneesim plot``,
``kneesim compare``).
"""

from __future__ import annotations

from pathlib import Path

import h5py

from kneesim.errors import KneesimUserError
from kneesim.exercises.registry import EXERCISES
from kneesim.output.case_sweep_results import CaseSweepLayout, grid_values_by_key
from kneesim.output.hdf5 import has_format
from kneesim.study.engine import grid_shape, run_engine
from kneesim.study.running import (
    ExecutionSettings,
    SilentSweepReporter,
    SweepReporter,
    SweepSummary,
)
from kneesim.study.schema import SweepScenario

__all__ = ["ExecutionSettings", "run_sweep", "sweep_shape"]


def run_sweep(
    scenario: SweepScenario, source: Path | str, output: Path | None = None, *,
    execution: ExecutionSettings | None = None, resume: bool = False,
    reporter: SweepReporter | None = None,
) -> SweepSummary:  # fmt: skip
    """Run every case of a sweep and write its HDF5 file; returns a summary.

    Parameters
    ----------
    scenario : SweepScenario
        The validated sweep.
    source : path or str
        Where it came from (relative parameter files are resolved against it).
    output : path, optional
        HDF5 file; default ``scenario.output.path``.
    execution : ExecutionSettings, optional
        Executor overrides (command-line options).
    resume : bool
        Reuse the finished cases of an existing file at ``output`` (matched by hash).
    reporter : SweepReporter, optional
        Progress display.
    """
    return run_engine(scenario, source, output, execution or ExecutionSettings(),
                      reporter or SilentSweepReporter(), resume)  # fmt: skip


def sweep_shape(scenario: SweepScenario, source: str) -> tuple[str, int]:
    """The grid of a sweep (resolved; nothing runs): its description and number of cases."""
    return grid_shape(scenario, source)


def case_sweep_layout(path: Path) -> CaseSweepLayout | None:
    """The layout of a case-by-case sweep file (from its ``format`` and ``exercise``), or
    None if ``path`` is not one."""
    for exercise in EXERCISES.values():
        layout = None if exercise.sweep is None else exercise.sweep.case_layout
        if layout is not None and has_format(path, layout.format):
            with h5py.File(path, "r") as f:
                if f.attrs.get("exercise") == exercise.name and layout.group in f:
                    return layout
    return None


def case_sweep_values(path: Path) -> dict:
    """The compared values of a case-by-case sweep file (``kneesim compare``): every
    common-grid value and case status, keyed by coordinates; a user error if none."""
    layout = case_sweep_layout(path)
    if layout is None:
        raise KneesimUserError("not a kneesim case-by-case sweep file", source=str(path))
    return grid_values_by_key(path, layout)
