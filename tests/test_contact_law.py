"""Tests of ``kneesim.forces.contact_law``: one overlap region's force and couple, by hand."""

from __future__ import annotations

import pytest

from kneesim.forces.contact_law import LENS_SECOND_MOMENT_FACTOR, region_force

K_N_PER_M2 = 2e8
"""Contact stiffness of the order of the thesis's value."""
AREA_M2 = 3e-6
CHORD_M = 4e-3


def test_undamped_law_is_the_thesis_force_without_a_couple():
    force, couple = region_force(K_N_PER_M2, 0.0, AREA_M2, CHORD_M**2, 0.7, 5.0)
    assert force == K_N_PER_M2 * AREA_M2
    assert couple == 0.0


def test_damping_adds_the_rate_term_and_the_lens_couple():
    beta, rate, omega = 10.0, 0.02, -3.0
    force, couple = region_force(K_N_PER_M2, beta, AREA_M2, CHORD_M**2, rate, omega)
    assert force == pytest.approx(K_N_PER_M2 * AREA_M2 * (1.0 + beta * rate), rel=1e-15)
    second_moment = AREA_M2 * CHORD_M**2 / 20.0
    assert couple == pytest.approx(-K_N_PER_M2 * beta * second_moment * omega, rel=1e-15)
    assert LENS_SECOND_MOMENT_FACTOR == 1.0 / 20.0


def test_damping_never_pulls_and_scales_the_couple_with_the_force():
    """Separating fast (``1 + beta v_n < 0``): zero normal force, the couple scaled by
    ``-1 / (beta v_n)``; at ``1 + beta v_n = 0`` both branches agree (continuous)."""
    beta, omega = 10.0, 2.0
    full_couple = -K_N_PER_M2 * beta * LENS_SECOND_MOMENT_FACTOR * AREA_M2 * CHORD_M**2 * omega
    force, couple = region_force(K_N_PER_M2, beta, AREA_M2, CHORD_M**2, -0.4, omega)
    assert force == 0.0
    assert couple == pytest.approx(full_couple / 4.0, rel=1e-15)
    at_zero = region_force(K_N_PER_M2, beta, AREA_M2, CHORD_M**2, -1.0 / beta, omega)
    just_past = region_force(K_N_PER_M2, beta, AREA_M2, CHORD_M**2, -1.0 / beta - 1e-12, omega)
    assert at_zero[0] == pytest.approx(0.0, abs=1e-9)
    assert just_past[1] == pytest.approx(at_zero[1], rel=1e-9)
