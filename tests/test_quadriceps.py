"""Quadriceps law: table interpolation, table validation, wrapping geometry, kernel force."""

import numpy as np
import pytest

from kneesim.errors import KneesimUserError
from kneesim.forces.quadriceps import (
    read_table_csv,
    table_force,
    validate_table,
    wrapped_direction,
)
from kneesim.geometry.frames import to_global
from kneesim.model.assemble import PATELLA_BODY_ORDER, Fixed, QuadricepsDrive, assemble
from kneesim.model.kernel import (
    QF_FLEXION,
    QF_FORCE,
    QF_FX,
    QF_FY,
    QF_WRAPPED,
    evaluate,
    smooth_ramp,
)

ANGLES = np.deg2rad([0.0, 30.0, 90.0])
FORCES = np.array([500.0, 400.0, 100.0])


def test_table_interpolation_by_hand():
    assert table_force(np.deg2rad(15.0), ANGLES, FORCES) == pytest.approx(450.0)
    assert table_force(np.deg2rad(60.0), ANGLES, FORCES) == pytest.approx(250.0)
    assert table_force(np.deg2rad(90.0), ANGLES, FORCES) == pytest.approx(100.0)
    assert table_force(np.deg2rad(-5.0), ANGLES, FORCES) == 500.0  # held below
    assert table_force(np.deg2rad(120.0), ANGLES, FORCES) == 100.0  # held above


def test_table_is_continuous_at_nodes():
    for a in ANGLES[1:-1]:
        lo, hi = table_force(a - 1e-12, ANGLES, FORCES), table_force(a + 1e-12, ANGLES, FORCES)
        assert hi == pytest.approx(lo, abs=1e-6)


@pytest.mark.parametrize(
    "angles, forces, needle",
    [
        ([0, 30, 20], [1, 2, 3], "increase strictly"),
        ([0, 30, 30], [1, 2, 3], "increase strictly"),
        ([0, 30, 90], [1, -2, 3], ">= 0 N"),
        ([0, 0.5, 1.5], [1, 2, 3], None),  # radians-sized numbers are valid degrees
        ([0, 90, 400], [1, 2, 3], "in degrees"),
        ([0], [1], "at least two rows"),
        ([0, np.nan], [1, 2], "non-finite"),
    ],
)
def test_bad_tables_are_rejected_with_the_key(angles, forces, needle):
    if needle is None:
        validate_table(angles, forces, "s.yaml", "quadriceps.table")
        return
    with pytest.raises(KneesimUserError, match=needle) as err:
        validate_table(angles, forces, "s.yaml", "quadriceps.table")
    assert "quadriceps.table" in str(err.value) and "s.yaml" in str(err.value)


def test_csv_table_header_states_units(tmp_path):
    good = tmp_path / "q.csv"
    good.write_text("# comment\nflexion_deg,force_n\n0,10\n90,20\n")
    angles, forces = read_table_csv(good, "s.yaml", "quadriceps.table_csv")
    np.testing.assert_allclose(angles, [0.0, np.pi / 2])
    np.testing.assert_allclose(forces, [10.0, 20.0])
    bad = tmp_path / "bad.csv"
    bad.write_text("flexion_rad,force_n\n0,10\n1,20\n")
    with pytest.raises(KneesimUserError, match="flexion_deg,force_n") as err:
        read_table_csv(bad, "s.yaml", "quadriceps.table_csv")
    assert "bad.csv" in str(err.value)
    with pytest.raises(KneesimUserError, match="cannot read"):
        read_table_csv(tmp_path / "missing.csv", "s.yaml", "quadriceps.table_csv")


def test_unwrapped_direction_points_at_the_origin():
    ux, uy, wrapped, wx, wy = wrapped_direction(0.0, 0.0, 3.0, 4.0, 10.0, 0.0, 1.0)
    assert (ux, uy, wrapped, wx, wy) == pytest.approx((0.6, 0.8, 0.0, 3.0, 4.0))


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_wrapped_direction_is_tangent_to_the_circle(side):
    # B below-left of a unit circle at the origin, O above it: the straight path crosses it
    bx, by, ox, oy = -0.3 * side, -3.0, 0.2 * side, 3.0
    ux, uy, wrapped, wx, wy = wrapped_direction(bx, by, ox, oy, 0.0, 0.0, 1.0)
    assert wrapped == 1.0
    assert np.hypot(ux, uy) == pytest.approx(1.0)
    assert np.hypot(wx, wy) == pytest.approx(1.0)  # W on the circle
    assert ux * wx + uy * wy == pytest.approx(0.0, abs=1e-12)  # tendon _|_ surface normal
    assert (wx - bx) * uy - (wy - by) * ux == pytest.approx(0.0, abs=1e-12)  # W on the ray
    # the tendon passes on the side of the circle the straight path was on (here the path
    # crosses y = 0 at x = -0.05 side, so W has the sign of that crossing)
    crossing_x = bx + (ox - bx) * (0.0 - by) / (oy - by)
    assert np.sign(wx) == np.sign(crossing_x)


def test_direction_is_continuous_as_wrapping_starts():
    # move O sideways so the straight path sweeps across the tangency with the unit circle
    bx, by = 1.5, -3.0
    previous = None
    states = []
    for ox in np.linspace(3.0, 0.0, 30001):
        ux, uy, wrapped, *_ = wrapped_direction(bx, by, ox, 3.0, 0.0, 0.0, 1.0)
        if previous is not None:
            assert np.hypot(ux - previous[0], uy - previous[1]) < 1e-3
        previous = (ux, uy)
        states.append(wrapped)
    assert states[0] == 0.0 and states[-1] == 1.0


def test_smooth_ramp_is_c2_polynomial():
    assert smooth_ramp(0.0, 1.0) == 0.0
    assert smooth_ramp(0.5, 1.0) == pytest.approx(0.5)
    assert smooth_ramp(2.0, 1.0) == 1.0
    assert smooth_ramp(0.3, 0.0) == 1.0


def test_kernel_quadriceps_force_at_the_patellar_base(knee):
    flexion = np.deg2rad(20.0)
    poses = {"femur": (0.0, 0.0, 0.0), "tibia": (0.0, -1.0, -flexion),
             "patella": (0.0, 0.0, 0.0)}  # fmt: skip
    drive = QuadricepsDrive(preload_n=10.0, ramp_s=0.2)
    model = assemble(knee, {b: Fixed(poses[b]) for b in PATELLA_BODY_ORDER}, np.zeros(10),
                     quadriceps=drive)  # fmt: skip
    s = model.scratch()
    q = knee.quadriceps
    expected = np.interp(flexion, q.table_flexion_rad, q.table_force_n)
    for t, share in ((0.0, 0.0), (0.1, 0.5), (1.0, 1.0)):
        evaluate(model.data, s, t, np.zeros(0))
        assert s.quad[QF_FLEXION] == pytest.approx(flexion)
        assert s.quad[QF_FORCE] == pytest.approx(10.0 + share * (expected - 10.0))
    base = to_global(np.zeros(3), knee.bodies["patella"].landmarks_m["base"])
    unit = (q.origin_m - base) / np.linalg.norm(q.origin_m - base)
    assert s.quad[QF_WRAPPED] == 0.0  # nearly extended: the straight path clears the femur
    np.testing.assert_allclose(s.quad[[QF_FX, QF_FY]], expected * unit, rtol=1e-12)


def test_no_quadriceps_without_a_drive(knee):
    model = assemble(knee, {b: Fixed((0.0, 0.0, 0.0)) for b in PATELLA_BODY_ORDER})
    s = model.scratch()
    evaluate(model.data, s, 0.0, np.zeros(0))
    assert np.all(s.quad == 0.0)


def test_lenhart2015_table_is_its_documented_derivation():
    """F = (2 m g d |cos(phi)| + I_knee alpha) / r_q with the set's own shank (its header)."""
    from kneesim.forces.quadriceps import read_table_csv
    from kneesim.parameters import data_path, load_parameter_set, parameter_set_path

    params, _, _ = load_parameter_set(parameter_set_path("lenhart2015"))
    shank = params.segments.tibia
    length = shank.length_fraction_of_height * params.body.height_m
    mass = shank.mass_fraction * params.body.mass_kg
    d = shank.com_fraction_from_proximal * length
    inertia = mass * ((shank.radius_of_gyration_fraction * length) ** 2 + d**2)
    margin, alpha, moment_arm = 2.0, 4.0, 0.040  # the header's estimates
    path = data_path(params.quadriceps.force_table)
    flexion, force = read_table_csv(path, str(path), "quadriceps.force_table")
    gravity_moment = mass * params.gravity_m_per_s2 * d * np.abs(np.cos(flexion))
    expected = (margin * gravity_moment + inertia * alpha) / moment_arm
    np.testing.assert_allclose(force, expected, atol=0.05)  # rows rounded to 0.1 N
