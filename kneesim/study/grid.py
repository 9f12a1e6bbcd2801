"""The sweep grid: ligament conditions x ligament models x excitation frequencies.

Each case is one nervous-leg run from its condition's seated equilibrium. Every case and
every condition carries a hash of its resolved inputs and the kneesim version
(:mod:`kneesim.study.hashing`), which ``--resume`` uses to find finished work.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from kneesim.config.limits import MAX_FREQUENCIES
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import build_knee, solver_options
from kneesim.exercises.nervous_leg import NervousLegSettings, case_settings
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, resolve_strengths
from kneesim.study.hashing import case_hash, condition_hash, knee_fingerprint
from kneesim.study.schema import ConditionSpec, SweepScenario

#: Frequencies of a ``start:stop:step`` range within this fraction of a step of ``stop``
#: still count as reaching it (absorbs round-off in ``start + k step``) [-].
RANGE_STOP_SLACK = 1e-9


@dataclass(frozen=True)
class Condition:
    """A ligament condition: its label, deficiencies and per-fibre strengths."""

    index: int
    label: str
    deficiencies: dict[str, float]
    strengths: tuple[float, ...]
    hash: str


@dataclass(frozen=True)
class CaseSpec:
    """One case of the grid, fully resolved."""

    index: int
    case_id: str
    condition_index: int
    model_index: int
    frequency_index: int
    model: str
    settings: NervousLegSettings
    options: SolverOptions
    save_histories: bool
    hash: str

    @property
    def viscoelastic(self) -> bool:
        return self.model == "viscoelastic"


@dataclass(frozen=True)
class SweepGrid:
    """The resolved grid and the knee it runs on."""

    scenario: SweepScenario
    source: str
    knee: KneeModel
    parameters_yaml: str
    flexion_rad: float
    conditions: tuple[Condition, ...]
    models: tuple[str, ...]
    frequencies_hz: tuple[float, ...]
    amplitudes_m: tuple[float, ...]
    cases: tuple[CaseSpec, ...]

    def case_at(self, condition: int, model: int, frequency: int) -> CaseSpec:
        return self.cases[(condition * len(self.models) + model) * len(self.frequencies_hz)
                          + frequency]  # fmt: skip


def parse_frequencies(text: str) -> list[float]:
    """``"5,10,20"`` or ``"5:40:2.5"`` (inclusive ``start:stop:step``) as frequencies [Hz].

    Raises
    ------
    KneesimUserError
        If the text is not a comma list or a range of positive numbers.
    """
    text = text.strip()
    hint = "write a comma list like 5,10,20 or a range start:stop:step like 5:40:2.5 [Hz]"
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError(text)
            start, stop, step = parts
            if not (step > 0 and stop >= start and np.isfinite(stop - start)):
                raise ValueError(text)
            if (stop - start) / step >= MAX_FREQUENCIES:
                raise KneesimUserError(f"the range gives more than {MAX_FREQUENCIES} "
                                       "frequencies; use a larger step", key="--frequencies")
            count = int(np.floor((stop - start) / step + RANGE_STOP_SLACK)) + 1
            values = [start + k * step for k in range(count)]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        raise KneesimUserError(f"bad frequency list {text!r}; {hint}",
                               key="--frequencies") from None  # fmt: skip
    if not values or min(values) <= 0:
        raise KneesimUserError(f"frequencies must be positive, got {text!r}; {hint}",
                               key="--frequencies")  # fmt: skip
    return [round(v, 12) for v in values]


def resolved_conditions(scenario: SweepScenario, source: str) -> list[ConditionSpec]:
    """Grid conditions with the intact reference first (unless ``reference: false``)."""
    specs = list(scenario.sweep.conditions)
    if scenario.sweep.reference and not any(not c.deficiencies for c in specs):
        specs.insert(0, ConditionSpec())
    if not specs:
        raise KneesimUserError("the sweep has no conditions; add sweep.conditions or keep "
                               "the reference", source=source, key="sweep.conditions")  # fmt: skip
    knees = [tuple(sorted(c.deficiencies.items())) for c in specs]
    same = sorted({specs[i].label for i, k in enumerate(knees) if knees.count(k) > 1})
    if same:
        raise KneesimUserError(f"conditions {same} describe the same knee; keep one",
                               source=source, key="sweep.conditions")  # fmt: skip
    labels = [c.label for c in specs]
    repeated = sorted({x for x in labels if labels.count(x) > 1})
    if repeated:
        raise KneesimUserError(f"condition names repeated: {repeated}; give each a distinct "
                               "name", source=source, key="sweep.conditions")  # fmt: skip
    return specs


def build_grid(scenario: SweepScenario, source: Path | str) -> SweepGrid:
    """Resolve a sweep scenario into conditions and cases (builds the knee once)."""
    source = str(source)
    base = scenario.base_scenario()
    knee, parameters_yaml = build_knee(base, Path(source))
    fingerprint = knee_fingerprint(knee, parameters_yaml)
    flexion_rad = float(np.radians(base.knee.flexion_deg))
    conditions = []
    for i, spec in enumerate(resolved_conditions(scenario, source)):
        deficiencies = dict(spec.deficiencies)
        strengths = tuple(float(s) for s in resolve_strengths(deficiencies, source))
        digest = condition_hash(fingerprint, strengths, flexion_rad)
        conditions.append(Condition(i, spec.label, deficiencies, strengths, digest))
    models = tuple(scenario.sweep.models)
    n_freq = len(base.excitation.frequencies_hz)
    settings = [case_settings(base, k) for k in range(n_freq)]
    save = scenario.output.save_histories
    cases = []
    for cond in conditions:
        for m, model in enumerate(models):
            options = solver_options(base, model)
            for k, st in enumerate(settings):
                index = len(cases)
                cases.append(CaseSpec(
                    index=index, case_id=f"case_{index:04d}", condition_index=cond.index,
                    model_index=m, frequency_index=k, model=model, settings=st,
                    options=options, save_histories=save,
                    hash=case_hash(cond.hash, model, st, options, save),
                ))  # fmt: skip
    return SweepGrid(
        scenario=scenario, source=source, knee=knee, parameters_yaml=parameters_yaml,
        flexion_rad=flexion_rad, conditions=tuple(conditions), models=models,
        frequencies_hz=tuple(s.frequency_hz for s in settings),
        amplitudes_m=tuple(s.amplitude_m for s in settings), cases=tuple(cases),
    )  # fmt: skip
