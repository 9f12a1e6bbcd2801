"""Where a parameter set's ligament insertions lie relative to their bones' outlines.

Checked when a parameter set is loaded (after its schema and its overrides), on the
sagittal articular profiles of ``bone_profiles`` (the curve named after each bone, in the
Table 5 frame at full extension, where insertions are given):

* **side**: an insertion lies on its bone's side of that bone's articular profile, or at most
  :data:`MAX_JOINT_SIDE_DEPTH_M` on the joint side. A femoral insertion below the condyles
  or a tibial one above the plateau by more than that sits in the joint space or inside
  the other bone: the fibre would start off its bone. The margin is for the tibial
  intercondylar eminence, where the cruciates attach: it stands above the medial plateau
  profile (up to 4.5 mm in the shipped sets);
* **reach**: an insertion lies within :data:`MAX_PROFILE_DISTANCE_M` of its bone's profile
  (a point further away is on another bone or in another unit).

The signed distance to a profile is measured from the nearest of
:data:`PROFILE_SAMPLES` points along it, along the normal there, positive on the bone's
side (``material_side``); beyond an end of the profile the end's tangent line decides the
side. Not checked: whether a femoral insertion lies within the condyle silhouette (in the
sagittal projection the epicondyles and the notch both do), and the third dimension.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as poly

from kneesim.errors import KneesimUserError
from kneesim.parameters.schema import BoneProfiles, CurveSpec, ParameterSet

#: Deepest an insertion may lie on the joint side of its bone's articular profile [m]
#: (shipped sets: 4.5 mm, the ACL's tibial insertion on the intercondylar eminence).
MAX_JOINT_SIDE_DEPTH_M = 0.010
#: Furthest an insertion may lie from its bone's articular profile [m]: the superficial
#: MCL's distal tibial attachment is about 61 mm below the joint line (LaPrade et al. 2007,
#: J Bone Joint Surg Am 89(9):2000-2010); shipped sets: at most 53.4 mm (LCL, fibular head).
MAX_PROFILE_DISTANCE_M = 0.10
#: Points along a profile for the nearest-point search [-] (spacing below 0.05 mm on the
#: shipped profiles, which are at most 87 mm long).
PROFILE_SAMPLES = 2001


@dataclass(frozen=True)
class ProfileDistance:
    """Where a point lies relative to a profile."""

    distance_m: float  # to the nearest sampled point [m]
    bone_side_m: float  # signed, along the normal there; positive on the bone's side [m]


def profile_distance(curve: CurveSpec, point: tuple[float, float]) -> ProfileDistance:
    """Distance of ``point`` [m] from a bone profile, and its signed depth (bone side +)."""
    u = np.linspace(0.0, 1.0, PROFILE_SAMPLES)
    xy = np.stack([poly.polyval(u, curve.x_coefficients_m),
                   poly.polyval(u, curve.y_coefficients_m)], axis=1)  # fmt: skip
    tangent = np.stack([poly.polyval(u, poly.polyder(curve.x_coefficients_m)),
                        poly.polyval(u, poly.polyder(curve.y_coefficients_m))], axis=1)  # fmt: skip
    offset = np.asarray(point, dtype=float) - xy
    gaps = np.hypot(offset[:, 0], offset[:, 1])
    i = int(np.argmin(gaps))
    t = tangent[i] / max(float(np.hypot(*tangent[i])), np.finfo(float).tiny)
    left_normal = np.array([-t[1], t[0]])
    return ProfileDistance(float(gaps[i]), float(curve.material_side * offset[i] @ left_normal))


def _insertions(params: ParameterSet):
    """``(key, label, body, point)`` of every ligament and tendon insertion on femur or tibia."""
    for name, fibre in params.ligaments.fibres.items():
        yield f"ligaments.fibres.{name}.femur_m", f"fibre {name}", "femur", fibre.femur_m
        yield f"ligaments.fibres.{name}.tibia_m", f"fibre {name}", "tibia", fibre.tibia_m
    if params.patellar_tendon is not None:
        yield ("patellar_tendon.tibia_m", "the patellar tendon", "tibia",
               params.patellar_tendon.tibia_m)  # fmt: skip


def check_insertions(params: ParameterSet, profiles: BoneProfiles, source: str) -> None:
    """Refuse an insertion off its bone (see the module); the error names fibre and body.

    Raises
    ------
    KneesimUserError
        An insertion more than :data:`MAX_JOINT_SIDE_DEPTH_M` on the joint side of its
        bone's profile, or more than :data:`MAX_PROFILE_DISTANCE_M` away from it.
    """
    for key, label, body, point in _insertions(params):
        curve = profiles.curves.get(body)
        if curve is None or curve.body != body:
            continue  # a profile set without this bone's articular curve: not checkable
        where = profile_distance(curve, point)
        if where.bone_side_m < -MAX_JOINT_SIDE_DEPTH_M:
            raise KneesimUserError(
                f"the {body} insertion of {label} lies {-where.bone_side_m * 1e3:.1f} mm on the "
                f"joint side of the {body} profile (at most {MAX_JOINT_SIDE_DEPTH_M * 1e3:g} mm): "
                "it is not on the bone; check the point and its sign", source=source, key=key)
        if where.distance_m > MAX_PROFILE_DISTANCE_M:
            raise KneesimUserError(
                f"the {body} insertion of {label} lies {where.distance_m * 1e3:.0f} mm from the "
                f"{body} profile (at most {MAX_PROFILE_DISTANCE_M * 1e3:g} mm): it is not on "
                "that bone; check the point and its units (metres)", source=source, key=key)
