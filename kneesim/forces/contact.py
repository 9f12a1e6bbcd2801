"""Deformable contact between two placed bone outlines (Granados 2015, section 4.8).

Governing equations
-------------------
Each bone's articular outline is a parametric polynomial ``P(u) = (X(u), Y(u))``, ``u in
[0, 1]`` (``kneesim.geometry.curves``), placed by its body pose ``(X0, Y0, theta)`` as
``R = R0 + T r``. The bone (its cartilage) lies on the ``material_side`` of the outline. Where
two placed outlines interpenetrate, each lens of overlap ``Omega_k`` between two consecutive
intersections ``I_k``, ``I_k+1`` of the outlines produces an elastic-foundation force::

    F_k = k_c A_k n_k       on body A, applied at c_k      (thesis: F = k A)
    -F_k                    on body B, applied at c_k      (action = reaction)

    A_k = integral over Omega_k of dA                                  [m^2]
    c_k = (1 / A_k) integral over Omega_k of (x, y) dA                 [m]
    n_k = unit vector perpendicular to the chord I_k -> I_k+1, pointing out of B's material
          (into A's material side), the direction of the force on A    [-]

The stiffness ``k_c`` [N/m^2] is the caller's; this module supplies ``A_k``, ``c_k``, ``n_k``
and the chord. There are no lenses without overlap, and the force ``k_c A_k`` is continuous at
onset: ``A_k`` grows from exactly zero.

Exact evaluation (instead of the thesis's coarse and 100,000-point meshes, polyfit and trapz)
--------------------------------------------------------------------------------------------
*Culling.* Each outline is cut into ``n_coarse - 1`` segments at ``u_i = i / (n_coarse - 1)``
and into chunks of :data:`CHUNK_SEGMENTS` segments. Every segment and chunk carries a circle
that encloses the true curve over its ``u`` range, not only its vertices, and a bound on the
curve's distance from the piece's chord (its first to its last vertex): a few micrometres for
a default segment, a fraction of a millimetre for a chunk (both sized at preparation from
dense samples plus a safe bound on the curve between samples). Two pieces of A and B can
share a point only if their circles meet and their chords come within the sum of their
deviations. A segment of A is active if it passes that test with a segment of B inside a
chunk of B that passes it with A's segment and with A's chunk; all other segments are
skipped. The active segments are those that cross B, or run within micrometres of it: about
two per call on the seated knee, where the circles alone let through sixteen (the whole
stretch where the conforming outlines are within a millimetre). A call costs O(segments near
the contact), not O(n^2).
All work is done in B's local frame: only A's circle centres and vertices are transformed.

*Intersections.* At both vertices of an active segment of A the signed distance ``g(u)`` from
``P_A(u)`` to B (positive outside B's material) and its slope ``g'(u) = n_B . P_A'(u)`` are
computed exactly by projecting the point onto B's polynomial (Newton on ``(P_B(v) - p) .
P_B'(v) = 0``). A sign change of ``g`` over the segment brackets an intersection. If ``g``
keeps its class but ``g'`` changes sign, the stationary point of ``g`` (a near-tangency of
the outlines) is located by Newton on ``g' = 0``; if ``g`` changes class there, the segment
holds two intersections, bracketed on either side. This is what makes onset continuous: at
first contact both intersections are born together at the tangency, however small the lens,
so the area grows from exactly zero (``A ~ depth^1.5``) and no crossing is missed. Each
bracket is refined by Newton on ``P_A(u) = P_B(v)`` in both parameters at once, from the
secant point, to ~1e-15 m (one evaluation of each curve per step); where that leaves the
bracket or does not converge (near a tangency), by bracketed Newton on ``g(u) = 0``, which
projects onto B at each step. Brackets are disjoint, so no intersection is found twice.

*Accuracy of evaluation.* The degree-10 monomial coefficients reach several hundred while
``X(u)`` is ~0.05 m, so evaluation in the monomial basis loses ~1e-13 m to cancellation. Each
chunk therefore carries the same polynomial re-expanded exactly (rational arithmetic) about
the chunk's middle ``u0`` (``|u - u0| <= 1/16``); evaluated there it is accurate to ~1e-17 m.

*Area and centroid.* With ``I_k`` entering and ``I_k+1`` leaving B along A, the closed loop
``A: u_k -> u_k+1`` then ``B: v_k+1 -> v_k`` bounds the lens. By Green's theorem::

    A_k = 1/2 closed-integral (x dy - y dx)
    A_k c_k,x = closed-integral x^2 / 2 dy,    A_k c_k,y = -closed-integral y^2 / 2 dx

Coordinates are taken relative to ``I_k`` to avoid cancellation for tiny lenses. Each arc's
integrals are evaluated in closed form. On an arc, the placed curve is ``X = R q(t) + e``:
``q(t) = P(u0 + t) - P(u0)`` is a chunk's expansion without its constant term, ``R`` the
rotation of the curve's body into B's frame and ``e`` a constant. Expanding the integrands in
``q`` and ``dq`` leaves ten integrals of ``q`` alone. Seven of them are exact differentials
(``q_x dq_x``, ``q_x^2 dq_x``, and ``d(q_x q_y) = q_x dq_y + q_y dq_x``, ``d(q_x^2 q_y) =
2 q_x q_y dq_x + q_x^2 dq_y``, ...), so they follow from ``q`` at the arc's ends. Three are
not: ``integral q_x dq_y``, ``integral q_x q_y dq_x`` and ``integral q_x q_y dq_y``. Their
antiderivatives (polynomials of degree <= 30 in ``t``) are tabulated per chunk at preparation
(``taylor_green``). So an arc costs its end values, not quadrature nodes, and the result is
exact up to rounding, as a Gauss-Legendre rule of 16 nodes (exact to degree 31 for these
degree-29 integrands) would be. An arc no longer than a chunk is evaluated in the expansion
of the chunk holding its middle (``|t|`` at most one chunk length); a longer one chunk by
chunk.

A pair is a lens only if B's arc runs the way B's material side requires (``s_A = s_B
sign(v_k - v_k+1)``), no other intersection lies between ``v_k`` and ``v_k+1`` on B, and the
signed area has the orientation of A's material.

Deliberately not modelled
-------------------------
* Contact at a curve end. Beyond an end, B is treated as continuing along its end tangent
  only to keep ``g`` continuous (so a crossing next to the end is still bracketed); a zero of
  ``g`` on that extension is not an intersection. An overlap that is not closed by two
  intersections of the outlines (an outline end lying inside the other body) is skipped, so
  its force vanishes. The default outlines keep their ends far from the contact zones.
* Overlap regions bounded by more than one arc of each curve (not a lens); lenses beyond
  :data:`MAX_REGIONS` are dropped.
* Features finer than the coarse resolution: at most one tangency (stationary point of ``g``)
  per segment, and penetrations smaller than B's radius of curvature (so that the foot point
  on B is unique). Default segments are <= 0.7 mm, the smallest default radius is ~2 mm.
* Friction, cartilage thickness variation and any depth dependence of the stiffness.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from fractions import Fraction
from functools import lru_cache
from math import comb
from typing import NamedTuple

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from kneesim.geometry.curves import BoneCurve

POLYNOMIAL_DEGREE = 10
"""Degree of the outline polynomials (thesis Eqs. 24-30)."""
N_COEFFICIENTS = POLYNOMIAL_DEGREE + 1
DERIVATIVE_ROWS = 3
"""Rows of a chunk's coefficient table: the polynomial, its first and second derivative."""

MAX_REGIONS = 8
"""Rows of the kernel's output; far more lenses than two smooth outlines can form."""
REGION_FIELDS = 9
"""Columns: area, centroid X, Y, normal nx, ny, chord start X, Y, chord end X, Y."""
FIELD_AREA = 0  # [m^2]
FIELD_CENTROID_X = 1  # [m], global
FIELD_CENTROID_Y = 2
FIELD_NORMAL_X = 3  # [-], global unit vector, direction of the force on body A
FIELD_NORMAL_Y = 4
FIELD_CHORD_START_X = 5  # [m], global, intersection where A enters B's material
FIELD_CHORD_START_Y = 6
FIELD_CHORD_END_X = 7  # [m], global, intersection where A leaves B's material
FIELD_CHORD_END_Y = 8

DEFAULT_N_COARSE = 129
"""Coarse vertices per curve: 128 segments of <= 0.7 mm on the default outlines (8 chunks),
short against their smallest radius of curvature (~2 mm)."""
MIN_N_COARSE = 3
"""At least two segments."""
CHUNK_SEGMENTS = 16
"""Segments per culling chunk: few chunk pairs to test, few segment circles per chunk."""

MAX_INTERSECTIONS = 4 * MAX_REGIONS
"""Intersection buffer: two per lens plus unpaired ones at curve ends, with room to spare."""
INTERSECTION_FIELDS = 5
_INT_U, _INT_V, _INT_X, _INT_Y, _INT_ENTRY = range(INTERSECTION_FIELDS)

GREEN_ROWS = 3
"""Columns of a chunk's antiderivative table: ``integral q_x dq_y``, ``integral q_x q_y dq_x``
and ``integral q_x q_y dq_y`` (see "Area and centroid")."""
GREEN_COEFFICIENTS = 3 * POLYNOMIAL_DEGREE + 1
"""The antiderivative of a product of two curve coordinates and a derivative has degree
``3 * 10 - 1 + 1 = 30``."""

VERTEX_PROJECTION_TOL_M = 1e-10
"""Foot-point Newton step [m] that ends a vertex classification. ``g`` is stationary in the
foot parameter, so its error is second order (~1e-20 m / radius); only the sign of ``g'`` is
used there."""
REFINE_PROJECTION_TOL_M = 1e-13
"""Foot-point Newton step [m] that ends a projection during refinement: the foot parameter
closes the Green's-theorem loop, so it is converged far below any lens dimension."""
MAX_PROJECTION_ITERATIONS = 40
"""Newton from the predicted foot point needs 2-3 steps; the cap only guards non-convergence."""
GAUSS_NEWTON_FRACTION = 0.1
"""If ``(P_B - p) . P_B''`` makes the Newton curvature smaller than this fraction of
``|P_B'|^2`` (point near B's centre of curvature), the Gauss-Newton curvature is used."""

ROOT_RESIDUAL_TOL_M = 1e-15
"""``|g|`` [m] at which an intersection is converged: ~20 ulp of a 5 cm coordinate."""
ROOT_STEP_TOL_M = 1e-14
"""Bracket length along A [m] at which refinement stops even if ``|g|`` is above tolerance."""
ROOT_ACCEPT_TOL_M = 1e-10
"""A bracket whose ``|g|`` stays above this [m] is a jump of the foot point, not a crossing."""
TURN_STEP_TOL_M = 1e-13
"""Newton step along A [m] at which a stationary point of ``g`` is converged (``g`` is then
exact to second order)."""
MAX_ROOT_ITERATIONS = 80
"""Bisection fallback halves a 1 mm bracket to 1e-14 m in ~37 steps; Newton needs ~4."""
CROSSING_NEWTON_ITERATIONS = 8
"""Steps of the simultaneous Newton of an intersection from its secant point: it converges
quadratically, in 3-4 steps, where the outlines cross at an angle; one that needs more is
near a tangency and is left to the bracketed search."""

FOOT_FAILED = 0
"""Foot-point status: Newton did not converge."""
FOOT_INTERIOR = 1
"""Foot-point status: the nearest point of B is interior to B (``0 < v < 1``)."""
FOOT_AT_END = 2
"""Foot-point status: the nearest point is an end of B. ``g`` is then measured from that end
along B's end normal, as if B continued straight; this keeps ``g`` continuous along A, so a
crossing next to B's end is still bracketed, but a zero of ``g`` is only accepted as an
intersection with an interior foot."""

CIRCLE_SAMPLES_PER_SEGMENT = 32
"""Dense samples per coarse segment used to size the bounding circles at preparation."""
CIRCLE_GAP_SAFETY = 2.0
"""Factor on the bound ``speed * du / 2`` of the curve between dense samples (the speed
varies within a gap)."""
CIRCLE_RADIUS_PAD_M = 1e-9
"""Absolute padding of circle radii [m], above rounding and below any depth of interest."""


# ----------------------------------------------------------------------------------------------
# Python-side preparation
# ----------------------------------------------------------------------------------------------


class ChunkPolynomial(NamedTuple):
    """A curve's polynomial as the kernel evaluates it: the chunk expansions of
    :class:`ContactCurve` (``taylor_u0``, ``taylor_x``, ``taylor_y``), their Green's
    antiderivatives (``taylor_green``) and ``chunks_per_u`` = ``(n - 1) / CHUNK_SEGMENTS``,
    the chunks per unit ``u`` [-] (maps ``u`` to its chunk)."""

    u0: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    green: NDArray[np.float64]
    chunks_per_u: float


@dataclass(frozen=True, eq=False)
class ContactCurve:
    """Numba-ready arrays of one outline for :func:`overlap_regions` (all read-only, bone frame).

    Attributes
    ----------
    name : str
        Name of the source :class:`BoneCurve`.
    material_side : float
        +1.0 bone left of increasing ``u``, -1.0 right.
    vertex_u : (n,) array
        Coarse parameters ``i / (n - 1)`` [-].
    vertex_xy : (n, 2) array
        Curve points at ``vertex_u`` [m].
    vertex_tangent : (n, 2) array
        ``dP/du`` at ``vertex_u`` [m per unit u].
    segment_centre, segment_radius : (n - 1, 2), (n - 1,) arrays
        Circles enclosing the true curve over each segment ``[u_i, u_i+1]`` [m].
    segment_deviation : (n - 1,) array
        Bound on the distance of the true curve over each segment from the segment's chord
        ``vertex_xy[i] -> vertex_xy[i + 1]`` [m] (a few micrometres on the default outlines).
    chunk_centre, chunk_radius : (m, 2), (m,) arrays
        Circles enclosing the true curve over each chunk of :data:`CHUNK_SEGMENTS` segments [m].
    chunk_deviation : (m,) array
        Bound on the distance of the true curve over each chunk from the chunk's chord
        (between its first and last vertex) [m].
    taylor_u0 : (m,) array
        Expansion parameter of each chunk (middle of its ``u`` range) [-].
    taylor_x, taylor_y : (m, 3, 11) arrays
        The outline polynomial re-expanded about ``taylor_u0``, ``X(u) = sum_k c_k (u -
        u0)^k`` [m], lowest power first (row 0), and the coefficients of its first (row 1)
        and second (row 2) derivative.
    taylor_green : (m, 31, 3) array
        Per chunk, the coefficients (lowest power first, one row per power) of the
        antiderivatives in ``t = u - u0`` (zero at ``t = 0``) of ``q_x q_y'``, ``q_x q_y
        q_x'`` and ``q_x q_y q_y'`` (the columns), with ``q(t) = P(u0 + t) - P(u0)`` [m^2,
        m^3, m^3] (:data:`GREEN_ROWS`; "Area and centroid" above).
    """

    name: str
    material_side: float
    vertex_u: NDArray[np.float64]
    vertex_xy: NDArray[np.float64]
    vertex_tangent: NDArray[np.float64]
    segment_centre: NDArray[np.float64]
    segment_radius: NDArray[np.float64]
    segment_deviation: NDArray[np.float64]
    chunk_centre: NDArray[np.float64]
    chunk_radius: NDArray[np.float64]
    chunk_deviation: NDArray[np.float64]
    taylor_u0: NDArray[np.float64]
    taylor_x: NDArray[np.float64]
    taylor_y: NDArray[np.float64]
    taylor_green: NDArray[np.float64]

    @property
    def arrays(self) -> CurveArrays:
        """This curve's record for the compiled kernel (:func:`overlap_regions`)."""
        polynomial = ChunkPolynomial(
            self.taylor_u0, self.taylor_x, self.taylor_y, self.taylor_green,
            (self.n_coarse - 1) / CHUNK_SEGMENTS,
        )  # fmt: skip
        return CurveArrays(
            *(getattr(self, name) for name in CurveArrays._fields[:-1]), polynomial=polynomial
        )

    @property
    def n_coarse(self) -> int:
        """Number of coarse vertices."""
        return int(self.vertex_u.shape[0])

    def local_points(self, u: ArrayLike) -> NDArray[np.float64]:
        """Accurate curve points ``(len(u), 2)`` in the bone frame [m] (chunk expansions)."""
        return evaluate_chunked(self.taylor_u0, self.taylor_x, self.taylor_y, self.n_coarse, u)[0]


#: Fields of :class:`ContactCurve` that :class:`CurveArrays` holds as they are (all but the
#: name and the chunk expansions).
_RECORD_FIELDS = [(f.name, f.type) for f in fields(ContactCurve) if f.name != "name"
                  and not f.name.startswith("taylor_")]  # fmt: skip

CurveArrays = NamedTuple("CurveArrays", [*_RECORD_FIELDS, ("polynomial", ChunkPolynomial)])
CurveArrays.__doc__ = """One outline's compiled data: the record the overlap kernel takes per curve.

The fields are those of :class:`ContactCurve` (the same arrays, bone frame), its chunk
expansions gathered in ``polynomial`` (:class:`ChunkPolynomial`). numba passes a named tuple
as one value and reads a field as a member of it; the helpers that evaluate a curve take only
its ``polynomial`` (and material side), so their calls pass no more values than separate
arrays would.
"""


@dataclass(frozen=True, eq=False)
class OverlapRegion:
    """One lens of overlap between two placed outlines (global frame).

    Attributes
    ----------
    area_m2 : float
        Overlap area ``A`` [m^2]; the contact force magnitude is ``k_c A``.
    centroid_m : (2,) array
        Centroid of the lens, the force's point of application [m].
    normal : (2,) array
        Unit vector perpendicular to the chord, direction of the force on body A [-].
    chord_start_m, chord_end_m : (2,) arrays
        Intersections where A enters and leaves B's material (in A's ``u`` order) [m].
    """

    area_m2: float
    centroid_m: NDArray[np.float64]
    normal: NDArray[np.float64]
    chord_start_m: NDArray[np.float64]
    chord_end_m: NDArray[np.float64]


def _padded_coefficients(coefficients: ArrayLike) -> NDArray[np.float64]:
    """Coefficients padded with zeros to :data:`N_COEFFICIENTS` (lowest power first)."""
    c = np.asarray(coefficients, dtype=float).ravel()
    if c.size > N_COEFFICIENTS:
        raise ValueError(f"outline polynomials have at most degree {POLYNOMIAL_DEGREE}")
    out = np.zeros(N_COEFFICIENTS)
    out[: c.size] = c
    return out


def taylor_shift(coefficients: ArrayLike, centre: float) -> NDArray[np.float64]:
    """Coefficients of ``p(u0 + t)`` in powers of ``t``, computed exactly, then rounded.

    ``c_j = sum_{k >= j} a_k C(k, j) u0^(k - j)`` in rational arithmetic, so the only error
    is the final rounding of each ``c_j`` (float inputs are exact rationals).
    """
    a = [Fraction(float(ak)) for ak in np.asarray(coefficients, dtype=float)]
    u0 = Fraction(float(centre))
    shifted = [
        sum((a[k] * comb(k, j) * u0 ** (k - j) for k in range(j, len(a))), Fraction(0))
        for j in range(len(a))
    ]
    return np.array([float(c) for c in shifted])


def _derivative_table(coefficients: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(3, 11)`` table: coefficients, and those of the first and second derivative (padded)."""
    table = np.zeros((DERIVATIVE_ROWS, N_COEFFICIENTS))
    table[0] = coefficients
    for row in range(1, DERIVATIVE_ROWS):
        d = np.polynomial.polynomial.polyder(table[row - 1])
        table[row, : d.size] = d
    return table


def _green_table(x_coefficients: NDArray[np.float64],
                 y_coefficients: NDArray[np.float64]) -> NDArray[np.float64]:  # fmt: skip
    """``(GREEN_COEFFICIENTS, GREEN_ROWS)`` antiderivatives of one chunk expansion (see
    :class:`ContactCurve`, ``taylor_green``), computed exactly from the rounded expansion
    coefficients, then rounded."""
    qx = [Fraction(0)] + [Fraction(float(c)) for c in x_coefficients[1:]]
    qy = [Fraction(0)] + [Fraction(float(c)) for c in y_coefficients[1:]]

    def times(a: list[Fraction], b: list[Fraction]) -> list[Fraction]:
        out = [Fraction(0)] * (len(a) + len(b) - 1)
        for i, ai in enumerate(a):
            if ai:
                for j, bj in enumerate(b):
                    out[i + j] += ai * bj
        return out

    def derivative(a: list[Fraction]) -> list[Fraction]:
        return [k * a[k] for k in range(1, len(a))]

    def antiderivative(a: list[Fraction]) -> list[Fraction]:
        return [Fraction(0)] + [a[k] / (k + 1) for k in range(len(a))]

    qxy = times(qx, qy)
    table = np.zeros((GREEN_COEFFICIENTS, GREEN_ROWS))
    integrands = (times(qx, derivative(qy)), times(qxy, derivative(qx)),
                  times(qxy, derivative(qy)))  # fmt: skip
    for row, integrand in enumerate(integrands):
        coefficients = antiderivative(integrand)
        table[: len(coefficients), row] = [float(c) for c in coefficients]
    return table


def _chunk_bounds(n_coarse: int) -> list[tuple[int, int]]:
    """First and last vertex index of each chunk (consecutive chunks share a vertex)."""
    n_segments = n_coarse - 1
    return [
        (first, min(first + CHUNK_SEGMENTS, n_segments))
        for first in range(0, n_segments, CHUNK_SEGMENTS)
    ]


def evaluate_chunked(
    taylor_u0: NDArray[np.float64],
    taylor_x: NDArray[np.float64],
    taylor_y: NDArray[np.float64],
    n_coarse: int,
    u: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points and ``d/du`` of a chunk-expanded outline (vectorised twin of the kernel's).

    Returns
    -------
    points, tangents : (len(u), 2) arrays [m], [m per unit u]
    """
    u = np.asarray(u, dtype=float)
    chunk = np.clip((u * ((n_coarse - 1) / CHUNK_SEGMENTS)).astype(int), 0, taylor_u0.size - 1)
    t = u - taylor_u0[chunk]

    def horner(table: NDArray[np.float64], row: int) -> NDArray[np.float64]:
        coefficients = table[chunk, row]
        value = coefficients[..., -1].copy()
        for k in range(N_COEFFICIENTS - 2, -1, -1):
            value = value * t + coefficients[..., k]
        return value

    points = np.stack([horner(taylor_x, 0), horner(taylor_y, 0)], axis=-1)
    tangents = np.stack([horner(taylor_x, 1), horner(taylor_y, 1)], axis=-1)
    return points, tangents


def _bounding_circle(
    evaluate: Callable[[ArrayLike], tuple[NDArray[np.float64], NDArray[np.float64]]],
    u_lo: float,
    u_hi: float,
    n_segments: int,
) -> tuple[NDArray[np.float64], float]:
    """Circle (centre [m], radius [m]) enclosing the true curve over ``[u_lo, u_hi]``.

    Dense samples give the extent; any curve point lies within ``speed * du / 2`` of a sample,
    which is added with a safety factor for the variation of the speed within a gap.
    """
    u = np.linspace(u_lo, u_hi, n_segments * CIRCLE_SAMPLES_PER_SEGMENT + 1)
    points, tangents = evaluate(u)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    extent = float(np.max(np.hypot(*(points - centre).T)))
    gap = CIRCLE_GAP_SAFETY * 0.5 * float(np.max(np.hypot(*tangents.T))) * (u[1] - u[0])
    return centre, extent + gap + CIRCLE_RADIUS_PAD_M


def _chord_deviations(
    evaluate: Callable[[ArrayLike], tuple[NDArray[np.float64], NDArray[np.float64]]],
    u_lo: ArrayLike,
    u_hi: ArrayLike,
    n_segments: int,
) -> NDArray[np.float64]:
    """Bounds [m] on the distance of the true curve over each ``[u_lo, u_hi]`` from its chord
    (pieces of ``n_segments`` segments each).

    The distance from the chord is convex along a straight line, so over the polyline of
    dense samples it is largest at a sample; the curve lies within ``du^2 max|P''| / 8`` of
    that polyline (the error of linear interpolation), which is added with the safety factor
    of :func:`_bounding_circle` (``|P''|`` from the samples' tangents).
    """
    fraction = np.linspace(0.0, 1.0, n_segments * CIRCLE_SAMPLES_PER_SEGMENT + 1)
    u_lo, u_hi = np.asarray(u_lo, dtype=float), np.asarray(u_hi, dtype=float)
    u = u_lo[:, None] + (u_hi - u_lo)[:, None] * fraction  # (pieces, samples)
    du = (u_hi - u_lo) * fraction[1]
    points, tangents = evaluate(u)
    start, chord = points[:, :1], points[:, -1:] - points[:, :1]
    along = np.clip(np.sum((points - start) * chord, axis=-1) / np.sum(chord * chord, axis=-1),
                    0.0, 1.0)  # fmt: skip
    distance = np.max(np.linalg.norm(points - start - along[..., None] * chord, axis=-1), axis=1)
    second = np.max(np.linalg.norm(np.diff(tangents, axis=1), axis=-1), axis=1) / du
    return distance + CIRCLE_GAP_SAFETY * du * du * second / 8.0 + CIRCLE_RADIUS_PAD_M


def _read_only(array: ArrayLike) -> NDArray[np.float64]:
    """C-contiguous float64 copy that cannot be written to."""
    out = np.ascontiguousarray(array, dtype=np.float64)
    out.flags.writeable = False
    return out


def prepare_contact_curve(curve: BoneCurve, n_coarse: int = DEFAULT_N_COARSE) -> ContactCurve:
    """Precompute the kernel arrays of one outline (once per curve, not per call).

    The exact Taylor expansions and the bounding circles take ~60 ms per outline, and every
    assembled model needs its outlines (every case of a sweep assembles one), so the result
    is kept per outline (its coefficients, side and ``n_coarse``: the same outline gives the
    same, read-only arrays) for the :data:`PREPARED_CURVES_KEPT` most recent outlines.

    Parameters
    ----------
    curve : BoneCurve
        Outline in its bone frame (coefficients [m], lowest power first, degree <= 10).
    n_coarse : int
        Coarse vertices at equally spaced ``u``. Segments must stay short against the radii
        of curvature (at most one tangency with the other outline per segment).

    Returns
    -------
    ContactCurve
    """
    if n_coarse < MIN_N_COARSE:
        raise ValueError(f"n_coarse must be at least {MIN_N_COARSE}, got {n_coarse}")
    x = np.ascontiguousarray(curve.x_coefficients, dtype=np.float64)
    y = np.ascontiguousarray(curve.y_coefficients, dtype=np.float64)
    return _prepared(curve.name, x.tobytes(), y.tobytes(), int(curve.material_side), n_coarse)


#: Prepared outlines kept (:func:`prepare_contact_curve`): a sensitivity study's worker meets
#: two to eight outlines per sampled knee; each is ~13 kB of arrays.
PREPARED_CURVES_KEPT = 256


@lru_cache(maxsize=PREPARED_CURVES_KEPT)
def _prepared(name: str, x_bytes: bytes, y_bytes: bytes, material_side: int,
              n_coarse: int) -> ContactCurve:  # fmt: skip
    x_coefficients = _padded_coefficients(np.frombuffer(x_bytes))
    y_coefficients = _padded_coefficients(np.frombuffer(y_bytes))
    bounds = _chunk_bounds(n_coarse)
    vertex_u = np.linspace(0.0, 1.0, n_coarse)
    taylor_u0 = np.array([0.5 * (vertex_u[lo] + vertex_u[hi]) for lo, hi in bounds])
    taylor_x = np.array([_derivative_table(taylor_shift(x_coefficients, u0)) for u0 in taylor_u0])
    taylor_y = np.array([_derivative_table(taylor_shift(y_coefficients, u0)) for u0 in taylor_u0])

    def evaluate(u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return evaluate_chunked(taylor_u0, taylor_x, taylor_y, n_coarse, u)

    vertex_xy, vertex_tangent = evaluate(vertex_u)
    # (u range, segments) of each segment and of each chunk
    segment_spans = [(vertex_u[i], vertex_u[i + 1], 1) for i in range(n_coarse - 1)]
    chunk_spans = [(vertex_u[lo], vertex_u[hi], hi - lo) for lo, hi in bounds]
    segments = [_bounding_circle(evaluate, *span) for span in segment_spans]
    chunks = [_bounding_circle(evaluate, *span) for span in chunk_spans]
    return ContactCurve(
        name=name,
        material_side=float(material_side),
        vertex_u=_read_only(vertex_u),
        vertex_xy=_read_only(vertex_xy),
        vertex_tangent=_read_only(vertex_tangent),
        segment_centre=_read_only([c for c, _ in segments]),
        segment_radius=_read_only([r for _, r in segments]),
        segment_deviation=_read_only(
            _chord_deviations(evaluate, vertex_u[:-1], vertex_u[1:], n_segments=1)
        ),
        chunk_centre=_read_only([c for c, _ in chunks]),
        chunk_radius=_read_only([r for _, r in chunks]),
        chunk_deviation=_read_only(
            [_chord_deviations(evaluate, [lo], [hi], n)[0] for lo, hi, n in chunk_spans]
        ),
        taylor_u0=_read_only(taylor_u0),
        taylor_x=_read_only(taylor_x),
        taylor_y=_read_only(taylor_y),
        taylor_green=_read_only(
            [_green_table(tx[0], ty[0]) for tx, ty in zip(taylor_x, taylor_y, strict=True)]
        ),
    )


# ----------------------------------------------------------------------------------------------
# Compiled kernel. Each curve is one :class:`CurveArrays` record (``a`` for A, ``b`` for B);
# the helpers that evaluate a curve take its :class:`ChunkPolynomial` (``poly_a``, ``poly_b``)
# and B's material side ``side_b``; ``rel = (cos, sin, tx, ty)`` maps A's frame into B's.
# ``fastmath={"contract"}`` only allows fused multiply-adds (no reassociation, NaN rules kept).
# The helpers never allocate, so they are compiled without Numba's reference-counting runtime
# (``_nrt=False``, the workaround the Numba maintainers give in numba/numba#2345 and #2350):
# otherwise every nested call that receives arrays performs atomic incref/decref pairs, which
# measured ~45 % of the kernel's time. Only :func:`overlap_regions` (which allocates its two
# small work buffers) uses the runtime. numba compiles a helper once per argument type, and a
# constant argument (a count starting at 0) has its own literal type: such values are passed
# through ``int()`` so that each helper is compiled once. The helpers are not inlined by numba
# (``inline="always"``), although that would compile fewer functions: inlined, LLVM fuses
# other multiply-adds (``contract``), which moved the accelerations by ~2e-14 (relative) and
# with them an integrator's step sequence.
# ----------------------------------------------------------------------------------------------

_JIT = {"cache": True, "fastmath": {"contract"}, "_nrt": False}


@numba.njit(**_JIT)
def _estrin(c, t, t2, t4, t8):
    """Degree-10 polynomial with coefficients ``c`` (lowest power first) at ``t`` by Estrin's
    scheme (short dependency chains: ~4 fused multiply-adds deep instead of Horner's 10)."""
    low = (c[0] + c[1] * t) + t2 * (c[2] + c[3] * t)
    mid = (c[4] + c[5] * t) + t2 * (c[6] + c[7] * t)
    high = (c[8] + c[9] * t) + t2 * c[10]
    return (low + t4 * mid) + t8 * high


@numba.njit(**_JIT)
def _evaluate(poly, u):
    """Point, first and second ``u``-derivative of a curve's chunk expansion at ``u`` [m]."""
    u0, tx, ty = poly.u0, poly.x, poly.y
    chunk = int(u * poly.chunks_per_u)
    if chunk < 0:
        chunk = 0
    elif chunk >= u0.shape[0]:
        chunk = u0.shape[0] - 1
    t = u - u0[chunk]
    t2 = t * t
    t4 = t2 * t2
    t8 = t4 * t4
    # Row views, not the table and a row number: a constant row would make numba compile
    # one specialisation of _estrin per row (the views cost nothing without reference counts).
    return (
        _estrin(tx[chunk, 0], t, t2, t4, t8),
        _estrin(ty[chunk, 0], t, t2, t4, t8),
        _estrin(tx[chunk, 1], t, t2, t4, t8),
        _estrin(ty[chunk, 1], t, t2, t4, t8),
        _estrin(tx[chunk, 2], t, t2, t4, t8),
        _estrin(ty[chunk, 2], t, t2, t4, t8),
    )


@numba.njit(**_JIT)
def _placed(rel, points, i):
    """Row ``i`` of an ``(n, 2)`` array of A's points (vertices, circle centres), placed in
    B's frame by ``rel`` [m]."""
    c, s, tx, ty = rel
    return (c * points[i, 0] - s * points[i, 1] + tx,
            s * points[i, 0] + c * points[i, 1] + ty)  # fmt: skip


@numba.njit(**_JIT)
def _project(px, py, v, tol, side_b, poly_b):
    """Foot point of ``(px, py)`` (B's frame) on B by Newton from ``v``.

    Returns ``(foot, v, g, nx, ny, qx1, qy1, qx2, qy2, f2)``: the foot status (``FOOT_*``),
    the signed distance ``g`` [m] (positive outside B's material), B's outward unit normal
    ``n`` at the foot, B's first and second derivative there and the Newton curvature ``f2``.
    Newton has converged when its step is below ``tol`` [m].
    """
    qx = qy = qx1 = qy1 = qx2 = qy2 = f2 = 0.0
    foot = FOOT_FAILED
    for _ in range(MAX_PROJECTION_ITERATIONS):
        qx, qy, qx1, qy1, qx2, qy2 = _evaluate(poly_b, v)
        rx = qx - px
        ry = qy - py
        speed2 = qx1 * qx1 + qy1 * qy1
        f1 = rx * qx1 + ry * qy1
        f2 = speed2 + rx * qx2 + ry * qy2
        if f2 < GAUSS_NEWTON_FRACTION * speed2:
            f2 = speed2
        v_new = min(max(v - f1 / f2, 0.0), 1.0)
        step = abs(v_new - v) * np.sqrt(speed2)
        if step < tol:
            # At an end of B with the foot pushed outward the clamped step is zero.
            foot = FOOT_INTERIOR if 0.0 < v_new < 1.0 else FOOT_AT_END
            v = v_new  # quadratic convergence: the last step leaves ~tol^2 / radius
            break
        v = v_new
    speed = np.sqrt(qx1 * qx1 + qy1 * qy1)
    nx = side_b * qy1 / speed
    ny = -side_b * qx1 / speed
    g = (px - qx) * nx + (py - qy) * ny
    return foot, v, g, nx, ny, qx1, qy1, qx2, qy2, f2


@numba.njit(**_JIT)
def _probe(u, v, rel, poly_a, side_b, poly_b):
    """Signed distance ``g`` of ``P_A(u)`` to B and its first two ``u``-derivatives.

    Returns ``(foot, v, g, g', g'', px, py, speed)``: foot status and parameter ``v`` on B,
    ``P_A(u)`` in B's frame [m] and ``|P_A'(u)|`` [m per unit u].
    """
    c, s, tx, ty = rel
    x, y, dx, dy, ddx, ddy = _evaluate(poly_a, u)
    px = c * x - s * y + tx
    py = s * x + c * y + ty
    px1 = c * dx - s * dy
    py1 = s * dx + c * dy
    px2 = c * ddx - s * ddy
    py2 = s * ddx + c * ddy
    foot, v, g, nx, ny, qx1, qy1, qx2, qy2, f2 = _project(
        px, py, v, REFINE_PROJECTION_TOL_M, side_b, poly_b
    )
    gp = px1 * nx + py1 * ny
    # g'' = P'' . n + (P' . dn/dv) dv*/du, with dv*/du = P' . Q' / f2 (implicit function of
    # the foot condition) and dn/dv = side (Q''_y, -Q''_x) / |Q'| - n (Q' . Q'') / |Q'|^2.
    speed2_b = qx1 * qx1 + qy1 * qy1
    speed_b = np.sqrt(speed2_b)
    along = (qx1 * qx2 + qy1 * qy2) / speed2_b
    dnx = side_b * qy2 / speed_b - nx * along
    dny = -side_b * qx2 / speed_b - ny * along
    dv_du = (px1 * qx1 + py1 * qy1) / f2
    gpp = px2 * nx + py2 * ny + (px1 * dnx + py1 * dny) * dv_du
    return foot, v, g, gp, gpp, px, py, np.sqrt(px1 * px1 + py1 * py1)


@numba.njit(**_JIT)
def _classify_vertex(i, j_hint, rel, a, b):
    """``(foot, u, v, g, g')`` at A's vertex ``i``, the foot search starting near B's vertex
    ``j_hint``: walk to B's nearest vertex, predict the foot along its tangent, then Newton."""
    c, s, _, _ = rel
    px, py = _placed(rel, a.vertex_xy, i)
    b_xy = b.vertex_xy
    n_b = b.vertex_u.shape[0]
    j = j_hint
    best = (b_xy[j, 0] - px) ** 2 + (b_xy[j, 1] - py) ** 2
    for direction in (1, -1):
        while 0 <= j + direction < n_b:
            d2 = (b_xy[j + direction, 0] - px) ** 2 + (b_xy[j + direction, 1] - py) ** 2
            if d2 >= best:
                break
            best = d2
            j += direction
    tbx = b.vertex_tangent[j, 0]
    tby = b.vertex_tangent[j, 1]
    along = ((px - b_xy[j, 0]) * tbx + (py - b_xy[j, 1]) * tby) / (tbx**2 + tby**2)
    v_guess = min(max(b.vertex_u[j] + along, 0.0), 1.0)
    foot, v, g, nx, ny, _qx1, _qy1, _qx2, _qy2, _f2 = _project(
        px, py, v_guess, VERTEX_PROJECTION_TOL_M, b.material_side, b.polynomial
    )
    tangent_x = c * a.vertex_tangent[i, 0] - s * a.vertex_tangent[i, 1]
    tangent_y = s * a.vertex_tangent[i, 0] + c * a.vertex_tangent[i, 1]
    return foot, a.vertex_u[i], v, g, tangent_x * nx + tangent_y * ny


@numba.njit(**_JIT)
def _find_root(ua, ga, ub, gb, v, rel, poly_a, side_b, poly_b):
    """Intersection in ``[ua, ub]`` where ``g`` changes class (``g < 0`` is inside B).

    Bracketed Newton on ``g(u) = 0`` with bisection fallback. Returns ``(ok, u, v, px, py)``
    with the intersection ``P_A(u) = P_B(v)`` in B's frame [m]; ``ok`` requires a converged
    zero with an interior foot on B.
    """
    lo = ua
    hi = ub
    inside_lo = ga < 0.0
    u = lo + (hi - lo) * ga / (ga - gb)
    if not (lo <= u <= hi):
        u = 0.5 * (lo + hi)
    for _ in range(MAX_ROOT_ITERATIONS):
        foot, v, g, gp, _gpp, px, py, speed = _probe(u, v, rel, poly_a, side_b, poly_b)
        if foot == FOOT_FAILED:
            return False, u, v, px, py
        if abs(g) <= ROOT_RESIDUAL_TOL_M:
            return foot == FOOT_INTERIOR, u, v, px, py
        if (g < 0.0) == inside_lo:
            lo = u
        else:
            hi = u
        if (hi - lo) * speed <= ROOT_STEP_TOL_M:
            return abs(g) <= ROOT_ACCEPT_TOL_M and foot == FOOT_INTERIOR, u, v, px, py
        u_new = u - g / gp if gp != 0.0 else 0.5 * (lo + hi)
        if not (lo < u_new < hi):
            u_new = 0.5 * (lo + hi)
        u = u_new
    return False, u, v, 0.0, 0.0


@numba.njit(**_JIT)
def _crossing_newton(lo, hi, u, v, rel, poly_a, poly_b):
    """Intersection ``P_A(u) = P_B(v)`` with ``u`` in ``[lo, hi]`` by Newton in ``(u, v)`` at once.

    Each step solves ``P_A'(u) du - P_B'(v) dv = P_B(v) - P_A(u)`` (B's frame), so it costs one
    evaluation of each curve, where :func:`_find_root` projects onto B at every step. Returns
    ``(ok, u, v, px, py)`` as :func:`_find_root` does; ``ok`` is false, and the caller falls
    back to the bracketed search, if an iterate leaves ``[lo, hi]`` or B's interior, the
    outlines are parallel there, or ``|P_A - P_B|`` has not reached
    :data:`ROOT_RESIDUAL_TOL_M` within :data:`CROSSING_NEWTON_ITERATIONS` steps.
    """
    c, s, tx, ty = rel
    for _ in range(CROSSING_NEWTON_ITERATIONS + 1):
        x, y, dx, dy, _ddx, _ddy = _evaluate(poly_a, u)
        px = c * x - s * y + tx
        py = s * x + c * y + ty
        qx, qy, qx1, qy1, _qx2, _qy2 = _evaluate(poly_b, v)
        fx = px - qx
        fy = py - qy
        if fx * fx + fy * fy <= ROOT_RESIDUAL_TOL_M * ROOT_RESIDUAL_TOL_M:
            return True, u, v, px, py
        px1 = c * dx - s * dy
        py1 = s * dx + c * dy
        det = qx1 * py1 - px1 * qy1
        if det == 0.0:
            break
        u += (fx * qy1 - qx1 * fy) / det
        v += (py1 * fx - px1 * fy) / det
        if not (lo <= u <= hi and 0.0 < v < 1.0):
            break
    return False, u, v, 0.0, 0.0


@numba.njit(**_JIT)
def _crossing(ua, ga, va, ub, gb, vb, rel, poly_a, side_b, poly_b):
    """The intersection where ``g`` changes class in ``[ua, ub]`` (feet ``va``, ``vb`` on B at
    the ends): :func:`_crossing_newton` from the secant point (``u`` and ``v`` interpolated
    alike), or :func:`_find_root` where that does not converge (near a tangency, where the
    outlines are nearly parallel, or at a jump of the foot point)."""
    fraction = ga / (ga - gb)
    if 0.0 <= fraction <= 1.0:
        found, u, v, px, py = _crossing_newton(
            ua, ub, ua + (ub - ua) * fraction, va + (vb - va) * fraction, rel, poly_a, poly_b
        )
        if found:
            return found, u, v, px, py
    return _find_root(ua, ga, ub, gb, va, rel, poly_a, side_b, poly_b)


@numba.njit(**_JIT)
def _find_class_change(ua, gpa, ub, gpb, inside, v, rel, poly_a, side_b, poly_b):
    """Point in ``(ua, ub)`` where ``g`` leaves the class ``inside`` near a stationary point.

    ``g'`` changes sign over the segment (a near-tangency of the outlines); bracketed Newton
    on ``g' = 0`` walks to the stationary point and stops as soon as ``g`` changes class.
    Returns ``(found, u, v, g)``.
    """
    lo = ua
    hi = ub
    negative_lo = gpa < 0.0
    u = lo + (hi - lo) * gpa / (gpa - gpb)
    if not (lo < u < hi):
        u = 0.5 * (lo + hi)
    for _ in range(MAX_ROOT_ITERATIONS):
        foot, v, g, gp, gpp, _px, _py, speed = _probe(u, v, rel, poly_a, side_b, poly_b)
        if foot != FOOT_INTERIOR:
            return False, u, v, g
        if (g < 0.0) != inside:
            return True, u, v, g
        if (gp < 0.0) == negative_lo:
            lo = u
        else:
            hi = u
        u_new = u - gp / gpp if gpp != 0.0 else 0.5 * (lo + hi)
        if not (lo < u_new < hi):
            u_new = 0.5 * (lo + hi)
        if abs(u_new - u) * speed <= TURN_STEP_TOL_M or (hi - lo) * speed <= TURN_STEP_TOL_M:
            return False, u, v, g
        u = u_new
    return False, u, v, 0.0


@numba.njit(**_JIT)
def _store_intersection(buffer, count, u, v, px, py, entry):
    """Append one intersection (B's frame); returns the new count (a full buffer drops it)."""
    if count >= MAX_INTERSECTIONS:
        return count
    buffer[count, _INT_U] = u
    buffer[count, _INT_V] = v
    buffer[count, _INT_X] = px
    buffer[count, _INT_Y] = py
    buffer[count, _INT_ENTRY] = 1.0 if entry else 0.0
    return count + 1


@numba.njit(**_JIT)
def _segment_intersections(left, right, buffer, count, rel, poly_a, side_b, poly_b):
    """Find the intersections on one active segment of A and append them (in ``u`` order).

    ``left``/``right`` are the vertex classifications ``(foot, u, v, g, g')``. A sign change
    is bracketed whenever both feet converged; a near-tangency is only searched for between two
    interior feet.
    """
    foot_l, u_l, v_l, g_l, gp_l = left
    foot_r, u_r, v_r, g_r, gp_r = right
    if foot_l == FOOT_FAILED or foot_r == FOOT_FAILED:
        return count
    inside_l = g_l < 0.0
    inside_r = g_r < 0.0
    if inside_l != inside_r:
        found, u, v, x, y = _crossing(u_l, g_l, v_l, u_r, g_r, v_r, rel, poly_a, side_b, poly_b)
        if found:
            count = _store_intersection(buffer, count, u, v, x, y, inside_r)
        return count
    dip = not inside_l and gp_l < 0.0 <= gp_r
    bump = inside_l and gp_l > 0.0 >= gp_r
    if not (dip or bump) or foot_l != FOOT_INTERIOR or foot_r != FOOT_INTERIOR:
        return count
    found, u_m, v_m, g_m = _find_class_change(
        u_l, gp_l, u_r, gp_r, inside_l, v_l, rel, poly_a, side_b, poly_b
    )
    if not found:
        return count
    found1, u1, v1, x1, y1 = _crossing(u_l, g_l, v_l, u_m, g_m, v_m, rel, poly_a, side_b, poly_b)
    found2, u2, v2, x2, y2 = _crossing(u_m, g_m, v_m, u_r, g_r, v_r, rel, poly_a, side_b, poly_b)
    if found1 and found2:
        count = _store_intersection(buffer, count, u1, v1, x1, y1, not inside_l)
        count = _store_intersection(buffer, count, u2, v2, x2, y2, inside_l)
    return count


@numba.njit(**_JIT)
def _segment_integrals(px, py, qx, qy):
    """Exact ``(closed-integral terms) x dy - y dx``, ``x^2 dy``, ``y^2 dx`` along the straight
    segment ``p -> q``."""
    return (
        px * qy - py * qx,
        (qy - py) * (px * px + px * qx + qx * qx) / 3.0,
        (qx - px) * (py * py + py * qy + qy * qy) / 3.0,
    )


@numba.njit(**_JIT)
def _chunk_arc_integrals(poly, k, t0, t1, c, s, dx, dy):
    """Green's integrals ``(integral X dY - Y dX, integral X^2 dY, integral Y^2 dX)`` of the
    arc ``t0 -> t1`` of chunk ``k``'s expansion, placed as ``X = R P + d`` (``R`` the rotation
    by ``(c, s)``) [m^2, m^3, m^3]; in closed form from ``taylor_green`` (module docstring).

    Every change over the arc (of ``q`` and of the tabulated antiderivatives) is computed as
    ``(t1 - t0)`` times the polynomial's divided difference, by a Horner recurrence run
    alongside the one for the value at ``t0`` (``a_j = c_j + t0 a_j+1``, ``d_j = t1 d_j+1 +
    a_j+1``, change ``(t1 - t0) d_0``). Its rounding is relative to the change, not to the
    values at the ends, which are as large as a chunk is long.
    """
    x_row = poly.x[k, 0]
    y_row = poly.y[k, 0]
    h = t1 - t0
    ax = x_row[N_COEFFICIENTS - 1]
    ay = y_row[N_COEFFICIENTS - 1]
    dx_diff = dy_diff = 0.0
    for j in range(N_COEFFICIENTS - 2, 0, -1):
        dx_diff = t1 * dx_diff + ax
        dy_diff = t1 * dy_diff + ay
        ax = x_row[j] + t0 * ax
        ay = y_row[j] + t0 * ay
    qx0 = t0 * ax  # q = P - P(u0) has no constant term
    qy0 = t0 * ay
    dqx = h * (t1 * dx_diff + ax)
    dqy = h * (t1 * dy_diff + ay)
    qx1 = qx0 + dqx
    qy1 = qy0 + dqy
    green = poly.green[k]
    g0 = green[GREEN_COEFFICIENTS - 1, 0]
    g1 = green[GREEN_COEFFICIENTS - 1, 1]
    g2 = green[GREEN_COEFFICIENTS - 1, 2]
    d0 = d1 = d2 = 0.0
    for j in range(GREEN_COEFFICIENTS - 2, -1, -1):
        d0 = t1 * d0 + g0
        d1 = t1 * d1 + g1
        d2 = t1 * d2 + g2
        g0 = green[j, 0] + t0 * g0
        g1 = green[j, 1] + t0 * g1
        g2 = green[j, 2] + t0 * g2
    # the three tabulated integrals (q_i dq_j: qij; q_i q_j dq_k: mijk), then the seven exact
    # differentials, each factored so that it is a product of changes
    qxy = h * d0
    mxyx = h * d1
    mxyy = h * d2
    qxx = 0.5 * dqx * (qx0 + qx1)
    qyy = 0.5 * dqy * (qy0 + qy1)
    qyx = (qx1 * dqy + qy0 * dqx) - qxy
    mxxx = dqx * (qx1 * qx1 + qx1 * qx0 + qx0 * qx0) / 3.0
    myyy = dqy * (qy1 * qy1 + qy1 * qy0 + qy0 * qy0) / 3.0
    mxxy = (qx1 * qx1 * dqy + qy0 * (qx1 + qx0) * dqx) - 2.0 * mxyx
    myyx = (qy1 * qy1 * dqx + qx0 * (qy1 + qy0) * dqy) - 2.0 * mxyy
    # X = a . q + ex, Y = b . q + ey with the rows a = (c, -s), b = (s, c) of R
    ex = c * x_row[0] - s * y_row[0] + dx
    ey = s * x_row[0] + c * y_row[0] + dy
    a_dq = c * dqx - s * dqy
    b_dq = s * dqx + c * dqy
    cross = (qxy - qyx) + ex * b_dq - ey * a_dq
    # (a.q)^2 (b.dq), (a.q)(b.dq); (b.q)^2 (a.dq), (b.q)(a.dq), each expanded in the m and q
    aa_b = (c * c * (s * mxxx + c * mxxy) - 2.0 * c * s * (s * mxyx + c * mxyy)
            + s * s * (s * myyx + c * myyy))  # fmt: skip
    a_b = c * s * qxx + c * c * qxy - s * s * qyx - s * c * qyy
    bb_a = (s * s * (c * mxxx - s * mxxy) + 2.0 * s * c * (c * mxyx - s * mxyy)
            + c * c * (c * myyx - s * myyy))  # fmt: skip
    b_a = s * c * qxx - s * s * qxy + c * c * qyx - c * s * qyy
    x2_dy = aa_b + 2.0 * ex * a_b + ex * ex * b_dq
    y2_dx = bb_a + 2.0 * ey * b_a + ey * ey * a_dq
    return cross, x2_dy, y2_dx


@numba.njit(**_JIT)
def _arc_integrals(poly, u_from, u_to, c, s, dx, dy):
    """:func:`_chunk_arc_integrals` of the arc ``u_from -> u_to`` (either direction): in the
    expansion of the chunk holding its middle if it is no longer than a chunk, else chunk by
    chunk."""
    lo = min(u_from, u_to)
    hi = max(u_from, u_to)
    sign = 1.0 if u_to >= u_from else -1.0
    per_u = poly.chunks_per_u
    last = poly.u0.shape[0] - 1
    if (hi - lo) * per_u <= 1.0:
        k = min(max(int(0.5 * (lo + hi) * per_u), 0), last)
        cross, x2_dy, y2_dx = _chunk_arc_integrals(
            poly, k, lo - poly.u0[k], hi - poly.u0[k], c, s, dx, dy
        )
        return sign * cross, sign * x2_dy, sign * y2_dx
    cross = x2_dy = y2_dx = 0.0
    first = min(max(int(lo * per_u), 0), last)
    final = min(max(int(hi * per_u), 0), last)
    for k in range(first, final + 1):
        start = lo if k == first else k / per_u
        end = hi if k == final else (k + 1) / per_u
        piece = _chunk_arc_integrals(poly, k, start - poly.u0[k], end - poly.u0[k], c, s, dx, dy)
        cross += piece[0]
        x2_dy += piece[1]
        y2_dx += piece[2]
    return sign * cross, sign * x2_dy, sign * y2_dx


@numba.njit(**_JIT)
def _lens_integrals(u_start, u_end, v_end, v_start, ox, oy, ex, ey, rel, poly_a, poly_b):
    """Green's-theorem area and first moments of the loop ``A: u_start -> u_end`` then
    ``B: v_end -> v_start`` (B's frame, coordinates relative to ``(ox, oy)`` = ``P_A(u_start)``;
    ``(ex, ey)`` = ``P_A(u_end)``).

    The intersections match on both curves only to ~1e-15 m, so the loop is closed exactly by
    the two connecting segments ``P_A(u_end) -> P_B(v_end)`` and ``P_B(v_start) -> P_A(u_start)``
    (an open loop would cost ~gap * chord / 2 of area, 1e-10 relative for a 1e-5 m lens).

    Returns ``(signed area [m^2], integral x dA [m^3], integral y dA [m^3])``.
    """
    c, s, tx, ty = rel
    end_x, end_y, _dx, _dy, _ddx, _ddy = _evaluate(poly_b, v_end)
    start_x, start_y, _dx, _dy, _ddx, _ddy = _evaluate(poly_b, v_start)
    twice_area, x2_dy, y2_dx = _segment_integrals(ex - ox, ey - oy, end_x - ox, end_y - oy)
    closing = _segment_integrals(start_x - ox, start_y - oy, 0.0, 0.0)
    on_a = _arc_integrals(poly_a, u_start, u_end, c, s, tx - ox, ty - oy)
    on_b = _arc_integrals(poly_b, v_end, v_start, 1.0, 0.0, -ox, -oy)
    twice_area += closing[0] + on_a[0] + on_b[0]
    x2_dy += closing[1] + on_a[1] + on_b[1]
    y2_dx += closing[2] + on_a[2] + on_b[2]
    return 0.5 * twice_area, 0.5 * x2_dy, -0.5 * y2_dx


@numba.njit(**_JIT)
def _is_lens(buffer, count, k, side_a, side_b):
    """Whether intersections ``k`` (entry) and ``k + 1`` (exit) close a lens on both curves."""
    if buffer[k, _INT_ENTRY] == 0.0 or buffer[k + 1, _INT_ENTRY] != 0.0:
        return False
    v0 = buffer[k, _INT_V]
    v1 = buffer[k + 1, _INT_V]
    direction = 1.0 if v0 > v1 else -1.0
    if side_a != side_b * direction:
        return False
    lo = min(v0, v1)
    hi = max(v0, v1)
    for j in range(count):
        if j != k and j != k + 1 and lo < buffer[j, _INT_V] < hi:
            return False
    return True


@numba.njit(**_JIT)
def _point_to_segment2(px, py, ax, ay, bx, by):
    """Squared distance [m^2] of the point ``p`` from the segment ``a -> b``."""
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    t = ((px - ax) * dx + (py - ay) * dy) / length2 if length2 > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    ex = ax + t * dx - px
    ey = ay + t * dy - py
    return ex * ex + ey * ey


@numba.njit(**_JIT)
def _chords_within(p0x, p0y, p1x, p1y, q0x, q0y, q1x, q1y, reach):
    """Whether the segments ``p0 -> p1`` and ``q0 -> q1`` come within ``reach`` [m]."""
    fx = q1x - q0x
    fy = q1y - q0y
    # |f| times the signed distances of p0 and p1 from the line through q0 and q1
    side_p0 = fx * (p0y - q0y) - fy * (p0x - q0x)
    side_p1 = fx * (p1y - q0y) - fy * (p1x - q0x)
    reach2 = reach * reach
    one_side = (side_p0 > 0.0) == (side_p1 > 0.0)
    if one_side and min(side_p0 * side_p0, side_p1 * side_p1) > reach2 * (fx * fx + fy * fy):
        return False  # p0 -> p1 lies on one side of that line, beyond reach of it
    ex = p1x - p0x
    ey = p1y - p0y
    side_q0 = ex * (q0y - p0y) - ey * (q0x - p0x)
    side_q1 = ex * (q1y - p0y) - ey * (q1x - p0x)
    if (side_q0 > 0.0) != (side_q1 > 0.0) and (side_p0 > 0.0) != (side_p1 > 0.0):
        return True  # they cross
    return (
        _point_to_segment2(p0x, p0y, q0x, q0y, q1x, q1y) <= reach2
        or _point_to_segment2(p1x, p1y, q0x, q0y, q1x, q1y) <= reach2
        or _point_to_segment2(q0x, q0y, p0x, p0y, p1x, p1y) <= reach2
        or _point_to_segment2(q1x, q1y, p0x, p0y, p1x, p1y) <= reach2
    )


@numba.njit(**_JIT)
def _may_meet(cx, cy, radius, p0x, p0y, p1x, p1y, deviation, b, centre, radii, deviations, lo,
              hi):  # fmt: skip
    """Whether a piece of A (circle ``c``, ``radius``; chord ``p0 -> p1`` with ``deviation``)
    may meet the piece of B with circle ``centre, radii`` and chord ``vertex lo -> hi`` (one
    row of B's segment or chunk arrays): the circles must meet, then the chords must come
    within the sum of the deviations. Two pieces that share a point pass both tests."""
    reach = radius + radii
    dx = cx - centre[0]
    dy = cy - centre[1]
    if dx * dx + dy * dy > reach * reach:
        return False
    q = b.vertex_xy
    return _chords_within(p0x, p0y, p1x, p1y, q[lo, 0], q[lo, 1], q[hi, 0], q[hi, 1],
                          deviation + deviations)  # fmt: skip


@numba.njit(**_JIT)
def _near_segment_of_b(i, rel, a, candidates, n_candidates, b):
    """Index of a segment of ``b`` that A's segment ``i`` may meet (:func:`_may_meet`, first
    with the candidate chunks of B, then with their segments), or -1."""
    scx, scy = _placed(rel, a.segment_centre, i)
    radius = a.segment_radius[i]
    deviation = a.segment_deviation[i]
    p0x, p0y = _placed(rel, a.vertex_xy, i)
    p1x, p1y = _placed(rel, a.vertex_xy, i + 1)
    n_segments_b = b.segment_radius.shape[0]
    for q in range(n_candidates):
        chunk = candidates[q]
        first = chunk * CHUNK_SEGMENTS
        last = min(first + CHUNK_SEGMENTS, n_segments_b)
        if not _may_meet(scx, scy, radius, p0x, p0y, p1x, p1y, deviation, b,
                         b.chunk_centre[chunk], b.chunk_radius[chunk], b.chunk_deviation[chunk],
                         first, last):  # fmt: skip
            continue
        for j in range(first, last):
            if _may_meet(scx, scy, radius, p0x, p0y, p1x, p1y, deviation, b,
                         b.segment_centre[j], b.segment_radius[j], b.segment_deviation[j], j,
                         j + 1):  # fmt: skip
                return j
    return -1


@numba.njit(**_JIT)
def _candidate_chunks(k, rel, a, b, candidates):
    """Chunks of ``b`` that A's chunk ``k`` may meet (:func:`_may_meet`), written into
    ``candidates``; returns their number."""
    ccx, ccy = _placed(rel, a.chunk_centre, k)
    first = k * CHUNK_SEGMENTS
    last = min(first + CHUNK_SEGMENTS, a.vertex_u.shape[0] - 1)
    p0x, p0y = _placed(rel, a.vertex_xy, first)
    p1x, p1y = _placed(rel, a.vertex_xy, last)
    n_segments_b = b.segment_radius.shape[0]
    n_candidates = 0
    for cbk in range(b.chunk_radius.shape[0]):
        lo = cbk * CHUNK_SEGMENTS
        if _may_meet(ccx, ccy, a.chunk_radius[k], p0x, p0y, p1x, p1y, a.chunk_deviation[k], b,
                     b.chunk_centre[cbk], b.chunk_radius[cbk], b.chunk_deviation[cbk], lo,
                     min(lo + CHUNK_SEGMENTS, n_segments_b)):  # fmt: skip
            candidates[n_candidates] = cbk
            n_candidates += 1
    return n_candidates


@numba.njit(**_JIT)
def _intersections(rel, a, b, buffer, candidates):
    """All intersections of A (placed by ``rel`` in B's frame) with B, in A's ``u`` order,
    written into ``buffer``; returns their number."""
    n_a = a.vertex_u.shape[0]
    count = int(0)  # noqa: UP018 (a plain int64 argument of the helpers, not the literal 0)
    left = (FOOT_FAILED, 0.0, 0.0, 0.0, 0.0)
    left_index = -1
    for ca in range(a.chunk_radius.shape[0]):
        n_candidates = _candidate_chunks(ca, rel, a, b, candidates)
        if n_candidates == 0:
            continue
        for i in range(ca * CHUNK_SEGMENTS, min((ca + 1) * CHUNK_SEGMENTS, n_a - 1)):
            j = _near_segment_of_b(i, rel, a, candidates, n_candidates, b)
            if j < 0:
                continue
            if left_index != i:
                left = _classify_vertex(i, j, rel, a, b)
            right = _classify_vertex(i + 1, j, rel, a, b)
            count = _segment_intersections(
                left, right, buffer, count, rel, a.polynomial, b.material_side, b.polynomial
            )
            left = right
            left_index = i + 1
    return count


@numba.njit(**_JIT)
def overlap_regions_into(curve_a, pose_a, curve_b, pose_b, out, buffer, candidates):
    """:func:`overlap_regions` with caller-provided work arrays, so that nothing is allocated
    per call (the right-hand side passes its scratch): ``buffer``
    ``(MAX_INTERSECTIONS, INTERSECTION_FIELDS)`` and ``candidates`` (int64, at least one per
    chunk of B, :func:`overlap_work`)."""
    # A's frame in B's frame: p_B = R(theta_A - theta_B) p_A + t, t = R(-theta_B) (R0_A - R0_B).
    cb = np.cos(pose_b[2])
    sb = np.sin(pose_b[2])
    gx = pose_a[0] - pose_b[0]
    gy = pose_a[1] - pose_b[1]
    c = np.cos(pose_a[2] - pose_b[2])
    s = np.sin(pose_a[2] - pose_b[2])
    rel = (c, s, cb * gx + sb * gy, -sb * gx + cb * gy)
    count = _intersections(rel, curve_a, curve_b, buffer, candidates)
    side_a = curve_a.material_side
    n_regions = 0
    for k in range(count - 1):
        if n_regions >= MAX_REGIONS:
            break
        if not _is_lens(buffer, count, k, side_a, curve_b.material_side):
            continue
        ox = buffer[k, _INT_X]
        oy = buffer[k, _INT_Y]
        ex = buffer[k + 1, _INT_X]
        ey = buffer[k + 1, _INT_Y]
        area, moment_x, moment_y = _lens_integrals(
            buffer[k, _INT_U], buffer[k + 1, _INT_U], buffer[k + 1, _INT_V], buffer[k, _INT_V],
            ox, oy, ex, ey, rel, curve_a.polynomial, curve_b.polynomial,
        )  # fmt: skip
        chord_x = ex - ox
        chord_y = ey - oy
        chord = np.sqrt(chord_x * chord_x + chord_y * chord_y)
        if area * side_a <= 0.0 or chord == 0.0:
            continue
        lcx = ox + moment_x / area
        lcy = oy + moment_y / area
        lnx = -side_a * chord_y / chord
        lny = side_a * chord_x / chord
        r = n_regions
        out[r, FIELD_AREA] = area * side_a
        out[r, FIELD_CENTROID_X] = pose_b[0] + cb * lcx - sb * lcy
        out[r, FIELD_CENTROID_Y] = pose_b[1] + sb * lcx + cb * lcy
        out[r, FIELD_NORMAL_X] = cb * lnx - sb * lny
        out[r, FIELD_NORMAL_Y] = sb * lnx + cb * lny
        out[r, FIELD_CHORD_START_X] = pose_b[0] + cb * ox - sb * oy
        out[r, FIELD_CHORD_START_Y] = pose_b[1] + sb * ox + cb * oy
        out[r, FIELD_CHORD_END_X] = pose_b[0] + cb * ex - sb * ey
        out[r, FIELD_CHORD_END_Y] = pose_b[1] + sb * ex + cb * ey
        n_regions += 1
    return n_regions


@numba.njit(cache=True)
def overlap_work(n_chunks):
    """Work arrays of :func:`overlap_regions_into` for curves B of up to ``n_chunks`` chunks:
    the intersection buffer and the candidate chunk list."""
    return (np.empty((MAX_INTERSECTIONS, INTERSECTION_FIELDS)),
            np.empty(max(n_chunks, 1), dtype=np.int64))  # fmt: skip


@numba.njit(cache=True)
def overlap_regions(curve_a, pose_a, curve_b, pose_b, out):
    """Overlap lenses of outline A (placed by ``pose_a``) and outline B (placed by ``pose_b``).

    Call as ``overlap_regions(curve_a.arrays, pose_a, curve_b.arrays, pose_b, out)``.

    Parameters
    ----------
    curve_a, curve_b : CurveArrays
        The records of A and B (:attr:`ContactCurve.arrays`), each in its bone frame.
    pose_a : (3,) float64 array
        ``(X, Y, theta)`` of A's body [m, m, rad].
    pose_b : (3,) float64 array
        Pose of B's body [m, m, rad].
    out : (MAX_REGIONS, REGION_FIELDS) float64 array
        Filled row by row (rows beyond the returned count are left untouched). Columns
        (``FIELD_*``): area [m^2], centroid X, Y [m], normal nx, ny (unit, direction of the
        force on A; B gets the opposite), chord start X, Y [m], chord end X, Y [m]; global.

    Returns
    -------
    int
        Number of rows of ``out`` filled (0 when the outlines do not overlap).
    """
    buffer, candidates = overlap_work(curve_b.chunk_radius.shape[0])
    return overlap_regions_into(curve_a, pose_a, curve_b, pose_b, out, buffer, candidates)


# ----------------------------------------------------------------------------------------------
# Python-side convenience
# ----------------------------------------------------------------------------------------------


def _pose_array(pose: ArrayLike) -> NDArray[np.float64]:
    """Pose as the kernel's contiguous float64 ``(X, Y, theta)``."""
    p = np.ascontiguousarray(pose, dtype=np.float64).ravel()
    if p.shape != (3,):
        raise ValueError(f"a pose is (X, Y, theta), got shape {p.shape}")
    return p


def overlap(
    curve_a: ContactCurve, pose_a: ArrayLike, curve_b: ContactCurve, pose_b: ArrayLike
) -> list[OverlapRegion]:
    """Overlap lenses of two placed outlines (wrapper of :func:`overlap_regions`).

    Parameters
    ----------
    curve_a, curve_b : ContactCurve
        Prepared outlines (:func:`prepare_contact_curve`).
    pose_a, pose_b : (3,) array_like
        Body poses ``(X, Y, theta)`` [m, m, rad].

    Returns
    -------
    list of OverlapRegion
        Empty when the outlines do not overlap; normals are force directions on body A.
    """
    out = np.zeros((MAX_REGIONS, REGION_FIELDS))
    n = overlap_regions(
        curve_a.arrays, _pose_array(pose_a), curve_b.arrays, _pose_array(pose_b), out
    )
    return [
        OverlapRegion(
            area_m2=float(row[FIELD_AREA]),
            centroid_m=row[FIELD_CENTROID_X : FIELD_CENTROID_Y + 1].copy(),
            normal=row[FIELD_NORMAL_X : FIELD_NORMAL_Y + 1].copy(),
            chord_start_m=row[FIELD_CHORD_START_X : FIELD_CHORD_START_Y + 1].copy(),
            chord_end_m=row[FIELD_CHORD_END_X : FIELD_CHORD_END_Y + 1].copy(),
        )
        for row in out[:n]
    ]
