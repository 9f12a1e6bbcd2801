"""Shampine's L-stable Rosenbrock 2(3) pair (the method of MATLAB's ode23s), compiled.

For stiff phases of the viscoelastic ligament model: the strain-rate factor makes a taut
fibre act as a stiff damper (``dF/d(strain rate) = alpha'(r) F_e``), which limits an
explicit method's step to the damper's time scale. Per step, with ``W = I - h d J``::

    k1 = W^-1 (f(t, y) + h d T)
    k2 = W^-1 (f(t + h/2, y + h k1 / 2) - k1) + k1
    y1 = y + h k2
    k3 = W^-1 (f(t + h, y1) - e32 (k2 - f1) - 2 (k1 - f0) + h d T)
    error = h (k1 - 2 k2 + k3) / 6

with ``d = 1 / (2 + sqrt 2)``, ``e32 = 6 + sqrt 2``, ``J = df/dy`` and ``T = df/dt`` (here by
forward differences). Dense output: ``y(t + s h) = y + h [s (1 - s) k1 + s (s - 2 d) k2] /
(1 - 2 d)``. Reference: Shampine and Reichelt (1997), "The MATLAB ODE suite", SIAM J. Sci.
Comput. 18:1-22, section 3.1.
"""

from __future__ import annotations

import numba
import numpy as np

D = 1.0 / (2.0 + np.sqrt(2.0))
E32 = 6.0 + np.sqrt(2.0)
ERROR_EXPONENT = 1.0 / 3.0  # error estimate is O(h^3)
#: Relative perturbation of the forward-difference Jacobian: sqrt of machine epsilon.
FD_RELATIVE_STEP = np.sqrt(np.finfo(np.float64).eps)


@numba.njit(cache=True)
def dense_value(y0, k1, k2, h, s, out):
    """State at the fraction ``s`` in [0, 1] of the last step (2nd order)."""
    c1 = s * (1.0 - s) / (1.0 - 2.0 * D)
    c2 = s * (s - 2.0 * D) / (1.0 - 2.0 * D)
    for i in range(len(y0)):
        out[i] = y0[i] + h * (c1 * k1[i] + c2 * k2[i])


@numba.njit(cache=True)
def lu_factor(a, pivots):
    """In-place LU factorisation with partial pivoting (Doolittle): ``P a = L U``.

    ``a`` (n, n) is overwritten by ``L`` (unit diagonal, below) and ``U``; ``pivots[k]`` is
    the row swapped with row ``k``. Returns False if ``a`` is singular. One factorisation
    of ``W`` serves the three solves of a step (small ``n``: no LAPACK call overhead).
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        pivots[k] = p
        if a[p, k] == 0.0:
            return False
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        for i in range(k + 1, n):
            a[i, k] /= a[k, k]
            for j in range(k + 1, n):
                a[i, j] -= a[i, k] * a[k, j]
    return True


@numba.njit(cache=True)
def lu_solve(lu, pivots, b):
    """Solve ``a x = b`` in place in ``b`` from :func:`lu_factor`'s output."""
    n = lu.shape[0]
    for k in range(n):
        p = pivots[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        for j in range(i):
            b[i] -= lu[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            b[i] -= lu[i, j] * b[j]
        b[i] /= lu[i, i]
