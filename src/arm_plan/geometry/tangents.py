"""Planar geometry for via points: tangents to circles, line intersections, segment distances.

All lengths are metres. Points are ``(x, y)`` arrays. Nothing here knows about robots or plans.

Tangent points (Thales). From an external point :math:`P` at distance :math:`d > R` from the centre
:math:`O` of a circle of radius :math:`R`, the tangent points :math:`T` satisfy
:math:`(T - O)\\cdot(T - P) = 0`, so they lie on the circle with diameter :math:`OP` too. They are

.. math::

    T_\\pm = O + R\\,u(\\psi \\pm \\arccos(R/d)), \\qquad \\psi = \\operatorname{atan2}(P - O),

and the tangent lines make the half-angle :math:`\\arcsin(R/d)` with :math:`PO`. (The report
intersected the obstacle with a circle about :math:`P` of radius :math:`|PO|`; those lines are not
tangent and cut into the disc.)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.types import FloatArray

__all__ = [
    "line_intersection",
    "point_segment_distance",
    "segment_blocked",
    "side_of",
    "tangent_points",
    "via_candidates",
]


def side_of(a: ArrayLike, b: ArrayLike, p: ArrayLike) -> float:
    """Sign of the cross product ``(b - a) x (p - a)``: +1 left of a→b, -1 right, 0 on the line."""
    a, b, p = (np.asarray(v, dtype=float) for v in (a, b, p))
    return float(np.sign((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])))


def tangent_points(point: ArrayLike, center: ArrayLike, radius: float) -> FloatArray:
    """The two points where lines through ``point`` touch the circle, ``(2, 2)``.

    Row 0 is counterclockwise of the direction centre→point, row 1 clockwise.

    Raises:
        ValueError: the point is inside or on the circle (no tangent line exists).
    """
    p, o = np.asarray(point, dtype=float), np.asarray(center, dtype=float)
    d = float(np.hypot(*(p - o)))
    if not d > radius:
        raise ValueError(f"point {tuple(p)} is inside or on the circle about {tuple(o)} of radius {radius} m")
    psi = math.atan2(p[1] - o[1], p[0] - o[0])
    half = math.acos(radius / d)
    angles = np.array([psi + half, psi - half])
    return o + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)


def line_intersection(p1: ArrayLike, d1: ArrayLike, p2: ArrayLike, d2: ArrayLike) -> FloatArray | None:
    """Intersection of the lines ``p1 + s d1`` and ``p2 + t d2``; None when they are parallel."""
    p1, d1, p2, d2 = (np.asarray(v, dtype=float) for v in (p1, d1, p2, d2))
    cross = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(cross) <= 1e-12 * float(np.hypot(*d1) * np.hypot(*d2)):
        return None
    r = p2 - p1
    s = (r[0] * d2[1] - r[1] * d2[0]) / cross
    out: FloatArray = p1 + s * d1
    return out


def via_candidates(start: ArrayLike, end: ArrayLike, center: ArrayLike, radius: float) -> dict[int, FloatArray | None]:
    """Via points around a circle blocking the segment start→end, by side.

    The candidate on side ``s`` (+1 left of start→end, -1 right) is the intersection of the
    tangent from ``start`` touching the circle on that side with the tangent from ``end`` on the
    same side: the two of the up to four tangent intersections nearest the circle. Straight lines
    start→D→end then touch the circle and do not enter it; their length is the shortest of any
    path with one corner. A side whose tangents are parallel has no candidate (None).

    Raises:
        ValueError: an end point is inside or on the circle.
    """
    a, b, o = (np.asarray(v, dtype=float) for v in (start, end, center))
    from_a, from_b = tangent_points(a, o, radius), tangent_points(b, o, radius)
    out: dict[int, FloatArray | None] = {}
    for side in (1, -1):
        ta = next((t for t in from_a if side_of(a, b, t) == side), None)
        tb = next((t for t in from_b if side_of(a, b, t) == side), None)
        if ta is None or tb is None:
            out[side] = None
            continue
        out[side] = line_intersection(a, ta - a, b, tb - b)
    return out


def point_segment_distance(point: ArrayLike, a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Distance in metres from points to segments a→b, broadcast over leading axes (..., 2)."""
    p, a, b = (np.asarray(v, dtype=float) for v in (point, a, b))
    ax, ay, px, py = a[..., 0], a[..., 1], p[..., 0], p[..., 1]
    abx, aby = b[..., 0] - ax, b[..., 1] - ay
    denominator = abx * abx + aby * aby  # by components: the same floats as summing over the last axis, without the reduction
    safe = np.where(denominator > 0, denominator, 1.0)
    t = np.clip(((px - ax) * abx + (py - ay) * aby) / safe, 0.0, 1.0)
    t = np.where(denominator > 0, t, 0.0)
    out: FloatArray = np.hypot(px - (ax + t * abx), py - (ay + t * aby))
    return out


def segment_blocked(a: ArrayLike, b: ArrayLike, center: ArrayLike, radius: float) -> bool:
    """True when the straight segment a→b comes within ``radius`` metres of ``center`` (touching counts)."""
    return bool(point_segment_distance(center, a, b) <= radius)
