"""Resonance peaks of a frequency response, located more finely than the frequency grid.

A sweep samples the relative amplitude ``R(f)`` at a few excitation frequencies (thesis
Table 6: 2.5 to 5 Hz apart). A peak is an interior local maximum of the sampled curve whose
prominence (height above the higher of the two neighbouring minima) is at least
``min_prominence``; :func:`prominent_peaks` finds them as ``scipy.signal.find_peaks(r,
prominence=...)`` defines them (the tests check it against scipy), without importing
``scipy.signal``, which takes about a second (it loads ``scipy.stats``) at the end of every
sweep. Its frequency and height
are then refined by **quadratic interpolation**: the parabola through the peak sample and
its two neighbours (Lagrange form, valid on an uneven grid),

    R(f) ~ R_k + d1 (f - f_k) + d2 (f - f_k)^2,

whose vertex ``f* = f_k - d1 / (2 d2)`` is kept only while it lies between the neighbours
(it always does for a strict local maximum). No extra frequencies are simulated: the
refinement costs nothing and its error is O(h^3) in the grid spacing ``h`` for a smooth
peak, but a peak narrower than the grid spacing can be missed or mislocated. A maximum at
either end of the grid is reported with ``at_edge=True`` and no refinement: it says the
response still rises there, not that there is a resonance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: Refinement method reported with every peak.
METHOD = "quadratic interpolation through the peak sample and its two neighbours"

#: Default smallest prominence that counts as a peak [-] (relative amplitude units):
#: 1e-3 is ten times the 1e-4 accuracy of the default integrator tolerances on the
#: relative amplitude (kneesim.config.scenario, DEFAULT_TOLERANCES).
DEFAULT_MIN_PROMINENCE = 1e-3


@dataclass(frozen=True)
class Peak:
    """One peak of a sampled frequency response.

    Attributes
    ----------
    frequency_hz : float
        Refined peak frequency [Hz] (the grid frequency if ``at_edge``).
    height : float
        Refined peak relative amplitude [-].
    grid_index : int
        Index of the largest sample of the peak in the input arrays.
    grid_frequency_hz, grid_height : float
        That sample's frequency [Hz] and value [-].
    prominence : float
        Height above the higher neighbouring minimum [-].
    at_edge : bool
        The largest sample is the first or last one (no refinement possible).
    """

    frequency_hz: float
    height: float
    grid_index: int
    grid_frequency_hz: float
    grid_height: float
    prominence: float
    at_edge: bool


def quadratic_vertex(f: ArrayLike, r: ArrayLike) -> tuple[float, float]:
    """Vertex of the parabola through three points ``(f_i, r_i)`` on an uneven grid.

    Parameters
    ----------
    f : array_like, shape (3,)
        Strictly increasing abscissae [Hz].
    r : array_like, shape (3,)
        Values [-].

    Returns
    -------
    (float, float)
        ``(f_vertex, r_vertex)``; the middle point if the parabola is not concave.
    """
    f0, f1, f2 = (float(x) for x in f)
    r0, r1, r2 = (float(x) for x in r)
    slope_left = (r1 - r0) / (f1 - f0)
    slope_right = (r2 - r1) / (f2 - f1)
    curvature = (slope_right - slope_left) / (f2 - f0)  # d2 of the Newton form
    if not curvature < 0.0:
        return f1, r1
    # Newton form r = r1 + d1 (f - f1) + d2 (f - f1)^2 with d1 the derivative at f1
    d1 = slope_left + curvature * (f1 - f0)
    offset = -d1 / (2.0 * curvature)
    offset = min(max(offset, f0 - f1), f2 - f1)
    return f1 + offset, r1 + d1 * offset + curvature * offset**2


def local_maxima(r: np.ndarray) -> np.ndarray:
    """Indices of the interior local maxima of ``r``: samples higher than the sample before
    them and than the first different sample after them. A flat top of several equal samples
    counts once, at its middle (rounded down), as in ``scipy.signal.find_peaks``."""
    peaks = []
    i, last = 1, len(r) - 1
    while i < last:
        if r[i - 1] < r[i]:
            ahead = i + 1
            while ahead < last and r[ahead] == r[i]:
                ahead += 1
            if r[ahead] < r[i]:
                peaks.append((i + ahead - 1) // 2)
                i = ahead
        i += 1
    return np.array(peaks, dtype=np.int64)


def prominence(r: np.ndarray, peak: int) -> float:
    """Height of ``r[peak]`` above the higher of its two bases: on each side, the lowest
    sample before the signal ends or rises above the peak (``scipy.signal.peak_prominences``
    without a window)."""
    height = r[peak]
    bases = []
    for step in (-1, 1):
        lowest = height
        i = peak
        while 0 <= i < len(r) and r[i] <= height:
            lowest = min(lowest, r[i])
            i += step
        bases.append(lowest)
    return float(height - max(bases))


def prominent_peaks(r: np.ndarray, min_prominence: float) -> tuple[np.ndarray, np.ndarray]:
    """Interior local maxima of ``r`` of at least ``min_prominence``, and their prominences
    (``scipy.signal.find_peaks(r, prominence=min_prominence)``)."""
    r = np.asarray(r, dtype=float)
    candidates = local_maxima(r)
    prominences = np.array([prominence(r, int(k)) for k in candidates])
    keep = prominences >= min_prominence
    return candidates[keep], prominences[keep]


def find_resonances(
    frequency_hz: ArrayLike, relative_amplitude: ArrayLike,
    min_prominence: float = DEFAULT_MIN_PROMINENCE,
) -> list[Peak]:  # fmt: skip
    """Peaks of a sampled frequency response, refined by quadratic interpolation.

    Parameters
    ----------
    frequency_hz : array_like, shape (n,)
        Excitation frequencies [Hz], any order; sorted here.
    relative_amplitude : array_like, shape (n,)
        Relative amplitude at each frequency [-]; NaN (failed cases) are dropped.
    min_prominence : float
        Smallest prominence that counts as a peak [-].

    Returns
    -------
    list of Peak
        Interior peaks by increasing frequency, then an edge maximum if the global maximum
        of the samples lies at either end of the grid.
    """
    f = np.asarray(frequency_hz, dtype=float)
    r = np.asarray(relative_amplitude, dtype=float)
    if f.shape != r.shape or f.ndim != 1:
        raise ValueError(f"frequency and amplitude must be 1-D of one length, got "
                         f"{f.shape} and {r.shape}")  # fmt: skip
    keep = np.isfinite(f) & np.isfinite(r)
    order = np.argsort(f[keep], kind="stable")
    original = np.flatnonzero(keep)[order]
    f, r = f[keep][order], r[keep][order]
    peaks: list[Peak] = []
    if len(f) < 2:
        return peaks
    indices, prominences = prominent_peaks(r, min_prominence)
    for k, height_above in zip(indices, prominences, strict=True):
        fv, rv = quadratic_vertex(f[k - 1 : k + 2], r[k - 1 : k + 2])
        peaks.append(Peak(fv, rv, int(original[k]), float(f[k]), float(r[k]),
                          float(height_above), False))  # fmt: skip
    k = int(np.argmax(r))
    if k in (0, len(r) - 1):
        peaks.append(Peak(float(f[k]), float(r[k]), int(original[k]), float(f[k]), float(r[k]),
                          float(r[k] - np.min(r)), True))  # fmt: skip
    return peaks


def interior_peak(freqs: np.ndarray, values: np.ndarray) -> tuple[float, float] | None:
    """Frequency and height of the global maximum when it is interior, or None.

    The maximum of the samples and its two neighbours define a parabola (any spacing); its
    vertex is the peak. A maximum at either end of the grid is not a peak (None).
    """
    k = int(np.argmax(values))
    if k == 0 or k == len(values) - 1:
        return None
    f0, f1, f2 = freqs[k - 1 : k + 2]
    y0, y1, y2 = values[k - 1 : k + 2]
    # vertex of the parabola through three (not necessarily equally spaced) points
    denom = (f0 - f1) * (f0 - f2) * (f1 - f2)
    a = (f2 * (y1 - y0) + f1 * (y0 - y2) + f0 * (y2 - y1)) / denom
    b = (f2**2 * (y0 - y1) + f1**2 * (y2 - y0) + f0**2 * (y1 - y2)) / denom
    c = (f1 * f2 * (f1 - f2) * y0 + f2 * f0 * (f2 - f0) * y1 + f0 * f1 * (f0 - f1) * y2) / denom
    f_peak = -b / (2 * a)
    return float(f_peak), float(a * f_peak**2 + b * f_peak + c)
