"""The sweep grid of any exercise: (swept parameters x) ligament conditions x ligament
models x the points of the exercise's axis (the nervous leg: its excitation frequencies).

The exercise's sweep plug-in (:mod:`kneesim.exercises.sweeping`) supplies the axis, the
ligament models it has, its condition stage and what a condition's hash depends on. Every
case and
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
from kneesim.exercises.base import Exercise, build_knee, solver_options
from kneesim.exercises.registry import get_exercise
from kneesim.exercises.sweeping import AxisPoint
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel, resolve_strengths
from kneesim.output.sweep_parameters import (
    SweptParameter,
    point_label,
    point_values,
)
from kneesim.output.sweep_parameters import n_points as count_points
from kneesim.parameters.schema import ParameterSet
from kneesim.study.hashing import case_hash, knee_fingerprint, strengths_hash
from kneesim.study.schema import ConditionSpec, SweepScenario

#: Frequencies of a ``start:stop:step`` range within this fraction of a step of ``stop``
#: still count as reaching it (absorbs round-off in ``start + k step``) [-].
RANGE_STOP_SLACK = 1e-9


@dataclass(frozen=True)
class Condition:
    """A ligament condition at one parameter point: its label, deficiencies, per-fibre
    strengths, its knee (``index`` counts over points and conditions, point-major), the
    scenario's knee flexion [rad] and the settings of the exercise's condition stage (None
    without one)."""

    index: int
    label: str
    deficiencies: dict[str, float]
    strengths: tuple[float, ...]
    hash: str
    point: int = 0
    knee: str = ""
    flexion_rad: float = float("nan")
    stage: Any = None


@dataclass(frozen=True)
class CaseSpec:
    """One case of the grid, fully resolved: its condition, model and point of the
    exercise's axis (``axis_label`` names it, "" for a one-point axis)."""

    index: int
    case_id: str
    condition_index: int
    model_index: int
    axis_index: int
    model: str
    settings: Any
    options: SolverOptions
    save_histories: bool
    hash: str
    point: int = 0
    #: Index into ``SweepGrid.conditions`` (over points and conditions).
    grid_condition: int = -1
    axis_label: str = ""

    @property
    def viscoelastic(self) -> bool:
        return self.model == "viscoelastic"


@dataclass(frozen=True)
class SweepGrid:
    """The resolved grid of any sweepable exercise and the knees it runs on (one per
    parameter point): conditions x models x the points of the exercise's axis.

    ``conditions`` lists every condition at every point (point-major); ``labels`` are the
    condition labels of one point; ``axis`` the exercise's axis at every point. Without
    swept parameters there is one point, one knee (``knee``) and ``conditions`` are the
    labels' conditions.
    """

    scenario: SweepScenario
    source: str
    exercise: Exercise
    knee: KneeModel
    parameters_yaml: str
    flexion_rad: float
    conditions: tuple[Condition, ...]
    models: tuple[str, ...]
    axis: tuple[tuple[AxisPoint, ...], ...]
    cases: tuple[CaseSpec, ...]
    options: dict[str, SolverOptions]
    parameters: tuple[SweptParameter, ...] = ()
    knees: dict[str, KneeModel] | None = None
    labels: tuple[str, ...] = ()

    def case_at(self, condition: int, model: int, axis: int, point: int = 0) -> CaseSpec:
        flat = point * len(self.labels) + condition
        return self.cases[(flat * len(self.models) + model) * len(self.axis[0]) + axis]

    @property
    def frequencies_hz(self) -> tuple[float, ...]:
        """An axis of excitation frequencies (the nervous leg's) [Hz]."""
        return tuple(p.settings.frequency_hz for p in self.axis[0])

    @property
    def amplitudes_m(self) -> tuple[float, ...]:
        """The ankle amplitude at each excitation frequency of the first point [m]."""
        return tuple(p.settings.amplitude_m for p in self.axis[0])

    @property
    def n_points(self) -> int:
        return count_points(self.parameters)

    def knee_of(self, condition: Condition) -> KneeModel:
        """The knee a condition runs on."""
        return (self.knees or {}).get(condition.knee, self.knee)

    def executor_knees(self) -> KneeModel | dict[str, KneeModel]:
        """What the executor holds: the knee, or every parameter point's knee by name."""
        return self.knees if self.parameters else self.knee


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


def grid_models(exercise: Exercise, scenario: SweepScenario, source: str) -> tuple[str, ...]:
    """The ligament models of the grid: ``sweep.models``, less those the exercise has not."""
    models = tuple(scenario.sweep.models)
    own = exercise.sweep.models
    if own is None:
        return models
    kept = tuple(m for m in models if m in own)
    if not kept:
        raise KneesimUserError(f"the {exercise.title} uses the {', '.join(own)} ligament law "
                               f"only; set sweep.models (--model) to {own[0]} or leave it out",
                               source=source, key="sweep.models")  # fmt: skip
    return kept


def build_grid(scenario: SweepScenario, source: Path | str) -> SweepGrid:
    """Resolve a sweep scenario into conditions and cases through its exercise's sweep
    plug-in (builds one knee per parameter point; one knee without swept parameters)."""
    source = str(source)
    exercise = get_exercise(scenario.exercise, source)
    plugin = exercise.sweep
    parameters = swept_parameters(scenario)
    specs = resolved_conditions(scenario, source)
    models = grid_models(exercise, scenario, source)
    save = plugin.stores_histories(scenario)
    strengths_of = [tuple(float(s) for s in resolve_strengths(dict(spec.deficiencies), source))
                    for spec in specs]  # fmt: skip
    conditions: list[Condition] = []
    cases: list[CaseSpec] = []
    knees: dict[str, KneeModel] = {}
    axes, first = [], None
    for point in parameter_points(scenario, source):
        base = point.scenario.base_scenario()
        knee, parameters_yaml = point_knee(scenario, point, source)
        exercise.check_knee(knee, source)
        fingerprint = knee_fingerprint(knee, parameters_yaml)
        knees[f"point_{point.index}" if parameters else ""] = knee
        options = {model: solver_options(base, model) for model in models}
        flexion_rad = float(np.radians(base.knee.flexion_deg))
        first = first or (knee, parameters_yaml, flexion_rad, options)
        axis = plugin.axis(exercise, base, source)
        axes.append(axis)
        stage = None if plugin.stage is None else plugin.stage.settings(base, models,
                                                                       point.scenario)
        swept = point_hash_values(parameters, point.index)
        for c, spec in enumerate(specs):
            cond = Condition(len(conditions), spec.label, dict(spec.deficiencies),
                             strengths_of[c], strengths_hash(fingerprint, strengths_of[c], swept,
                                                             plugin.condition_inputs(base)),
                             point.index, f"point_{point.index}" if parameters else "",
                             flexion_rad, stage)  # fmt: skip
            conditions.append(cond)
            for m, model in enumerate(models):
                for k, at in enumerate(axis):
                    cases.append(CaseSpec(
                        index=len(cases), case_id=f"case_{len(cases):04d}", condition_index=c,
                        model_index=m, axis_index=k, model=model, settings=at.settings,
                        options=options[model], save_histories=save,
                        hash=case_hash(cond.hash, model, at.settings, options[model], save),
                        point=point.index, grid_condition=cond.index, axis_label=at.label,
                    ))  # fmt: skip
    knee, parameters_yaml, flexion_rad, options = first
    return SweepGrid(
        scenario=scenario, source=source, exercise=exercise, knee=knee,
        parameters_yaml=parameters_yaml, flexion_rad=flexion_rad, conditions=tuple(conditions),
        models=models, axis=tuple(axes), cases=tuple(cases), options=options,
        parameters=parameters, knees=knees, labels=tuple(c.label for c in specs),
    )  # fmt: skip
