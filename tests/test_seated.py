"""Seated static equilibrium (thesis 5.4): target C1 and equilibrium invariants."""

import numpy as np
import pytest

from kneesim.exercises.nervous_leg import NervousLegSettings, nervous_leg_model, run_nervous_leg
from kneesim.exercises.seated import EQUILIBRIUM_MOMENT_TOL_NM, solve_seated_equilibrium
from kneesim.model.assemble import BODY_ORDER
from kneesim.model.integrate import SolverOptions
from kneesim.model.knee import resolve_strengths

C1_ANKLE_REACTION_N, C1_TOLERANCE = 78.5, 0.01  # calibration-target C1


@pytest.fixture(scope="module")
def equilibrium(knee):
    return solve_seated_equilibrium(knee, resolve_strengths({}))


def test_c1_static_ankle_reaction(equilibrium):
    assert equilibrium.ankle_reaction_n[1] == pytest.approx(C1_ANKLE_REACTION_N,
                                                            rel=C1_TOLERANCE)  # fmt: skip


def test_pins_carry_the_whole_weight(knee, equilibrium):
    # Newton for the two-bone system: the internal forces cancel, the pins carry gravity
    weight = sum(knee.bodies[b].mass_kg for b in BODY_ORDER) * knee.gravity_m_per_s2
    total = equilibrium.hip_reaction_n + equilibrium.ankle_reaction_n
    np.testing.assert_allclose(total, [0.0, weight], atol=1e-6)


def test_moments_vanish_and_geometry_is_seated(equilibrium):
    assert np.all(np.abs(equilibrium.residual_nm) <= EQUILIBRIUM_MOMENT_TOL_NM)
    assert equilibrium.femur_pose[2] == pytest.approx(np.pi / 2)
    assert equilibrium.tibia_pose[2] == pytest.approx(0.0)
    assert equilibrium.ankle_m[1] < equilibrium.hip_m[1]  # the foot is below the hip
    assert equilibrium.contact_force_n[1] > 0  # the tibia pushes the femur up


def test_zero_excitation_stays_at_equilibrium(knee, equilibrium):
    settings = NervousLegSettings(frequency_hz=20.0, amplitude_m=0.0, max_duration_s=0.3)
    model = nervous_leg_model(knee, resolve_strengths({}), False, equilibrium, settings)
    result = run_nervous_leg(model, equilibrium, settings, SolverOptions())
    drift = np.abs(result.states[:, :2] - result.states[0, :2]).max()
    assert drift < 1e-9


def test_deficiency_changes_the_equilibrium(knee, equilibrium):
    weak = solve_seated_equilibrium(knee, resolve_strengths({"ACL": 0.05}))
    acl = [0, 1]
    # at 5 % strength the ACL carries well under half its intact force (0.38 on the default
    # knee): the weakened fibres are stretched further before the tibia settles
    assert weak.fibre_forces_n[acl].sum() < 0.5 * equilibrium.fibre_forces_n[acl].sum()
    assert not np.allclose(weak.tibia_pose, equilibrium.tibia_pose)


def test_both_cruciates_torn_is_reached_by_weakening_them_in_steps(knee, monkeypatch):
    """With ACL and PCL torn nothing holds the seated tibia near the intact pose (MCLdeep
    engages 7 mm anteriorly): the direct solve fails, the strength continuation finds it."""
    from kneesim.exercises import seated

    strengths = resolve_strengths({"ACL": 0.0, "PCL": 0.0})
    eq = solve_seated_equilibrium(knee, strengths)
    probe = seated.StaticProbe(knee, strengths)
    poses = {"femur": eq.femur_pose, "tibia": eq.tibia_pose}
    assert np.max(np.abs(probe.moments_about(poses, seated.PIVOTS))) <= EQUILIBRIUM_MOMENT_TOL_NM
    assert np.all(eq.fibre_forces_n[:4] == 0.0)
    assert eq.fibre_forces_n.sum() > 1.0  # held by the fibres that are left

    def no_continuation(*args):
        raise seated.SolverFailure("no continuation")

    monkeypatch.setattr(seated, "_weakened_in_steps", no_continuation)
    with pytest.raises(seated.SolverFailure):
        solve_seated_equilibrium(knee, strengths)


def _softest_in_range() -> dict:
    """The estimates at the soft ends of their allowed ranges together, as the femur-mode
    study defines them (``benchmarks/calibration/femur_mode_sensitivity.py``): the default
    start of the seated solve falls off the femur for this knee."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "calibration"
    spec = importlib.util.spec_from_file_location(
        "femur_mode_sensitivity", path / "femur_mode_sensitivity.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.SOFTEST_IN_RANGE


#: Steps of the independent path below: each estimate moved from its shipped value [-].
PARAMETER_STEPS = 10


def _soft_knee(fraction: float):
    from kneesim.model.knee import build_knee_model
    from kneesim.parameters import load_parameter_set

    shipped, _, _ = load_parameter_set()
    fibres = shipped.ligaments.fibres
    overrides = {}
    for key, soft in _softest_in_range().items():
        _, _, fibre, field = key.split(".")
        value = getattr(fibres[fibre], field)
        overrides[key] = value + fraction * (soft - value)
    params, profiles, _ = load_parameter_set(overrides=overrides, source="test")
    return build_knee_model(params, profiles)


def test_a_soft_knee_the_default_start_misses_is_found_by_travel(monkeypatch):
    """The displacement-controlled fallback finds the equilibrium that parameter
    continuation from the shipped knee (each solve started from the previous one) reaches
    independently; without the fallback the solve fails."""
    from kneesim.exercises import seated

    strengths = resolve_strengths({})
    knee = _soft_knee(1.0)
    found = solve_seated_equilibrium(knee, strengths)
    eq = None
    for fraction in np.linspace(0.0, 1.0, PARAMETER_STEPS + 1):
        eq = solve_seated_equilibrium(_soft_knee(float(fraction)), strengths,
                                      guess=None if eq is None else eq.tibia_pose)  # fmt: skip
    np.testing.assert_allclose(found.tibia_pose, eq.tibia_pose, atol=1e-9)
    assert np.max(np.abs(found.residual_nm)) <= EQUILIBRIUM_MOMENT_TOL_NM
    assert abs(complex(*found.contact_force_n)) > 0.0

    monkeypatch.setattr(seated, "_travel_to_balance", lambda *args: None)
    with pytest.raises(seated.SolverFailure):
        solve_seated_equilibrium(knee, strengths)
