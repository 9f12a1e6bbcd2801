"""Regression of the ligament strain-rate factor (Granados 2015, sections 4.7.2-4.7.3).

Eq. 40 - one scalar factor per strain-rate curve, least squares against a reference curve
evaluated at the same strains::

    alpha_n = sum_i f2(eps_i) f1(eps_i) / sum_i f1(eps_i)**2

Eq. 41 - the cubic ``alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3`` through the pairs
``(r_n, alpha_n)``: an exact 4x4 solve for four rates, least squares for more, and a
lower-degree polynomial (padded with zero coefficients) for fewer. The result must be
positive on the fitted range (see :class:`kneesim.forces.viscoelastic.ViscoelasticLaw`).

Section 4.7.3 - whole-ligament data are split into fibres with least-squares ratios of
fibre forces from the model, ``a_k = sum f_k f_a / sum f_a^2`` (``f_a`` the anterior
fibre), then ``F_a = F / (1 + sum a_k)`` and ``F_k = F a_k / (1 + sum a_k)``.

Multi-rate curve files (CSV, long format)
-----------------------------------------
UTF-8 text. Lines starting with ``#`` and blank lines are comments. The first other line is
the header and must name the columns ``strain_rate_per_s``, ``strain`` and
``force_or_stress`` (any order; further columns are ignored). Each following line is one
point::

    # ACL, constant-strain-rate tension, nominal stress in Pa
    strain_rate_per_s,strain,force_or_stress
    0.01,0.0,0.0
    0.01,0.0025,1.9e4
    ...
    0.5,0.0025,3.1e4

``strain_rate_per_s`` [1/s] labels the curve: a positive rate a loading curve, a negative
rate an unloading branch (the fibre shortening at that rate), never zero; ``strain`` [-]
>= 0 must increase strictly within a curve (in file order; unloading branches too);
``force_or_stress`` is in any unit, the same for every curve (only ratios matter). At least
two distinct rates and two points per rate.

References
----------
Granados, E. (2015). *Two-dimensional dynamic model of the human knee with viscoelastic
ligaments*. MS thesis, section 4.7, Eqs. 40-41 and section 4.7.3.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kneesim.config.inputs import check_row_count, csv_data_lines, read_text_file
from kneesim.errors import KneesimUserError
from kneesim.forces.viscoelastic import (
    COEFFICIENT_UNITS,
    N_COEFFICIENTS,
    ViscoelasticLaw,
    viscoelastic_factor_array,
)

RATE_COLUMN = "strain_rate_per_s"
STRAIN_COLUMN = "strain"
VALUE_COLUMN = "force_or_stress"
REQUIRED_COLUMNS = (RATE_COLUMN, STRAIN_COLUMN, VALUE_COLUMN)
COMMENT_PREFIX = "#"

MIN_RATES = 2
"""Fewest distinct strain rates a curve file must hold (one reference + one other) [-]."""

MIN_POINTS_PER_CURVE = 2
"""Fewest points per curve, so a curve can be interpolated [-]."""

RATE_MATCH_RTOL = 1e-9
"""Relative tolerance when matching a requested reference rate to a rate in the data [-]."""

STRAIN_MATCH_RTOL = 1e-12
"""Relative tolerance for deciding that two curves share the same strain points [-]."""

SUMMARY_COLUMNS = ("strain_rate_per_s", "alpha_n", "alpha_fit")
"""Column names of :meth:`ViscoelasticFit.summary_rows`."""


# --------------------------------------------------------------------------------------
# Eq. 40: factor of one curve against the reference curve
# --------------------------------------------------------------------------------------


def _common_points(
    reference_strain: NDArray[np.float64],
    reference_values: NDArray[np.float64],
    strain: NDArray[np.float64],
    values: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(f1, f2)`` at common strains: f2 interpolated onto f1's strains in the overlap."""
    if reference_strain.shape == strain.shape and np.allclose(
        reference_strain, strain, rtol=STRAIN_MATCH_RTOL, atol=0.0
    ):
        return reference_values, values
    lo = max(reference_strain[0], strain[0])
    hi = min(reference_strain[-1], strain[-1])
    inside = (reference_strain >= lo) & (reference_strain <= hi)
    if hi < lo or not np.any(inside):
        raise ValueError(
            f"the curves do not overlap in strain: reference [{reference_strain[0]:g}, "
            f"{reference_strain[-1]:g}], other [{strain[0]:g}, {strain[-1]:g}]"
        )
    f1 = reference_values[inside]
    f2 = np.interp(reference_strain[inside], strain, values)
    return f1, f2


def _check_curve(strain: NDArray[np.float64], values: NDArray[np.float64], name: str) -> None:
    """Raise ValueError unless a curve is two finite 1-D arrays with increasing strain."""
    if strain.ndim != 1 or strain.shape != values.shape or strain.size == 0:
        raise ValueError(f"{name}: strain and values must be 1-D arrays of equal, non-zero length")
    if not (np.all(np.isfinite(strain)) and np.all(np.isfinite(values))):
        raise ValueError(f"{name}: strain and values must be finite")
    if np.any(np.diff(strain) <= 0.0):
        raise ValueError(f"{name}: strain must increase strictly")


def curve_factor(
    reference_strain: ArrayLike,
    reference_values: ArrayLike,
    strain: ArrayLike,
    values: ArrayLike,
) -> float:
    """Least-squares factor ``alpha_n`` of one curve against the reference (thesis Eq. 40).

    Parameters
    ----------
    reference_strain, reference_values : array_like
        Reference curve ``f1`` (usually the slowest rate): strain [-], force or stress.
    strain, values : array_like
        Curve ``f2`` at another rate, same force/stress unit as the reference.

    Returns
    -------
    float
        ``alpha_n = sum f2 f1 / sum f1^2`` over common strains [-]. If the strain points
        differ, ``f2`` is linearly interpolated onto the reference strains inside the
        strain range both curves cover.

    Raises
    ------
    ValueError
        Malformed curves, no strain overlap, or a reference that is zero on the overlap.

    References
    ----------
    Granados (2015), Eq. 40.
    """
    x1 = np.asarray(reference_strain, dtype=float)
    y1 = np.asarray(reference_values, dtype=float)
    x2 = np.asarray(strain, dtype=float)
    y2 = np.asarray(values, dtype=float)
    _check_curve(x1, y1, "reference curve")
    _check_curve(x2, y2, "curve")
    f1, f2 = _common_points(x1, y1, x2, y2)
    denominator = float(np.dot(f1, f1))
    if denominator == 0.0:
        raise ValueError("the reference curve is zero at every common strain; no factor exists")
    return float(np.dot(f2, f1)) / denominator


# --------------------------------------------------------------------------------------
# Eq. 41: polynomial in the strain rate
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PolynomialFit:
    """Coefficients of Eq. 41 from ``(rate, alpha)`` pairs.

    Attributes
    ----------
    coefficients : tuple of 4 floats
        ``C0..C3`` [1, s, s^2, s^3], zero-padded above ``degree``.
    degree : int
        Degree actually fitted: 3, or ``n_rates - 1`` with fewer than four rates.
    method : str
        ``"exact"`` (square system) or ``"least_squares"``.
    residual_rms : float
        RMS of ``alpha(r_n) - alpha_n`` over the fitted rates [-].
    """

    coefficients: tuple[float, float, float, float]
    degree: int
    method: str
    residual_rms: float


def polynomial_coefficients(rates: ArrayLike, alphas: ArrayLike) -> PolynomialFit:
    """Solve thesis Eq. 41 for ``C0..C3`` (no positivity check; see :func:`fit_viscoelastic`).

    Four distinct rates give the exact cubic through the points; more give the
    least-squares cubic; fewer give the polynomial of degree ``n - 1`` through them, with
    the missing coefficients set to zero. Rates are scaled by their largest magnitude
    before solving, which keeps the Vandermonde system well conditioned.

    Parameters
    ----------
    rates : array_like
        Distinct strain rates ``r_n`` [1/s].
    alphas : array_like
        Factors ``alpha_n`` [-] at those rates.

    Returns
    -------
    PolynomialFit

    Raises
    ------
    ValueError
        Empty, non-finite, mismatched or repeated rates.

    References
    ----------
    Granados (2015), Eq. 41.
    """
    r = np.asarray(rates, dtype=float)
    a = np.asarray(alphas, dtype=float)
    if r.ndim != 1 or r.shape != a.shape or r.size == 0:
        raise ValueError("rates and alphas must be 1-D arrays of equal, non-zero length")
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(a))):
        raise ValueError("rates and alphas must be finite")
    if np.unique(r).size != r.size:
        raise ValueError(f"strain rates must be distinct, got {r.tolist()}")
    degree = min(N_COEFFICIENTS - 1, r.size - 1)
    scale = float(np.max(np.abs(r))) or 1.0
    vander = np.vander(r / scale, degree + 1, increasing=True)
    if r.size == degree + 1:
        scaled = np.linalg.solve(vander, a)
        method = "exact"
    else:
        scaled, *_ = np.linalg.lstsq(vander, a, rcond=None)
        method = "least_squares"
    coefficients = np.zeros(N_COEFFICIENTS)
    coefficients[: degree + 1] = scaled / scale ** np.arange(degree + 1)
    fitted = np.polynomial.polynomial.polyval(r, coefficients)
    residual = float(np.sqrt(np.mean((fitted - a) ** 2)))
    return PolynomialFit(
        coefficients=tuple(float(x) for x in coefficients),
        degree=degree,
        method=method,
        residual_rms=residual,
    )


# --------------------------------------------------------------------------------------
# Curves, the full fit and its result
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RateCurve:
    """One constant-strain-rate curve.

    Attributes
    ----------
    strain_rate_per_s : float
        Test strain rate [1/s].
    strain : ndarray
        Strain [-], strictly increasing.
    values : ndarray
        Force or stress (any unit, common to all curves of a fit).
    """

    strain_rate_per_s: float
    strain: NDArray[np.float64]
    values: NDArray[np.float64]


@dataclass(frozen=True)
class ViscoelasticFit:
    """Result of the thesis regression (Eqs. 40-41) on a set of multi-rate curves.

    Attributes
    ----------
    rates_per_s : tuple of float
        Strain rates of the curves, ascending [1/s].
    alphas : tuple of float
        ``alpha_n`` of each curve against the reference (Eq. 40) [-].
    coefficients : tuple of 4 floats
        ``C0..C3`` of Eq. 41 [1, s, s^2, s^3].
    rate_min_per_s, rate_max_per_s : float
        Fitted strain-rate range = range of the data [1/s].
    residual_rms : float
        RMS of ``alpha(r_n) - alpha_n`` [-] (zero for an exact solve).
    reference_rate_per_s : float
        Rate of the reference curve ``f1`` (its ``alpha`` is 1 by construction) [1/s].
    degree : int
        Polynomial degree fitted (3 unless fewer than four rates).
    method : str
        ``"exact"`` or ``"least_squares"``.
    source : str
        What was fitted (file name and provenance).
    notes : tuple of str
        Remarks for the user (e.g. a reduced polynomial degree).
    """

    rates_per_s: tuple[float, ...]
    alphas: tuple[float, ...]
    coefficients: tuple[float, float, float, float]
    rate_min_per_s: float
    rate_max_per_s: float
    residual_rms: float
    reference_rate_per_s: float
    degree: int
    method: str
    source: str
    notes: tuple[str, ...] = field(default_factory=tuple)

    def law(self) -> ViscoelasticLaw:
        """The validated :class:`ViscoelasticLaw` of this fit."""
        return ViscoelasticLaw(
            self.coefficients, self.rate_min_per_s, self.rate_max_per_s, self.source
        )

    def fitted_alphas(self) -> NDArray[np.float64]:
        """``alpha(r_n)`` of the fitted polynomial at the data rates [-]."""
        return viscoelastic_factor_array(
            self.rates_per_s, self.coefficients, self.rate_min_per_s, self.rate_max_per_s
        )

    def summary_rows(self) -> list[tuple[float, float, float]]:
        """Rows ``(strain_rate_per_s, alpha_n, alpha_fit)`` for a table (see SUMMARY_COLUMNS)."""
        fitted = self.fitted_alphas()
        return [
            (rate, alpha, float(fit))
            for rate, alpha, fit in zip(self.rates_per_s, self.alphas, fitted, strict=True)
        ]

    def to_yaml_dict(self) -> dict[str, Any]:
        """Plain-Python mapping for a parameter file (floats, lists and strings only)."""
        return {
            "viscoelastic_law": {
                "coefficients": [float(c) for c in self.coefficients],
                "coefficient_units": list(COEFFICIENT_UNITS),
                "rate_min_per_s": float(self.rate_min_per_s),
                "rate_max_per_s": float(self.rate_max_per_s),
                "source": self.source,
                "fit": {
                    "reference_rate_per_s": float(self.reference_rate_per_s),
                    "rates_per_s": [float(r) for r in self.rates_per_s],
                    "alphas": [float(a) for a in self.alphas],
                    "degree": int(self.degree),
                    "method": self.method,
                    "residual_rms": float(self.residual_rms),
                    "notes": list(self.notes),
                },
            }
        }

    def __str__(self) -> str:
        lines = [
            f"Strain-rate factor fit: {self.source}",
            f"reference curve: {self.reference_rate_per_s:.6g} 1/s",
            f"{'strain_rate_per_s':>18} {'alpha_n':>12} {'alpha_fit':>12}",
        ]
        lines += [f"{r:>18.6g} {a:>12.6f} {f:>12.6f}" for r, a, f in self.summary_rows()]
        names = ("C0", "C1", "C2", "C3")
        lines.append(
            "coefficients: "
            + ", ".join(
                f"{n} = {c:.9g} {u}"
                for n, c, u in zip(names, self.coefficients, COEFFICIENT_UNITS, strict=True)
            )
        )
        lines.append(
            f"valid range: [{self.rate_min_per_s:.6g}, {self.rate_max_per_s:.6g}] 1/s "
            "(rates outside are clipped to the range)"
        )
        lines.append(f"degree {self.degree}, {self.method}, residual RMS {self.residual_rms:.3g}")
        lines += [f"note: {n}" for n in self.notes]
        return "\n".join(lines)


def _pick_reference(rates: Sequence[float], reference_rate: float | None) -> int:
    """Index of the reference curve: the slowest loading (positive) rate, or the one
    matching ``reference_rate``."""
    if reference_rate is None:
        loading = [i for i, rate in enumerate(rates) if rate > 0.0]
        if not loading:
            raise ValueError(
                "no loading curve (positive strain rate) to serve as the reference; "
                "Eq. 40 compares every curve with the slowest loading curve"
            )
        return min(loading, key=lambda i: rates[i])
    for i, rate in enumerate(rates):
        if math.isclose(rate, reference_rate, rel_tol=RATE_MATCH_RTOL, abs_tol=0.0):
            return i
    raise ValueError(
        f"reference rate {reference_rate:g} 1/s is not one of the curve rates "
        f"{[float(f'{r:.6g}') for r in rates]} 1/s"
    )


def fit_viscoelastic(
    curves: Sequence[RateCurve], reference_rate: float | None = None, source: str = ""
) -> ViscoelasticFit:
    """Fit thesis Eqs. 40-41 to multi-rate curves.

    Parameters
    ----------
    curves : sequence of RateCurve
        At least two curves with distinct rates [1/s].
    reference_rate : float, optional
        Rate of the reference curve ``f1`` [1/s]; default the slowest loading (positive) rate.
    source : str
        Provenance written into the result and the resulting law.

    Returns
    -------
    ViscoelasticFit

    Raises
    ------
    ValueError
        Too few or malformed curves, an unknown reference rate, or a polynomial that is
        not positive on the fitted range.
    """
    if len(curves) < MIN_RATES:
        raise ValueError(f"need curves at {MIN_RATES} or more distinct strain rates")
    ordered = sorted(curves, key=lambda c: c.strain_rate_per_s)
    rates = [float(c.strain_rate_per_s) for c in ordered]
    ref = ordered[_pick_reference(rates, reference_rate)]
    alphas = [curve_factor(ref.strain, ref.values, c.strain, c.values) for c in ordered]
    poly = polynomial_coefficients(rates, alphas)
    notes: list[str] = []
    if poly.degree < N_COEFFICIENTS - 1:
        notes.append(
            f"only {len(rates)} strain rates: fitted a degree-{poly.degree} polynomial "
            f"through them and set C{poly.degree + 1}..C3 to zero"
        )
    label = source or "multi-rate curves"
    result = ViscoelasticFit(
        rates_per_s=tuple(rates),
        alphas=tuple(alphas),
        coefficients=poly.coefficients,
        rate_min_per_s=rates[0],
        rate_max_per_s=rates[-1],
        residual_rms=poly.residual_rms,
        reference_rate_per_s=float(ref.strain_rate_per_s),
        degree=poly.degree,
        method=poly.method,
        source=label,
        notes=tuple(notes),
    )
    result.law()  # raises ValueError if alpha <= 0 somewhere on the range
    return result


# --------------------------------------------------------------------------------------
# CSV reader
# --------------------------------------------------------------------------------------


def _data_lines(path: Path) -> list[tuple[int, str]]:
    """Non-comment, non-blank lines with their 1-based line numbers.

    The file goes through the guarded reader (:mod:`kneesim.config.inputs`): a regular
    UTF-8 file of bounded size and row count.
    """
    text = read_text_file(path, "multi-rate curve CSV")
    lines = csv_data_lines(text, COMMENT_PREFIX)
    check_row_count(len(lines) - 1, "multi-rate curve CSV", str(path))
    return lines


def _parse_float(text: str, source: str, number: int, column: str) -> float:
    """A finite float from one CSV field, or a KneesimUserError naming line and column."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise KneesimUserError(
            "not a finite number; write a plain decimal number such as 0.05 or 1.2e4",
            source=source,
            key=f"line {number}, column {column}",
        )
    return value


def read_rate_curves_csv(path: str | Path) -> tuple[RateCurve, ...]:
    """Read a long-format multi-rate curve CSV (format in the module docstring).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    tuple of RateCurve
        One curve per distinct ``strain_rate_per_s``, ascending in rate.

    Raises
    ------
    KneesimUserError
        Missing file or columns, non-numeric values, a non-positive rate, negative or
        non-increasing strain within a rate, a rate with a single point, or fewer than two
        rates. ``source`` is the file, ``key`` the column or line concerned.
    """
    path = Path(path)
    source = str(path)
    lines = _data_lines(path)
    header, index = _read_header(lines, source)
    points: dict[float, list[tuple[float, float]]] = {}
    last_line: dict[float, int] = {}
    for number, fields in zip(
        (n for n, _ in lines[1:]), csv.reader(line for _, line in lines[1:]), strict=True
    ):
        if len(fields) < len(header):
            raise KneesimUserError(
                f"expected {len(header)} comma-separated fields, found {len(fields)}",
                source=source,
                key=f"line {number}",
            )
        rate, strain, value = _read_point(fields, index, source, number)
        curve = points.setdefault(rate, [])
        if curve and strain <= curve[-1][0]:
            raise KneesimUserError(
                f"strain {strain:g} does not increase within the curve at {rate:g} 1/s "
                f"(previous point {curve[-1][0]:g} on line {last_line[rate]}); sort each "
                "curve by increasing strain and remove duplicate strains",
                source=source,
                key=f"line {number}",
            )
        curve.append((strain, value))
        last_line[rate] = number
    _check_curve_counts(points, last_line, source)
    return tuple(
        RateCurve(
            strain_rate_per_s=rate,
            strain=np.array([s for s, _ in points[rate]]),
            values=np.array([v for _, v in points[rate]]),
        )
        for rate in sorted(points)
    )


def _read_header(lines: list[tuple[int, str]], source: str) -> tuple[list[str], dict[str, int]]:
    """The header's column names and the index of each required column."""
    if not lines:
        raise KneesimUserError(
            f"no header and no data; the first non-comment line must be "
            f"'{','.join(REQUIRED_COLUMNS)}'",
            source=source,
        )
    header_number, header_line = lines[0]
    header = [name.strip() for name in next(csv.reader([header_line]))]
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    if missing:
        raise KneesimUserError(
            f"missing column(s) {', '.join(missing)} in the header on line {header_number}; "
            f"the header must be '{','.join(REQUIRED_COLUMNS)}'",
            source=source,
            key=", ".join(missing),
        )
    return header, {name: header.index(name) for name in REQUIRED_COLUMNS}


def _read_point(fields: list[str], index: dict[str, int], source: str,
                number: int) -> tuple[float, float, float]:  # fmt: skip
    """Rate [1/s], strain [-] and value of one data line, checked."""
    rate = _parse_float(fields[index[RATE_COLUMN]], source, number, RATE_COLUMN)
    strain = _parse_float(fields[index[STRAIN_COLUMN]], source, number, STRAIN_COLUMN)
    value = _parse_float(fields[index[VALUE_COLUMN]], source, number, VALUE_COLUMN)
    if rate == 0.0:
        raise KneesimUserError(
            "strain rate 0 1/s labels neither a loading curve (rate > 0) nor an "
            "unloading branch (rate < 0); give the rate of the test",
            source=source,
            key=f"line {number}, column {RATE_COLUMN}",
        )
    if strain < 0.0:
        raise KneesimUserError(
            f"strain {strain:g} is negative; curves start at zero strain (slack length) "
            "and use tensile strain >= 0",
            source=source,
            key=f"line {number}, column {STRAIN_COLUMN}",
        )
    return rate, strain, value


def _check_curve_counts(points: dict[float, list], last_line: dict[float, int],
                        source: str) -> None:  # fmt: skip
    """Enough rates for the regression, and enough points on each curve."""
    if len(points) < MIN_RATES:
        raise KneesimUserError(
            f"found {len(points)} distinct strain rate(s) {sorted(points)}; the regression "
            f"needs curves at {MIN_RATES} or more rates (a reference and at least one other)",
            source=source,
            key=RATE_COLUMN,
        )
    for rate, curve in points.items():
        if len(curve) < MIN_POINTS_PER_CURVE:
            raise KneesimUserError(
                f"the curve at {rate:g} 1/s has {len(curve)} point(s); give each rate at "
                f"least {MIN_POINTS_PER_CURVE} points",
                source=source,
                key=f"line {last_line[rate]}",
            )


def fit_viscoelastic_csv(path: str | Path, reference_rate: float | None = None) -> ViscoelasticFit:
    """Read a multi-rate curve CSV and fit thesis Eqs. 40-41 to it.

    Parameters
    ----------
    path : str or Path
        Long-format CSV (see the module docstring).
    reference_rate : float, optional
        Rate [1/s] of the reference curve; default the slowest loading (positive) rate in the file.

    Returns
    -------
    ViscoelasticFit

    Raises
    ------
    KneesimUserError
        Bad file (see :func:`read_rate_curves_csv`), a reference rate not in the file, or
        data whose fitted polynomial is not positive on the rate range.
    """
    path = Path(path)
    curves = read_rate_curves_csv(path)
    rates = [c.strain_rate_per_s for c in curves]
    try:
        _pick_reference(rates, reference_rate)
    except ValueError as exc:
        raise KneesimUserError(
            f"{exc}; pass one of the listed rates or omit it to use the slowest loading rate",
            source=str(path),
            key="reference_rate",
        ) from None
    try:
        return fit_viscoelastic(
            curves,
            reference_rate=reference_rate,
            source=f"{path.name} (Granados 2015 Eqs. 40-41 fit)",
        )
    except ValueError as exc:
        raise KneesimUserError(str(exc), source=str(path), key="coefficients") from None


# --------------------------------------------------------------------------------------
# Section 4.7.3: splitting whole-ligament data into fibres
# --------------------------------------------------------------------------------------


def split_factors(anterior_forces: ArrayLike, *other_fibre_forces: ArrayLike) -> tuple[float, ...]:
    """Least-squares ratios ``a_k`` of each other fibre's force to the anterior fibre's.

    ``a_k = sum_i f_k,i f_a,i / sum_i f_a,i^2`` minimises ``sum (f_k - a_k f_a)^2``. For
    the ACL and PCL pass the posterior fibre (``a_1``); for the MCL pass the deep and the
    oblique fibre (``a_3``, ``a_4``).

    Parameters
    ----------
    anterior_forces : array_like
        Anterior-fibre forces ``f_a`` from the model over a motion [N].
    *other_fibre_forces : array_like
        Forces of the other fibres of the same ligament, same samples [N].

    Returns
    -------
    tuple of float
        ``(a_k, ...)`` [-], one per other fibre, in the order given.

    Raises
    ------
    ValueError
        No other fibre, mismatched shapes, non-finite forces, or ``f_a`` all zero.

    References
    ----------
    Granados (2015), section 4.7.3.
    """
    if not other_fibre_forces:
        raise ValueError("pass the anterior fibre forces and at least one other fibre")
    fa = np.asarray(anterior_forces, dtype=float).ravel()
    denominator = float(np.dot(fa, fa))
    if not np.all(np.isfinite(fa)) or denominator == 0.0:
        raise ValueError("anterior fibre forces must be finite and not all zero")
    factors = []
    for k, other in enumerate(other_fibre_forces, start=1):
        fk = np.asarray(other, dtype=float).ravel()
        if fk.shape != fa.shape or not np.all(np.isfinite(fk)):
            raise ValueError(
                f"other fibre #{k}: forces must be finite with the anterior fibre's shape"
            )
        factors.append(float(np.dot(fk, fa)) / denominator)
    return tuple(factors)


def split_whole_ligament(
    force: ArrayLike, factors: Sequence[float]
) -> tuple[NDArray[np.float64], ...]:
    """Split whole-ligament forces into fibre forces with the factors of :func:`split_factors`.

    ``F_a = F / (1 + sum a_k)`` and ``F_k = F a_k / (1 + sum a_k)``; the parts sum to ``F``.

    Parameters
    ----------
    force : array_like
        Whole-ligament force (or stress) ``F``, any shape.
    factors : sequence of float
        ``a_k`` [-], e.g. ``(a_1,)`` for ACL/PCL or ``(a_3, a_4)`` for the MCL.

    Returns
    -------
    tuple of ndarray
        ``(F_a, F_1, ...)``: anterior fibre first, then the others in the order of
        ``factors``; each with the shape of ``force``.

    Raises
    ------
    ValueError
        No factors, non-finite factors, or ``1 + sum a_k <= 0``.

    References
    ----------
    Granados (2015), section 4.7.3.
    """
    a = np.asarray(factors, dtype=float).ravel()
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError("give at least one finite split factor")
    total = 1.0 + float(a.sum())
    if total <= 0.0:
        raise ValueError(f"1 + sum of split factors must be positive, got {total:g}")
    f = np.asarray(force, dtype=float)
    return (f / total, *(f * ak / total for ak in a))
