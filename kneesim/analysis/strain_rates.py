"""Distribution of fibre strain rates over a run, and how often the strain-rate factor was held.

The strain-rate factor ``alpha(r)`` of thesis Eq. 41 is evaluated only on its fitted range
``[rate_min, rate_max]`` and held at the nearer end outside it
(:mod:`kneesim.forces.viscoelastic`). :func:`strain_rate_quantiles` summarises the signed
fibre strain rates of a run (``FIB_STRAIN_RATE`` of the kernel's fibre output) so a range
can be chosen to cover them, and :func:`clipped_fraction` gives the share of samples a
given range would clip. Pure functions of arrays: they run nothing.

References
----------
Granados, E. (2015). MS thesis, section 4.7.2, Eq. 41.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

DEFAULT_QUANTILES = (0.01, 0.05, 0.25, 0.50, 0.75, 0.95, 0.99)
"""Quantiles reported by default [-]: tails, quartiles and median."""


def strain_rate_quantiles(
    strain_rate: ArrayLike, quantiles: Sequence[float] = DEFAULT_QUANTILES
) -> dict[str, dict[float, float]]:
    """Quantiles of the signed strain rate and of its magnitude [1/s].

    Parameters
    ----------
    strain_rate : array_like
        Fibre strain rates [1/s], any shape (e.g. samples x fibres); NaNs are ignored.
    quantiles : sequence of float
        Probabilities in [0, 1].

    Returns
    -------
    dict
        ``{"signed": {q: rate}, "magnitude": {q: |rate|}}`` [1/s].

    Raises
    ------
    ValueError
        No finite rate, or a probability outside [0, 1].
    """
    r = np.asarray(strain_rate, dtype=float).ravel()
    r = r[np.isfinite(r)]
    q = np.asarray(quantiles, dtype=float)
    if r.size == 0:
        raise ValueError("no finite strain rate to summarise")
    if np.any((q < 0.0) | (q > 1.0)):
        raise ValueError(f"quantiles must lie in [0, 1], got {q.tolist()}")
    signed = np.quantile(r, q)
    magnitude = np.quantile(np.abs(r), q)
    return {
        "signed": {float(p): float(v) for p, v in zip(q, signed, strict=True)},
        "magnitude": {float(p): float(v) for p, v in zip(q, magnitude, strict=True)},
    }


def clipped_fraction(strain_rate: ArrayLike, rate_min: float, rate_max: float) -> float:
    """Share of finite samples outside ``[rate_min, rate_max]`` [1/s] (factor held) [-].

    Uses the same test as the kernel's ``FIB_CLIPPED`` column (``r < rate_min`` or
    ``r > rate_max``), so it reproduces the recorded fraction for the law the run used and
    predicts it for another range on the same rates.
    """
    r = np.asarray(strain_rate, dtype=float).ravel()
    r = r[np.isfinite(r)]
    if r.size == 0:
        raise ValueError("no finite strain rate")
    return float(np.mean((r < rate_min) | (r > rate_max)))
