"""Where numba keeps kneesim's compiled kernels: a directory keyed by their source.

numba re-compiles a cached function only when the file that defines it changes, not when a
function it calls from another module changes (numba documentation, "Notes on caching":
"changes in other files ... are not detected"). The compiled integrators live in
``model/integrate.py`` but inline the kernel, the force laws and the contact code of other
modules, so an edit there could silently run stale machine code. kneesim therefore points
numba at a cache directory named after a digest of the source of the compiled code: every
module that uses numba and every kneesim module those import (constants, tables), found
from their import statements (read as text, without importing them). An edit there starts
a fresh cache; edits elsewhere (the command line, outputs, studies) keep it, and unchanged
code (including every worker process of a sweep, which imports the same files) reuses it.

The directory is ``$XDG_CACHE_HOME/kneesim/numba-<digest>`` (``~/.cache`` without
``XDG_CACHE_HOME``). Setting ``NUMBA_CACHE_DIR`` yourself overrides all of this. Old
directories are not removed automatically (one is about 30 MB); ``make clean-cache``
removes them all.
"""

from __future__ import annotations

import functools
import hashlib
import os
import re
import sys
from pathlib import Path

#: Hex digits of the source digest in the directory name.
DIGEST_HEX_DIGITS = 16
PACKAGE_ROOT = Path(__file__).resolve().parent


#: ``from a.b import c, d`` (also parenthesised over lines) and ``import a.b`` statements.
_FROM_IMPORT = re.compile(r"^[ \t]*from[ \t]+([\w.]+)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)",
                          re.MULTILINE)  # fmt: skip
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([\w., \t]+)$", re.MULTILINE)


def _imported_names(path: Path) -> list[str]:
    """Dotted names ``path`` imports (``import a.b``; ``from a.b import c`` gives a.b, a.b.c)."""
    text = path.read_text()
    names = []
    for module, imported in _FROM_IMPORT.findall(text):
        names.append(module)
        for item in imported.strip("()").replace("\n", " ").split(","):
            item = item.split("#")[0].split(" as ")[0].strip()
            if item:
                names.append(f"{module}.{item}")
    for group in _IMPORT.findall(text):
        names += [item.split(" as ")[0].strip() for item in group.split(",")]
    return names


def _kneesim_imports(path: Path, root: Path) -> set[Path]:
    """Files of the kneesim modules that ``path`` imports."""
    out = set()
    for name in _imported_names(path):
            parts = name.split(".")
            if parts[0] != root.name:
                continue
            base = root.joinpath(*parts[1:])
            for candidate in (base.with_suffix(".py"), base / "__init__.py"):
                if candidate.is_file():
                    out.add(candidate)
    return out


def compiled_sources(root: Path = PACKAGE_ROOT) -> list[Path]:
    """Modules that use numba, plus every kneesim module they import, transitively."""
    pending = [p for p in root.rglob("*.py")
               if any(n.split(".")[0] == "numba" for n in _imported_names(p))]  # fmt: skip
    found: set[Path] = set()
    while pending:
        path = pending.pop()
        if path in found:
            continue
        found.add(path)
        pending.extend(_kneesim_imports(path, root) - found)
    return sorted(found)


def _digest_files(root: Path, paths: list[Path]) -> str:
    digest = hashlib.sha256()
    for path in paths:
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:DIGEST_HEX_DIGITS]


def source_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 over the relative path and bytes of :func:`compiled_sources`."""
    return _digest_files(root, compiled_sources(root))


@functools.cache
def package_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 over every kneesim source file (the code part of ``--resume`` hashes)."""
    return _digest_files(root, sorted(root.rglob("*.py")))


def cache_base() -> Path:
    """``$XDG_CACHE_HOME/kneesim`` or ``~/.cache/kneesim``."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "kneesim"


def configure_numba_cache() -> None:
    """Set ``NUMBA_CACHE_DIR`` to the source-keyed directory unless the user set it."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    directory = str(cache_base() / f"numba-{source_digest()}")
    os.environ["NUMBA_CACHE_DIR"] = directory  # inherited by worker processes
    numba = sys.modules.get("numba")
    if numba is not None:  # numba read its configuration already
        numba.config.CACHE_DIR = directory
