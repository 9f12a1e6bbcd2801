"""Knee extension (thesis chapter VI): starting equilibrium, full-extension event, convergence."""

from dataclasses import replace

import numpy as np
import pytest

from kneesim.exercises.knee_extension import (
    EQUILIBRIUM_FORCE_TOL_N,
    KneeExtensionSettings,
    knee_extension_model,
    run_knee_extension,
    solve_extension_equilibrium,
)
from kneesim.model.assemble import Fixed, Free, assemble, initial_state, remounted
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import FIB_FORCE, QF_WRAPPED, evaluate
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set

SETTINGS = KneeExtensionSettings()
TENDON = 10


@pytest.fixture(scope="module")
def equilibrium(knee):
    return solve_extension_equilibrium(knee, resolve_strengths({}), SETTINGS)


def run(knee, equilibrium, rtol, viscoelastic=False):
    model = knee_extension_model(knee, resolve_strengths({}), viscoelastic, equilibrium, SETTINGS)
    return run_knee_extension(model, equilibrium, SETTINGS,
                              SolverOptions(rtol=rtol, atol=rtol * 1e-3))  # fmt: skip


def test_starting_equilibrium_at_90_degrees(knee, equilibrium):
    assert equilibrium.flexion_rad == pytest.approx(np.pi / 2)
    assert np.max(np.abs(equilibrium.residual)) <= EQUILIBRIUM_FORCE_TOL_N
    # knee flexion 90 deg: tibia angle = femur angle - 90 deg
    assert equilibrium.femur_pose[2] - equilibrium.tibia_pose[2] == pytest.approx(np.pi / 2)
    # in vivo the patella flexes about 0.6-0.7 deg per deg of knee flexion
    patellar_flexion = np.rad2deg(equilibrium.femur_pose[2] - equilibrium.patella_pose[2])
    assert 45.0 < patellar_flexion < 75.0
    # the preload is the default table's value at 90 deg (46.1 N, quadriceps_force_lenhart2015.csv)
    table = knee.quadriceps
    expected = np.interp(np.pi / 2, table.table_flexion_rad, table.table_force_n)
    assert equilibrium.preload_n == pytest.approx(float(expected))


@pytest.fixture(scope="module")
def runs(knee, equilibrium):
    return run(knee, equilibrium, 1e-6), run(knee, equilibrium, 1e-7)


def test_extension_reaches_full_extension(runs):
    r = runs[0]
    assert r.status == "ok" and r.reached_full_extension
    assert r.flexion_rad[0] == pytest.approx(np.pi / 2)
    assert abs(r.flexion_rad[-1]) < 1e-5  # the event is located at flexion 0
    assert np.all(r.flexion_rad[:-1] > 0)
    # the quadriceps wraps at large flexion and not near extension
    assert r.quad[0, QF_WRAPPED] == 1.0 and r.quad[-1, QF_WRAPPED] == 0.0
    assert np.all(r.fibre[:, TENDON, FIB_FORCE] >= 0)


def test_extension_converges_between_tolerances(runs):
    coarse, fine = runs
    assert coarse.time_s[-1] == pytest.approx(fine.time_s[-1], rel=1e-3)
    for pick in (lambda r: r.fibre[:, TENDON, FIB_FORCE].max(),
                 lambda r: np.hypot(*r.contact[:, 1, :2].T).max(),
                 lambda r: np.rad2deg(r.patella_flexion_rad[-1]) + 90.0):  # fmt: skip
        assert pick(coarse) == pytest.approx(pick(fine), rel=1e-3)
    t = np.linspace(0, coarse.time_s[-1] * 0.99, 50)
    np.testing.assert_allclose(np.interp(t, coarse.time_s, coarse.flexion_rad),
                               np.interp(t, fine.time_s, fine.flexion_rad), rtol=1e-3,
                               atol=1e-4)  # fmt: skip


def test_acl_deficient_extension_runs(knee, equilibrium):
    strengths = resolve_strengths({"ACL": 0.05})
    eq = solve_extension_equilibrium(knee, strengths, SETTINGS)
    model = knee_extension_model(knee, strengths, False, eq, SETTINGS)
    r = run_knee_extension(model, eq, SETTINGS, SolverOptions(rtol=1e-6, atol=1e-9))
    assert r.reached_full_extension
    intact = run(knee, equilibrium, 1e-6)
    acl = [knee.fibre_index(f) for f in ("ACLant", "ACLpos")]
    # at 5 % strength the ACL keeps about a fifth of its intact peak (0.22 on the default
    # knee: the weakened fibres are stretched further)
    assert r.fibre[:, acl, FIB_FORCE].max() < 0.3 * intact.fibre[:, acl, FIB_FORCE].max()


def test_starting_support_balances_the_pose_and_is_withdrawn(knee, equilibrium):
    strengths = resolve_strengths({})
    held = knee_extension_model(knee, strengths, False, equilibrium, SETTINGS)
    sudden = replace(SETTINGS, release_s=0.0)
    unheld = knee_extension_model(knee, strengths, False, equilibrium, sudden)
    y0 = initial_state(held, {"femur": equilibrium.femur_pose, "tibia": equilibrium.tibia_pose,
                              "patella": equilibrium.patella_pose})  # fmt: skip
    s_held, s_unheld = held.scratch(), unheld.scratch()
    evaluate(unheld.data, s_unheld, 0.0, y0)
    assert np.max(np.abs(s_unheld.qdd)) > 10.0  # released at once, the tibia accelerates
    evaluate(held.data, s_held, 0.0, y0)
    np.testing.assert_allclose(s_held.qdd, 0.0, atol=1e-9)  # held: at rest in equilibrium
    # halfway through the C2 ramp (e = 1/2) half the support of the free bodies is left
    evaluate(held.data, s_held, SETTINGS.release_s / 2, y0)
    free = [held.body_names.index(b) for b in ("tibia", "patella")]
    np.testing.assert_allclose(s_held.wrench[free], s_unheld.wrench[free] / 2, rtol=1e-9,
                               atol=1e-9)  # fmt: skip
    for t in (SETTINGS.release_s, 1.0):  # withdrawn: both models are the same
        evaluate(held.data, s_held, t, y0)
        evaluate(unheld.data, s_unheld, t, y0)
        np.testing.assert_array_equal(s_held.qdd, s_unheld.qdd)


def high_frequency_rms(time_s, values, window_s=0.01):
    """RMS of ``values`` minus its moving average over ``window_s`` (content above ~1/window)."""
    k = int(round(window_s / (time_s[1] - time_s[0])))
    mean = np.convolve(values, np.ones(k) / k, mode="same")
    return float(np.sqrt(np.mean((values - mean)[k:-k] ** 2)))


@pytest.mark.slow
def test_damped_gentle_start_is_smooth_without_filtering():
    # the thesis's set-up (undamped, sudden release) rings; contact damping plus the gentle
    # start remove more than half of the ripple of the raw patello-femoral and tibio-femoral
    # forces (default knee: PF 0.14 against 0.33 N rms, TF 0.40 against 2.49 N rms)
    ripple = {}
    for label, beta, release in (("thesis", 0.0, 0.0), ("damped", 10.0, 0.05)):
        params, profiles, _ = load_parameter_set(overrides={
            "contact.tibiofemoral.damping_s_per_m": beta,
            "contact.patellofemoral.damping_s_per_m": beta})  # fmt: skip
        knee = build_knee_model(params, profiles)
        settings = KneeExtensionSettings(release_s=release, sample_interval_s=5e-4)
        eq = solve_extension_equilibrium(knee, resolve_strengths({}), settings)
        model = knee_extension_model(knee, resolve_strengths({}), True, eq, settings)
        r = run_knee_extension(model, eq, settings, SolverOptions(rtol=1e-6, atol=1e-9))
        assert r.reached_full_extension
        pf = np.hypot(*r.contact[:, 1, :2].T) + np.hypot(*r.contact[:, 2, :2].T)
        tf = np.hypot(*r.contact[:, 0, :2].T)
        ripple[label] = [high_frequency_rms(r.time_s, f) for f in (pf, tf)]
    thesis, damped = np.array(ripple["thesis"]), np.array(ripple["damped"])
    assert np.all(damped < 0.5 * thesis), ripple


def test_remounted_model_equals_a_fresh_assembly(knee):
    mounts = {"femur": Fixed((0.0, 0.0, 0.3)), "tibia": Free(), "patella": Free()}
    base = assemble(knee, mounts)
    held = {**mounts, "tibia": Free((1.0, -2.0, 0.5), 0.05)}
    fresh, reused = assemble(knee, held), remounted(base, held)
    assert reused.mounts == held
    for name, a, b in zip(fresh.data._fields, fresh.data, reused.data, strict=True):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, b, err_msg=name)
    assert reused.data.contact_curves_a is base.data.contact_curves_a  # shared, not rebuilt
    with pytest.raises(ValueError, match="coordinates"):
        remounted(base, {**mounts, "tibia": Fixed((0.0, 0.0, 0.0))})


def test_acl_torn_knee_starts_with_the_patella_on_the_trochlea_and_extends(knee, equilibrium):
    """Without an ACL the seated tibia sits a few millimetres anterior; the patella's start
    equilibrium is carried there from the intact pose, so it stays on the trochlea (a
    straight quadriceps-tendon line with the patella off the femur is also an equilibrium,
    a spurious one), and the knee extends."""
    strengths = resolve_strengths({"ACL": 0.0})
    eq = solve_extension_equilibrium(knee, strengths, SETTINGS)
    assert np.max(np.abs(eq.residual)) <= EQUILIBRIUM_FORCE_TOL_N
    assert np.linalg.norm(eq.patella_pose[:2] - equilibrium.patella_pose[:2]) < 5e-3  # [m]
    model = knee_extension_model(knee, strengths, False, eq, SETTINGS)
    r = run_knee_extension(model, eq, SETTINGS, SolverOptions(rtol=1e-6, atol=1e-9))
    assert np.hypot(*r.contact[0, 1, :2]) > 1.0  # PF contact at the start [N]
    assert r.status == "ok" and r.reached_full_extension, r.message


def test_a_knee_that_folds_past_the_range_of_motion_stops_as_failed(knee, equilibrium,
                                                                     monkeypatch):
    """The run never integrates past the knee's range of motion: it stops as failed with
    the reason and keeps the trajectory so far (here the limit is lowered below the start
    flexion, so the first sample is past it)."""
    from kneesim.exercises import knee_extension

    monkeypatch.setattr(knee_extension, "KNEE_FLEXION_MAX_RAD", np.deg2rad(89.5))
    settings = replace(SETTINGS, max_duration_s=0.05)
    model = knee_extension_model(knee, resolve_strengths({}), False, equilibrium, settings)
    r = run_knee_extension(model, equilibrium, settings, SolverOptions(rtol=1e-6, atol=1e-9))
    assert r.status == "failed" and not r.reached_full_extension
    assert "flexed past 89.5 deg" in r.message and "instead of extending" in r.message
    assert len(r.time_s) == len(r.flexion_rad) == 2  # the start and the first sample past it
    assert r.flexion_rad[-1] > np.deg2rad(89.5)
