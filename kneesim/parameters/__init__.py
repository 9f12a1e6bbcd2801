"""Parameter sets: data files with units and sources, loaded and validated once."""

from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from kneesim.config.yaml_io import load_yaml_mapping, validation_error_to_user_error
from kneesim.errors import KneesimUserError
from kneesim.parameters.schema import BoneProfiles, ParameterSet

DEFAULT_PARAMETER_SET = "default_knee.yaml"


def data_path(name: str) -> Path:
    """Path of a data file shipped in ``kneesim/parameters/data``."""
    return Path(str(resources.files("kneesim.parameters") / "data" / name))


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
    path = data_path(DEFAULT_PARAMETER_SET) if path is None else Path(path)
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
    return params, profiles, path
