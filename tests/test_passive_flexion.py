"""Passive flexion and the laxity tests: equilibria checked by hand, invariants, convergence."""

import numpy as np
import pytest

from kneesim.errors import SolverFailure
from kneesim.exercises import loaded_tibia
from kneesim.exercises.drawer import FEMUR_STANDING_POSE, cross_z, tibia_state
from kneesim.exercises.laxity import LaxityBlock, run_laxity
from kneesim.exercises.loaded_tibia import (
    RESIDUAL_FORCE_TOL_N,
    TibialLoad,
    flexion_axis_m,
    relax_tibia_translation,
)
from kneesim.exercises.passive_flexion import (
    PassiveFlexionBlock,
    rolled_guess,
    run_passive_flexion,
)
from kneesim.exercises.seated import StaticProbe
from kneesim.geometry.frames import rotation, to_local
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set, parameter_set_path


@pytest.fixture(scope="module")
def lenhart():
    params, profiles, _ = load_parameter_set(parameter_set_path("lenhart2015"))
    return build_knee_model(params, profiles)


@pytest.fixture(scope="module")
def flexion(lenhart):
    return run_passive_flexion(lenhart, resolve_strengths({}),
                               PassiveFlexionBlock(stop_deg=120, step_deg=10))


def test_flexion_grid_includes_stop():
    assert PassiveFlexionBlock(start_deg=0, stop_deg=25, step_deg=10).flexion_deg().tolist() \
        == [0, 10, 20, 25]  # fmt: skip


def test_every_angle_is_an_equilibrium_summed_by_hand(lenhart, flexion):
    """Fibre vectors + contact + compressive load along the tibia add up to zero."""
    probe = StaticProbe(lenhart, resolve_strengths({}))
    for k, pose in enumerate(flexion.tibia_pose):
        s = tibia_state(probe, FEMUR_STANDING_POSE, pose, gravity=False)
        load = rotation(pose[2]) @ np.array([0.0, flexion.compressive_load_n])
        total = s.fibre_force_xy_n.sum(axis=0) + s.contact_force_n + load
        assert np.max(np.abs(total)) <= 10 * RESIDUAL_FORCE_TOL_N, k
        assert pose[2] == pytest.approx(-flexion.flexion_rad[k])


def test_contact_carries_at_least_the_compressive_load(flexion):
    """The contact pushes the tibia away from the femur with at least the applied load."""
    assert np.all(flexion.contact_magnitude_n >= flexion.compressive_load_n - 1e-6)


def test_rolling_about_the_flexion_axis_is_no_translation(lenhart):
    axis = flexion_axis_m(lenhart)
    origin = np.array([0.001, -0.002])
    rolled = rolled_guess(origin, axis, np.radians(40.0))
    before = to_local(np.array([*origin, 0.0]), axis)
    after = to_local(np.array([*rolled, -np.radians(40.0)]), axis)
    assert after == pytest.approx(before, abs=1e-15)


def test_result_does_not_depend_on_the_continuation_step(lenhart, flexion):
    fine = run_passive_flexion(lenhart, resolve_strengths({}),
                               PassiveFlexionBlock(stop_deg=60, step_deg=2.5))
    for angle in (0.0, 30.0, 60.0):
        i, j = flexion.index_of(angle), fine.index_of(angle)
        assert fine.tibia_pose[j] == pytest.approx(flexion.tibia_pose[i], abs=1e-9)
        assert fine.fibre_force_n[j] == pytest.approx(flexion.fibre_force_n[i], abs=1e-5)


def test_hold_moment_balances_every_moment(lenhart, flexion):
    probe = StaticProbe(lenhart, resolve_strengths({}))
    load = TibialLoad(15.0, 50.0, False, (0.0, -0.02))
    guess = flexion.tibia_pose[flexion.index_of(30.0), :2]  # in contact, unloaded
    state = relax_tibia_translation(probe, np.radians(30.0), load, guess,
                                    flexion_axis_m(lenhart))  # fmt: skip
    s, pose = state.forces, state.forces.tibia_pose
    arm = rotation(pose[2]) @ np.array(load.application_point_m)
    moments = (cross_z(to_global_offsets(s.contact_point_m, pose), s.contact_force_n)
               + cross_z(arm, load.global_force_n(pose[2])))
    fibre_points = [to_global_offsets(p, pose) for p in _tibial_insertions(lenhart, pose)]
    moments += sum(cross_z(r, f) for r, f in zip(fibre_points, s.fibre_force_xy_n, strict=True))
    assert state.hold_moment_nm + moments == pytest.approx(0.0, abs=1e-6)


def to_global_offsets(point, pose):
    return np.asarray(point) - pose[:2]


def _tibial_insertions(knee, pose):
    r = rotation(pose[2])
    return [pose[:2] + r @ f.tibia_insertion_m for f in knee.fibres]


# ------------------------------------------------------------------------------------------
# Laxity
# ------------------------------------------------------------------------------------------


def test_laxity_translation_grows_with_force_and_with_a_torn_acl(lenhart):
    block = LaxityBlock(flexion_deg=25, force_n=134, steps=7)
    intact = run_laxity(lenhart, resolve_strengths({}), block)
    torn = run_laxity(lenhart, resolve_strengths({"ACL": 0.0}), block)
    assert intact.translation_m[0] == 0.0
    assert np.all(np.diff(intact.translation_m) > 0)
    assert torn.final_translation_m > intact.final_translation_m + 1e-3


def test_posterior_force_moves_the_tibia_posteriorly(lenhart):
    r = run_laxity(lenhart, resolve_strengths({}),
                   LaxityBlock(flexion_deg=90, force_n=-134, steps=4))
    assert np.all(np.diff(r.translation_m) < 0)


def test_no_restraint_is_a_clear_failure(lenhart):
    """Without ligaments nothing holds the tibia on the sloped plateau: no equilibrium."""
    block = LaxityBlock(flexion_deg=25, force_n=134, steps=2)
    with pytest.raises(SolverFailure, match="laxity test.*no sign change"):
        run_laxity(lenhart, np.zeros(10), block)


#: MCLoblq's femoral insertion 5 mm along the line from the lenhart2015 projection to the
#: LaPrade et al. 2007 origin (benchmarks/calibration/scan_mcloblq.py), Table 5 frame [m]:
#: the fibre is slack at 90 deg, so the PCL-torn posterior drawer travels ~7 mm almost
#: freely before the fibre takes the force.
LATE_MCLOBLQ_FEMUR_M = [-0.0278, 0.02327]


@pytest.fixture(scope="module")
def late_restraint():
    overrides = {"ligaments.fibres.MCLoblq.femur_m": LATE_MCLOBLQ_FEMUR_M}
    params, profiles, _ = load_parameter_set(parameter_set_path("lenhart2015"), overrides)
    return build_knee_model(params, profiles)


def _pcl_torn_drawer(knee):
    return run_laxity(knee, resolve_strengths({"PCL": 0.0}),
                      LaxityBlock(flexion_deg=90, force_n=-134, steps=14))


def test_a_restraint_that_engages_late_is_found_by_displacement_control(late_restraint):
    """A force step across millimetres of nearly free travel: every step an equilibrium."""
    r = _pcl_torn_drawer(late_restraint)
    probe = StaticProbe(late_restraint, resolve_strengths({"PCL": 0.0}))
    assert np.all(np.diff(r.translation_m) < 0)
    assert r.translation_m[1] < -2e-3  # the first 9.6 N step travels millimetres
    for k, pose in enumerate(r.tibia_pose):
        s = tibia_state(probe, FEMUR_STANDING_POSE, pose, gravity=False)
        load = rotation(pose[2]) @ np.array([r.force_n[k], r.compressive_load_n])
        total = s.fibre_force_xy_n.sum(axis=0) + s.contact_force_n + load
        assert np.max(np.abs(total)) <= 10 * RESIDUAL_FORCE_TOL_N, k
    assert r.fibre_force_n[-1, r.fibre("MCLoblq")] > 100.0  # what holds the tibia


def test_levenberg_marquardt_alone_misses_the_late_restraint(late_restraint, monkeypatch):
    """The same test without the displacement-controlled fallback finds no equilibrium."""
    monkeypatch.setattr(loaded_tibia, "_travel_to_balance", lambda *args: None)
    with pytest.raises(SolverFailure, match="no sign change"):
        _pcl_torn_drawer(late_restraint)
