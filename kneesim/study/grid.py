"""The sweep grid: (swept parameters x) ligament conditions x ligament models x frequencies.

Each case is one nervous-leg run from its condition's seated equilibrium. Every case and
every condition carries a hash of its resolved inputs and the kneesim version
(:mod:`kneesim.study.hashing`), which ``--resume`` uses to find finished work.

Swept parameters (``sweep.parameters``, ``--sweep-param``) add points: each point is the
sweep scenario with one value of every swept key applied as ``--set`` applies it
(:func:`parameter_points`), validated like the file, and builds its own knee
(:func:`point_knee`); the conditions, and so the equilibria, are per point and knee.
"""

from __future__ import annotations

import re
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ValidationError

from kneesim.config.limits import MAX_FREQUENCIES
from kneesim.config.settings import OVERRIDES_KEY, apply_settings
from kneesim.config.yaml_io import validation_error_to_user_error
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import build_knee, solver_options
from kneesim.exercises.nervous_leg import NervousLegSettings, case_settings
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, resolve_strengths
from kneesim.output.sweep_parameters import (
    SweptParameter,
    point_index,
    point_label,
    point_values,
)
from kneesim.output.sweep_parameters import n_points as count_points
from kneesim.parameters.schema import ParameterSet
from kneesim.study.hashing import case_hash, condition_hash, knee_fingerprint
from kneesim.study.schema import ConditionSpec, SweepScenario

#: Frequencies of a ``start:stop:step`` range within this fraction of a step of ``stop``
#: still count as reaching it (absorbs round-off in ``start + k step``) [-].
RANGE_STOP_SLACK = 1e-9


@dataclass(frozen=True)
class Condition:
    """A ligament condition at one parameter point: its label, deficiencies, per-fibre
    strengths, and its knee (``index`` counts over points and conditions, point-major)."""

    index: int
    label: str
    deficiencies: dict[str, float]
    strengths: tuple[float, ...]
    hash: str
    point: int = 0
    knee: str = ""
    flexion_rad: float = float("nan")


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
    point: int = 0
    #: Index into ``SweepGrid.conditions`` (over points and conditions).
    grid_condition: int = -1

    @property
    def viscoelastic(self) -> bool:
        return self.model == "viscoelastic"


@dataclass(frozen=True)
class SweepGrid:
    """The resolved grid and the knees it runs on (one per parameter point).

    ``conditions`` lists every condition at every point (point-major); ``labels`` are the
    condition labels of one point. Without swept parameters there is one point, one knee
    (``knee``) and ``conditions`` are the labels' conditions.
    """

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
    parameters: tuple[SweptParameter, ...] = ()
    knees: dict[str, KneeModel] | None = None
    labels: tuple[str, ...] = ()
    #: Ankle amplitudes per point and frequency [m] (point, frequency).
    point_amplitudes_m: np.ndarray | None = None

    def case_at(self, condition: int, model: int, frequency: int, point: int = 0) -> CaseSpec:
        n_cond = len(self.labels) or len(self.conditions)
        flat = point * n_cond + condition
        return self.cases[(flat * len(self.models) + model) * len(self.frequencies_hz)
                          + frequency]  # fmt: skip

    @property
    def n_points(self) -> int:
        return count_points(self.parameters)

    def knee_of(self, condition: Condition) -> KneeModel:
        """The knee a condition runs on."""
        return (self.knees or {}).get(condition.knee, self.knee)


# ------------------------------------------------------------------------ swept parameters

#: ``[unit]`` at the end of a field description (``"k of F = k A [N/m^2]"``).
_UNIT_IN_DESCRIPTION = re.compile(r"\[([^\[\]]+)\]\s*$")
#: Units read from a key's suffix when its schema field gives none (longest first).
UNIT_SUFFIXES = (("_n_per_m2", "N/m^2"), ("_s_per_m", "s/m"), ("_m_per_s2", "m/s^2"),
                 ("_per_s", "1/s"), ("_deg", "deg"), ("_rad", "rad"), ("_hz", "Hz"),
                 ("_kg", "kg"), ("_mm", "mm"), ("_m", "m"), ("_s", "s"), ("_n", "N"))  # fmt: skip


def _inner_model(annotation: Any) -> tuple[type[BaseModel] | None, bool]:
    """The pydantic model an annotation holds, and whether it is a ``dict[str, model]``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation, False
    origin = typing.get_origin(annotation)
    args = typing.get_args(annotation)
    if origin is dict and len(args) == 2:
        model, _ = _inner_model(args[1])
        return model, model is not None
    if origin in (typing.Union, types.UnionType, typing.Annotated):
        for arg in args:
            model, is_map = _inner_model(arg)
            if model is not None:
                return model, is_map
    return None, False


def _schema_description(model: type[BaseModel], parts: list[str]) -> str | None:
    """The description of the field at the dotted path ``parts`` of ``model`` (None if the
    path is not a field of the schema)."""
    for i, part in enumerate(parts):
        info = model.model_fields.get(part)
        if info is None:
            return None
        if i == len(parts) - 1:
            return info.description or ""
        inner, is_map = _inner_model(info.annotation)
        if inner is None:
            return None
        if is_map:  # the next part is a key of the mapping (a fibre name)
            parts = [*parts[: i + 1], *parts[i + 2:]]
            return _schema_description(inner, parts[i + 1:]) if len(parts) > i + 1 else None
        model = inner
    return None


def swept_units(key: str) -> str:
    """Units of a swept key: the ``[unit]`` of its field in the scenario or parameter-set
    schema, else its name's unit suffix (``_n_per_m2`` -> ``N/m^2``), else ``1``."""
    parts = key.split(".")
    if tuple(parts[:2]) == OVERRIDES_KEY:
        parts = parts[2:]
    if parts and parts[0] in SweepScenario.model_fields and tuple(parts[:2]) != OVERRIDES_KEY:
        description = _schema_description(SweepScenario, parts)
    else:
        description = _schema_description(ParameterSet, parts)
    match = _UNIT_IN_DESCRIPTION.search(description or "")
    if match and match[1].strip() not in ("-", ""):
        return match[1].strip()
    if match:
        return "1"
    for suffix, unit in UNIT_SUFFIXES:
        if parts and parts[-1].endswith(suffix):
            return unit
    return "1"


def swept_parameters(scenario: SweepScenario) -> tuple[SweptParameter, ...]:
    """The swept keys of a sweep, with their values and units (``()`` if none)."""
    return tuple(SweptParameter(key, tuple(values), swept_units(key), f"swept {key}")
                 for key, values in scenario.sweep.parameters.items())  # fmt: skip


@dataclass(frozen=True)
class ParameterPoint:
    """One point of the parameter grid: its values and the sweep scenario they give."""

    index: int
    values: tuple[Any, ...]
    label: str
    scenario: SweepScenario


def _point_error(scenario: SweepScenario, parameters: tuple[SweptParameter, ...],
                 values: tuple[Any, ...], exc: KneesimUserError,
                 source: str) -> KneesimUserError:  # fmt: skip
    """A user error of one point, naming the option (or file key), the swept key and value."""
    key = exc.key or ""
    culprit = next((p for p in parameters if key == p.key or key.endswith("." + p.key)
                    or key.endswith(p.key.split(".", 2)[-1])), parameters[0])  # fmt: skip
    value = values[parameters.index(culprit)]
    where = f" ({key})" if key and not key.endswith(culprit.key) else ""
    return KneesimUserError(f"{culprit.label(value)}{where}: {exc.detail}; give values it "
                            "accepts", source=source,
                            key=scenario.sweep.swept_key_option(culprit.key))  # fmt: skip


def parameter_points(scenario: SweepScenario, source: str) -> list[ParameterPoint]:
    """Every point of the parameter grid (one, the scenario itself, without swept keys).

    Each point's scenario is the sweep with the point's values applied as ``--set``
    applies them and ``sweep.parameters`` emptied; a value the schema refuses is a user
    error naming the option (or ``sweep.parameters.KEY``), the key and the value.
    """
    parameters = swept_parameters(scenario)
    if not parameters:
        return [ParameterPoint(0, (), "", scenario)]
    data = scenario.model_dump(mode="json", exclude=scenario.foreign_blocks())
    data["sweep"]["parameters"] = {}
    for key in ("deficiencies", "ligament_model"):  # the grid's, as in with_overrides
        data.pop(key, None)
    out = []
    for point in range(count_points(parameters)):
        values = point_values(parameters, point)
        settings = [(p.key, v) for p, v in zip(parameters, values, strict=True)]
        try:
            applied = apply_settings(data, settings, SweepScenario.model_fields, source)
            try:
                variant = SweepScenario.model_validate(applied)
            except ValidationError as exc:
                raise validation_error_to_user_error(exc, source) from None
        except KneesimUserError as exc:
            raise _point_error(scenario, parameters, values, exc, source) from None
        out.append(ParameterPoint(point, values, point_label(parameters, point), variant))
    return out


def point_knee(scenario: SweepScenario, point: ParameterPoint,
               source: str) -> tuple[KneeModel, str]:  # fmt: skip
    """The knee of a parameter point and its parameter YAML; a user error naming the swept
    key if the parameter set refuses a value."""
    try:
        return build_knee(point.scenario.base_scenario(), Path(source))
    except KneesimUserError as exc:
        if not point.values:
            raise
        raise _point_error(scenario, swept_parameters(scenario), point.values, exc,
                           source) from None  # fmt: skip


def point_hash_values(parameters: tuple[SweptParameter, ...],
                      point: int) -> dict[str, Any] | None:  # fmt: skip
    """The swept values of a point as they enter its hashes (None without swept keys)."""
    if not parameters:
        return None
    return {p.key: v for p, v in zip(parameters, point_values(parameters, point), strict=True)}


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
    """Resolve a sweep scenario into conditions and cases (builds one knee per parameter
    point; one knee without swept parameters)."""
    source = str(source)
    parameters = swept_parameters(scenario)
    specs = resolved_conditions(scenario, source)
    models = tuple(scenario.sweep.models)
    save = scenario.output.save_histories
    conditions: list[Condition] = []
    cases: list[CaseSpec] = []
    knees: dict[str, KneeModel] = {}
    first: tuple[KneeModel, str, float] | None = None
    amplitudes, frequencies = [], None
    for point in parameter_points(scenario, source):
        base = point.scenario.base_scenario()
        knee, parameters_yaml = point_knee(scenario, point, source)
        fingerprint = knee_fingerprint(knee, parameters_yaml)
        knee_key = f"point_{point.index}" if parameters else ""
        knees[knee_key] = knee
        flexion_rad = float(np.radians(base.knee.flexion_deg))
        first = first or (knee, parameters_yaml, flexion_rad)
        settings = [case_settings(base, k) for k in range(len(base.excitation.frequencies_hz))]
        frequencies = frequencies or tuple(s.frequency_hz for s in settings)
        amplitudes.append([s.amplitude_m for s in settings])
        swept = point_hash_values(parameters, point.index)
        for c, spec in enumerate(specs):
            deficiencies = dict(spec.deficiencies)
            strengths = tuple(float(s) for s in resolve_strengths(deficiencies, source))
            cond = Condition(len(conditions), spec.label, deficiencies, strengths,
                             condition_hash(fingerprint, strengths, flexion_rad, swept),
                             point.index, knee_key, flexion_rad)  # fmt: skip
            conditions.append(cond)
            for m, model in enumerate(models):
                options = solver_options(base, model)
                for k, st in enumerate(settings):
                    index = len(cases)
                    cases.append(CaseSpec(
                        index=index, case_id=f"case_{index:04d}", condition_index=c,
                        model_index=m, frequency_index=k, model=model, settings=st,
                        options=options, save_histories=save,
                        hash=case_hash(cond.hash, model, st, options, save),
                        point=point.index, grid_condition=cond.index,
                    ))  # fmt: skip
    knee, parameters_yaml, flexion_rad = first
    return SweepGrid(
        scenario=scenario, source=source, knee=knee, parameters_yaml=parameters_yaml,
        flexion_rad=flexion_rad, conditions=tuple(conditions), models=models,
        frequencies_hz=frequencies, amplitudes_m=tuple(amplitudes[0]), cases=tuple(cases),
        parameters=parameters, knees=knees, labels=tuple(c.label for c in specs),
        point_amplitudes_m=np.asarray(amplitudes, dtype=float),
    )  # fmt: skip


def grid_point_index(grid: SweepGrid, point: int) -> tuple[int, ...]:
    """Index of a parameter point into the leading axes of the grid arrays."""
    return point_index(grid.parameters, point)
