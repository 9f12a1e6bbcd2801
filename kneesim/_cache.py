"""Where numba keeps kneesim's compiled kernels: a directory keyed by kneesim's source.

numba re-compiles a cached function only when the file that defines it changes, not when a
function it calls from another module changes (numba documentation, "Notes on caching":
"changes in other files ... are not detected"). The compiled integrators live in
``model/integrate.py`` but inline the kernel, the force laws and the contact code of other
modules, so an edit there could silently run stale machine code. kneesim therefore points
numba at a cache directory named after a digest of every kneesim source file: any code
change starts a fresh cache, and unchanged code (including every worker process of a
sweep, which imports the same files) reuses it.

The directory is ``$XDG_CACHE_HOME/kneesim/numba-<digest>`` (``~/.cache`` without
``XDG_CACHE_HOME``). Setting ``NUMBA_CACHE_DIR`` yourself overrides all of this. Old
directories are not removed automatically (one is about 30 MB); ``make clean-cache``
removes them all.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

#: Hex digits of the source digest in the directory name.
DIGEST_HEX_DIGITS = 16
PACKAGE_ROOT = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE_ROOT) -> str:
    """SHA-256 over the relative path and bytes of every ``*.py`` file under ``root``."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(b"\0")
        digest.update(path.read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()[:DIGEST_HEX_DIGITS]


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
