"""The exercises kneesim knows, and the scenario model they make together.

One line per exercise in :data:`EXERCISES`; everything else (the runner, the command line,
``validate``, ``plot``, ``compare``, the sweep engine) looks exercises up here by the
scenario's or the result file's ``exercise`` name. :data:`Scenario` is the shared scenario
schema (:class:`kneesim.config.scenario.ScenarioBase`) plus every exercise's blocks.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kneesim.config.scenario import ScenarioBase, compose_scenario, validate_scenario
from kneesim.config.yaml_io import load_yaml_mapping
from kneesim.errors import KneesimUserError
from kneesim.exercises.base import Exercise
from kneesim.exercises.drawer import Drawer
from kneesim.exercises.knee_extension import KneeExtension
from kneesim.exercises.laxity import Laxity
from kneesim.exercises.nervous_leg import NervousLeg
from kneesim.exercises.passive_flexion import PassiveFlexion
from kneesim.exercises.seated import StaticEquilibrium

#: Every exercise, by its scenario name; the first is the default of a scenario.
EXERCISES: dict[str, Exercise] = {e.name: e for e in (
    NervousLeg(),
    StaticEquilibrium(),
    Drawer(),
    KneeExtension(),
    PassiveFlexion(),
    Laxity(),
)}  # fmt: skip

#: The scenario model: the shared blocks plus each exercise's own.
Scenario: type[ScenarioBase] = compose_scenario(
    tuple(EXERCISES), next(iter(EXERCISES)),
    [(b.key, b.model, b.description) for e in EXERCISES.values() for b in e.blocks],
    owners={b.key: e.name for e in EXERCISES.values() for b in e.blocks},
)


def get_exercise(name: str, source: str | None = None) -> Exercise:
    """The exercise called ``name``; a user error naming the known ones otherwise."""
    try:
        return EXERCISES[name]
    except KeyError:
        raise KneesimUserError(f"unknown exercise {name!r}; kneesim knows "
                               + ", ".join(EXERCISES), source=source, key="exercise") from None


def sweepable() -> tuple[str, ...]:
    """Names of the exercises a sweep can run."""
    return tuple(name for name, e in EXERCISES.items() if e.sweep is not None)


def load_scenario(path: Path) -> tuple[ScenarioBase, dict[str, Any]]:
    """Read and validate a scenario file; returns the model and the raw mapping."""
    raw = load_yaml_mapping(Path(path), "scenario")
    return validate_scenario(Scenario, raw, str(path), relative_to=Path(path).parent), raw
