"""The physiology and calibration check of a parameter set (``kneesim check``).

Runs, on one knee, the tests a knee must pass before it is tuned to the thesis and the
thesis's own calibration targets, and grades each against its target:

=====  =====================================================================================
P1     seated equilibrium at 90 deg (hip and ankle pinned, no muscle): every fibre <= 100 N,
       tibio-femoral contact <= 200 N (the leg's weight alone loads a relaxed knee)
P2     passive flexion 0-120 deg, 15 N along the tibia: ACLant near-isometric (strain within
       0.05 of its 0-deg value over 0-90 deg); ACLpos taut in extension and slack in flexion
       (strain at 90 deg at least 0.05 below that at 0); PCLant tighter at 90 deg than at 0;
       PCLpos tighter than PCLant at 0 deg; LCL and both capsule fibres slacker at 90 deg than
       at 0; no fibre above 150 N (Girgis et al. 1975; Amis and Dawkins 1991; Harner et al.
       1995)
P3     the same flexion: the contact point on the tibia moves, over 0-90 deg, no more than
       2 mm anteriorly and no more than 15 mm posteriorly of its 0-deg place (rollback)
P4a    Lachman, 25 deg, 134 N anterior: intact 3-10 mm; ACL torn at least 3 mm more
       (Daniel et al. 1985)
P4b    posterior drawer, 90 deg, 134 N posterior: intact <= 6 mm; PCL torn 5-12 mm more
       (Harner and Hoher 1998)
C1     seated ankle reaction 78.5 N +- 1 % (Granados 2015, 5.4)
C2     nervous leg, viscoelastic, ACL 10 %: peak relative amplitude at 37 +- 2 Hz (5.5.3)
C3     ACL 5 %: peak at 32 +- 2 Hz and higher than at 10 % (5.5.3)
C4     intact: no resonance peak in 5-40 Hz (5.5.4)
D1     ACL 5 %: at its peak frequency, at least 10 % above the intact knee there
=====  =====================================================================================

Also reported, per nervous-leg condition: the fraction of fibre samples whose strain rate
was above the range the strain-rate factor was fitted on (held at ``alpha(r_max)``; target
under 5 %), and the fraction below it (shortening or nearly static fibres, held at
``alpha(r_min)`` by design: Eq. 41 is fitted on loading curves); and both among the taut
fibre samples only, where the factor acts (a slack fibre carries no force whatever alpha).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from kneesim.analysis.resonance import interior_peak
from kneesim.config.scenario import Solver
from kneesim.errors import SolverFailure, one_line
from kneesim.exercises.laxity import (
    KT1000_FORCE_N,
    LACHMAN_FLEXION_DEG,
    POSTERIOR_DRAWER_FLEXION_DEG,
    LaxityBlock,
    run_laxity,
)
from kneesim.exercises.nervous_leg import (
    NervousLegSettings,
    nervous_leg_model,
    run_nervous_leg,
    table6_amplitude_m,
)
from kneesim.exercises.passive_flexion import PassiveFlexionBlock, run_passive_flexion
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.integrate import SolverOptions
from kneesim.model.kernel import FIB_FORCE, FIB_STRAIN_RATE
from kneesim.model.knee import KneeModel, resolve_strengths

MM_PER_M = 1e3
#: P1 limits [N] (physiological-targets P1).
SEATED_FIBRE_MAX_N, SEATED_CONTACT_MAX_N = 100.0, 200.0
#: P2 limits: isometry band and slackening of ACLpos [-], fibre force cap [N].
ISOMETRY_BAND, ACLPOS_SLACKENING, FLEXION_FIBRE_MAX_N = 0.05, 0.05, 150.0
#: P2/P3 flexion ranges [deg] and the protocol's compressive load [N].
FLEXION_STOP_DEG, FLEXION_CHECK_DEG, FLEXION_STEP_DEG = 120.0, 90.0, 5.0
FLEXION_LOAD_N = 15.0
#: P3 rollback limits on the tibia [mm].
ROLLBACK_ANTERIOR_MAX_MM, ROLLBACK_POSTERIOR_MAX_MM = 2.0, 15.0
#: P4 limits [mm].
LACHMAN_INTACT_MM, LACHMAN_TORN_EXTRA_MM = (3.0, 10.0), 3.0
POSTERIOR_INTACT_MAX_MM, POSTERIOR_TORN_EXTRA_MM = 6.0, (5.0, 12.0)
#: C1: the weight of the thesis's 8.0 kg system [N] and its tolerance [-].
C1_TARGET_N, C1_RTOL = 78.5, 0.01
#: C2/C3 peak frequencies and tolerance [Hz]; D1 separation [-].
C2_TARGET_HZ, C3_TARGET_HZ, PEAK_TOL_HZ = 37.0, 32.0, 2.0
D1_SEPARATION = 0.10
#: Largest fraction of fibre samples faster than the strain-rate factor's fitted range [-].
MAX_ABOVE_RANGE = 0.05
#: Nervous-leg settings of the check: viscoelastic, the L-stable integrator at its default
#: tolerances (within 1e-3 of a tight reference, and robust on stiff sets such as
#: granados2015_table5), at most 3 s per case (the steady state is reached in 0.5-2 s).
NERVOUS_LEG_METHOD = "rosenbrock23"
NERVOUS_LEG_MAX_DURATION_S = 3.0
DEFAULT_GRID_HZ = tuple(float(f) for f in np.arange(5.0, 40.5, 1.0))
#: The static tests by target id (the name a failed test is reported under).
STATIC_TESTS = {
    "P1": "seated 90 deg", "C1": "seated ankle reaction",
    "P2": "passive flexion 0-120 deg", "P3": "contact point on the tibia, 0-90 deg",
    "P4a": "Lachman 25 deg, 134 N", "P4b": "posterior drawer 90 deg, 134 N",
}  # fmt: skip
CONDITIONS = {"intact": {}, "ACL 10%": {"ACL": 0.10}, "ACL 5%": {"ACL": 0.05}}


@dataclass(frozen=True)
class TargetResult:
    """One graded target."""

    target_id: str
    test: str
    target: str
    value: str
    passed: bool
    figures: dict = field(default_factory=dict)


@dataclass(frozen=True)
class CheckReport:
    """Every graded target and the nervous-leg curves behind C2-C4 and D1."""

    parameter_set: str
    targets: tuple[TargetResult, ...]
    grid_hz: tuple[float, ...] = ()
    relative_amplitude: dict[str, list[float]] = field(default_factory=dict)
    #: per condition: fraction of fibre samples above / below the fitted rate range [-]
    strain_rate_outside: dict[str, dict[str, float]] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """Plain Python types only (JSON-ready): numpy scalars become floats, ints, bools."""
        return _plain(asdict(self))

    @property
    def all_passed(self) -> bool:
        """No target and no graded strain-rate row failed."""
        return all(row[-1] != "fail" for row in report_rows(self))


def _plain(value):
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


# ------------------------------------------------------------------------------------------
# Physiological targets
# ------------------------------------------------------------------------------------------


def check_seated(knee: KneeModel) -> tuple[TargetResult, TargetResult]:
    """P1 and C1 from the seated equilibrium at 90 deg."""
    eq = solve_seated_equilibrium(knee, resolve_strengths({}))
    fibre_max = float(np.max(eq.fibre_forces_n))
    worst = knee.fibres[int(np.argmax(eq.fibre_forces_n))].name
    contact = float(np.hypot(*eq.contact_force_n))
    p1 = TargetResult(
        "P1", "seated 90 deg, no muscle", f"fibres <= {SEATED_FIBRE_MAX_N:g} N, contact <= "
        f"{SEATED_CONTACT_MAX_N:g} N", f"max fibre {fibre_max:.1f} N ({worst}), contact "
        f"{contact:.1f} N", fibre_max <= SEATED_FIBRE_MAX_N and contact <= SEATED_CONTACT_MAX_N,
        {"fibre_force_n": dict(zip([f.name for f in knee.fibres],
                                   eq.fibre_forces_n.round(3).tolist(), strict=True)),
         "contact_force_n": contact},
    )  # fmt: skip
    ankle = float(eq.ankle_reaction_n[1])
    c1 = TargetResult("C1", "seated ankle reaction", f"{C1_TARGET_N:g} N +- {C1_RTOL:.0%}",
                      f"{ankle:.2f} N", abs(ankle - C1_TARGET_N) <= C1_RTOL * C1_TARGET_N,
                      {"ankle_reaction_n": ankle})  # fmt: skip
    return p1, c1


def check_passive_flexion(knee: KneeModel) -> tuple[TargetResult, TargetResult]:
    """P2 (bundle functions, force cap) and P3 (contact point) from one passive flexion."""
    block = PassiveFlexionBlock(stop_deg=FLEXION_STOP_DEG, step_deg=FLEXION_STEP_DEG,
                                compressive_load_n=FLEXION_LOAD_N)  # fmt: skip
    r = run_passive_flexion(knee, resolve_strengths({}), block)
    i0, i90 = r.index_of(0.0), r.index_of(FLEXION_CHECK_DEG)
    strain = {name: r.fibre_strain[:, r.fibre(name)] for name in r.fibre_names}
    acl_iso = float(np.max(np.abs(strain["ACLant"][: i90 + 1] - strain["ACLant"][i0])))
    acl_pos_drop = float(strain["ACLpos"][i0] - strain["ACLpos"][i90])
    slackening = {n: float(strain[n][i90] - strain[n][i0]) for n in ("LCL", "PSCAPmed", "PSCAPlat")}
    force_max = float(np.max(r.fibre_force_n))
    worst = r.fibre_names[int(np.argmax(np.max(r.fibre_force_n, axis=0)))]
    parts = {
        "ACLant isometric": bool(acl_iso <= ISOMETRY_BAND),
        "ACLpos slackens": bool(acl_pos_drop >= ACLPOS_SLACKENING),
        "PCLant tightens": bool(strain["PCLant"][i90] > strain["PCLant"][i0]),
        "PCLpos tighter in extension": bool(strain["PCLpos"][i0] > strain["PCLant"][i0]),
        "LCL, PSCAP slacken": bool(all(v < 0 for v in slackening.values())),
        "no fibre > 150 N": bool(force_max <= FLEXION_FIBRE_MAX_N),
    }
    failed = [k for k, ok in parts.items() if not ok]
    value = (f"ACLant range {acl_iso:.3f}; ACLpos drop {acl_pos_drop:+.3f}; PCLant "
             f"{strain['PCLant'][i0]:+.3f} -> {strain['PCLant'][i90]:+.3f}; PCLpos/PCLant at 0 "
             f"{strain['PCLpos'][i0]:+.3f}/{strain['PCLant'][i0]:+.3f}; max force "
             f"{force_max:.0f} N ({worst})" + (f"; failed: {', '.join(failed)}" if failed else ""))
    p2 = TargetResult("P2", "passive flexion 0-120 deg", "bundle functions, fibres <= 150 N",
                      value, not failed,
                      {"parts": parts, "slackening_0_to_90": slackening,
                       "aclant_range": acl_iso, "aclpos_drop": acl_pos_drop,
                       "pclant_strain_0": float(strain["PCLant"][i0]),
                       "pclpos_strain_0": float(strain["PCLpos"][i0]),
                       "max_force_n": force_max, "max_force_fibre": worst})  # fmt: skip
    x = r.contact_point_on_tibia_m[: i90 + 1, 0] * MM_PER_M
    anterior, posterior = float(np.max(x - x[0])), float(np.max(x[0] - x))
    p3 = TargetResult(
        "P3", "contact point on the tibia, 0-90 deg",
        f"<= {ROLLBACK_ANTERIOR_MAX_MM:g} mm anterior, <= {ROLLBACK_POSTERIOR_MAX_MM:g} mm "
        "posterior", f"{anterior:.1f} mm anterior, {posterior:.1f} mm posterior",
        anterior <= ROLLBACK_ANTERIOR_MAX_MM and posterior <= ROLLBACK_POSTERIOR_MAX_MM,
        {"contact_x_mm": x.round(3).tolist()},
    )  # fmt: skip
    return p2, p3


def _laxity_mm(knee: KneeModel, deficiencies: dict, flexion_deg: float, force_n: float) -> float:
    block = LaxityBlock(flexion_deg=flexion_deg, force_n=force_n,
                        compressive_load_n=FLEXION_LOAD_N)  # fmt: skip
    return run_laxity(knee, resolve_strengths(deficiencies), block).final_translation_m * MM_PER_M


def _unrestrained(target_id: str, target: str, intact_mm: float, torn: str,
                  exc: SolverFailure) -> TargetResult:
    """A laxity target whose torn knee finds no equilibrium: missed, with the intact
    knee's translation and the solver's reason (nothing restrains the torn knee)."""
    reason = f"no result: {one_line(exc)}"
    return TargetResult(target_id, STATIC_TESTS[target_id], target,
                        f"intact {intact_mm:.1f} mm, {torn}: no equilibrium ({reason})", False,
                        {"intact_mm": intact_mm, "error": reason})  # fmt: skip


def check_lachman(knee: KneeModel) -> tuple[TargetResult]:
    """P4a: the Lachman test, intact and with the ACL torn (missed, with the intact
    figure, when the torn knee finds no equilibrium)."""
    low, high = LACHMAN_INTACT_MM
    target = f"intact {low:g}-{high:g} mm; ACL torn >= +{LACHMAN_TORN_EXTRA_MM:g} mm"
    intact = _laxity_mm(knee, {}, LACHMAN_FLEXION_DEG, KT1000_FORCE_N)
    try:
        torn = _laxity_mm(knee, {"ACL": 0.0}, LACHMAN_FLEXION_DEG, KT1000_FORCE_N)
    except SolverFailure as exc:
        return (_unrestrained("P4a", target, intact, "ACL torn", exc),)
    p4a = TargetResult(
        "P4a", "Lachman 25 deg, 134 N", target,
        f"intact {intact:.1f} mm, ACL torn {torn:.1f} mm (+{torn - intact:.1f})",
        low <= intact <= high and torn - intact >= LACHMAN_TORN_EXTRA_MM,
        {"intact_mm": intact, "acl_torn_mm": torn},
    )  # fmt: skip
    return (p4a,)


def check_posterior_drawer(knee: KneeModel) -> tuple[TargetResult]:
    """P4b: the posterior drawer, intact and with the PCL torn (missed, with the intact
    figure, when the torn knee finds no equilibrium)."""
    low, high = POSTERIOR_TORN_EXTRA_MM
    target = f"intact <= {POSTERIOR_INTACT_MAX_MM:g} mm; PCL torn +{low:g}-{high:g} mm"
    intact = -_laxity_mm(knee, {}, POSTERIOR_DRAWER_FLEXION_DEG, -KT1000_FORCE_N)
    try:
        torn = -_laxity_mm(knee, {"PCL": 0.0}, POSTERIOR_DRAWER_FLEXION_DEG, -KT1000_FORCE_N)
    except SolverFailure as exc:
        return (_unrestrained("P4b", target, intact, "PCL torn", exc),)
    p4b = TargetResult(
        "P4b", "posterior drawer 90 deg, 134 N", target,
        f"intact {intact:.1f} mm, PCL torn {torn:.1f} mm (+{torn - intact:.1f})",
        intact <= POSTERIOR_INTACT_MAX_MM and low <= torn - intact <= high,
        {"intact_mm": intact, "pcl_torn_mm": torn},
    )  # fmt: skip
    return (p4b,)


def _graded_or_failed(check, knee: KneeModel, ids: tuple[str, ...]) -> list[TargetResult]:
    """``check(knee)``'s targets, or each of ``ids`` missed with the solver's reason when
    the test finds no equilibrium (e.g. nothing restrains a torn knee): the rest of the
    check still runs."""
    try:
        return list(check(knee))
    except SolverFailure as exc:
        reason = f"no result: {one_line(exc)}"
        return [TargetResult(i, STATIC_TESTS[i], "-", reason, False, {"error": reason})
                for i in ids]  # fmt: skip


def check_physiology(knee: KneeModel) -> list[TargetResult]:
    """P1-P4 and C1 (the static targets; seconds). A test without an equilibrium is
    reported as missed, with the solver's reason, not raised."""
    p1, c1 = _graded_or_failed(check_seated, knee, ("P1", "C1"))
    return [p1, *_graded_or_failed(check_passive_flexion, knee, ("P2", "P3")),
            *_graded_or_failed(check_lachman, knee, ("P4a",)),
            *_graded_or_failed(check_posterior_drawer, knee, ("P4b",)), c1]  # fmt: skip


# ------------------------------------------------------------------------------------------
# Nervous-leg targets
# ------------------------------------------------------------------------------------------


def frequency_response(
    knee: KneeModel, deficiencies: dict, grid_hz, max_duration_s: float
) -> tuple[np.ndarray, dict[str, float]]:
    """Viscoelastic relative amplitudes over ``grid_hz`` and the strain rates outside the
    fitted range (fractions of all fibre samples above and below it)."""
    strengths = resolve_strengths(deficiencies)
    eq = solve_seated_equilibrium(knee, strengths)
    method, rtol, atol = Solver(method=NERVOUS_LEG_METHOD).resolved("viscoelastic")
    options = SolverOptions(rtol=rtol, atol=atol, method=method)
    ve = knee.viscoelastic
    amplitudes = []
    counts = dict.fromkeys(("above", "below", "samples", "taut_above", "taut_below", "taut"), 0)
    for f in grid_hz:
        st = NervousLegSettings(float(f), table6_amplitude_m(f), max_duration_s=max_duration_s)
        r = run_nervous_leg(nervous_leg_model(knee, strengths, True, eq, st), eq, st, options)
        amplitudes.append(r.relative_amplitude)
        rate, taut = r.fibre[:, :, FIB_STRAIN_RATE], r.fibre[:, :, FIB_FORCE] > 0.0
        fast, slow = rate > ve.rate_max_per_s, rate < ve.rate_min_per_s
        counts["above"] += int(np.sum(fast))
        counts["below"] += int(np.sum(slow))
        counts["samples"] += rate.size
        counts["taut_above"] += int(np.sum(fast & taut))
        counts["taut_below"] += int(np.sum(slow & taut))
        counts["taut"] += int(np.sum(taut))
    n, n_taut = max(counts["samples"], 1), max(counts["taut"], 1)
    return np.array(amplitudes), {
        "above": counts["above"] / n, "below": counts["below"] / n,
        # the samples where the factor acts: a slack fibre carries no force whatever alpha is
        "taut_above": counts["taut_above"] / n_taut, "taut_below": counts["taut_below"] / n_taut,
    }  # fmt: skip


def _peak_text(peak) -> str:
    return "no interior peak" if peak is None else f"peak at {peak[0]:.1f} Hz ({peak[1]:.4f})"


def grade_frequency_responses(grid: np.ndarray, curves: dict[str, np.ndarray]) -> list:
    """C2, C3, C4 and D1 from the intact, ACL 10 % and ACL 5 % curves."""
    peaks = {label: interior_peak(grid, values) for label, values in curves.items()}
    p10, p5 = peaks["ACL 10%"], peaks["ACL 5%"]
    c2 = TargetResult("C2", "nervous leg, ACL 10 %", f"peak at {C2_TARGET_HZ:g} +- "
                      f"{PEAK_TOL_HZ:g} Hz", _peak_text(p10),
                      p10 is not None and abs(p10[0] - C2_TARGET_HZ) <= PEAK_TOL_HZ)  # fmt: skip
    c3_ok = (p5 is not None and abs(p5[0] - C3_TARGET_HZ) <= PEAK_TOL_HZ
             and (p10 is None or p5[1] > p10[1]))  # fmt: skip
    c3 = TargetResult("C3", "nervous leg, ACL 5 %", f"peak at {C3_TARGET_HZ:g} +- "
                      f"{PEAK_TOL_HZ:g} Hz, higher than ACL 10 %", _peak_text(p5), c3_ok)
    c4 = TargetResult("C4", "nervous leg, intact", "no peak in 5-40 Hz",
                      _peak_text(peaks["intact"]), peaks["intact"] is None)  # fmt: skip
    k = int(np.argmax(curves["ACL 5%"]))
    ratio = float(curves["ACL 5%"][k] / curves["intact"][k] - 1.0)
    d1 = TargetResult("D1", "nervous leg, ACL 5 % against intact", f">= {D1_SEPARATION:.0%} "
                      "above intact at the ACL 5 % peak", f"{ratio:+.1%} at {grid[k]:g} Hz",
                      ratio >= D1_SEPARATION, {"separation": ratio})  # fmt: skip
    return [c2, c3, c4, d1]


def run_check(
    knee: KneeModel,
    name: str,
    grid_hz=DEFAULT_GRID_HZ,
    max_duration_s: float = NERVOUS_LEG_MAX_DURATION_S,
    nervous_leg: bool = True,
) -> CheckReport:
    """Grade ``knee`` against every target (module docstring)."""
    targets = check_physiology(knee)
    if not nervous_leg:
        return CheckReport(name, tuple(targets))
    grid = np.asarray(grid_hz, dtype=float)
    curves, outside = {}, {}
    for label, deficiencies in CONDITIONS.items():
        curves[label], outside[label] = frequency_response(knee, deficiencies, grid,
                                                           max_duration_s)  # fmt: skip
    targets += grade_frequency_responses(grid, curves)
    return CheckReport(name, tuple(targets), tuple(grid.tolist()),
                       {k: v.tolist() for k, v in curves.items()}, outside)  # fmt: skip


# ------------------------------------------------------------------------------------------
# Reports
# ------------------------------------------------------------------------------------------


def report_rows(report: CheckReport) -> list[tuple[str, str, str, str, str]]:
    """``(id, test, target, value, result)`` rows: the targets, then per nervous-leg
    condition the strain rates above the fitted range (graded against
    :data:`MAX_ABOVE_RANGE`) and below it (reported, ``info``)."""
    rows = [(t.target_id, t.test, t.target, t.value, "PASS" if t.passed else "fail")
            for t in report.targets]  # fmt: skip
    for label, fraction in report.strain_rate_outside.items():
        above, below = fraction["above"], fraction["below"]
        rows.append(("alpha", f"strain rate above the fitted range, {label}",
                     f"< {MAX_ABOVE_RANGE:.0%} of fibre samples", f"{above:.1%}",
                     "PASS" if above < MAX_ABOVE_RANGE else "fail"))
        rows.append(("alpha", f"strain rate below the fitted range (shortening), {label}",
                     "held at alpha(r_min)", f"{below:.1%}", "info"))
        if "taut_below" in fraction:
            rows.append(("alpha", f"of the taut fibre samples: above / below the range, {label}",
                         "the samples where alpha acts",
                         f"{fraction['taut_above']:.1%} / {fraction['taut_below']:.1%}", "info"))
    return rows


def markdown_table(report: CheckReport) -> str:
    """The report as a Markdown table (the calibration tables of docs/calibration.md)."""
    lines = [f"Parameter set `{report.parameter_set}`", "",
             "| # | test | target | value | result |", "|---|---|---|---|---|"]  # fmt: skip
    lines += ["| " + " | ".join(row) + " |" for row in report_rows(report)]
    return "\n".join(lines) + "\n"


def csv_table(report: CheckReport) -> str:
    import csv
    import io

    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["target", "test", "requirement", "value", "result"])
    writer.writerows(report_rows(report))
    return buffer.getvalue()
