"""Quasi-static ligament drawer test from the standing position (Granados 2015, 4.6.4).

The femur is fixed in the standing (full-extension) pose, its anatomical frame on the global
frame (+X anterior, +Y proximal). The tibia is displaced along the femur's anterior-posterior
axis by ``d`` (``d > 0`` anterior drawer, resisted mainly by the ACL; ``d < 0`` posterior
drawer, resisted mainly by the PCL), 0-2 cm each way in steps as in the thesis. What is
displaced is the tibia's anatomical origin (the Table 5 knee frame origin, at the joint line)::

    X_tibia = X_standing + d

Two ways to treat the other two relative coordinates of the tibia, ``Y`` (proximal-distal)
and ``theta`` (rotation in the sagittal plane, ``theta > 0`` is hyperextension):

``mode="held"`` (default)
    ``Y`` and ``theta`` stay at the standing pose: a pure translation, the kinematic test
    the thesis reports (forces evaluated at prescribed knee positions and checked against a
    hand calculation). Always defined; the hold supplies whatever wrench is needed.
``mode="relaxed"``
    At each ``d`` the tibia's ``Y`` and (unless ``relax_rotation=False``) ``theta`` relax to
    equilibrium under ligament and contact forces (and gravity if on). The hold is then a
    pure anterior-posterior force through the tibial origin ``O`` (the drawer force), so
    the equilibrium equations are the generalized forces along the relaxed coordinates::

        F_Y = sum_i F_i,Y + F_c,Y (- m g)                                = 0
        M_O = sum_i (r_i - O) x F_i + (c - O) x F_c (+ (G - O) x m g)    = 0

    solved with ``scipy.optimize.least_squares`` (Levenberg-Marquardt) by continuation from
    the previous step's solution, in sub-steps of at most :data:`MAX_CONTINUATION_STEP_M`.

Standing pose. ``standing="reference"`` (default in held mode) is the reference pose
``(0, 0, 0)``, where the anatomical frames of femur and tibia coincide, the Table 5
insertions and the parameter set's reference strains are defined. The default outlines
already overlap there by 0.21 mm (57 N of contact at 0.6e8 N/m^2). ``standing="equilibrium"``
(always used in relaxed mode) is the relaxed pose at ``d = 0``: ``X = 0``, ``Y`` and ``theta``
in equilibrium. At ``d = 0`` the default knee still needs an anterior drawer force (about
200-270 N) because the pretensioned ACL pulls the tibia posteriorly while the PCL is slack.

Forces. Fibres follow the elastic law of Eqs. 35-37 (``alpha = 1``: quasi-static, zero strain
rate); the force of fibre ``i`` on the tibia acts at the tibial insertion ``B`` towards the
femoral insertion ``A`` (thesis Eqs. 8, 32-34)::

    F_i = F_i(L_i) (A - B) / L_i,      L_i = |A - B|
    M_lig = sum_i (B_i - G) x F_i      (moment about the tibial centre of mass G, Eq. 39)

Gravity (``gravity=True``) is the tibia's weight ``m g`` along ``-Y`` at ``G``: a hanging
shank, femur fixed, no ground reaction. It is off by default so that the test shows the
passive joint alone. Held-mode fibre and contact forces do not depend on it.

Not modelled: muscles, menisci, friction, the patella. Contact is only modelled where the
overlap is a lens closed by two outline intersections (``kneesim.forces.contact``); states
where an outline end lies inside the other bone are flagged (``contact_at_outline_end``),
and a relaxed equilibrium found only because of that is rejected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, NamedTuple

import h5py
import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator
from scipy.optimize import least_squares

from kneesim.errors import SolverFailure
from kneesim.exercises.base import Exercise, ScenarioBlock
from kneesim.exercises.seated import StaticProbe
from kneesim.geometry.curves import BoneCurve
from kneesim.geometry.frames import rotation, to_global
from kneesim.model.assemble import BODY_ORDER
from kneesim.model.kernel import (
    CON_AREA,
    CON_FX,
    CON_FY,
    CON_PX,
    CON_PY,
    CON_REGIONS,
    FIB_FORCE,
    FIB_LENGTH,
    FIB_STRAIN,
)
from kneesim.model.knee import KneeModel
from kneesim.output.drawer_results import plot_drawer, write_drawer

Mode = Literal["held", "relaxed"]
Standing = Literal["reference", "equilibrium"]

#: Femur pose of the standing test [m, m, rad]: anatomical frame on the global frame.
FEMUR_STANDING_POSE = (0.0, 0.0, 0.0)
#: Reference pose of the tibia [m, m, rad]: Table 5 frames coincide (full extension).
TIBIA_REFERENCE_POSE = (0.0, 0.0, 0.0)
#: Largest drawer displacement of the thesis test [m] (4.6.4: 0-2 cm each way).
THESIS_MAX_DISPLACEMENT_M = 0.02
#: Default step [m]: a kneesim choice (the thesis's step is not stated), 10 steps each way.
DEFAULT_STEP_M = 0.002
#: Largest displacement accepted [m]: the default tibial outline is ~40 mm long, so past
#: ~30 mm the femoral condyles are no longer over the modelled plateau.
MAX_DISPLACEMENT_M = 0.03
#: Continuation sub-step of the relaxed solve [m]; 1 mm converges in ~10 evaluations.
MAX_CONTINUATION_STEP_M = 1e-3
#: Solver unknowns are offsets in these units (mm, mrad), so their steps are well scaled.
LENGTH_SCALE_M = 1e-3
ANGLE_SCALE_RAD = 1e-3
#: Lever arm dividing the moment residual [m] (joint size), so both residuals are in N.
MOMENT_ARM_SCALE_M = 0.01
#: Accepted equilibrium residuals: ~1e-9 of the fibre forces (0.1-5 kN) and their moments.
RESIDUAL_FORCE_TOL_N = 1e-6
RESIDUAL_MOMENT_TOL_NM = 1e-8
#: Residual evaluations allowed per continuation sub-step [-].
MAX_EVALUATIONS_PER_STEP = 400
#: Samples per outline for the outline-end check [-] (spacing < 0.05 mm on the defaults).
OUTLINE_SAMPLES = 2001
#: Proximal-distal probe [m] around a failed iterate: an outline end inside a bone this close
#: explains a jump of the contact force that stops the solver.
OUTLINE_PROBE_M = 1e-4

MM_PER_M = 1e3


# ----------------------------------------------------------------------------------------------
# Settings and the scenario block
# ----------------------------------------------------------------------------------------------


def symmetric_displacements(max_m: float, step_m: float) -> tuple[float, ...]:
    """``-max, ..., -step, 0, step, ..., max`` [m]; ``max`` must be a multiple of ``step``."""
    if step_m <= 0 or max_m <= 0 or step_m > max_m:
        raise ValueError(f"need 0 < step <= max, got step {step_m} m, max {max_m} m")
    n = round(max_m / step_m)
    if abs(n * step_m - max_m) > 1e-9 * max_m:
        raise ValueError(f"max displacement {max_m} m is not a multiple of the step {step_m} m")
    return tuple(round(k * step_m, 12) for k in range(-n, n + 1))  # rounded to 1e-12 m


@dataclass(frozen=True)
class DrawerSettings:
    """What the drawer test does.

    Attributes
    ----------
    displacements_m : tuple of float
        Signed displacements of the tibial origin along the femoral AP axis [m], anterior
        positive; stored sorted and without repeats. Default: -20 to 20 mm in 2 mm steps.
    mode : "held" or "relaxed"
        Other coordinates held at the standing pose, or relaxed to equilibrium.
    gravity : bool
        Tibial weight on (hanging shank) or off (default).
    standing : "reference", "equilibrium" or None
        Standing pose (see module docstring); None means "reference" in held mode and
        "equilibrium" in relaxed mode (the only choice there).
    relax_rotation : bool
        Relaxed mode only: relax ``theta`` as well as ``Y`` (default) or hold ``theta``.
    """

    displacements_m: tuple[float, ...] = symmetric_displacements(
        THESIS_MAX_DISPLACEMENT_M, DEFAULT_STEP_M
    )
    mode: Mode = "held"
    gravity: bool = False
    standing: Standing | None = None
    relax_rotation: bool = True

    def __post_init__(self) -> None:
        d = np.unique(np.asarray(self.displacements_m, dtype=float))
        if d.size == 0:
            raise ValueError("displacements_m is empty; give at least one displacement [m]")
        if not np.all(np.isfinite(d)) or np.max(np.abs(d)) > MAX_DISPLACEMENT_M:
            raise ValueError(f"displacements must be finite and within +-{MAX_DISPLACEMENT_M} m")
        if self.mode not in ("held", "relaxed"):
            raise ValueError(f"mode must be 'held' or 'relaxed', got {self.mode!r}")
        if self.standing not in (None, "reference", "equilibrium"):
            raise ValueError(f"standing must be 'reference' or 'equilibrium', got "
                             f"{self.standing!r}")  # fmt: skip
        if self.mode == "relaxed" and self.standing == "reference":
            raise ValueError("relaxed mode starts from the equilibrium at zero displacement; "
                             "use standing='equilibrium' or leave it unset")  # fmt: skip
        object.__setattr__(self, "displacements_m", tuple(float(x) for x in d))

    @property
    def standing_pose_kind(self) -> Standing:
        """The standing pose actually used."""
        if self.standing is not None:
            return self.standing
        return "reference" if self.mode == "held" else "equilibrium"

    @property
    def relaxed_coordinates(self) -> tuple[str, ...]:
        """Tibial coordinates solved for at each displacement (and at a relaxed standing)."""
        return ("y", "theta") if self.relax_rotation else ("y",)


class DrawerBlock(BaseModel):
    """``drawer:`` block of a scenario (with ``exercise: drawer``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    displacements_mm: list[float] | None = Field(
        None,
        min_length=1,
        description="signed tibial displacements along the femoral anterior-posterior axis "
        "[mm], anterior positive; not together with max_displacement_mm/step_mm",
    )
    max_displacement_mm: float | None = Field(
        None, gt=0, le=MAX_DISPLACEMENT_M * MM_PER_M,
        description="largest displacement each way [mm]; default 20 (thesis 4.6.4: 0-2 cm)",
    )  # fmt: skip
    step_mm: float | None = Field(
        None, gt=0, le=MAX_DISPLACEMENT_M * MM_PER_M,
        description="displacement step [mm]; default 2; max_displacement_mm must be a "
        "multiple of it",
    )  # fmt: skip
    mode: Mode = Field(
        "held", description="held: tibial proximal-distal position and rotation kept at the "
        "standing pose (pure translation, the thesis's test); relaxed: they relax to "
        "equilibrium at each displacement",
    )  # fmt: skip
    gravity: bool = Field(False, description="tibial weight on (hanging shank) or off [-]")
    standing: Standing | None = Field(
        None, description="standing pose: reference (frames coincident, default for held) or "
        "equilibrium (relaxed at zero displacement, always used for relaxed)",
    )  # fmt: skip
    relax_rotation: bool = Field(
        True, description="relaxed mode: relax the tibial rotation as well as its "
        "proximal-distal position [-]",
    )  # fmt: skip

    def displacements_m(self) -> tuple[float, ...]:
        """The displacements asked for [m] (the listed ones, or the symmetric series)."""
        if self.displacements_mm is not None:
            return tuple(d / MM_PER_M for d in self.displacements_mm)
        max_mm = self.max_displacement_mm or THESIS_MAX_DISPLACEMENT_M * MM_PER_M
        step_mm = self.step_mm or DEFAULT_STEP_M * MM_PER_M
        if step_mm > max_mm or abs(round(max_mm / step_mm) * step_mm - max_mm) > 1e-9 * max_mm:
            raise ValueError(f"max_displacement_mm ({max_mm:g}) must be a whole multiple of "
                             f"step_mm ({step_mm:g})")  # fmt: skip
        return symmetric_displacements(max_mm / MM_PER_M, step_mm / MM_PER_M)

    @model_validator(mode="after")
    def _consistent(self) -> DrawerBlock:
        limit = MAX_DISPLACEMENT_M * MM_PER_M
        if self.displacements_mm is not None:
            if self.max_displacement_mm is not None or self.step_mm is not None:
                raise ValueError("give either displacements_mm or max_displacement_mm and "
                                 "step_mm, not both")  # fmt: skip
            bad = [d for d in self.displacements_mm if not abs(d) <= limit]
            if bad:
                raise ValueError(f"displacements {bad} mm are outside +-{limit:g} mm")
        self.displacements_m()  # raises if the series is not whole
        if self.mode == "relaxed" and self.standing == "reference":
            raise ValueError("relaxed mode starts from the equilibrium at zero displacement; "
                             "use standing: equilibrium or leave it out")  # fmt: skip
        return self


def drawer_settings_from_block(block: DrawerBlock) -> DrawerSettings:
    """Settings in SI from a validated scenario block (mm -> m)."""
    return DrawerSettings(
        displacements_m=block.displacements_m(), mode=block.mode, gravity=block.gravity,
        standing=block.standing, relax_rotation=block.relax_rotation,
    )  # fmt: skip


# ----------------------------------------------------------------------------------------------
# Geometry and forces at one pose
# ----------------------------------------------------------------------------------------------


def fibre_directions_on_tibia(
    knee: KneeModel, femur_pose: ArrayLike, tibia_pose: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vectors of the fibre forces on the tibia and the tibial insertions (global).

    ``U_i = (A_i - B_i) / |A_i - B_i|`` with ``A = R_femur + T_femur r_A`` and ``B = R_tibia
    + T_tibia r_B`` (Eqs. 32-33): a taut fibre pulls the tibia towards the femur.

    Returns
    -------
    unit : (n_fibres, 2) array [-]
    tibial_insertion : (n_fibres, 2) array [m]
    """
    femoral = to_global(femur_pose, np.array([f.femur_insertion_m for f in knee.fibres]))
    tibial = to_global(tibia_pose, np.array([f.tibia_insertion_m for f in knee.fibres]))
    d = femoral - tibial
    return d / np.hypot(d[:, 0], d[:, 1])[:, None], tibial


def cross_z(r: ArrayLike, f: ArrayLike) -> NDArray[np.float64]:
    """z-component ``r_x f_y - r_y f_x`` of planar cross products (last axis 2) [N m]."""
    r, f = np.asarray(r, dtype=float), np.asarray(f, dtype=float)
    return r[..., 0] * f[..., 1] - r[..., 1] * f[..., 0]


class DrawerState(NamedTuple):
    """All forces on the tibia at one pose (global components; ``n`` fibres)."""

    tibia_pose: NDArray[np.float64]  # (3,) anatomical-frame pose [m, m, rad]
    tibia_com_m: NDArray[np.float64]  # (2,)
    fibre_length_m: NDArray[np.float64]  # (n,)
    fibre_strain: NDArray[np.float64]  # (n,) [-]
    fibre_force_n: NDArray[np.float64]  # (n,) magnitude
    fibre_force_xy_n: NDArray[np.float64]  # (n, 2) on the tibia
    fibre_moment_nm: NDArray[np.float64]  # (n,) about the tibial CoM
    contact_force_n: NDArray[np.float64]  # (2,) on the tibia
    contact_area_m2: float
    contact_point_m: NDArray[np.float64]  # (2,) force-weighted centroid
    contact_regions: int
    net_force_n: NDArray[np.float64]  # (2,) all forces on the tibia (gravity if on)
    net_moment_nm: float  # about the tibial anatomical origin


def tibia_state(
    probe: StaticProbe, femur_pose: ArrayLike, tibia_pose: ArrayLike, gravity: bool
) -> DrawerState:
    """Evaluate every force on the tibia with both bones held at the given poses.

    The net wrench comes from the compiled kernel (which always includes gravity); with
    ``gravity=False`` the weight ``(0, -m g)`` at ``G`` is taken out again. Its moment is
    moved from ``G`` to the tibial origin ``O``: ``M_O = M_G + (G - O) x F``.
    """
    knee = probe.knee
    femur_pose = np.asarray(femur_pose, dtype=float)
    tibia_pose = np.asarray(tibia_pose, dtype=float)
    s = probe.evaluate({"femur": femur_pose, "tibia": tibia_pose})
    tib = BODY_ORDER.index("tibia")
    unit, insertion = fibre_directions_on_tibia(knee, femur_pose, tibia_pose)
    force = s.fibre[:, FIB_FORCE].copy()
    force_xy = force[:, None] * unit
    com = s.pose[tib, :2].copy()
    net = s.wrench[tib, :2].copy()
    if not gravity:
        net[1] += knee.bodies["tibia"].mass_kg * knee.gravity_m_per_s2
    moment_origin = s.wrench[tib, 2] + cross_z(com - tibia_pose[:2], net)
    con = s.contact[0]
    return DrawerState(
        tibia_pose=tibia_pose.copy(), tibia_com_m=com,
        fibre_length_m=s.fibre[:, FIB_LENGTH].copy(), fibre_strain=s.fibre[:, FIB_STRAIN].copy(),
        fibre_force_n=force, fibre_force_xy_n=force_xy,
        fibre_moment_nm=cross_z(insertion - com, force_xy),
        contact_force_n=-np.array([con[CON_FX], con[CON_FY]]),  # kernel: force on the femur
        contact_area_m2=float(con[CON_AREA]),
        contact_point_m=np.array([con[CON_PX], con[CON_PY]]),
        contact_regions=int(con[CON_REGIONS]),
        net_force_n=net, net_moment_nm=float(moment_origin),
    )  # fmt: skip


def _end_inside(point: NDArray, other: BoneCurve, other_pose: ArrayLike, u: NDArray) -> bool:
    """Whether ``point`` (global) lies on the material side of ``other``'s placed outline.

    The foot point is the nearest of ``len(u)`` samples; a foot at an end of the outline
    means the point is beyond the outline's extent, which is not counted as inside.
    """
    pts = other.global_points(other_pose, u)
    i = int(np.argmin(np.hypot(*(pts - point).T)))
    if i in (0, len(u) - 1):
        return False
    tangent = rotation(float(np.asarray(other_pose)[2])) @ other.local_tangents(u[i])
    left = np.array([-tangent[1], tangent[0]])
    return bool(other.material_side * np.dot(point - pts[i], left) > 0.0)


def contact_at_outline_end(
    knee: KneeModel, femur_pose: ArrayLike, tibia_pose: ArrayLike, samples: int = OUTLINE_SAMPLES
) -> bool:
    """True if an end of the femoral or tibial outline lies inside the other bone.

    There the overlap is not a lens closed by two outline intersections, which the contact
    law skips (``kneesim.forces.contact``, "Deliberately not modelled"): the contact force
    is then missing or too small, and the state is outside what the model describes.
    """
    u = np.linspace(0.0, 1.0, samples)
    poses = {"femur": np.asarray(femur_pose, float), "tibia": np.asarray(tibia_pose, float)}
    for body, other in (("femur", "tibia"), ("tibia", "femur")):
        ends = knee.curves[body].global_points(poses[body], np.array([0.0, 1.0]))
        for end in ends:
            if _end_inside(end, knee.curves[other], poses[other], u):
                return True
    return False


# ----------------------------------------------------------------------------------------------
# Relaxed equilibrium
# ----------------------------------------------------------------------------------------------


def _pose_from(z: NDArray, x_m: float, base: NDArray, relax_rotation: bool) -> NDArray:
    """Tibia pose from scaled unknowns ``z`` = offsets from ``base`` in (mm, mrad)."""
    theta = base[2] + (z[1] * ANGLE_SCALE_RAD if relax_rotation else 0.0)
    return np.array([x_m, base[1] + z[0] * LENGTH_SCALE_M, theta])


def _residual(state: DrawerState, relax_rotation: bool) -> NDArray:
    """Generalized forces along the relaxed coordinates, both in N (moment / lever arm)."""
    r = [state.net_force_n[1]]
    if relax_rotation:
        r.append(state.net_moment_nm / MOMENT_ARM_SCALE_M)
    return np.array(r)


def _mm(x_m: float) -> str:
    return f"{x_m * MM_PER_M:+.3f} mm"


def relax_tibia(
    probe: StaticProbe,
    femur_pose: ArrayLike,
    x_m: float,
    guess: ArrayLike,
    settings: DrawerSettings,
    last_equilibrium_m: float | None = None,
) -> tuple[DrawerState, int]:
    """Equilibrium of the tibia's relaxed coordinates at tibial origin ``X = x_m``.

    Levenberg-Marquardt (``least_squares(method="lm")``) from ``guess``, an anatomical-frame
    tibia pose whose ``Y`` (and ``theta`` if relaxed) start the search. ``last_equilibrium_m``
    (the displacement ``guess`` solved, if any) only goes into the failure message.

    Returns
    -------
    state : DrawerState at the equilibrium
    evaluations : int, residual evaluations used

    Raises
    ------
    SolverFailure
        If the residuals stay above :data:`RESIDUAL_FORCE_TOL_N` /
        :data:`RESIDUAL_MOMENT_TOL_NM`, or the equilibrium has an outline end inside a bone.
    """
    base = np.asarray(guess, dtype=float)
    rot = settings.relax_rotation

    def fun(z):
        return _residual(tibia_state(probe, femur_pose, _pose_from(z, x_m, base, rot),
                                     settings.gravity), rot)  # fmt: skip

    z0 = np.zeros(len(settings.relaxed_coordinates))
    sol = least_squares(fun, z0, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                        max_nfev=MAX_EVALUATIONS_PER_STEP)  # fmt: skip
    pose = _pose_from(sol.x, x_m, base, rot)
    state = tibia_state(probe, femur_pose, pose, settings.gravity)
    f_y, m_o = state.net_force_n[1], state.net_moment_nm
    converged = abs(f_y) <= RESIDUAL_FORCE_TOL_N and (not rot or abs(m_o) <= RESIDUAL_MOMENT_TOL_NM)
    at_end = contact_at_outline_end(probe.knee, femur_pose, pose)
    if converged and not at_end:
        return state, int(sol.nfev)
    if at_end:
        why = ("an end of a bone outline lies inside the other bone there, where contact is "
               "not modelled, so this is no physical equilibrium")  # fmt: skip
    else:
        why = (f"residual F_Y = {f_y:.3g} N, M_O = {m_o:.3g} N m after {sol.nfev} evaluations "
               f"({sol.message}); contact force at the last iterate "
               f"{np.hypot(*state.contact_force_n):.3g} N")  # fmt: skip
        probes = (pose + np.array([0.0, dy, 0.0]) for dy in (-OUTLINE_PROBE_M, OUTLINE_PROBE_M))
        if any(contact_at_outline_end(probe.knee, femur_pose, q) for q in probes):
            why += (f"; within {OUTLINE_PROBE_M * MM_PER_M:g} mm an outline end enters the "
                    "other bone and the contact force drops to zero there")  # fmt: skip
    hint = ", hold the rotation (relax_rotation: false)" if rot else ""
    last = "" if last_equilibrium_m is None else f"; last equilibrium at {_mm(last_equilibrium_m)}"
    raise SolverFailure(
        f"relaxed drawer: no tibial equilibrium at {_mm(x_m)} displacement (last iterate "
        f"Y = {pose[1] * MM_PER_M:.3f} mm, theta = {pose[2]:.4f} rad): {why}{last}. "
        f"Reduce the displacement range{hint} or use mode: held"
    )


def standing_pose(
    probe: StaticProbe, femur_pose: ArrayLike, settings: DrawerSettings
) -> tuple[NDArray[np.float64], int]:
    """Tibia pose at zero displacement and the evaluations it took (0 for the reference)."""
    reference = np.array(TIBIA_REFERENCE_POSE)
    if settings.standing_pose_kind == "reference":
        return reference, 0
    state, nfev = relax_tibia(probe, femur_pose, reference[0], reference, settings)
    return state.tibia_pose, nfev


def _relaxed_branch(
    probe: StaticProbe, femur_pose: NDArray, standing: NDArray, targets: list[float],
    settings: DrawerSettings,
) -> list[tuple[DrawerState, int]]:  # fmt: skip
    """Continuation from the standing pose through ``targets`` (ordered away from zero)."""
    out = []
    guess, x_prev = standing, standing[0]
    for d in targets:
        x = standing[0] + d
        n_sub = max(1, math.ceil(abs(x - x_prev) / MAX_CONTINUATION_STEP_M - 1e-9))
        nfev = 0
        for x_sub in np.linspace(x_prev, x, n_sub + 1)[1:]:
            state, n = relax_tibia(probe, femur_pose, float(x_sub), guess, settings, guess[0])
            guess, nfev = state.tibia_pose, nfev + n
        out.append((state, nfev))
        x_prev = x
    return out


# ----------------------------------------------------------------------------------------------
# The exercise
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DrawerResult:
    """Drawer test output, one row per displacement (ascending; ``n`` fibres).

    Forces are global components on the tibia [N]; moments are counter-clockwise positive
    [N m]. ``net_*`` are the resultants of all forces on the tibia (ligaments, contact, and
    gravity if on); along the relaxed coordinates they are the equilibrium residual.
    """

    settings: DrawerSettings
    fibre_names: tuple[str, ...]
    femur_pose: NDArray[np.float64]  # (3,) anatomical frame [m, m, rad]
    standing_pose: NDArray[np.float64]  # (3,) tibia at zero displacement
    standing_evaluations: int
    displacement_m: NDArray[np.float64]  # (k,) anterior positive
    tibia_pose: NDArray[np.float64]  # (k, 3) anatomical frame [m, m, rad]
    tibia_com_m: NDArray[np.float64]  # (k, 2)
    fibre_length_m: NDArray[np.float64]  # (k, n)
    fibre_strain: NDArray[np.float64]  # (k, n) [-]
    fibre_force_n: NDArray[np.float64]  # (k, n) magnitude
    fibre_force_x_n: NDArray[np.float64]  # (k, n)
    fibre_force_y_n: NDArray[np.float64]  # (k, n)
    fibre_moment_nm: NDArray[np.float64]  # (k, n) about the tibial CoM
    contact_force_n: NDArray[np.float64]  # (k, 2) on the tibia
    contact_area_m2: NDArray[np.float64]  # (k,)
    contact_point_m: NDArray[np.float64]  # (k, 2)
    contact_regions: NDArray[np.int64]  # (k,)
    contact_at_outline_end: NDArray[np.bool_]  # (k,)
    net_force_n: NDArray[np.float64]  # (k, 2)
    net_moment_nm: NDArray[np.float64]  # (k,) about the tibial anatomical origin
    evaluations: NDArray[np.int64]  # (k,) residual evaluations (0 when held)

    @property
    def ligament_moment_nm(self) -> NDArray[np.float64]:
        """Sum of the fibre moments about the tibial centre of mass (Figs. 15) [N m]."""
        return self.fibre_moment_nm.sum(axis=1)

    @property
    def ligament_force_n(self) -> NDArray[np.float64]:
        """Resultant fibre force on the tibia, ``(k, 2)`` [N]."""
        return np.stack([self.fibre_force_x_n.sum(axis=1), self.fibre_force_y_n.sum(axis=1)], 1)

    @property
    def drawer_force_n(self) -> NDArray[np.float64]:
        """Anterior-posterior force the hold applies to the tibia, ``-net_force_x`` [N]."""
        return -self.net_force_n[:, 0]

    def index_of(self, displacement_m: float) -> int:
        """Row of a displacement [m] (nearest within 1e-9 m)."""
        i = int(np.argmin(np.abs(self.displacement_m - displacement_m)))
        if abs(self.displacement_m[i] - displacement_m) > 1e-9:
            raise KeyError(f"displacement {displacement_m} m was not run")
        return i


def _stack(settings, knee, femur_pose, standing, standing_nfev, states) -> DrawerResult:
    """Assemble the per-displacement states (ascending displacement) into a result."""

    def col(name):
        return np.array([getattr(s, name) for s, _ in states])

    forces_xy = col("fibre_force_xy_n")
    return DrawerResult(
        settings=settings, fibre_names=tuple(f.name for f in knee.fibres),
        femur_pose=femur_pose, standing_pose=standing, standing_evaluations=standing_nfev,
        displacement_m=np.array(settings.displacements_m), tibia_pose=col("tibia_pose"),
        tibia_com_m=col("tibia_com_m"), fibre_length_m=col("fibre_length_m"),
        fibre_strain=col("fibre_strain"), fibre_force_n=col("fibre_force_n"),
        fibre_force_x_n=forces_xy[:, :, 0], fibre_force_y_n=forces_xy[:, :, 1],
        fibre_moment_nm=col("fibre_moment_nm"), contact_force_n=col("contact_force_n"),
        contact_area_m2=col("contact_area_m2"), contact_point_m=col("contact_point_m"),
        contact_regions=col("contact_regions").astype(np.int64),
        contact_at_outline_end=np.array([contact_at_outline_end(knee, femur_pose, s.tibia_pose)
                                         for s, _ in states]),
        net_force_n=col("net_force_n"), net_moment_nm=col("net_moment_nm"),
        evaluations=np.array([n for _, n in states], dtype=np.int64),
    )  # fmt: skip


def run_drawer(knee: KneeModel, strengths: ArrayLike, settings: DrawerSettings) -> DrawerResult:
    """Run the quasi-static drawer test (module docstring) on ``knee``.

    Parameters
    ----------
    knee : KneeModel
    strengths : (n_fibres,) array
        Strength fraction per fibre [-] (``resolve_strengths``); 0 removes a fibre.
    settings : DrawerSettings

    Raises
    ------
    SolverFailure
        Relaxed mode only, when an equilibrium is not found (the message says where).
    """
    probe = StaticProbe(knee, np.asarray(strengths, dtype=float))
    femur_pose = np.array(FEMUR_STANDING_POSE)
    standing, standing_nfev = standing_pose(probe, femur_pose, settings)
    d = settings.displacements_m
    if settings.mode == "held":
        states = [(tibia_state(probe, femur_pose, standing + np.array([x, 0.0, 0.0]),
                               settings.gravity), 0) for x in d]  # fmt: skip
    else:
        zero = tibia_state(probe, femur_pose, standing, settings.gravity)
        posterior = _relaxed_branch(
            probe, femur_pose, standing, [x for x in d if x < 0][::-1], settings
        )[::-1]
        anterior = _relaxed_branch(probe, femur_pose, standing, [x for x in d if x > 0], settings)
        states = [*posterior, *([(zero, standing_nfev)] if 0.0 in d else []), *anterior]
    return _stack(settings, knee, femur_pose, standing, standing_nfev, states)


class Drawer(Exercise):
    """The quasi-static drawer test (module docstring): femur fixed, tibia displaced."""

    name = "drawer"
    title = "drawer"
    summary = ("tibia displaced anteriorly and posteriorly against the fixed femur, "
               "quasi-static, elastic fibres (thesis 4.6.4)")  # fmt: skip
    blocks = (ScenarioBlock("drawer", DrawerBlock, "drawer test (exercise: drawer), thesis "
                            "4.6.4; displacements in mm"),)  # fmt: skip
    result_group = "drawer"

    def settings(self, scenario, source: str) -> DrawerSettings:
        return drawer_settings_from_block(scenario.drawer)

    def solve(self, knee, strengths, viscoelastic, settings: DrawerSettings,
              options) -> DrawerResult:  # fmt: skip
        return run_drawer(knee, strengths, settings)

    def write(self, group: h5py.Group, result: DrawerResult, scenario) -> None:
        write_drawer(group, result)

    def report(self, result: DrawerResult, settings: DrawerSettings) -> str:
        return f"drawer: {len(result.displacement_m)} displacements, {settings.mode} mode"

    def solver_header(self, settings: DrawerSettings, options) -> dict:
        return {"equilibrium": "least_squares lm, continuation" if settings.mode == "relaxed"
                else "none (held)"}  # fmt: skip

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        return plot_drawer(f[self.result_group], base.with_suffix(""))
