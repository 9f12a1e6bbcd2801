"""Safe YAML loading that turns every failure into a one-line user error."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from kneesim.config.inputs import load_yaml_file
from kneesim.errors import KneesimUserError, excerpt

#: "dotted.key: message" at the start of a cross-field check's message.
_KEY_PREFIX = re.compile(r"^(?P<key>[a-z_]+(?:\.[a-z_]+)+): (?P<rest>.+)$", re.DOTALL)


def load_yaml_mapping(path: Path, what: str = "YAML") -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; errors name the file and the line.

    The file goes through the guarded reader (:mod:`kneesim.config.inputs`): regular file,
    size, UTF-8, nesting depth and alias expansion are checked before it is parsed.
    """
    data = load_yaml_file(Path(path), what)
    if not isinstance(data, dict):
        raise KneesimUserError("expected a mapping of keys at the top level", source=str(path))
    return data


def validation_error_to_user_error(exc: ValidationError, source: str) -> KneesimUserError:
    """First pydantic error as ``file: dotted.key: what is wrong (got ...)``.

    The offending value is quoted as a short excerpt (the message stays one line).
    """
    err = exc.errors()[0]
    key = ".".join(str(p) for p in err["loc"])
    msg = err["msg"]
    named = _KEY_PREFIX.match(msg.removeprefix("Value error, "))
    if named:  # a check across fields names its key first: "excitation.frequencies_hz: ..."
        key = ".".join(x for x in (key, named["key"]) if x)
        msg = named["rest"]
    key = key or "(top level)"
    if err["type"] == "extra_forbidden":
        msg = ("unknown key; remove it or check its spelling (see `kneesim schema`, or "
               "`kneesim schema --sweep` for a sweep file)")
    elif "input" in err and err["type"] != "missing":
        msg = f"{msg} (got {excerpt(err['input'])})"
    more = len(exc.errors()) - 1
    if more:
        msg += f" [and {more} more problem{'s' if more > 1 else ''}]"
    return KneesimUserError(msg, source=source, key=key)
