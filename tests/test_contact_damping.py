"""Contact damping: the elastic-foundation Hunt-Crossley load's force and couple.

The patella is pressed into the femoral trochlea (the tibia far away, no ligaments), all
three bodies free, so the patello-femoral pair's damping is the only velocity-dependent load
in the elastic model: the difference of the wrenches with and without damping isolates it.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_contact import shapely_lenses

from kneesim.forces.contact import (
    FIELD_AREA,
    FIELD_CENTROID_X,
    FIELD_CENTROID_Y,
    FIELD_CHORD_END_X,
    FIELD_CHORD_END_Y,
    FIELD_CHORD_START_X,
    FIELD_CHORD_START_Y,
    MAX_REGIONS,
    REGION_FIELDS,
    overlap_regions,
)
from kneesim.forces.contact_law import LENS_SECOND_MOMENT_FACTOR
from kneesim.model.assemble import (
    PATELLA_BODY_ORDER,
    Free,
    anatomical_to_com_pose,
    assemble,
    initial_state,
)
from kneesim.model.kernel import CON_COUPLE, evaluate
from kneesim.model.knee import build_knee_model
from kneesim.parameters import load_parameter_set

PF = 1  # the patella-trochlea pair (A = patella, B = femur)
BETA_S_PER_M = 3.0
POSES = {"femur": (0.0, 0.0, 0.0), "tibia": (0.0, -1.0, 0.0), "patella": (-3e-4, -2e-3, 0.02)}


@pytest.fixture(scope="module")
def models():
    """The same free three-body model without and with patello-femoral damping."""
    out = []
    for beta in (0.0, BETA_S_PER_M):
        params, profiles, _ = load_parameter_set(
            overrides={"contact.patellofemoral.damping_s_per_m": beta})
        knee = build_knee_model(params, profiles)
        mounts = {body: Free() for body in PATELLA_BODY_ORDER}
        out.append(assemble(knee, mounts, np.zeros(10)))
    return out


def wrenches(model, velocities):
    """Body wrenches at ``POSES`` with CoM velocities ``(3, 3)`` (vx, vy, omega per body)."""
    y = initial_state(model, POSES)
    y[model.layout.nq:] = np.asarray(velocities).ravel()
    scratch = model.scratch()
    evaluate(model.data, scratch, 0.0, y)
    return scratch.wrench.copy(), scratch


def pf_region(model):
    """The single patella-trochlea overlap region at ``POSES`` (kernel fields)."""
    com = {b: anatomical_to_com_pose(model.knee, b, POSES[b]) for b in PATELLA_BODY_ORDER}
    out = np.zeros((MAX_REGIONS, REGION_FIELDS))
    n = overlap_regions(model.data.contact_curves_a[PF], com["patella"],
                        model.data.contact_curves_b[PF], com["femur"], out)  # fmt: skip
    assert n == 1
    return out[0], com


def test_pure_relative_rotation_about_the_centroid_gives_only_a_couple(models):
    undamped, damped = models
    region, com = pf_region(damped)
    omega = 2.0  # rad/s, patella rotating about the region centroid; femur and tibia at rest
    centroid = region[[FIELD_CENTROID_X, FIELD_CENTROID_Y]]
    r = com["patella"][:2] - centroid
    velocities = np.zeros((3, 3))
    velocities[2] = (-omega * r[1], omega * r[0], omega)  # v_G = omega k x (G - C)
    w0, _ = wrenches(undamped, velocities)
    w1, scratch = wrenches(damped, velocities)
    chord2 = (region[FIELD_CHORD_END_X] - region[FIELD_CHORD_START_X]) ** 2 \
        + (region[FIELD_CHORD_END_Y] - region[FIELD_CHORD_START_Y]) ** 2  # fmt: skip
    k = damped.data.contact_law[PF, 0]
    couple = -k * BETA_S_PER_M * region[FIELD_AREA] * chord2 / 20.0 * omega
    assert couple < 0  # opposes the rotation
    patella, femur = 2, 0
    np.testing.assert_allclose((w1 - w0)[patella], [0.0, 0.0, couple], atol=1e-9 * abs(couple))
    np.testing.assert_allclose((w1 - w0)[femur], [0.0, 0.0, -couple], atol=1e-9 * abs(couple))
    assert scratch.contact[PF, CON_COUPLE] == pytest.approx(couple, rel=1e-12)


def test_pure_approach_gives_the_hunt_crossley_force(models):
    undamped, damped = models
    region, _ = pf_region(damped)
    rate = 0.05  # m/s, patella translating into the femur along the normal (no rotation)
    normal = region[3:5]
    velocities = np.zeros((3, 3))
    velocities[2, :2] = -rate * normal  # the normal is the force direction on the patella
    w0, _ = wrenches(undamped, velocities)
    w1, _ = wrenches(damped, velocities)
    k = damped.data.contact_law[PF, 0]
    extra = k * region[FIELD_AREA] * BETA_S_PER_M * rate
    np.testing.assert_allclose((w1 - w0)[2, :2], extra * normal, rtol=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9),
       st.sampled_from([1e-3, 1e-1, 10.0]))  # fmt: skip
def test_damping_only_dissipates(models, components, scale):
    # random velocities from slow to fast (fast approach/separation exercises the clipping)
    undamped, damped = models
    velocities = np.asarray(components).reshape(3, 3) * scale
    velocities[:, 2] *= 20.0  # rad/s vs m/s: comparable point speeds over ~5 cm
    w0, _ = wrenches(undamped, velocities)
    w1, _ = wrenches(damped, velocities)
    power = np.sum((w1 - w0) * velocities)  # damping wrench at the CoM x CoM velocity
    assert power <= 1e-12


def polygon_second_moment(polygon, centre, direction):
    """``integral of ((x - centre) . direction)^2 dA`` of a shapely polygon (Green's theorem)."""
    xy = np.asarray(polygon.exterior.coords) - centre
    s = xy @ direction
    t = xy @ np.array([-direction[1], direction[0]])
    cross = t[1:] * s[:-1] - t[:-1] * s[1:]  # twice the signed triangle areas in (s, t)
    return abs(np.sum(cross * (s[:-1] ** 2 + s[:-1] * s[1:] + s[1:] ** 2)) / 12.0)


@pytest.mark.parametrize("shift", [(-2e-4, 0.0, 0.0), (-5e-4, 1e-3, 0.0), (-3e-4, -2e-3, 0.02),
                                   (-8e-4, 2e-3, -0.03)])  # fmt: skip
def test_lens_second_moment_matches_the_exact_one(models, shift):
    # the damping couple's J = A l^2 / 20 (parabolic lens) against the exact second moment
    model = models[1]
    knee = model.knee
    patella_com = anatomical_to_com_pose(knee, "patella", shift)
    femur_com = anatomical_to_com_pose(knee, "femur", (0.0, 0.0, 0.0))
    out = np.zeros((MAX_REGIONS, REGION_FIELDS))
    n = overlap_regions(model.data.contact_curves_a[PF], patella_com,
                        model.data.contact_curves_b[PF], femur_com, out)  # fmt: skip
    assert n == 1
    region = out[0]
    lenses = shapely_lenses(knee.curves["patella"], np.array(shift),
                            knee.curves["femur_trochlea"], np.zeros(3))  # fmt: skip
    assert lenses is not None and len(lenses) == 1
    chord = region[[FIELD_CHORD_END_X, FIELD_CHORD_END_Y]] \
        - region[[FIELD_CHORD_START_X, FIELD_CHORD_START_Y]]  # fmt: skip
    length = np.hypot(*chord)
    # the kernel's regions are global points, as shapely's (the CoM shift cancels)
    centroid = np.array(lenses[0].centroid.coords[0])
    exact = polygon_second_moment(lenses[0], centroid, chord / length)
    approx = LENS_SECOND_MOMENT_FACTOR * region[FIELD_AREA] * length**2
    assert approx == pytest.approx(exact, rel=0.02)  # measured 0.04-0.4 %
