"""Amplitude and phase extraction, steady-state detection."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kneesim.analysis.steady_state import SteadyStateTracker, first_harmonic, half_peak_to_peak
from kneesim.exercises.nervous_leg import NervousLegSettings, _period_budget


@settings(max_examples=50, deadline=None)
@given(st.floats(1e-6, 1e-2), st.floats(-np.pi, np.pi), st.floats(-1, 1), st.integers(50, 400))
def test_sine_amplitude_and_phase(amplitude, phase, offset, n):
    omega = 2 * np.pi * 7.0
    t = np.arange(n) / n / 7.0
    y = offset + amplitude * np.sin(omega * t + phase)
    # parabolic refinement: error O((2 pi / n)^4) relative
    assert half_peak_to_peak(y) == pytest.approx(amplitude, rel=(2 * np.pi / n) ** 4)
    a, p = first_harmonic(t, y - offset, omega)
    assert a == pytest.approx(amplitude, rel=1e-10)
    assert np.angle(np.exp(1j * (p - phase))) == pytest.approx(0.0, abs=1e-8)


def test_harmonic_ignores_higher_harmonics():
    omega = 2 * np.pi
    t = np.arange(64) / 64
    y = 2.0 * np.sin(omega * t) + 0.5 * np.sin(3 * omega * t + 1.0)
    assert first_harmonic(t, y, omega)[0] == pytest.approx(2.0, rel=1e-12)


def test_tracker_needs_consecutive_agreement():
    tracker = SteadyStateTracker.start(rtol=1e-3, consecutive=2)
    assert not tracker.add(1.0)
    assert not tracker.add(1.5)  # changed
    assert not tracker.add(1.5001)  # one period agrees
    assert tracker.add(1.5002)  # two in a row


@given(periods=st.integers(min_value=3, max_value=400),
       frequency=st.sampled_from([5.0, 7.0, 10.0, 20.0, 37.0, 40.0, 0.1 * 333]))  # fmt: skip
def test_a_duration_of_whole_periods_runs_them_all(periods, frequency):
    """``max_duration_s`` = k periods written in decimal runs k periods, not k - 1 (the
    floating-point quotient 0.3 / 0.05 is 5.999999999999999)."""
    settings = NervousLegSettings(frequency, 1e-3, max_duration_s=periods / frequency)
    assert _period_budget(settings, undamped=False)[1] == periods
