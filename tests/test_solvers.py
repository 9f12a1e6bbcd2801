"""Solver building blocks: the small dense LU of the Rosenbrock step, and the stepping root
search of the static solvers' displacement-controlled fallbacks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kneesim.solvers.bracket import march_to_root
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


def test_march_to_root_brackets_a_crossing_beyond_the_first_steps():
    # f = x - 1.3 from 0 in steps of 0.25: the sign changes between 1.25 and 1.5
    calls = []

    def f(x):
        calls.append(x)
        return x - 1.3

    assert march_to_root(f, 0.0, 0.25, 10, 1e-12) == pytest.approx(1.3, abs=1e-12)
    assert max(calls) <= 1.5  # no step beyond the bracketing one


def test_march_to_root_steps_either_way_and_gives_up_on_a_flat_residual():
    assert march_to_root(lambda x: x + 0.6, 0.0, -0.25, 10, 1e-12) == pytest.approx(-0.6)
    assert march_to_root(lambda x: 1.0, 0.0, 0.25, 10, 1e-12) is None


def test_march_to_root_returns_a_step_that_lands_on_the_root():
    # the residual touches zero at 0.5 and turns back (a flat-bottomed, non-crossing root)
    def touching(x):
        return -((x - 0.5) ** 2)

    assert march_to_root(touching, 0.0, 0.25, 10, 1e-12) == 0.5
