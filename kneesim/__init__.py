"""kneesim: a two-dimensional sagittal-plane dynamic knee model (after Granados 2015).

From Python: ``kneesim.open_result(path)``, ``kneesim.run(scenario)`` and
``kneesim.sweep(...)`` (:mod:`kneesim.api`; results as xarray trees).
"""

import importlib

from kneesim._cache import configure_numba_cache

__version__ = "0.1.0"
__all__ = ["__version__", "open_result", "run", "sweep"]

configure_numba_cache()  # before any kernel is compiled (kneesim/_cache.py says why)

#: Names served by :mod:`kneesim.api`, imported on first use so that ``import kneesim``
#: stays light and the package root stays below every layer it would otherwise import.
_API = ("open_result", "run", "sweep")


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module("kneesim.api"), name)
    raise AttributeError(f"module 'kneesim' has no attribute {name!r}")
