"""Ligament fibre: nonlinear elastic law of Granados (2015), Eqs. 35-37 / 50.

A fibre is a tension-only spring between two bone-fixed insertion points. With length ``L``,
slack length ``L0`` and strain ``eps = (L - L0) / L0``::

    F = 0                              eps <= 0                 (Eq. 35, slack)
    F = k_q (L - L0)^2                 0 < eps < 2 eps0         (Eq. 36, toe region)
    F = k_l (L - (1 + eps0) L0)        eps >= 2 eps0            (Eq. 37, linear region)

``eps0`` follows from continuity (thesis section 5.3): equal force at ``eps = 2 eps0`` gives
``k_l = 4 k_q eps0 L0``, which also makes the slope continuous there. From the Blankevoort
(1991) constants ``k`` [N per unit strain] and ``eps_l``: ``k_q = k / (4 eps_l L0^2)``,
``k_l = k / L0``, ``eps0 = eps_l``.

The viscoelastic factor (thesis Eq. 41) multiplies this force; it lives in
``kneesim.forces.viscoelastic``. Not modelled: wrapping of fibres around bone, fibre
recruitment within a bundle, damage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class FibreConstants:
    """Constants of one fibre in the thesis's form.

    Attributes
    ----------
    slack_length_m : L0 [m]
    k_quadratic_n_per_m2 : k_q [N/m^2]
    k_linear_n_per_m : k_l [N/m]
    eps0 : eps0 [-]
    """

    slack_length_m: float
    k_quadratic_n_per_m2: float
    k_linear_n_per_m: float
    eps0: float


def constants_from_blankevoort(
    stiffness_n: float, eps_l: float, reference_length_m: float, reference_strain: float
) -> FibreConstants:
    """Thesis constants from Blankevoort-type ``k`` [N/strain], ``eps_l`` and a reference pose.

    ``L0 = L_ref / (1 + eps_ref)``, ``k_q = k / (4 eps_l L0^2)``, ``k_l = k / L0``.
    """
    slack = reference_length_m / (1.0 + reference_strain)
    return FibreConstants(
        slack_length_m=slack,
        k_quadratic_n_per_m2=stiffness_n / (4.0 * eps_l * slack**2),
        k_linear_n_per_m=stiffness_n / slack,
        eps0=eps_l,
    )


@numba.njit(cache=True, inline="always")
def elastic_fibre_force(length, slack_length, k_q, k_l, eps0):
    """Elastic fibre tension [N] at ``length`` [m], Eqs. 35-37 (scalar, compiled)."""
    stretch = length - slack_length
    if stretch <= 0.0:
        return 0.0
    if stretch < 2.0 * eps0 * slack_length:
        return k_q * stretch * stretch
    return k_l * (length - (1.0 + eps0) * slack_length)


def elastic_fibre_force_array(length, constants: FibreConstants) -> np.ndarray:
    """Vectorised twin of :func:`elastic_fibre_force` for analysis and output."""
    c = constants
    length = np.asarray(length, dtype=float)
    stretch = length - c.slack_length_m
    toe = c.k_quadratic_n_per_m2 * stretch**2
    linear = c.k_linear_n_per_m * (length - (1.0 + c.eps0) * c.slack_length_m)
    in_toe = stretch < 2 * c.eps0 * c.slack_length_m
    return np.where(stretch <= 0, 0.0, np.where(in_toe, toe, linear))


def elastic_fibre_energy_array(length, constants: FibreConstants) -> np.ndarray:
    """Strain energy [J] stored in the elastic fibre, the integral of Eqs. 35-37 over length.

    ``U = k_q s^3 / 3`` in the toe region (``s = L - L0``), and past ``s_t = 2 eps0 L0``
    ``U = k_q s_t^3 / 3 + k_l [(L - (1 + eps0) L0)^2 - (eps0 L0)^2] / 2``.
    """
    c = constants
    length = np.asarray(length, dtype=float)
    stretch = length - c.slack_length_m
    s_t = 2 * c.eps0 * c.slack_length_m
    toe = c.k_quadratic_n_per_m2 * np.clip(stretch, 0, None) ** 3 / 3
    linear = c.k_quadratic_n_per_m2 * s_t**3 / 3 + 0.5 * c.k_linear_n_per_m * (
        (length - (1 + c.eps0) * c.slack_length_m) ** 2 - (c.eps0 * c.slack_length_m) ** 2
    )
    return np.where(stretch <= s_t, toe, linear)
