"""The default knee behaves like a knee: physiological targets P1-P4 (docs/physiology.md).

Asserted as properties of the default parameter set.
"""

import json
import subprocess
import sys

import pytest

from kneesim.study.check import check_physiology

#: P2's force cap [N] (physiological-targets.md).
FLEXION_FORCE_MAX_N = 150.0


@pytest.fixture(scope="module")
def targets(knee):
    return {t.target_id: t for t in check_physiology(knee)}


def test_p1_seated_knee_is_not_clamped(targets):
    p1 = targets["P1"]
    assert p1.passed, p1.value
    assert max(p1.figures["fibre_force_n"].values()) <= 100.0
    assert p1.figures["contact_force_n"] <= 200.0


def test_p2_bundle_functions(targets):
    p2 = targets["P2"]
    assert p2.passed, p2.value
    parts = p2.figures["parts"]
    assert parts["ACLant isometric"]
    assert parts["ACLpos slackens"]
    assert parts["PCLant tightens"]
    assert parts["LCL, PSCAP slacken"]
    # the posteromedial bundle the tighter of the two at full extension
    assert p2.figures["pclpos_strain_0"] > p2.figures["pclant_strain_0"]
    assert p2.figures["max_force_n"] <= FLEXION_FORCE_MAX_N


def test_p3_contact_rolls_back_within_bounds(targets):
    assert targets["P3"].passed, targets["P3"].value


def test_p4a_lachman(targets):
    p4a = targets["P4a"]
    assert p4a.passed, p4a.value
    assert 3.0 <= p4a.figures["intact_mm"] <= 10.0
    assert p4a.figures["acl_torn_mm"] - p4a.figures["intact_mm"] >= 3.0


def test_p4b_posterior_drawer(targets):
    p4b = targets["P4b"]
    assert p4b.passed, p4b.value
    assert p4b.figures["intact_mm"] <= 6.0
    assert 5.0 <= p4b.figures["pcl_torn_mm"] - p4b.figures["intact_mm"] <= 12.0


def test_c1_ankle_reaction(targets):
    assert targets["C1"].passed, targets["C1"].value


@pytest.mark.slow
def test_check_command_writes_every_target(tmp_path):
    out = tmp_path / "check.json"
    proc = subprocess.run(
        [sys.executable, "-m", "kneesim", "check", "--static-only", "-o", str(out)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode in (0, 1), proc.stderr
    report = json.loads(out.read_text())
    ids = [t["target_id"] for t in report["targets"]]
    assert ids == ["P1", "P2", "P3", "P4a", "P4b", "C1"]
    # exit code 1 exactly when a target is missed
    assert (proc.returncode == 1) == (not all(t["passed"] for t in report["targets"]))
    assert "P4a" in proc.stdout


def test_check_rejects_an_unknown_report_format(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "kneesim", "check", "--static-only", "-o", str(tmp_path / "x.txt")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    assert ".json, .md or .csv" in proc.stderr


def test_a_test_without_equilibrium_is_reported_missed_not_raised(monkeypatch):
    """A laxity test that finds no equilibrium (nothing restrains a torn knee) is graded
    as missed with the solver's reason, and the other targets are still graded."""
    from kneesim.errors import SolverFailure
    from kneesim.study import check

    def graded(*ids):
        return lambda knee: tuple(check.TargetResult(i, "t", "x", "ok", True) for i in ids)

    def unrestrained(knee):
        raise SolverFailure("laxity test: no tibial equilibrium at 90.00 deg flexion")

    monkeypatch.setattr(check, "check_seated", graded("P1", "C1"))
    monkeypatch.setattr(check, "check_passive_flexion", graded("P2", "P3"))
    monkeypatch.setattr(check, "check_lachman", graded("P4a"))
    monkeypatch.setattr(check, "check_posterior_drawer", unrestrained)
    results = {t.target_id: t for t in check.check_physiology(knee=None)}
    assert list(results) == ["P1", "P2", "P3", "P4a", "P4b", "C1"]
    assert not results["P4b"].passed
    assert "no tibial equilibrium" in results["P4b"].value
    assert results["P4b"].test == check.STATIC_TESTS["P4b"]
    assert all(results[i].passed for i in ("P1", "P2", "P3", "P4a", "C1"))


def test_strain_rates_outside_the_fitted_range_are_counted_among_all_and_taut_fibres(knee):
    """The check reports the share of fibre samples outside the strain-rate factor's fitted
    range, of all samples and of the taut ones (where the factor acts); in a vibrated knee
    taut fibres also shorten, half of each cycle, below the loading range."""
    from kneesim.study.check import CheckReport, frequency_response, report_rows

    amplitudes, fractions = frequency_response(knee, {"ACL": 0.05}, [40.0], max_duration_s=0.5)
    assert amplitudes.shape == (1,) and 0.3 < amplitudes[0] < 1.0
    assert set(fractions) == {"above", "below", "taut_above", "taut_below"}
    assert all(0.0 <= v <= 1.0 for v in fractions.values())
    assert fractions["taut_below"] > 0.1
    rows = report_rows(CheckReport("x", (), (40.0,), {"ACL 5%": amplitudes.tolist()},
                                   {"ACL 5%": fractions}))  # fmt: skip
    assert [r[1] for r in rows if r[0] == "alpha"][-1].startswith("of the taut fibre samples")


def test_an_unrestrained_torn_knee_keeps_the_intact_figure(monkeypatch):
    """When the PCL-torn (or ACL-torn) knee finds no equilibrium, P4b (P4a) is missed with
    the intact knee's translation still reported."""
    from kneesim.errors import SolverFailure
    from kneesim.study import check

    def laxity(knee, deficiencies, flexion_deg, force_n):
        if deficiencies:
            raise SolverFailure("laxity test: no tibial equilibrium at 90.00 deg flexion")
        return -4.5 if force_n < 0 else 4.0

    monkeypatch.setattr(check, "_laxity_mm", laxity)
    (p4b,) = check.check_posterior_drawer(knee=None)
    (p4a,) = check.check_lachman(knee=None)
    for result, intact in ((p4b, 4.5), (p4a, 4.0)):
        assert not result.passed
        assert result.figures["intact_mm"] == intact
        assert f"intact {intact:.1f} mm" in result.value
        assert "no tibial equilibrium" in result.value
