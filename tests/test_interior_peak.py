"""The peak locator used by the calibration check (kneesim check)."""

import numpy as np
import pytest

from kneesim.analysis.resonance import interior_peak


def test_parabola_vertex_between_grid_points():
    f = np.arange(5.0, 41.0, 1.0)
    y = 1.0 - (f - 31.3) ** 2
    peak = interior_peak(f, y)
    assert peak[0] == pytest.approx(31.3)
    assert peak[1] == pytest.approx(1.0)


def test_monotone_curve_has_no_interior_peak():
    f = np.arange(5.0, 41.0, 1.0)
    assert interior_peak(f, 1.0 / f) is None
