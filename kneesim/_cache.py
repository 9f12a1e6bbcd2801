"""Where numba keeps kneesim's compiled kernels: a directory keyed by their source.

numba re-compiles a cached function only when the file that defines it changes, not when a
function it calls from another module changes (numba documentation, "Notes on caching":
"changes in other files ... are not detected"). The compiled integrators live in
``model/integrate.py`` but inline the kernel, the force laws and the contact code of other
modules, so an edit there could silently run stale machine code. kneesim therefore caches
its kernels in a directory named after its version and a digest of the source of the
compiled code: every module that uses numba and every kneesim module those import
(constants, tables), found from their import statements (read as text, without importing
them). An edit there starts a fresh cache; edits elsewhere (the command line, outputs,
studies) keep it, and unchanged code (including every worker process of a sweep, which
imports the same files) reuses it.

Only kneesim's own kernels are redirected: a numba cache locator
(:class:`KneesimCacheLocator`, numba's ``numba.core.caching`` locator interface) is put
first in numba's list, and it answers only for files inside the kneesim package. Other
numba code in the same process (a notebook's own ``@njit(cache=True)`` functions) and child
processes keep numba's own settings: ``import kneesim`` sets no environment variable. The
locator is installed when numba is first imported, so ``import kneesim`` does not import
numba itself.

The directory is ``<user cache dir>/numba-<version>-<digest>``, the user cache directory
being the platform's (``platformdirs.user_cache_dir("kneesim")``: ``~/.cache/kneesim`` or
``$XDG_CACHE_HOME/kneesim`` on Linux, ``~/Library/Caches/kneesim`` on macOS,
``%LOCALAPPDATA%\\kneesim\\Cache`` on Windows). Setting ``NUMBA_CACHE_DIR`` yourself
sends kneesim's kernels there too, as numba does for every function. Old directories are
not removed automatically (one is about 30 MB); ``make clean-cache`` removes them all.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.abc
import importlib.util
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


def kneesim_version() -> str:
    """The installed kneesim version (``unknown`` when run from an uninstalled tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("kneesim")
    except PackageNotFoundError:
        return "unknown"


def cache_base() -> Path:
    """The platform's user cache directory of kneesim (see the module docstring)."""
    import platformdirs

    return Path(platformdirs.user_cache_dir("kneesim", appauthor=False))


@functools.cache
def kernel_cache_dir() -> Path:
    """Where kneesim's compiled kernels are cached: keyed by version and source digest."""
    return cache_base() / f"numba-{kneesim_version()}-{source_digest()}"


def _locator_class():
    """numba's cache-locator interface, implemented for the kneesim package's files."""
    from numba.core import caching, config

    # public names since numba 0.61, underscored before
    base = getattr(caching, "UserProvidedCacheLocator", None) or caching._UserProvidedCacheLocator

    class KneesimCacheLocator(base):
        """Caches functions defined in kneesim's own files in :func:`kernel_cache_dir`."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = os.path.join(str(kernel_cache_dir()),
                                            self.get_suitable_cache_subpath(py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            if config.CACHE_DIR:  # the user's NUMBA_CACHE_DIR: numba's own locator
                return None
            try:
                inside = Path(py_file).resolve().is_relative_to(PACKAGE_ROOT)
            except (OSError, ValueError):
                return None
            if not inside or not os.path.exists(py_file):
                return None
            self = cls(py_func, py_file)
            try:
                self.ensure_cache_path()
            except OSError:  # not writable: numba's next locator
                return None
            return self

    return KneesimCacheLocator


def install_locator() -> None:
    """Put kneesim's locator first in numba's list (once; numba must be importable)."""
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    classes = impl._locator_classes
    if not any(getattr(c, "__name__", "") == "KneesimCacheLocator" for c in classes):
        classes.insert(0, _locator_class())


class _AfterNumbaImport(importlib.abc.MetaPathFinder):
    """Installs the locator right after ``numba`` is imported (before any kernel exists)."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader

        class Loader(importlib.abc.Loader):
            def create_module(self, spec):
                return loader.create_module(spec)

            def exec_module(self, module):
                loader.exec_module(module)
                install_locator()

        spec.loader = Loader()
        return spec


def configure_numba_cache() -> None:
    """Send kneesim's compiled kernels to :func:`kernel_cache_dir` (see the module
    docstring); sets no environment variable and imports no numba."""
    if "numba" in sys.modules:
        install_locator()
    elif not any(isinstance(f, _AfterNumbaImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterNumbaImport())
