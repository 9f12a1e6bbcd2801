"""Ligament insertions must lie on their bones (kneesim.parameters.physical_checks)."""

from __future__ import annotations

import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kneesim.errors import KneesimUserError
from kneesim.parameters import PARAMETER_SETS, load_parameter_set, parameter_set_path
from kneesim.parameters.physical_checks import (
    MAX_JOINT_SIDE_DEPTH_M,
    MAX_PROFILE_DISTANCE_M,
    profile_distance,
)
from kneesim.parameters.schema import CurveSpec

#: A straight profile along +x from 0 to 0.1 m, bone above it (left of increasing u).
LENGTH_M = 0.1
LINE = CurveSpec(body="tibia", material_side=1, arc_length_m=LENGTH_M, fit_residual_max_m=0,
                 x_coefficients_m=(0.0, LENGTH_M), y_coefficients_m=(0.0, 0.0))  # fmt: skip


@given(x=st.floats(0.0, LENGTH_M), y=st.floats(-0.05, 0.05))
@settings(max_examples=200, deadline=None)
def test_distance_and_side_of_a_straight_profile(x, y):
    where = profile_distance(LINE, (x, y))
    grid_gap = LENGTH_M / 2000  # the nearest sampled point is at most half a spacing away
    assert where.distance_m == pytest.approx(abs(y), abs=grid_gap)
    assert where.bone_side_m == pytest.approx(y, abs=1e-12)  # above = the bone's side


def test_the_side_follows_material_side():
    flipped = LINE.model_copy(update={"material_side": -1})
    assert profile_distance(flipped, (0.05, 0.01)).bone_side_m == pytest.approx(-0.01)


@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_shipped_sets_pass(name):
    load_parameter_set(parameter_set_path(name))


@pytest.mark.parametrize(("key", "point", "words"), [
    # the ACL's tibial insertion lifted 20 mm above the plateau, into the femur
    ("ligaments.fibres.ACLant.tibia_m", [-0.005, 0.025], ["tibia", "ACLant", "joint side"]),
    # the PCL's femoral insertion moved below the condyles, into the tibia
    ("ligaments.fibres.PCLant.femur_m", [-0.02, -0.03], ["femur", "PCLant", "joint side"]),
    # the MCL's tibial insertion 150 mm down the shank: not on the proximal tibia
    ("ligaments.fibres.MCLant.tibia_m", [-0.01, -0.17], ["tibia", "MCLant", "from the"]),
    ("patellar_tendon.tibia_m", [0.03, 0.04], ["tibia", "patellar tendon"]),
])  # fmt: skip
def test_an_insertion_off_its_bone_is_refused(key, point, words):
    with pytest.raises(KneesimUserError) as info:
        load_parameter_set(overrides={key: point}, source="scenario.yaml")
    message = str(info.value)
    assert message.startswith(f"scenario.yaml: {key}:")
    assert all(w in message for w in words), message


def test_small_margins_are_accepted():
    """The eminence margin: an ACL insertion slightly above the plateau is still on bone."""
    assert MAX_JOINT_SIDE_DEPTH_M >= 0.005 and MAX_PROFILE_DISTANCE_M >= 0.06
    load_parameter_set(overrides={"ligaments.fibres.ACLant.tibia_m": [-0.00538, 0.0080]})


def test_through_the_cli(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text("exercise: nervous_leg\nparameters:\n  overrides:\n"
                        "    ligaments.fibres.ACLant.tibia_m: [-0.005, 0.025]\n")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", "from kneesim.cli import app; app()",
                           "validate", str(scenario)], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "ACLant" in lines[0] and "bad.yaml" in lines[0], proc.stderr
