"""Pydantic schema of a parameter set (``kneesim/parameters/data/*_knee.yaml``).

Field names carry their unit as a suffix; the YAML file carries the source of every value.
Unknown keys are rejected so that a misspelt override cannot silently do nothing.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BodySpec(_Strict):
    height_m: float = Field(gt=0.5, lt=2.6, description="subject height [m]")
    mass_kg: float = Field(gt=10.0, lt=300.0, description="subject body mass [kg]")


class SegmentSpec(_Strict):
    mass_fraction: float = Field(gt=0, lt=1, description="segment mass / body mass [-]")
    length_fraction_of_height: float = Field(gt=0, lt=1, description="segment length / height")
    com_fraction_from_proximal: float = Field(gt=0, lt=1, description="CoM distance / length")
    radius_of_gyration_fraction: float = Field(gt=0, lt=1, description="Rg about CoM / length")


class SegmentsSpec(_Strict):
    femur: SegmentSpec
    tibia: SegmentSpec
    knee_centre_m: tuple[float, float] = Field(description="knee centre, Table 5 frame [m]")


class FibreSpec(_Strict):
    femur_m: tuple[float, float] = Field(description="femoral insertion, Table 5 frame [m]")
    tibia_m: tuple[float, float] = Field(description="tibial insertion, Table 5 frame [m]")
    stiffness_n: float = Field(gt=0, description="Blankevoort linear stiffness k [N/strain]")
    reference_strain: float = Field(gt=-0.9, lt=0.5, description="strain at full extension [-]")
    bundle: str = Field(description="published bundle the values come from")


class LigamentsSpec(_Strict):
    transition_strain_eps0: float = Field(gt=0, lt=0.5, description="eps0 of Eqs. 36-37 [-]")
    fibres: dict[str, FibreSpec]


class ViscoelasticSpec(_Strict):
    coefficients: tuple[float, float, float, float] = Field(
        description="C0 [-], C1 [s], C2 [s^2], C3 [s^3] of alpha(r), thesis Eq. 41"
    )
    strain_rate_min_per_s: float = Field(
        description="lower end of the fitted range [1/s]; negative when the fit includes "
        "unloading branches (a shortening fibre), otherwise >= 0"
    )
    strain_rate_max_per_s: float = Field(gt=0, description="upper end of the fitted range [1/s]")
    source: str


class ContactPairSpec(_Strict):
    stiffness_n_per_m2: float = Field(gt=0, description="k of F = k A [N/m^2]")
    damping_s_per_m: float = Field(
        ge=0, description="beta of the line load k delta (1 + beta d(delta)/dt) [s/m]; 0 = undamped"
    )


class ContactSpec(_Strict):
    tibiofemoral: ContactPairSpec
    patellofemoral: ContactPairSpec | None = Field(
        default=None, description="patella on femur_trochlea; None = same law as tibiofemoral"
    )
    coarse_points: int = Field(ge=32, le=4096, description="bracketing polyline points per curve")


class PatellaSpec(_Strict):
    """The patella as a thin plate in the sagittal plane (anatomical frame = Table 5 frame)."""

    mass_kg: float = Field(gt=0, lt=5, description="patella mass [kg]")
    height_m: float = Field(gt=0, lt=0.1, description="proximal-distal plate size h [m]")
    thickness_m: float = Field(gt=0, lt=0.1, description="antero-posterior plate size t [m]")
    com_m: tuple[float, float] = Field(description="centre of mass, Table 5 frame [m]")
    base_m: tuple[float, float] = Field(description="patellar base (quadriceps), Table 5 [m]")
    apex_m: tuple[float, float] = Field(description="patellar apex (tendon), Table 5 [m]")


class PatellarTendonSpec(_Strict):
    """Patellar tendon as one fibre from the patellar apex to the tibial tuberosity."""

    tibia_m: tuple[float, float] = Field(description="tibial tuberosity, Table 5 frame [m]")
    stiffness_n: float = Field(gt=0, description="Blankevoort linear stiffness k [N/strain]")
    slack_length_m: float = Field(gt=0, lt=0.2, description="slack length L0 [m]")
    viscoelastic_like: str = Field(description="fibre whose viscoelastic factor is used")


class QuadricepsSpec(_Strict):
    """Quadriceps line of action and wrap surface (femur anatomical frame)."""

    origin_femur_m: tuple[float, float] = Field(description="line-of-action point, femur [m]")
    wrap_curve: str = Field(description="femoral bone profile the wrap circle is fitted to")
    wrap_curve_u: tuple[float, float] = Field(description="parameter range of the fit [-]")
    force_table: str = Field(description="default table CSV (flexion_deg, force_n)")


class ParameterSet(_Strict):
    name: str
    description: str = ""
    bone_profiles: str = Field(description="bone-profile file, relative to this file")
    gravity_m_per_s2: float = Field(gt=0, description="gravitational acceleration [m/s^2]")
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
    material_side: int = Field(description="+1 bone left of increasing u, -1 right")
    description: str = ""
    arc_length_m: float = Field(gt=0)
    fit_residual_max_m: float = Field(ge=0)
    x_coefficients_m: tuple[float, ...] = Field(min_length=2, max_length=11)
    y_coefficients_m: tuple[float, ...] = Field(min_length=2, max_length=11)


class BoneProfiles(_Strict):
    curves: dict[str, CurveSpec]
