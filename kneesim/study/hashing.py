"""Hashes of resolved inputs, the keys of ``--resume``.

A case's hash covers everything that determines its stored result: the knee (the
parameter set as resolved YAML and the bone-profile coefficients), the fibre strengths,
the knee flexion, the ligament model, the excitation and steady-state settings, the
integrator settings, whether histories are stored, the case-record format, the kneesim
version and a digest of every kneesim source file (:func:`kneesim._cache.package_digest`),
so results of other code are never reused, even without a version bump. In a sweep over
parameters (``sweep.parameters``) the swept values of the case's point enter its
condition's hash too, so every point has its own hashes even where a value changes nothing
else; without swept parameters the hashes are those of a plain sweep. Floats enter
through ``repr`` (shortest round-trip form), so equal inputs give equal hashes on every
platform.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Sequence
from typing import Any

from pydantic import BaseModel

import kneesim
from kneesim._cache import package_digest
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import KneeModel

#: Version of the stored case record; bump when what a case stores changes.
CASE_RECORD_VERSION = "1"
#: Hex digits kept of the SHA-256 digest (128 bits).
HASH_HEX_DIGITS = 32


def _digest(payload: dict) -> str:
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:HASH_HEX_DIGITS]


def _floats(values: Sequence[float]) -> list[str]:
    return [repr(float(v)) for v in values]


def knee_fingerprint(knee: KneeModel, parameters_yaml: str) -> str:
    """Hash of the resolved parameter set and the bone-profile polynomials."""
    curves = {
        name: {"x": _floats(c.x_coefficients), "y": _floats(c.y_coefficients),
               "material_side": str(c.material_side)}
        for name, c in sorted(knee.curves.items())
    }  # fmt: skip
    return _digest({"parameters": parameters_yaml, "curves": curves})


def _swept(payload: dict, swept: dict[str, Any] | None) -> dict:
    """``payload`` with the swept values of a parameter point (unchanged without any)."""
    if swept:
        payload["swept"] = {k: repr(v) for k, v in swept.items()}
    return payload


def condition_hash(knee_hash: str, strengths: Sequence[float], flexion_rad: float,
                   swept: dict[str, Any] | None = None) -> str:  # fmt: skip
    """Hash of what a condition's seated equilibrium and modes depend on (``swept``: the
    values of the point's swept keys, if any)."""
    return strengths_hash(knee_hash, strengths, swept, {"flexion_rad": flexion_rad})


def strengths_hash(knee_hash: str, strengths: Sequence[float],
                   swept: dict[str, Any] | None = None,
                   inputs: dict[str, Any] | None = None) -> str:  # fmt: skip
    """Hash of a knee under a ligament condition (a case's settings are hashed with it;
    ``swept``: the values of the point's swept keys, if any; ``inputs``: what else the
    condition depends on, e.g. the seated flexion of the nervous leg's equilibrium)."""
    payload = {
        "kneesim_version": kneesim.__version__, "code": package_digest(),
        "record": CASE_RECORD_VERSION, "knee": knee_hash, "strengths": _floats(strengths),
    }  # fmt: skip
    payload.update({key: repr(value) for key, value in (inputs or {}).items()})
    return _digest(_swept(payload, swept))


def _fields(settings: Any) -> dict[str, Any]:
    """The fields of a case's settings: a dataclass, or a pydantic block (quasi-static)."""
    if isinstance(settings, BaseModel):
        return settings.model_dump()
    return dataclasses.asdict(settings)


def case_hash(
    condition: str, model: str, settings: Any, options: SolverOptions,
    save_histories: bool,
) -> str:  # fmt: skip
    """Hash of one case's resolved inputs (see the module docstring)."""
    return _digest({
        "condition": condition, "model": model,
        "settings": {k: repr(v) for k, v in _fields(settings).items()},
        "options": {k: repr(v) for k, v in dataclasses.asdict(options).items()},
        "save_histories": bool(save_histories),
    })  # fmt: skip
