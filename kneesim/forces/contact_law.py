"""Contact law of one overlap region: elastic foundation, optionally damped (Hunt-Crossley-like).

The overlap geometry of two placed outlines (:mod:`kneesim.forces.contact`) gives each lens
its area ``A`` [m^2], centroid, unit normal ``n`` (the direction of the force on body A) and
chord of length ``l`` [m]. This module turns one lens into a normal force and a couple.

Governing equations
-------------------
Elastic (Granados 2015, section 4.8, the thesis's law)::

    F = k A                                                             [N]

with ``k`` the contact stiffness [N/m^2], along ``n`` at the centroid.

Damped (``beta > 0``, the knee extension's gentle start, docs/model.md "Gentle start and
contact damping"): the overlap is an elastic foundation with the Hunt-Crossley-type line
load ``q(s) = k delta(s) (1 + beta d delta/dt (s))`` along the chord (``delta`` the local
depth [m], ``beta`` [s/m]). The relative motion of two rigid bodies makes the penetration
rate linear along the chord, so the integral over the lens gives::

    F = k A (1 + beta v_n)                                              [N]
    C = -k beta J (omega_A - omega_B)                                   [N m], on A
    J = A l^2 / 20                                                      [m^4]

with ``v_n`` the penetration rate at the centroid [m/s] (positive when the bodies approach),
``omega_A - omega_B`` their relative angular velocity [rad/s] and ``J`` the lens's second
moment about its centroid along the chord (:data:`LENS_SECOND_MOMENT_FACTOR`). Hunt and
Crossley (1975), "Coefficient of restitution interpreted as damping in vibroimpact", J. Appl.
Mech. 42:440-445, give the damping proportional to the elastic force; here it is
proportional to the overlap area.

When the damping would pull (``1 + beta v_n < 0``, bodies separating fast), force and couple
are scaled by ``s = -1 / (beta v_n)`` together, which leaves a zero normal force: the damping
only ever dissipates and never pulls the bodies together.

Deliberately not modelled: friction, depth dependence of the stiffness, poroelastic
(rate-history) cartilage.
"""

from __future__ import annotations

import numba

LENS_SECOND_MOMENT_FACTOR = 1.0 / 20.0
"""Second moment of an overlap region about its centroid along the chord, per unit area and
squared chord length: ``J = A l^2 / 20``, exact for a parabolic lens (the leading-order shape
of the overlap of two smooth curves): depth ``h (1 - 4 s^2 / l^2)`` gives ``A = 2 h l / 3``
and ``J = h l^3 / 30`` [-]."""


@numba.njit(cache=True, inline="always")
def region_force(k, beta, area, chord_squared, penetration_rate, relative_angular_velocity):
    """Normal force [N] and couple on body A [N m] of one overlap region (module docstring).

    Parameters
    ----------
    k : float
        Contact stiffness [N/m^2].
    beta : float
        Damping coefficient [s/m]; 0 is the thesis's undamped law (no couple).
    area : float
        Overlap area ``A`` [m^2].
    chord_squared : float
        Squared chord length ``l^2`` [m^2].
    penetration_rate : float
        ``v_n`` at the centroid [m/s], positive when the bodies approach.
    relative_angular_velocity : float
        ``omega_A - omega_B`` [rad/s].

    Returns
    -------
    force, couple : float
        ``F`` along the region's normal (on A; B gets ``-F``) and ``C`` on A (B gets ``-C``).
    """
    damping = beta * penetration_rate
    # the damping part at full scale, or scaled to leave a zero normal force
    if damping >= -1.0:
        scale, force = 1.0, k * area * (1.0 + damping)
    else:
        scale, force = -1.0 / damping, 0.0
    couple = 0.0
    if beta > 0.0:
        second_moment = LENS_SECOND_MOMENT_FACTOR * area * chord_squared
        couple = -scale * k * beta * second_moment * relative_angular_velocity
    return force, couple
