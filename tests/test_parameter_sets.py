"""Named parameter sets and the lenhart2015 strand-to-fibre mapping."""

import csv

import numpy as np
import pytest
import yaml

from kneesim.errors import KneesimUserError
from kneesim.exercises.base import resolve_parameter_file
from kneesim.exercises.registry import Scenario
from kneesim.exercises.seated import StaticProbe
from kneesim.model.assemble import BODY_ORDER
from kneesim.model.kernel import FIB_STRAIN
from kneesim.model.knee import FIBRE_NAMES, build_knee_model, resolve_strengths
from kneesim.parameters import (
    DEFAULT_SET_NAME,
    PARAMETER_SETS,
    data_path,
    describe_parameter_sets,
    load_parameter_set,
    parameter_set_path,
)
from kneesim.parameters.lenhart2015 import (
    LIGAMENT_CSV,
    mapped_fibres,
    mapped_patellar_tendon,
)

#: Calibration may move a reference strain by at most this much from the mapped value.
REFERENCE_STRAIN_ALLOWANCE = 0.03
#: The posterior oblique ligament's femoral origin after LaPrade et al. 2007 (J Bone Joint
#: Surg Am 89:2000), Table 5 frame [m] (docs/calibration.md): MCLoblq's femoral insertion is
#: calibrated on the line between the mapped lenhart2015 point and this one.
LAPRADE_POL_FEMUR_M = (-0.0289, 0.0404)
#: Insertions calibrated within the span of their bundle's strand end points, by fibre:
#: "a" the femoral end, "b" the tibial one (docs/calibration.md;
#: benchmarks/calibration/scan_insertions.py).
WITHIN_STRAND_SPAN = {"ACLant": "ab", "PCLant": "ab", "PCLpos": "b"}


@pytest.mark.parametrize("name", sorted(PARAMETER_SETS))
def test_every_named_set_loads_and_says_what_it_is(name):
    params, profiles, path = load_parameter_set(parameter_set_path(name))
    assert params.name == name
    assert params.description
    assert set(FIBRE_NAMES) <= set(params.ligaments.fibres)
    build_knee_model(params, profiles)


def test_default_set_is_listed_once():
    listed = describe_parameter_sets()
    assert [n for n, _, default in listed if default] == [DEFAULT_SET_NAME]


def test_scenario_names_a_set(tmp_path):
    scenario = Scenario.model_validate({"parameters": {"set": "lenhart2015"}})
    path = resolve_parameter_file(scenario, tmp_path / "s.yaml")
    assert path == data_path(PARAMETER_SETS["lenhart2015"])


def test_unknown_set_is_a_user_error_naming_the_known_ones(tmp_path):
    scenario = Scenario.model_validate({"parameters": {"set": "no_such_knee"}})
    with pytest.raises(KneesimUserError, match="lenhart2015") as info:
        resolve_parameter_file(scenario, tmp_path / "s.yaml")
    assert info.value.key == "parameters.set"


def test_set_and_file_together_are_rejected():
    with pytest.raises(ValueError, match="not both"):
        Scenario.model_validate({"parameters": {"set": "lenhart2015", "file": "k.yaml"}})


# ------------------------------------------------------------------------------------------
# The lenhart2015 mapping
# ------------------------------------------------------------------------------------------


def _strands(bundle):
    with open(data_path(LIGAMENT_CSV), newline="", encoding="utf-8") as handle:
        return [r for r in csv.DictReader(handle) if r["bundle"] == bundle]


def test_bundle_mean_by_hand():
    # ACLam: six strands of 820 N/strain; the fibre is their mean end points and summed k.
    strands = _strands("ACLam")
    assert len(strands) == 6
    fibre = mapped_fibres()["ACLant"]
    femoral = np.mean([[float(r["ax_m"]), float(r["ay_m"])] for r in strands], axis=0)
    assert fibre.proximal_m == pytest.approx(tuple(femoral), abs=1e-12)
    assert fibre.stiffness_n == pytest.approx(6 * 820.0)
    strains = [float(r["strain_at_default_pose_3d"]) for r in strands]
    assert fibre.reference_strain == pytest.approx(sum(strains) / 6)


def test_capsule_is_split_by_side():
    fibres = mapped_fibres()
    medial, lateral = fibres["PSCAPmed"], fibres["PSCAPlat"]
    assert len(medial.strands) == len(lateral.strands) == 4
    z = {r["strand"]: float(r["az_m"]) for r in _strands("pCAP")}
    assert all(z[s] < 0 for s in medial.strands) and all(z[s] > 0 for s in lateral.strands)


def test_shipped_lenhart_set_is_the_mapping():
    """Insertions and stiffnesses exactly; reference strains within the calibration allowance."""
    raw = yaml.safe_load(data_path(PARAMETER_SETS["lenhart2015"]).read_text(encoding="utf-8"))
    for name, mapped in mapped_fibres().items():
        shipped = raw["ligaments"]["fibres"][name]
        if name == "MCLoblq":
            _assert_between(shipped["femur_m"], mapped.proximal_m, LAPRADE_POL_FEMUR_M)
        elif "a" in WITHIN_STRAND_SPAN.get(name, ""):
            _assert_within_strand_span(shipped["femur_m"], mapped.bundle, "a")
        else:
            assert shipped["femur_m"] == pytest.approx(list(mapped.proximal_m), abs=5e-6)
        if "b" in WITHIN_STRAND_SPAN.get(name, ""):
            _assert_within_strand_span(shipped["tibia_m"], mapped.bundle, "b")
        else:
            assert shipped["tibia_m"] == pytest.approx(list(mapped.distal_m), abs=5e-6)
        assert shipped["stiffness_n"] == pytest.approx(mapped.stiffness_n)
        assert shipped["bundle"] == mapped.bundle
        shift = shipped["reference_strain"] - mapped.reference_strain
        assert abs(shift) <= REFERENCE_STRAIN_ALLOWANCE + 1e-4, name
    tendon = mapped_patellar_tendon()
    assert raw["patellar_tendon"]["tibia_m"] == pytest.approx(list(tendon.distal_m), abs=5e-6)
    assert raw["patella"]["apex_m"] == pytest.approx(list(tendon.proximal_m), abs=5e-6)
    assert raw["patellar_tendon"]["slack_length_m"] == pytest.approx(tendon.slack_length_m,
                                                                     abs=5e-6)


def _assert_within_strand_span(point, bundle: str, end: str) -> None:
    """Each coordinate of ``point`` lies within the range of the bundle's strand end
    points (``end`` "a": femoral, "b": tibial), so the fibre stays on its footprint."""
    xy = np.array([[float(r[f"{end}x_m"]), float(r[f"{end}y_m"])] for r in _strands(bundle)])
    assert np.all(xy.min(axis=0) <= point) and np.all(point <= xy.max(axis=0)), (point, bundle)


def _assert_between(point, start, end, tol_m=5e-6):
    """``point`` lies on the segment from ``start`` to ``end`` (within ``tol_m`` [m])."""
    p, a, b = (np.asarray(v, dtype=float) for v in (point, start, end))
    along = float((p - a) @ (b - a) / ((b - a) @ (b - a)))
    assert 0.0 <= along <= 1.0
    assert np.hypot(*(p - (a + along * (b - a)))) <= tol_m


def test_each_fibre_has_its_reference_strain_at_the_default_pose():
    """At full extension (frames coincident) the kernel's strain is the set's reference."""
    params, profiles, _ = load_parameter_set(parameter_set_path("lenhart2015"))
    knee = build_knee_model(params, profiles)
    probe = StaticProbe(knee, resolve_strengths({}))
    scratch = probe.evaluate({b: np.zeros(3) for b in BODY_ORDER})
    expected = [params.ligaments.fibres[n].reference_strain for n in FIBRE_NAMES]
    assert scratch.fibre[:, FIB_STRAIN] == pytest.approx(expected, abs=1e-12)
