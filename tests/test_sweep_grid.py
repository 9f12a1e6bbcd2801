"""Sweep scenario schema, grid resolution, case hashes and resonance peaks (fast units)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import find_peaks

from kneesim.analysis.resonance import find_resonances, prominent_peaks, quadratic_vertex
from kneesim.errors import KneesimUserError
from kneesim.model.knee import FIBRE_NAMES
from kneesim.study import hashing
from kneesim.study.grid import build_grid, parse_frequencies
from kneesim.study.schema import (
    SweepScenario,
    condition_label,
    is_sweep_file,
    load_sweep_scenario,
    parse_strengths,
    sweep_from_mapping,
    with_overrides,
)

ROOT = Path(__file__).resolve().parent.parent
THESIS = sorted((ROOT / "scenarios" / "thesis").glob("*.yaml"))


def test_frequency_lists_and_ranges():
    assert parse_frequencies("5,10,20") == [5.0, 10.0, 20.0]
    table6 = parse_frequencies("20:40:2.5")
    assert table6 == [20.0, 22.5, 25.0, 27.5, 30.0, 32.5, 35.0, 37.5, 40.0]
    assert parse_frequencies("5:6:0.1")[-1] == 6.0  # round-off does not drop the stop
    for bad in ("5:40", "a,b", "40:5:1", "0,5", "5:40:0"):
        with pytest.raises(KneesimUserError, match="--frequencies"):
            parse_frequencies(bad)


def test_strengths_accept_fractions_percent_and_lists():
    assert parse_strengths(["0.05", "50%,0"]) == [0.05, 0.5, 0.0]
    with pytest.raises(KneesimUserError, match="--strength"):
        parse_strengths(["1.5"])


def test_labels():
    assert condition_label({}) == "intact"
    assert condition_label({"ACL": 0.05}) == "ACL 5%"
    assert condition_label({"PCL": 0.0, "MCL": 0.5}) == "PCL torn, MCL 50%"


def test_schema_rejects_unknown_keys_and_grid_keys_outside_sweep():
    with pytest.raises(KneesimUserError, match=r"f\.yaml: sweep\.modles"):
        sweep_from_mapping({"sweep": {"modles": ["elastic"]}}, "f.yaml")
    with pytest.raises(KneesimUserError, match="sweep.models"):
        sweep_from_mapping({"ligament_model": "elastic", "sweep": {}}, "f.yaml")
    with pytest.raises(KneesimUserError, match="conditions"):
        sweep_from_mapping({"deficiencies": {"ACL": 0.1}, "sweep": {}}, "f.yaml")
    with pytest.raises(KneesimUserError, match="unknown ligament"):
        sweep_from_mapping({"sweep": {"conditions": [{"deficiencies": {"ACX": 0}}]}}, "f")


def test_overrides_make_the_ligament_strength_product():
    sc = with_overrides(SweepScenario(), "cli", ligaments=["ACL", "PCL"], strengths=["0.5,0"],
                        frequencies_hz=[10.0, 20.0], models="elastic")  # fmt: skip
    labels = [c.label for c in sc.sweep.conditions]
    assert labels == ["ACL 50%", "ACL torn", "PCL 50%", "PCL torn"]
    assert sc.excitation.frequencies_hz == [10.0, 20.0]
    assert sc.sweep.models == ["elastic"]
    with pytest.raises(KneesimUserError, match="together"):
        with_overrides(SweepScenario(), "cli", ligaments=["ACL"])


def test_grid_order_reference_and_hashes():
    sc = with_overrides(SweepScenario(), "cli", ligaments=["ACL"], strengths=["5%"],
                        frequencies_hz=[20.0, 30.0])  # fmt: skip
    grid = build_grid(sc, "cli")
    assert [c.label for c in grid.conditions] == ["intact", "ACL 5%"]
    assert grid.models == ("elastic", "viscoelastic")
    assert len(grid.cases) == 2 * 2 * 2
    case = grid.case_at(1, 1, 0)
    assert (case.condition_index, case.model, case.settings.frequency_hz) == (1, "viscoelastic",
                                                                               20.0)  # fmt: skip
    acl = FIBRE_NAMES.index("ACLant")
    assert grid.conditions[1].strengths[acl] == 0.05
    assert len({c.hash for c in grid.cases}) == len(grid.cases)
    again = build_grid(sc, "cli")
    assert [c.hash for c in again.cases] == [c.hash for c in grid.cases]
    other = build_grid(sc.model_copy(update={"output": sc.output.model_copy(
        update={"save_histories": True})}), "cli")  # fmt: skip
    assert other.cases[0].hash != grid.cases[0].hash


def test_hashes_change_with_the_code(monkeypatch):
    # --resume never reuses results of other code, even without a version bump
    sc = with_overrides(SweepScenario(), "cli", ligaments=["ACL"], strengths=["5%"],
                        frequencies_hz=[20.0])  # fmt: skip
    before = [c.hash for c in build_grid(sc, "cli").cases]
    monkeypatch.setattr(hashing, "package_digest", lambda: "edited-source")
    after = [c.hash for c in build_grid(sc, "cli").cases]
    assert not set(before) & set(after)


def test_duplicate_conditions_are_rejected():
    sc = sweep_from_mapping({"sweep": {"conditions": [{"deficiencies": {"ACL": 0.5}},
                                                      {"name": "half ACL",
                                                       "deficiencies": {"ACL": "50%"}}]}},
                            "f.yaml")  # fmt: skip
    with pytest.raises(KneesimUserError, match="same knee"):
        build_grid(sc, "f.yaml")


def test_run_scenario_files_become_one_condition_sweeps(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("exercise: nervous_leg\nligament_model: elastic\ndeficiencies: {PCL: 0}\n"
                    "output: {path: results/run.h5}\n")  # fmt: skip
    assert not is_sweep_file(path)
    sc, _ = load_sweep_scenario(path)
    assert sc.sweep.models == ["elastic"]
    assert [c.label for c in sc.sweep.conditions] == ["PCL torn"]
    assert sc.output.path == (tmp_path / "results" / "sweep.h5").as_posix()  # beside the file


@pytest.mark.parametrize("path", THESIS, ids=[p.stem for p in THESIS])
def test_thesis_scenarios_validate(path):
    assert is_sweep_file(path)
    sc, _ = load_sweep_scenario(path)
    grid = build_grid(sc, path)
    assert len(grid.frequencies_hz) == 12  # thesis Table 6
    assert grid.amplitudes_m[0] == pytest.approx(0.025)


def test_full_grid_is_the_192_case_thesis_grid():
    sc, _ = load_sweep_scenario(ROOT / "scenarios" / "thesis" / "full_grid.yaml")
    assert len(build_grid(sc, "full_grid.yaml").cases) == 8 * 2 * 12


# ---------------------------------------------------------------------- resonance peaks


def test_quadratic_vertex_is_exact_for_a_parabola_on_an_uneven_grid():
    f = np.array([30.0, 32.5, 37.5])
    r = 0.9 - 0.01 * (f - 33.7) ** 2
    fv, rv = quadratic_vertex(f, r)
    assert fv == pytest.approx(33.7, abs=1e-12)
    assert rv == pytest.approx(0.9, abs=1e-12)


def test_peaks_are_located_between_grid_points():
    f = np.array([5, 10, 15, 20, 22.5, 25, 27.5, 30, 32.5, 35, 37.5, 40.0])
    true_f, width = 30.9, 3.0
    r = 0.42 + 0.05 / (1 + ((f - true_f) / width) ** 2)  # a Lorentzian resonance
    (peak,) = find_resonances(f, r)
    assert not peak.at_edge
    assert peak.grid_frequency_hz == 30.0
    assert abs(peak.frequency_hz - true_f) < 0.5  # the grid alone is 0.9 Hz off
    assert peak.height >= peak.grid_height


@settings(max_examples=500, deadline=None)
@given(values=st.lists(st.integers(0, 6), min_size=0, max_size=30),
       min_prominence=st.sampled_from([0.0, 0.5, 1.0, 2.5]))  # fmt: skip
def test_prominent_peaks_are_scipy_s(values, min_prominence):
    """The peaks and prominences are those of ``scipy.signal.find_peaks`` (small integers,
    so flat tops, equal neighbours and ties of the bases all occur)."""
    r = np.array(values, dtype=float)
    expected, props = find_peaks(r, prominence=min_prominence)
    indices, prominences = prominent_peaks(r, min_prominence)
    np.testing.assert_array_equal(indices, expected)
    np.testing.assert_array_equal(prominences, props["prominences"])


def test_monotone_response_has_only_an_edge_maximum_and_nan_is_dropped():
    f = np.array([5.0, 10.0, 20.0, 40.0])
    peaks = find_resonances(f, np.array([0.43, 0.42, np.nan, 0.41]))
    assert len(peaks) == 1 and peaks[0].at_edge and peaks[0].frequency_hz == 5.0
    assert find_resonances(f, np.array([0.5, 0.5005, 0.5, 0.5])) == []  # below prominence


def test_paired_and_combined_conditions_resolve_into_the_grid():
    sc = with_overrides(SweepScenario(), "cli", pairs=[("ACL", ["0.1,0.05"]), ("PCL", ["0"])],
                        conditions=[{"ACL": 0.05, "MCL": 0.0}], frequencies_hz=[20.0],
                        models="elastic")  # fmt: skip
    grid = build_grid(sc, "cli")
    labels = [c.label for c in grid.conditions]
    assert labels == ["intact", "ACL 10%", "ACL 5%", "PCL torn", "ACL 5%, MCL torn"]
    combined = dict(zip(FIBRE_NAMES, grid.conditions[-1].strengths, strict=True))
    assert combined["ACLant"] == combined["ACLpos"] == 0.05
    assert combined["MCLant"] == combined["MCLdeep"] == combined["MCLoblq"] == 0.0
    assert combined["PCLant"] == combined["LCL"] == 1.0
    assert len({c.hash for c in grid.conditions}) == len(labels)


def test_a_parameter_setting_changes_every_case_hash():
    """--set of a knee parameter gives other hashes, so --resume never reuses those cases."""
    base = with_overrides(SweepScenario(), "cli", frequencies_hz=[20.0], models="elastic")
    stiffer = with_overrides(SweepScenario(), "cli", frequencies_hz=[20.0], models="elastic",
                             settings=[("contact.tibiofemoral.stiffness_n_per_m2", 8e7)])
    assert stiffer.parameters.overrides == {"contact.tibiofemoral.stiffness_n_per_m2": 8e7}
    a, b = build_grid(base, "cli"), build_grid(stiffer, "cli")
    assert not {c.hash for c in a.cases} & {c.hash for c in b.cases}
