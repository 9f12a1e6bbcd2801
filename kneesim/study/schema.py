"""Sweep scenario schema: a run scenario plus a ``sweep:`` block describing the grid.

A sweep file holds every key of a run scenario (:data:`kneesim.exercises.registry.Scenario`,
validated the same way, unknown keys rejected) and one more, ``sweep``, with the ligament
conditions, the ligament models and how to execute. The excitation frequencies are the
base scenario's ``excitation.frequencies_hz`` (default: thesis Table 6), so the amplitude
law applies unchanged. Deficiencies and the ligament model belong to the grid, so the
top-level ``deficiencies`` and ``ligament_model`` keys are rejected in a sweep file::

    exercise: nervous_leg
    excitation: {frequencies_hz: [5, 10, 20, 30, 40]}
    output: {path: results/acl.h5}
    sweep:
      conditions:
        - {name: ACL 10%, deficiencies: {ACL: 0.10}}
        - {deficiencies: {ACL: "5%"}}        # name defaults to "ACL 5%"
      models: [elastic, viscoelastic]        # or: both
      reference: true                        # add the intact knee first
      execution: {executor: local, workers: 2}
      parameters:                            # optional: each value its own knee
        contact.tibiofemoral.stiffness_n_per_m2: [6.0e+7, 1.2e+8]

``sweep.parameters`` sweeps any key ``--set`` accepts (a dotted scenario key or a parameter
of the knee) over a list of values; several keys give their cross product, and each key is
one more dimension of the result file (:mod:`kneesim.output.sweep_parameters`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from kneesim.analysis.modes import Linearisation
from kneesim.analysis.resonance import DEFAULT_MIN_PROMINENCE
from kneesim.config.scenario import (
    LIGAMENT_NAMES_JSON_SCHEMA,
    Fraction,
    Output,
    with_relative_output,
)
from kneesim.config.yaml_io import load_yaml_mapping, validation_error_to_user_error
from kneesim.errors import KneesimUserError
from kneesim.exercises.registry import Scenario, sweepable
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES

LigamentModel = Literal["elastic", "viscoelastic"]
ALL_MODELS: tuple[LigamentModel, ...] = ("elastic", "viscoelastic")
#: The key whose presence makes a YAML file a sweep scenario.
SWEEP_KEY = "sweep"
DEFAULT_SWEEP_OUTPUT = "results/sweep.h5"
PERCENT = 100.0


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _models(value: Any) -> Any:
    """``both`` (or a single name) as a list of ligament models."""
    if value == "both":
        return list(ALL_MODELS)
    return [value] if isinstance(value, str) else value


#: JSON Schema of ``sweep.models``: ``both``, one model, or a list of distinct models.
MODELS_JSON_SCHEMA = {"anyOf": [
    {"enum": ["both", *ALL_MODELS]},
    {"type": "array", "items": {"enum": list(ALL_MODELS)}, "minItems": 1, "uniqueItems": True},
]}  # fmt: skip


def condition_label(deficiencies: dict[str, float]) -> str:
    """Readable name of a ligament condition: ``intact``, ``ACL 5%``, ``PCL torn``."""
    if not deficiencies:
        return "intact"
    parts = []
    for name, fraction in deficiencies.items():
        parts.append(f"{name} torn" if fraction == 0 else f"{name} {fraction * PERCENT:g}%")
    return ", ".join(parts)


class ConditionSpec(_Strict):
    """One ligament condition of the grid."""

    name: str | None = Field(None, description="label; default from the deficiencies")
    deficiencies: dict[str, Fraction] = Field(
        default_factory=dict,
        description="strength fraction per ligament (ACL, PCL, MCL, LCL, PSCAP) or fibre "
        "[-]; 0.05 or '5%'; 0 = torn; {} = intact", json_schema_extra=LIGAMENT_NAMES_JSON_SCHEMA,
    )

    @model_validator(mode="after")
    def _known_names(self) -> ConditionSpec:
        known = set(LIGAMENT_FIBRES) | set(FIBRE_NAMES)
        for name in self.deficiencies:
            if name not in known:
                raise ValueError(f"unknown ligament or fibre {name!r}; use one of "
                                 + ", ".join([*LIGAMENT_FIBRES, *FIBRE_NAMES]))  # fmt: skip
        return self

    @property
    def label(self) -> str:
        return self.name or condition_label(dict(self.deficiencies))


class Execution(_Strict):
    """Where the cases run."""

    executor: Literal["local", "dask"] = Field(
        "local", description="local: worker processes on this machine; dask: a Dask cluster"
    )
    workers: int | None = Field(
        None, ge=1, le=1024, description="worker processes (local) or local-cluster workers "
        "(dask without scheduler); default: all cores; 1 runs in this process",
    )  # fmt: skip
    scheduler: str | None = Field(
        None, description="Dask scheduler address (tcp://host:port); none starts a local "
        "cluster on 127.0.0.1",
    )  # fmt: skip


class Analysis(_Strict):
    """Analysis stored with the results."""

    min_prominence: float = Field(
        DEFAULT_MIN_PROMINENCE, ge=0, description="smallest resonance-peak prominence "
        "[relative amplitude, -]",
    )  # fmt: skip
    modes: bool = Field(True, description="linearised natural frequencies per condition")
    linearisation: Linearisation = Field(
        "describing", description="viscoelastic linearisation: flat | loading | describing "
        "(see kneesim.analysis.modes)",
    )  # fmt: skip


#: A value of a swept key: a number, a text (``5%``, a parameter-set name) or true/false.
SweptValue = bool | int | float | str
#: Most swept keys of one sweep [-], most values of one key [-] and most points of their
#: cross product [-]: every point builds and holds its own knee in every worker (a knee is
#: of the order of a megabyte), so the limit keeps a sweep's memory bounded.
MAX_SWEPT_KEYS = 8
MAX_SWEPT_VALUES = 100
MAX_PARAMETER_POINTS = 256
#: A dotted key as ``--set`` takes it.
DOTTED_KEY_PATTERN = r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z0-9_]+)*$"
#: Scenario keys a sweep cannot sweep over, and what to use instead.
UNSWEPT_KEYS = {
    "sweep": "the sweep block itself; set it directly",
    "output": "where the sweep writes; one file holds every point",
    "exercise": "one exercise per sweep; run one sweep per exercise",
    "deficiencies": "the ligament condition; use sweep.conditions (-l/-s, --condition)",
    "ligament_model": "the ligament model; use sweep.models (--model)",
    "excitation.frequencies_hz": "the frequency dimension; use excitation.frequencies_hz (-f)",
}
#: Names a swept key cannot have: the dimensions and datasets of the sweep files.
RESERVED_NAMES = frozenset({
    "condition", "model", "frequency", "fibre", "component", "case", "peak", "mode",
    "linearisation", "amplitude", "strength", "status", "flexion", "force", "time",
    "parameter_point", "runs", "cases", "conditions", "analysis", "scenario", "parameters",
})  # fmt: skip
#: JSON Schema of ``sweep.parameters`` (the limits on counts are left to validation).
SWEEP_PARAMETERS_JSON_SCHEMA = {
    "type": "object",
    "propertyNames": {"pattern": DOTTED_KEY_PATTERN},
    "maxProperties": MAX_SWEPT_KEYS,
    "additionalProperties": {
        "type": "array", "minItems": 1, "maxItems": MAX_SWEPT_VALUES, "uniqueItems": True,
        "items": {"type": ["number", "string", "boolean"]},
    },
}  # fmt: skip


def unswept_reason(key: str) -> str | None:
    """Why ``key`` cannot be swept (None: it can)."""
    for prefix, reason in UNSWEPT_KEYS.items():
        if key == prefix or key.startswith(prefix + "."):
            return reason
    if key in RESERVED_NAMES:
        return "a name of the sweep file's own dimensions"
    return None


def _swept_values(value: Any) -> Any:
    """The values of ``sweep.parameters`` with numbers written as text (``1e8``, which
    YAML 1.1 reads as a string) read as numbers, as ``--set`` reads them."""
    from kneesim.config.settings import parse_value

    if not isinstance(value, dict):
        return value
    return {key: [parse_value(v) if isinstance(v, str) else v for v in values]
            if isinstance(values, list) else values for key, values in value.items()}


def _value_identity(value: SweptValue) -> tuple[str, object]:
    """Equal for values that would be one coordinate value (1 and 1.0 are the same)."""
    if isinstance(value, bool):
        return "bool", value
    if isinstance(value, int | float):
        return "number", float(value)
    return "text", value


def check_swept_parameters(parameters: dict[str, list]) -> None:
    """Counts, key spelling and distinct values of ``sweep.parameters`` (a ValueError
    naming the key otherwise)."""
    import re

    if len(parameters) > MAX_SWEPT_KEYS:
        raise ValueError(f"{len(parameters)} swept keys, more than the limit of "
                         f"{MAX_SWEPT_KEYS}")  # fmt: skip
    points = 1
    for key, values in parameters.items():
        if not re.fullmatch(DOTTED_KEY_PATTERN, key):
            raise ValueError(f"{key!r} is not a dotted key like contact.tibiofemoral."
                             "stiffness_n_per_m2")  # fmt: skip
        reason = unswept_reason(key)
        if reason is not None:
            raise ValueError(f"{key} cannot be swept ({reason})")
        if not values:
            raise ValueError(f"{key}: give at least one value")
        if len(values) > MAX_SWEPT_VALUES:
            raise ValueError(f"{key}: {len(values)} values, more than the limit of "
                             f"{MAX_SWEPT_VALUES}")  # fmt: skip
        if len({_value_identity(v) for v in values}) != len(values):
            raise ValueError(f"{key}: values repeated: {values}; give each value once")
        points *= len(values)
    if points > MAX_PARAMETER_POINTS:
        raise ValueError(f"the swept keys give {points} points, more than the limit of "
                         f"{MAX_PARAMETER_POINTS}; sweep fewer values")  # fmt: skip


class SweepSpec(_Strict):
    """The grid: conditions x ligament models x the base scenario's frequencies (x the
    values of the swept parameters)."""

    conditions: list[ConditionSpec] = Field(
        default_factory=list, description="ligament conditions (the intact reference is "
        "added unless reference: false)",
    )  # fmt: skip
    reference: bool = Field(True, description="include the intact knee as the reference")
    models: Annotated[list[LigamentModel], BeforeValidator(_models),
                      WithJsonSchema(MODELS_JSON_SCHEMA)] = Field(
        default_factory=lambda: list(ALL_MODELS), min_length=1,
        description="ligament models: elastic, viscoelastic, or both",
    )  # fmt: skip
    execution: Execution = Field(default_factory=Execution)
    analysis: Analysis = Field(default_factory=Analysis)
    parameters: Annotated[dict[str, list[SweptValue]], BeforeValidator(_swept_values),
                          WithJsonSchema(SWEEP_PARAMETERS_JSON_SCHEMA)] = Field(
        default_factory=dict, description="swept keys: any dotted key --set accepts (a "
        "scenario key or a parameter of the knee) -> its values; several keys give their "
        "cross product; each value builds its own knee; one grid dimension per key",
    )  # fmt: skip
    #: Swept keys given on the command line (``--sweep-param``), so errors name the option.
    _command_line_keys: frozenset[str] = PrivateAttr(default_factory=frozenset)

    @model_validator(mode="after")
    def _distinct(self) -> SweepSpec:
        if len(set(self.models)) != len(self.models):
            raise ValueError(f"models repeated: {self.models}")
        try:
            check_swept_parameters(self.parameters)
        except ValueError as exc:
            raise ValueError(f"parameters: {exc}") from None
        return self

    def swept_key_option(self, key: str) -> str:
        """How an error names a swept key: ``--sweep-param`` or ``sweep.parameters.KEY``."""
        return "--sweep-param" if key in self._command_line_keys else f"sweep.parameters.{key}"


#: Exercises a sweep can run (conditions x models; frequencies for the nervous leg).
SWEEP_EXERCISES = sweepable()


class SweepScenario(Scenario):
    """A sweep: the base run settings plus the ``sweep`` grid."""

    output: Output = Field(
        default_factory=lambda: Output(path=DEFAULT_SWEEP_OUTPUT, save_histories=False)
    )
    sweep: SweepSpec = Field(default_factory=SweepSpec)

    @model_validator(mode="before")
    @classmethod
    def _sweep_output_defaults(cls, data: Any) -> Any:
        """A sweep writes ``results/sweep.h5`` without histories unless told otherwise."""
        if isinstance(data, dict) and isinstance(data.get("output"), dict):
            output = {"path": DEFAULT_SWEEP_OUTPUT, "save_histories": False, **data["output"]}
            data = {**data, "output": output}
        return data

    @model_validator(mode="after")
    def _grid_keys_in_sweep(self) -> SweepScenario:
        if self.exercise not in SWEEP_EXERCISES:
            raise ValueError(f"a sweep runs one of {', '.join(SWEEP_EXERCISES)}, not "
                             f"{self.exercise}; set exercise: accordingly")
        for key, where in (("deficiencies", "sweep.conditions[].deficiencies"),
                           ("ligament_model", "sweep.models")):  # fmt: skip
            if key in self.model_fields_set:
                raise ValueError(f"{key} belongs to the grid in a sweep file; use {where}")
        return self

    def base_scenario(self) -> Scenario:
        """The run scenario shared by every case (grid keys left at their defaults)."""
        data = self.model_dump(exclude={"sweep", *self.foreign_blocks()})
        return Scenario.model_validate(data)


#: JSON Schema dialect of ``kneesim schema``.
JSON_SCHEMA_DIALECT = "https://json-schema.org/draft/2020-12/schema"
#: Files of the shipped schemas, in the repository's ``schema/`` folder.
SCHEMA_FILES = {False: "kneesim-scenario.schema.json", True: "kneesim-sweep.schema.json"}


def _exercise_blocks_rules(model: type[Scenario]) -> list[dict[str, Any]]:
    """JSON Schema rules rejecting the blocks of other exercises (as validation does)."""
    default = model.model_fields["exercise"].default
    rules = []
    for exercise in sorted(set(model.block_owners.values()) | {default}):
        foreign = sorted(k for k, owner in model.block_owners.items() if owner != exercise)
        condition: dict[str, Any] = {"properties": {"exercise": {"const": exercise}}}
        if exercise != default:  # a file without exercise: runs the default one
            condition["required"] = ["exercise"]
        rules.append({"if": condition, "then": {"properties": {k: False for k in foreign}}})
    return rules


def json_schema(sweep: bool = False) -> dict[str, Any]:
    """The JSON Schema of run scenarios (or of sweep files), as editors use it.

    pydantic's schema of the scenario model, plus what the model checks in code and a
    schema can say: the blocks of other exercises are refused, and (sweeps) the grid keys
    ``deficiencies`` and ``ligament_model`` and the exercises a sweep cannot run. Checks
    across values (a period within ``max_duration_s``, one amplitude per frequency) are
    left to ``kneesim validate``.
    """
    from kneesim import __version__

    model = SweepScenario if sweep else Scenario
    body = model.model_json_schema()
    if sweep:
        body["properties"]["exercise"]["enum"] = list(SWEEP_EXERCISES)
        for key in ("deficiencies", "ligament_model"):
            body["properties"][key] = False
    body["allOf"] = _exercise_blocks_rules(model)
    kind = "sweep" if sweep else "scenario"
    return {"$schema": JSON_SCHEMA_DIALECT,
            "$id": f"urn:kneesim:{kind}-schema:{__version__}",
            "title": f"kneesim {kind} file", **{k: v for k, v in body.items() if k != "title"}}


def json_schema_text(sweep: bool = False) -> str:
    """:func:`json_schema` as the text of the shipped file (2-space indent, newline)."""
    import json

    return json.dumps(json_schema(sweep), indent=2) + "\n"


def is_sweep_mapping(raw: dict[str, Any]) -> bool:
    """Whether a scenario mapping describes a sweep (has a top-level ``sweep`` key)."""
    return SWEEP_KEY in raw


def is_sweep_file(path: Path) -> bool:
    """Whether the YAML file at ``path`` is a sweep scenario (cheap; no validation)."""
    try:
        return is_sweep_mapping(load_yaml_mapping(Path(path)))
    except Exception:  # noqa: BLE001 - unreadable files are for the run command to report
        return False


def sweep_from_mapping(raw: dict[str, Any], source: str) -> SweepScenario:
    """Validate a sweep mapping; errors name ``source`` and the dotted key."""
    try:
        return SweepScenario.model_validate(raw)
    except ValidationError as exc:
        raise validation_error_to_user_error(exc, source) from None


def load_sweep_scenario(path: Path) -> tuple[SweepScenario, dict[str, Any]]:
    """Read a sweep scenario or a plain run scenario (then a one-condition grid).

    A run scenario without ``sweep`` becomes a sweep of its own deficiencies and ligament
    model over its frequencies, with the intact reference, so ``kneesim sweep --scenario``
    accepts either kind of file (a run file's output path is not the sweep's: a sweep of it
    writes ``results/sweep.h5``). The output path is relative to the scenario file's folder.
    """
    raw = load_yaml_mapping(Path(path), "scenario")
    folder = Path(path).parent  # the output path is relative to the scenario file
    if is_sweep_mapping(raw):
        return sweep_from_mapping(with_relative_output(raw, folder, DEFAULT_SWEEP_OUTPUT),
                                  str(path)), raw  # fmt: skip
    converted = dict(raw)
    deficiencies = converted.pop("deficiencies", {}) or {}
    model = converted.pop("ligament_model", None)
    sweep: dict[str, Any] = {"conditions": [{"deficiencies": deficiencies}] if deficiencies
                             else []}  # fmt: skip
    if model is not None:
        sweep["models"] = [model]
    converted["sweep"] = sweep
    if isinstance(converted.get("output"), dict):  # a run file's path is not the sweep's
        converted["output"] = {k: v for k, v in converted["output"].items() if k != "path"}
    converted = with_relative_output(converted, folder, DEFAULT_SWEEP_OUTPUT)
    return sweep_from_mapping(converted, str(path)), raw


def parse_strengths(values: list[str]) -> list[float]:
    """Strength fractions from repeatable, comma-separated ``--strength`` values.

    ``0.05``, ``5%`` and ``0.5,0`` are accepted; each must lie in [0, 1].
    """
    out = []
    for value in values:
        for item in str(value).split(","):
            if not item.strip():
                continue
            try:
                out.append(ConditionSpec(deficiencies={"ACL": item.strip()}).deficiencies["ACL"])
            except ValidationError:
                raise KneesimUserError(
                    f"bad strength {item.strip()!r}; write a fraction in [0, 1] like 0.05 or "
                    "a percentage like 5%", key="--strength",
                ) from None  # fmt: skip
    return out


def parse_condition(text: str, option: str = "--condition") -> dict[str, float]:
    """``"ACL=0.05,MCL=0"`` (or ``ACL=5%``) as deficiencies; a user error otherwise."""
    deficiencies: dict[str, Any] = {}
    for item in str(text).split(","):
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise KneesimUserError(f"expected LIGAMENT=STRENGTH pairs like ACL=0.05,MCL=0, got "
                                   f"{item.strip()!r}", key=option)  # fmt: skip
        if name in deficiencies:
            raise KneesimUserError(f"{name} is given twice in one condition", key=option)
        deficiencies[name] = value.strip()
    try:
        return dict(ConditionSpec(deficiencies=deficiencies).deficiencies)
    except ValidationError as exc:
        raise KneesimUserError(f"{text!r}: " + exc.errors()[0]["msg"].removeprefix(
            "Value error, "), key=option) from None  # fmt: skip


def paired_conditions(pairs: list[tuple[str, list[str]]]) -> list[dict[str, float]]:
    """One single-ligament condition per strength of each ``(ligament, strengths)`` pair:
    ``[("ACL", ["0.1,0.05"]), ("PCL", ["0.5,0"])]`` gives ACL 10 %, ACL 5 %, PCL 50 %,
    PCL torn (never ACL x PCL combinations; combined deficiencies are ``--condition``)."""
    out: list[dict[str, float]] = []
    for ligament, strengths in pairs:
        if not strengths:
            raise KneesimUserError(f"-l {ligament} has no strength; give its -s right after "
                                   f"it, e.g. -l {ligament} -s 0.05", key="--ligament")  # fmt: skip
        for fraction in dict.fromkeys(parse_strengths(strengths)):
            condition = {ligament: fraction}
            if condition not in out:
                out.append(condition)
    return out


def with_overrides(
    scenario: SweepScenario, source: str, *, ligaments: list[str] | None = None,
    strengths: list[str] | None = None, frequencies_hz: list[float] | None = None,
    models: str | None = None, reference: bool | None = None,
    save_histories: bool | None = None, output: str | None = None,
    pairs: list[tuple[str, list[str]]] | None = None,
    conditions: list[dict[str, float]] | None = None,
    settings: list[tuple[str, Any]] | None = None,
    sweep_parameters: dict[str, list[Any]] | None = None,
) -> SweepScenario:  # fmt: skip
    """The scenario with command-line grid options applied (re-validated).

    The grid's conditions are replaced when any are given: ``pairs`` (each ``-l LIGAMENT``
    with the ``-s`` values that follow it, see :func:`paired_conditions`), then
    ``conditions`` (combined deficiencies, ``--condition ACL=0.05,MCL=0``). ``ligaments`` x
    ``strengths`` (every strength for every ligament) is the form for callers without the
    command-line order. ``settings`` are ``--set`` values
    (:func:`kneesim.config.settings.apply_settings`); ``sweep_parameters`` are swept keys
    (``--sweep-param``), added to (or replacing the same keys of) ``sweep.parameters``.
    """
    from kneesim.config.settings import apply_settings

    data = scenario.model_dump(mode="json", exclude_unset=False,
                               exclude=scenario.foreign_blocks())  # fmt: skip
    sweep = data["sweep"]
    grid: list[dict[str, float]] = []
    if ligaments or strengths:
        if not ligaments or not strengths:
            raise KneesimUserError("give --ligament and --strength together, e.g. "
                                   "--ligament ACL --strength 0.05", key="--ligament")  # fmt: skip
        fractions = list(dict.fromkeys(parse_strengths(strengths)))
        grid += [{lig: s} for lig in ligaments for s in fractions]
    grid += paired_conditions(pairs or [])
    for condition in conditions or []:
        if condition in grid:
            raise KneesimUserError(f"the condition {condition_label(condition)} is given twice",
                                   key="--condition")  # fmt: skip
        grid.append(condition)
    if grid:
        sweep["conditions"] = [{"deficiencies": c} for c in grid]
    if frequencies_hz is not None:
        data["excitation"]["frequencies_hz"] = frequencies_hz
    if models is not None:
        sweep["models"] = models
    if reference is not None:
        sweep["reference"] = reference
    if save_histories is not None:
        data["output"]["save_histories"] = save_histories
    if output is not None:
        data["output"]["path"] = output
    for key in ("deficiencies", "ligament_model"):
        data.pop(key, None)
    if settings:
        data = apply_settings(data, settings, SweepScenario.model_fields, source)
    return _with_swept(data, sweep_parameters or {}, source)


def _with_swept(data: dict[str, Any], swept: dict[str, list[Any]],
                source: str) -> SweepScenario:  # fmt: skip
    """The sweep mapping validated, with the command line's swept keys added to (or
    replacing the same keys of) ``sweep.parameters``; errors name ``--sweep-param``."""
    if swept:
        merged = {**data["sweep"].get("parameters", {}), **swept}
        try:
            check_swept_parameters(merged)
        except ValueError as exc:
            raise KneesimUserError(str(exc), source=source, key="--sweep-param") from None
        data["sweep"]["parameters"] = merged
    out = sweep_from_mapping(data, source)
    if swept:
        out.sweep._command_line_keys = frozenset(swept)  # noqa: SLF001
    return out


def parse_sweep_parameter(text: str, option: str = "--sweep-param") -> tuple[str, list[Any]]:
    """``KEY=v1,v2,...`` as ``(dotted key, [values])``, each value read as ``--set`` reads
    one (:func:`kneesim.config.settings.parse_setting`); a user error naming ``option``."""
    from kneesim.config.settings import parse_setting

    key, sep, values = str(text).partition("=")
    items = [v for v in values.split(",")] if sep else []
    if not sep or not values.strip() or any(not v.strip() for v in items):
        raise KneesimUserError(f"expected KEY=v1,v2,... with a dotted KEY, got {text!r}; e.g. "
                               "--sweep-param contact.tibiofemoral.stiffness_n_per_m2=6e7,1.2e8",
                               key=option)  # fmt: skip
    parsed = [parse_setting(f"{key}={v}", option) for v in items]
    key = parsed[0][0]
    return key, [v for _, v in parsed]


def parse_sweep_parameters(texts: list[str] | None,
                           option: str = "--sweep-param") -> dict[str, list[Any]]:  # fmt: skip
    """Every ``--sweep-param`` (a key given twice is a user error)."""
    out: dict[str, list[Any]] = {}
    for text in texts or []:
        key, values = parse_sweep_parameter(text, option)
        if key in out:
            raise KneesimUserError(f"{key} is swept twice; give all its values in one "
                                   f"{option} {key}=v1,v2", key=option)  # fmt: skip
        out[key] = values
    return out
