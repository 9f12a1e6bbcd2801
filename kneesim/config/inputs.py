"""The guarded input boundary: every text file kneesim reads comes through here.

Scenarios, parameter sets, bone profiles and CSV tables are read by
:func:`read_text_file`, YAML by :func:`parse_yaml`; result files are opened by
:mod:`kneesim.output.result_files`. Each failure is a :class:`~kneesim.errors.KneesimUserError`
(one line, exit code 2) that names the file and says what to do; no message quotes the
contents of the file. The limits are stated here and in ``docs/reliability.md``:

* only regular files are read (a directory, a device such as ``/dev/zero``, a fifo or a
  socket is refused before anything is read);
* a text file holds at most :data:`MAX_TEXT_BYTES` bytes of UTF-8 without NUL bytes;
* a YAML document nests at most :data:`MAX_YAML_DEPTH` levels and expands to at most
  :data:`MAX_YAML_NODES` nodes with its aliases resolved; the expansion is counted on the
  event stream, before anything is built, so an alias "bomb" costs a few milliseconds;
* a key written twice in one mapping is an error, with the lines of both;
* a CSV table has at most :data:`MAX_TABLE_ROWS` data rows.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import Any

import yaml

from kneesim.errors import KneesimUserError, cut_middle

#: Largest text file read (scenario, parameter set, bone profiles, CSV) [bytes]. The
#: shipped files are below 20 kB; a 1000-frequency scenario is about 10 kB.
MAX_TEXT_BYTES = 4 * 1024 * 1024
#: Deepest nesting of YAML mappings and lists [levels]; the shipped files use 5.
MAX_YAML_DEPTH = 32
#: Most YAML nodes after aliases are expanded [-]; the default parameter set has ~700.
MAX_YAML_NODES = 200_000
#: Most data rows of a CSV table (quadriceps force, multi-rate curves) [-].
MAX_TABLE_ROWS = 100_000

#: libyaml's parser when PyYAML was built with it (about 30 times faster; its own nesting
#: limit of 1000 levels is a clean YAML error), else the pure-Python one.
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
#: Longest path of a referenced file kept in a message (the reason must stay visible).
MAX_NAMED_PATH_CHARS = 80
_COLLECTION_START = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
_COLLECTION_END = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
_KIND = {stat.S_ISDIR: "a directory", stat.S_ISCHR: "a character device",
         stat.S_ISBLK: "a block device", stat.S_ISFIFO: "a fifo (named pipe)",
         stat.S_ISSOCK: "a socket"}  # fmt: skip


def _os_reason(exc: OSError) -> str:
    return (exc.strerror or type(exc).__name__).lower()


def _where(path: Path, source: str | None, key: str | None) -> dict[str, str | None]:
    """A file named by a scenario key is reported at that key; else at the file itself."""
    return {"source": source or str(path), "key": key}


def _named(path: Path, what: str, source: str | None) -> str:
    """``quadriceps table /x.csv`` when another file names it; ``scenario file`` otherwise."""
    return f"{what} {cut_middle(path, MAX_NAMED_PATH_CHARS)}" if source else f"{what} file"


def check_regular_file(path: Path, what: str, *, source: str | None = None,
                       key: str | None = None) -> os.stat_result:  # fmt: skip
    """The ``stat`` of ``path`` if it is an existing regular file; a user error otherwise.

    ``what`` names the file's role ("scenario", "quadriceps table"); ``source`` and ``key``
    say where the path was given (default: the path itself).
    """
    path = Path(path)
    named = _named(path, what, source)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise KneesimUserError(f"cannot read {named}: file not found; check the path",
                               **_where(path, source, key)) from None  # fmt: skip
    except OSError as exc:
        raise KneesimUserError(f"cannot read {named}: {_os_reason(exc)}; check the path",
                               **_where(path, source, key)) from None  # fmt: skip
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in _KIND.items() if test(st.st_mode)), "not a file")
        raise KneesimUserError(f"{named} is {kind}, not a regular file; give the path of a "
                               "file", **_where(path, source, key))  # fmt: skip
    return st


def read_text_file(path: Path, what: str, *, source: str | None = None, key: str | None = None,
                   max_bytes: int = MAX_TEXT_BYTES) -> str:  # fmt: skip
    """The text of a UTF-8 file of at most ``max_bytes`` bytes (a leading BOM is dropped).

    Raises
    ------
    KneesimUserError
        Not a regular file, unreadable, too large, not UTF-8 or binary (NUL bytes). The
        message gives the byte offset of a decoding error, never the bytes themselves.
    """
    path = Path(path)
    st = check_regular_file(path, what, source=source, key=key)
    named = _named(path, what, source)
    if st.st_size > max_bytes:
        raise KneesimUserError(f"{named} has {st.st_size} bytes, more than the limit of "
                               f"{max_bytes}; is it the right file?",
                               **_where(path, source, key))  # fmt: skip
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise KneesimUserError(f"cannot read {named}: {_os_reason(exc)}",
                               **_where(path, source, key)) from None  # fmt: skip
    if len(data) > max_bytes:
        raise KneesimUserError(f"{named} is larger than the limit of {max_bytes} bytes",
                               **_where(path, source, key))  # fmt: skip
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise KneesimUserError(f"{named} is not UTF-8 text (undecodable byte at offset "
                               f"{exc.start}); save it as UTF-8",
                               **_where(path, source, key)) from None  # fmt: skip
    if "\x00" in text:
        raise KneesimUserError(f"{named} holds NUL bytes, so it is not a text file; is it the "
                               "right file?", **_where(path, source, key))  # fmt: skip
    return text.removeprefix("\ufeff")


def _yaml_error(exc: yaml.YAMLError, source: str) -> KneesimUserError:
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "?"
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    if "maximum nesting depth" in problem:  # libyaml's own limit, met while scanning ahead
        return KneesimUserError(f"the YAML nests deeper than {MAX_YAML_DEPTH} levels at {where}; "
                                "flatten it", source=source)  # fmt: skip
    return KneesimUserError(f"malformed YAML at {where}: {problem}; fix the syntax",
                            source=source)  # fmt: skip


def _scalar_key(event) -> str:
    """How a scalar mapping key compares with the others (its text; YAML types aside)."""
    return event.value


def check_yaml_structure(text: str, source: str) -> None:
    """Refuse deep nesting, large alias expansion and duplicate keys, reading only events.

    Each anchor's expanded size is recorded when its node ends; an alias adds that size,
    so the expanded document size is known in one pass over the events, without building
    anything. An alias to a node that has not ended (a recursive structure) is refused. A
    key written twice in one mapping is an error (a YAML parser would silently keep the
    last one), reported with the line of the second.
    """
    check = _StructureCheck(source)
    try:
        for event in yaml.parse(text, Loader=YAML_LOADER):
            check.event(event)
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, source) from None


class _OpenNode:
    """A collection whose end event has not come yet."""

    def __init__(self, anchor: str | None, is_mapping: bool):
        self.anchor = anchor
        self.size = 1  # expanded values so far, itself included
        self.keys: dict[str, int] | None = {} if is_mapping else None  # key -> line
        self.next_is_key = True  # mappings alternate key, value


class _StructureCheck:
    """The state of :func:`check_yaml_structure` over one document's events."""

    def __init__(self, source: str):
        self.source = source
        self.sizes: dict[str, int] = {}  # anchor -> expanded size
        self.open: list[_OpenNode] = []
        self.expanded = 0

    def event(self, event) -> None:
        if isinstance(event, _COLLECTION_START):
            if len(self.open) >= MAX_YAML_DEPTH:
                raise KneesimUserError(
                    f"the YAML nests deeper than {MAX_YAML_DEPTH} levels at line "
                    f"{event.start_mark.line + 1}; flatten it", source=self.source)  # fmt: skip
            self._child_starts(event)
            self._add(1, event)
            self.open.append(_OpenNode(event.anchor, isinstance(event, yaml.MappingStartEvent)))
        elif isinstance(event, _COLLECTION_END):
            node = self.open.pop()
            if node.anchor is not None:
                self.sizes[node.anchor] = node.size
            self._child_ends()
        elif isinstance(event, yaml.ScalarEvent):
            self._child_starts(event)
            self._add(1, event)
            if event.anchor is not None:
                self.sizes[event.anchor] = 1
            self._child_ends()
        elif isinstance(event, yaml.AliasEvent):
            if event.anchor not in self.sizes:
                raise KneesimUserError(
                    f"alias *{event.anchor} at line {event.start_mark.line + 1} refers to "
                    "an undefined or enclosing anchor; define the anchor before its use "
                    "and outside it", source=self.source)  # fmt: skip
            self._add(self.sizes[event.anchor], event)
            self._child_ends()

    def _add(self, n: int, event) -> None:
        self.expanded += n
        if self.open:
            self.open[-1].size += n
        if self.expanded > MAX_YAML_NODES:
            line = event.start_mark.line + 1 if event.start_mark else "?"
            raise KneesimUserError(f"the YAML expands to more than {MAX_YAML_NODES} values "
                                   f"(aliases at line {line} and before); write the values "
                                   "out or use fewer aliases", source=self.source)  # fmt: skip

    def _child_starts(self, event) -> None:
        """A node begins inside the innermost collection: check a mapping key."""
        if not self.open or self.open[-1].keys is None:
            return
        parent = self.open[-1]
        if parent.next_is_key and isinstance(event, yaml.ScalarEvent) and event.value != "<<":
            key = _scalar_key(event)
            if key in parent.keys:
                raise KneesimUserError(
                    f"duplicate key {cut_middle(key, MAX_NAMED_PATH_CHARS)!r} at line "
                    f"{event.start_mark.line + 1} (first at line {parent.keys[key]}); keep one",
                    source=self.source)  # fmt: skip
            parent.keys[key] = event.start_mark.line + 1

    def _child_ends(self) -> None:
        if self.open and self.open[-1].keys is not None:
            self.open[-1].next_is_key = not self.open[-1].next_is_key


def key_lines(text: str) -> dict[tuple, int]:
    """1-based line of every mapping key and list item of a YAML document, by its path
    (``("excitation", "frequencies_hz", 2)``); ``{}`` if the text does not parse.

    Call it only on text that passed :func:`check_yaml_structure`.
    """
    try:
        root = yaml.compose(text, Loader=YAML_LOADER)
    except yaml.YAMLError:
        return {}
    lines: dict[tuple, int] = {}
    pending = [((), root)]
    while pending:
        path, node = pending.pop()
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                if isinstance(key, yaml.ScalarNode):
                    child = (*path, key.value)
                    lines[child] = key.start_mark.line + 1
                    pending.append((child, value))
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines[(*path, i)] = item.start_mark.line + 1
                pending.append(((*path, i), item))
    return lines


def parse_yaml(text: str, source: str) -> Any:
    """Safe-load YAML ``text`` after :func:`check_yaml_structure`; errors name ``source``."""
    check_yaml_structure(text, source)
    try:
        return yaml.load(text, Loader=YAML_LOADER)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise _yaml_error(exc, source) from None
    except (ValueError, OverflowError, TypeError) as exc:
        # e.g. an integer of more than 4300 digits, a date out of range
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise KneesimUserError(f"a value cannot be read ({reason}); write plain numbers "
                               "and strings", source=source) from None  # fmt: skip


def load_yaml_file(path: Path, what: str) -> Any:
    """Read and parse a YAML file through the guarded reader."""
    return parse_yaml(read_text_file(Path(path), what), str(path))


def csv_data_lines(text: str, comment: str = "#") -> list[tuple[int, str]]:
    """Non-blank, non-comment lines with their 1-based numbers (header included)."""
    return [(number, line) for number, line in enumerate(text.splitlines(), start=1)
            if line.strip() and not line.lstrip().startswith(comment)]  # fmt: skip


def check_row_count(n_rows: int, what: str, source: str, key: str | None = None) -> None:
    """Refuse a table of more than :data:`MAX_TABLE_ROWS` data rows."""
    if n_rows > MAX_TABLE_ROWS:
        raise KneesimUserError(f"the {what} has {n_rows} rows, more than the limit of "
                               f"{MAX_TABLE_ROWS}; thin it out", source=source,
                               key=key)  # fmt: skip
