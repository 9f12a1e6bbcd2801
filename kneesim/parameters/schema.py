"""Pydantic schema of a parameter set (``kneesim/parameters/data/*_knee.yaml``).

Field names carry their unit as a suffix; the YAML file carries the source of every value.
Unknown keys are rejected so that a misspelt override cannot silently do nothing.

Values are checked physically, not only by type, and overrides are checked the same way
(they are applied before validation): every number is finite; masses, lengths,
stiffnesses and slack lengths are positive and within the generous ranges below (a range
an adult knee model can plausibly use, far wider than the literature); insertion points
and landmarks lie within :data:`MAX_INSERTION_DISTANCE_M` of the knee (the Table 5 frame
origin); a fibre's two insertions are apart; the viscoelastic factor is positive on its
fitted strain-rate range.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

import numpy as np
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, model_validator

#: Largest distance of a ligament insertion or patellar landmark from the knee, i.e. the
#: origin of the Table 5 frame [m] (the default knee's are within 0.06 m).
MAX_INSERTION_DISTANCE_M = 0.2
#: Largest distance of the quadriceps line-of-action point from the knee [m] (default 0.2).
MAX_MUSCLE_POINT_DISTANCE_M = 0.5
#: Largest fibre or tendon stiffness [N per unit strain] (published values: 1e3-2e4).
MAX_STIFFNESS_N = 1e6
#: Shortest distance between a fibre's two insertions at the reference pose [m].
MIN_FIBRE_LENGTH_M = 1e-3
#: Largest contact stiffness [N/m^2] (default 6e7) and damping [s/m].
MAX_CONTACT_STIFFNESS_N_PER_M2 = 1e11
MAX_CONTACT_DAMPING_S_PER_M = 1e4
#: Fitted strain-rate range limit [1/s] and the factor's bounds on it [-].
MAX_STRAIN_RATE_PER_S = 1e4
MAX_VISCOELASTIC_FACTOR = 100.0
#: Samples at which the viscoelastic factor is checked on its range.
FACTOR_CHECK_SAMPLES = 401
#: Largest bone-profile polynomial coefficient [m] (shipped: below 1e3).
MAX_PROFILE_COEFFICIENT_M = 1e6


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


def _within(limit_m: float):
    def check(point: tuple[float, float]) -> tuple[float, float]:
        if math.hypot(*point) > limit_m:
            raise ValueError(f"the point must lie within {limit_m:g} m of the knee (Table 5 "
                             "frame origin); check the units (metres)")
        return point

    return AfterValidator(check)


#: A point of the Table 5 frame near the knee [m].
KneePoint = Annotated[tuple[float, float], _within(MAX_INSERTION_DISTANCE_M)]
MusclePoint = Annotated[tuple[float, float], _within(MAX_MUSCLE_POINT_DISTANCE_M)]
ProfileCoefficient = Annotated[float, Field(ge=-MAX_PROFILE_COEFFICIENT_M,
                                            le=MAX_PROFILE_COEFFICIENT_M)]
#: Narrowest parameter range of the quadriceps wrap-circle fit [-].
MIN_WRAP_SPAN = 0.05


class BodySpec(_Strict):
    height_m: float = Field(gt=0.5, lt=2.6, description="subject height [m]")
    mass_kg: float = Field(gt=10.0, lt=300.0, description="subject body mass [kg]")


class SegmentSpec(_Strict):
    mass_fraction: float = Field(ge=0.005, le=0.5, description="segment mass / body mass [-]")
    length_fraction_of_height: float = Field(ge=0.05, le=0.5,
                                             description="segment length / height")
    com_fraction_from_proximal: float = Field(ge=0.05, le=0.95,
                                              description="CoM distance / length")
    radius_of_gyration_fraction: float = Field(ge=0.05, lt=1,
                                               description="Rg about CoM / length")


class SegmentsSpec(_Strict):
    femur: SegmentSpec
    tibia: SegmentSpec
    knee_centre_m: KneePoint = Field(description="knee centre, Table 5 frame [m]")


class FibreSpec(_Strict):
    femur_m: KneePoint = Field(description="femoral insertion, Table 5 frame [m]")
    tibia_m: KneePoint = Field(description="tibial insertion, Table 5 frame [m]")
    stiffness_n: float = Field(gt=0, le=MAX_STIFFNESS_N,
                               description="Blankevoort linear stiffness k [N/strain]")
    reference_strain: float = Field(gt=-0.9, lt=0.5, description="strain at full extension [-]")
    bundle: str = Field(description="published bundle the values come from")

    @model_validator(mode="after")
    def _insertions_apart(self) -> FibreSpec:
        if math.dist(self.femur_m, self.tibia_m) < MIN_FIBRE_LENGTH_M:
            raise ValueError(f"femur_m and tibia_m are less than {MIN_FIBRE_LENGTH_M:g} m "
                             "apart; a fibre needs a length")
        return self


class LigamentsSpec(_Strict):
    transition_strain_eps0: float = Field(ge=1e-3, lt=0.5, description="eps0 of Eqs. 36-37 [-]")
    fibres: dict[str, FibreSpec]


class ViscoelasticSpec(_Strict):
    coefficients: tuple[float, float, float, float] = Field(
        description="C0 [-], C1 [s], C2 [s^2], C3 [s^3] of alpha(r), thesis Eq. 41"
    )
    strain_rate_min_per_s: float = Field(ge=0, le=MAX_STRAIN_RATE_PER_S,
                                         description="lower end of the fitted range [1/s]")
    strain_rate_max_per_s: float = Field(gt=0, le=MAX_STRAIN_RATE_PER_S,
                                         description="upper end of the fitted range [1/s]")
    source: str

    @model_validator(mode="after")
    def _positive_factor_on_range(self) -> ViscoelasticSpec:
        lo, hi = self.strain_rate_min_per_s, self.strain_rate_max_per_s
        if not lo < hi:
            raise ValueError(f"strain_rate_min_per_s ({lo:g}) must be below "
                             f"strain_rate_max_per_s ({hi:g})")
        rates = np.linspace(lo, hi, FACTOR_CHECK_SAMPLES)
        alpha = np.polynomial.polynomial.polyval(rates, self.coefficients)
        if not np.all(np.isfinite(alpha)) or np.min(alpha) <= 0:
            worst = float(rates[np.argmin(np.nan_to_num(alpha, nan=-np.inf))])
            raise ValueError(f"the factor alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3 is not "
                             f"positive at r = {worst:g} 1/s of its range; refit coefficients")
        if np.max(alpha) > MAX_VISCOELASTIC_FACTOR:
            raise ValueError(f"the factor alpha(r) exceeds {MAX_VISCOELASTIC_FACTOR:g} on its "
                             "range; check the coefficients' units (C1 [s], C2 [s^2], C3 [s^3])")
        return self


class ContactPairSpec(_Strict):
    stiffness_n_per_m2: float = Field(gt=0, le=MAX_CONTACT_STIFFNESS_N_PER_M2,
                                      description="k of F = k A [N/m^2]")
    damping_s_per_m: float = Field(
        ge=0, le=MAX_CONTACT_DAMPING_S_PER_M,
        description="beta of the line load k delta (1 + beta d(delta)/dt) [s/m]; 0 = undamped"
    )


class ContactSpec(_Strict):
    tibiofemoral: ContactPairSpec
    patellofemoral: ContactPairSpec | None = Field(
        default=None, description="patella on femur_trochlea; None = same law as tibiofemoral"
    )
    coarse_points: int = Field(ge=32, le=4096, description="bracketing polyline points per curve")


class PatellaSpec(_Strict):
    """The patella as a thin plate in the sagittal plane (anatomical frame = Table 5 frame)."""

    mass_kg: float = Field(ge=0.01, lt=5, description="patella mass [kg]")
    height_m: float = Field(ge=0.005, lt=0.1, description="proximal-distal plate size h [m]")
    thickness_m: float = Field(ge=0.002, lt=0.1, description="antero-posterior plate size t [m]")
    com_m: KneePoint = Field(description="centre of mass, Table 5 frame [m]")
    base_m: KneePoint = Field(description="patellar base (quadriceps), Table 5 [m]")
    apex_m: KneePoint = Field(description="patellar apex (tendon), Table 5 [m]")


class PatellarTendonSpec(_Strict):
    """Patellar tendon as one fibre from the patellar apex to the tibial tuberosity."""

    tibia_m: KneePoint = Field(description="tibial tuberosity, Table 5 frame [m]")
    stiffness_n: float = Field(gt=0, le=MAX_STIFFNESS_N,
                               description="Blankevoort linear stiffness k [N/strain]")
    slack_length_m: float = Field(ge=0.005, lt=0.2, description="slack length L0 [m]")
    viscoelastic_like: str = Field(description="fibre whose viscoelastic factor is used")


class QuadricepsSpec(_Strict):
    """Quadriceps line of action and wrap surface (femur anatomical frame)."""

    origin_femur_m: MusclePoint = Field(description="line-of-action point, femur [m]")
    wrap_curve: str = Field(description="femoral bone profile the wrap circle is fitted to")
    wrap_curve_u: tuple[Annotated[float, Field(ge=0, le=1)],
                        Annotated[float, Field(ge=0, le=1)]] = Field(
        description="parameter range of the fit [-], within [0, 1]")
    force_table: str = Field(description="default table CSV (flexion_deg, force_n)")

    @model_validator(mode="after")
    def _increasing_range(self) -> QuadricepsSpec:
        u0, u1 = self.wrap_curve_u
        if not u1 - u0 >= MIN_WRAP_SPAN:
            raise ValueError(f"wrap_curve_u must be an increasing range at least "
                             f"{MIN_WRAP_SPAN:g} wide, like [0.4, 0.9]")
        return self


class ParameterSet(_Strict):
    name: str
    description: str = ""
    bone_profiles: str = Field(description="bone-profile file, relative to this file")
    gravity_m_per_s2: float = Field(gt=0, le=100, description="gravitational acceleration "
                                    "[m/s^2]")
    body: BodySpec
    segments: SegmentsSpec
    ligaments: LigamentsSpec
    viscoelastic: ViscoelasticSpec
    contact: ContactSpec
    patella: PatellaSpec | None = None
    patellar_tendon: PatellarTendonSpec | None = None
    quadriceps: QuadricepsSpec | None = None


class CurveSpec(_Strict):
    body: str
    material_side: Literal[-1, 1] = Field(description="+1 bone left of increasing u, -1 right")
    description: str = ""
    arc_length_m: float = Field(gt=0, le=1)
    fit_residual_max_m: float = Field(ge=0, le=0.01)
    x_coefficients_m: tuple[ProfileCoefficient, ...] = Field(min_length=2, max_length=11)
    y_coefficients_m: tuple[ProfileCoefficient, ...] = Field(min_length=2, max_length=11)


class BoneProfiles(_Strict):
    curves: dict[str, CurveSpec]
