"""Figures and the smoothing they show: honest axes, marked peaks and unsettled points,
study titles, and a smoothing of forces that does not invent force where there is none."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from kneesim.analysis.smoothing import robust_loess, robust_loess_on_support  # noqa: E402
from kneesim.output.plots import draw_frequency_response, response_curve  # noqa: E402

#: A resonance-like response: 1 + a Lorentzian peak at 20 Hz [-].
FREQUENCIES_HZ = np.arange(5.0, 40.0, 2.5)
RATIO = 0.42 + 0.006 * np.exp(-((FREQUENCIES_HZ - 20.0) / 4.0) ** 2)


def _drawn(curves, title="nervous leg: intact, elastic ligaments"):
    fig, ax = plt.subplots()
    draw_frequency_response(ax, curves, title)
    return fig, ax


def test_frequency_response_axis_starts_at_zero():
    fig, ax = _drawn([response_curve("intact", FREQUENCIES_HZ, RATIO, "C0")])
    low, high = ax.get_ylim()
    assert low == 0.0 and high >= RATIO.max()
    # a 1.4 % change fills about 1.3 % of the axis, not all of it
    assert (RATIO.max() - RATIO.min()) / (high - low) < 0.02
    plt.close(fig)


def test_peaks_are_marked_with_their_frequency():
    curve = response_curve("intact", FREQUENCIES_HZ, RATIO, "C0")
    assert len(curve.peaks) == 1 and abs(curve.peaks[0][0] - 20.0) < 0.5
    fig, ax = _drawn([curve])
    markers = [line for line in ax.lines if line.get_marker() == "v"]
    assert len(markers) == 1
    assert any("Hz" in t.get_text() for t in ax.texts)
    assert "v: peak" in ax.get_title()
    plt.close(fig)


def test_unsettled_points_are_open_markers_and_named_in_the_title():
    steady = np.ones(len(FREQUENCIES_HZ), dtype=bool)
    steady[[2, 5]] = False
    fig, ax = _drawn([response_curve("ACL 5%", FREQUENCIES_HZ, RATIO, "C1", steady=steady)])
    open_markers = [line for line in ax.lines if line.get_markerfacecolor() == "white"]
    assert len(open_markers) == 1 and len(open_markers[0].get_xdata()) == 2
    assert "not steady" in ax.get_title()
    assert ax.get_title().startswith("nervous leg: intact, elastic ligaments")
    plt.close(fig)


def test_failed_points_are_left_out():
    ratio = RATIO.copy()
    ratio[3] = np.nan
    curve = response_curve("x", FREQUENCIES_HZ, ratio, "C0", steady=np.ones(len(ratio), bool))
    assert len(curve.frequency_hz) == len(FREQUENCIES_HZ) - 1 and np.isfinite(curve.ratio).all()


# ----------------------------------------------------------------------------- smoothing

#: A fibre that goes slack: a force pulse on 40 % of the run, zero elsewhere [N].
TIME_S = np.linspace(0.0, 1.0, 401)
PULSE_N = np.where((TIME_S > 0.3) & (TIME_S < 0.7),
                   850.0 * np.sin(np.pi * (TIME_S - 0.3) / 0.4) ** 2, 0.0)  # fmt: skip


def test_smoothing_over_the_whole_run_invents_or_erases_force():
    """The biases of robust LOESS over a mostly-zero series that the support version
    removes: with one robustness pass it puts about 30 N where the raw force is 0; with
    the default four (MATLAB's rloess) the bisquare weights treat the whole pulse as
    outliers and the smoothed force is 0 everywhere."""
    zero = PULSE_N == 0
    one_pass = robust_loess(TIME_S, PULSE_N, 0.3, iterations=1)
    assert np.max(np.abs(one_pass[zero])) > 10.0
    default = robust_loess(TIME_S, PULSE_N, 0.3)
    assert np.max(default) < 0.1 * PULSE_N.max()


def test_smoothing_on_the_support_keeps_zero_force_zero():
    smooth = robust_loess_on_support(TIME_S, PULSE_N, 0.3)
    assert np.all(smooth[PULSE_N == 0] == 0.0)
    assert np.all(smooth >= 0.0)


def test_peak_bias_of_the_smoothing_is_bounded_and_documented():
    """On a sin^2 pulse of 160 samples (span 0.3 of 401 = 121 points per fit) the smoothed
    peak is within 5 % of the raw 850 N; plain LOESS over the run loses more."""
    on_support = robust_loess_on_support(TIME_S, PULSE_N, 0.3).max()
    whole = robust_loess(TIME_S, PULSE_N, 0.3, iterations=1).max()
    assert abs(on_support - 850.0) / 850.0 < 0.05  # measured: 837 N, 1.5 % low
    assert on_support < 850.0  # local quadratics flatten the peak: the bias is downward
    assert abs(whole - 850.0) > abs(on_support - 850.0)  # measured: 829 N


def test_a_positive_quadratic_is_reproduced_on_its_support():
    x = np.linspace(0, 2, 101)
    y = 1.0 + (x - 1.0) ** 2
    np.testing.assert_allclose(robust_loess_on_support(x, y, 0.3), y, atol=1e-9)


def test_negative_input_is_refused():
    with pytest.raises(ValueError, match="non-negative"):
        robust_loess_on_support(TIME_S, -PULSE_N)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.floats(0.0, 1e4), min_size=3, max_size=60),
       st.floats(0.05, 1.0))  # fmt: skip
def test_support_smoothing_never_creates_force_or_negative_values(values, span):
    y = np.asarray(values)
    x = np.arange(len(y), dtype=float)
    smooth = robust_loess_on_support(x, y, span)
    assert smooth.shape == y.shape
    assert np.all(smooth[y == 0] == 0.0) and np.all(smooth >= 0.0)


def test_support_smoothing_of_subnormal_forces_does_not_overflow():
    """Subnormal forces beside 1e4 N give a subnormal residual scale: the residuals divided
    by it are infinite (bisquare weight 0), not an overflow warning."""
    y = np.array([1e-300, 5e-324, 5e-324, 5e-324, 0.5, 1e-300, 0.0, 0.5, 1e-300, 1e-300, 1e-10,
                  1.0, 1e-310, 1e-10, 1e-300, 0.5, 9999.99, 1e-10, 5e-324, 1.0, 1.0, 5e-324,
                  5e-324, 1e-300, 1.0, 0.0, 1e-310])  # fmt: skip
    smooth = robust_loess_on_support(np.arange(len(y), dtype=float), y, 0.35)
    assert np.all(np.isfinite(smooth)) and np.all(smooth >= 0.0)
    assert np.all(smooth[y == 0] == 0.0)
