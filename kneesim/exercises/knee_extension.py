"""Knee extension from the seated position (Granados 2015, chapter VI).

The femur is fixed horizontally (as in the seated equilibrium of thesis 5.4); the tibia and
the patella are free in the plane. The quadriceps pulls the patellar base with a force that
follows a table of force against knee flexion; the patellar tendon transfers it to the
tibial tuberosity and the tibia extends, rolling on the femur.

Starting pose (solved first, as the thesis did, sections 6.3-6.4): the femur and the tibia
take the seated equilibrium with the hip and the ankle pinned (thesis 5.4), then the patella
pose (x, y, theta) is solved so that the net force and moment on it vanish under the table's
quadriceps force at the start flexion (default 90 deg), the patellar tendon, the
patello-femoral contact and gravity. With the shank free there is no equilibrium at 90 deg
under a pulling quadriceps, so at ``t = 0`` the ankle support has to go. The thesis let go
at once, which rings the tibia on its ligaments at 75-85 Hz (part of the ripple it filtered
away; the rest is the patella rocking once the quadriceps unwraps, which contact damping
reaches, :func:`~kneesim.model.kernel.add_contact_forces`).
Here, by default, the tibia and the patella start held by the support wrench that balances
them exactly (the negative of their net wrench at the start) and the support is withdrawn
by a C2 ramp over ``release_s`` (default 0.2 s, 16 periods of that rocking), so the run
starts from rest in equilibrium and the release excites almost nothing; ``release_s = 0``
is the thesis's sudden release. The quadriceps preload ``F_pre`` is the table value at the
start flexion; the kernel's C2 ramp over ``ramp_s`` (default 0) can blend from it to the
table as the knee moves. The run stops when the knee flexion reaches 0 (full extension, an
event located to within ``event_tol_rad``) or at ``max_duration_s``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np
from pydantic import BaseModel, ConfigDict, Field
from scipy.optimize import least_squares

from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises.base import Exercise, ScenarioBlock
from kneesim.exercises.seated import FEMUR_HORIZONTAL_RAD, solve_seated_equilibrium
from kneesim.exercises.sweeping import CaseByCaseSweep
from kneesim.forces.quadriceps import read_table_csv, validate_table
from kneesim.geometry.frames import rotation, to_global
from kneesim.model.assemble import (
    PATELLA_BODY_ORDER,
    AssembledModel,
    Fixed,
    Free,
    QuadricepsDrive,
    anatomical_to_com_pose,
    assemble,
    com_to_anatomical_pose,
    initial_state,
    remounted,
)
from kneesim.model.integrate import SolverOptions, integrate
from kneesim.model.kernel import QF_FLEXION, evaluate
from kneesim.model.knee import KneeModel
from kneesim.model.record import record_details, record_quadriceps
from kneesim.output.extension_results import plot_knee_extension, write_knee_extension
from kneesim.output.extension_sweep_results import EXTENSION_SWEEP_LAYOUT

#: Patellar flexion per unit knee flexion of the initial guess [-] (ESTIMATE: in vivo the
#: patella flexes about 0.6-0.7 degree per degree of knee flexion).
PATELLA_FLEXION_RATIO = 0.65
#: Gap the patella guess is pushed to, along the trochlea normal [m]: just into contact.
PATELLA_GUESS_PENETRATION_M = 2e-5
#: Continuation of the starting equilibrium: first flexion and step [rad].
CONTINUATION_START_RAD = np.deg2rad(10.0)
CONTINUATION_STEP_RAD = np.deg2rad(5.0)
#: Halvings of a continuation step whose patella solve does not converge [-] (a step down to
#: 1/64 of 5 deg and of the change of tibia pose).
CONTINUATION_MAX_HALVINGS = 6
#: Outline samples used to find the guess's gap [-] (spacing < 0.2 mm).
GUESS_SAMPLES = 400
#: Largest knee flexion of a run [rad]: beyond the knee's range of motion (about 157 deg
#: at most in deep squatting, Hemmerich et al. 2006, J Orthop Res 24:770) the tibia has
#: left the femur, and the run stops as failed instead of integrating a dislocation.
KNEE_FLEXION_MAX_RAD = np.deg2rad(160.0)
#: Iteration limit of the full-extension event search [-].
EVENT_MAX_ITERATIONS = 60
#: Samples per call of the compiled integrator [-]: between calls the run looks for full
#: extension and for a folded knee (a bookkeeping choice; results do not depend on it).
SAMPLES_PER_CALL = 50
#: Time short of ``max_duration_s`` counted as its end [s] (round-off of summed intervals).
END_TIME_TOLERANCE_S = 1e-12
#: Residual accepted as equilibrium: force [N] and moment [N m] per body.
EQUILIBRIUM_FORCE_TOL_N = 1e-6
#: Moment-to-force scale in the residual [m] (the size of the joint).
MOMENT_SCALE_M = 0.05
#: Default withdrawal time of the starting support [s]: 16 periods of the 75-85 Hz tibial
#: rocking a sudden release excites (measured, docs/model.md "Gentle start"), so the C2 ramp's
#: spectrum there is negligible, and about a sixth of the ~1.2 s default extension. The
#: PCL-deficient default knee needs it that long: its tibia hangs at 90 deg on the patellar
#: tendon alone, and withdrawn over 0.05-0.1 s the support leaves the elastic knee bouncing
#: off the femur until it dislocates (0.2 s extends it, docs/model.md "Gentle start").
DEFAULT_RELEASE_S = 0.2


@dataclass(frozen=True)
class KneeExtensionSettings:
    """How the extension is driven, sampled and stopped."""

    start_flexion_rad: float = np.pi / 2
    ramp_s: float = 0.0
    release_s: float = DEFAULT_RELEASE_S
    sample_interval_s: float = 2e-3
    max_duration_s: float = 3.0
    event_tol_rad: float = 1e-6
    table_flexion_rad: tuple[float, ...] | None = None
    table_force_n: tuple[float, ...] | None = None


@dataclass(frozen=True)
class ExtensionEquilibrium:
    """The starting pose (anatomical frames) and the quadriceps preload holding it."""

    flexion_rad: float
    femur_pose: np.ndarray
    tibia_pose: np.ndarray
    patella_pose: np.ndarray
    preload_n: float
    residual: np.ndarray
    evaluations: int


@dataclass
class KneeExtensionResult:
    """Trajectory and detail arrays of one extension run."""

    settings: KneeExtensionSettings
    model: AssembledModel
    equilibrium: ExtensionEquilibrium
    time_s: np.ndarray
    states: np.ndarray
    pose: np.ndarray
    fibre: np.ndarray
    contact: np.ndarray
    quad: np.ndarray
    flexion_rad: np.ndarray
    patella_flexion_rad: np.ndarray
    reached_full_extension: bool
    status: str
    message: str
    stats: dict[str, float] = field(default_factory=dict)


def _drive(knee: KneeModel, settings: KneeExtensionSettings, preload_n: float, ramp_s: float):
    return QuadricepsDrive(preload_n=preload_n, ramp_s=ramp_s,
                           flexion_rad=settings.table_flexion_rad,
                           force_n=settings.table_force_n)  # fmt: skip


def initial_patella_pose(knee: KneeModel, femur_pose, flexion_rad: float) -> np.ndarray:
    """Guess: the patella rolled about the trochlear wrap circle by 0.65 x knee flexion."""
    centre = knee.quadriceps.wrap_centre_m
    angle = PATELLA_FLEXION_RATIO * flexion_rad
    origin_local = centre - rotation(-angle) @ centre
    # push the patella along the line to the circle centre until the outlines overlap
    u = np.linspace(0.0, 1.0, GUESS_SAMPLES)
    patella_local = (rotation(-angle) @ knee.curves["patella"].local_points(u).T).T + origin_local
    trochlea = knee.curves[knee.parameters.quadriceps.wrap_curve].local_points(u)
    gaps = np.linalg.norm(patella_local[:, None, :] - trochlea[None, :, :], axis=2)
    i, _ = np.unravel_index(np.argmin(gaps), gaps.shape)
    towards = centre - patella_local[i]
    origin_local = origin_local + towards / np.linalg.norm(towards) * (
        gaps.min() + PATELLA_GUESS_PENETRATION_M)
    origin = to_global(femur_pose, origin_local)
    return np.array([origin[0], origin[1], femur_pose[2] - angle])


def solve_extension_equilibrium(
    knee: KneeModel, strengths: np.ndarray, settings: KneeExtensionSettings
) -> ExtensionEquilibrium:
    """Starting pose at the start flexion, as the thesis found it (section 6.4).

    The femur and the tibia take the seated equilibrium with the hip and the ankle pinned
    (:func:`~kneesim.exercises.seated.solve_seated_equilibrium`, thesis 5.4); the patella
    pose (x, y, theta) is then solved so that the net force and moment on it vanish under
    the quadriceps force of the table at the start flexion, the patellar tendon, the
    patello-femoral contact and gravity.
    At ``t = 0`` the ankle support starts to be withdrawn (:func:`knee_extension_model`).

    Continuation in flexion: the first patella solve is at :data:`CONTINUATION_START_RAD`,
    where it rests on the trochlea near its reference pose; each further step of
    :data:`CONTINUATION_STEP_RAD` starts from the previous solution rolled about the
    trochlear circle by the increment, so the patella stays on the femoral outlines.
    """
    target = settings.start_flexion_rad
    drive = _drive(knee, settings, 0.0, 0.0)
    probe = assemble(knee, {b: Fixed((0.0, 0.0, 0.0)) for b in PATELLA_BODY_ORDER}, strengths,
                     quadriceps=drive)  # fmt: skip
    scratch = probe.scratch()
    steps = max(int(np.ceil(abs(target - CONTINUATION_START_RAD) / CONTINUATION_STEP_RAD)), 1)
    flexions = np.linspace(min(CONTINUATION_START_RAD, target), target, steps + 1)
    femur_pose = np.array([0.0, 0.0, FEMUR_HORIZONTAL_RAD])
    patella = initial_patella_pose(knee, femur_pose, flexions[0])
    centre = to_global(femur_pose, knee.quadriceps.wrap_centre_m)
    # The path of bone poses the patella follows: the intact knee's seated pose at the first
    # flexion (where the guess converges), then this knee's at every step. The ligaments do
    # not act on the patella, so its equilibrium depends on these poses only.
    intact = solve_seated_equilibrium(knee, np.ones_like(strengths), float(flexions[0]))
    path = [(intact.femur_pose, intact.tibia_pose)]
    for flexion in flexions:
        seated = solve_seated_equilibrium(knee, strengths, float(flexion))
        path.append((seated.femur_pose, seated.tibia_pose))
    total = 0
    for (femur_a, tibia_a), (femur_b, tibia_b) in zip(path[:-1], path[1:], strict=True):
        patella, res, nfev = _follow_poses(knee, probe, scratch, centre, patella,
                                           (femur_a, tibia_a), (femur_b, tibia_b))  # fmt: skip
        total += nfev
    if np.max(np.abs(res)) > EQUILIBRIUM_FORCE_TOL_N:
        raise SolverFailure(
            f"knee-extension equilibrium not found at {np.rad2deg(target):.1f} deg: "
            f"patella residual {np.max(np.abs(res)):.3g} N"
        )
    table = probe.data.quad_table
    preload = float(np.interp(target, table[0], table[1]))
    return ExtensionEquilibrium(target, seated.femur_pose, seated.tibia_pose, patella, preload,
                                res, total)  # fmt: skip


def _follow_poses(knee, probe, scratch, centre, patella, start, end, depth=0):
    """The patella's equilibrium carried from the bone poses ``start`` to ``end`` (each a
    ``(femur_pose, tibia_pose)`` pair), the guess rolled about the trochlear circle by the
    change of knee flexion; a step whose solve does not converge is halved, up to
    :data:`CONTINUATION_MAX_HALVINGS` times."""
    flexion = [f[2] - t[2] for f, t in (start, end)]
    guess = _rolled(patella, centre, flexion[1] - flexion[0])
    solved, res, nfev = _solve_patella(knee, probe, scratch, end[0], end[1], guess)
    if np.max(np.abs(res)) <= EQUILIBRIUM_FORCE_TOL_N or depth >= CONTINUATION_MAX_HALVINGS:
        return solved, res, nfev
    middle = tuple(0.5 * (a + b) for a, b in zip(start, end, strict=True))
    patella, _, n1 = _follow_poses(knee, probe, scratch, centre, patella, start, middle,
                                   depth + 1)  # fmt: skip
    patella, res, n2 = _follow_poses(knee, probe, scratch, centre, patella, middle, end,
                                     depth + 1)  # fmt: skip
    return patella, res, nfev + n1 + n2


def _rolled(pose, centre, angle):
    """Pose rotated by ``-angle`` about the global point ``centre`` (flexion direction)."""
    r = rotation(-angle)
    xy = centre + r @ (pose[:2] - centre)
    return np.array([xy[0], xy[1], pose[2] - angle])


def _solve_patella(knee, probe, scratch, femur_pose, tibia_pose, patella0):
    """Levenberg-Marquardt solve of the patella's three equilibrium equations."""
    mm = 1e-3  # unknowns in mm and mrad
    probe.data.fixed_pose[0] = anatomical_to_com_pose(knee, "femur", femur_pose)
    probe.data.fixed_pose[1] = anatomical_to_com_pose(knee, "tibia", tibia_pose)

    def residual(z):
        patella = patella0 + z * mm
        probe.data.fixed_pose[2] = anatomical_to_com_pose(knee, "patella", patella)
        evaluate(probe.data, scratch, 0.0, np.zeros(0))
        w = scratch.wrench[2].copy()
        w[2] /= MOMENT_SCALE_M
        return w

    sol = least_squares(residual, np.zeros(3), method="lm", xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=2000)  # fmt: skip
    return patella0 + sol.x * mm, residual(sol.x), int(sol.nfev)


def knee_extension_model(
    knee: KneeModel, strengths: np.ndarray, viscoelastic: bool,
    equilibrium: ExtensionEquilibrium, settings: KneeExtensionSettings,
) -> AssembledModel:  # fmt: skip
    """Femur fixed at its seated pose; tibia and patella free, held by the starting support.

    The support of each free body is the negative of its net wrench in the starting pose, so
    all accelerations vanish at ``t = 0``; it is withdrawn over ``settings.release_s``.
    """
    drive = _drive(knee, settings, equilibrium.preload_n, settings.ramp_s)
    fixed = Fixed(tuple(equilibrium.femur_pose))
    unheld = assemble(knee, {"femur": fixed, "tibia": Free(), "patella": Free()}, strengths,
                      viscoelastic, quadriceps=drive)  # fmt: skip
    if settings.release_s <= 0.0:
        return unheld
    scratch = unheld.scratch()
    evaluate(unheld.data, scratch, 0.0, _start_state(unheld, equilibrium))
    held = {body: Free(tuple(-scratch.wrench[unheld.body_names.index(body)]),
                       settings.release_s) for body in ("tibia", "patella")}  # fmt: skip
    return remounted(unheld, {"femur": fixed, **held})


def _start_state(model: AssembledModel, equilibrium: ExtensionEquilibrium) -> np.ndarray:
    return initial_state(model, {"femur": equilibrium.femur_pose, "tibia": equilibrium.tibia_pose,
                                 "patella": equilibrium.patella_pose})  # fmt: skip


def _flexion(model: AssembledModel, y: np.ndarray) -> np.ndarray:
    """Knee flexion ``theta_femur - theta_tibia`` [rad] of states ``y`` (..., 2 nq)."""
    femur_theta = model.data.fixed_pose[0, 2]
    return femur_theta - model.layout.position(y, "tibia.theta")


def run_knee_extension(
    model: AssembledModel,
    equilibrium: ExtensionEquilibrium,
    settings: KneeExtensionSettings,
    options: SolverOptions,
) -> KneeExtensionResult:
    """Integrate from the equilibrium until full extension (flexion 0) or the time limit."""
    start = time.perf_counter()
    y = _start_state(model, equilibrium)
    scratch = model.scratch()
    dt = settings.sample_interval_s
    times, states = [np.zeros(1)], [y[None, :]]
    stats = {"n_rhs": 0, "n_accepted": 0, "n_rejected": 0}
    status, message, reached, t = "ok", "", False, 0.0
    while t < settings.max_duration_s - END_TIME_TOLERANCE_S and not reached:
        t_eval = np.minimum(t + dt * np.arange(1, SAMPLES_PER_CALL + 1), settings.max_duration_s)
        t_eval = np.unique(t_eval)
        seg = integrate(model.data, scratch, t, y, t_eval, options)
        for key in stats:
            stats[key] += getattr(seg, key)
        samples = seg.samples[: seg.n_filled]
        flex = _flexion(model, samples)
        beyond = np.nonzero(flex > KNEE_FLEXION_MAX_RAD)[0]
        if beyond.size:  # the knee folds past anatomy: the tibia has left the femur
            k = int(beyond[0]) + 1
            times.append(t_eval[:k])
            states.append(samples[:k])
            t, y = float(t_eval[k - 1]), samples[k - 1]
            status, message = "failed", _folded_message(t)
            break
        hit = np.nonzero(flex <= 0.0)[0]
        if hit.size:
            k = int(hit[0])
            t_prev = t if k == 0 else t_eval[k - 1]
            y_prev = y if k == 0 else samples[k - 1]
            t_evt, y_evt = _locate_event(model, scratch, t_prev, y_prev, t_eval[k], options,
                                         settings.event_tol_rad, stats)  # fmt: skip
            times.append(np.append(t_eval[:k], t_evt))
            states.append(np.vstack([samples[:k], y_evt[None, :]]))
            t, y, reached = t_evt, y_evt, True
            break
        times.append(t_eval[: seg.n_filled])
        states.append(samples)
        t, y = seg.t_reached, seg.y_reached
        if not seg.ok:
            status, message = "failed", f"integrator stopped at t = {t:.6g} s: {seg.message}"
            break
    if status == "ok" and not reached:
        message = f"full extension not reached within {settings.max_duration_s} s"
    result = _extension_result(model, equilibrium, settings, np.concatenate(times),
                               np.concatenate(states), reached, status, message,
                               stats)  # fmt: skip
    stats["wall_time_s"] = time.perf_counter() - start  # the result holds this dict
    return result


def _folded_message(t: float) -> str:
    """Why a run whose knee flexed past :data:`KNEE_FLEXION_MAX_RAD` at ``t`` [s] failed."""
    return (f"the knee flexed past {np.rad2deg(KNEE_FLEXION_MAX_RAD):g} deg at t = {t:.4g} s "
            "instead of extending: the quadriceps cannot extend this knee from the start "
            "pose and the tibia leaves the femur")  # fmt: skip


def _extension_result(model, equilibrium, settings, time_s, states, reached, status, message,
                      stats) -> KneeExtensionResult:  # fmt: skip
    """The run's histories, recorded from its states, as a :class:`KneeExtensionResult`."""
    scratch = model.scratch()
    pose, _, fibre, contact, _, _ = record_details(model.data, scratch, time_s, states)
    quad = record_quadriceps(model.data, scratch, time_s, states)
    patella = model.body_names.index("patella")
    patella_flexion = model.data.fixed_pose[0, 2] - pose[:, patella, 2]
    return KneeExtensionResult(
        settings=settings, model=model, equilibrium=equilibrium, time_s=time_s,
        states=states, pose=pose, fibre=fibre, contact=contact, quad=quad,
        flexion_rad=quad[:, QF_FLEXION], patella_flexion_rad=patella_flexion,
        reached_full_extension=reached, status=status, message=message, stats=stats,
    )  # fmt: skip


def _locate_event(model, scratch, t0, y0, t1, options, tol, stats):
    """Time where the flexion crosses 0 in ``(t0, t1]`` (Illinois regula falsi).

    Each trial re-integrates from ``(t0, y0)``; stops when ``|flexion| < tol`` [rad].
    """
    lo_t, lo_f = t0, float(_flexion(model, y0))
    hi_t, hi_f, hi_y = t1, None, None
    for _ in range(EVENT_MAX_ITERATIONS):
        trial = hi_t if hi_f is None else (lo_t * hi_f - hi_t * lo_f) / (hi_f - lo_f)
        seg = integrate(model.data, scratch, t0, y0, np.array([trial]), options)
        for key in ("n_rhs", "n_accepted", "n_rejected"):
            stats[key] += getattr(seg, key)
        y_trial = seg.samples[0].copy()
        f = float(_flexion(model, y_trial))
        if abs(f) < tol:
            return trial, y_trial
        if f <= 0.0:
            if hi_f is not None and hi_f < 0 and f < 0:
                lo_f *= 0.5  # Illinois: halve the stale end's value
            hi_t, hi_f, hi_y = trial, f, y_trial
        else:
            if hi_f is not None:
                hi_f *= 0.5
            lo_t, lo_f = trial, f
    return hi_t, hi_y


def anatomical_poses(result: KneeExtensionResult) -> dict[str, np.ndarray]:
    """Anatomical-frame poses of every body along the run, ``(n, 3)`` each."""
    knee = result.model.knee
    return {body: np.array([com_to_anatomical_pose(knee, body, p)
                            for p in result.pose[:, b]])
            for b, body in enumerate(result.model.body_names)}  # fmt: skip


class KneeExtensionBlock(BaseModel):
    """``knee_extension:`` block of a scenario (with ``exercise: knee_extension``)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    start_flexion_deg: float = Field(90.0, ge=30.0, le=120.0,
                                     description="starting knee flexion [deg]")  # fmt: skip
    max_duration_s: float = Field(3.0, gt=0.0, le=60.0, description="time limit [s]")
    sample_interval_s: float = Field(2e-3, gt=0.0, le=0.1, description="output interval [s]")
    quadriceps_table: list[tuple[float, float]] | None = Field(
        None, description="inline quadriceps table, rows [flexion_deg, force_n] (deg, N)"
    )
    quadriceps_csv: str | None = Field(
        None, description="CSV with header flexion_deg,force_n, relative to the scenario"
    )
    release_s: float = Field(DEFAULT_RELEASE_S, ge=0.0, le=1.0,
                             description="withdrawal time of the starting support [s]; "
                                         "0 = sudden release, as the thesis")  # fmt: skip
    smoothing: bool = Field(False, description="also store robust-LOESS smoothed outputs")
    smoothing_span: float = Field(0.3, gt=0.0, le=1.0, description="LOESS span [-] (rloess)")


def extension_settings_from_block(block: KneeExtensionBlock,
                                  scenario_path) -> KneeExtensionSettings:
    """Settings with the quadriceps table read and validated (file and key in errors)."""
    source = str(scenario_path)
    if block.quadriceps_table is not None and block.quadriceps_csv is not None:
        raise KneesimUserError("give quadriceps_table or quadriceps_csv, not both",
                               source=source, key="knee_extension")  # fmt: skip
    angles = forces = None
    if block.quadriceps_table is not None:
        rows = np.asarray(block.quadriceps_table, dtype=float)
        angles, forces = validate_table(rows[:, 0], rows[:, 1], source,
                                        "knee_extension.quadriceps_table")  # fmt: skip
    elif block.quadriceps_csv is not None:
        path = Path(block.quadriceps_csv)
        path = path if path.is_absolute() else Path(scenario_path).parent / path
        angles, forces = read_table_csv(path, source, "knee_extension.quadriceps_csv")
    return KneeExtensionSettings(
        start_flexion_rad=float(np.deg2rad(block.start_flexion_deg)),
        sample_interval_s=block.sample_interval_s, max_duration_s=block.max_duration_s,
        release_s=block.release_s, table_flexion_rad=None if angles is None else tuple(angles),
        table_force_n=None if forces is None else tuple(forces),
    )  # fmt: skip


class KneeExtension(Exercise):
    """Knee extension from the seated pose to full extension (thesis chapter VI)."""

    name = "knee_extension"
    title = "knee extension"
    summary = ("femur fixed, tibia and patella free, the quadriceps extends the knee "
               "(thesis chapter VI)")  # fmt: skip
    blocks = (ScenarioBlock("knee_extension", KneeExtensionBlock, "knee extension (exercise: "
                            "knee_extension), thesis chapter VI"),)  # fmt: skip
    result_group = "knee_extension"
    needs_patella = True
    sweep = CaseByCaseSweep(EXTENSION_SWEEP_LAYOUT)

    def settings(self, scenario, source: str) -> KneeExtensionSettings:
        return extension_settings_from_block(scenario.knee_extension, source)

    def solve(self, knee, strengths, viscoelastic, settings: KneeExtensionSettings,
              options: SolverOptions) -> KneeExtensionResult:  # fmt: skip
        eq = solve_extension_equilibrium(knee, strengths, settings)
        model = knee_extension_model(knee, strengths, viscoelastic, eq, settings)
        return run_knee_extension(model, eq, settings, options)

    def write(self, group: h5py.Group, result: KneeExtensionResult, scenario) -> None:
        block = scenario.knee_extension if scenario is not None else None
        span = block.smoothing_span if block is not None and block.smoothing else None
        write_knee_extension(group, result, span)

    def status(self, result: KneeExtensionResult) -> str:
        return result.status

    def summary_row(self, result: KneeExtensionResult) -> dict:
        return {"case": "knee_extension", "status": result.status, "message": result.message,
                "reached_full_extension": result.reached_full_extension,
                "t_reached_s": float(result.time_s[-1]),
                "wall_time_s": result.stats["wall_time_s"]}  # fmt: skip

    def report(self, result: KneeExtensionResult, settings) -> str:
        row = self.summary_row(result)
        where = "full extension" if result.reached_full_extension else "stopped"
        return (f"knee extension: {result.status}, {where} at t = {row['t_reached_s']:.4g} s "
                f"({row['wall_time_s']:.2f} s wall)"
                + (f" - {result.message}" if result.message else ""))  # fmt: skip

    def plot(self, f: h5py.File, base: Path) -> list[Path]:
        return plot_knee_extension(f[self.result_group], base.with_suffix(""))
