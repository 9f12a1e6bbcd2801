"""Strain-rate factor of the viscoelastic ligament force (Granados 2015, section 4.7.2).

The thesis makes each elastic fibre force rate dependent by one scalar factor::

    F_viscoelastic = alpha(r) * F_elastic,
    alpha(r) = C0 + C1 r + C2 r**2 + C3 r**3                      (thesis Eq. 41)

with ``r`` the fibre strain rate [1/s] and ``C0..C3`` fitted to the factors ``alpha_n`` of
multi-rate stress-strain curves (Eq. 40, see ``kneesim.analysis.viscoelastic_fit``).

A cubic is only meaningful inside the strain-rate range it was fitted on, so ``r`` is
held at the nearer end of ``[rate_min, rate_max]`` outside it (clipped). In particular an
unloading fibre (``r < 0``) gets ``alpha(rate_min)``: the factor never extrapolates.
``factor_is_clipped`` lets output report when a run left the fitted range.

Units: ``C0`` [1], ``C1`` [s], ``C2`` [s^2], ``C3`` [s^3]; rates [1/s].

References
----------
Granados, E. (2015). *Two-dimensional dynamic model of the human knee with viscoelastic
ligaments*. MS thesis, section 4.7, Eqs. 40-41.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

N_COEFFICIENTS = 4
"""Number of polynomial coefficients ``C0..C3`` (thesis Eq. 41, cubic) [-]."""

VALIDATION_GRID_POINTS = 1025
"""Points of the dense grid on which positivity is checked, ends included [-]."""

COEFFICIENT_UNITS = ("1", "s", "s^2", "s^3")
"""Units of ``C0..C3`` so that ``alpha`` is dimensionless with ``r`` in 1/s."""


@numba.njit(cache=True, inline="always")
def viscoelastic_factor(
    strain_rate: float,
    c0: float,
    c1: float,
    c2: float,
    c3: float,
    rate_min: float,
    rate_max: float,
) -> float:
    """Strain-rate factor ``alpha`` for one fibre, for the equations-of-motion kernel.

    Parameters
    ----------
    strain_rate : float
        Fibre strain rate ``r`` [1/s]; negative while the fibre shortens.
    c0, c1, c2, c3 : float
        Coefficients of thesis Eq. 41 [1, s, s^2, s^3].
    rate_min, rate_max : float
        Fitted strain-rate range [1/s]; ``r`` is clipped to it before evaluation.

    Returns
    -------
    float
        ``alpha(clip(r, rate_min, rate_max))`` [-]. A NaN rate gives NaN.

    References
    ----------
    Granados (2015), Eq. 41.
    """
    r = strain_rate
    if r < rate_min:
        r = rate_min
    elif r > rate_max:
        r = rate_max
    return c0 + r * (c1 + r * (c2 + r * c3))


def _as_coefficients(coefficients: ArrayLike) -> NDArray[np.float64]:
    """Coefficients ``C0..C3`` as a float array of shape (4,); raises ValueError otherwise."""
    c = np.asarray(coefficients, dtype=float)
    if c.shape != (N_COEFFICIENTS,):
        raise ValueError(
            f"a viscoelastic law needs exactly {N_COEFFICIENTS} coefficients C0..C3, "
            f"got shape {c.shape}"
        )
    if not np.all(np.isfinite(c)):
        raise ValueError(f"viscoelastic coefficients must be finite, got {c.tolist()}")
    return c


def viscoelastic_factor_array(
    strain_rate: ArrayLike, coefficients: ArrayLike, rate_min: float, rate_max: float
) -> NDArray[np.float64]:
    """Vectorised twin of :func:`viscoelastic_factor` for output and analysis.

    Parameters
    ----------
    strain_rate : array_like
        Fibre strain rates [1/s], any shape.
    coefficients : array_like, shape (4,)
        ``C0..C3`` [1, s, s^2, s^3].
    rate_min, rate_max : float
        Fitted range [1/s]; rates are clipped to it.

    Returns
    -------
    ndarray
        ``alpha`` [-], same shape as ``strain_rate``.
    """
    c = _as_coefficients(coefficients)
    r = np.clip(np.asarray(strain_rate, dtype=float), rate_min, rate_max)
    return c[0] + r * (c[1] + r * (c[2] + r * c[3]))


def factor_is_clipped(
    strain_rate: ArrayLike, rate_min: float, rate_max: float
) -> bool | NDArray[np.bool_]:
    """True where the strain rate lies outside the fitted range (the factor was held).

    Parameters
    ----------
    strain_rate : array_like
        Fibre strain rates [1/s].
    rate_min, rate_max : float
        Fitted range [1/s].

    Returns
    -------
    bool or ndarray of bool
        A plain ``bool`` for a scalar input, otherwise an array of the input's shape.
    """
    r = np.asarray(strain_rate, dtype=float)
    clipped = (r < rate_min) | (r > rate_max)
    return bool(clipped) if clipped.ndim == 0 else clipped


def _derivative_roots(coefficients: NDArray[np.float64]) -> NDArray[np.float64]:
    """Real roots of ``d alpha / d r = C1 + 2 C2 r + 3 C3 r^2`` (the polynomial's extrema)."""
    derivative = np.array([coefficients[1], 2.0 * coefficients[2], 3.0 * coefficients[3]])
    trimmed = np.trim_zeros(derivative, trim="b")
    if trimmed.size < 2:
        return np.empty(0)
    roots = np.polynomial.polynomial.polyroots(trimmed)
    return np.real(roots[np.abs(np.imag(roots)) <= 1e-12 * (1.0 + np.abs(roots))])


def minimum_on_range(
    coefficients: ArrayLike, rate_min: float, rate_max: float
) -> tuple[float, float]:
    """Smallest value of ``alpha`` on ``[rate_min, rate_max]`` and where it occurs.

    The minimum of a cubic on a closed interval is at an end or at an interior root of its
    derivative; both are checked, together with a dense grid as a safeguard against
    round-off in the roots.

    Parameters
    ----------
    coefficients : array_like, shape (4,)
        ``C0..C3`` [1, s, s^2, s^3].
    rate_min, rate_max : float
        Interval [1/s], ``rate_min <= rate_max``.

    Returns
    -------
    (float, float)
        ``(alpha_min [-], rate_at_min [1/s])``.
    """
    c = _as_coefficients(coefficients)
    grid = np.linspace(rate_min, rate_max, VALIDATION_GRID_POINTS)
    extrema = _derivative_roots(c)
    extrema = extrema[(extrema >= rate_min) & (extrema <= rate_max)]
    candidates = np.concatenate([grid, extrema])
    values = np.polynomial.polynomial.polyval(candidates, c)
    i = int(np.argmin(values))
    return float(values[i]), float(candidates[i])


@dataclass(frozen=True)
class ViscoelasticLaw:
    """Validated strain-rate factor ``alpha(r)`` of thesis Eq. 41 for one fibre or ligament.

    Attributes
    ----------
    coefficients : tuple of 4 floats
        ``C0..C3`` [1, s, s^2, s^3] (any array-like of length 4 is accepted).
    rate_min_per_s, rate_max_per_s : float
        Fitted strain-rate range [1/s]; outside it the rate is clipped.
    source : str
        Where the coefficients come from (paper, table, or fit of which data).

    Raises
    ------
    ValueError
        If the coefficients are not 4 finite numbers, the range is empty or not finite,
        ``source`` is empty, or ``alpha <= 0`` anywhere on the range.
    """

    coefficients: tuple[float, float, float, float]
    rate_min_per_s: float
    rate_max_per_s: float
    source: str

    def __post_init__(self) -> None:
        c = _as_coefficients(self.coefficients)
        object.__setattr__(self, "coefficients", tuple(float(x) for x in c))
        lo, hi = float(self.rate_min_per_s), float(self.rate_max_per_s)
        if not (np.isfinite(lo) and np.isfinite(hi)) or not lo < hi:
            raise ValueError(
                "the fitted strain-rate range must be finite with rate_min_per_s < "
                f"rate_max_per_s, got [{lo}, {hi}] 1/s"
            )
        object.__setattr__(self, "rate_min_per_s", lo)
        object.__setattr__(self, "rate_max_per_s", hi)
        if not isinstance(self.source, str) or not self.source.strip():
            raise ValueError("a viscoelastic law needs a non-empty source (paper or data set)")
        alpha_min, at_rate = minimum_on_range(c, lo, hi)
        if not alpha_min > 0.0:
            raise ValueError(
                "strain-rate factor alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3 with "
                f"C = {list(self.coefficients)} is not positive on [{lo:g}, {hi:g}] 1/s: "
                f"alpha = {alpha_min:.6g} at r = {at_rate:.6g} 1/s. A non-positive factor "
                "would switch the ligament off or make it push; refit on data that give a "
                "positive polynomial (fewer rates, a narrower range) or fix the coefficients."
            )

    def factor(self, strain_rate: ArrayLike) -> float | NDArray[np.float64]:
        """``alpha`` at the (clipped) strain rate(s) [-]; a float for a scalar input."""
        out = viscoelastic_factor_array(
            strain_rate, self.coefficients, self.rate_min_per_s, self.rate_max_per_s
        )
        return float(out) if out.ndim == 0 else out

    def is_clipped(self, strain_rate: ArrayLike) -> bool | NDArray[np.bool_]:
        """Whether the strain rate(s) [1/s] lie outside the fitted range."""
        return factor_is_clipped(strain_rate, self.rate_min_per_s, self.rate_max_per_s)

    def minimum(self) -> tuple[float, float]:
        """``(alpha_min [-], rate_at_min [1/s])`` on the fitted range."""
        return minimum_on_range(self.coefficients, self.rate_min_per_s, self.rate_max_per_s)

    def kernel_arguments(self) -> tuple[float, float, float, float, float, float]:
        """``(c0, c1, c2, c3, rate_min, rate_max)`` in the order :func:`viscoelastic_factor`
        takes them after the strain rate."""
        c0, c1, c2, c3 = self.coefficients
        return c0, c1, c2, c3, self.rate_min_per_s, self.rate_max_per_s
