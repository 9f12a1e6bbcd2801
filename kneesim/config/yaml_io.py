"""Safe YAML loading that turns every failure into a one-line user error."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from kneesim.errors import KneesimUserError


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; errors name the file and the line."""
    if not path.is_file():
        raise KneesimUserError("file not found; check the path", source=str(path))
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise KneesimUserError(
            f"malformed YAML at {where}: {problem}; fix the syntax", source=str(path)
        ) from None
    if not isinstance(data, dict):
        raise KneesimUserError("expected a mapping of keys at the top level", source=str(path))
    return data


def validation_error_to_user_error(exc: ValidationError, source: str) -> KneesimUserError:
    """First pydantic error as ``file: dotted.key: what is wrong (got ...)``."""
    err = exc.errors()[0]
    key = ".".join(str(p) for p in err["loc"]) or "(top level)"
    msg = err["msg"]
    if err["type"] == "extra_forbidden":
        msg = ("unknown key; remove it or check its spelling (see `kneesim schema`, or "
               "`kneesim schema --sweep` for a sweep file)")
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {err['input']!r})"
    more = len(exc.errors()) - 1
    if more:
        msg += f" [and {more} more problem{'s' if more > 1 else ''}]"
    return KneesimUserError(msg, source=source, key=key)
