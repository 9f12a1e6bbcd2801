"""One-dimensional root search by stepping, for the displacement-controlled fallbacks of the
static solvers (``kneesim.exercises.seated``, ``kneesim.exercises.loaded_tibia``).

A residual that is flat over a stretch (a slack fibre that engages only after millimetres
of free travel) defeats Newton-type solvers; stepping until the residual changes sign, then
Brent's method within the last step, finds the crossing wherever it lies within reach.
"""

from __future__ import annotations

from collections.abc import Callable

from scipy.optimize import brentq


def march_to_root(f: Callable[[float], float], x0: float, step: float, max_steps: int,
                  xtol: float) -> float | None:  # fmt: skip
    """Root of ``f`` found by stepping from ``x0`` by ``step`` until ``f`` changes sign,
    then Brent's method (to ``xtol``) within the last step; None when no sign change comes
    within ``max_steps`` steps."""
    x, fx = x0, f(x0)
    if fx == 0.0:
        return x
    for _ in range(max_steps):
        ahead = x + step
        f_ahead = f(ahead)
        if f_ahead == 0.0:
            return ahead
        if (f_ahead > 0.0) != (fx > 0.0):
            return brentq(f, min(x, ahead), max(x, ahead), xtol=xtol)
        x, fx = ahead, f_ahead
    return None
