"""The sweep engine's plug-in contract and the declared run tables.

A tiny plug-in defined here (an axis of three points, a condition stage whose result every
case of the condition is handed, a file of its own built from the shared run-table
helpers) runs through :func:`kneesim.study.sweep.run_sweep` exactly as the shipped
exercises do: one stage per condition, its cases after it, a failed stage failing its
cases only, ``--resume`` reusing finished cases by hash. Then every sweep file's run table
as written must hold exactly its declared columns, and ``docs/hdf5-layout.md`` must hold
the tables printed from the declarations.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np
import pytest

from kneesim.anatomy import FIBRE_NAMES
from kneesim.exercises.registry import get_exercise
from kneesim.exercises.sweeping import AxisPoint, CaseOutcome, ConditionStage, SweepPlugin
from kneesim.output.case_sweep_results import CaseSweepFile, SummaryTable
from kneesim.output.hdf5 import atomic_h5, string_array, write_scale
from kneesim.output.layout_docs import documented_run_tables
from kneesim.output.sweep_results import SweepLayout, create_sweep_file
from kneesim.output.sweep_tables import (
    RECORD_COLUMNS_FIRST,
    REUSED_COLUMN,
    PreviousSweep,
    RunColumn,
    RunTable,
    SweepCases,
    SweepFindings,
    attribute,
    columns_table,
    create_columns,
    write_columns,
    write_rows,
)
from kneesim.study import schema
from kneesim.study.schema import sweep_from_mapping
from kneesim.study.sweep import ExecutionSettings, run_sweep, sweep_shape

DOC = Path(__file__).resolve().parent.parent / "docs" / "hdf5-layout.md"
#: The exercise the test plug-in is attached to (it has no sweep of its own).
HOST = "static_equilibrium"


@dataclass(frozen=True)
class Gain:
    """Settings of one point of the test axis (frozen: they enter the case hash)."""

    gain: float


class Calls:
    """What the plug-in was asked to do (the executor runs in this process)."""

    stages: list[tuple[float, ...]] = []
    cases: list[float] = []


class SumStage(ConditionStage):
    """The condition's stage: the sum of its fibre strengths (fails without an ACL)."""

    def settings(self, scenario, models, sweep):
        return ("sum", models)

    def run(self, exercise, knee, strengths, settings):
        Calls.stages.append(tuple(strengths))
        if strengths[FIBRE_NAMES.index("ACLant")] == 0:
            return CaseOutcome("failed", "no stage without an ACL (test)", None)
        return CaseOutcome("ok", "", float(np.sum(strengths)))

    def write(self, file, condition_index, record):
        file.stages[condition_index] = record.result


COLUMNS = (*RECORD_COLUMNS_FIRST,
           RunColumn("value", "1", np.nan, "stage result x gain", attribute("result")))
IDENTITY = (RunColumn("case_id", "1", "", "case id", lambda c: string_array(c.case_ids)),
            RunColumn("hash", "1", "", "case hash", lambda c: string_array(c.hashes)))
TABLE = RunTable("", "case_id", "hash", tuple(c.name for c in COLUMNS))


class GainFile:
    """A file of its own, built from the shared run-table helpers."""

    def __init__(self, path, cases):
        self.path, self.cases, self.stages = Path(path), cases, {}

    def create(self, header, previous, reused):
        with atomic_h5(self.path) as f:
            f.attrs["format"] = "test-gain-sweep"
            runs = f.create_group("runs")
            write_scale(runs, "case", string_array(self.cases.case_ids), "1")
            write_columns(runs, IDENTITY, self.cases)
            create_columns(runs, (*COLUMNS, REUSED_COLUMN), len(self.cases.case_ids))
            f.create_group("cases")
            if reused:
                previous.copy(f, [(self.cases.case_ids[i], row) for i, row in reused])

    def write_cases(self, records):
        with atomic_h5(self.path, "a") as f:
            for r in records:
                write_rows(f["runs"], COLUMNS if r.result is not None else RECORD_COLUMNS_FIRST,
                           [(r.index, r)])  # fmt: skip
                f["cases"].create_group(self.cases.case_ids[r.index])

    def finish(self, status, wall_time_s):
        with atomic_h5(self.path, "a") as f:
            f.attrs["status"] = status
            rows = tuple((str(v), s) for v, s in zip(f["runs/value"][:],
                                                     f["runs/status"].asstr()[:], strict=True))
        return SweepFindings(SummaryTable("gains", ("value", "status"), rows))


class GainSweep(SweepPlugin):
    """Conditions x the elastic model x three gains, each case the stage result x gain."""

    format = "test-gain-sweep"
    models = ("elastic",)
    stage = SumStage()

    def axis(self, exercise, scenario, source):
        return tuple(AxisPoint(Gain(g), f"gain {g:g}") for g in (1.0, 2.0, 3.0))

    def axis_shape(self, axis):
        return f" x {len(axis)} gains"

    def solve_case(self, exercise, knee, strengths, viscoelastic, settings, options, stage,
                   histories):  # fmt: skip
        Calls.cases.append(settings.gain)
        return CaseOutcome("ok", "", stage * settings.gain)

    def sweep_file(self, path, cases, sweep):
        return GainFile(path, cases)

    def is_sweep(self, path):
        with h5py.File(path, "r") as f:
            return f.attrs.get("format") == self.format

    def previous(self, path):
        return PreviousSweep.open(path, TABLE, self.is_sweep, "test gain sweep")


@pytest.fixture
def gain_sweep(monkeypatch, tmp_path):
    """The test plug-in on the host exercise; a sweep of intact, PCL torn and ACL torn."""
    monkeypatch.setattr(type(get_exercise(HOST)), "sweep", GainSweep())
    monkeypatch.setattr(schema, "SWEEP_EXERCISES", (*schema.SWEEP_EXERCISES, HOST))
    Calls.stages, Calls.cases = [], []
    scenario = sweep_from_mapping({
        "exercise": HOST, "output": {"path": str(tmp_path / "gain.h5")},
        "sweep": {"conditions": [{"deficiencies": {"PCL": 0}}, {"deficiencies": {"ACL": 0}}],
                  "models": ["elastic"], "execution": {"workers": 1}},
    }, str(tmp_path / "gain.yaml"))  # fmt: skip
    return scenario, str(tmp_path / "gain.yaml")


def test_a_plugin_runs_its_stage_then_its_cases(gain_sweep):
    scenario, source = gain_sweep
    assert sweep_shape(scenario, source) == ("3 conditions x 1 models x 3 gains", 9)
    summary = run_sweep(scenario, source, execution=ExecutionSettings(workers=1))
    assert len(Calls.stages) == 3 and sorted(Calls.cases) == [1.0, 1.0, 2.0, 2.0, 3.0, 3.0]
    values = [float(row[0]) for row in summary.table.rows]
    intact, pcl_torn = 10.0, 8.0  # the stage's sum of strengths; the PCL has two fibres
    assert values[:6] == [intact, 2 * intact, 3 * intact, pcl_torn, 2 * pcl_torn, 3 * pcl_torn]
    # the ACL-torn stage failed: its three cases are failed with its message, not run
    assert [row[1] for row in summary.table.rows[6:]] == ["failed"] * 3
    assert summary.n_failed == 3 and summary.n_cases == 9
    assert {f["message"] for f in summary.failures} == {"no stage without an ACL (test)"}
    assert summary.failures[0]["label"] == "ACL torn, elastic, gain 1"
    assert summary.peaks == []  # this file's analysis reports none


def test_resume_reuses_finished_cases_by_hash(gain_sweep):
    scenario, source = gain_sweep
    first = run_sweep(scenario, source, execution=ExecutionSettings(workers=1))
    Calls.stages, Calls.cases = [], []
    again = run_sweep(scenario, source, execution=ExecutionSettings(workers=1), resume=True)
    assert again.n_reused == 6 and Calls.cases == []  # the six ok cases are copied
    assert len(Calls.stages) == 3  # stages always run: the failed condition is tried again
    assert again.table.rows == first.table.rows
    with h5py.File(again.output, "r") as f:
        assert list(f["runs/reused"][:]) == [1] * 6 + [0] * 3


def test_a_foreign_file_is_not_resumed(gain_sweep, tmp_path):
    from kneesim.errors import KneesimUserError

    scenario, source = gain_sweep
    with h5py.File(tmp_path / "gain.h5", "w") as f:
        f.attrs["format"] = "something else"
    with pytest.raises(KneesimUserError, match="--resume needs an earlier test gain sweep"):
        run_sweep(scenario, source, execution=ExecutionSettings(workers=1), resume=True)


# ------------------------------------------------------------------ declared run tables


def test_the_layout_document_holds_every_run_table():
    text = DOC.read_text()
    for heading, columns in documented_run_tables().items():
        assert f"### `{heading}`\n\n{columns_table(columns)}\n" in text, (
            f"docs/hdf5-layout.md: regenerate {heading} with "
            "`python -m kneesim.output.layout_docs`")


def _written_columns(runs: h5py.Group) -> dict[str, tuple[str, str, tuple]]:
    scales = {"case", "fibre"}
    return {name: (ds.attrs["units"], ds.attrs.get("description", ""), ds.shape[1:])
            for name, ds in runs.items() if name not in scales}  # fmt: skip


def _declared(columns: tuple[RunColumn, ...]) -> dict[str, tuple[str, str, tuple]]:
    return {c.name: (c.units, c.description, (len(FIBRE_NAMES),) * len(c.dims))
            for c in columns}  # fmt: skip


def _cases(n: int) -> SweepCases:
    return SweepCases(
        labels=("intact",), strengths=np.ones((1, len(FIBRE_NAMES))), models=("elastic",),
        parameters=(), case_ids=tuple(f"case_{i:04d}" for i in range(n)),
        hashes=tuple(f"h{i}" for i in range(n)), condition_index=np.zeros(n, dtype=int),
        model_index=np.zeros(n, dtype=int), axis_index=np.arange(n), point=np.zeros(n, dtype=int),
        conditions=({"label": "intact", "hash": "c0", "deficiencies": {}},), axis=((),),
    )  # fmt: skip


HEADER = {"exercise": "test", "scenario_yaml": "exercise: test\n", "parameters_yaml": "x: 1\n",
          "provenance": {"git_commit": "x"}, "solver": {}}  # fmt: skip


def test_the_nervous_leg_run_table_is_its_declared_columns(tmp_path):
    layout = SweepLayout(conditions=("intact",), models=("elastic",), frequencies_hz=(20.0, 30.0),
                         amplitudes_m=(1e-3, 1e-3), strengths=np.ones((1, len(FIBRE_NAMES))),
                         case_ids=("case_0000", "case_0001"), case_hashes=("h0", "h1"),
                         case_grid_index=np.array([[0, 0, 0], [0, 0, 1]]))  # fmt: skip
    create_sweep_file(tmp_path / "s.h5", layout, HEADER,
                      [{"label": "intact", "hash": "c0", "deficiencies": {}}])  # fmt: skip
    with h5py.File(tmp_path / "s.h5", "r") as f:
        written = _written_columns(f["runs"])
    assert written == _declared(documented_run_tables()["/runs (nervous-leg sweep)"])


@pytest.mark.parametrize("exercise", ["knee_extension", "passive_flexion", "laxity"])
def test_a_case_sweep_run_table_is_its_declared_columns(tmp_path, exercise):
    layout = get_exercise(exercise).sweep.case_layout
    CaseSweepFile(tmp_path / "s.h5", layout, _cases(2)).create(HEADER, None, [])
    with h5py.File(tmp_path / "s.h5", "r") as f:
        written = _written_columns(f[layout.group]["runs"])
    assert written == _declared(documented_run_tables()[f"/{layout.group}/runs"])
