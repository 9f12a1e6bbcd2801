"""Constant-strain-rate stress-strain curves of human ACL from a published viscoelastic model.

Run ``python -m kneesim.parameters.generate_rate_curves OUT.csv`` to write the long-format
CSV read by :func:`kneesim.analysis.viscoelastic_fit.read_rate_curves_csv`; the shipped
``kneesim/parameters/data/acl_rate_curves.csv`` was made with the defaults, and
``acl_rate_curves_wide.csv`` with ``--rate-max 1.5 --unloading`` (see below).

Which model, and why
--------------------
The preferred source, the ACL visco-hyperelastic fit of "Visco-hyperelastic constitutive
modeling of soft tissues based on short and long-term internal variables", BioMedical
Engineering OnLine 14:29 (2015), doi:10.1186/s12938-015-0023-7, gives its constants in
Table 1 (a2 = 2.213e6 Pa, a3 = 3.879, a4 = 0.3653e6 Pa s, a5 = 0.652, tau_i = 3.77,
148.24, 10987.98 s, w_i = 0.154, 0.161, 0.682) but its functional form (the ligament free
energy and the uniaxial stress, its Eq. 24) could not be obtained in full; evaluating
those constants in a guessed form would be an invention, so that model is NOT used.

Used instead is the human-ACL anisotropic visco-hyperelastic material of the Ansys
"Mechanical APDL Technology Showcase: Example Problems" (Ansys Inc., release 2024 R2),
Example 32 (simulation of the human anterior cruciate ligament), section 32.4 "Material
Properties": both its form and its constants are published there.

* Elastic part, exponential anisotropic hyperelastic potential (``TB,AHYPER,,,,EXP``;
  Ansys Mechanical APDL Material Reference, "Anisotropic Hyperelasticity")::

      W = a1 (I1 - 3) + c1 / (2 c2) * (exp[c2 (I4 - 1)^2] - 1)

  with a1 = 1.5 MPa, c1 = 4.39056 MPa, c2 = 12.1093 (attributed there to Pena et al.),
  fibres along the loading axis, and the compressibility d = 0.001 1/MPa treated as
  incompressible. In uniaxial tension ``F = diag(lam, lam^-1/2, lam^-1/2)``, so
  ``I1 = lam^2 + 2/lam``, ``I4 = lam^2`` and the nominal (first Piola-Kirchhoff) stress is

      P0(lam) = dW/dlam = 2 a1 (lam - lam^-2) + 2 c1 lam (lam^2 - 1) exp[c2 (lam^2 - 1)^2].

* Viscous part, a two-term Prony series on the shear response (``TB,PRONY,,,,SHEAR``)
  with relative moduli alpha_1 = 0.3, alpha_2 = 0.4 and relaxation times tau_1 = 0.3 s,
  tau_2 = 9.0 s, i.e. the reduced relaxation function

      G(t) = g_inf + sum_i alpha_i exp(-t / tau_i),   g_inf = 1 - sum_i alpha_i = 0.3.

This module uses the one-dimensional quasi-linear-viscoelastic reduction of that material
(Fung's QLV: the relaxation function acting on the instantaneous uniaxial stress, Fung
1993, ch. 7), ``P(t) = int_0^t G(t - s) dP0(lam(s))/ds ds``, with the hyperelastic
constants as the instantaneous response (``G(0) = 1``). It is an approximation of the 3-D
finite-element material (which relaxes the deviatoric stress tensor), accepted here because
the thesis regression uses only ratios of curves at equal strain: ``alpha_n`` does not
change if every curve is scaled by a common factor, so the instantaneous-versus-long-term
reading of the hyperelastic constants does not affect the fitted factors.

Numerical integration: ``P = g_inf P0 + sum_i h_i`` with ``dh_i/dt = -h_i/tau_i +
alpha_i dP0/dt``, advanced by the exact recurrence for ``P0`` piecewise linear in time
(Taylor, Pister and Goudreau 1970), evaluated as a first-order recursive filter.

Strain rates and strains
------------------------
Six rates log-spaced over 0.01-0.5 1/s, strains 0-0.10. Justification:

* Lower end 0.01 1/s (1 %/s): the customary quasi-static ligament test rate (the 2015
  paper above calls its 1.2 %/s loading "near equilibrium"), so the reference curve of
  Eq. 40 - and ``alpha = 1`` - corresponds to the quasi-static force law of the knee model.
* Upper end 0.5 1/s: the rate of the source's own ACL demonstration (50 %/s). The model's
  relaxation times (0.3 s, 9 s) make it rate sensitive for ramp times of about 0.03-100 s,
  i.e. 1e-3 to 3 1/s at 10 % strain; at 0.5 1/s the factor is already within 6 % of its
  saturated value at 10 1/s, so holding alpha constant above 0.5 1/s (clipping) loses
  little, whereas the thesis cubic in the *linear* rate cannot follow the saturating
  response across more decades: fitted on 0.01-10 1/s it turns negative, on 0.01-3 1/s it
  errs by ~60 % between points. On 0.01-0.5 1/s it stays within ~8 % of the model over the
  0.01-5 1/s the knee fibres see in a 5-40 Hz vibration test (clipped above 0.5 1/s).

Wide loading curves (``acl_rate_curves_wide.csv`` of the lenhart2015 set)
--------------------------------------------------------------------------
Measured on the lenhart2015 knee (``benchmarks/strain_rates.py``, docs/strain-rate.md), the
loading fibres of the 5-40 Hz nervous-leg test reach 1.4 1/s (99th percentile of |r|,
ACL 5 %), beyond the 0.01-0.5 1/s of the default curves. The wide curves are loading ramps
at ``WIDE_N_RATES`` rates evenly spaced over 0.01-``WIDE_RATE_MAX_PER_S`` 1/s
(``--rate-max 1.5 --n-rates 12 --spacing linear``). Evenly, not log-spaced: the thesis's
cubic in the linear rate cannot follow the model's saturating, log-like factor over two
decades, and on six log-spaced rates its least-squares fit passes the points (residual RMS
0.04) but dips by 0.47 between the last two (0.55 and 1.5 1/s), where most fast samples
lie; on twelve even rates it errs by at most 0.11 anywhere in the range (at 0.1 1/s) and
dips by at most 0.04 (docs/strain-rate.md).

Load-unload cycles (``--unloading``)
------------------------------------
A vibrating fibre also shortens, on about half of the samples. ``--unloading`` writes, for
each rate ``r``, the loading branch (labelled ``+r``) and the unloading branch (labelled
``-r``) of the constant-rate load-unload cycle (0 -> 0.10 -> 0, triangular, the cyclic
protocol of ligament tests); Eq. 40 compares both with the 0.01 1/s loading curve. In this
model the unloading branch lies below the loading branch at the same |r| (hysteresis: the
cycle dissipates energy) but above the slow reference at fast rates; the unloading stress
is held at zero where the 1-D QLV would turn compressive (a slack fibre carries no force,
thesis Eqs. 35-37). The factor depends on log|r| and jumps at r = 0 (0.70 just below, 1.00
just above), which no cubic in the signed rate follows (residual RMS 0.21, errors up to
0.45, and ``alpha(0) = 1.15``, i.e. fibres 15 % stiffer than the elastic law at rest), so
the shipped sets fit loading curves only, as the thesis does, and hold the factor at
``alpha(r_min)`` for shortening fibres; these curves document what a two-branch law would
have to follow (docs/strain-rate.md).

References
----------
Ansys, Inc. (2024). Mechanical APDL Technology Showcase: Example Problems, release
    2024 R2, Example 32 (human anterior cruciate ligament), sec. 32.4 "Material
    Properties" and sec. 32.5 "Boundary Conditions and Loading".
Ansys, Inc. (2024). Mechanical APDL Material Reference, "Anisotropic Hyperelasticity"
    (exponential form) and "Viscoelasticity" (Prony series).
Fung, Y. C. (1993). Biomechanics: Mechanical Properties of Living Tissues, 2nd ed.,
    Springer, chapter 7 (quasi-linear viscoelasticity).
Taylor, R. L., Pister, K. S., Goudreau, G. L. (1970). Thermomechanical analysis of
    viscoelastic solids. Int. J. Numer. Methods Eng. 2, 45-59.
Granados, E. (2015). MS thesis, section 4.7 (use of the curves, Eqs. 40-41).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.signal import lfilter

# ---- Material constants: Ansys Technology Showcase Example 32, section 32.4 ------------
MATRIX_A1_PA = 1.5e6
"""Isotropic coefficient a1 of (I1 - 3) [Pa] (Ansys TS Ex. 32, sec. 32.4; after Pena)."""

FIBRE_C1_PA = 4.39056e6
"""Fibre stiffness c1 of the exponential I4 term [Pa] (Ansys TS Ex. 32, sec. 32.4)."""

FIBRE_C2 = 12.1093
"""Fibre exponent c2 of the exponential I4 term [-] (Ansys TS Ex. 32, sec. 32.4)."""

PRONY_RELATIVE_MODULI = (0.3, 0.4)
"""Prony relative shear moduli alpha_i^G [-] (Ansys TS Ex. 32, sec. 32.4)."""

PRONY_RELAXATION_TIMES_S = (0.3, 9.0)
"""Prony relaxation times tau_i^G [s] (Ansys TS Ex. 32, sec. 32.4)."""

LONG_TERM_FRACTION = 1.0 - sum(PRONY_RELATIVE_MODULI)
"""g_inf = G(infinity)/G(0) = 1 - sum alpha_i [-] (Prony-series definition)."""

SOURCE_DEMO_RATE_PER_S = 0.5
"""Strain rate of the source's own uniaxial ACL test, 50 %/s [1/s] (Ansys TS Ex. 32,
sec. 32.5)."""

# ---- Default test protocol (justified in the module docstring) ---------------------------
DEFAULT_RATE_MIN_PER_S = 0.01
"""Slowest (reference) strain rate, 1 %/s quasi-static [1/s]."""

DEFAULT_RATE_MAX_PER_S = SOURCE_DEMO_RATE_PER_S
"""Fastest strain rate [1/s]; see module docstring."""

WIDE_RATE_MAX_PER_S = 1.5
"""Fastest rate of the load-unload curves of the lenhart2015 set [1/s]: above the 99th
percentile of |fibre strain rate| (1.42 1/s, ACL 5 %) of the 5-40 Hz nervous-leg test on
that knee (docs/strain-rate.md)."""

WIDE_N_RATES = 12
"""Number of evenly spaced rates of the wide curves [-] (module docstring)."""

DEFAULT_N_RATES = 6
"""Number of log-spaced strain rates [-]."""

DEFAULT_STRAIN_MAX = 0.10
"""Largest engineering strain of each ramp [-]."""

DEFAULT_N_STRAINS = 41
"""Strain points per curve, 0..strain_max inclusive (step 0.0025) [-]."""

SUBSTEPS_PER_INTERVAL = 64
"""Integration sub-steps between two output strains; halving it changes the stresses by
at most about 1e-7 relative at the default rates [-]."""

CSV_HEADER = "strain_rate_per_s,strain,force_or_stress"
"""Column header expected by the multi-rate CSV reader."""


def instantaneous_stress_pa(strain: ArrayLike) -> NDArray[np.float64]:
    """Instantaneous uniaxial nominal stress ``P0`` along the fibres [Pa].

    Parameters
    ----------
    strain : array_like
        Engineering strain ``lam - 1`` [-]; the fibre term is zero in compression.

    Returns
    -------
    ndarray
        ``P0 = dW/dlam`` of the exponential anisotropic potential [Pa].
    """
    lam = 1.0 + np.asarray(strain, dtype=float)
    i4_minus_1 = lam * lam - 1.0
    matrix = 2.0 * MATRIX_A1_PA * (lam - lam**-2)
    fibre = 2.0 * FIBRE_C1_PA * lam * i4_minus_1 * np.exp(FIBRE_C2 * i4_minus_1**2)
    return matrix + np.where(i4_minus_1 > 0.0, fibre, 0.0)


def equilibrium_stress_pa(strain: ArrayLike) -> NDArray[np.float64]:
    """Fully relaxed (equilibrium) stress ``g_inf P0`` [Pa], the limit of very slow loading."""
    return LONG_TERM_FRACTION * instantaneous_stress_pa(strain)


def relaxation_function(time_s: ArrayLike) -> NDArray[np.float64]:
    """Reduced relaxation function ``G(t) = g_inf + sum alpha_i exp(-t/tau_i)`` [-]."""
    t = np.asarray(time_s, dtype=float)
    out = np.full_like(t, LONG_TERM_FRACTION)
    for alpha, tau in zip(PRONY_RELATIVE_MODULI, PRONY_RELAXATION_TIMES_S, strict=True):
        out = out + alpha * np.exp(-t / tau)
    return out


def constant_rate_stress_pa(
    strain_rate_per_s: float,
    strains: ArrayLike,
    substeps: int = SUBSTEPS_PER_INTERVAL,
) -> NDArray[np.float64]:
    """Nominal stress of a ramp from zero strain at a constant strain rate [Pa].

    Parameters
    ----------
    strain_rate_per_s : float
        Constant engineering strain rate [1/s], > 0.
    strains : array_like
        Output strains [-], strictly increasing from 0.
    substeps : int
        Integration sub-steps per output interval.

    Returns
    -------
    ndarray
        QLV stress ``P(strain)`` at the output strains [Pa].

    Raises
    ------
    ValueError
        Non-positive rate, strains not starting at 0 or not increasing, substeps < 1.
    """
    eps = np.asarray(strains, dtype=float)
    if not strain_rate_per_s > 0.0:
        raise ValueError(f"strain rate must be positive, got {strain_rate_per_s}")
    if eps.ndim != 1 or eps.size < 2 or eps[0] != 0.0 or np.any(np.diff(eps) <= 0.0):
        raise ValueError("strains must be 1-D, start at 0 and increase strictly")
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    fine = np.concatenate(
        [
            np.linspace(a, b, substeps, endpoint=False)
            for a, b in zip(eps[:-1], eps[1:], strict=True)
        ]
        + [eps[-1:]]
    )
    p0 = instantaneous_stress_pa(fine)
    dp0 = np.diff(p0, prepend=0.0)
    dt = np.diff(fine, prepend=0.0) / strain_rate_per_s
    total = LONG_TERM_FRACTION * p0
    for alpha, tau in zip(PRONY_RELATIVE_MODULI, PRONY_RELAXATION_TIMES_S, strict=True):
        total[1:] += _prony_term(alpha, tau, dt[1:], dp0[1:])
    return total[::substeps]



def _prony_term(alpha: float, tau: float, step: NDArray[np.float64],
                dp0: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """One Prony term's hereditary stress ``h_n`` [Pa] after each sub-step ``step`` [s].

    ``h_n = exp(-dt/tau) h_{n-1} + alpha tau/dt (1 - exp(-dt/tau)) dP0_n``, with ``dP0_n``
    the instantaneous stress increment of the sub-step. With equal sub-steps (every output
    interval of equal width) the recursion is a first-order linear filter.
    """
    decay = np.exp(-step / tau)
    gain = alpha * tau / step * (-np.expm1(-step / tau))
    if np.allclose(step, step[0], rtol=1e-9, atol=0.0):
        return lfilter([gain[0]], [1.0, -decay[0]], dp0)
    h = np.empty_like(step)
    acc = 0.0
    for n in range(step.size):
        acc = decay[n] * acc + gain[n] * dp0[n]
        h[n] = acc
    return h

def _qlv_stress_uniform_steps(p0: NDArray[np.float64], dt_s: float) -> NDArray[np.float64]:
    """QLV stress for ``P0`` samples a constant time step ``dt_s`` [s] apart, from rest [Pa].

    The exact recurrence of the module docstring (Taylor, Pister and Goudreau 1970) with
    ``P0`` piecewise linear in time: ``h_n = exp(-dt/tau) h_(n-1) + alpha tau/dt
    (1 - exp(-dt/tau)) (P0_n - P0_(n-1))``, ``P = g_inf P0 + sum h``.
    """
    dp0 = np.diff(p0)
    total = LONG_TERM_FRACTION * p0
    for alpha, tau in zip(PRONY_RELATIVE_MODULI, PRONY_RELAXATION_TIMES_S, strict=True):
        decay = np.exp(-dt_s / tau)
        gain = alpha * tau / dt_s * (-np.expm1(-dt_s / tau))
        total[1:] += lfilter([gain], [1.0, -decay], dp0)
    return total


def cycle_stress_pa(
    strain_rate_per_s: float,
    strains: ArrayLike,
    substeps: int = SUBSTEPS_PER_INTERVAL,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Loading and unloading branch of one triangular strain cycle at a constant rate [Pa].

    The strain rises from 0 to ``strains[-1]`` at ``+strain_rate_per_s`` and returns to 0
    at ``-strain_rate_per_s`` (the constant-rate load-unload cycle of ligament testing);
    both branches are returned at the output strains, in increasing strain. The unloading
    branch is held at zero where the QLV stress would turn compressive: a fibre carries no
    compression (the fibre law of Granados 2015, Eqs. 35-37, is zero below slack length).

    Parameters
    ----------
    strain_rate_per_s : float
        Magnitude of the strain rate on both branches [1/s], > 0.
    strains : array_like
        Output strains [-], from 0, strictly increasing and evenly spaced.
    substeps : int
        Integration sub-steps per output interval.

    Returns
    -------
    (ndarray, ndarray)
        ``(loading, unloading)`` nominal stress at the output strains [Pa]; ``loading``
        equals :func:`constant_rate_stress_pa`.

    Raises
    ------
    ValueError
        Non-positive rate, strains not from 0, not increasing or not evenly spaced,
        substeps < 1.
    """
    eps = np.asarray(strains, dtype=float)
    if not strain_rate_per_s > 0.0:
        raise ValueError(f"strain rate must be positive, got {strain_rate_per_s}")
    if eps.ndim != 1 or eps.size < 2 or eps[0] != 0.0 or np.any(np.diff(eps) <= 0.0):
        raise ValueError("strains must be 1-D, start at 0 and increase strictly")
    step = np.diff(eps)
    if not np.allclose(step, step[0], rtol=1e-9, atol=0.0):
        raise ValueError("a load-unload cycle needs evenly spaced output strains")
    if substeps < 1:
        raise ValueError("substeps must be >= 1")
    fine_up = np.linspace(0.0, eps[-1], substeps * (eps.size - 1) + 1)
    path = np.concatenate([fine_up, fine_up[-2::-1]])
    dt_s = (fine_up[1] - fine_up[0]) / strain_rate_per_s
    stress = _qlv_stress_uniform_steps(instantaneous_stress_pa(path), dt_s)
    n_up = fine_up.size
    loading = stress[:n_up][::substeps]
    unloading = np.maximum(stress[n_up - 1 :][::-1][::substeps], 0.0)
    return loading, unloading


def default_rates() -> NDArray[np.float64]:
    """The default log-spaced strain rates [1/s]."""
    return np.geomspace(DEFAULT_RATE_MIN_PER_S, DEFAULT_RATE_MAX_PER_S, DEFAULT_N_RATES)


def default_strains() -> NDArray[np.float64]:
    """The default output strains 0..0.10 [-]."""
    return np.linspace(0.0, DEFAULT_STRAIN_MAX, DEFAULT_N_STRAINS)


def generate_curves(
    rates_per_s: Sequence[float] | None = None,
    strains: ArrayLike | None = None,
    unloading: bool = False,
) -> list[tuple[float, NDArray[np.float64], NDArray[np.float64]]]:
    """Curves ``(rate [1/s], strain [-], nominal stress [Pa])``, ascending in rate.

    Without ``unloading``: one ramp from zero strain per (positive) rate. With it: for each
    rate ``r`` the loading branch (labelled ``+r``) and the unloading branch (labelled
    ``-r``) of the load-unload cycle of :func:`cycle_stress_pa`, both listed by increasing
    strain.
    """
    rates = default_rates() if rates_per_s is None else np.sort(np.asarray(rates_per_s, float))
    eps = default_strains() if strains is None else np.asarray(strains, dtype=float)
    if not unloading:
        return [(float(r), eps, constant_rate_stress_pa(float(r), eps)) for r in rates]
    curves = []
    for r in rates:
        loading, unloaded = cycle_stress_pa(float(r), eps)
        curves += [(float(r), eps, loading), (-float(r), eps, unloaded)]
    return sorted(curves, key=lambda curve: curve[0])


def _header_lines(rates: Sequence[float]) -> list[str]:
    """Comment lines documenting source, constants and rates."""
    return [
        "# Constant-strain-rate uniaxial tension of human ACL, nominal stress [Pa]",
        "# generated by kneesim.parameters.generate_rate_curves (QLV reduction, see module)",
        "# model: Ansys Mechanical APDL Technology Showcase (2024 R2), Example 32, human ACL,",
        "#   sec. 32.4 'Material Properties': exponential anisotropic",
        "#   hyperelastic W = a1(I1-3) + c1/(2c2)(exp[c2(I4-1)^2]-1) with a two-term Prony",
        "#   series; elastic constants attributed there to Pena et al.",
        f"# a1 = {MATRIX_A1_PA:g} Pa, c1 = {FIBRE_C1_PA:g} Pa, c2 = {FIBRE_C2:g}",
        f"# Prony alpha_i = {list(PRONY_RELATIVE_MODULI)}, tau_i = "
        f"{list(PRONY_RELAXATION_TIMES_S)} s, g_inf = {LONG_TERM_FRACTION:g}",
        "# uniaxial, incompressible, fibres along the load; strain = engineering strain",
        "# strain rates [1/s]: " + ", ".join(f"{r:.6g}" for r in rates),
    ] + (
        [
            "# a negative rate -r labels the unloading branch of the load-unload cycle at r",
            "#   (0 -> strain max -> 0, triangular), listed by increasing strain and held at",
            "#   zero stress where the QLV stress turns compressive (a slack fibre)",
        ]
        if any(r < 0.0 for r in rates)
        else []
    )


def write_curves_csv(
    path: str | Path, curves: Sequence[tuple[float, NDArray[np.float64], NDArray[np.float64]]]
) -> Path:
    """Write curves in the long CSV format with a ``#`` comment header; returns the path."""
    path = Path(path)
    lines = _header_lines([rate for rate, _, _ in curves]) + [CSV_HEADER]
    for rate, eps, stress in curves:
        lines += [f"{rate:.6g},{e:.6g},{s:.6g}" for e, s in zip(eps, stress, strict=True)]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def main(argv: Sequence[str] | None = None) -> int:
    """Command-line entry point: write the multi-rate ACL curves to a CSV file."""
    parser = argparse.ArgumentParser(
        prog="python -m kneesim.parameters.generate_rate_curves",
        description="Write constant-strain-rate ACL stress-strain curves (long CSV).",
    )
    parser.add_argument("out", type=Path, help="output CSV path")
    parser.add_argument("--rate-min", type=float, default=DEFAULT_RATE_MIN_PER_S, help="1/s")
    parser.add_argument("--rate-max", type=float, default=DEFAULT_RATE_MAX_PER_S, help="1/s")
    parser.add_argument("--n-rates", type=int, default=DEFAULT_N_RATES)
    parser.add_argument("--strain-max", type=float, default=DEFAULT_STRAIN_MAX)
    parser.add_argument("--n-strains", type=int, default=DEFAULT_N_STRAINS)
    parser.add_argument(
        "--spacing", choices=("log", "linear"), default="log",
        help="rates log-spaced (default) or evenly spaced between --rate-min and --rate-max",
    )
    parser.add_argument(
        "--unloading",
        action="store_true",
        help="also write the unloading branch of a load-unload cycle at each rate, "
        "labelled with the negative rate",
    )
    args = parser.parse_args(argv)
    if not 0.0 < args.rate_min < args.rate_max or args.n_rates < 2:
        parser.error("need 0 < --rate-min < --rate-max and --n-rates >= 2")
    if not args.strain_max > 0.0 or args.n_strains < 2:
        parser.error("need --strain-max > 0 and --n-strains >= 2")
    space = np.geomspace if args.spacing == "log" else np.linspace
    rates = space(args.rate_min, args.rate_max, args.n_rates)
    strains = np.linspace(0.0, args.strain_max, args.n_strains)
    curves = generate_curves(rates, strains, unloading=args.unloading)
    out = write_curves_csv(args.out, curves)
    print(f"wrote {len(curves)} curves x {len(strains)} strains to {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
