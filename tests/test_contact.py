"""Tests of ``kneesim.forces.contact``: overlap lenses of placed outlines (thesis section 4.8).

Shapely is the independent oracle: each placed outline is sampled densely (much more densely
where it comes near the other outline) and closed far out on its material side, and the two
material polygons are intersected.
"""

from __future__ import annotations

import inspect
import os
from dataclasses import fields
from fractions import Fraction
from functools import cache
from importlib import resources

import numba
import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from shapely.geometry import LineString, Point, Polygon

from kneesim.forces.contact import (
    CHUNK_SEGMENTS,
    DEFAULT_N_COARSE,
    FIELD_AREA,
    GREEN_COEFFICIENTS,
    GREEN_ROWS,
    MAX_REGIONS,
    MIN_N_COARSE,
    POLYNOMIAL_DEGREE,
    REGION_FIELDS,
    ROOT_RESIDUAL_TOL_M,
    ChunkPolynomial,
    ContactCurve,
    CurveArrays,
    OverlapRegion,
    _arc_integrals,
    _chords_within,
    _classify_vertex,
    _crossing_newton,
    _find_root,
    evaluate_chunked,
    overlap,
    overlap_regions,
    overlap_regions_into,
    overlap_work,
    prepare_contact_curve,
)
from kneesim.geometry.curves import BoneCurve
from kneesim.geometry.frames import to_global

CONTACT_STIFFNESS_N_PER_M2 = 2e8
"""Cartilage contact stiffness used for the onset criterion (order of the thesis's value)."""
ONSET_FORCE_LIMIT_N = 1e-3
"""Largest admissible force at the first step of contact (the thesis jumped by ~5 N)."""
ONSET_STEP_M = 1e-8
"""Step of the approach sweep through first contact."""

ORACLE_AREA_RTOL = 1e-3
#: Random poses per oracle test in `make test`; a soak sets KNEESIM_ORACLE_EXAMPLES higher
#: (docs/development.md): 300 femur-tibia poses take ~8 s, 1500 about 40 s.
ORACLE_EXAMPLES = int(os.environ.get("KNEESIM_ORACLE_EXAMPLES", "300"))
ORACLE_CENTROID_ATOL_M = 1e-5
ORACLE_COARSE_SAMPLES = 4000
"""Samples over a whole outline: spacing <= 22 um on the default curves."""
ORACLE_DENSE_SAMPLES = 10000
"""Samples over each stretch of an outline that comes near the other (so >= 14,000 per curve):
chords there are <= 2 um, so the polygons' sagitta (< 1e-11 m) costs < 1e-4 relative area
even at the smallest depth (the oracle converges to the kernel as 1 / samples^2)."""
ORACLE_WINDOW_M = 1e-4
"""Stretches closer than this to the other outline are sampled densely; it exceeds the coarse
spacing, so no overlap can hide between coarse samples."""
ORACLE_CLOSURE_M = 0.2
"""How far the material polygons are closed beyond their outline ends (outlines are < 0.1 m)."""
ORACLE_VISIBLE_AREA_M2 = 1e-16
"""Lenses are counted only above this area (depth ~1e-9 m): the polygons cannot resolve a
second, barely touching lens."""
CLEARANCE_SAMPLES = 8001
"""Stations of the clearance search, first over the whole outlines, then again over a few
coarse steps around the closest station (~1e-13 m)."""
CLEARANCE_REFINE_STATIONS = 3
"""Coarse steps either side of the closest station covered by the refining pass."""
MIN_PENETRATION_M = 1e-7
MAX_PENETRATION_M = 2e-3

EXACT_RTOL = 1e-9
"""Agreement of two exact evaluations of the same lens (role swap, rigid motion)."""
EXACT_ATOL_M = 1e-12

PROFILES = resources.files("kneesim.parameters") / "data" / "bone_profiles.yaml"


# ----------------------------------------------------------------------------------------------
# Curves
# ----------------------------------------------------------------------------------------------


def _default_curves() -> dict[str, BoneCurve]:
    data = yaml.safe_load(PROFILES.read_text())["curves"]
    return {
        name: BoneCurve(
            name=name,
            x_coefficients=np.array(entry["x_coefficients_m"]),
            y_coefficients=np.array(entry["y_coefficients_m"]),
            material_side=int(entry["material_side"]),
        )
        for name, entry in data.items()
    }


CURVES = _default_curves()
FEMUR, TIBIA = CURVES["femur"], CURVES["tibia"]


def _graph_curve(name: str, x_lo: float, x_hi: float, y_of_s, side: int) -> BoneCurve:
    """Exact polynomial outline ``x = x_lo + (x_hi - x_lo) u``, ``y = y_of_s(2u - 1)``.

    ``y_of_s`` is a numpy ``Polynomial`` in ``s = 2u - 1`` (degree <= 10).
    """
    s_of_u = np.polynomial.Polynomial([-1.0, 2.0])
    y = y_of_s(s_of_u).coef
    return BoneCurve(name, np.array([x_lo, x_hi - x_lo]), y, side)


def _circle_arc(name: str, radius: float, half_angle: float) -> BoneCurve:
    """Lower arc of the circle of ``radius`` centred at ``(0, radius)`` (bottom at the origin),
    as a degree-10 least-squares fit (radial error ~2e-13 m); material inside (left)."""
    u = np.linspace(0.0, 1.0, ORACLE_COARSE_SAMPLES)
    angle = -half_angle + 2.0 * half_angle * u

    def fit(values: NDArray[np.float64]) -> NDArray[np.float64]:
        series = np.polynomial.Chebyshev.fit(u, values, POLYNOMIAL_DEGREE, domain=[0, 1])
        return series.convert(kind=np.polynomial.Polynomial, domain=[0, 1], window=[0, 1]).coef

    return BoneCurve(name, fit(radius * np.sin(angle)), fit(radius - radius * np.cos(angle)), 1)


def _double_well(scale: float) -> np.polynomial.Polynomial:
    """``scale ((x / a)^2 - 1)^2`` in ``s = x / SYNTHETIC_HALF_WIDTH_M``: zeros at ``x = +-a``
    (``a`` = :data:`WELL_SPACING_M`), ``scale`` at ``x = 0``."""
    x_over_a = np.polynomial.Polynomial([0.0, SYNTHETIC_HALF_WIDTH_M / WELL_SPACING_M])
    return scale * (x_over_a**2 - 1) ** 2


CIRCLE_RADIUS_M = 0.02
"""Analytic circle: about the femoral condyle's radius."""
CIRCLE_FIT_ERROR_M = 3e-13
"""Bound on the radial error of the degree-10 circle fit (measured 2.3e-13 m)."""
SYNTHETIC_HALF_WIDTH_M = 0.01
WELL_SPACING_M = 0.006
WELL_DEPTH_M = 1e-3
RIPPLE_AMPLITUDE_M = 1e-3
RIPPLE_HALF_WIDTH_M = 0.02

SOURCE = {
    **CURVES,
    "circle": _circle_arc("circle", CIRCLE_RADIUS_M, np.deg2rad(50.0)),
    # Flat enough (sag 0.36 mm over +-6 mm) to bridge the two humps without the valley.
    "wide_circle": _circle_arc("wide_circle", 0.05, np.deg2rad(20.0)),
    # Plateau y = 0 for x in [-20, 20] mm, bone below (right of +x).
    "line": _graph_curve("line", -0.02, 0.02, np.polynomial.Polynomial([0.0]), -1),
    # "M": humps at x = +-6 mm (y = 0), a 1 mm deep valley between them, bone below.
    "humps": _graph_curve(
        "humps", -SYNTHETIC_HALF_WIDTH_M, SYNTHETIC_HALF_WIDTH_M, _double_well(-WELL_DEPTH_M), -1
    ),
    # "W": valleys at x = +-6 mm (y = 0), a 1 mm hump between them, bone above.
    "valleys": _graph_curve(
        "valleys", -SYNTHETIC_HALF_WIDTH_M, SYNTHETIC_HALF_WIDTH_M, _double_well(WELL_DEPTH_M), 1
    ),
    # Chebyshev T10 ripple: five valleys (y = -1 mm) between six crests (+1 mm), bone above.
    "ripple": _graph_curve(
        "ripple",
        -RIPPLE_HALF_WIDTH_M,
        RIPPLE_HALF_WIDTH_M,
        RIPPLE_AMPLITUDE_M
        * np.polynomial.Chebyshev.basis(POLYNOMIAL_DEGREE).convert(kind=np.polynomial.Polynomial),
        1,
    ),
}
PREPARED = {name: prepare_contact_curve(curve) for name, curve in SOURCE.items()}


# ----------------------------------------------------------------------------------------------
# Geometry helpers (numpy only: independent of the kernel's evaluation)
# ----------------------------------------------------------------------------------------------


def _rotate(vector: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]])


def _moved(pose: NDArray[np.float64], angle: float, shift: NDArray[np.float64]):
    """Pose after the rigid motion ``p -> R(angle) p + shift`` of the whole scene."""
    position = _rotate(pose[:2], angle) + shift
    return np.array([position[0], position[1], pose[2] + angle])


def _vertical_clearance(curve_a: BoneCurve, pose_a, curve_b: BoneCurve, pose_b) -> float:
    """Smallest ``y_A - y_B`` at equal ``x`` [m]: how far A can move down before touching B.

    B must be a graph over global ``x``. A coarse pass finds the closest station, a dense pass
    around it refines the minimum to ~1e-13 m.
    """

    def clearance(u_a: NDArray[np.float64], u_b: NDArray[np.float64]):
        pa = curve_a.global_points(pose_a, u_a)
        pb = curve_b.global_points(pose_b, u_b)
        order = np.argsort(pb[:, 0])
        over = (pa[:, 0] > pb[order[0], 0]) & (pa[:, 0] < pb[order[-1], 0])
        gaps = pa[over, 1] - np.interp(pa[over, 0], pb[order, 0], pb[order, 1])
        k = int(np.argmin(gaps))
        return gaps[k], u_a[over][k], pa[over][k, 0]

    u = np.linspace(0.0, 1.0, CLEARANCE_SAMPLES)
    _, u_star, x_star = clearance(u, u)
    reach = CLEARANCE_REFINE_STATIONS * (u[1] - u[0])
    u_a = np.linspace(max(u_star - reach, 0.0), min(u_star + reach, 1.0), CLEARANCE_SAMPLES)
    k = int(np.argmin(np.abs(curve_b.global_points(pose_b, u)[:, 0] - x_star)))
    u_b = np.linspace(max(u[k] - reach, 0.0), min(u[k] + reach, 1.0), CLEARANCE_SAMPLES)
    return float(clearance(u_a, u_b)[0])


@cache
def _local_material_direction(name: str) -> NDArray[np.float64]:
    """Mean unit normal of an outline towards its bone, in the bone frame."""
    curve = SOURCE[name]
    t = curve.local_tangents(np.linspace(0.0, 1.0, ORACLE_COARSE_SAMPLES))
    n = curve.material_side * np.stack([-t[:, 1], t[:, 0]], axis=-1)
    mean = (n / np.linalg.norm(n, axis=1)[:, None]).mean(axis=0)
    return mean / np.linalg.norm(mean)


def _material_direction(curve: BoneCurve, pose) -> NDArray[np.float64]:
    """Direction of the far closure of a placed outline (global frame)."""
    return _rotate(_local_material_direction(curve.name), float(pose[2]))


def _oracle_parameters(curve: BoneCurve, pose, other: BoneCurve, other_pose):
    """Sample parameters: coarse everywhere, dense where the outline nears the other one."""
    u = np.linspace(0.0, 1.0, ORACLE_COARSE_SAMPLES)
    near = (
        cKDTree(other.global_points(other_pose, u)).query(
            curve.global_points(pose, u), distance_upper_bound=ORACLE_WINDOW_M
        )[0]
        < ORACLE_WINDOW_M
    )
    parts = [u]
    index = np.flatnonzero(near)
    for run in np.split(index, np.flatnonzero(np.diff(index) > 1) + 1) if index.size else []:
        lo, hi = u[max(run[0] - 1, 0)], u[min(run[-1] + 1, u.size - 1)]
        parts.append(np.linspace(lo, hi, ORACLE_DENSE_SAMPLES))
    return np.unique(np.concatenate(parts))


def _material_polygon(curve: BoneCurve, pose, u: NDArray[np.float64]):
    """Closed material polygon of a placed outline and its closure path (far side)."""
    points = curve.global_points(pose, u)
    far = ORACLE_CLOSURE_M * _material_direction(curve, pose)
    closure = np.array([points[-1], points[-1] + far, points[0] + far, points[0]])
    polygon = Polygon(np.vstack([points, closure[1:3]]))
    assert polygon.is_valid
    return polygon, points, LineString(closure)


def shapely_overlap(curve_a: BoneCurve, pose_a, curve_b: BoneCurve, pose_b):
    """Oracle overlap ``(area [m^2], list of (area, centroid) per component)``.

    None where the oracle does not apply (:func:`shapely_lenses`).
    """
    parts = shapely_lenses(curve_a, pose_a, curve_b, pose_b)
    if parts is None:
        return None
    return sum(g.area for g in parts), [(g.area, np.array(g.centroid.coords[0])) for g in parts]


def shapely_lenses(curve_a: BoneCurve, pose_a, curve_b: BoneCurve, pose_b):
    """Oracle overlap components as shapely polygons.

    Returns None when the oracle does not apply: an outline end lies inside the other body, or
    a closure crosses the other polygon's boundary. Otherwise the closures lie outside the other
    polygon, so the overlap is bounded by the two outlines alone.
    """
    poly_a, points_a, closure_a = _material_polygon(
        curve_a, pose_a, _oracle_parameters(curve_a, pose_a, curve_b, pose_b)
    )
    poly_b, points_b, closure_b = _material_polygon(
        curve_b, pose_b, _oracle_parameters(curve_b, pose_b, curve_a, pose_a)
    )
    for polygon, points in ((poly_b, points_a), (poly_a, points_b)):
        if polygon.contains(Point(points[0])) or polygon.contains(Point(points[-1])):
            return None
    if (
        closure_a.intersects(closure_b)
        or closure_a.intersects(LineString(points_b))
        or closure_b.intersects(LineString(points_a))
    ):
        return None
    lens = poly_a.intersection(poly_b)
    return [g for g in getattr(lens, "geoms", [lens]) if g.area > 0]


def _total(regions: list[OverlapRegion]) -> tuple[float, NDArray[np.float64]]:
    area = sum(r.area_m2 for r in regions)
    if area == 0.0:
        return 0.0, np.full(2, np.nan)
    return area, sum(r.area_m2 * r.centroid_m for r in regions) / area


def _placed_pair(name_a, name_b, theta, x, penetration, motion_angle, motion_shift):
    """Poses putting A a given vertical ``penetration`` into B (B's frame at the origin), then
    moving the whole scene rigidly."""
    pose_b = np.zeros(3)
    pose_a = np.array([x, 0.0, theta])
    pose_a[1] = -_vertical_clearance(SOURCE[name_a], pose_a, SOURCE[name_b], pose_b) - penetration
    return _moved(pose_a, motion_angle, motion_shift), _moved(pose_b, motion_angle, motion_shift)


def _assert_matches_oracle(name_a, pose_a, name_b, pose_b):
    reference = shapely_overlap(SOURCE[name_a], pose_a, SOURCE[name_b], pose_b)
    assume(reference is not None)
    area_ref, parts = reference
    regions = overlap(PREPARED[name_a], pose_a, PREPARED[name_b], pose_b)
    area, centroid = _total(regions)
    assert area_ref > 0.0
    assert area == pytest.approx(area_ref, rel=ORACLE_AREA_RTOL)
    centroid_ref = sum(a * c for a, c in parts) / area_ref
    assert np.linalg.norm(centroid - centroid_ref) < ORACLE_CENTROID_ATOL_M
    visible = [r for r in regions if r.area_m2 > ORACLE_VISIBLE_AREA_M2]
    assert len(visible) == len([a for a, _ in parts if a > ORACLE_VISIBLE_AREA_M2])


# ----------------------------------------------------------------------------------------------
# Preparation and API
# ----------------------------------------------------------------------------------------------


def test_record_holds_the_prepared_arrays():
    """The kernel's per-curve record is the prepared curve's arrays (the same objects), its
    chunk expansions gathered with the chunks per unit ``u`` as its polynomial."""
    tibia = PREPARED["tibia"]
    record = tibia.arrays
    assert isinstance(record, CurveArrays)
    names = [f.name for f in fields(ContactCurve)][1:]  # without the name
    assert list(CurveArrays._fields) == [*names[:-4], "polynomial"]
    for name in names[:-4]:
        assert getattr(record, name) is getattr(tibia, name)
    polynomial = record.polynomial
    assert isinstance(polynomial, ChunkPolynomial)
    assert polynomial.u0 is tibia.taylor_u0
    assert polynomial.x is tibia.taylor_x and polynomial.y is tibia.taylor_y
    assert polynomial.green is tibia.taylor_green
    assert polynomial.chunks_per_u == (tibia.n_coarse - 1) / CHUNK_SEGMENTS
    assert list(inspect.signature(overlap_regions.py_func).parameters) == [
        "curve_a", "pose_a", "curve_b", "pose_b", "out"]  # fmt: skip


def test_prepared_arrays_are_read_only_and_sized():
    femur = PREPARED["femur"]
    assert femur.n_coarse == DEFAULT_N_COARSE
    assert femur.segment_radius.shape == (DEFAULT_N_COARSE - 1,)
    assert femur.taylor_x.shape[0] == femur.chunk_radius.shape[0] == femur.taylor_u0.shape[0]
    assert femur.taylor_green.shape == (femur.chunk_radius.shape[0], GREEN_COEFFICIENTS,
                                        GREEN_ROWS)  # fmt: skip
    for array in (*femur.arrays[1:-1], *femur.arrays.polynomial[:-1]):
        assert not array.flags.writeable


def test_preparation_rejects_bad_input():
    with pytest.raises(ValueError, match="n_coarse"):
        prepare_contact_curve(FEMUR, MIN_N_COARSE - 1)
    with pytest.raises(ValueError, match="degree"):
        prepare_contact_curve(BoneCurve("x", np.zeros(12), np.zeros(12), 1))


def test_chunk_expansion_is_the_polynomial_to_rounding():
    """The re-expanded polynomial equals the monomial one evaluated in exact arithmetic."""
    femur = PREPARED["femur"]
    u = np.linspace(0.0, 1.0, 37)
    points, _ = evaluate_chunked(femur.taylor_u0, femur.taylor_x, femur.taylor_y, femur.n_coarse, u)
    for ui, point in zip(u, points, strict=True):
        exact = [
            float(sum(Fraction(float(a)) * Fraction(float(ui)) ** k for k, a in enumerate(c)))
            for c in (FEMUR.x_coefficients, FEMUR.y_coefficients)
        ]
        np.testing.assert_allclose(point, exact, rtol=0.0, atol=1e-16)


ARC_QUADRATURE_NODES = 24
"""Gauss-Legendre nodes of the arc oracle: exact to degree 47, against integrands of degree 29."""


def _quadrature_arc_integrals(curve: BoneCurve, u_from, u_to, theta, d):
    """Oracle of ``_arc_integrals``: Gauss-Legendre quadrature of the monomial polynomial
    placed as ``R(theta) P + d``, in one piece (independent of the chunks and tables)."""
    nodes, weights = np.polynomial.legendre.leggauss(ARC_QUADRATURE_NODES)
    half, mid = 0.5 * (u_to - u_from), 0.5 * (u_to + u_from)
    u = mid + half * nodes
    polyval, polyder = np.polynomial.polynomial.polyval, np.polynomial.polynomial.polyder
    p = np.stack([polyval(u, curve.x_coefficients), polyval(u, curve.y_coefficients)])
    dp = np.stack([polyval(u, polyder(curve.x_coefficients)),
                   polyval(u, polyder(curve.y_coefficients))]) * half  # fmt: skip
    rotation = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    x, y = rotation @ p + np.asarray(d)[:, None]
    dx, dy = rotation @ dp
    return (weights @ (x * dy - y * dx), weights @ (x * x * dy), weights @ (y * y * dx))


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(["femur", "tibia"]), u_from=st.floats(0.0, 1.0),
       length=st.floats(-0.4, 0.4), theta=st.floats(-np.pi, np.pi),
       offset_x=st.floats(-0.05, 0.05), offset_y=st.floats(-0.05, 0.05))  # fmt: skip
def test_closed_form_arc_integrals_match_quadrature(name, u_from, length, theta, offset_x,
                                                    offset_y):  # fmt: skip
    """Green's integrals of a placed arc in closed form (the chunks' tabulated
    antiderivatives, one chunk's expansion or chunk by chunk, either direction) equal
    Gauss-Legendre quadrature of the monomial polynomial; placed near the origin, as the
    kernel places them (coordinates relative to an intersection)."""
    u_to = min(max(u_from + length, 0.0), 1.0)
    curve, arrays = SOURCE[name], PREPARED[name].arrays
    middle = curve.local_points([0.5 * (u_from + u_to)])[0]
    rotated = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]]) @ middle
    d = np.array([offset_x, offset_y]) * abs(u_to - u_from) - rotated
    closed = _arc_integrals(arrays.polynomial, u_from, u_to, np.cos(theta), np.sin(theta), *d)
    reference = _quadrature_arc_integrals(curve, u_from, u_to, theta, d)
    # the monomial evaluation of the oracle is good to ~1e-13 m, its integrals to that times
    # the arc's size (and the size squared for the moments)
    ends = curve.local_points([u_from, u_to])
    size = np.hypot(*(ends[1] - ends[0])) + 1e-3
    atols = (1e-13 * size, 1e-13 * size**2, 1e-13 * size**2)
    for value, expected, atol in zip(closed, reference, atols, strict=True):
        assert value == pytest.approx(expected, rel=1e-10, abs=atol)


DENSE_SAMPLES_PER_SEGMENT = 200
"""True-curve samples per coarse segment of the bound checks (against 32 at preparation)."""


def _dense_pieces(name):
    """The prepared outline ``name``, dense samples of its true curve and each sample's
    segment and chunk."""
    prepared = PREPARED[name]
    n_segments = prepared.n_coarse - 1
    u = np.linspace(0.0, 1.0, n_segments * DENSE_SAMPLES_PER_SEGMENT + 1)
    segment = np.minimum((u * n_segments).astype(int), n_segments - 1)
    chunk = np.minimum(segment // CHUNK_SEGMENTS, prepared.chunk_radius.size - 1)
    return prepared, SOURCE[name].local_points(u), segment, chunk


@pytest.mark.parametrize("name", ["femur", "tibia", "ripple"])
def test_bounding_circles_enclose_the_true_curve(name):
    prepared, points, segment, chunk = _dense_pieces(name)
    reach = np.hypot(*(points - prepared.segment_centre[segment]).T)
    assert np.all(reach <= prepared.segment_radius[segment])
    reach = np.hypot(*(points - prepared.chunk_centre[chunk]).T)
    assert np.all(reach <= prepared.chunk_radius[chunk])


@pytest.mark.parametrize("name", ["femur", "tibia", "ripple"])
def test_chord_deviations_bound_the_true_curve(name):
    """Each segment and chunk of the outline lies within its deviation of its chord."""
    prepared, points, segment, chunk = _dense_pieces(name)
    last_vertex = np.minimum((chunk + 1) * CHUNK_SEGMENTS, prepared.n_coarse - 1)
    for first, last, deviation in (
        (segment, segment + 1, prepared.segment_deviation[segment]),
        (chunk * CHUNK_SEGMENTS, last_vertex, prepared.chunk_deviation[chunk]),
    ):
        distance = [
            LineString(prepared.vertex_xy[[i, j]]).distance(Point(p))
            for i, j, p in zip(first, last, points, strict=True)
        ]
        assert np.all(np.array(distance) <= deviation)
    # and the bound is tight: a segment's deviation is not the size of its circle
    assert np.median(prepared.segment_deviation) < 0.1 * np.median(prepared.segment_radius)


SEGMENT_COORDINATE = st.floats(-1e-3, 1e-3, allow_subnormal=False)


@settings(max_examples=500, deadline=None)
@given(points=st.lists(SEGMENT_COORDINATE, min_size=8, max_size=8),
       reach=st.floats(0.0, 5e-4))  # fmt: skip
def test_chord_test_matches_the_distance_of_the_segments(points, reach):
    """``_chords_within`` says whether two segments come within ``reach``, as shapely's
    distance of the two line strings does (cases within rounding of the reach are skipped)."""
    p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y = points
    assume(min(np.hypot(p1x - p0x, p1y - p0y), np.hypot(q1x - q0x, q1y - q0y)) > 1e-9)
    distance = LineString([(p0x, p0y), (p1x, p1y)]).distance(LineString([(q0x, q0y), (q1x, q1y)]))
    assume(abs(distance - reach) > 1e-15)
    assert _chords_within(p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y, reach) == (distance <= reach)


def _brackets(name_a, pose_a, name_b, pose_b):
    """The brackets of A's segments whose vertices' signed distances to B change sign, with
    the kernel's vertex classifications and ``rel`` (A's frame in B's frame)."""
    a, b = PREPARED[name_a].arrays, PREPARED[name_b].arrays
    dtheta = pose_a[2] - pose_b[2]
    gx, gy = pose_a[0] - pose_b[0], pose_a[1] - pose_b[1]
    cb, sb = np.cos(pose_b[2]), np.sin(pose_b[2])
    rel = (np.cos(dtheta), np.sin(dtheta), cb * gx + sb * gy, -sb * gx + cb * gy)
    n_b = b.vertex_u.size
    classes = [_classify_vertex(i, int(i * (n_b - 1) / (a.vertex_u.size - 1)), rel, a, b)
               for i in range(a.vertex_u.size)]  # fmt: skip
    pairs = [(left, right) for left, right in zip(classes[:-1], classes[1:], strict=True)
             if left[0] == right[0] == 1 and (left[3] < 0.0) != (right[3] < 0.0)]  # fmt: skip
    return pairs, rel, a, b


@pytest.mark.parametrize("depth", [1e-5, 1e-4, 1e-3])
@pytest.mark.parametrize("theta", [-0.2, 0.0, 0.3])
def test_simultaneous_newton_finds_the_bracketed_search_s_intersection(depth, theta):
    """Each crossing found by Newton in ``(u, v)`` at once is the one the bracketed search on
    the signed distance finds, to rounding, and lies on both outlines. (Shallower lenses have
    both ends in one segment; the shapely oracle covers them.)"""
    pose_a, pose_b = _placed_pair("femur", "tibia", theta, 0.0, depth, 0.0, np.zeros(2))
    pairs, rel, a, b = _brackets("femur", pose_a, "tibia", pose_b)
    assert len(pairs) == 2
    for (_, ua, va, ga, _), (_, ub, vb, gb, _) in pairs:
        fraction = ga / (ga - gb)
        ok, u, v, px, py = _crossing_newton(ua, ub, ua + (ub - ua) * fraction,
                                            va + (vb - va) * fraction, rel, a.polynomial,
                                            b.polynomial)  # fmt: skip
        ok_ref, _, _, px_ref, py_ref = _find_root(ua, ga, ub, gb, va, rel, a.polynomial,
                                                  b.material_side, b.polynomial)  # fmt: skip
        assert ok and ok_ref
        assert np.hypot(px - px_ref, py - py_ref) < 1e-13
        on_b = to_global(pose_b, PREPARED["tibia"].local_points([v])[0])
        on_a = to_global(pose_a, PREPARED["femur"].local_points([u])[0])
        assert np.hypot(*(on_a - on_b)) < 1e-13
        assert np.hypot(*(to_global(pose_b, [px, py]) - on_b)) <= 2 * ROOT_RESIDUAL_TOL_M


def test_simultaneous_newton_gives_up_where_there_is_no_crossing():
    """A bracket without a crossing (the outlines apart) is left to the bracketed search:
    Newton leaves the bracket or runs out of its steps instead of returning a point."""
    pose_a, pose_b = _placed_pair("femur", "tibia", 0.0, 0.0, 1e-4, 0.0, np.zeros(2))
    pairs, rel, a, b = _brackets("femur", pose_a, "tibia", pose_b)
    (_, ua, va, _, _), (_, ub, _, _, _) = pairs[0]
    lifted = (rel[0], rel[1], rel[2], rel[3] + 1e-3)  # A moved 1 mm out of B
    ok, *_ = _crossing_newton(ua, ub, 0.5 * (ua + ub), va, lifted, a.polynomial, b.polynomial)
    assert not ok


def test_kernel_fills_rows_and_returns_their_count():
    pose_a, pose_b = _placed_pair("femur", "tibia", 0.0, 0.0, 5e-5, 0.0, np.zeros(2))
    out = np.full((MAX_REGIONS, REGION_FIELDS), np.nan)
    n = overlap_regions(PREPARED["femur"].arrays, pose_a, PREPARED["tibia"].arrays, pose_b, out)
    assert n == 1
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1:]))
    region = overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b)[0]
    assert out[0, FIELD_AREA] == region.area_m2


def test_reused_work_arrays_give_the_allocating_kernel_results():
    """The right-hand side passes the same work arrays to every call: left over from a call
    at another pose (here filled with garbage), they change nothing."""
    buffer, candidates = overlap_work(PREPARED["tibia"].chunk_radius.shape[0])
    for theta, depth in ((0.0, 5e-5), (0.2, 1e-4), (-0.1, 3e-4)):
        pose_a, pose_b = _placed_pair("femur", "tibia", theta, 1e-3, depth, 0.3, np.zeros(2))
        fresh, reused = (np.zeros((MAX_REGIONS, REGION_FIELDS)) for _ in range(2))
        buffer[:] = np.nan
        candidates[:] = -1
        n = overlap_regions(PREPARED["femur"].arrays, pose_a, PREPARED["tibia"].arrays,
                            pose_b, fresh)  # fmt: skip
        m = overlap_regions_into(PREPARED["femur"].arrays, pose_a, PREPARED["tibia"].arrays,
                                 pose_b, reused, buffer, candidates)  # fmt: skip
        assert n == m >= 1 and np.array_equal(fresh[:n], reused[:m])


def test_kernel_is_callable_from_compiled_code():
    """The equations of motion call it from nopython code with the ``.arrays`` records."""

    @numba.njit
    def total_area(curve_a, pose_a, curve_b, pose_b, out):
        n = overlap_regions(curve_a, pose_a, curve_b, pose_b, out)
        return out[:n, FIELD_AREA].sum()

    pose_a, pose_b = _placed_pair("femur", "tibia", 0.2, 1e-3, 1e-4, 0.3, np.array([0.01, 0.0]))
    out = np.zeros((MAX_REGIONS, REGION_FIELDS))
    area = total_area(PREPARED["femur"].arrays, pose_a, PREPARED["tibia"].arrays, pose_b, out)
    assert area == _total(overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b))[0]


# ----------------------------------------------------------------------------------------------
# Analytic case: circle against a straight line
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("depth", [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 4e-3])
def test_circle_on_line_matches_the_circular_segment(depth):
    """Area ``R^2 acos((R-d)/R) - (R-d) sqrt(2Rd - d^2)``, centroid on the axis at
    ``4 R sin^3(a) / (3 (2a - sin 2a))`` from the centre, normal perpendicular to the line."""
    radius = CIRCLE_RADIUS_M
    half = np.arccos((radius - depth) / radius)
    area_exact = radius**2 * half - (radius - depth) * np.sqrt(2 * radius * depth - depth**2)
    centroid_from_centre = 4 * radius * np.sin(half) ** 3 / (3 * (2 * half - np.sin(2 * half)))
    # The line sits at y = depth: the circle (bottom at y = 0) dips `depth` into it.
    regions = overlap(PREPARED["circle"], [0.0, 0.0, 0.0], PREPARED["line"], [0.0, depth, 0.0])
    assert len(regions) == 1
    (lens,) = regions
    # A radial error e of the fitted circle shifts the depth by e: dA / A = 1.5 e / depth.
    assert lens.area_m2 == pytest.approx(
        area_exact, rel=EXACT_RTOL + 2.0 * CIRCLE_FIT_ERROR_M / depth
    )
    np.testing.assert_allclose(
        lens.centroid_m, [0.0, radius - centroid_from_centre], rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(lens.normal, [0.0, 1.0], atol=1e-9)
    chord = radius * np.sin(half)
    np.testing.assert_allclose(lens.chord_start_m, [-chord, depth], atol=1e-11)
    np.testing.assert_allclose(lens.chord_end_m, [chord, depth], atol=1e-11)


def test_lens_area_grows_as_depth_to_the_power_one_and_a_half():
    """Near onset a lens between smooth outlines has ``A ~ depth^1.5`` (no jump, no offset)."""
    areas = [
        _total(overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b))[0]
        for pose_a, pose_b in (
            _placed_pair("femur", "tibia", 0.1, 0.0, depth, 0.0, np.zeros(2))
            for depth in (1e-8, 4e-8)
        )
    ]
    assert areas[1] / areas[0] == pytest.approx(8.0, rel=1e-3)


# ----------------------------------------------------------------------------------------------
# Invariants
# ----------------------------------------------------------------------------------------------


def test_no_regions_when_apart():
    assert overlap(PREPARED["femur"], [0.0, 0.01, 0.0], PREPARED["tibia"], [0.0, 0.0, 0.0]) == []
    assert overlap(PREPARED["femur"], [1.0, 1.0, 2.0], PREPARED["tibia"], [0.0, 0.0, 0.0]) == []
    pose_a, pose_b = _placed_pair("femur", "tibia", 0.3, 0.0, -1e-9, 0.0, np.zeros(2))
    assert overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b) == []


def test_default_femur_pushes_up_on_full_extension():
    """At full extension the force on the femur points up, out of the tibia, at its centroid."""
    pose_a, pose_b = _placed_pair("femur", "tibia", 0.0, 0.0, 5e-5, 0.0, np.zeros(2))
    (lens,) = overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b)
    assert lens.normal[1] > 0.98
    chord = lens.chord_end_m - lens.chord_start_m
    assert abs(lens.normal @ chord) < 1e-12 and np.linalg.norm(lens.normal) == pytest.approx(1.0)
    assert min(lens.chord_start_m[0], lens.chord_end_m[0]) < lens.centroid_m[0]
    assert lens.centroid_m[0] < max(lens.chord_start_m[0], lens.chord_end_m[0])


POSES = dict(
    theta=st.floats(-0.5, 1.6),
    x=st.floats(-4e-3, 4e-3),
    log_depth=st.floats(np.log10(MIN_PENETRATION_M), np.log10(MAX_PENETRATION_M)),
    motion_angle=st.floats(-np.pi, np.pi),
    shift_x=st.floats(-0.05, 0.05),
    shift_y=st.floats(-0.05, 0.05),
)


def _regions_match(first: list[OverlapRegion], second: list[OverlapRegion], flip: bool):
    assert len(first) == len(second)
    for r in first:
        (s,) = [s for s in second if np.linalg.norm(s.centroid_m - r.centroid_m) < 1e-9]
        assert s.area_m2 == pytest.approx(r.area_m2, rel=EXACT_RTOL)
        np.testing.assert_allclose(s.centroid_m, r.centroid_m, rtol=0, atol=EXACT_ATOL_M)
        np.testing.assert_allclose(s.normal, -r.normal if flip else r.normal, atol=EXACT_RTOL)
        ends_r = sorted(map(tuple, (r.chord_start_m, r.chord_end_m)))
        ends_s = sorted(map(tuple, (s.chord_start_m, s.chord_end_m)))
        np.testing.assert_allclose(ends_s, ends_r, rtol=0, atol=EXACT_ATOL_M)


@settings(max_examples=150, deadline=None)
@given(**POSES)
def test_swapping_roles_gives_the_same_lenses_with_opposite_normals(
    theta, x, log_depth, motion_angle, shift_x, shift_y
):
    pose_a, pose_b = _placed_pair(
        "femur", "tibia", theta, x, 10**log_depth, motion_angle, np.array([shift_x, shift_y])
    )
    forward = overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b)
    backward = overlap(PREPARED["tibia"], pose_b, PREPARED["femur"], pose_a)
    _regions_match(forward, backward, flip=True)


@settings(max_examples=150, deadline=None)
@given(**POSES)
def test_common_rigid_motion_moves_the_lenses_rigidly(
    theta, x, log_depth, motion_angle, shift_x, shift_y
):
    pose_a, pose_b = _placed_pair("femur", "tibia", theta, x, 10**log_depth, 0.0, np.zeros(2))
    shift = np.array([shift_x, shift_y])
    here = overlap(PREPARED["femur"], pose_a, PREPARED["tibia"], pose_b)
    moved = overlap(
        PREPARED["femur"],
        _moved(pose_a, motion_angle, shift),
        PREPARED["tibia"],
        _moved(pose_b, motion_angle, shift),
    )
    expected = [
        OverlapRegion(
            area_m2=r.area_m2,
            centroid_m=to_global([*shift, motion_angle], r.centroid_m),
            normal=_rotate(r.normal, motion_angle),
            chord_start_m=to_global([*shift, motion_angle], r.chord_start_m),
            chord_end_m=to_global([*shift, motion_angle], r.chord_end_m),
        )
        for r in here
    ]
    _regions_match(expected, moved, flip=False)


@pytest.mark.parametrize(
    ("name_a", "pose_a", "name_b", "pose_b", "n_lenses"),
    [
        ("valleys", [0.0, -2e-4, 0.0], "line", [0.0, 0.0, 0.0], 2),  # W pressed onto a plateau
        # Wide circle 0.05 mm into both humps (it touches them at a depth of 0.36 mm).
        ("wide_circle", [0.0, -4.1e-4, 0.0], "humps", [0.0, 0.0, 0.0], 2),
        ("ripple", [0.0, 1e-3 - 3e-4, 0.0], "line", [0.0, 0.0, 0.0], 5),  # five ripple valleys
        ("line", [0.0, 0.0, 0.0], "ripple", [0.0, 1e-3 - 3e-4, 0.0], 5),  # roles swapped
    ],
)
def test_separate_lenses_are_all_found(name_a, pose_a, name_b, pose_b, n_lenses):
    regions = overlap(PREPARED[name_a], pose_a, PREPARED[name_b], pose_b)
    assert len(regions) == n_lenses
    reference = shapely_overlap(SOURCE[name_a], np.array(pose_a), SOURCE[name_b], np.array(pose_b))
    assert reference is not None
    _, parts = reference
    assert len(parts) == n_lenses
    for area_ref, centroid_ref in parts:
        (lens,) = [r for r in regions if np.linalg.norm(r.centroid_m - centroid_ref) < 1e-5]
        assert lens.area_m2 == pytest.approx(area_ref, rel=ORACLE_AREA_RTOL)


# ----------------------------------------------------------------------------------------------
# Continuity at onset
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("theta", [0.0, 0.4, 1.2])
def test_onset_is_continuous_and_not_missed(theta):
    """Sweep the femur down onto the tibia in 1e-8 m steps through first contact.

    No lens before the independently computed touching height, a lens within one step after
    it, a first force far below ``ONSET_FORCE_LIMIT_N`` and a monotone area."""
    pose_b = np.zeros(3)
    pose_a = np.array([0.0, 0.0, theta])
    touching = -_vertical_clearance(FEMUR, pose_a, TIBIA, pose_b)
    heights = touching + ONSET_STEP_M * np.arange(30, -100, -1) + 0.5 * ONSET_STEP_M
    areas = np.array(
        [
            _total(overlap(PREPARED["femur"], [0.0, y, theta], PREPARED["tibia"], pose_b))[0]
            for y in heights
        ]
    )
    assert np.all(areas[heights > touching] == 0.0)
    first = int(np.flatnonzero(areas > 0.0)[0])
    assert heights[first] > touching - ONSET_STEP_M
    assert CONTACT_STIFFNESS_N_PER_M2 * areas[first] < ONSET_FORCE_LIMIT_N
    assert np.all(np.diff(areas[first:]) > 0.0)


# ----------------------------------------------------------------------------------------------
# Oracle: thousands of random poses against shapely
# ----------------------------------------------------------------------------------------------


@settings(max_examples=ORACLE_EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(**POSES)
def test_femur_on_tibia_matches_shapely(theta, x, log_depth, motion_angle, shift_x, shift_y):
    pose_a, pose_b = _placed_pair(
        "femur", "tibia", theta, x, 10**log_depth, motion_angle, np.array([shift_x, shift_y])
    )
    _assert_matches_oracle("femur", pose_a, "tibia", pose_b)


@settings(max_examples=ORACLE_EXAMPLES // 2, deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(
    theta=st.floats(-0.3, 0.3),
    x=st.floats(-8e-3, 8e-3),
    log_depth=POSES["log_depth"],
    motion_angle=POSES["motion_angle"],
    shift_x=POSES["shift_x"],
    shift_y=POSES["shift_y"],
)
def test_circle_on_humps_matches_shapely(theta, x, log_depth, motion_angle, shift_x, shift_y):
    pose_a, pose_b = _placed_pair(
        "wide_circle", "humps", theta, x, 10**log_depth, motion_angle, np.array([shift_x, shift_y])
    )
    _assert_matches_oracle("wide_circle", pose_a, "humps", pose_b)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    theta=st.floats(-0.3, 0.3),
    y=st.floats(-5e-3, 5e-3),
    log_depth=POSES["log_depth"],
)
def test_patella_on_trochlea_matches_shapely(theta, y, log_depth):
    """The patello-femoral pair, pushed posteriorly (the scene is turned by a quarter turn so
    that the push is downwards for the clearance search)."""
    quarter_turn = np.pi / 2
    pose_b = np.array([0.0, 0.0, quarter_turn])
    pose_a = _moved(np.array([0.0, y, theta]), quarter_turn, np.zeros(2))
    pose_a[1] -= (
        _vertical_clearance(SOURCE["patella"], pose_a, SOURCE["femur_trochlea"], pose_b)
        + 10**log_depth
    )
    _assert_matches_oracle("patella", pose_a, "femur_trochlea", pose_b)


def test_an_outline_end_inside_the_other_body_is_skipped():
    """Documented limitation: an overlap not closed by two intersections gives no lens. A 10 mm
    plateau lifted 1 mm into the circle has both ends inside it and crosses it nowhere."""
    short = prepare_contact_curve(
        _graph_curve("short", -0.005, 0.005, np.polynomial.Polynomial([0.0]), -1)
    )
    assert overlap(PREPARED["circle"], [0.0, 0.0, 0.0], short, [0.0, 1e-3, 0.0]) == []
    # One end inside: the lens is open on one side, so it is skipped too.
    assert overlap(PREPARED["circle"], [0.0, 0.0, 0.0], short, [0.004, 1e-3, 0.0]) == []


def test_an_outline_is_prepared_once_and_shared_read_only():
    """Every assembled model needs its outlines prepared (~60 ms each): the same outline
    (coefficients, side, resolution) gives the same read-only arrays without recomputing."""
    from kneesim.forces.contact import _prepared

    curve = BoneCurve("probe", np.array([0.0, 0.03, 0.0]), np.array([0.01, 0.0, -0.02]), 1)
    first = prepare_contact_curve(curve)
    misses = _prepared.cache_info().misses
    again = prepare_contact_curve(BoneCurve("probe", curve.x_coefficients.copy(),
                                            curve.y_coefficients.copy(), 1))  # fmt: skip
    assert again is first and _prepared.cache_info().misses == misses
    assert not first.vertex_xy.flags.writeable
    shifted = prepare_contact_curve(BoneCurve("probe", curve.x_coefficients + [1e-3, 0, 0],
                                              curve.y_coefficients, 1))  # fmt: skip
    assert shifted is not first
    np.testing.assert_allclose(shifted.vertex_xy[:, 0], first.vertex_xy[:, 0] + 1e-3, atol=1e-15)
