"""What the calibration of the default knee rests on (docs/calibration.md, "The trade-offs").

* In the posterior drawer at 90 deg the MCLoblq fibre is the only restraint left once the
  PCL is torn: without it the tibia finds no equilibrium (why its femoral insertion sets
  P4b).
* The scan of MCLoblq's femoral insertion runs on the documented line, from the mapped
  lenhart2015 insertion to the LaPrade et al. 2007 origin of the posterior oblique ligament,
  and the shipped insertion lies on it.
* The nervous-leg femur mode is set by the tibio-femoral contact: its frequency grows about
  as the cube root of the contact stiffness (area law F = k A on a curved profile, A ~
  delta^(3/2), so dF/d(delta) ~ k^(2/3) F^(1/3)), which is why the thesis's 32-37 Hz lie
  below what cartilage in the published range allows.
* A compliant hip cannot lower that mode: freeing the hip vertically (the lumped model of
  ``benchmarks/calibration/hip_compliance.py``) leaves the pinned frequency between the two
  new modes (Rayleigh's interlacing), and a heavy upper body gives the pin back.
"""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from kneesim.errors import SolverFailure
from kneesim.exercises.laxity import (
    KT1000_FORCE_N,
    POSTERIOR_DRAWER_FLEXION_DEG,
    LaxityBlock,
    run_laxity,
)
from kneesim.exercises.nervous_leg import nervous_leg_modes
from kneesim.exercises.seated import solve_seated_equilibrium
from kneesim.model.knee import build_knee_model, resolve_strengths
from kneesim.parameters import load_parameter_set
from kneesim.parameters.lenhart2015 import mapped_fibres
from kneesim.study.check import FLEXION_LOAD_N

ROOT = Path(__file__).resolve().parents[1]
#: Contact stiffness range of the calibration [N/m^2] (docs/calibration.md).
CONTACT_LOW_N_PER_M2, CONTACT_HIGH_N_PER_M2 = 0.6e8, 4.0e8
#: Band of the femur mode's log-log slope against contact stiffness [-] about the area
#: law's 1/3 (the ligaments in parallel pull it below, the preload's change either way).
CUBE_ROOT_SLOPE_BAND = (0.25, 0.40)


def _calibration_script(name="scan_mcloblq"):
    """A script of benchmarks/calibration, imported as a module."""
    path = ROOT / "benchmarks" / "calibration" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _drawer(knee, deficiencies):
    block = LaxityBlock(flexion_deg=POSTERIOR_DRAWER_FLEXION_DEG, force_n=-KT1000_FORCE_N,
                        compressive_load_n=FLEXION_LOAD_N)  # fmt: skip
    return run_laxity(knee, resolve_strengths(deficiencies), block)


def test_pcl_torn_drawer_is_held_by_mcloblq_alone(knee):
    held = _drawer(knee, {"PCL": 0.0})
    assert -held.final_translation_m > 0.0  # posterior, and restrained
    with pytest.raises(SolverFailure, match="no tibial equilibrium"):
        _drawer(knee, {"PCL": 0.0, "MCLoblq": 0.0})


def test_scan_line_runs_from_the_mapped_insertion_to_the_laprade_origin():
    scan = _calibration_script()
    params, _, _ = load_parameter_set()
    shipped = params.ligaments.fibres["MCLoblq"].femur_m
    np.testing.assert_allclose(scan.insertion_at(scan.SHIPPED_SHIFT_MM), shipped, atol=1e-9)
    length_mm = float(np.hypot(*(scan.LAPRADE_FEMUR_M - scan.LENHART_FEMUR_M))) * 1e3
    assert length_mm == pytest.approx(22.15, abs=0.05)
    np.testing.assert_allclose(scan.insertion_at(0.0), scan.LENHART_FEMUR_M, atol=1e-9)
    np.testing.assert_allclose(scan.insertion_at(length_mm), scan.LAPRADE_FEMUR_M, atol=1e-6)
    # proximal (+y) and slightly posterior (-x)
    step = np.subtract(scan.insertion_at(4.0), scan.LENHART_FEMUR_M)
    assert step[1] > 0.0 > step[0]


def _femur_mode_hz(contact_n_per_m2: float) -> float:
    params, profiles, _ = load_parameter_set(
        overrides={"contact.tibiofemoral.stiffness_n_per_m2": contact_n_per_m2})
    knee = build_knee_model(params, profiles)
    strengths = resolve_strengths({"ACL": 0.05})
    eq = solve_seated_equilibrium(knee, strengths)
    modes = nervous_leg_modes(knee, strengths, False, eq).oscillatory_modes
    femur = [m for m in modes if max(m.shape, key=m.shape.get).startswith("femur")]
    return femur[0].natural_frequency_hz


def test_femur_mode_grows_as_the_cube_root_of_contact_stiffness():
    low, high = _femur_mode_hz(CONTACT_LOW_N_PER_M2), _femur_mode_hz(CONTACT_HIGH_N_PER_M2)
    slope = np.log(high / low) / np.log(CONTACT_HIGH_N_PER_M2 / CONTACT_LOW_N_PER_M2)
    assert CUBE_ROOT_SLOPE_BAND[0] <= slope <= CUBE_ROOT_SLOPE_BAND[1]
    # C3's 32 +- 2 Hz lies below the whole range: the softest cartilage is above 34 Hz
    assert low > 34.0


@pytest.mark.parametrize("fibre", ["ACLant", "PCLant", "PCLpos"])
def test_insertion_scan_starts_at_the_strand_means_and_ships_within_their_span(fibre):
    path = ROOT / "benchmarks" / "calibration" / "scan_insertions.py"
    spec = importlib.util.spec_from_file_location("scan_insertions", path)
    scan = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(scan)
    params, _, _ = load_parameter_set()
    shipped = params.ligaments.fibres[fibre]
    (femur_shift, tibia_shift) = scan.SHIPPED_SHIFTS_MM[fibre]
    # to the 10 um of the mapping's printed rows, which an unshifted end keeps
    np.testing.assert_allclose(scan.shifted(fibre, "a", femur_shift), shipped.femur_m, atol=5e-6)
    np.testing.assert_allclose(scan.shifted(fibre, "b", tibia_shift), shipped.tibia_m, atol=5e-6)
    assert scan.within_span(fibre, "a", shipped.femur_m)
    assert scan.within_span(fibre, "b", shipped.tibia_m)
    mapped = mapped_fibres()[fibre]
    np.testing.assert_allclose(scan.shifted(fibre, "a", (0.0, 0.0)), mapped.proximal_m, atol=1e-6)
    np.testing.assert_allclose(scan.shifted(fibre, "b", (0.0, 0.0)), mapped.distal_m, atol=1e-6)
    # 10 mm off the mean is off every bundle's footprint
    assert not scan.within_span(fibre, "a", np.add(mapped.proximal_m, (0.0, -1e-2)).tolist())


#: Lumped thigh of the default knee (Winter segments): mass [kg], hip to CoM and to the
#: knee centre [m], inertia about the CoM [kg m^2]; a knee stiffness at the knee [N/m].
THIGH = (7.65, 0.186, 0.429, 0.146)
KNEE_STIFFNESS_N_PER_M = 3.96e5


@pytest.mark.parametrize("seat_hz", [0.5, 5.0, 50.0, 500.0])
@pytest.mark.parametrize("upper_mass_kg", [0.0, 10.0, 51.9])
def test_a_compliant_hip_only_raises_the_femur_mode(seat_hz, upper_mass_kg):
    hip = _calibration_script("hip_compliance")
    m, a, length, inertia = THIGH
    pinned = np.sqrt(KNEE_STIFFNESS_N_PER_M * length**2 / (inertia + m * a * a)) / (2 * np.pi)
    seat = max(upper_mass_kg, 1.0) * (2 * np.pi * seat_hz) ** 2
    assert hip.femur_mode_hz(*THIGH, KNEE_STIFFNESS_N_PER_M, upper_mass_kg, seat) >= pinned


def test_a_heavy_upper_body_gives_the_pinned_hip_back():
    hip = _calibration_script("hip_compliance")
    m, a, length, inertia = THIGH
    pinned = np.sqrt(KNEE_STIFFNESS_N_PER_M * length**2 / (inertia + m * a * a)) / (2 * np.pi)
    heavy = 1e6  # kg, on a 5 Hz seat
    mode = hip.femur_mode_hz(*THIGH, KNEE_STIFFNESS_N_PER_M, heavy, heavy * (2 * np.pi * 5) ** 2)
    assert mode == pytest.approx(pinned, rel=1e-5)
