"""Put a knee and an exercise's mounts together into the compiled kernel's arrays.

An exercise says, per body, whether it is fixed, pinned (a point follows a prescribed
trajectory, the rotation is free) or free. This module turns that, the fibre strengths and
the ligament mode into a :class:`~kneesim.model.kernel.KernelData` and a named state layout.
All points move from the anatomical (Table 5) frame to each body's centre-of-mass frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from kneesim.forces.contact import prepare_contact_curve
from kneesim.geometry.curves import BoneCurve
from kneesim.geometry.frames import to_global
from kneesim.model.kernel import (
    FIXED,
    FREE,
    PINNED,
    QUAD_GEOMETRY_FIELDS,
    VISCO_FIELDS,
    KernelData,
    make_scratch,
)
from kneesim.model.knee import KneeModel

#: Bodies of the two-bone model (nervous leg, drawer, statics), in kernel order.
BODY_ORDER = ("femur", "tibia")
#: Bodies of the model with the patella (knee extension), in kernel order.
PATELLA_BODY_ORDER = ("femur", "tibia", "patella")
#: Femoral outlines the patella outline is in contact with (pairs 1, 2 after the TF pair 0):
#: the trochlea in the patella's plane; the condyle profile ``femur``, which carries the
#: patella in deep flexion, past the distal end of the trochlea profile (the notch).
PATELLOFEMORAL_CURVES = ("femur_trochlea", "femur")


@dataclass(frozen=True)
class Fixed:
    """Body held at an anatomical-frame pose ``(X, Y, theta)`` [m, m, rad]."""

    pose: tuple[float, float, float]


@dataclass(frozen=True)
class Pinned:
    """A body point (anatomical frame) follows ``P(t) = base + amplitude e(t) sin(omega t)``.

    ``e(t)`` ramps from 0 to 1 over ``ramp_s`` (C2 polynomial). The rotation is free.
    """

    local_point_m: tuple[float, float]
    base_m: tuple[float, float]
    amplitude_m: tuple[float, float] = (0.0, 0.0)
    omega_rad_per_s: float = 0.0
    ramp_s: float = 0.0


@dataclass(frozen=True)
class Free:
    """Body free in the plane, optionally held at first by a support that is withdrawn.

    The support is a wrench at the centre of mass, ``(F_x, F_y, M_G)`` [N, N, N m] in the
    global frame, scaled by ``1 - e(t)`` with ``e`` the C2 ramp over ``release_s``: the body
    starts held and is let go smoothly, so the release excites no vibration (with
    ``release_s = 0`` there is no support).
    """

    support: tuple[float, float, float] = (0.0, 0.0, 0.0)
    release_s: float = 0.0


Mount = Fixed | Pinned | Free


@dataclass(frozen=True)
class QuadricepsDrive:
    """How the quadriceps force is driven (knee extension; needs the patella).

    ``F(t, phi) = preload_n + e(t) (F_table(phi) - preload_n)``, ``e`` the C2 ramp over
    ``ramp_s``; ``phi`` knee flexion. The table is knee flexion [rad] (strictly increasing)
    against force [N]; ``None`` takes the parameter set's default table.
    """

    preload_n: float = 0.0
    ramp_s: float = 0.0
    flexion_rad: tuple[float, ...] | None = None
    force_n: tuple[float, ...] | None = None


@dataclass(frozen=True)
class StateLayout:
    """Names of the generalized coordinates; ``y = [q, dq/dt]``."""

    names: tuple[str, ...]

    @property
    def nq(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    def position(self, y: np.ndarray, name: str) -> np.ndarray:
        return y[..., self.index(name)]

    def rate(self, y: np.ndarray, name: str) -> np.ndarray:
        return y[..., self.nq + self.index(name)]


@dataclass(frozen=True)
class AssembledModel:
    """Kernel arrays plus what is needed to read and write the state by name."""

    knee: KneeModel
    mounts: dict[str, Mount]
    layout: StateLayout
    data: KernelData
    body_names: tuple[str, ...] = field(default=BODY_ORDER)
    strengths: np.ndarray = field(default_factory=lambda: np.ones(10))
    viscoelastic: bool = False

    quadriceps: QuadricepsDrive | None = None

    def scratch(self):
        return make_scratch(self.data, self.layout.nq)

    def com_local(self, body: str) -> np.ndarray:
        return self.knee.bodies[body].com_m


def anatomical_to_com_pose(knee: KneeModel, body: str, pose) -> np.ndarray:
    """CoM-frame pose of a body from its anatomical-frame pose."""
    com = to_global(pose, knee.bodies[body].com_m)
    return np.array([com[0], com[1], pose[2]])


def com_to_anatomical_pose(knee: KneeModel, body: str, com_pose) -> np.ndarray:
    """Anatomical-frame origin pose from a CoM-frame pose (inverse of the above)."""
    c, s = np.cos(com_pose[2]), np.sin(com_pose[2])
    r = knee.bodies[body].com_m
    return np.array([com_pose[0] - (c * r[0] - s * r[1]), com_pose[1] - (s * r[0] + c * r[1]),
                     com_pose[2]])  # fmt: skip


def _shifted_curve(curve: BoneCurve, offset: np.ndarray) -> BoneCurve:
    x, y = curve.x_coefficients.copy(), curve.y_coefficients.copy()
    x[0] -= offset[0]
    y[0] -= offset[1]
    return BoneCurve(curve.name, x, y, curve.material_side)


def assemble(
    knee: KneeModel,
    mounts: dict[str, Mount],
    strengths: np.ndarray | None = None,
    viscoelastic: bool = False,
    quadriceps: QuadricepsDrive | None = None,
) -> AssembledModel:
    """Build the kernel arrays for ``knee`` under ``mounts``.

    ``mounts`` has one entry per body: femur and tibia (:data:`BODY_ORDER`), or femur, tibia
    and patella (:data:`PATELLA_BODY_ORDER`). With the patella the model gains the patellar
    tendon (a fibre after the ten ligament fibres) and the patello-femoral contact pair
    (patella outline against the femoral trochlea, after the tibio-femoral pair), and
    ``quadriceps`` (if given) pulls the patellar base.
    """
    if set(mounts) == set(BODY_ORDER):
        body_names = BODY_ORDER
    elif set(mounts) == set(PATELLA_BODY_ORDER) and knee.has_patella:
        body_names = PATELLA_BODY_ORDER
    else:
        raise ValueError(f"mounts {sorted(mounts)} are not {BODY_ORDER} or {PATELLA_BODY_ORDER}"
                         " (the patella needs a parameter set with a patella)")  # fmt: skip
    names, arrays = _body_arrays(knee, mounts, body_names)
    fibres = _fibre_arrays(knee, body_names, strengths, viscoelastic)
    contacts = _contact_arrays(knee, body_names)
    quad = _quadriceps_arrays(knee, body_names, quadriceps)
    data = KernelData(
        **arrays, gravity=np.array([0.0, -knee.gravity_m_per_s2]), **fibres, **contacts, **quad
    )
    nl = len(knee.fibres)
    return AssembledModel(
        knee=knee, mounts=dict(mounts), layout=StateLayout(tuple(names)), data=data,
        body_names=body_names, strengths=fibres["fibre_strength"][:nl].copy(),
        viscoelastic=viscoelastic, quadriceps=quadriceps,
    )  # fmt: skip


def remounted(model: AssembledModel, mounts: dict[str, Mount]) -> AssembledModel:
    """``model`` under other mounts with the same coordinates (e.g. a support added).

    Only the per-body arrays are rebuilt; the fibre, contact and quadriceps arrays (the
    prepared contact curves are the costly part of :func:`assemble`) are shared.
    """
    names, arrays = _body_arrays(model.knee, mounts, model.body_names)
    if tuple(names) != model.layout.names:
        raise ValueError(f"mounts change the coordinates {model.layout.names} to {names}")
    return replace(model, mounts=dict(mounts), data=model.data._replace(**arrays))


def _body_arrays(knee: KneeModel, mounts: dict[str, Mount], body_names: tuple[str, ...]):
    """Per-body kernel arrays and the names of the generalized coordinates."""
    names: list[str] = []
    nb = len(body_names)
    kind = np.zeros(nb, dtype=np.int64)
    q_index = np.zeros(nb, dtype=np.int64)
    mass, inertia = np.zeros(nb), np.zeros(nb)
    pin_local, pin_base, pin_amp = np.zeros((nb, 2)), np.zeros((nb, 2)), np.zeros((nb, 2))
    pin_drive, fixed_pose, support = np.zeros((nb, 2)), np.zeros((nb, 3)), np.zeros((nb, 4))
    for b, body in enumerate(body_names):
        rb = knee.bodies[body]
        mass[b], inertia[b] = rb.mass_kg, rb.inertia_kg_m2
        mount = mounts[body]
        q_index[b] = len(names)
        if isinstance(mount, Fixed):
            kind[b] = FIXED
            fixed_pose[b] = anatomical_to_com_pose(knee, body, mount.pose)
        elif isinstance(mount, Pinned):
            kind[b] = PINNED
            pin_local[b] = np.asarray(mount.local_point_m) - rb.com_m
            pin_base[b] = mount.base_m
            pin_amp[b] = mount.amplitude_m
            pin_drive[b] = (mount.omega_rad_per_s, mount.ramp_s)
            names.append(f"{body}.theta")
        elif isinstance(mount, Free):
            kind[b] = FREE
            support[b] = (*mount.support, mount.release_s)
            names += [f"{body}.x", f"{body}.y", f"{body}.theta"]
        else:  # pragma: no cover - the Mount union is closed
            raise TypeError(f"unknown mount {mount!r}")
    arrays = dict(
        body_kind=kind, body_q_index=q_index, body_mass=mass, body_inertia=inertia,
        pin_local=pin_local, pin_base=pin_base, pin_amplitude=pin_amp, pin_drive=pin_drive,
        fixed_pose=fixed_pose, body_support=support,
    )  # fmt: skip
    return names, arrays


def _fibre_arrays(knee, body_names, strengths, viscoelastic):
    """Fibre arrays: the ten ligament fibres, then the patellar tendon if the patella is in."""
    femur, tibia = body_names.index("femur"), body_names.index("tibia")
    nl = len(knee.fibres)
    rows = [((femur, tibia), f.femur_insertion_m - knee.bodies["femur"].com_m,
             f.tibia_insertion_m - knee.bodies["tibia"].com_m, f.constants)
            for f in knee.fibres]  # fmt: skip
    strengths = np.ones(nl) if strengths is None else np.asarray(strengths, dtype=float)
    ve = knee.viscoelastic
    visco_row = [1.0 if viscoelastic else 0.0, *ve.coefficients, ve.rate_min_per_s,
                 ve.rate_max_per_s]  # fmt: skip
    visco_rows = [visco_row] * nl
    if "patella" in body_names:
        t = knee.patellar_tendon
        a, b = body_names.index(t.origin_body), body_names.index(t.insertion_body)
        rows.append(((a, b), t.origin_m - knee.bodies[t.origin_body].com_m,
                     t.insertion_m - knee.bodies[t.insertion_body].com_m, t.constants))
        strengths = np.append(strengths, 1.0)
        # the response of the fibre named by viscoelastic_like (all fibres share one here)
        visco_rows.append(visco_rows[knee.fibre_index(t.viscoelastic_like)])
    return dict(
        fibre_body=np.array([r[0] for r in rows], dtype=np.int64),
        fibre_insertion=np.array([[*r[1], *r[2]] for r in rows]),
        fibre_constants=np.array([[r[3].slack_length_m, r[3].k_quadratic_n_per_m2,
                                   r[3].k_linear_n_per_m, r[3].eps0] for r in rows]),
        fibre_strength=strengths,
        fibre_visco=np.array(visco_rows).reshape(len(rows), VISCO_FIELDS),
    )  # fmt: skip


def _contact_arrays(knee, body_names):
    """Contact pairs: femur-tibia (A = femur); with the patella, patella-trochlea (A = patella)."""
    pairs = [("femur", "femur", knee.tibiofemoral_contact, "tibia", "tibia")]
    if "patella" in body_names:
        # the patella meets the trochlea (its own plane's profile) and, in deep flexion, the
        # distal condyle (the only distal femoral profile), both with the PF law
        for femoral_curve in PATELLOFEMORAL_CURVES:
            pairs.append(("patella", "patella", knee.patellofemoral_contact, "femur",
                          femoral_curve))  # fmt: skip
    curves_a, curves_b = [], []
    for body_a, curve_a, _, body_b, curve_b in pairs:
        for body, curve, out in ((body_a, curve_a, curves_a), (body_b, curve_b, curves_b)):
            shifted = _shifted_curve(knee.curves[curve], knee.bodies[body].com_m)
            out.append(prepare_contact_curve(shifted, knee.coarse_points).arrays)
    return dict(
        contact_body=np.array([[body_names.index(p[0]), body_names.index(p[3])] for p in pairs],
                              dtype=np.int64),
        contact_law=np.array([[p[2].stiffness_n_per_m2, p[2].damping_s_per_m] for p in pairs]),
        contact_curves_a=tuple(curves_a), contact_curves_b=tuple(curves_b),
    )  # fmt: skip


def _quadriceps_arrays(knee, body_names, drive: QuadricepsDrive | None):
    """Quadriceps arrays (disabled when ``drive`` is None)."""
    index = np.zeros(4, dtype=np.int64)
    geometry = np.zeros(QUAD_GEOMETRY_FIELDS)
    drive_arr = np.zeros(2)
    table = np.array([[0.0, 1.0], [0.0, 0.0]])
    if drive is not None:
        if "patella" not in body_names or knee.quadriceps is None:
            raise ValueError("the quadriceps needs the patella and a quadriceps parameter set")
        q = knee.quadriceps
        index[:] = (1, body_names.index("patella"), body_names.index("femur"),
                    body_names.index("tibia"))  # fmt: skip
        femur_com, patella = knee.bodies["femur"].com_m, knee.bodies["patella"]
        geometry[:] = (*(patella.landmarks_m["base"] - patella.com_m), *(q.origin_m - femur_com),
                       *(q.wrap_centre_m - femur_com), q.wrap_radius_m)  # fmt: skip
        drive_arr[:] = (drive.preload_n, drive.ramp_s)
        if drive.flexion_rad is None:
            table = np.array([q.table_flexion_rad, q.table_force_n])
        else:
            table = np.array([drive.flexion_rad, drive.force_n], dtype=float)
    return dict(quad_index=index, quad_geometry=geometry, quad_drive=drive_arr,
                quad_table=np.ascontiguousarray(table))  # fmt: skip


def initial_state(model: AssembledModel, anatomical_poses: dict[str, np.ndarray]) -> np.ndarray:
    """State vector ``y`` at rest at the given anatomical-frame poses."""
    y = np.zeros(2 * model.layout.nq)
    for body, mount in model.mounts.items():
        pose = np.asarray(anatomical_poses[body], dtype=float)
        if isinstance(mount, Pinned):
            y[model.layout.index(f"{body}.theta")] = pose[2]
        elif isinstance(mount, Free):
            com = anatomical_to_com_pose(model.knee, body, pose)
            for k, axis in enumerate(("x", "y", "theta")):
                y[model.layout.index(f"{body}.{axis}")] = com[k]
    return y
