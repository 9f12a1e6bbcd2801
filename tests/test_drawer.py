"""Ligament drawer test (thesis 4.6.4): hand calculation, invariants, deficiency, output."""

from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from kneesim.errors import KneesimUserError, SolverFailure
from kneesim.exercises import drawer
from kneesim.exercises.drawer import (
    RESIDUAL_FORCE_TOL_N,
    RESIDUAL_MOMENT_TOL_NM,
    DrawerBlock,
    DrawerSettings,
    contact_at_outline_end,
    drawer_settings_from_block,
    run_drawer,
    symmetric_displacements,
)
from kneesim.exercises.seated import StaticProbe
from kneesim.model.kernel import FIB_FORCE
from kneesim.model.knee import FIBRE_NAMES, LIGAMENT_FIBRES, resolve_strengths
from kneesim.output.drawer_results import plot_drawer, write_drawer

ROOT = Path(__file__).resolve().parent.parent
ACL, PCL = [0, 1], [2, 3]  # Table 4 order: ACLant, ACLpos, PCLant, PCLpos
HAND_DISPLACEMENT_M = 0.005  # 5 mm anterior
#: Hand calculation and run_drawer use the same formulas in a different order: rounding only.
HAND_RTOL, HAND_ATOL_N = 1e-10, 1e-9
RELAXED_RANGE = symmetric_displacements(0.010, 0.002)  # where the Table 5 knee has equilibria


@pytest.fixture(scope="module")
def knee(table5_knee):
    """The thesis's drawer test (Figs. 13-15) on the knee with its Table 5 insertions: the
    figures and findings asserted here are that knee's (the default knee runs the same test
    in the smoke run of scenarios/drawer.yaml)."""
    return table5_knee


@pytest.fixture(scope="module")
def intact():
    return resolve_strengths({})


@pytest.fixture(scope="module")
def held(knee, intact):
    return run_drawer(knee, intact, DrawerSettings())  # -20..20 mm, 2 mm steps, reference


def hand_fibres(knee, dx):
    """Eqs. 32-37 and 39 by hand: femur at the reference pose, tibia translated by ``dx``.

    Returns per fibre: strain, force magnitude, X and Y of the force on the tibia, moment
    about the tibial centre of mass, and which case of Eqs. 35-37 applies (0, 1, 2).
    """
    shift = np.array([dx, 0.0])
    com = knee.bodies["tibia"].com_m + shift
    rows = []
    for f in knee.fibres:
        a = f.femur_insertion_m  # femur frame = global frame
        b = f.tibia_insertion_m + shift
        length = np.hypot(*(a - b))
        c = f.constants
        strain = (length - c.slack_length_m) / c.slack_length_m
        if strain <= 0:  # Eq. 35
            force, case = 0.0, 0
        elif strain < 2 * c.eps0:  # Eq. 36
            force, case = c.k_quadratic_n_per_m2 * (length - c.slack_length_m) ** 2, 1
        else:  # Eq. 37
            force, case = c.k_linear_n_per_m * (length - (1 + c.eps0) * c.slack_length_m), 2
        fx, fy = force * (a - b) / length  # from the tibial insertion towards the femoral one
        r = b - com
        rows.append((strain, force, fx, fy, r[0] * fy - r[1] * fx, case))
    return np.array(rows)


def test_hand_calculation_5mm_anterior_held(knee, intact):
    r = run_drawer(knee, intact, DrawerSettings(displacements_m=(0.0, HAND_DISPLACEMENT_M)))
    i = r.index_of(HAND_DISPLACEMENT_M)
    hand = hand_fibres(knee, HAND_DISPLACEMENT_M)
    assert set(hand[:, 5]) == {0, 1, 2}  # slack, toe and linear fibres are all exercised
    np.testing.assert_allclose(r.tibia_pose[i], [HAND_DISPLACEMENT_M, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(r.fibre_strain[i], hand[:, 0], rtol=HAND_RTOL, atol=1e-12)
    for got, col in ((r.fibre_force_n, 1), (r.fibre_force_x_n, 2), (r.fibre_force_y_n, 3)):
        np.testing.assert_allclose(got[i], hand[:, col], rtol=HAND_RTOL, atol=HAND_ATOL_N)
    np.testing.assert_allclose(r.fibre_moment_nm[i], hand[:, 4], rtol=HAND_RTOL, atol=1e-10)
    assert r.ligament_moment_nm[i] == pytest.approx(hand[:, 4].sum(), rel=HAND_RTOL)
    # the anterior drawer is resisted: fibres pull the tibia back (-X) and up (+Y)
    assert r.ligament_force_n[i, 0] < 0 < r.ligament_force_n[i, 1]


def test_zero_displacement_gives_the_standing_forces(knee, intact, held):
    i = held.index_of(0.0)
    np.testing.assert_array_equal(held.standing_pose, [0.0, 0.0, 0.0])
    reference = StaticProbe(knee, intact).evaluate({"femur": np.zeros(3), "tibia": np.zeros(3)})
    np.testing.assert_allclose(held.fibre_force_n[i], reference.fibre[:, FIB_FORCE], rtol=1e-14)
    np.testing.assert_allclose(held.fibre_force_n[i], hand_fibres(knee, 0.0)[:, 1], rtol=1e-10)

    relaxed = run_drawer(knee, intact, DrawerSettings(displacements_m=(-0.002, 0.0, 0.002),
                                                      mode="relaxed"))  # fmt: skip
    held_eq = run_drawer(knee, intact, DrawerSettings(displacements_m=(0.0,),
                                                      standing="equilibrium"))  # fmt: skip
    j = relaxed.index_of(0.0)
    np.testing.assert_array_equal(relaxed.tibia_pose[j], relaxed.standing_pose)
    np.testing.assert_allclose(held_eq.standing_pose, relaxed.standing_pose, atol=1e-14)
    np.testing.assert_allclose(relaxed.fibre_force_n[j], held_eq.fibre_force_n[0], rtol=1e-12)


def test_acl_grows_anteriorly_and_pcl_posteriorly(held):
    d = held.displacement_m
    acl = held.fibre_force_n[:, ACL].sum(axis=1)
    pcl = held.fibre_force_n[:, PCL].sum(axis=1)
    front, back = d >= 0, d <= 0
    assert np.all(np.diff(acl[front]) > 0)
    assert np.all(np.diff(pcl[back][::-1]) >= 0) and pcl[0] > 1000.0  # ~1.4 kN at -20 mm
    assert acl[-1] > 10 * acl[held.index_of(0.0)]
    # each becomes the most loaded ligament in its own direction (thesis 4.6.4); the default
    # PCL is slack at the reference pose (reference strains -24 %, -3 %), so only past -14 mm
    by_ligament = {lig: held.fibre_force_n[:, [FIBRE_NAMES.index(f) for f in fibres]].sum(1)
                   for lig, fibres in LIGAMENT_FIBRES.items()}  # fmt: skip
    largest = np.array(list(by_ligament))[np.argmax(np.array(list(by_ligament.values())), 0)]
    assert set(largest[d >= 0.002]) == {"ACL"} and set(largest[d <= -0.014]) == {"PCL"}
    # the drawer force opposes the displacement's growth (a stiffening restraint)
    assert np.all(np.diff(held.drawer_force_n) > 0)


def test_components_reconstruct_magnitudes_and_the_kernel_resultant(knee, held):
    np.testing.assert_allclose(np.hypot(held.fibre_force_x_n, held.fibre_force_y_n),
                               held.fibre_force_n, rtol=1e-13, atol=1e-12)  # fmt: skip
    # fibre forces along each fibre, from the tibial towards the femoral insertion
    femoral = np.array([f.femur_insertion_m for f in knee.fibres])
    for k, pose in enumerate(held.tibia_pose):
        tibial = np.array([f.tibia_insertion_m for f in knee.fibres]) + pose[:2]
        along = femoral - tibial
        cross = along[:, 0] * held.fibre_force_y_n[k] - along[:, 1] * held.fibre_force_x_n[k]
        dot = along[:, 0] * held.fibre_force_x_n[k] + along[:, 1] * held.fibre_force_y_n[k]
        np.testing.assert_allclose(cross, 0.0, atol=1e-12)
        assert np.all(dot >= 0)
    # my fibre components + contact add up to the compiled kernel's resultant (gravity off)
    np.testing.assert_allclose(held.ligament_force_n + held.contact_force_n, held.net_force_n,
                               rtol=1e-12, atol=1e-9)  # fmt: skip


@pytest.mark.parametrize("gravity", [False, True], ids=["no_gravity", "gravity"])
@pytest.mark.parametrize("relax_rotation", [True, False], ids=["y_theta", "y_only"])
def test_relaxed_residual_vanishes(knee, intact, gravity, relax_rotation):
    s = DrawerSettings(displacements_m=RELAXED_RANGE, mode="relaxed", gravity=gravity,
                       relax_rotation=relax_rotation)  # fmt: skip
    r = run_drawer(knee, intact, s)
    np.testing.assert_allclose(r.tibia_pose[:, 0], r.displacement_m, atol=1e-15)
    assert np.all(np.abs(r.net_force_n[:, 1]) <= RESIDUAL_FORCE_TOL_N)
    if relax_rotation:
        assert np.all(np.abs(r.net_moment_nm) <= RESIDUAL_MOMENT_TOL_NM)
        assert np.ptp(r.tibia_pose[:, 2]) > 0.1  # the unconstrained knee rotates freely
    else:
        np.testing.assert_array_equal(r.tibia_pose[:, 2], 0.0)
    weight = knee.bodies["tibia"].mass_kg * knee.gravity_m_per_s2 if gravity else 0.0
    np.testing.assert_allclose(r.ligament_force_n + r.contact_force_n - [0.0, weight],
                               r.net_force_n, rtol=1e-12, atol=1e-9)  # fmt: skip
    assert not r.contact_at_outline_end.any()
    assert np.all(r.evaluations > 0)
    acl = r.fibre_force_n[:, ACL].sum(axis=1)
    assert acl[-1] > 3 * acl[r.index_of(0.0)]
    assert np.all(np.diff(r.drawer_force_n) > 0)


def test_acl_deficiency_resists_anterior_drawer_less(knee, intact, held):
    no_acl = resolve_strengths({"ACL": 0.0})
    weak = run_drawer(knee, no_acl, DrawerSettings())
    front = held.displacement_m > 0
    np.testing.assert_array_equal(weak.fibre_force_n[:, ACL], 0.0)
    assert np.all(weak.drawer_force_n[front] < held.drawer_force_n[front])
    # held mode is kinematic: the difference is exactly what the ACL carried along X
    np.testing.assert_allclose(held.drawer_force_n - weak.drawer_force_n,
                               -held.fibre_force_x_n[:, ACL].sum(axis=1), atol=1e-8)  # fmt: skip
    i = held.index_of(0.010)
    assert weak.drawer_force_n[i] < 0.25 * held.drawer_force_n[i]
    # relaxed (rotation held), stiffness from 0 to +10 mm
    s = DrawerSettings(displacements_m=(0.0, 0.010), mode="relaxed", relax_rotation=False)
    stiff = [np.diff(run_drawer(knee, st, s).drawer_force_n)[0] for st in (intact, no_acl)]
    assert stiff[1] < 0.5 * stiff[0]


def test_relaxed_failure_is_reported_with_where(knee, intact, monkeypatch):
    def fake(knee, femur_pose, tibia_pose, samples=drawer.OUTLINE_SAMPLES):
        return tibia_pose[0] > 0.0025  # pretend contact leaves the outlines past 2.5 mm

    monkeypatch.setattr(drawer, "contact_at_outline_end", fake)
    s = DrawerSettings(displacements_m=(0.0, 0.002, 0.004), mode="relaxed")
    with pytest.raises(SolverFailure, match=r"at \+3\.000 mm.*outline.*last equilibrium at "
                       r"\+2\.000 mm"):  # fmt: skip
        run_drawer(knee, intact, s)
    monkeypatch.setattr(drawer, "RESIDUAL_FORCE_TOL_N", -1.0)  # nothing can converge
    with pytest.raises(SolverFailure, match=r"at \+0\.000 mm.*residual F_Y"):
        run_drawer(knee, intact, DrawerSettings(displacements_m=(0.0,), mode="relaxed"))


def test_outline_end_detection(knee):
    assert not contact_at_outline_end(knee, np.zeros(3), np.zeros(3))  # the standing pose
    femur = knee.curves["femur"]
    u = np.linspace(0.0, 1.0, drawer.OUTLINE_SAMPLES)
    p = femur.local_points(0.5)
    t = femur.local_tangents(0.5)
    inward = femur.material_side * np.array([-t[1], t[0]]) / np.hypot(*t)
    assert drawer._end_inside(p + 1e-3 * inward, femur, np.zeros(3), u)
    assert not drawer._end_inside(p - 1e-3 * inward, femur, np.zeros(3), u)
    # a tibial outline end placed 1 mm inside the femur is flagged
    tibia_end = knee.curves["tibia"].local_points(1.0)
    pose = np.array([*(p + 1e-3 * inward - tibia_end), 0.0])
    assert contact_at_outline_end(knee, np.zeros(3), pose)


def test_block_to_settings_and_validation():
    default = drawer_settings_from_block(DrawerBlock())
    assert len(default.displacements_m) == 21 and default.displacements_m[-1] == 0.02
    assert default.displacements_m[1] == -0.018 and default.mode == "held"
    assert default.standing_pose_kind == "reference" and not default.gravity
    listed = drawer_settings_from_block(DrawerBlock(displacements_mm=[5, -10, 0, 5]))
    assert listed.displacements_m == (-0.01, 0.0, 0.005)
    relaxed = drawer_settings_from_block(DrawerBlock(mode="relaxed", gravity=True))
    assert relaxed.standing_pose_kind == "equilibrium" and relaxed.gravity
    for bad in (
        {"displacements_mm": [1.0], "step_mm": 1.0},  # both ways of giving displacements
        {"max_displacement_mm": 20, "step_mm": 3},  # not a multiple
        {"displacements_mm": [40.0]},  # out of range
        {"mode": "relaxed", "standing": "reference"},
        {"mode": "free"},
        {"step": 2},  # unknown key
    ):
        with pytest.raises(ValidationError):
            DrawerBlock.model_validate(bad)
    with pytest.raises(ValueError, match="relaxed mode"):
        DrawerSettings(mode="relaxed", standing="reference")


def test_shipped_scenario_block_runs(knee, intact):
    raw = yaml.safe_load((ROOT / "scenarios" / "drawer.yaml").read_text())
    assert raw["exercise"] == "drawer"
    r = run_drawer(knee, intact, drawer_settings_from_block(DrawerBlock(**raw["drawer"])))
    assert r.displacement_m[0] == -0.02 and r.displacement_m[-1] == 0.02


def test_write_and_plot_round_trip(knee, intact, tmp_path):
    r = run_drawer(knee, intact, DrawerSettings(displacements_m=RELAXED_RANGE, mode="relaxed"))
    path = tmp_path / "drawer.h5"
    with h5py.File(path, "w") as f:
        write_drawer(f.create_group("drawer"), r)
    missing = []
    with h5py.File(path, "r") as f:
        g = f["drawer"]
        g.visititems(lambda name, obj: missing.append(name)
                     if isinstance(obj, h5py.Dataset) and "units" not in obj.attrs else None)
        assert g.attrs["mode"] == "relaxed" and g.attrs["relaxed_coordinates"] == "y,theta"
        np.testing.assert_array_equal(g["displacement"][:], r.displacement_m)
        np.testing.assert_array_equal(g["fibres/force_x"][:], r.fibre_force_x_n)
        np.testing.assert_array_equal(g["fibres/force_y"][:], r.fibre_force_y_n)
        np.testing.assert_array_equal(g["ligament/moment"][:], r.ligament_moment_nm)
        np.testing.assert_array_equal(g["contact/force_on_tibia"][:], r.contact_force_n)
        np.testing.assert_array_equal(g["tibia/pose_position"][:], r.tibia_pose[:, :2])
        np.testing.assert_array_equal(g["tibia/pose_angle"][:], r.tibia_pose[:, 2])
        assert list(g["fibre"].asstr()[:2]) == ["ACLant", "ACLpos"]
        assert g["ligament/moment"].attrs["units"] == "N m"
        from_group = plot_drawer(g, tmp_path / "group")
    assert missing == []
    written = plot_drawer(path, tmp_path / "plots" / "drawer.png")
    assert [p.name for p in written] == ["drawer_fibre_force_x.png", "drawer_fibre_force_y.png",
                                         "drawer_ligament_moment.png"]  # fmt: skip
    for p in [*written, *from_group]:
        assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.create_group("cases")
    with pytest.raises(KneesimUserError, match="drawer"):
        plot_drawer(tmp_path / "other.h5", tmp_path / "x")
