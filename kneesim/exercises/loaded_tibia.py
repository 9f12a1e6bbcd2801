"""Quasi-static equilibrium of a loaded tibia at a held flexion (femur fixed).

Shared by the passive-flexion and the laxity exercises. The femur is fixed in the standing
pose (its anatomical frame on the global frame: +X anterior, +Y proximal). The tibia's
rotation is held at ``theta = -flexion`` (knee flexion positive; the shank swings
posteriorly), and its two translations ``(X, Y)`` relax to equilibrium under the ligament
fibres, the tibio-femoral contact, an external load and, optionally, the tibia's weight::

    sum_i F_i + F_c + F_ext (+ m g) = 0          (two equations, N)

``F_ext`` is given in the tibia's frame: a compressive force along the tibial long axis
(``+y_tibia``, pushing the tibia onto the femur, which keeps the joint in contact as the
clinical tests do by the weight of the shank and the examiner's grip) and an
anterior-posterior force along ``+x_tibia`` (anterior positive). With the rotation held,
the point where ``F_ext`` acts changes only the moment the hold takes (reported as
``hold_moment_nm`` about the tibial origin, with ``F_ext`` applied at the tibial
tuberosity level given by the caller), not the translational equilibrium.

Solved with ``scipy.optimize.least_squares`` (Levenberg-Marquardt) in millimetre unknowns,
by continuation from the previous equilibrium. Where Levenberg-Marquardt does not converge
it falls back on displacement control, the usual remedy of force-controlled quasi-static
solvers across a soft stretch of the load-displacement curve: a slack fibre that engages
only after millimetres of free travel leaves the force nearly flat there, so a Newton step
from a small residual jumps far past the equilibrium (off the tibial plateau, where contact
is lost). The tibia is then moved along its anterior-posterior axis in steps of
:data:`TRAVEL_STEP_MM`, each position with its compressive balance along the tibia solved
in one dimension, until the anterior-posterior residual changes sign; the bracketed
position is refined (Brent) and polished by Levenberg-Marquardt to the same tolerance.
Forces use the elastic fibre law (``alpha = 1``: zero strain rate). Not modelled: muscles,
menisci, friction, out-of-plane motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from kneesim.errors import SolverFailure
from kneesim.exercises.drawer import (
    FEMUR_STANDING_POSE,
    DrawerState,
    contact_at_outline_end,
    cross_z,
    tibia_state,
)
from kneesim.exercises.seated import (
    AXIAL_STEP_MM,
    MAX_TRAVEL_MM,
    POSTERIOR_ARC_SAMPLES,
    POSTERIOR_ARC_U,
    StaticProbe,
    TravelledTibia,
    UnbalancedAlongTibia,
)
from kneesim.geometry.curves import fit_circle
from kneesim.geometry.frames import rotation, to_global, to_local
from kneesim.model.knee import KneeModel

#: Solver unknowns are tibial translations in millimetres, so LM steps are well scaled.
LENGTH_SCALE_M = 1e-3
#: Accepted equilibrium residual [N]: ~1e-8 of the contact and fibre forces (1-1000 N).
RESIDUAL_FORCE_TOL_N = 1e-6
#: Residual evaluations allowed per equilibrium solve [-].
MAX_EVALUATIONS = 400
#: Default compressive load along the tibia [N]: 10-20 N is the range of the passive-flexion
#: protocol (a relaxed shank held by the examiner, physiological target P2); 15 N the middle.
DEFAULT_COMPRESSIVE_LOAD_N = 15.0
MM_PER_M = 1e3


@dataclass(frozen=True)
class TibialLoad:
    """External load on the tibia, in the tibia's frame.

    Attributes
    ----------
    compressive_n : along ``+y_tibia`` (towards the femur) [N], >= 0
    anterior_n : along ``+x_tibia`` [N], anterior positive
    gravity : the tibia's weight along global ``-Y`` at its centre of mass
    application_point_m : where the anterior-posterior force acts, tibial frame [m]
        (only changes the hold moment; default the tibial origin)
    """

    compressive_n: float = DEFAULT_COMPRESSIVE_LOAD_N
    anterior_n: float = 0.0
    gravity: bool = False
    application_point_m: tuple[float, float] = (0.0, 0.0)

    def global_force_n(self, tibia_theta_rad: float) -> NDArray[np.float64]:
        """The load's global components [N] for the tibia at angle ``tibia_theta_rad``."""
        return rotation(tibia_theta_rad) @ np.array([self.anterior_n, self.compressive_n])


@dataclass(frozen=True)
class LoadedTibiaState:
    """The tibia in equilibrium at one flexion and load."""

    flexion_rad: float
    load: TibialLoad
    forces: DrawerState  # every force on the tibia (global components)
    tibia_origin_in_femur_m: NDArray[np.float64]  # (2,) tibial origin, femur frame [m]
    femoral_axis_on_tibia_m: NDArray[np.float64]  # (2,) flexion axis, tibial frame [m]
    contact_point_on_tibia_m: NDArray[np.float64]  # (2,) tibial frame [m]
    residual_n: NDArray[np.float64]  # (2,) remaining net force [N]
    hold_moment_nm: float  # moment the flexion hold applies, about the tibial origin [N m]
    evaluations: int


def tibia_pose(flexion_rad: float, translation_m: ArrayLike) -> NDArray[np.float64]:
    """Anatomical-frame tibia pose for a flexion and a global origin position."""
    x, y = np.asarray(translation_m, dtype=float)
    return np.array([x, y, -flexion_rad])


def _net_force(probe: StaticProbe, pose: NDArray, load: TibialLoad) -> tuple[DrawerState, NDArray]:
    state = tibia_state(probe, FEMUR_STANDING_POSE, pose, load.gravity)
    return state, state.net_force_n + load.global_force_n(pose[2])


def _describe(probe, flexion_rad, load, pose, state, residual, nfev, message) -> str:
    return (
        f"no tibial equilibrium at {np.degrees(flexion_rad):.2f} deg flexion with "
        f"{load.anterior_n:+.1f} N anterior and {load.compressive_n:.1f} N compressive load "
        f"(last iterate X = {pose[0] * MM_PER_M:.3f} mm, Y = {pose[1] * MM_PER_M:.3f} mm; "
        f"residual {np.hypot(*residual):.3g} N after {nfev} evaluations, {message}; contact "
        f"force {np.hypot(*state.contact_force_n):.3g} N)"
    )


def flexion_axis_m(knee: KneeModel) -> NDArray[np.float64]:
    """Posterior condyle centre, global, femur standing [m].

    The circle fitted to the posterior arc of the femoral profile (the arc the tibia rolls
    on in flexion); used as the femoral reference point of tibial translations and as the
    roll axis of continuation guesses.
    """
    u = np.linspace(*POSTERIOR_ARC_U, POSTERIOR_ARC_SAMPLES)
    centre, _ = fit_circle(knee.curves["femur"].local_points(u))
    return to_global(np.asarray(FEMUR_STANDING_POSE, dtype=float), centre)


def relax_tibia_translation(
    probe: StaticProbe,
    flexion_rad: float,
    load: TibialLoad,
    guess_m: ArrayLike,
    axis_m: ArrayLike,
) -> LoadedTibiaState:
    """Equilibrium of the tibia's translations at a held flexion (module docstring).

    Parameters
    ----------
    probe : StaticProbe of the knee and its fibre strengths
    flexion_rad : knee flexion [rad], the tibia's held rotation is ``-flexion_rad``
    load : TibialLoad
    guess_m : (2,) global tibial origin to start from [m]
    axis_m : (2,) the femoral flexion axis, global [m] (:func:`flexion_axis_m`)

    Raises
    ------
    SolverFailure
        When neither Levenberg-Marquardt nor the displacement-controlled fallback brings the
        residual below :data:`RESIDUAL_FORCE_TOL_N`, or the equilibrium has an end of a bone
        outline inside the other bone (where contact is not modelled).
    """
    pose, state, net, nfev, message = _levenberg_marquardt(probe, flexion_rad, load, guess_m)
    if not _converged(net):
        travelled = _travel_to_balance(probe, flexion_rad, load, guess_m)
        if travelled is not None:
            pose, state, net, more, message = _levenberg_marquardt(
                probe, flexion_rad, load, travelled[0])
            nfev += travelled[1] + more
        else:
            message = f"{message}; no sign change of the anterior-posterior force within " \
                      f"{MAX_TRAVEL_MM:g} mm of travel"
    femur_pose = np.asarray(FEMUR_STANDING_POSE, dtype=float)
    if not _converged(net):
        raise SolverFailure(_describe(probe, flexion_rad, load, pose, state, net,
                                      nfev, message))  # fmt: skip
    if contact_at_outline_end(probe.knee, femur_pose, pose):
        raise SolverFailure(_describe(probe, flexion_rad, load, pose, state, net, nfev,
                                      "an outline end lies inside the other bone, where "
                                      "contact is not modelled"))  # fmt: skip
    return _equilibrium_state(flexion_rad, load, pose, state, net, int(nfev), axis_m)


def _converged(net: NDArray) -> bool:
    return bool(np.all(np.isfinite(net)) and np.max(np.abs(net)) <= RESIDUAL_FORCE_TOL_N)


def _levenberg_marquardt(probe, flexion_rad, load, guess_m):
    """Levenberg-Marquardt from ``guess_m``: ``(pose, state, net, evaluations, message)``."""
    base = np.asarray(guess_m, dtype=float)

    def residual(z):
        return _net_force(probe, tibia_pose(flexion_rad, base + z * LENGTH_SCALE_M), load)[1]

    sol = least_squares(residual, np.zeros(2), method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=MAX_EVALUATIONS)  # fmt: skip
    pose = tibia_pose(flexion_rad, base + sol.x * LENGTH_SCALE_M)
    state, net = _net_force(probe, pose, load)
    return pose, state, net, int(sol.nfev), sol.message


def _travel_to_balance(probe, flexion_rad, load, guess_m) -> tuple[NDArray, int] | None:
    """Displacement-controlled search (module docstring) from ``guess_m``.

    Returns the global tibial origin [m] where the anterior-posterior residual vanishes and
    the residual evaluations used, or None when it does not change sign within
    :data:`MAX_TRAVEL_MM` (or the compressive balance is not bracketed on the way).
    """
    frame = rotation(-flexion_rad)
    anterior, proximal = frame[:, 0], frame[:, 1]

    def net_n(origin_m: NDArray) -> tuple[float, float]:
        net = _net_force(probe, tibia_pose(flexion_rad, origin_m), load)[1]
        return float(net @ proximal), float(net @ anterior)

    tibia = TravelledTibia(guess_m, -flexion_rad, net_n, _towards_compressive_balance)
    try:
        # the residual pushes the tibia towards its equilibrium: travel that way
        origin = tibia.travel_to_root(1.0 if tibia.travel_residual(0.0) > 0.0 else -1.0)
    except UnbalancedAlongTibia:
        return None
    return None if origin is None else (origin, tibia.evaluations)


def _towards_compressive_balance(axial_n, axial_mm: float) -> float:
    """Axial step [mm] towards no net force along the tibia: the contact pushes the tibia
    distally the harder the closer it is to the femur, so a positive (proximal) residual
    means the balance lies further proximal."""
    return AXIAL_STEP_MM if axial_n(axial_mm) > 0.0 else -AXIAL_STEP_MM


def _equilibrium_state(flexion_rad, load, pose, state, net, nfev, axis_m) -> LoadedTibiaState:
    femur_pose = np.asarray(FEMUR_STANDING_POSE, dtype=float)
    arm = rotation(pose[2]) @ np.asarray(load.application_point_m, dtype=float)
    applied_moment = float(cross_z(arm, load.global_force_n(pose[2])))
    return LoadedTibiaState(
        flexion_rad=float(flexion_rad), load=load, forces=state,
        tibia_origin_in_femur_m=to_local(femur_pose, pose[:2]),
        femoral_axis_on_tibia_m=to_local(pose, np.asarray(axis_m, dtype=float)),
        contact_point_on_tibia_m=to_local(pose, state.contact_point_m), residual_n=net,
        hold_moment_nm=-(state.net_moment_nm + applied_moment), evaluations=nfev,
    )  # fmt: skip
