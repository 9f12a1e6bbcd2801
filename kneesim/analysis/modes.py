"""Natural frequencies and damping ratios of the nervous-leg model linearised at rest.

The nervous-leg model (femur pinned at the hip, tibia pinned at the ankle) has the state
``y = [q, dq/dt]`` with ``q`` the two bone rotations. About a rest state ``y0``
(``dq/dt = 0`` and ``f(y0) = 0``) the motion obeys ``dy/dt ~ J (y - y0)`` with ``J = df/dy``
the Jacobian of the compiled right-hand side, here by **central differences** (step
``h_j = eps^(1/3) max(|y_j|, 1)``, error O(h^2), i.e. about 1e-10 relative). Each complex
pair of eigenvalues ``lambda = -zeta w_n +- i w_n sqrt(1 - zeta^2)`` of ``J`` is a mode with

    natural frequency  f_n = |lambda| / (2 pi)              [Hz]
    damping ratio      zeta = -Re(lambda) / |lambda|        [-]

and a real eigenvalue is an overdamped (``zeta = 1`` reported with ``f_n = |lambda|/2 pi``,
``oscillatory = False``) or, if positive, an unstable direction.

Elastic ligaments: ``f`` is smooth at rest and ``J`` is its plain Jacobian.

Viscoelastic ligaments: the force is ``alpha(clip(r)) F_e`` (thesis Eq. 41) with the strain
rate ``r`` held in ``[r_min, r_max]``; at rest ``r = 0 < r_min``, so ``f`` is smooth there
but only on the *flat* (clipped) branch, whose tangent has no viscous term at all. A
vibration drives the fibre strain rates far beyond ``r_min`` (amplitudes 0.04-0.3 1/s
against ``r_min = 0.01`` 1/s on the default knee), so each fibre spends about half of every
cycle on the polynomial (*loading*) branch and half on the flat branch. Three
linearisations are offered (``linearisation=``):

* ``"flat"``: the plain Jacobian at rest (the limit of strain rates below ``r_min``);
* ``"loading"``: the Jacobian of the loading branch continued through rest, obtained by
  differentiating the same right-hand side with the cubic shifted so that its start
  ``r_min`` sits at ``r = 0`` and the lower clip removed (``alpha(r) -> alpha(r + r_min)``,
  so ``alpha`` and hence the stiffness at rest are unchanged and the viscous slope is
  ``alpha'(r_min)``);
* ``"describing"`` (default): the mean of the two. This is the describing-function
  (first-harmonic, Krylov-Bogoliubov) equivalent of a bilinear damper under a sinusoidal
  strain rate that spends half of each cycle on each branch: its equivalent slope is the
  mean of the two slopes (Gelb and Vander Velde 1968, *Multiple-input describing functions
  and nonlinear system design*, ch. 2). It ignores the curvature of the cubic, so it
  overstates the damping for strain-rate amplitudes where ``alpha'`` has fallen.

The positional columns of the three Jacobians agree (same ``alpha`` at rest); only the
velocity columns differ.

Rest state: the seated equilibrium is solved with elastic forces, and at rest the
viscoelastic factor is ``alpha(r_min)``, not 1 (3.4 % on the default knee), so that state
is not at rest for the viscoelastic model. The viscoelastic rest state is found from it
by Newton iterations on the accelerations with the pins where the seated equilibrium put
them, and reported (``rest_shift_rad``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from kneesim.model.assemble import AssembledModel
from kneesim.model.kernel import KernelData, Scratch, rhs

Linearisation = Literal["flat", "loading", "describing"]
LINEARISATIONS: tuple[str, ...] = ("flat", "loading", "describing")

#: Central-difference step relative to ``max(|y_j|, 1)`` [-]: the cube root of the machine
#: epsilon balances truncation (O(h^2)) and round-off (O(eps/h)) errors.
CENTRAL_DIFFERENCE_STEP = float(np.finfo(np.float64).eps ** (1.0 / 3.0))
#: Newton iterations allowed when moving to the viscoelastic rest state [-].
REST_NEWTON_ITERATIONS = 20
#: Acceleration residual accepted as rest [rad/s^2] (gravity gives ~1e2 on the femur).
REST_ACCELERATION_TOL = 1e-8
#: Columns of the viscoelastic table used by the kernel (see kneesim.model.kernel).
_VISCO_COEFFS, _VISCO_RATE_MIN, _VISCO_RATE_MAX = slice(1, 5), 5, 6


@dataclass(frozen=True)
class Mode:
    """One eigenvalue pair (or real eigenvalue) of the linearised model.

    Attributes
    ----------
    natural_frequency_hz : float
        ``|lambda| / 2 pi`` [Hz].
    damping_ratio : float
        ``-Re(lambda) / |lambda|`` [-]; 1 for a real negative eigenvalue.
    damped_frequency_hz : float
        ``Im(lambda) / 2 pi`` [Hz]; 0 for a real eigenvalue.
    oscillatory : bool
        A complex pair (underdamped) rather than a real eigenvalue.
    eigenvalue : complex
        ``lambda`` [1/s] (the one with ``Im >= 0``).
    shape : dict[str, float]
        Modulus of the eigenvector's position part per coordinate, largest = 1 [-].
    """

    natural_frequency_hz: float
    damping_ratio: float
    damped_frequency_hz: float
    oscillatory: bool
    eigenvalue: complex
    shape: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class ModalAnalysis:
    """Modes of one condition and ligament model, by increasing natural frequency."""

    viscoelastic: bool
    linearisation: str
    modes: tuple[Mode, ...]
    jacobian: np.ndarray
    coordinate_names: tuple[str, ...]
    rest_state: np.ndarray
    rest_shift_rad: float
    rest_residual: float

    @property
    def oscillatory_modes(self) -> tuple[Mode, ...]:
        return tuple(m for m in self.modes if m.oscillatory)


def central_jacobian(data: KernelData, scratch: Scratch, y0: np.ndarray) -> np.ndarray:
    """``df/dy`` of the compiled right-hand side at ``(t = 0, y0)`` by central differences.

    Parameters
    ----------
    data, scratch : KernelData, Scratch
        An assembled model's kernel arrays and a work area.
    y0 : ndarray, shape (n,)
        State [rad, rad/s].

    Returns
    -------
    ndarray, shape (n, n)
        Jacobian [1/s, 1/s^2 per rad, ...].
    """
    n = len(y0)
    jac = np.empty((n, n))
    for j in range(n):
        step = CENTRAL_DIFFERENCE_STEP * max(abs(y0[j]), 1.0)
        plus, minus = y0.copy(), y0.copy()
        plus[j] += step
        minus[j] -= step
        jac[:, j] = (rhs(data, scratch, 0.0, plus) - rhs(data, scratch, 0.0, minus)) / (2 * step)
    return jac


def loading_branch_data(data: KernelData) -> KernelData:
    """Kernel arrays whose strain-rate factor is the loading branch continued through rest.

    ``alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3`` on ``[r_min, r_max]`` becomes
    ``alpha(r + r_min)`` on ``(-inf, r_max - r_min]``: the same cubic shifted so that its
    start sits at ``r = 0``, with no lower clip.
    """
    visco = data.fibre_visco.copy()
    for row in visco:
        rate_min = row[_VISCO_RATE_MIN]
        shifted = np.polynomial.Polynomial(row[_VISCO_COEFFS])(
            np.polynomial.Polynomial([rate_min, 1.0])
        ).coef
        coefficients = np.zeros(4)
        coefficients[: len(shifted)] = shifted
        row[_VISCO_COEFFS] = coefficients
        row[_VISCO_RATE_MAX] -= rate_min
        row[_VISCO_RATE_MIN] = -np.inf
    return data._replace(fibre_visco=visco)


def linearised_jacobian(
    model: AssembledModel, y0: np.ndarray, linearisation: Linearisation = "describing"
) -> np.ndarray:
    """Jacobian of the model at ``y0`` under the chosen viscoelastic linearisation."""
    if linearisation not in LINEARISATIONS:
        raise ValueError(f"unknown linearisation {linearisation!r}; use one of {LINEARISATIONS}")
    scratch = model.scratch()
    flat = central_jacobian(model.data, scratch, y0)
    if not model.viscoelastic or linearisation == "flat":
        return flat
    loading = central_jacobian(loading_branch_data(model.data), scratch, y0)
    return loading if linearisation == "loading" else 0.5 * (flat + loading)


def rest_state(model: AssembledModel, y_start: np.ndarray) -> tuple[np.ndarray, float]:
    """Rest state near ``y_start`` (zero velocities, zero accelerations) by Newton.

    Returns the state and the largest remaining acceleration [rad/s^2].
    """
    nq = model.layout.nq
    scratch = model.scratch()
    y = y_start.copy()
    y[nq:] = 0.0
    for _ in range(REST_NEWTON_ITERATIONS):
        accel = rhs(model.data, scratch, 0.0, y)[nq:]
        if np.max(np.abs(accel)) <= REST_ACCELERATION_TOL:
            break
        jac = central_jacobian(model.data, scratch, y)[nq:, :nq]
        y[:nq] -= np.linalg.solve(jac, accel)
    residual = float(np.max(np.abs(rhs(model.data, scratch, 0.0, y)[nq:])))
    return y, residual


def modes_from_jacobian(jac: np.ndarray, names: tuple[str, ...]) -> tuple[Mode, ...]:
    """Modes of ``dy/dt = J y`` for ``y = [q, dq/dt]`` with coordinates ``names``.

    Parameters
    ----------
    jac : ndarray, shape (2 nq, 2 nq)
        Jacobian [1/s ...].
    names : tuple of str, length nq
        Names of the generalized coordinates.

    Returns
    -------
    tuple of Mode
        By increasing natural frequency; a complex pair appears once.
    """
    nq = len(names)
    values, vectors = np.linalg.eig(jac)
    modes = []
    for k in np.flatnonzero(values.imag >= 0.0):
        lam = complex(values[k])
        magnitude = abs(lam)
        oscillatory = lam.imag > 0.0
        shape = np.abs(vectors[:nq, k])
        shape = shape / shape.max() if shape.max() > 0 else shape
        modes.append(Mode(
            natural_frequency_hz=magnitude / (2 * np.pi),
            damping_ratio=(-lam.real / magnitude if magnitude > 0 else 0.0) + 0.0,
            damped_frequency_hz=lam.imag / (2 * np.pi) + 0.0,
            oscillatory=oscillatory, eigenvalue=lam,
            shape={name: float(s) for name, s in zip(names, shape, strict=True)},
        ))  # fmt: skip
    return tuple(sorted(modes, key=lambda m: m.natural_frequency_hz))


def modal_analysis(
    model: AssembledModel, start: np.ndarray, linearisation: Linearisation = "describing",
) -> ModalAnalysis:  # fmt: skip
    """Modes of an assembled model about the rest state nearest ``start``.

    Parameters
    ----------
    model : AssembledModel
        The model, its drive at rest (zero amplitude).
    start : ndarray, shape (2 nq,)
        The state the rest state is sought from (an equilibrium at rest) [rad, rad/s].
    linearisation : {"flat", "loading", "describing"}
        How the clipped viscoelastic factor is linearised (see the module docstring).

    Returns
    -------
    ModalAnalysis
    """
    viscoelastic = model.viscoelastic
    y0, residual = rest_state(model, start)
    jac = linearised_jacobian(model, y0, linearisation)
    names = model.layout.names
    nq = model.layout.nq
    return ModalAnalysis(
        viscoelastic=viscoelastic, linearisation=linearisation if viscoelastic else "exact",
        modes=modes_from_jacobian(jac, names), jacobian=jac, coordinate_names=names,
        rest_state=y0, rest_shift_rad=float(np.max(np.abs(y0[:nq] - start[:nq]))),
        rest_residual=residual,
    )  # fmt: skip
