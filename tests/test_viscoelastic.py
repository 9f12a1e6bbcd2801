"""Tests of the strain-rate factor (Granados 2015, Eqs. 40-41, sec. 4.7.3) and its data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from kneesim.analysis.viscoelastic_fit import (
    RateCurve,
    curve_factor,
    fit_viscoelastic,
    fit_viscoelastic_csv,
    polynomial_coefficients,
    read_rate_curves_csv,
    split_factors,
    split_whole_ligament,
)
from kneesim.errors import KneesimUserError
from kneesim.forces.viscoelastic import (
    ViscoelasticLaw,
    factor_is_clipped,
    minimum_on_range,
    viscoelastic_factor,
    viscoelastic_factor_array,
)
from kneesim.parameters import data_path
from kneesim.parameters import generate_rate_curves as gen

COEFFS = (1.0, 0.8, -0.3, 0.05)
RATE_MIN, RATE_MAX = 0.01, 2.0
STRAINS = np.linspace(0.0, 0.1, 21)
BASE = 1e7 * STRAINS**2 + 2e5 * STRAINS  # toe-then-stiffening reference curve [Pa]
HEADER = "strain_rate_per_s,strain,force_or_stress\n"


def cubic(r: np.ndarray, c: tuple[float, ...] = COEFFS) -> np.ndarray:
    return c[0] + c[1] * r + c[2] * r**2 + c[3] * r**3


# ---- forces.viscoelastic -------------------------------------------------------------


def test_factor_inside_range_is_the_cubic() -> None:
    for r in (0.01, 0.3, 1.0, 2.0):
        got = viscoelastic_factor(r, *COEFFS, RATE_MIN, RATE_MAX)
        assert got == pytest.approx(cubic(np.array(r)), rel=1e-14)


def test_factor_is_held_at_the_range_ends() -> None:
    at_min = viscoelastic_factor(RATE_MIN, *COEFFS, RATE_MIN, RATE_MAX)
    at_max = viscoelastic_factor(RATE_MAX, *COEFFS, RATE_MIN, RATE_MAX)
    for r in (-5.0, -1e-3, 0.0, 0.005):  # unloading and slow loading
        assert viscoelastic_factor(r, *COEFFS, RATE_MIN, RATE_MAX) == at_min
    for r in (2.0001, 10.0, 1e6):
        assert viscoelastic_factor(r, *COEFFS, RATE_MIN, RATE_MAX) == at_max


def test_vectorised_twin_matches_kernel_and_reports_clipping() -> None:
    rates = np.linspace(-3.0, 5.0, 97)
    twin = viscoelastic_factor_array(rates, COEFFS, RATE_MIN, RATE_MAX)
    kernel = [viscoelastic_factor(r, *COEFFS, RATE_MIN, RATE_MAX) for r in rates]
    np.testing.assert_allclose(twin, kernel, rtol=1e-14)
    clipped = factor_is_clipped(rates, RATE_MIN, RATE_MAX)
    np.testing.assert_array_equal(clipped, (rates < RATE_MIN) | (rates > RATE_MAX))
    assert factor_is_clipped(-1.0, RATE_MIN, RATE_MAX) is True
    assert factor_is_clipped(0.5, RATE_MIN, RATE_MAX) is False


def test_law_accepts_positive_polynomial_and_evaluates() -> None:
    law = ViscoelasticLaw(np.array(COEFFS), RATE_MIN, RATE_MAX, "test")
    assert law.coefficients == COEFFS
    assert law.factor(-1.0) == pytest.approx(cubic(np.array(RATE_MIN)))
    assert law.is_clipped(3.0) is True
    assert law.minimum()[0] > 0.0
    assert viscoelastic_factor(0.7, *law.kernel_arguments()) == pytest.approx(law.factor(0.7))


def test_law_rejects_non_positive_polynomial_at_interior_extremum() -> None:
    # 100 (r - 0.3)^2 - 1e-9: negative only at r = 0.3, between grid points.
    c = (9.0 - 1e-9, -60.0, 100.0, 0.0)
    alpha_min, at = minimum_on_range(c, 0.0, 1.0)
    assert alpha_min < 0.0 and at == pytest.approx(0.3)
    with pytest.raises(ValueError, match="not positive"):
        ViscoelasticLaw(c, 0.0, 1.0, "dip")
    with pytest.raises(ValueError, match="not positive"):
        ViscoelasticLaw((0.5, -1.0, 0.0, 0.0), 0.0, 1.0, "goes negative at the end")


@pytest.mark.parametrize(
    ("coefficients", "lo", "hi", "source"),
    [((1.0, 0.0, 0.0), 0.0, 1.0, "s"), (COEFFS, 1.0, 1.0, "s"), (COEFFS, 0.0, 1.0, " ")],
)
def test_law_rejects_malformed_input(coefficients, lo, hi, source) -> None:
    with pytest.raises(ValueError):
        ViscoelasticLaw(coefficients, lo, hi, source)


# ---- Eq. 40 ----------------------------------------------------------------------------


def test_eq40_exact_factor() -> None:
    assert curve_factor(STRAINS, BASE, STRAINS, 1.7 * BASE) == pytest.approx(1.7, rel=1e-14)


def test_eq40_interpolates_onto_reference_strains_in_the_overlap() -> None:
    line = 3e6 * STRAINS  # linear, so interpolation is exact
    other_strain = np.linspace(0.02, 0.2, 37)
    got = curve_factor(STRAINS, line, other_strain, 1.7 * 3e6 * other_strain)
    assert got == pytest.approx(1.7, rel=1e-12)
    with pytest.raises(ValueError, match="overlap"):
        curve_factor(STRAINS, line, other_strain + 0.5, other_strain)


def test_eq40_noisy_data_is_close() -> None:
    rng = np.random.default_rng(7)
    noisy = 1.7 * BASE + rng.normal(0.0, 0.02 * BASE.max(), BASE.size)
    assert curve_factor(STRAINS, BASE, STRAINS, noisy) == pytest.approx(1.7, rel=0.02)


# ---- Eq. 41 ----------------------------------------------------------------------------


def test_eq41_exact_solve_recovers_cubic() -> None:
    rates = np.array([0.01, 0.3, 1.1, 2.0])
    fit = polynomial_coefficients(rates, cubic(rates))
    assert fit.method == "exact" and fit.degree == 3
    np.testing.assert_allclose(fit.coefficients, COEFFS, rtol=1e-9, atol=1e-12)


def test_eq41_least_squares_recovers_cubic_from_more_points() -> None:
    rates = np.geomspace(0.01, 2.0, 9)
    fit = polynomial_coefficients(rates, cubic(rates))
    assert fit.method == "least_squares"
    np.testing.assert_allclose(fit.coefficients, COEFFS, rtol=1e-8, atol=1e-10)
    assert fit.residual_rms < 1e-12
    noisy = cubic(rates) + np.random.default_rng(3).normal(0.0, 1e-3, rates.size)
    rough = polynomial_coefficients(rates, noisy)
    assert 0.0 < rough.residual_rms < 2e-3


def test_eq41_fewer_rates_fit_lower_degree_and_say_so() -> None:
    curves = [RateCurve(r, STRAINS, s * BASE) for r, s in ((0.01, 1.0), (0.1, 1.3), (1.0, 1.6))]
    fit = fit_viscoelastic(curves)
    assert fit.degree == 2 and fit.coefficients[3] == 0.0
    assert any("degree-2" in note for note in fit.notes)
    np.testing.assert_allclose(fit.fitted_alphas(), [1.0, 1.3, 1.6], rtol=1e-10)


def test_fit_rejects_non_positive_result() -> None:
    curves = [RateCurve(0.01, STRAINS, BASE), RateCurve(1.0, STRAINS, -0.5 * BASE)]
    with pytest.raises(ValueError, match="not positive"):
        fit_viscoelastic(curves)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    rates=st.lists(st.floats(0.01, 10.0), min_size=4, max_size=4, unique=True),
    scales=st.lists(st.floats(0.5, 3.0), min_size=4, max_size=4),
)
def test_fit_reproduces_alpha_n_at_four_rates(rates: list[float], scales: list[float]) -> None:
    r = np.sort(np.array(rates))
    assume(np.min(np.diff(r)) > 0.02 * r[-1])
    curves = [RateCurve(float(ri), STRAINS, s * BASE) for ri, s in zip(r, scales, strict=True)]
    try:
        fit = fit_viscoelastic(curves)
    except ValueError:
        assume(False)  # the exact cubic through these points dips below zero
        return
    expected = np.array(fit.alphas)
    np.testing.assert_allclose(fit.law().factor(r), expected, rtol=1e-7, atol=1e-9)
    assert fit.alphas[0] == pytest.approx(1.0)


# ---- CSV reader ------------------------------------------------------------------------


def _write(tmp_path: Path, text: str, name: str = "curves.csv") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


GOOD_ROWS = "0.01,0,0\n0.01,0.05,1\n0.01,0.1,4\n0.5,0,0\n0.5,0.05,2\n0.5,0.1,8\n"


def test_reader_skips_comments_and_groups_rates(tmp_path: Path) -> None:
    text = "# comment\n\n" + HEADER + "0.5,0,0\n# mid\n0.01,0,0\n0.5,0.1,8\n0.01,0.1,4\n"
    curves = read_rate_curves_csv(_write(tmp_path, text))
    assert [c.strain_rate_per_s for c in curves] == [0.01, 0.5]
    np.testing.assert_array_equal(curves[1].values, [0.0, 8.0])
    fit = fit_viscoelastic_csv(_write(tmp_path, HEADER + GOOD_ROWS, "good.csv"))
    assert fit.alphas == pytest.approx((1.0, 2.0))
    assert fit.degree == 1 and "good.csv" in fit.source


@pytest.mark.parametrize(
    ("text", "key_part"),
    [
        ("strain_rate_per_s,strain,stress\n0.01,0,0\n", "force_or_stress"),
        (HEADER + "0.01,0,0\n0.01,abc,1\n", "line 3, column strain"),
        (HEADER + "0.01,0,0\n0.01,0.1,nan\n", "column force_or_stress"),
        (HEADER + "0.01,0,0\n0.01,0.1,1\n", "strain_rate_per_s"),
        (HEADER + "0.01,0,0\n0.01,-0.1,1\n0.5,0,0\n0.5,0.1,1\n", "line 3, column strain"),
        (HEADER + "0.01,0,0\n0.01,0.1,1\n0.01,0.05,2\n0.5,0,0\n0.5,0.1,1\n", "line 4"),
        (HEADER + "0,0,0\n", "line 2, column strain_rate_per_s"),
        (HEADER + "0.01,0,0\n0.01,0.1\n", "line 3"),
        (HEADER + "0.01,0,0\n0.01,0.1,1\n0.5,0,0\n", "line 4"),
        ("# only comments\n\n", None),
    ],
    ids=[
        "missing-column",
        "non-numeric",
        "non-finite",
        "one-rate",
        "negative-strain",
        "non-monotone",
        "zero-rate",
        "short-line",
        "single-point-curve",
        "empty",
    ],
)
def test_reader_errors_name_the_file(tmp_path: Path, text: str, key_part: str | None) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(KneesimUserError) as info:
        fit_viscoelastic_csv(path)
    assert info.value.source == str(path)
    assert str(path) in str(info.value)
    if key_part is not None:
        assert key_part in (info.value.key or "")


def test_reader_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.csv"
    with pytest.raises(KneesimUserError, match="not found") as info:
        read_rate_curves_csv(path)
    assert info.value.source == str(path)


def test_reference_rate_choice(tmp_path: Path) -> None:
    path = _write(tmp_path, HEADER + GOOD_ROWS)
    fit = fit_viscoelastic_csv(path, reference_rate=0.5)
    assert fit.reference_rate_per_s == 0.5 and fit.alphas == pytest.approx((0.5, 1.0))
    with pytest.raises(KneesimUserError) as info:
        fit_viscoelastic_csv(path, reference_rate=0.2)
    assert info.value.key == "reference_rate" and info.value.source == str(path)


def test_csv_fit_rejects_non_positive_polynomial(tmp_path: Path) -> None:
    rows = "0.01,0,0\n0.01,0.1,4\n0.5,0,0\n0.5,0.1,-2\n"
    with pytest.raises(KneesimUserError, match="not positive") as info:
        fit_viscoelastic_csv(_write(tmp_path, HEADER + rows))
    assert info.value.key == "coefficients"


def test_summary_and_yaml_dict(tmp_path: Path) -> None:
    fit = fit_viscoelastic_csv(_write(tmp_path, HEADER + GOOD_ROWS))
    rows = fit.summary_rows()
    assert rows[0][:2] == (0.01, 1.0) and len(rows[0]) == 3
    text = str(fit)
    assert "C0 =" in text and "alpha_n" in text and "0.5" in text
    law = fit.to_yaml_dict()["viscoelastic_law"]
    assert len(law["coefficients"]) == 4 and law["rate_max_per_s"] == 0.5
    assert all(isinstance(c, float) for c in law["coefficients"])


# ---- fibre splitting (sec. 4.7.3) ------------------------------------------------------


def test_two_fibre_split_recovers_factor_and_sums_back() -> None:
    fa = np.linspace(0.0, 400.0, 50)
    fp = 0.6 * fa
    (a1,) = split_factors(fa, fp)
    assert a1 == pytest.approx(0.6, rel=1e-14)
    whole = fa + fp
    part_a, part_p = split_whole_ligament(whole, (a1,))
    np.testing.assert_allclose(part_a, fa, rtol=1e-13)
    np.testing.assert_allclose(part_p, fp, rtol=1e-13)
    noisy = fp + np.random.default_rng(1).normal(0.0, 2.0, fa.size)
    assert split_factors(fa, noisy)[0] == pytest.approx(0.6, rel=0.02)


def test_three_fibre_mcl_split() -> None:
    fa = np.abs(np.sin(np.linspace(0.0, 3.0, 40))) * 300.0
    a3, a4 = split_factors(fa, 0.4 * fa, 0.25 * fa)
    assert (a3, a4) == pytest.approx((0.4, 0.25), rel=1e-14)
    whole = np.linspace(0.0, 900.0, 7)
    parts = split_whole_ligament(whole, (a3, a4))
    np.testing.assert_allclose(sum(parts), whole, rtol=1e-14)
    np.testing.assert_allclose(parts[0], whole / 1.65, rtol=1e-14)
    with pytest.raises(ValueError):
        split_factors(np.zeros(3), np.ones(3))
    with pytest.raises(ValueError):
        split_whole_ligament(whole, (-1.5,))


# ---- generator ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_curves() -> list:
    return gen.generate_curves()


def test_stress_increases_with_strain_rate(default_curves: list) -> None:
    stresses = np.array([s for _, _, s in default_curves])
    assert np.all(np.diff(stresses[:, 1:], axis=0) > 0.0)  # every strain > 0
    assert np.all(np.diff(stresses[:, 1:], axis=1) > 0.0)  # and with strain


def test_slowest_curve_approaches_equilibrium(default_curves: list) -> None:
    eps = gen.default_strains()
    equilibrium = gen.equilibrium_stress_pa(eps)[1:]
    instantaneous = gen.instantaneous_stress_pa(eps)[1:]
    gaps = [np.max(s[1:] / equilibrium - 1.0) for _, _, s in default_curves]
    assert gaps[0] == min(gaps) and gaps[0] > 0.0  # above, and closest of the six
    # viscous offset ~ alpha_2 tau_2 r dP0/deps(0): below 1 % of the smallest stress here
    very_slow = gen.constant_rate_stress_pa(1e-6, eps)[1:]
    np.testing.assert_allclose(very_slow, equilibrium, rtol=0.01)
    very_fast = gen.constant_rate_stress_pa(1e3, eps)[1:]
    np.testing.assert_allclose(very_fast, instantaneous, rtol=0.01)
    assert gen.relaxation_function(0.0) == pytest.approx(1.0)
    assert gen.relaxation_function(1e6) == pytest.approx(gen.LONG_TERM_FRACTION)


def test_integration_is_converged() -> None:
    eps = gen.default_strains()
    fine = gen.constant_rate_stress_pa(0.1, eps)
    coarse = gen.constant_rate_stress_pa(0.1, eps, substeps=gen.SUBSTEPS_PER_INTERVAL // 2)
    np.testing.assert_allclose(coarse[1:], fine[1:], rtol=1e-6)


def test_shipped_csv_is_reproducible_and_fits(tmp_path: Path) -> None:
    shipped = data_path("acl_rate_curves.csv")
    fresh = tmp_path / "fresh.csv"
    assert gen.main([str(fresh)]) == 0
    for a, b in zip(read_rate_curves_csv(shipped), read_rate_curves_csv(fresh), strict=True):
        assert a.strain_rate_per_s == b.strain_rate_per_s
        np.testing.assert_allclose(a.values, b.values, rtol=1e-5)
    assert len(shipped.read_text(encoding="utf-8").splitlines()) < 400
    fit = fit_viscoelastic_csv(shipped)
    law = fit.law()
    assert fit.rate_min_per_s == pytest.approx(gen.DEFAULT_RATE_MIN_PER_S)
    assert fit.rate_max_per_s == pytest.approx(gen.DEFAULT_RATE_MAX_PER_S)
    # The cubic tracks the model's own factor over the knee's 0.01-5 1/s within 10 %.
    eps = gen.default_strains()
    reference = gen.constant_rate_stress_pa(gen.DEFAULT_RATE_MIN_PER_S, eps)
    for rate in np.geomspace(0.01, 5.0, 12):
        model = curve_factor(eps, reference, eps, gen.constant_rate_stress_pa(rate, eps))
        assert law.factor(rate) == pytest.approx(model, rel=0.10)


def test_reader_takes_unloading_branches_and_the_slowest_loading_reference(
    tmp_path: Path,
) -> None:
    path = tmp_path / "cycle.csv"
    rows = [(-0.5, 0.8), (0.01, 1.0), (0.5, 1.4)]
    path.write_text(
        HEADER
        + "".join(
            f"{r},{e:g},{a * b:.9g}\n" for r, a in rows for e, b in zip(STRAINS, BASE, strict=True)
        ),
        encoding="utf-8",
    )
    fit = fit_viscoelastic_csv(path)
    assert fit.reference_rate_per_s == 0.01
    assert fit.alphas == pytest.approx((0.8, 1.0, 1.4), rel=1e-8)
    assert (fit.rate_min_per_s, fit.rate_max_per_s) == (-0.5, 0.5)


def test_cycle_branches_hysteresis_and_no_compression() -> None:
    eps = gen.default_strains()
    for rate in (0.01, 0.3, 1.5):
        loading, unloading = gen.cycle_stress_pa(rate, eps)
        np.testing.assert_allclose(loading, gen.constant_rate_stress_pa(rate, eps), rtol=1e-9)
        assert unloading[-1] == pytest.approx(loading[-1], rel=1e-9)  # the turning point
        assert np.all(unloading[1:-1] < loading[1:-1])  # the cycle dissipates energy
        assert np.all(unloading >= 0.0)  # a slack fibre carries no compression
    with pytest.raises(ValueError, match="evenly spaced"):
        gen.cycle_stress_pa(0.1, np.array([0.0, 0.01, 0.03]))


WIDE_CSV = "acl_rate_curves_wide.csv"


def test_shipped_wide_csv_is_reproducible(tmp_path: Path) -> None:
    shipped = data_path(WIDE_CSV)
    fresh = tmp_path / "fresh_wide.csv"
    assert gen.main([str(fresh), "--rate-max", str(gen.WIDE_RATE_MAX_PER_S), "--unloading"]) == 0
    a_curves, b_curves = read_rate_curves_csv(shipped), read_rate_curves_csv(fresh)
    assert len(a_curves) == 2 * gen.DEFAULT_N_RATES
    for a, b in zip(a_curves, b_curves, strict=True):
        assert a.strain_rate_per_s == b.strain_rate_per_s
        np.testing.assert_allclose(a.values, b.values, rtol=1e-5)


def test_lenhart2015_law_is_the_fit_of_the_wide_curves() -> None:
    from kneesim.parameters import load_parameter_set, parameter_set_path

    params, _, _ = load_parameter_set(parameter_set_path("lenhart2015"))
    fit = fit_viscoelastic_csv(data_path(WIDE_CSV))
    ve = params.viscoelastic
    np.testing.assert_allclose(ve.coefficients, fit.coefficients, rtol=1e-12)
    assert ve.strain_rate_min_per_s == pytest.approx(fit.rate_min_per_s)
    assert ve.strain_rate_max_per_s == pytest.approx(fit.rate_max_per_s)
    assert fit.rate_max_per_s == pytest.approx(gen.WIDE_RATE_MAX_PER_S)
    assert fit.rate_min_per_s == pytest.approx(-gen.WIDE_RATE_MAX_PER_S)


def test_wide_law_is_positive_and_bounded_by_the_instantaneous_response() -> None:
    """On its whole range the factor lies between zero and the Eq. 40 factor of the
    instantaneous (infinitely fast) response against the reference: no fibre is switched
    off, pushes, or gets much stiffer than the tissue can be. The least-squares cubic
    overshoots the ceiling by 0.05 % at the range end (1.6602 against 1.6594); 1 % is
    allowed."""
    ceiling_rtol = 0.01
    law = fit_viscoelastic_csv(data_path(WIDE_CSV)).law()
    alpha_min, _ = law.minimum()
    eps = gen.default_strains()
    reference = gen.constant_rate_stress_pa(gen.DEFAULT_RATE_MIN_PER_S, eps)
    ceiling = curve_factor(eps, reference, eps, gen.instantaneous_stress_pa(eps))
    rates = np.linspace(law.rate_min_per_s, law.rate_max_per_s, 601)
    alpha = law.factor(rates)
    assert alpha_min > 0.0
    assert np.all(alpha > 0.0) and np.all(alpha <= ceiling * (1.0 + ceiling_rtol))


def test_short_nervous_leg_on_lenhart2015_stays_in_the_fitted_range() -> None:
    """10 Hz, intact, viscoelastic, Table 6 amplitude, 6 periods (2 of them the ramp):
    under 1 % of the fibre samples leave the fitted range (51.5 % with the loading-only
    0.01-0.5 1/s law; 0.0 % in a 2 s run with this one, docs/strain-rate.md)."""
    from kneesim.exercises.nervous_leg import (
        NervousLegSettings,
        nervous_leg_model,
        run_nervous_leg,
        table6_amplitude_m,
    )
    from kneesim.exercises.seated import solve_seated_equilibrium
    from kneesim.model.integrate import SolverOptions
    from kneesim.model.kernel import FIB_CLIPPED
    from kneesim.model.knee import build_knee_model, resolve_strengths
    from kneesim.parameters import load_parameter_set, parameter_set_path

    max_clipped_fraction, frequency_hz, duration_s = 0.01, 10.0, 0.65
    params, profiles, _ = load_parameter_set(parameter_set_path("lenhart2015"))
    knee = build_knee_model(params, profiles)
    strengths = resolve_strengths({})
    eq = solve_seated_equilibrium(knee, strengths)
    st = NervousLegSettings(
        frequency_hz, table6_amplitude_m(frequency_hz), max_duration_s=duration_s
    )
    options = SolverOptions(rtol=1e-3, atol=1e-6, method="rosenbrock23")
    r = run_nervous_leg(nervous_leg_model(knee, strengths, True, eq, st), eq, st, options)
    assert r.status == "ok"
    assert r.time_s[-1] == pytest.approx(6 / frequency_hz)  # whole periods only
    assert float(np.mean(r.fibre[:, :, FIB_CLIPPED])) < max_clipped_fraction
