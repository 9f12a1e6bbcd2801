"""Command-line settings: ``--set KEY=VALUE`` applied to a scenario mapping before validation.

A setting is a dotted key and a value. A key whose first part is a scenario block
(``excitation.frequencies_hz=20``, ``knee.flexion_deg=80``) sets that key of the scenario; any
other key is a parameter of the knee (``contact.tibiofemoral.stiffness_n_per_m2=8e7``) and
becomes ``parameters.overrides`` of the scenario. The result is then validated exactly like
the file, so a bad value is the same one-line error, naming the dotted key.

Values are read as an integer, a float (``8e7``), or else a YAML value (``true``,
``[5, 10]``, ``"5%"``); anything else is a string.
"""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import yaml

from kneesim.config.inputs import YAML_LOADER
from kneesim.errors import KneesimUserError, excerpt

#: Most ``--set`` options of one command [-] (the parameter-override limit is separate).
MAX_SETTINGS = 100
#: Longest value text of one ``--set`` [characters] (a list of 1000 frequencies fits).
MAX_VALUE_TEXT = 20_000
#: The scenario key that holds the parameter overrides.
OVERRIDES_KEY = ("parameters", "overrides")
_DOTTED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*")

Setting = tuple[str, Any]


def parse_value(text: str) -> Any:
    """``"8e7"`` -> 8e7, ``"3"`` -> 3, ``"[5, 10]"`` -> [5, 10], ``"5%"`` -> ``"5%"``."""
    text = text.strip()
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    try:
        value = yaml.load(text, Loader=YAML_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError:
        return text
    return value if isinstance(value, list | dict | bool) or value is None else text


def parse_setting(text: str, option: str = "--set") -> Setting:
    """``KEY=VALUE`` as ``(dotted key, value)``; a user error naming ``option`` otherwise."""
    key, sep, value = str(text).partition("=")
    key = key.strip()
    if not sep or not _DOTTED.fullmatch(key):
        raise KneesimUserError(f"expected KEY=VALUE with a dotted KEY, got {excerpt(text)}; "
                               "e.g. --set knee.flexion_deg=80", key=option)  # fmt: skip
    if len(value) > MAX_VALUE_TEXT:
        raise KneesimUserError(f"the value of {key} has more than {MAX_VALUE_TEXT} characters",
                               key=option)  # fmt: skip
    parsed = parse_value(value)
    if isinstance(parsed, float) and not math.isfinite(parsed):
        raise KneesimUserError(f"{key}: {value.strip()} is not a finite number", key=option)
    return key, parsed


def parse_settings(texts: Iterable[str] | None, option: str = "--set") -> list[Setting]:
    """Every ``KEY=VALUE`` of a repeatable option (at most :data:`MAX_SETTINGS`)."""
    texts = list(texts or [])
    if len(texts) > MAX_SETTINGS:
        raise KneesimUserError(f"{len(texts)} settings, more than the limit of {MAX_SETTINGS}",
                               key=option)  # fmt: skip
    return [parse_setting(t, option) for t in texts]


def apply_settings(raw: dict[str, Any], settings: Iterable[Setting],
                   scenario_keys: Iterable[str], source: str) -> dict[str, Any]:  # fmt: skip
    """A copy of the scenario mapping ``raw`` with ``settings`` applied.

    ``scenario_keys`` are the scenario's top-level keys; a setting whose first part is not
    one of them goes into ``parameters.overrides`` under its whole dotted key (so is checked
    against the parameter file when the knee is built).
    """
    out = copy.deepcopy(raw)
    known = set(scenario_keys)
    for key, value in settings:
        parts = key.split(".")
        if parts[0] not in known:
            parts = [*OVERRIDES_KEY, key]
        elif tuple(parts[:2]) == OVERRIDES_KEY and len(parts) > 2:
            parts = [*OVERRIDES_KEY, ".".join(parts[2:])]
        node = out
        for depth, part in enumerate(parts[:-1]):
            child = node.setdefault(part, {})
            if child is None:
                child = node[part] = {}
            if not isinstance(child, dict):
                where = ".".join(parts[: depth + 1])
                raise KneesimUserError(f"cannot set {key}: {where} is not a block in the "
                                       "scenario", source=source, key="--set")  # fmt: skip
            node = child
        node[parts[-1]] = value
    return out


#: The scenario file being loaded with command-line settings, and those settings.
_ACTIVE: ContextVar[tuple[Path, tuple[Setting, ...], frozenset[str]] | None] = ContextVar(
    "kneesim_command_line_settings", default=None)


@contextmanager
def command_line_settings(scenario: Path, settings: Iterable[Setting],
                          scenario_keys: Iterable[str]) -> Iterator[None]:  # fmt: skip
    """While active, reading the scenario file ``scenario`` applies ``settings`` to it.

    Every reader of the scenario within one command (the output check, the run, the
    validation) then sees the same settings; other files are not affected.
    """
    settings = tuple(settings)
    if not settings:
        yield
        return
    token = _ACTIVE.set((Path(scenario).resolve(), settings, frozenset(scenario_keys)))
    try:
        yield
    finally:
        _ACTIVE.reset(token)


def settings_for(path: Path, raw: Any) -> Any:
    """``raw`` (the mapping read from ``path``) with the active settings if ``path`` is
    the scenario they were given for; ``raw`` itself otherwise."""
    active = _ACTIVE.get()
    if active is None or not isinstance(raw, dict):
        return raw
    scenario, settings, keys = active
    try:
        same = Path(path).resolve() == scenario
    except OSError:
        return raw
    return apply_settings(raw, settings, keys, str(path)) if same else raw


def active_setting_keys() -> set[str]:
    """Dotted keys the active command-line settings give (to report them without a line)."""
    active = _ACTIVE.get()
    return set() if active is None else {key for key, _ in active[1]}
