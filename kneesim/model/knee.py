"""The knee as data: rigid bodies, ligament fibres, bone curves and contact laws.

Built once from a validated parameter set; immutable; knows nothing of exercises, solvers
or files. All coordinates here are in each bone's anatomical frame (the thesis's Table 5
frame at full extension); :mod:`kneesim.model.assemble` moves them to centre-of-mass frames
for the compiled kernel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kneesim.anatomy import FIBRE_NAMES, LIGAMENT_FIBRES
from kneesim.errors import KneesimUserError
from kneesim.forces.ligament import FibreConstants, constants_from_blankevoort
from kneesim.forces.quadriceps import read_table_csv
from kneesim.geometry.curves import BoneCurve, fit_circle
from kneesim.parameters import data_path
from kneesim.parameters.schema import BoneProfiles, ParameterSet

#: Points of the wrap curve the wrap circle is fitted through (fit converged to < 1 um).
WRAP_FIT_SAMPLES = 200


@dataclass(frozen=True)
class RigidBody:
    """A bone with its inertia and named landmarks (anatomical frame, metres)."""

    name: str
    mass_kg: float
    inertia_kg_m2: float  # about the centre of mass, sagittal axis
    com_m: np.ndarray
    landmarks_m: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Fibre:
    """One ligament fibre between the femur and the tibia (thesis Table 4-5)."""

    name: str
    ligament: str
    femur_insertion_m: np.ndarray
    tibia_insertion_m: np.ndarray
    constants: FibreConstants
    bundle: str


@dataclass(frozen=True)
class Tendon:
    """A tendon modelled as one ligament fibre between two bodies (thesis 4.5.9).

    The patellar tendon runs from the patellar apex (``origin_body`` = patella) to the
    tibial tuberosity (``insertion_body`` = tibia); its law is the fibre law of Eqs. 35-37
    and its strain-rate factor is that of the fibre ``viscoelastic_like`` (PCLant).
    """

    name: str
    origin_body: str
    origin_m: np.ndarray
    insertion_body: str
    insertion_m: np.ndarray
    constants: FibreConstants
    viscoelastic_like: str


@dataclass(frozen=True)
class QuadricepsGeometry:
    """Quadriceps line of action, wrap circle (femur anatomical frame) and default table."""

    origin_m: np.ndarray
    wrap_centre_m: np.ndarray
    wrap_radius_m: float
    table_flexion_rad: np.ndarray
    table_force_n: np.ndarray
    table_source: str


@dataclass(frozen=True)
class ContactLaw:
    """Deformable contact ``F = k A (1 + beta v_n)`` (thesis section 4.8, damping optional)."""

    stiffness_n_per_m2: float
    damping_s_per_m: float


@dataclass(frozen=True)
class ViscoelasticLawData:
    """alpha(r) = C0 + C1 r + C2 r^2 + C3 r^3 on [rate_min, rate_max] (thesis Eq. 41)."""

    coefficients: tuple[float, float, float, float]
    rate_min_per_s: float
    rate_max_per_s: float
    source: str


@dataclass(frozen=True)
class KneeModel:
    """Everything physical about one knee; immutable."""

    bodies: dict[str, RigidBody]
    fibres: tuple[Fibre, ...]
    curves: dict[str, BoneCurve]
    tibiofemoral_contact: ContactLaw
    coarse_points: int
    viscoelastic: ViscoelasticLawData
    gravity_m_per_s2: float
    parameters: ParameterSet
    patellofemoral_contact: ContactLaw | None = None
    patellar_tendon: Tendon | None = None
    quadriceps: QuadricepsGeometry | None = None

    @property
    def has_patella(self) -> bool:
        """True when the parameter set defines the patella, its tendon and PF contact."""
        return "patella" in self.bodies and self.patellar_tendon is not None

    def fibre_index(self, name: str) -> int:
        return [f.name for f in self.fibres].index(name)


def _segment_body(name, spec, params: ParameterSet, knee_centre, direction) -> RigidBody:
    length = spec.length_fraction_of_height * params.body.height_m
    mass = spec.mass_fraction * params.body.mass_kg
    far_end = knee_centre + direction * length
    if name == "femur":  # proximal end is the hip; CoM measured from it
        com = far_end + (knee_centre - far_end) * spec.com_fraction_from_proximal
        landmarks = {"hip": far_end, "knee_centre": knee_centre}
    else:  # tibia: proximal end is the knee; CoM measured from it
        com = knee_centre + (far_end - knee_centre) * spec.com_fraction_from_proximal
        landmarks = {"ankle": far_end, "knee_centre": knee_centre}
    inertia = mass * (spec.radius_of_gyration_fraction * length) ** 2
    return RigidBody(name, mass, inertia, com, landmarks)


def build_knee_model(params: ParameterSet, profiles: BoneProfiles) -> KneeModel:
    """Turn a validated parameter set into a :class:`KneeModel`."""
    knee_centre = np.asarray(params.segments.knee_centre_m, dtype=float)
    bodies = {
        "femur": _segment_body("femur", params.segments.femur, params, knee_centre,
                               np.array([0.0, 1.0])),
        "tibia": _segment_body("tibia", params.segments.tibia, params, knee_centre,
                               np.array([0.0, -1.0])),
    }  # fmt: skip
    fibres = _fibres(params)
    curves = {
        name: BoneCurve(name, np.asarray(c.x_coefficients_m, dtype=float),
                        np.asarray(c.y_coefficients_m, dtype=float), c.material_side)
        for name, c in profiles.curves.items()
    }  # fmt: skip
    for needed in ("femur", "tibia"):
        if needed not in curves:
            raise KneesimUserError(f"bone profile '{needed}' missing", key="curves")
    tf = params.contact.tibiofemoral
    ve = params.viscoelastic
    pf_law, tendon = None, None
    if params.patella is not None:
        bodies["patella"] = _patella_body(params)
        if "patella" not in curves or "femur_trochlea" not in curves:
            raise KneesimUserError("bone profiles 'patella' and 'femur_trochlea' are needed "
                                   "with a patella", key="curves")  # fmt: skip
        pf = params.contact.patellofemoral or tf
        pf_law = ContactLaw(pf.stiffness_n_per_m2, pf.damping_s_per_m)
        tendon = _patellar_tendon(params, bodies["patella"])
    quadriceps = None if params.quadriceps is None else _quadriceps(params, curves)
    return KneeModel(
        bodies=bodies,
        fibres=fibres,
        curves=curves,
        tibiofemoral_contact=ContactLaw(tf.stiffness_n_per_m2, tf.damping_s_per_m),
        coarse_points=params.contact.coarse_points,
        viscoelastic=ViscoelasticLawData(
            tuple(ve.coefficients), ve.strain_rate_min_per_s, ve.strain_rate_max_per_s, ve.source
        ),
        gravity_m_per_s2=params.gravity_m_per_s2,
        parameters=params,
        patellofemoral_contact=pf_law,
        patellar_tendon=tendon,
        quadriceps=quadriceps,
    )


def _fibres(params: ParameterSet) -> tuple[Fibre, ...]:
    """The ten fibres, in :data:`FIBRE_NAMES` order, with their Blankevoort constants."""
    missing = [n for n in FIBRE_NAMES if n not in params.ligaments.fibres]
    if missing:
        raise KneesimUserError(f"missing fibres {missing}", key="ligaments.fibres")
    eps_l = params.ligaments.transition_strain_eps0
    ligament_of = {f: lig for lig, fibres in LIGAMENT_FIBRES.items() for f in fibres}
    fibres = []
    for name in FIBRE_NAMES:
        spec = params.ligaments.fibres[name]
        femur_pt = np.asarray(spec.femur_m, dtype=float)
        tibia_pt = np.asarray(spec.tibia_m, dtype=float)
        reference_length = float(np.hypot(*(tibia_pt - femur_pt)))
        constants = constants_from_blankevoort(
            spec.stiffness_n, eps_l, reference_length, spec.reference_strain
        )
        fibres.append(Fibre(name, ligament_of[name], femur_pt, tibia_pt, constants, spec.bundle))
    return tuple(fibres)


def _quadriceps(params: ParameterSet, curves: dict[str, BoneCurve]) -> QuadricepsGeometry:
    """Wrap circle: Kasa least-squares circle through the wrap curve over ``wrap_curve_u``."""
    spec = params.quadriceps
    if spec.wrap_curve not in curves:
        raise KneesimUserError(f"unknown bone profile '{spec.wrap_curve}'",
                               key="quadriceps.wrap_curve")  # fmt: skip
    u = np.linspace(*spec.wrap_curve_u, WRAP_FIT_SAMPLES)
    centre, radius = fit_circle(curves[spec.wrap_curve].local_points(u))
    path = data_path(spec.force_table)
    angles, forces = read_table_csv(path, str(path), "quadriceps.force_table")
    return QuadricepsGeometry(np.asarray(spec.origin_femur_m, float), centre, radius,
                              angles, forces, str(path))  # fmt: skip


def plate_inertia_kg_m2(mass_kg: float, height_m: float, thickness_m: float) -> float:
    """Inertia of a uniform rectangular plate about its centre, normal to its plane.

    ``I_G = m (h^2 + t^2) / 12`` [kg m^2] (rectangle of sides ``h``, ``t``).
    """
    return mass_kg * (height_m**2 + thickness_m**2) / 12.0


def _patella_body(params: ParameterSet) -> RigidBody:
    spec = params.patella
    inertia = plate_inertia_kg_m2(spec.mass_kg, spec.height_m, spec.thickness_m)
    landmarks = {"base": np.asarray(spec.base_m, float), "apex": np.asarray(spec.apex_m, float)}
    return RigidBody("patella", spec.mass_kg, inertia, np.asarray(spec.com_m, float), landmarks)


def _patellar_tendon(params: ParameterSet, patella: RigidBody) -> Tendon:
    spec = params.patellar_tendon
    if spec is None:
        raise KneesimUserError("a patella needs a patellar_tendon section", key="patellar_tendon")
    if spec.viscoelastic_like not in FIBRE_NAMES:
        raise KneesimUserError(f"unknown fibre '{spec.viscoelastic_like}'; use one of "
                               f"{', '.join(FIBRE_NAMES)}",
                               key="patellar_tendon.viscoelastic_like")  # fmt: skip
    constants = constants_from_blankevoort(
        spec.stiffness_n, params.ligaments.transition_strain_eps0, spec.slack_length_m, 0.0
    )
    return Tendon("patellar_tendon", "patella", patella.landmarks_m["apex"], "tibia",
                  np.asarray(spec.tibia_m, float), constants, spec.viscoelastic_like)  # fmt: skip


def resolve_strengths(deficiencies: dict[str, float], source: str = "scenario") -> np.ndarray:
    """Strength fraction per fibre (Table 4 order) from ligament- or fibre-level entries.

    A ligament entry (``ACL``) sets all its fibres; a fibre entry (``ACLant``) then
    overrides that one fibre. Fractions are in [0, 1]; 0 removes the fibre.
    """
    strengths = np.ones(len(FIBRE_NAMES))
    fibre_entries = {}
    for name, fraction in deficiencies.items():
        if not 0.0 <= fraction <= 1.0:
            raise KneesimUserError(
                f"strength {fraction} is outside [0, 1]; write a fraction like 0.05 or '5%'",
                source=source, key=f"deficiencies.{name}",
            )  # fmt: skip
        if name in LIGAMENT_FIBRES:
            for fibre in LIGAMENT_FIBRES[name]:
                strengths[FIBRE_NAMES.index(fibre)] = fraction
        elif name in FIBRE_NAMES:
            fibre_entries[name] = fraction
        else:
            known = ", ".join([*LIGAMENT_FIBRES, *FIBRE_NAMES])
            raise KneesimUserError(
                f"unknown ligament or fibre '{name}'; use one of {known}",
                source=source, key=f"deficiencies.{name}",
            )  # fmt: skip
    for name, fraction in fibre_entries.items():
        strengths[FIBRE_NAMES.index(name)] = fraction
    return strengths
