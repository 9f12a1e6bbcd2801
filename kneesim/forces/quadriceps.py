"""Quadriceps force: a table of magnitude against knee flexion, wrapping over the femur.

The quadriceps pulls the patellar base ``B`` towards its origin ``O`` on the femur (the
line of action of the quadriceps resultant). At large flexion the straight path ``B -> O``
would pass through the femur; the tendon then wraps over the femoral surface, modelled
here as the circle ``(C, R)`` fitted to the distal trochlea (see the parameter file). The
force on the patella acts at ``B`` along the tendon's first straight piece:

* not wrapped: ``u = (O - B) / |O - B|``;
* wrapped: ``u`` is the tangent from ``B`` to the circle on the side the tendon runs on,
  ``u = R(-s phi) (C - B) / |C - B|`` with ``sin(phi) = R / |C - B|`` and ``s = sign((O - B)
  x (C - B))``. At the tangent point ``W`` the tendon direction is perpendicular to the
  surface normal ``(W - C) / R`` (thesis 4.5.10).

Wrapping starts when the straight path first touches the circle, i.e. is tangent to it;
the tangent from ``B`` is then the straight path itself, so ``u`` is continuous as
wrapping starts and ends (its derivative is not). The magnitude is a linear interpolation
of the table in knee flexion, held at the end values outside it (continuous, piecewise
linear).

Deliberately not modelled: the reaction of the quadriceps on the femur (the muscle's
origin is on the pelvis and femur; the femur is fixed in the knee-extension exercise),
friction over the wrap, tendon elasticity (the force is prescribed).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numba
import numpy as np

from kneesim.config.inputs import check_row_count, csv_data_lines, read_text_file
from kneesim.errors import KneesimUserError


@numba.njit(cache=True, inline="always")
def table_force(flexion_rad, angles_rad, forces_n):
    """Linear interpolation of ``forces_n`` [N] at ``flexion_rad`` [rad], held outside.

    ``angles_rad`` must be strictly increasing (checked by :func:`validate_table`).
    """
    n = len(angles_rad)
    if flexion_rad <= angles_rad[0]:
        return forces_n[0]
    if flexion_rad >= angles_rad[n - 1]:
        return forces_n[n - 1]
    k = 0
    while angles_rad[k + 1] < flexion_rad:  # fixed table, at most n - 1 steps
        k += 1
    w = (flexion_rad - angles_rad[k]) / (angles_rad[k + 1] - angles_rad[k])
    return forces_n[k] + w * (forces_n[k + 1] - forces_n[k])


@numba.njit(cache=True, inline="always")
def wrapped_direction(bx, by, ox, oy, cx, cy, radius):
    """Unit direction of the tendon at ``B`` and the wrap state (module docstring).

    Returns ``(ux, uy, wrapped, wx, wy)``: the direction [-], 1.0 if wrapped else 0.0, and
    the wrap (tangent) point ``W`` [m] (``O`` when not wrapped). All points global [m].
    """
    dx, dy = ox - bx, oy - by
    length2 = dx * dx + dy * dy
    length = np.sqrt(length2)
    ex, ey = cx - bx, cy - by  # B -> C
    t = (ex * dx + ey * dy) / length2
    qx, qy = bx + t * dx - cx, by + t * dy - cy  # closest point of the line minus C
    dist_c = np.sqrt(ex * ex + ey * ey)
    if t <= 0.0 or t >= 1.0 or qx * qx + qy * qy >= radius * radius or dist_c <= radius:
        return dx / length, dy / length, 0.0, ox, oy
    side = 1.0 if dx * ey - dy * ex > 0.0 else -1.0  # C left of B -> O: pass right of C
    sin_phi = radius / dist_c
    cos_phi = np.sqrt(1.0 - sin_phi * sin_phi)
    s = -side * sin_phi
    ux = (cos_phi * ex - s * ey) / dist_c
    uy = (s * ex + cos_phi * ey) / dist_c
    tangent_length = dist_c * cos_phi
    return ux, uy, 1.0, bx + tangent_length * ux, by + tangent_length * uy


def validate_table(angles_deg, forces_n, source: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Check a quadriceps table and return it in SI: ``(angles [rad], forces [N])``.

    Angles are knee flexion in degrees, strictly increasing, within [-10, 180]; forces are
    finite and non-negative newtons; at least two rows.
    """
    a = np.asarray(angles_deg, dtype=float)
    f = np.asarray(forces_n, dtype=float)
    if a.ndim != 1 or a.shape != f.shape or len(a) < 2:
        raise KneesimUserError("the quadriceps table needs at least two rows of "
                               "[flexion_deg, force_n]", source=source, key=key)  # fmt: skip
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(f))):
        raise KneesimUserError("the quadriceps table has a non-finite entry",
                               source=source, key=key)  # fmt: skip
    if np.any(np.diff(a) <= 0):
        k = int(np.argmax(np.diff(a) <= 0))
        raise KneesimUserError(
            f"flexion angles must increase strictly: row {k + 2} ({a[k + 1]:g} deg) follows "
            f"{a[k]:g} deg; sort the rows by flexion_deg", source=source, key=key,
        )  # fmt: skip
    if a[0] < -10.0 or a[-1] > 180.0:
        raise KneesimUserError(
            f"flexion angles must lie in [-10, 180] deg (got {a[0]:g} to {a[-1]:g}); "
            "the table is in degrees, not radians", source=source, key=key,
        )  # fmt: skip
    if np.any(f < 0):
        k = int(np.argmax(f < 0))
        raise KneesimUserError(
            f"quadriceps forces must be >= 0 N (row {k + 1}: {f[k]:g} N); a muscle only pulls",
            source=source, key=key,
        )  # fmt: skip
    return np.deg2rad(a), f


def read_table_csv(path: Path, source: str, key: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a CSV with header ``flexion_deg,force_n`` (``#`` lines are comments).

    The file goes through the guarded reader (:mod:`kneesim.config.inputs`: a regular
    UTF-8 file of bounded size and row count); messages never quote its contents.
    """
    path = Path(path)
    text = read_text_file(path, "quadriceps table", source=source, key=key)
    rows = list(csv.reader(line for _, line in csv_data_lines(text)))
    check_row_count(len(rows) - 1, f"quadriceps table {path}", source, key)
    header = [h.strip() for h in rows[0]] if rows else []
    if header != ["flexion_deg", "force_n"]:
        raise KneesimUserError(
            f"{path}: the first line that is not a comment must be the header "
            "'flexion_deg,force_n' (units: degrees, newtons)", source=source, key=key,
        )  # fmt: skip
    if len(rows) < 2 or any(len(row) != 2 for row in rows[1:]):
        raise KneesimUserError(f"{path}: every row must be two numbers", source=source, key=key)
    try:
        values = np.array([[float(v) for v in row] for row in rows[1:]], dtype=float)
    except ValueError:
        raise KneesimUserError(f"{path}: every row must be two numbers", source=source,
                               key=key) from None  # fmt: skip
    return validate_table(values[:, 0], values[:, 1], f"{source} ({path})", key)
