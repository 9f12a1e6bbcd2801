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
    q = min(max(int(np.ceil(span * n)), 3), n)
    robust = np.ones(n)
    fit = _local_quadratic(x, y, robust, q)
    for _ in range(iterations):
        residual = y - fit
        scale = BISQUARE_SCALE * np.median(np.abs(residual))
        if scale <= 0:
            break
        r = residual / scale
        robust = np.where(np.abs(r) < 1.0, (1.0 - r * r) ** 2, 0.0)
        fit = _local_quadratic(x, y, robust, q)
    return fit
