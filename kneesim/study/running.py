"""What every sweep runner shares: execution settings, progress reporting, the summary.

The sweep engine (:mod:`kneesim.study.engine`) runs on these for every exercise.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from kneesim.model.knee import KneeModel
from kneesim.output.case_sweep_results import SummaryTable
from kneesim.study.executors import Executor, make_executor
from kneesim.study.schema import Execution

#: How often the executor is polled so the progress display can refresh [s].
POLL_INTERVAL_S = 0.5


class SweepReporter(Protocol):
    """Receives progress; the CLI shows it (rich on a terminal, plain lines otherwise)."""

    def started(self, total: int, reused: int, executor: str) -> None: ...
    def case_finished(self, record, label: str, done: int, failed: int) -> None: ...
    def tick(self, done: int, failed: int) -> None: ...
    def message(self, text: str) -> None: ...


class SilentSweepReporter:
    def started(self, total, reused, executor): ...
    def case_finished(self, record, label, done, failed): ...
    def tick(self, done, failed): ...
    def message(self, text): ...


@dataclass
class ExecutionSettings:
    """Executor choice; ``None`` fields fall back to the scenario's ``sweep.execution``."""

    executor: str | None = None
    workers: int | None = None
    scheduler: str | None = None

    def make_executor(self, knee: KneeModel | dict[str, KneeModel],
                      configured: Execution) -> Executor:  # fmt: skip
        """The executor these settings choose, the scenario's ``sweep.execution`` otherwise."""
        return make_executor(knee, self.executor or configured.executor,
                             self.workers or configured.workers,
                             self.scheduler or configured.scheduler)  # fmt: skip


@dataclass
class SweepSummary:
    """What a sweep did: counts, failures, analysis, where the file is."""

    output: Path
    n_cases: int = 0
    n_failed: int = 0
    n_reused: int = 0
    wall_time_s: float = 0.0
    executor: str = ""
    failures: list[dict] = field(default_factory=list)
    #: The exercise's summary table (the nervous leg: resonances and modes; a case-by-case
    #: exercise: one row per case); None if the file was never written.
    table: SummaryTable | None = None
    #: Resonance peaks the analysis found (condition, model, frequency_hz, height, at_edge,
    #: ...); empty for an exercise without a frequency axis.
    peaks: list[dict] = field(default_factory=list)

    @property
    def failed(self) -> bool:
        return self.n_failed > 0
