"""Parameter sets: data files with units and sources, loaded and validated once."""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from kneesim.config.yaml_io import load_yaml_mapping, validation_error_to_user_error
from kneesim.errors import KneesimUserError
from kneesim.parameters.physical_checks import check_insertions
from kneesim.parameters.schema import BoneProfiles, ParameterSet

#: Named parameter sets shipped with kneesim: name -> file in ``kneesim/parameters/data``.
#: Each file's header says what the set is and where every value comes from
#: (docs/parameter-sets.md compares them).
PARAMETER_SETS = {
    "lenhart2015": "lenhart2015_knee.yaml",
    "granados2015_table5": "granados2015_table5_knee.yaml",
}
#: The set used when a scenario names none.
DEFAULT_SET_NAME = "lenhart2015"


def data_path(name: str) -> Path:
    """Path of a data file shipped in ``kneesim/parameters/data``."""
    return Path(str(resources.files("kneesim.parameters") / "data" / name))


def parameter_set_path(name: str, source: str | None = None, key: str = "parameters.set") -> Path:
    """File of the named parameter set; a user error naming the known sets otherwise."""
    if name not in PARAMETER_SETS:
        known = ", ".join(PARAMETER_SETS)
        raise KneesimUserError(f"unknown parameter set {name!r}; use one of {known} "
                               "(kneesim parameter-sets lists them)", source=source, key=key)
    return data_path(PARAMETER_SETS[name])


def describe_parameter_sets() -> list[tuple[str, str, bool]]:
    """``(name, description, is_default)`` of every shipped set."""
    out = []
    for name, file in PARAMETER_SETS.items():
        raw = load_yaml_mapping(data_path(file))
        out.append((name, " ".join(str(raw.get("description", "")).split()),
                    name == DEFAULT_SET_NAME))
    return out


def apply_overrides(data: dict[str, Any], overrides: dict[str, Any], source: str) -> dict:
    """Return a copy of ``data`` with dotted-key overrides applied (``a.b.c: value``)."""
    out = copy.deepcopy(data)
    for dotted, value in overrides.items():
        node = out
        parts = str(dotted).split(".")
        for part in parts[:-1]:
            if not isinstance(node, dict) or part not in node:
                raise KneesimUserError(
                    "no such parameter; check the dotted path against the parameter file",
                    source=source,
                    key=f"parameters.overrides.{dotted}",
                )
            node = node[part]
        if not isinstance(node, dict) or parts[-1] not in node:
            raise KneesimUserError(
                "no such parameter; check the dotted path against the parameter file",
                source=source,
                key=f"parameters.overrides.{dotted}",
            )
        node[parts[-1]] = value
    return out


def load_parameter_set(
    path: Path | None = None, overrides: dict[str, Any] | None = None, source: str | None = None
) -> tuple[ParameterSet, BoneProfiles, Path]:
    """Load and validate a parameter set and its bone profiles.

    Returns the validated set, its bone profiles and the resolved parameter file path.
    ``source`` names the scenario the overrides came from (for error messages).
    """
    path = parameter_set_path(DEFAULT_SET_NAME) if path is None else Path(path)
    raw = load_yaml_mapping(path, "parameter set")
    if overrides:
        raw = apply_overrides(raw, overrides, source or str(path))
    try:
        params = ParameterSet.model_validate(raw)
    except ValidationError as exc:
        raise validation_error_to_user_error(exc, source or str(path)) from None
    profile_path = path.parent / params.bone_profiles
    try:
        profiles = BoneProfiles.model_validate(load_yaml_mapping(profile_path, "bone profiles"))
    except ValidationError as exc:
        raise validation_error_to_user_error(exc, str(profile_path)) from None
    check_insertions(params, profiles, source or str(path))
    return params, profiles, path
