"""Compiled equations of motion: one core for every exercise.

Each body is either FIXED (pose given), PINNED (a body point follows a prescribed
trajectory ``P(t)``; the rotation ``theta`` is free) or FREE (``X, Y, theta`` free). The
generalized coordinates ``q`` are the free coordinates of all bodies; the state is
``y = [q, dq/dt]``. Because no joint links two bodies (they interact only through
ligaments and contact), the mass matrix is block-diagonal per body and the thesis's DAE
(Eq. 52) becomes an explicit ODE:

* FREE:   ``m Xdd = F_x``, ``m Ydd = F_y``, ``I_G thetadd = M_G``  (Newton-Euler)
* PINNED: ``(I_G + m |rho|^2) thetadd = M_P - m (rho x Pdd)``, with ``rho = G - P`` and
  ``M_P`` the moment of all applied forces about the pin point (Euler's equation about an
  accelerating point). The pin reaction is ``R = m Gdd - F``.

Applied forces: gravity at each centre of mass; a support wrench withdrawn smoothly from
a free body (the gentle start of the knee extension); ligament and tendon fibres between any two
bodies (thesis Eqs. 32-39, 41; the patellar tendon of 4.5.9 is one more fibre); deformable
contact between any pairs of body outlines (section 4.8: tibio-femoral, and patello-femoral
when the patella is a body). Which bodies, fibres and pairs exist is data (KernelData).
Body frames here are centre-of-mass frames (the assembler shifts all local points), so a
pose is ``(X_G, Y_G, theta)``.

Everything below is allocation-free apart from the returned derivative, deterministic and
smooth up to the physics (the fibre law is C1; the excitation ramp is C2).
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
from numba.core import types

from kneesim.forces.contact import (
    FIELD_AREA,
    FIELD_CENTROID_X,
    FIELD_CENTROID_Y,
    FIELD_CHORD_END_X,
    FIELD_CHORD_END_Y,
    FIELD_CHORD_START_X,
    FIELD_CHORD_START_Y,
    FIELD_NORMAL_X,
    FIELD_NORMAL_Y,
    MAX_REGIONS,
    REGION_FIELDS,
    overlap_regions_into,
    overlap_work,
)  # fmt: skip
from kneesim.forces.contact_law import region_force
from kneesim.forces.ligament import elastic_fibre_force
from kneesim.forces.quadriceps import table_force, wrapped_direction
from kneesim.forces.viscoelastic import viscoelastic_factor
from kneesim.model.state import (
    EVALUATE_ARGUMENTS,
    KernelState,
    borrowed_members,
    call_compiled,
    kernel_state,
)

FIXED, PINNED, FREE = 0, 1, 2

#: Columns of ``KernelData.contact_law``: stiffness k [N/m^2] and damping beta [s/m].
CONTACT_STIFFNESS, CONTACT_DAMPING = 0, 1

# Columns of the per-fibre detail array.
FIB_LENGTH, FIB_STRAIN, FIB_STRAIN_RATE, FIB_ELASTIC, FIB_ALPHA, FIB_FORCE, FIB_CLIPPED = range(7)
FIBRE_FIELDS = 7
# Columns of the per-contact detail array: force on body A (x, y), total area, point (x, y)
# (force-weighted centroid), number of regions, penetration rate at the point, damping
# couple on body A [N m].
CON_FX, CON_FY, CON_AREA, CON_PX, CON_PY, CON_REGIONS, CON_RATE, CON_COUPLE = range(8)
CONTACT_FIELDS = 8
# Columns of the viscoelastic table: enabled flag, C0..C3, rate_min, rate_max.
VISCO_FIELDS = 7
# Quadriceps: body indices (enabled flag, patella, femur, tibia); geometry (base x, y in the
# patella CoM frame; origin x, y and wrap-circle centre x, y in the femur CoM frame [m];
# radius [m]); drive (preload [N], ramp duration [s]).
QI_ENABLED, QI_PATELLA, QI_FEMUR, QI_TIBIA = range(4)
QG_BASE_X, QG_BASE_Y, QG_ORIGIN_X, QG_ORIGIN_Y, QG_CENTRE_X, QG_CENTRE_Y, QG_RADIUS = range(7)
QUAD_GEOMETRY_FIELDS = 7
QD_PRELOAD, QD_RAMP = range(2)
# Detail of the quadriceps: force magnitude [N], force on the patella (x, y) [N], wrapped
# flag, wrap point (x, y) [m] (the origin when not wrapped), knee flexion [rad].
QF_FORCE, QF_FX, QF_FY, QF_WRAPPED, QF_WRAP_X, QF_WRAP_Y, QF_FLEXION = range(7)
QUAD_FIELDS = 7


class KernelData(NamedTuple):
    """Arrays the compiled right-hand side reads; built by :mod:`kneesim.model.assemble`."""

    body_kind: np.ndarray  # (nb,) int64, FIXED/PINNED/FREE
    body_q_index: np.ndarray  # (nb,) int64, first generalized coordinate of the body
    body_mass: np.ndarray  # (nb,) kg
    body_inertia: np.ndarray  # (nb,) kg m^2 about the CoM
    pin_local: np.ndarray  # (nb, 2) m, pin point in the CoM frame
    pin_base: np.ndarray  # (nb, 2) m, global pin position at zero excitation
    pin_amplitude: np.ndarray  # (nb, 2) m, excitation amplitude vector of the pin point
    pin_drive: np.ndarray  # (nb, 2): angular frequency [rad/s], ramp duration [s]
    fixed_pose: np.ndarray  # (nb, 3) CoM pose of FIXED bodies [m, m, rad]
    # (nb, 4): support wrench at the CoM (F_x, F_y [N], M_G [N m]) withdrawn over the last
    # column's duration [s] by 1 - e(t) (C2 ramp); duration 0 means no support.
    body_support: np.ndarray
    gravity: np.ndarray  # (2,) m/s^2
    fibre_body: np.ndarray  # (nl, 2) int64: body of insertion A, body of insertion B
    fibre_insertion: np.ndarray  # (nl, 4) m: A (x, y) and B (x, y) in CoM frames
    fibre_constants: np.ndarray  # (nl, 4): L0 [m], k_q [N/m^2], k_l [N/m], eps0 [-]
    fibre_strength: np.ndarray  # (nl,) strength fraction [-]
    fibre_visco: np.ndarray  # (nl, VISCO_FIELDS)
    contact_body: np.ndarray  # (nc, 2) int64: body A, body B
    contact_law: np.ndarray  # (nc, 2): k [N/m^2], beta [s/m]
    # One entry per contact pair (nc of them): the record of curve A (in A's CoM frame) and
    # of curve B (in B's CoM frame), forces.contact.CurveArrays. All entries have the same
    # numba type, so the kernel indexes the tuples with the pair number.
    contact_curves_a: tuple
    contact_curves_b: tuple
    quad_index: np.ndarray  # (4,) int64, QI_* (enabled = 0: no quadriceps)
    quad_geometry: np.ndarray  # (QUAD_GEOMETRY_FIELDS,) QG_*
    quad_drive: np.ndarray  # (2,) QD_*
    quad_table: np.ndarray  # (2, n): knee flexion [rad] (increasing), force [N]


class Scratch(NamedTuple):
    """Work and detail arrays filled by :func:`evaluate`; one per process."""

    pose: np.ndarray  # (nb, 3)
    rotation: np.ndarray  # (nb, 2): cos and sin of each body's angle, set with the poses
    velocity: np.ndarray  # (nb, 3)
    wrench: np.ndarray  # (nb, 3): F_x, F_y [N], M_G [N m]
    fibre: np.ndarray  # (nl, FIBRE_FIELDS)
    contact: np.ndarray  # (nc, CONTACT_FIELDS)
    regions: np.ndarray  # (MAX_REGIONS, REGION_FIELDS)
    reaction: np.ndarray  # (nb, 2) pin reaction force [N]
    qdd: np.ndarray  # (nq,)
    quad: np.ndarray  # (QUAD_FIELDS,)
    contact_wrench: np.ndarray  # (nb, 3): the contact part of ``wrench``
    # work arrays of the overlap search (forces.contact.overlap_regions_into), so that the
    # right-hand side allocates nothing
    intersections: np.ndarray  # (MAX_INTERSECTIONS, INTERSECTION_FIELDS)
    candidates: np.ndarray  # (most chunks of a curve B,) int64


def make_scratch(data: KernelData, nq: int) -> Scratch:
    nb, nl, nc = len(data.body_kind), len(data.fibre_strength), len(data.contact_law)
    most_chunks = max((len(curve.chunk_radius) for curve in data.contact_curves_b), default=1)
    intersections, candidates = overlap_work(most_chunks)
    return Scratch(
        np.zeros((nb, 3)), np.zeros((nb, 2)), np.zeros((nb, 3)), np.zeros((nb, 3)),
        np.zeros((nl, FIBRE_FIELDS)), np.zeros((nc, CONTACT_FIELDS)),
        np.zeros((MAX_REGIONS, REGION_FIELDS)), np.zeros((nb, 2)), np.zeros(nq),
        np.zeros(QUAD_FIELDS), np.zeros((nb, 3)), intersections, candidates,
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def excitation(t, omega, ramp):
    """``s(t) = e(t) sin(omega t)`` and its first two time derivatives.

    ``e`` rises from 0 to 1 over ``ramp`` seconds as the C2 polynomial ``10x^3 - 15x^4 + 6x^5``
    so the run starts from rest at equilibrium without a velocity jump; ``e = 1`` after.
    """
    sn, cs = np.sin(omega * t), np.cos(omega * t)
    if ramp > 0.0 and t < ramp:
        x = t / ramp
        e = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
        de = 30.0 * x * x * (1.0 - x) * (1.0 - x) / ramp
        dde = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / (ramp * ramp)
    else:
        e, de, dde = 1.0, 0.0, 0.0
    s = e * sn
    ds = de * sn + e * omega * cs
    dds = dde * sn + 2.0 * de * omega * cs - e * omega * omega * sn
    return s, ds, dds


@numba.njit(cache=True)
def excitation_displacement(t, omega, ramp):
    """``s(t)`` of :func:`excitation` at every time of the array ``t`` (for output)."""
    s = np.empty(len(t))
    for k in range(len(t)):
        s[k] = excitation(t[k], omega, ramp)[0]
    return s


@numba.njit(cache=True, inline="always")
def smooth_ramp(t, ramp):
    """``e(t) = 10x^3 - 15x^4 + 6x^5``, ``x = t / ramp``, 1 after ``ramp`` (C2) [-]."""
    if ramp <= 0.0 or t >= ramp:
        return 1.0
    x = max(t, 0.0) / ramp
    return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


@numba.njit(cache=True, inline="always")
def add_support(data, t, b, wrench):
    """Support wrench of body ``b`` scaled by ``1 - e(t)``: full at 0, gone after release."""
    release = data.body_support[b, 3]
    if release > 0.0 and t < release:
        held = 1.0 - smooth_ramp(t, release)
        for k in range(3):
            wrench[b, k] += held * data.body_support[b, k]


@numba.njit(cache=True, inline="always")
def pin_point_motion(data, b, t):
    """Global position, velocity and acceleration of body ``b``'s pin point."""
    s, ds, dds = excitation(t, data.pin_drive[b, 0], data.pin_drive[b, 1])
    ax, ay = data.pin_amplitude[b, 0], data.pin_amplitude[b, 1]
    return (data.pin_base[b, 0] + ax * s, data.pin_base[b, 1] + ay * s,
            ax * ds, ay * ds, ax * dds, ay * dds)  # fmt: skip


@numba.njit(cache=True, inline="always")
def body_states(data, t, q, qd, pose, rotation, velocity):
    """Fill each body's CoM pose, the ``cos`` and ``sin`` of its angle (``rotation``, for
    every body-fixed point of the evaluation: :func:`point_state`) and its velocity from the
    generalized coordinates."""
    for b in range(len(data.body_kind)):
        kind, i = data.body_kind[b], data.body_q_index[b]
        if kind == PINNED:
            theta, omega = q[i], qd[i]
            c, s = np.cos(theta), np.sin(theta)
            # rho = G - P = -R r_pin
            rho_x = -(c * data.pin_local[b, 0] - s * data.pin_local[b, 1])
            rho_y = -(s * data.pin_local[b, 0] + c * data.pin_local[b, 1])
            px, py, vx, vy, _, _ = pin_point_motion(data, b, t)
            pose[b, 0], pose[b, 1], pose[b, 2] = px + rho_x, py + rho_y, theta
            velocity[b, 0] = vx - omega * rho_y
            velocity[b, 1] = vy + omega * rho_x
            velocity[b, 2] = omega
            rotation[b, 0], rotation[b, 1] = c, s
            continue
        for k in range(3):  # FIXED: the given pose, at rest; FREE: the coordinates
            pose[b, k] = data.fixed_pose[b, k] if kind == FIXED else q[i + k]
            velocity[b, k] = 0.0 if kind == FIXED else qd[i + k]
        rotation[b, 0], rotation[b, 1] = np.cos(pose[b, 2]), np.sin(pose[b, 2])


@numba.njit(cache=True, inline="always")
def point_state(pose, rotation, velocity, b, lx, ly):
    """Global position and velocity of the point ``(lx, ly)`` of body ``b`` (CoM frame);
    ``rotation`` from :func:`body_states`."""
    c, s = rotation[b, 0], rotation[b, 1]
    rx, ry = c * lx - s * ly, s * lx + c * ly
    w = velocity[b, 2]
    return (pose[b, 0] + rx, pose[b, 1] + ry, velocity[b, 0] - w * ry, velocity[b, 1] + w * rx,
            rx, ry)  # fmt: skip


@numba.njit(cache=True, inline="always")
def add_point_force(wrench, pose, b, x, y, fx, fy):
    """Add force ``(fx, fy)`` applied at global point ``(x, y)`` to body ``b`` (Eq. 23)."""
    wrench[b, 0] += fx
    wrench[b, 1] += fy
    wrench[b, 2] += (x - pose[b, 0]) * fy - (y - pose[b, 1]) * fx


@numba.njit(cache=True, inline="always")
def add_fibre_forces(data, pose, rotation, velocity, wrench, fibre_out):
    """Ligament fibres: geometry (Eqs. 32-33), law (Eqs. 35-37) times alpha (Eq. 41)."""
    for i in range(len(data.fibre_strength)):
        a, b = data.fibre_body[i, 0], data.fibre_body[i, 1]
        ins = data.fibre_insertion[i]
        xa, ya, vxa, vya, _, _ = point_state(pose, rotation, velocity, a, ins[0], ins[1])
        xb, yb, vxb, vyb, _, _ = point_state(pose, rotation, velocity, b, ins[2], ins[3])
        dx, dy = xb - xa, yb - ya
        length = np.sqrt(dx * dx + dy * dy)
        ux, uy = dx / length, dy / length
        length_rate = ux * (vxb - vxa) + uy * (vyb - vya)
        slack, k_q, k_l, eps0 = data.fibre_constants[i]
        strain_rate = length_rate / slack
        elastic = elastic_fibre_force(length, slack, k_q, k_l, eps0)
        v = data.fibre_visco[i]
        alpha, clipped = 1.0, 0.0
        if v[0] > 0.0:
            alpha = viscoelastic_factor(strain_rate, v[1], v[2], v[3], v[4], v[5], v[6])
            clipped = 1.0 if (strain_rate < v[5] or strain_rate > v[6]) else 0.0
        force = data.fibre_strength[i] * alpha * elastic
        # tension pulls insertion A towards B and B towards A
        add_point_force(wrench, pose, a, xa, ya, force * ux, force * uy)
        add_point_force(wrench, pose, b, xb, yb, -force * ux, -force * uy)
        out = fibre_out[i]
        out[FIB_LENGTH] = length
        out[FIB_STRAIN] = length / slack - 1.0
        out[FIB_STRAIN_RATE] = strain_rate
        out[FIB_ELASTIC] = elastic
        out[FIB_ALPHA] = alpha
        out[FIB_FORCE] = force
        out[FIB_CLIPPED] = clipped


@numba.njit(cache=True, inline="always")
def velocity_at(pose, velocity, b, x, y):
    """Velocity of the material point of body ``b`` at global position ``(x, y)``."""
    w = velocity[b, 2]
    return velocity[b, 0] - w * (y - pose[b, 1]), velocity[b, 1] + w * (x - pose[b, 0])


@numba.njit(cache=True, inline="always")
def add_contact_forces(data, pose, velocity, wrench, contact_out, regions, intersections,
                       candidates):  # fmt: skip
    """Deformable contact per overlap region (section 4.8), optionally damped.

    Each pair's lenses (:func:`~kneesim.forces.contact.overlap_regions_into`) get the force
    ``F`` along the lens normal at its centroid and the couple ``C`` of
    :func:`~kneesim.forces.contact_law.region_force` (``F = k A (1 + beta v_n)``, ``v_n`` the
    penetration rate at the centroid), on A, and their opposites on B.
    """
    for c in range(len(data.contact_law)):
        a, b = data.contact_body[c, 0], data.contact_body[c, 1]
        k, beta = data.contact_law[c, CONTACT_STIFFNESS], data.contact_law[c, CONTACT_DAMPING]
        n = overlap_regions_into(data.contact_curves_a[c], pose[a], data.contact_curves_b[c],
                                 pose[b], regions, intersections, candidates)  # fmt: skip
        out = contact_out[c]
        out[:] = 0.0
        weight = 0.0
        for r in range(n):
            area = regions[r, FIELD_AREA]
            cx, cy = regions[r, FIELD_CENTROID_X], regions[r, FIELD_CENTROID_Y]
            nx, ny = regions[r, FIELD_NORMAL_X], regions[r, FIELD_NORMAL_Y]
            vxa, vya = velocity_at(pose, velocity, a, cx, cy)
            vxb, vyb = velocity_at(pose, velocity, b, cx, cy)
            penetration_rate = -((vxa - vxb) * nx + (vya - vyb) * ny)
            chord2 = (regions[r, FIELD_CHORD_END_X] - regions[r, FIELD_CHORD_START_X]) ** 2 \
                + (regions[r, FIELD_CHORD_END_Y] - regions[r, FIELD_CHORD_START_Y]) ** 2
            force, couple = region_force(k, beta, area, chord2, penetration_rate,
                                         velocity[a, 2] - velocity[b, 2])  # fmt: skip
            add_point_force(wrench, pose, a, cx, cy, force * nx, force * ny)
            add_point_force(wrench, pose, b, cx, cy, -force * nx, -force * ny)
            wrench[a, 2] += couple
            wrench[b, 2] -= couple
            out[CON_FX] += force * nx
            out[CON_FY] += force * ny
            out[CON_AREA] += area
            out[CON_PX] += force * cx
            out[CON_PY] += force * cy
            out[CON_RATE] += force * penetration_rate
            out[CON_COUPLE] += couple
            weight += force
        out[CON_REGIONS] = n
        if weight > 0.0:
            out[CON_PX] /= weight
            out[CON_PY] /= weight
            out[CON_RATE] /= weight


@numba.njit(cache=True, inline="always")
def add_quadriceps_force(data, t, pose, rotation, velocity, wrench, out):
    """Quadriceps pull at the patellar base (:mod:`kneesim.forces.quadriceps`).

    ``F(t) = F_pre + e(t) (F_table(phi) - F_pre)`` with knee flexion ``phi = theta_femur -
    theta_tibia`` and ``e`` the C2 ramp over ``ramp`` seconds (from the preload the starting
    equilibrium was solved with). Direction: towards the origin, or tangent to the wrap
    circle when wrapped (thesis 4.5.10). Applied to the patella only.
    """
    idx, g = data.quad_index, data.quad_geometry
    if idx[QI_ENABLED] == 0:  # out stays all zero (make_scratch)
        return
    p, f, tb = idx[QI_PATELLA], idx[QI_FEMUR], idx[QI_TIBIA]
    flexion = pose[f, 2] - pose[tb, 2]
    target = table_force(flexion, data.quad_table[0], data.quad_table[1])
    preload = data.quad_drive[QD_PRELOAD]
    force = preload + smooth_ramp(t, data.quad_drive[QD_RAMP]) * (target - preload)
    bx, by, _, _, _, _ = point_state(pose, rotation, velocity, p, g[QG_BASE_X], g[QG_BASE_Y])
    ox, oy, _, _, _, _ = point_state(pose, rotation, velocity, f, g[QG_ORIGIN_X], g[QG_ORIGIN_Y])
    cx, cy, _, _, _, _ = point_state(pose, rotation, velocity, f, g[QG_CENTRE_X], g[QG_CENTRE_Y])
    ux, uy, wrapped, wx, wy = wrapped_direction(bx, by, ox, oy, cx, cy, g[QG_RADIUS])
    add_point_force(wrench, pose, p, bx, by, force * ux, force * uy)
    out[QF_FORCE], out[QF_FX], out[QF_FY] = force, force * ux, force * uy
    out[QF_WRAPPED], out[QF_WRAP_X], out[QF_WRAP_Y] = wrapped, wx, wy
    out[QF_FLEXION] = flexion


@numba.njit(cache=True, inline="always")
def accelerations(data, t, q, qd, pose, wrench, qdd, reaction):
    """Generalized accelerations from the body wrenches (block-diagonal mass matrix)."""
    for b in range(len(data.body_kind)):
        kind, i = data.body_kind[b], data.body_q_index[b]
        m, inertia = data.body_mass[b], data.body_inertia[b]
        fx, fy, moment = wrench[b, 0], wrench[b, 1], wrench[b, 2]
        reaction[b, 0] = reaction[b, 1] = 0.0
        if kind == FREE:
            qdd[i], qdd[i + 1], qdd[i + 2] = fx / m, fy / m, moment / inertia
        elif kind == PINNED:
            px, py, _, _, ax, ay = pin_point_motion(data, b, t)
            rho_x, rho_y = pose[b, 0] - px, pose[b, 1] - py
            moment_about_pin = moment + rho_x * fy - rho_y * fx
            inertial = m * (rho_x * ay - rho_y * ax)
            alpha = (moment_about_pin - inertial) / (inertia + m * (rho_x**2 + rho_y**2))
            qdd[i] = alpha
            w = qd[i]
            # G'' = P'' + alpha k x rho - w^2 rho ; reaction R = m G'' - F
            gx = ax - alpha * rho_y - w * w * rho_x
            gy = ay + alpha * rho_x - w * w * rho_y
            reaction[b, 0] = m * gx - fx
            reaction[b, 1] = m * gy - fy


@numba.njit(cache=True, _nrt=False)
def _evaluate(state, t, y, contact_wrench, compute_contact):
    """:func:`evaluate` of a :class:`~kneesim.model.state.KernelState`, with the contact
    wrench computed into ``contact_wrench`` or, when ``compute_contact`` is false, taken
    from it (valid while the poses are unchanged and no pair is damped: then contact
    depends on the poses alone).

    The one compiled copy of the right-hand side: the force helpers above are inlined into
    it (``inline="always"``), and the compiled loops call it through its address
    (:class:`RightSide`), so numba types, lowers and optimises the model once. It
    allocates nothing, so it is compiled without numba's reference-counting runtime
    (``_nrt=False``, as the contact kernel is): a call then costs no reference-count updates
    of the model's arrays. Python calls it through :func:`evaluate` or :func:`rhs`, not
    directly: numba's wrapper of a function compiled without that runtime does not release
    the reference to ``state`` it takes to unbox it (one leaked reference per call).
    """
    data, scratch = borrowed_members(state)
    nq = len(scratch.qdd)
    q, qd = y[:nq], y[nq:]
    pose, rotation = scratch.pose, scratch.rotation
    velocity, wrench = scratch.velocity, scratch.wrench
    body_states(data, t, q, qd, pose, rotation, velocity)
    for b in range(len(data.body_kind)):
        wrench[b, 0] = data.body_mass[b] * data.gravity[0]
        wrench[b, 1] = data.body_mass[b] * data.gravity[1]
        wrench[b, 2] = 0.0
        add_support(data, t, b, wrench)
    add_fibre_forces(data, pose, rotation, velocity, wrench, scratch.fibre)
    if compute_contact:
        contact_wrench[:] = 0.0
        add_contact_forces(data, pose, velocity, contact_wrench, scratch.contact,
                           scratch.regions, scratch.intersections, scratch.candidates)  # fmt: skip
    for b in range(len(data.body_kind)):
        for k in range(3):
            wrench[b, k] += contact_wrench[b, k]
    add_quadriceps_force(data, t, pose, rotation, velocity, wrench, scratch.quad)
    accelerations(data, t, q, qd, pose, wrench, scratch.qdd, scratch.reaction)


class RightSide(NamedTuple):
    """What the compiled loops (the integrators, :mod:`kneesim.model.record`) need of a
    model's right-hand side; built by :func:`right_side`.

    The loops call the compiled :func:`_evaluate` through its address
    (:func:`~kneesim.model.state.call_compiled`) with the state's address, so they neither
    contain the right-hand side's code nor depend on the model's types: one compiled loop
    serves every model.
    """

    function_at: int  # address of the machine code of _evaluate for the state's type
    state_at: int  # address of the KernelState's record (KernelState.address)
    qdd: np.ndarray  # the scratch's accelerations, which _evaluate fills
    contact_wrench: np.ndarray  # the scratch's contact wrench (nb, 3)
    contact_undamped: bool  # no contact pair has damping: contact depends on the poses alone


_EVALUATE_ADDRESSES: dict = {}


def evaluate_address(state: KernelState) -> int:
    """Address of the machine code of :func:`_evaluate` for the type of ``state`` (compiled,
    or loaded from numba's cache, at the first call for it)."""
    state_type = numba.typeof(state)
    found = _EVALUATE_ADDRESSES.get(state_type)
    if found is None:
        arguments = (state_type, *EVALUATE_ARGUMENTS)
        _evaluate.compile(arguments)
        result = _evaluate.get_compile_result(types.void(*arguments))
        calling = result.target_context.call_conv
        declared = calling.get_function_type(types.void, (types.voidptr, *EVALUATE_ARGUMENTS))
        compiled = calling.get_function_type(types.void, arguments)
        if str(declared) != str(compiled):  # call_compiled would pass the wrong arguments
            raise TypeError(f"the compiled right-hand side is {compiled}, not {declared}")
        found = result.library.get_pointer_to_function(result.fndesc.llvm_func_name)
        _EVALUATE_ADDRESSES[state_type] = found
    return found


def contact_undamped(data: KernelData) -> bool:
    """Whether no contact pair has damping (the contact forces depend on the poses alone)."""
    return bool(np.all(data.contact_law[:, CONTACT_DAMPING] == 0.0))


def right_side(data: KernelData, scratch: Scratch) -> tuple[RightSide, KernelState]:
    """The :class:`RightSide` of ``data`` and ``scratch``, with the KernelState it points
    to (keep that referenced while a loop runs on it); built at the first call for the pair
    and kept with its state (:func:`~kneesim.model.state.kernel_state`)."""
    state = kernel_state(data, scratch)
    if state.right_side is None:
        state.right_side = RightSide(evaluate_address(state), state.address, scratch.qdd,
                                     scratch.contact_wrench, contact_undamped(data))  # fmt: skip
    return state.right_side, state


def evaluate(data: KernelData, scratch: Scratch, t: float, y: np.ndarray) -> None:
    """All forces and accelerations at ``(t, y)``; fills every detail array of ``scratch``."""
    compiled, _state = right_side(data, scratch)
    evaluate_right_side(compiled, float(t), np.ascontiguousarray(y, dtype=float))


@numba.njit(cache=True, inline="always")
def copy_into(dst, src):
    """``dst[...] = src`` for two C-contiguous arrays of one shape, element by element.

    The compiled code copies arrays with this instead of slice assignment: a slice
    assignment compiles numba's broadcasting check with its formatted error message (string
    formatting code, a few seconds of a first use without a cache).
    """
    flat_dst = dst.reshape(dst.size)
    flat_src = src.reshape(src.size)
    for i in range(flat_src.size):
        flat_dst[i] = flat_src[i]


@numba.njit(cache=True, inline="always")
def _derivative(rhs, y, dydt):
    nq = len(rhs.qdd)
    for i in range(nq):
        dydt[i] = y[nq + i]
        dydt[nq + i] = rhs.qdd[i]


@numba.njit(cache=True, inline="always")
def evaluate_right_side(rhs, t, y):
    """All forces and accelerations at ``(t, y)`` of the model ``rhs`` (a
    :class:`RightSide`) points to, into its scratch: the call every compiled loop makes."""
    call_compiled(rhs.function_at, rhs.state_at, t, y, rhs.contact_wrench, True)


@numba.njit(cache=True)
def derivative_into(rhs, t, y, dydt):
    """``dy/dt`` of ``y = [q, dq/dt]`` written into ``dydt`` (the hot path), ``rhs`` a
    :class:`RightSide`."""
    evaluate_right_side(rhs, t, y)
    _derivative(rhs, y, dydt)


@numba.njit(cache=True)
def derivative_same_poses(rhs, t, y, contact_wrench, dydt):
    """:func:`derivative_into` at the poses of an earlier evaluation whose contact wrench is
    given.

    For Jacobian columns that perturb only velocities: without contact damping
    (``rhs.contact_undamped``) the contact depends on the poses alone, so it is not
    recomputed.
    """
    call_compiled(rhs.function_at, rhs.state_at, t, y, contact_wrench, False)
    _derivative(rhs, y, dydt)


@numba.njit(cache=True)
def _rhs(rhs, t, y):
    dydt = np.empty_like(y)
    derivative_into(rhs, t, y, dydt)
    return dydt


def rhs(data: KernelData, scratch: Scratch, t: float, y: np.ndarray) -> np.ndarray:
    """``dy/dt`` at ``(t, y)`` as a new array, for Python callers (scipy's ``solve_ivp``)."""
    compiled, _state = right_side(data, scratch)
    return _rhs(compiled, float(t), np.ascontiguousarray(y, dtype=float))
