"""Scenario schema: what a study asks for, validated once at load time.

The blocks every exercise shares live here (:class:`ScenarioBase`); each exercise adds its
own blocks (declared in its module), and :func:`compose_scenario` joins them into the one
scenario model (:data:`kneesim.exercises.registry.Scenario`), so this package never
imports the exercises.

Every field documents its unit. Unknown keys are rejected (``extra="forbid"``), so a typo
is an error with the file and the dotted key, never a silently ignored setting. Strength
fractions may be written as ``0.05`` or ``"5%"``. Every number must be finite and within
its stated range; lists that drive work are bounded (:mod:`kneesim.config.limits`), and a
period of every nervous-leg frequency must fit within ``max_duration_s``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    WithJsonSchema,
    create_model,
    model_validator,
)

from kneesim.anatomy import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.config.limits import MAX_FREQUENCIES, check_list_sizes
from kneesim.config.yaml_io import line_of, validation_error_to_user_error
from kneesim.errors import KneesimUserError

#: Table 6 of the thesis: A f^2 = 0.625 m Hz^2, i.e. a constant acceleration amplitude
#: A (2 pi f)^2 = 24.67 m/s^2.
TABLE6_ACCELERATION_M_PER_S2 = 0.625 * (2 * 3.141592653589793) ** 2


def _fraction(value: Any) -> Any:
    """Accept ``0.05`` or ``"5%"`` (percent) for a strength fraction."""
    if isinstance(value, str):
        text = value.strip()
        try:
            return float(text[:-1]) / 100.0 if text.endswith("%") else float(text)
        except ValueError:
            message = f"not a fraction or a percentage: {value!r} (write 0.05 or '5%')"
            raise ValueError(message) from None
    return value


def _frequency_list(value: Any) -> Any:
    return [value] if isinstance(value, int | float) else value


#: JSON Schema of a strength fraction: a number in [0, 1], or a string holding one, or a
#: percentage in [0, 100] ("5%"), as :func:`_fraction` reads them.
FRACTION_JSON_SCHEMA = {"anyOf": [
    {"type": "number", "minimum": 0.0, "maximum": 1.0},
    {"type": "string", "pattern": r"^\s*(0*\.\d+|0+(\.\d*)?|0*1(\.0*)?)\s*$"},
    {"type": "string", "pattern": r"^\s*(0*\d{1,2}(\.\d*)?|0*100(\.0*)?|\.\d+)\s*%\s*$"},
], "description": "strength fraction [-]: 0.05 or '5%'; 0 = torn, 1 = intact"}  # fmt: skip
Fraction = Annotated[float, BeforeValidator(_fraction), Field(ge=0.0, le=1.0),
                     WithJsonSchema(FRACTION_JSON_SCHEMA)]  # fmt: skip
#: JSON Schema of the names a ``deficiencies`` mapping may use.
LIGAMENT_NAMES_JSON_SCHEMA = {"propertyNames": {"enum": [*LIGAMENT_FIBRES, *FIBRE_NAMES]}}
#: Excitation frequency range [Hz]: below 0.1 Hz a period outlasts any sensible run.
MIN_FREQUENCY_HZ, MAX_FREQUENCY_HZ = 0.1, 1000.0
PositiveHz = Annotated[float, Field(ge=MIN_FREQUENCY_HZ, le=MAX_FREQUENCY_HZ)]
_HZ_JSON_SCHEMA = {"type": "number", "minimum": MIN_FREQUENCY_HZ, "maximum": MAX_FREQUENCY_HZ}
#: JSON Schema of ``frequencies_hz``: one frequency or a list of them.
FREQUENCIES_JSON_SCHEMA = {"anyOf": [
    _HZ_JSON_SCHEMA,
    {"type": "array", "items": _HZ_JSON_SCHEMA, "minItems": 1, "maxItems": MAX_FREQUENCIES},
]}  # fmt: skip
#: Largest integrator step budget per run [-] (the compiled solvers count in int64).
MAX_SOLVER_STEPS = 100_000_000


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Excitation(_Strict):
    frequencies_hz: Annotated[list[PositiveHz], BeforeValidator(_frequency_list),
                              WithJsonSchema(FREQUENCIES_JSON_SCHEMA)] = Field(
        default_factory=lambda: [5.0, 10.0, 15.0, 20.0, 22.5, 25.0, 27.5, 30.0, 32.5, 35.0,
                                 37.5, 40.0],  # fmt: skip
        min_length=1, max_length=MAX_FREQUENCIES,
        description="ankle excitation frequency or list [Hz], 0.1-1000 Hz; default: thesis "
        "Table 6",
    )
    amplitude_law: Literal["table6", "constant_acceleration", "explicit"] = Field(
        "table6",
        description="table6: A = 0.625/f^2 m; constant_acceleration: A = a/(2 pi f)^2; "
        "explicit: amplitudes_m, one per frequency",
    )
    acceleration_m_per_s2: float = Field(
        TABLE6_ACCELERATION_M_PER_S2, gt=0, le=1000.0,
        description="for constant_acceleration [m/s^2], at most 1000 (about 100 g)"
    )
    amplitudes_m: list[Annotated[float, Field(gt=0, lt=0.1)]] | None = Field(
        None, description="for explicit: ankle amplitude per frequency [m]"
    )
    ramp_periods: float = Field(2.0, ge=0, le=50, description="C2 ramp of the excitation [periods]")

    @model_validator(mode="after")
    def _explicit_matches(self) -> Excitation:
        if self.amplitude_law == "explicit":
            if self.amplitudes_m is None or len(self.amplitudes_m) != len(self.frequencies_hz):
                raise ValueError("amplitudes_m must list one amplitude [m] per frequency")
        elif self.amplitudes_m is not None:
            raise ValueError("amplitudes_m is only used with amplitude_law: explicit")
        return self

    def amplitude_m(self, index: int) -> float:
        f = self.frequencies_hz[index]
        if self.amplitude_law == "explicit":
            return self.amplitudes_m[index]
        if self.amplitude_law == "constant_acceleration":
            return self.acceleration_m_per_s2 / (2 * 3.141592653589793 * f) ** 2
        return 0.625 / f**2


class SteadyState(_Strict):
    rtol: float = Field(1e-4, gt=0, lt=1, description="relative amplitude change per period [-]")
    consecutive_periods: int = Field(3, ge=1, le=100, description="periods that must agree")
    min_periods: int = Field(6, ge=1, le=10_000, description="periods run at least [-]")
    max_duration_s: float = Field(4.0, gt=0, le=600, description="simulated time limit [s]")
    samples_per_period: int = Field(100, ge=16, le=10000, description="output samples per period")


#: Default (rtol, atol) per integrator and ligament model [-, rad and rad/s].
#:
#: * DOPRI5 (explicit, 5th order) for both models of the default knee (its fibres are not
#:   pre-tensioned, so the strain-rate factor does not make them stiff dampers). Viscoelastic
#:   runs are damped and settle to a steady state; at rtol = 1e-4 their relative amplitudes
#:   lie within 9e-5 of an rtol = 1e-6 run over the whole 192-case thesis grid (ACL 10 %,
#:   40 Hz the largest) and within 9.1e-5 of an rtol = 1e-11 run (ACL 5 % and 10 %, 30 and
#:   40 Hz), with 53 % fewer right-hand-side evaluations (362,394 against 763,000 on the
#:   grid). Elastic runs are undamped: the free oscillation the ramp starts beats with the
#:   forced response and the amplitude of the measured window is sensitive to it (2.4e-4
#:   from the rtol = 1e-11 run at rtol = 1e-6, 5.5e-4 at 1e-4 for ACL 5 % at 30 Hz), so they
#:   keep rtol = 1e-6.
#: * The L-stable Rosenbrock 2(3) for stiff knees (the granados2015_table5 set, whose taut
#:   ACLpos is a ~3e5 N s/m damper in viscoelastic runs): second order, so it needs
#:   rtol = 1e-4 for the 1e-3 accuracy requirement (3.6e-4 at 37 Hz, ACL 10 %; 1.5e-3 at
#:   rtol = 1e-3).
#: * The Rosenbrock-W method ROS34PW2 (third order, L-stable, the Jacobian kept over steps)
#:   at rtol = 1e-4: 3.9e-5 from the reference on the default knee at 40 Hz (3.2e-4 at
#:   rtol = 1e-3).
#:
#: tests/test_accuracy.py checks every entry against an rtol = 1e-10 DOP853 reference;
#: docs/speed.md has the measurements.
DEFAULT_TOLERANCES = {
    "dopri5": {"elastic": (1e-6, 1e-9), "viscoelastic": (1e-4, 1e-9)},
    "rosenbrock23": {"elastic": (1e-4, 1e-7), "viscoelastic": (1e-4, 1e-7)},
    "ros34pw2": {"elastic": (1e-4, 1e-7), "viscoelastic": (1e-4, 1e-7)},
}


class Solver(_Strict):
    method: Literal["auto", "dopri5", "rosenbrock23", "ros34pw2"] = Field(
        "auto", description="auto: dopri5 (both ligament models); rosenbrock23 or ros34pw2 "
        "(Rosenbrock-W, the Jacobian kept over steps) for stiff knees such as the "
        "granados2015_table5 set's viscoelastic runs",
    )
    rtol: float | None = Field(None, gt=0, lt=1e-1, description="relative tolerance [-]; "
                               "default per method and ligament model (dopri5 1e-6 "
                               "elastic, 1e-4 viscoelastic; rosenbrock23 and ros34pw2 "
                               "1e-4)")
    atol: float | None = Field(None, gt=0, lt=1e-2, description="absolute tolerance "
                               "[rad, rad/s]; default per method (1e-9, 1e-7)")
    max_step_s: float = Field(1e-3, ge=1e-7, le=1, description="largest step [s]")
    max_steps: int = Field(5_000_000, ge=100, le=MAX_SOLVER_STEPS,
                           description="step limit per run [-]")

    def resolved(self, ligament_model: str) -> tuple[str, float, float]:
        """Integrator name, rtol and atol actually used for a ligament model (``auto`` is
        dopri5 for both models; the default tolerances depend on the model)."""
        method = self.method
        if method == "auto":
            method = "dopri5"
        rtol, atol = DEFAULT_TOLERANCES[method][ligament_model]
        return method, self.rtol or rtol, self.atol or atol


class Knee(_Strict):
    flexion_deg: float = Field(90.0, ge=30.0, le=120.0, description="seated knee flexion [deg]")


class Parameters(_Strict):
    set: str | None = Field(
        None, description="name of a shipped parameter set (kneesim parameter-sets lists "
        "them); default: the default set; not together with file",
    )  # fmt: skip
    file: str | None = Field(None, description="parameter-set YAML, relative to the scenario")
    overrides: dict[str, Any] = Field(
        default_factory=dict, description="dotted-key overrides, e.g. contact.coarse_points: 512"
    )

    @model_validator(mode="after")
    def _one_source(self) -> Parameters:
        if self.set is not None and self.file is not None:
            raise ValueError("give either set (a shipped parameter set) or file, not both")
        return self


class Output(_Strict):
    path: str = Field("results/run.h5", description="HDF5 result file, relative to the "
                      "scenario file's folder (the default too); -o on the command line is "
                      "relative to the current directory")
    save_histories: bool = Field(True, description="store full time histories")


def misplaced_message(owner: str, exercise: str) -> str:
    """What is wrong with a block of exercise ``owner`` in a scenario of ``exercise``."""
    return (f"this block belongs to exercise: {owner}, not to {exercise}; remove it or "
            "change exercise:")


class ScenarioBase(_Strict):
    """The part of a kneesim scenario every exercise shares."""

    #: Exercise-specific block -> the exercise that reads it (set by :func:`compose_scenario`).
    block_owners: ClassVar[Mapping[str, str]] = {}

    exercise: str = Field("nervous_leg", description="which test to run")
    description: str = ""
    ligament_model: Literal["elastic", "viscoelastic"] = Field(
        "viscoelastic", description="alpha = 1 (elastic) or alpha(strain rate) (Eq. 41)"
    )
    deficiencies: dict[str, Fraction] = Field(
        default_factory=dict,
        description="strength fraction per ligament (ACL, PCL, MCL, LCL, PSCAP) or fibre; "
        "0.05 or '5%'; 0 removes it", json_schema_extra=LIGAMENT_NAMES_JSON_SCHEMA,
    )
    knee: Knee = Field(default_factory=Knee)
    solver: Solver = Field(default_factory=Solver)
    parameters: Parameters = Field(default_factory=Parameters)
    output: Output = Field(default_factory=Output)

    @model_validator(mode="before")
    @classmethod
    def _bounded_lists(cls, data: Any) -> Any:
        check_list_sizes(data)
        return data

    @classmethod
    def misplaced_blocks(cls, data: Any) -> list[tuple[str, str]]:
        """``(key, owner)`` of each block of ``data`` that another exercise reads."""
        if not isinstance(data, dict):
            return []
        exercise = data.get("exercise", cls.model_fields["exercise"].default)
        if not isinstance(exercise, str):
            return []
        return [(key, cls.block_owners[key]) for key in data
                if cls.block_owners.get(key, exercise) != exercise]  # fmt: skip

    @model_validator(mode="before")
    @classmethod
    def _blocks_of_the_exercise(cls, data: Any) -> Any:
        """A block another exercise reads (``excitation:`` in a drawer scenario) is an
        error: it would be silently ignored."""
        for key, owner in cls.misplaced_blocks(data):
            raise ValueError(f"{key}: {misplaced_message(owner, data['exercise'])}")
        return data

    def foreign_blocks(self) -> set[str]:
        """The exercise-specific blocks this scenario's exercise does not read."""
        return {k for k, owner in self.block_owners.items() if owner != self.exercise}

    @model_validator(mode="after")
    def _frequencies_fit_the_duration(self) -> ScenarioBase:
        if self.exercise != "nervous_leg":
            return self
        f, limit_s = min(self.excitation.frequencies_hz), self.steady_state.max_duration_s
        if 1.0 / f > limit_s * (1 + 1e-9):
            raise ValueError(
                f"excitation.frequencies_hz: a period at {f:g} Hz lasts {1.0 / f:.4g} s, more "
                f"than steady_state.max_duration_s = {limit_s:g} s; raise max_duration_s (at "
                "most 600) or drop the frequency")  # fmt: skip
        return self

    @model_validator(mode="after")
    def _known_names(self) -> ScenarioBase:
        known = set(LIGAMENT_FIBRES) | set(FIBRE_NAMES)
        for name in self.deficiencies:
            if name not in known:
                raise ValueError(
                    f"unknown ligament or fibre {name!r}; use one of "
                    + ", ".join([*LIGAMENT_FIBRES, *FIBRE_NAMES])
                )
        return self


def compose_scenario(
    exercises: Sequence[str], default: str,
    blocks: Sequence[tuple[str, type[BaseModel], str]],
    owners: Mapping[str, str] | None = None,
) -> type[ScenarioBase]:  # fmt: skip
    """The scenario model of these exercises: :class:`ScenarioBase` plus their blocks.

    Parameters
    ----------
    exercises : sequence of str
        The allowed values of ``exercise:``.
    default : str
        The exercise of a scenario that names none.
    blocks : sequence of (key, model, description)
        One top-level block per entry, defaulting to the model's defaults.
    owners : mapping of block key to exercise name, optional
        The exercise that reads each block; a scenario of another exercise that gives the
        block is rejected.
    """
    fields: dict[str, Any] = {
        "exercise": (Literal[tuple(exercises)], Field(default, description="which test to run")),
    }
    for key, model, description in blocks:
        if key in fields or key in ScenarioBase.model_fields:
            raise ValueError(f"scenario block {key!r} is declared twice")
        fields[key] = (model, Field(default_factory=model, description=description))
    model = create_model("Scenario", __base__=ScenarioBase, __doc__="A kneesim study.",
                         **fields)  # fmt: skip
    model.block_owners = dict(owners or {})
    return model


def with_relative_output(raw: dict[str, Any], folder: Path, default: str) -> dict[str, Any]:
    """``raw`` with its ``output.path`` (or ``default`` when it names none) taken relative
    to ``folder``, the scenario file's folder; an absolute path is kept as written.

    Every path a scenario names is relative to the scenario file: the parameter file, the
    quadriceps table and, with this, the output.
    """
    output = raw.get("output", {})
    output = {} if output is None else output
    if not isinstance(output, dict):
        return raw  # validation reports it
    path = output.get("path", default)
    if not isinstance(path, str) or not path or Path(path).is_absolute():
        return raw
    return {**raw, "output": {**output, "path": (Path(folder) / path).as_posix()}}


def validate_scenario(model: type[ScenarioBase], raw: dict[str, Any], source: str,
                      relative_to: Path | None = None):  # fmt: skip
    """Validate a scenario mapping; errors name ``source`` and the dotted key.

    ``relative_to`` is the scenario file's folder: its output path is taken relative to it
    (:func:`with_relative_output`).
    """
    if relative_to is not None and isinstance(raw, dict):
        default = model.model_fields["output"].get_default(call_default_factory=True).path
        raw = with_relative_output(raw, relative_to, default)
    try:
        return model.model_validate(raw)
    except ValidationError as exc:
        raise validation_error_to_user_error(exc, source) from None


def misplaced_block_errors(model, raw: dict[str, Any], source: str,
                           lines: dict[tuple, int]) -> list[KneesimUserError]:  # fmt: skip
    """One error per block of ``raw`` that another exercise reads (``model``: a scenario
    model of :func:`kneesim.config.scenario.compose_scenario`)."""
    out = []
    for key, owner in model.misplaced_blocks(raw):
        line = line_of(lines, key)
        where = f"{source}: line {line}" if line is not None else source
        exercise = raw.get("exercise", model.model_fields["exercise"].default)
        out.append(KneesimUserError(misplaced_message(owner, exercise), source=where,
                                    key=key))  # fmt: skip
    return out
