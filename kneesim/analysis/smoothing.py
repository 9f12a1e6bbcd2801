"""Robust LOESS smoothing (Cleveland 1979), as MATLAB's ``smooth(..., 'rloess')``.

For each point ``x_i`` a quadratic ``a + b (x - x_i) + c (x - x_i)^2`` is fitted by weighted
least squares to the ``q = ceil(span * n)`` nearest points, with tricube distance weights

    w_j = (1 - (|x_j - x_i| / d_i)^3)^3,   d_i = distance to the q-th nearest point,

and the smoothed value is ``a``. Robustness: from the residuals ``r_j`` of the last fit,
bisquare weights ``delta_j = (1 - (r_j / (6 M))^2)^2`` for ``|r_j| < 6 M`` (else 0), ``M`` the
median absolute residual, multiply the tricube weights in the next fit (Cleveland 1979,
J. Am. Stat. Assoc. 74:829-836; points beyond six median absolute deviations get zero
weight, as the thesis describes rloess in section 6.4). The span is a fraction of the
points (the thesis used 0.3).

Bias. A local quadratic reproduces a quadratic exactly, but it flattens sharper peaks and
spreads a force into its neighbours: smoothed across the instant a fibre goes slack, a force
that is zero in the raw series becomes non-zero (the ACL of the knee extension, smoothed
with span 0.3 over the whole run, carried force at 75-62 degrees where the raw force is 0,
and the tibio-femoral peak dropped from 850 to 745 N). On a series that is zero most of the
time the robustness weights can do worse: a sin^2 force pulse of 850 N on 40 % of the
samples, span 0.3, comes out at 829 N with about 30 N where the raw force is 0 after one
robustness pass, and at 0 N everywhere after the default four (the bisquare weights mark the
whole pulse as outliers). :func:`robust_loess_on_support`
smooths a tension-only series only where it is non-zero (each stretch on its own, with the
same number of points per local fit), so zero stays zero, nothing turns negative, and the
remaining bias is the flattening of peaks within a stretch: the same pulse peaks at 837 N
(1.5 % low; ``tests/test_plots.py`` measures it). On the default knee's extension
(elastic, 90 degrees to full extension) the tibio-femoral peak is 847 N raw and 797 N
smoothed on its support (6 % low), and the ACL fibres stay at 0 N wherever they are slack.
"""

from __future__ import annotations

import numpy as np

#: Robustness iterations after the first fit: 4, so five fits in all, as MATLAB's
#: smooth(..., 'rloess'): its documentation ("Smoothing Data", Curve Fitting Toolbox) repeats
#: the weight-and-refit steps "for a total of five iterations", and the CharAnalysis R
#: package's char_lowess, written to match MATLAB's smooth(), documents its robust variant
#: as nIter = 5 in total, 1 initial fit + 4 updates (rdrr.io/cran/CharAnalysis, char_lowess).
#: Cleveland (1979) recommends 2.
ROBUST_ITERATIONS = 4
#: Residual scale of the bisquare: six median absolute residuals.
BISQUARE_SCALE = 6.0


def _local_quadratic(x, y, weights_robust, q):
    n = len(x)
    out = np.empty(n)
    for i in range(n):
        dist = np.abs(x - x[i])
        idx = np.argpartition(dist, q - 1)[:q]
        d_max = dist[idx].max()
        if d_max <= 0:
            out[i] = y[i]
            continue
        u = dist[idx] / (d_max * (1.0 + 1e-12))
        w = (1.0 - u**3) ** 3 * weights_robust[idx]
        dx = x[idx] - x[i]
        design = np.column_stack([np.ones(q), dx, dx * dx])
        sw = np.sqrt(w)
        coef, *_ = np.linalg.lstsq(design * sw[:, None], y[idx] * sw, rcond=None)
        out[i] = coef[0]
    return out


def robust_loess(x, y, span: float = 0.3, iterations: int = ROBUST_ITERATIONS) -> np.ndarray:
    """Robust locally quadratic smoothing of ``y(x)`` (module docstring); same shape as ``y``.

    ``span`` is the fraction of points in each local fit, in (0, 1]; at least 3 points are
    used. ``iterations = 0`` gives plain LOESS.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if not 0.0 < span <= 1.0:
        raise ValueError(f"span must be in (0, 1], got {span}")
    n = len(x)
    if n < 3:
        return y.copy()
    return _robust_fit(x, y, _points_per_fit(span, n), iterations)


def _points_per_fit(span: float, n: int) -> int:
    """Points in each local fit: ``ceil(span n)``, at least 3, at most ``n``."""
    return min(max(int(np.ceil(span * n)), 3), n)


def _robust_fit(x: np.ndarray, y: np.ndarray, q: int, iterations: int) -> np.ndarray:
    n = len(x)
    q = min(q, n)
    robust = np.ones(n)
    fit = _local_quadratic(x, y, robust, q)
    for _ in range(iterations):
        residual = y - fit
        scale = BISQUARE_SCALE * np.median(np.abs(residual))
        if scale <= 0:
            break
        with np.errstate(over="ignore"):  # a subnormal scale: |r| = inf, weight 0
            r = residual / scale
        inside = np.abs(r) < 1.0
        robust = np.zeros(n)
        robust[inside] = (1.0 - r[inside] ** 2) ** 2
        fit = _local_quadratic(x, y, robust, q)
    return fit


def robust_loess_on_support(x, y, span: float = 0.3,
                            iterations: int = ROBUST_ITERATIONS) -> np.ndarray:  # fmt: skip
    """Robust LOESS of a non-negative series (a tension, a contact force) on its support.

    Each contiguous stretch where ``y > 0`` is smoothed on its own with the number of
    points per fit that ``span`` gives over the whole series (:func:`robust_loess`); a
    stretch shorter than 3 points is kept as it is; samples where ``y == 0`` stay exactly
    0, and the result is clipped at 0 (a tension-only quantity cannot turn negative).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if not 0.0 < span <= 1.0:
        raise ValueError(f"span must be in (0, 1], got {span}")
    if np.any(y < 0):
        raise ValueError("robust_loess_on_support is for non-negative series")
    q = _points_per_fit(span, len(y))
    out = np.zeros_like(y)
    positive = y > 0
    edges = np.flatnonzero(np.diff(np.concatenate(([0], positive.astype(np.int8), [0]))))
    for start, stop in zip(edges[::2], edges[1::2], strict=True):
        if stop - start < 3:
            out[start:stop] = y[start:stop]
        else:
            out[start:stop] = _robust_fit(x[start:stop], y[start:stop], q, iterations)
    return np.maximum(out, 0.0)
