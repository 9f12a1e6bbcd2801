"""Variance-based sensitivity indices, a validated surrogate, and ROC separability.

Surrogate: a polynomial chaos expansion of total degree two in the unit-cube coordinates
``u`` of the samples (``x = 2u - 1``, uniform on [-1, 1]; any independent input
distribution maps to it through its inverse distribution function). The basis is the
orthogonal Legendre polynomials, ``P1(x) = x``, ``P2(x) = (3x^2 - 1)/2`` and the products
``P1(x_i) P1(x_j)``; three nested forms are tried (``linear``, ``additive`` = linear and
squares, ``quadratic`` = all of them), each with a ridge penalty, and the form and penalty
with the smallest leave-one-out error (closed form for ridge regression: ``e_i / (1 -
H_ii)``) are kept. Its leave-one-out R^2 and RMSE are the validation stored with the
results and used as model error by the diagnosis.

Sobol' indices of a Legendre expansion follow from its coefficients (Sudret 2008, Reliab.
Eng. Syst. Saf. 93:964, Eq. 36-38): with ``E[P1^2] = 1/3``, ``E[P2^2] = 1/5`` and
``E[(P1 P1')^2] = 1/9`` under the uniform measure, the variance of each term is its
coefficient squared times that; the first-order index of ``x_i`` sums its own terms, the
total index adds every product term holding ``x_i``. :func:`pick_freeze_indices` is the
Monte Carlo estimator (Saltelli et al. 2010, Comput. Phys. Commun. 181:259, Table 2: the
Saltelli first-order and Jansen total-order formulas) for any function; the tests use it
as an independent check.

Separability: the area under the ROC curve of two samples, ``AUC = P(X_pos > X_neg) +
P(X_pos = X_neg)/2`` (the Mann-Whitney statistic over ``n_pos n_neg``); 0.5 = the two
populations cannot be told apart by a threshold on this output, 0 or 1 = fully separate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import rankdata

#: Surrogate forms, in order of size.
FORMS = ("linear", "additive", "quadratic")
#: Ridge penalties tried (the features are O(1)) [-].
RIDGE_PENALTIES = tuple(np.logspace(-8, 2, 21))
#: Second moments of the Legendre terms under the uniform measure on [-1, 1].
VAR_P1, VAR_P2, VAR_P1P1 = 1.0 / 3.0, 1.0 / 5.0, 1.0 / 9.0
#: Output variance below this fraction of the squared mean counts as constant [-]: its
#: indices are undefined (NaN).
CONSTANT_OUTPUT_RTOL = 1e-12


def _pairs(d: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(d) for j in range(i + 1, d)]


def features(u: np.ndarray, form: str) -> np.ndarray:
    """Legendre features (n, p) of unit-cube points ``u`` (n, d) for a surrogate ``form``."""
    x = 2.0 * np.atleast_2d(np.asarray(u, dtype=float)) - 1.0
    cols = [x]
    if form in ("additive", "quadratic"):
        cols.append(0.5 * (3.0 * x**2 - 1.0))
    if form == "quadratic":
        d = x.shape[1]
        cols.append(np.column_stack([x[:, i] * x[:, j] for i, j in _pairs(d)])
                    if d > 1 else np.zeros((len(x), 0)))  # fmt: skip
    if form not in FORMS:
        raise ValueError(f"unknown surrogate form {form!r}; use one of {FORMS}")
    return np.hstack(cols)


@dataclass(frozen=True)
class Surrogate:
    """A fitted expansion ``y = c0 + sum c_k phi_k(u)`` with its cross-validation."""

    form: str
    d: int
    intercept: float
    coefficients: np.ndarray  # (p,)
    penalty: float
    loo_rmse: float  # leave-one-out root-mean-square error, output units
    loo_r2: float  # 1 - SS_loo / SS_tot [-]
    n_samples: int

    def predict(self, u: np.ndarray) -> np.ndarray:
        """Surrogate output at unit-cube points ``u`` (n, d); shape (n,)."""
        return self.intercept + features(u, self.form) @ self.coefficients

    def term_variances(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Variance of the linear (d,), square (d,) and product (d(d-1)/2,) terms."""
        d, c = self.d, self.coefficients
        lin = c[:d] ** 2 * VAR_P1
        sq = c[d:2 * d] ** 2 * VAR_P2 if self.form != "linear" else np.zeros(d)
        prod = c[2 * d:] ** 2 * VAR_P1P1 if self.form == "quadratic" else np.zeros(0)
        return lin, sq, prod

    def sobol_indices(self) -> tuple[np.ndarray, np.ndarray]:
        """First-order and total Sobol' indices (d,), (d,) of the surrogate; NaN if constant."""
        lin, sq, prod = self.term_variances()
        total_var = lin.sum() + sq.sum() + prod.sum()
        if not total_var > CONSTANT_OUTPUT_RTOL * max(self.intercept**2, 1e-300):
            return np.full(self.d, np.nan), np.full(self.d, np.nan)
        first = (lin + sq) / total_var
        total = first.copy()
        for k, (i, j) in enumerate(_pairs(self.d) if self.form == "quadratic" else []):
            total[i] += prod[k] / total_var
            total[j] += prod[k] / total_var
        return first, total


def _ridge_loo(phi: np.ndarray, y: np.ndarray, penalty: float):
    """Ridge fit with an unpenalised intercept; coefficients and leave-one-out residuals."""
    n, p = phi.shape
    a = np.hstack([np.ones((n, 1)), phi])
    reg = np.diag(np.r_[0.0, np.full(p, penalty * n)])
    gram = a.T @ a + reg
    coef = np.linalg.solve(gram, a.T @ y)
    hat_diag = np.einsum("ij,ji->i", a, np.linalg.solve(gram, a.T))
    resid = y - a @ coef
    loo = resid / np.maximum(1.0 - hat_diag, 1e-12)
    return coef, loo


def fit_surrogate(u: np.ndarray, y: np.ndarray, forms: tuple[str, ...] = FORMS) -> Surrogate:
    """The form and ridge penalty with the smallest leave-one-out error (module docstring).

    Parameters
    ----------
    u : ndarray, shape (n, d)
        Unit-cube coordinates of the samples.
    y : ndarray, shape (n,)
        Output at each sample (finite).
    """
    u = np.atleast_2d(np.asarray(u, dtype=float))
    y = np.asarray(y, dtype=float)
    n, d = u.shape
    if n < 3 or len(y) != n or not np.all(np.isfinite(y)):
        raise ValueError("need at least 3 finite outputs, one per sample")
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    best = None
    for form in forms:
        phi = features(u, form)
        for penalty in RIDGE_PENALTIES:
            coef, loo = _ridge_loo(phi, y, penalty)
            mse = float(np.mean(loo**2))
            if best is None or mse < best[0] * (1 - 1e-9):
                best = (mse, form, penalty, coef)
    mse, form, penalty, coef = best
    r2 = 1.0 - mse * n / ss_tot if ss_tot > 0 else float("nan")
    return Surrogate(form, d, float(coef[0]), coef[1:], float(penalty), float(np.sqrt(mse)),
                     float(r2), n)  # fmt: skip


def pick_freeze_indices(func, d: int, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Monte Carlo first-order (Saltelli 2010) and total (Jansen 1999) indices of ``func``.

    ``func`` maps unit-cube points (m, d) to outputs (m,); it is called on ``n (d + 2)``
    points (two independent uniform matrices A, B and the d matrices A with column i of B).
    """
    rng = np.random.default_rng(seed)
    a, b = rng.random((n, d)), rng.random((n, d))
    fa, fb = func(a), func(b)
    var = np.var(np.r_[fa, fb])
    first, total = np.empty(d), np.empty(d)
    for i in range(d):
        ab = a.copy()
        ab[:, i] = b[:, i]
        fab = func(ab)
        first[i] = np.mean(fb * (fab - fa)) / var
        total[i] = 0.5 * np.mean((fa - fab) ** 2) / var
    return first, total


def roc_auc(negative: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of ``positive`` against ``negative`` (finite values only).

    ``P(positive > negative) + P(equal)/2`` from the Mann-Whitney rank sum; NaN if either
    sample is empty.
    """
    neg = np.asarray(negative, dtype=float)
    pos = np.asarray(positive, dtype=float)
    neg, pos = neg[np.isfinite(neg)], pos[np.isfinite(pos)]
    if not len(neg) or not len(pos):
        return float("nan")
    ranks = rankdata(np.r_[neg, pos])
    u_stat = ranks[len(neg):].sum() - len(pos) * (len(pos) + 1) / 2.0
    return float(u_stat / (len(neg) * len(pos)))
