"""Seated static equilibrium with the hip and the ankle pinned (thesis section 5.4).

The femur is horizontal (thigh on the seat, anatomical +y pointing back to the hip) and the
knee is at a given flexion, so the tibia's angle is fixed too. What is solved for is the
tibia's position relative to the femur: the two equations are zero moment about the hip on
the femur and zero moment about the ankle on the tibia (the two pins take any force). The
solved pose fixes where the hip and ankle pins are for the dynamic tests that start from it,
and the ankle pin's reaction is the static ground reaction (target C1: 78.5 N).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import h5py
import numpy as np
from scipy.optimize import least_squares

from kneesim.errors import NUMERICAL_FAILURES, SolverFailure
from kneesim.exercises.base import Exercise, SingleRun
from kneesim.geometry.curves import fit_circle
from kneesim.geometry.frames import rotation, to_global
from kneesim.model.assemble import BODY_ORDER, Fixed, anatomical_to_com_pose, assemble
from kneesim.model.kernel import FIB_FORCE, evaluate
from kneesim.model.knee import KneeModel
from kneesim.output.results import write_equilibrium
from kneesim.solvers.bracket import march_to_root

FEMUR_HORIZONTAL_RAD = np.pi / 2  # femur anatomical +y along global -X (thigh on the seat)
#: Moment residual accepted as equilibrium [N m]: about 1e-8 of the femur's gravity moment
#: about the hip (~10 N m for the default knee).
EQUILIBRIUM_MOMENT_TOL_NM = 1e-7
#: Points per curve and lateral pairing window [m] of the initial gap estimate (the window is
#: about two sample spacings of the femoral curve, 87 mm / 2000 points).
GAP_SEARCH_SAMPLES = 2000
GAP_SEARCH_WINDOW_M = 1e-4
#: Unknowns of the equilibrium solve are tibial translations in this unit [m], so that the
#: Levenberg-Marquardt steps are well scaled against moments of order 1-100 N m.
TRANSLATION_UNIT_M = 1e-3
#: Part of the femoral profile fitted by a circle to find the posterior condyle centre, the
#: flexion axis of the initial guess [u]: the posterior arc of the default profile is a
#: circle of 20.6 mm radius to within 0.05 mm there (lenhart2015 posterior radius 20.4 mm).
POSTERIOR_ARC_U = (0.55, 0.90)
POSTERIOR_ARC_SAMPLES = 200
#: Initial vertical overlap used by the first guess [m] (about the static penetration).
INITIAL_PENETRATION_M = 5e-5
#: Largest flexion step of the fallback continuation [rad]: 1 deg steps converge on the
#: lenhart2015 knee over 10-90 deg, 5 deg steps did not at 70 deg.
CONTINUATION_STEP_RAD = np.radians(1.0)
#: How far a deficient knee's fibres still are from their target strength at each step of
#: the strength continuation, as a fraction of their missing strength [-]: 1 is the intact
#: knee, 0 the target. Geometric, because the tibia moves most over a tear's last percent
#: (the PCL- and ACL-torn default knee: 7 mm over the last 1 %, under 1 mm from 100 to 1 %).
STRENGTH_CONTINUATION = (0.3, 0.1, 0.03, 0.01, 0.003, 0.0)
#: Displacement-controlled fallback of the static solvers (here and in
#: ``kneesim.exercises.loaded_tibia``). Step along the tibial anterior axis [mm]: well
#: below the 1-5 mm over which a fibre of the default knee goes from slack to carrying the
#: clinical 134 N, so a sign change of the residual is not stepped over.
TRAVEL_STEP_MM = 0.25
#: Farthest the fallback moves the tibia from its guess [mm]: beyond any clinical laxity
#: (grade III posterior drawer > 10 mm, Harner and Hoher 1998; an ACL-torn Lachman 15-20 mm).
MAX_TRAVEL_MM = 40.0
#: Step of the compressive-balance search along the tibial long axis [mm]: the contact force
#: of the default knee changes by ~100 N per 0.1 mm of overlap, so the bracket stays local.
AXIAL_STEP_MM = 0.05
#: Steps of the compressive-balance search before giving up [-] (5 mm either way).
MAX_AXIAL_STEPS = 100
#: Brent tolerance of the fallback's one-dimensional solves [mm]; the polish does the rest.
BRACKET_TOL_MM = 1e-9


@dataclass(frozen=True)
class SeatedEquilibrium:
    """The solved seated pose and its reactions."""

    flexion_rad: float
    femur_pose: np.ndarray  # anatomical-frame pose (X, Y, theta)
    tibia_pose: np.ndarray
    hip_m: np.ndarray  # global hip position
    ankle_m: np.ndarray  # global ankle position
    hip_reaction_n: np.ndarray  # force of the hip pin on the femur
    ankle_reaction_n: np.ndarray  # force of the ankle pin on the tibia
    contact_force_n: np.ndarray  # tibio-femoral contact force on the femur
    fibre_forces_n: np.ndarray  # (10,)
    residual_nm: np.ndarray  # remaining moments (femur about hip, tibia about ankle)
    iterations: int


class StaticProbe:
    """Forces on the two bones held at given poses (both FIXED), for the static solvers."""

    def __init__(self, knee: KneeModel, strengths: np.ndarray):
        self.knee = knee
        self.strengths = np.asarray(strengths, dtype=float)
        self.model = assemble(knee, {b: Fixed((0.0, 0.0, 0.0)) for b in BODY_ORDER},
                              self.strengths)  # fmt: skip
        self.scratch = self.model.scratch()

    def evaluate(self, poses: dict[str, np.ndarray]):
        """Fill the scratch arrays for anatomical-frame ``poses``; return the scratch."""
        for b, body in enumerate(BODY_ORDER):
            self.model.data.fixed_pose[b] = anatomical_to_com_pose(self.knee, body, poses[body])
        evaluate(self.model.data, self.scratch, 0.0, np.zeros(0))
        return self.scratch

    def moments_about(self, poses: dict[str, np.ndarray], landmarks: dict[str, str]):
        """Moment of all applied forces on each body about its named landmark [N m]."""
        s = self.evaluate(poses)
        out = []
        for b, body in enumerate(BODY_ORDER):
            pivot = to_global(poses[body], self.knee.bodies[body].landmarks_m[landmarks[body]])
            fx, fy, m_g = s.wrench[b]
            out.append(m_g + (s.pose[b, 0] - pivot[0]) * fy - (s.pose[b, 1] - pivot[1]) * fx)
        return np.array(out)


PIVOTS = {"femur": "hip", "tibia": "ankle"}


def initial_tibia_pose(knee: KneeModel, femur_pose, flexion_rad: float) -> np.ndarray:
    """Guess: tibia rolled about the posterior condyle centre, then set onto the condyle."""
    c = posterior_condyle_centre(knee)
    offset_local = c - rotation(-flexion_rad) @ c  # tibia origin in the femur frame
    origin = to_global(femur_pose, offset_local)
    pose = np.array([origin[0], origin[1], femur_pose[2] - flexion_rad])
    # slide along the tibia's long axis until the curves just overlap
    axis = rotation(pose[2]) @ np.array([0.0, 1.0])
    u = np.linspace(0, 1, GAP_SEARCH_SAMPLES)
    femur_pts = knee.curves["femur"].global_points(femur_pose, u)
    tibia_pts = knee.curves["tibia"].global_points(pose, u)
    # signed gap along the axis: how far the tibia may move along +axis before touching
    proj_f = femur_pts @ axis
    proj_t = tibia_pts @ axis
    lateral = np.array([-axis[1], axis[0]])
    lf, lt = femur_pts @ lateral, tibia_pts @ lateral
    gap = np.inf
    for x, p in zip(lt, proj_t, strict=True):
        near = np.abs(lf - x) < GAP_SEARCH_WINDOW_M
        if near.any():
            gap = min(gap, proj_f[near].min() - p)
    if not np.isfinite(gap):
        raise SolverFailure("seated equilibrium: the tibial plateau is not under the femur")
    pose[:2] += axis * (gap + INITIAL_PENETRATION_M)
    return pose


def solve_seated_equilibrium(
    knee: KneeModel,
    strengths: np.ndarray,
    flexion_rad: float = np.pi / 2,
    guess: np.ndarray | None = None,
) -> SeatedEquilibrium:
    """Solve the pinned-pinned seated equilibrium at ``flexion_rad`` knee flexion.

    ``guess`` is a tibia pose to start from (its angle is replaced by the flexion's); by
    default :func:`initial_tibia_pose`. When that default start does not converge (the
    Levenberg-Marquardt steps can leave the region where any fibre or the contact acts, so
    the moments stop depending on the pose), the equilibrium is reached by continuation
    from 90 deg in steps of at most :data:`CONTINUATION_STEP_RAD`, each started from the
    previous one rolled about the posterior condyle centre. A deficient knee whose start
    does not converge (nothing holds its tibia until a slack fibre engages millimetres
    away) is reached from the intact knee's equilibrium by weakening its deficient fibres
    in the steps of :data:`STRENGTH_CONTINUATION`, each started from the previous one. An
    intact knee whose start does not converge (slack fibres at their softest) is searched
    under displacement control first (:func:`_travel_to_balance`).
    """
    femur_pose = np.array([0.0, 0.0, FEMUR_HORIZONTAL_RAD])
    probe = StaticProbe(knee, strengths)
    if guess is not None:
        start = np.array([guess[0], guess[1], femur_pose[2] - flexion_rad])
        return _solve_from(probe, femur_pose, flexion_rad, start)
    start = initial_tibia_pose(knee, femur_pose, flexion_rad)
    try:
        return _solve_from(probe, femur_pose, flexion_rad, start)
    except SolverFailure:
        if np.any(probe.strengths < 1.0):
            return _weakened_in_steps(knee, probe.strengths, flexion_rad)
        travelled = _travel_to_balance(probe, femur_pose, start)
        if travelled is not None:
            return _solve_from(probe, femur_pose, flexion_rad, travelled)
        if abs(flexion_rad - np.pi / 2) < CONTINUATION_STEP_RAD:
            raise
    steps = int(np.ceil(abs(flexion_rad - np.pi / 2) / CONTINUATION_STEP_RAD))
    eq = _solve_from(probe, femur_pose, np.pi / 2, initial_tibia_pose(knee, femur_pose, np.pi / 2))
    axis = to_global(femur_pose, posterior_condyle_centre(knee))
    for flexion in np.linspace(np.pi / 2, flexion_rad, steps + 1)[1:]:
        eq = _solve_from(probe, femur_pose, float(flexion),
                         roll_tibia(eq.tibia_pose, axis, float(flexion) - eq.flexion_rad))
    return eq


def _weakened_in_steps(knee: KneeModel, strengths: np.ndarray,
                       flexion_rad: float) -> SeatedEquilibrium:  # fmt: skip
    """The deficient knee's equilibrium by strength continuation from the intact knee's."""
    eq = solve_seated_equilibrium(knee, np.ones_like(strengths), flexion_rad)
    for remaining in STRENGTH_CONTINUATION:
        eq = solve_seated_equilibrium(knee, strengths + remaining * (1.0 - strengths),
                                      flexion_rad, guess=eq.tibia_pose)  # fmt: skip
    return eq


def _travel_to_balance(probe: StaticProbe, femur_pose, guess) -> np.ndarray | None:
    """A start for the seated solve found under displacement control, or None.

    The tibia is moved from ``guess`` along its own anterior axis in steps of
    :data:`TRAVEL_STEP_MM`, at each position moved along its long axis until the femur's
    moment about the hip vanishes (the contact carries the thigh), until the tibia's moment
    about the ankle changes sign: first in the direction in which that moment falls towards
    zero (its slope over one step), then the other way. Returns the bracketed tibia pose.
    """
    theta = float(guess[2])

    def pin_moments_nm(origin_m: np.ndarray) -> tuple[float, float]:
        tibia = np.array([origin_m[0], origin_m[1], theta])
        hip, ankle = probe.moments_about({"femur": femur_pose, "tibia": tibia}, PIVOTS)
        return float(hip), float(ankle)

    tibia = TravelledTibia(guess[:2], theta, pin_moments_nm, _towards_falling_moment)
    try:
        here = tibia.travel_residual(0.0)
        first = np.sign(here * (tibia.travel_residual(TRAVEL_STEP_MM) - here)) or 1.0
        for direction in (-first, first):
            tibia.axial_mm = 0.0
            origin = tibia.travel_to_root(direction)
            if origin is not None:
                return np.array([*origin, theta])
    except UnbalancedAlongTibia:
        return None
    return None


def _towards_falling_moment(hip_moment_nm: Callable[[float], float], axial_mm: float) -> float:
    """Axial step [mm] towards where the femur's moment about the hip falls to zero (its
    slope over one step; proximally, into contact, where it does not change: nothing
    touches the femur there)."""
    here = hip_moment_nm(axial_mm)
    slope = hip_moment_nm(axial_mm + AXIAL_STEP_MM) - here
    return AXIAL_STEP_MM if slope == 0.0 or (here > 0.0) != (slope > 0.0) else -AXIAL_STEP_MM


class TravelledTibia:
    """The tibia moved from a base origin along its own anterior axis [mm] (the
    displacement-controlled fallback of the static solvers), each position moved along its
    long axis to where a residual vanishes (kept in ``axial_mm``; the next search starts
    there).

    ``residuals(origin_m)`` gives, from one evaluation at the global tibial origin [m], the
    residual balanced along the long axis and the one whose sign change the travel looks
    for; ``axial_step(axial_residual, axial_mm)`` the step [mm] towards the balance.
    """

    def __init__(self, base_m, theta_rad: float,
                 residuals: Callable[[np.ndarray], tuple[float, float]],
                 axial_step: Callable[[Callable[[float], float], float], float]):  # fmt: skip
        frame = rotation(theta_rad)
        self.anterior, self.proximal = frame[:, 0], frame[:, 1]
        self.base = np.asarray(base_m, dtype=float)
        self.residuals, self.axial_step = residuals, axial_step
        self.axial_mm = 0.0
        self.evaluations = 0

    def origin_m(self, travel_mm: float, axial_mm: float | None = None) -> np.ndarray:
        axial = self.axial_mm if axial_mm is None else axial_mm
        shift = (travel_mm * self.anterior + axial * self.proximal) * TRANSLATION_UNIT_M
        return self.base + shift

    def travel_residual(self, travel_mm: float) -> float:
        """The travel's residual at ``travel_mm``, balanced along the tibia first."""

        def axial_residual(axial_mm: float) -> float:
            return self._evaluate(travel_mm, axial_mm)[0]

        step = self.axial_step(axial_residual, self.axial_mm)
        found = march_to_root(axial_residual, self.axial_mm, step, MAX_AXIAL_STEPS,
                              BRACKET_TOL_MM)  # fmt: skip
        if found is None:
            raise UnbalancedAlongTibia
        self.axial_mm = found
        return self._evaluate(travel_mm, found)[1]

    def travel_to_root(self, direction: float) -> np.ndarray | None:
        """The global tibial origin [m] where the travel's residual vanishes, travelling
        from the base in ``direction`` (+1 anterior, -1 posterior) in steps of
        :data:`TRAVEL_STEP_MM`, balanced along the tibia there; None when the residual does
        not change sign within :data:`MAX_TRAVEL_MM`."""
        travel = march_to_root(self.travel_residual, 0.0, direction * TRAVEL_STEP_MM,
                               int(MAX_TRAVEL_MM / TRAVEL_STEP_MM), BRACKET_TOL_MM)  # fmt: skip
        if travel is None:
            return None
        self.travel_residual(travel)  # Brent's last evaluation need not be its root
        return self.origin_m(travel)

    def _evaluate(self, travel_mm: float, axial_mm: float) -> tuple[float, float]:
        self.evaluations += 1
        return self.residuals(self.origin_m(travel_mm, axial_mm))


class UnbalancedAlongTibia(Exception):
    """The balance along the tibia was not bracketed on the fallback's way."""


def posterior_condyle_centre(knee: KneeModel) -> np.ndarray:
    """Centre of the circle fitted to the femoral profile's posterior arc, femur frame [m]."""
    u = np.linspace(*POSTERIOR_ARC_U, POSTERIOR_ARC_SAMPLES)
    return fit_circle(knee.curves["femur"].local_points(u))[0]


def roll_tibia(tibia_pose: np.ndarray, axis_m: np.ndarray, delta_rad: float) -> np.ndarray:
    """Tibia pose flexed further by ``delta_rad`` about the global point ``axis_m``."""
    xy = axis_m + rotation(-delta_rad) @ (np.asarray(tibia_pose[:2]) - axis_m)
    return np.array([xy[0], xy[1], tibia_pose[2] - delta_rad])


def _solve_from(probe: StaticProbe, femur_pose, flexion_rad: float, guess) -> SeatedEquilibrium:
    """Levenberg-Marquardt solve of the two pin moments from the tibia pose ``guess``."""
    knee = probe.knee
    theta_t = guess[2]
    scale = TRANSLATION_UNIT_M

    def residual(z):
        tibia = np.array([guess[0] + z[0] * scale, guess[1] + z[1] * scale, theta_t])
        return probe.moments_about({"femur": femur_pose, "tibia": tibia}, PIVOTS)

    sol = least_squares(residual, np.zeros(2), method="lm", xtol=1e-14, ftol=1e-14, gtol=1e-14)
    tibia_pose = np.array([guess[0] + sol.x[0] * scale, guess[1] + sol.x[1] * scale, theta_t])
    poses = {"femur": femur_pose, "tibia": tibia_pose}
    moments = probe.moments_about(poses, PIVOTS)
    s = probe.scratch
    if np.max(np.abs(moments)) > EQUILIBRIUM_MOMENT_TOL_NM:
        raise SolverFailure(
            f"seated equilibrium not found at {np.degrees(flexion_rad):.1f} deg: residual "
            f"moments {moments} N m after {sol.nfev} evaluations ({sol.message})"
        )
    femur_w, tibia_w = s.wrench[0], s.wrench[1]
    return SeatedEquilibrium(
        flexion_rad=flexion_rad,
        femur_pose=femur_pose,
        tibia_pose=tibia_pose,
        hip_m=to_global(femur_pose, knee.bodies["femur"].landmarks_m["hip"]),
        ankle_m=to_global(tibia_pose, knee.bodies["tibia"].landmarks_m["ankle"]),
        hip_reaction_n=-femur_w[:2].copy(),
        ankle_reaction_n=-tibia_w[:2].copy(),
        contact_force_n=s.contact[0, :2].copy(),
        fibre_forces_n=s.fibre[:, FIB_FORCE].copy(),
        residual_nm=moments,
        iterations=int(sol.nfev),
    )


def seated_start(run: SingleRun, status: str) -> SeatedEquilibrium | None:
    """Solve the seated equilibrium of a run and write the file with it (None if none).

    The equilibrium goes to the group ``equilibrium`` and its reactions to the run's summary;
    without an equilibrium the file records the failure.
    """
    flexion_rad = float(np.radians(run.scenario.knee.flexion_deg))
    try:
        eq = solve_seated_equilibrium(run.knee, run.strengths, flexion_rad)
    except NUMERICAL_FAILURES as exc:
        run.fail("equilibrium", exc)
        run.summary.equilibrium = {"status": "failed", "message": str(exc)}
        return None
    run.summary.equilibrium = {
        "status": "ok", "ankle_reaction_y_n": float(eq.ankle_reaction_n[1]),
        "hip_reaction_y_n": float(eq.hip_reaction_n[1]),
        "contact_force_n": float(np.hypot(*eq.contact_force_n)),
    }  # fmt: skip

    def fill(f: h5py.File) -> None:
        write_equilibrium(f.create_group("equilibrium"), eq)

    run.write_new(fill, status)
    return eq


class StaticEquilibrium(Exercise):
    """Seated static equilibrium (thesis 5.4): hip and ankle pinned, no time integration."""

    name = "static_equilibrium"
    title = "static equilibrium"
    summary = "seated equilibrium at knee.flexion_deg, hip and ankle pinned (thesis 5.4)"
    result_group = "equilibrium"

    def settings(self, scenario, source: str) -> float:
        """The knee flexion of the seated pose [rad]."""
        return float(np.radians(scenario.knee.flexion_deg))

    def solve(self, knee, strengths, viscoelastic, settings, options) -> SeatedEquilibrium:
        return solve_seated_equilibrium(knee, strengths, settings)

    def write(self, group: h5py.Group, result: SeatedEquilibrium, scenario) -> None:
        write_equilibrium(group, result)

    def run(self, run: SingleRun) -> None:
        seated_start(run, "ok")
