"""kneesim: a two-dimensional sagittal-plane dynamic knee model (after Granados 2015)."""

from kneesim._cache import configure_numba_cache

__version__ = "0.1.0"

configure_numba_cache()  # before any kernel is compiled (kneesim/_cache.py says why)
