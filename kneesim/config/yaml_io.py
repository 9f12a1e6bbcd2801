"""Safe YAML loading that turns every failure into a one-line user error."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from kneesim.config.inputs import key_lines, load_yaml_file, read_text_file
from kneesim.config.settings import active_setting_keys, settings_for
from kneesim.errors import KneesimUserError, excerpt

#: "dotted.key: message" at the start of a cross-field check's message.
_KEY_PREFIX = re.compile(r"^(?P<key>[a-z_]+(?:\.[a-z_]+)*): (?P<rest>.+)$", re.DOTALL)


def load_yaml_mapping(path: Path, what: str = "YAML") -> dict[str, Any]:
    """Read a YAML file that must hold a mapping; errors name the file and the line.

    The file goes through the guarded reader (:mod:`kneesim.config.inputs`): regular file,
    size, UTF-8, nesting depth and alias expansion are checked before it is parsed.
    """
    data = load_yaml_file(Path(path), what)
    if not isinstance(data, dict):
        raise KneesimUserError("expected a mapping of keys at the top level", source=str(path))
    return settings_for(Path(path), data)  # the command's --set, for its scenario only


def _key_and_message(err: dict) -> tuple[str, str]:
    """The dotted key and the message of one pydantic error (see below)."""
    key = ".".join(str(p) for p in err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    named = _KEY_PREFIX.match(msg)
    if named:  # a check across fields names its key first: "excitation.frequencies_hz: ..."
        key = ".".join(x for x in (key, named["key"]) if x)
        msg = named["rest"]
    key = key or "(top level)"
    # a check across fields already says what is wrong (its input is the enclosing mapping)
    if not named and err["type"] == "extra_forbidden":
        msg = ("unknown key; remove it or check its spelling (see `kneesim schema`, or "
               "`kneesim schema --sweep` for a sweep file)")
    elif not named and "input" in err and err["type"] != "missing" and err["loc"]:
        msg = f"{msg} (got {excerpt(err['input'])})"
    return key, msg


def line_of(lines: dict[tuple, int], key: str) -> int | None:
    """Line of the dotted ``key`` (or of its nearest enclosing key that is in the file)."""
    parts: list = [int(p) if p.isdigit() else p for p in key.split(".")]
    while parts:
        if tuple(parts) in lines:
            return lines[tuple(parts)]
        parts.pop()
    return None


def scenario_key_lines(path: Path) -> dict[tuple, int]:
    """Line numbers of the keys of a scenario file (``{}`` if it cannot be read)."""
    try:
        return key_lines(read_text_file(Path(path), "scenario"))
    except KneesimUserError:
        return {}


def all_validation_errors(
    exc: ValidationError, source: str, lines: dict[tuple, int] | None = None,
) -> list[KneesimUserError]:
    """Every pydantic error as a user error ``file: line N: dotted.key: message``.

    ``lines`` maps key paths to lines (:func:`scenario_key_lines`); a key set from the
    command line (not in the file) is reported without a line, as "(from --set)".
    """
    out = []
    given = active_setting_keys()
    for err in exc.errors():
        key, msg = _key_and_message(err)
        line = line_of(lines or {}, key) if key != "(top level)" else None
        if any(key == g or key.startswith(g + ".") for g in given):
            line, msg = None, f"{msg} (from --set)"
        where = f"{source}: line {line}" if line is not None else source
        out.append(KneesimUserError(msg, source=where, key=key))
    return out


def validation_error_to_user_error(exc: ValidationError, source: str) -> KneesimUserError:
    """First pydantic error as ``file: dotted.key: what is wrong (got ...)``.

    The offending value is quoted as a short excerpt (the message stays one line).
    """
    key, msg = _key_and_message(exc.errors()[0])
    more = len(exc.errors()) - 1
    if more:
        msg += f" [and {more} more problem{'s' if more > 1 else ''}]"
    return KneesimUserError(msg, source=source, key=key)

