"""The compiled integrators' building blocks: the small dense LU of the Rosenbrock step."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kneesim.solvers.rosenbrock23 import lu_factor, lu_solve


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 8), st.integers(0, 2**32 - 1))
def test_lu_solve_matches_numpy(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n)) * 10.0 ** rng.uniform(-3, 3, size=(n, 1))  # scaled rows
    a += np.eye(n) * 1e-3  # keep it comfortably non-singular
    b = rng.normal(size=n)
    lu, pivots = a.copy(), np.empty(n, dtype=np.int64)
    assert lu_factor(lu, pivots)
    x = b.copy()
    lu_solve(lu, pivots, x)
    expected = np.linalg.solve(a, b)
    np.testing.assert_allclose(a @ x, b, atol=1e-9 * np.abs(a).max() * np.abs(x).max() + 1e-12)
    np.testing.assert_allclose(x, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max())


def test_lu_needs_pivoting_and_flags_singular_matrices():
    a = np.array([[0.0, 1.0], [2.0, 3.0]])  # a zero first pivot: fails without row swaps
    lu, pivots = a.copy(), np.empty(2, dtype=np.int64)
    assert lu_factor(lu, pivots)
    x = np.array([1.0, 8.0])
    lu_solve(lu, pivots, x)
    np.testing.assert_allclose(x, [2.5, 1.0])  # by hand: y = 1, 2 x + 3 = 8
    singular = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert not lu_factor(singular.copy(), np.empty(2, dtype=np.int64))


@pytest.mark.parametrize("n", [4, 6])
def test_identity_plus_small_matrix(n):
    # W = I - h d J for a small step is close to I: the solve must return b unchanged-ish
    rng = np.random.default_rng(n)
    w = np.eye(n) - 1e-8 * rng.normal(size=(n, n))
    b = rng.normal(size=n)
    lu, pivots = w.copy(), np.empty(n, dtype=np.int64)
    assert lu_factor(lu, pivots)
    x = b.copy()
    lu_solve(lu, pivots, x)
    np.testing.assert_allclose(x, np.linalg.solve(w, b), rtol=1e-12)
