"""Exact planar shadows of collision geometries, and coal shapes that measure them exactly.

Obstacles are vertical cylinders: circles in the plane z = 0, unbounded in height. The signed
distance between a convex body K and such a cylinder is the planar signed distance between K's
*shadow* (its orthogonal projection on z = 0) and the circle: translating along z changes nothing,
so only horizontal separations count, penetration included. Every joint of the arm turns about a
vertical axis, so a geometry's shadow is a rigid planar shape fixed in its link's frame. At load
time each geometry is therefore replaced by a coal shape lying in z = 0 whose signed distance to a
sphere centred in z = 0 (the obstacle) equals the planar signed distance of the shadow:

==================================  ===========================  ==================================
URDF geometry (as Pinocchio loads)  shadow                       coal shape placed in z = 0
==================================  ===========================  ==================================
sphere r, at any height             disc r                       ``Sphere(r)``
capsule r, axis at any tilt         projected segment swept by   ``Capsule(r, projected length)``,
                                    a disc r (a stadium)         axis horizontal (vertical: Sphere)
cylinder r, vertical axis           disc r                       ``Sphere(r)``
cylinder r, horizontal axis         rectangle 2h x 2r            ``Box`` of half height H
cylinder of radius 0, any axis      projected segment            ``Capsule(0, projected length)``
box, any orientation                convex hull of the 8         ``Box`` (a rectangle) or
                                    projected corners            ``Convex`` prism of half height H
==================================  ===========================  ==================================

Why these are exact against a sphere of radius R centred at c in z = 0: a disc or stadium is a
point or segment swept by a ball in z = 0, so coal's closed form gives ``d(c, segment) - r - R``,
the planar value. A prism P = polygon x [-H, H] is symmetric about z = 0: when separated, the
closest points lie in z = 0, so the distance is the planar one; when c lies outside the polygon
the penetration depth is ``R - d(c, polygon)``; when c lies inside it is ``R + `` the distance
from c to the nearest face, which is a side face (the planar value) as long as H exceeds the
polygon's inradius. We take H = 1 m + the polygon's diameter. Measured with coal 3.0.3 and a GJK
tolerance of 1e-10 (tests/clearance/test_engine.py): every shape agrees with the analytic planar distance
to about 1e-15 m, centre-inside penetrations included (EPA converges exactly on a point versus a
polytope).

Refused (not exact): a cylinder of radius > 0 whose axis is neither vertical nor horizontal (its
shadow has elliptic ends), meshes and any other coal shape, and a negative or non-finite radius,
length or box size. A cylinder whose shadow lies within
``SHADOW_TOLERANCE`` of a vertical or horizontal one (an ``rpy`` of 1.5707963 for pi/2) is
measured by the stadium or rectangle enclosing its shadow: its clearance is at most that much low,
never high.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from arm_plan.types import FloatArray

__all__ = ["SHADOW_TOLERANCE", "Shadow", "ShapeError", "equivalent_shape", "shadow_of"]

#: Shadows closer than this (metres, Hausdorff) to those of the table are measured by a shape
#: enclosing them: segments shorter than this become discs, and a cylinder this close to
#: vertical or horizontal is enclosed by a stadium or a rectangle (clearances at most this much
#: low, never high).
SHADOW_TOLERANCE = 1e-6


class ShapeError(ValueError):
    """A geometry whose shadow cannot be measured exactly; the message says why (no names)."""


@dataclass(frozen=True)
class Shadow:
    """A geometry's projection on z = 0, in the world frame at q = 0 (metres).

    Attributes:
        kind: ``"disc"`` (one centre point), ``"stadium"`` (two segment ends, swept by ``radius``)
            or ``"polygon"`` (convex, counterclockwise vertices, ``radius`` 0).
        points: ``(m, 2)`` the centre, the segment ends or the vertices.
        radius: the swept radius of a disc or stadium, metres.
    """

    kind: Literal["disc", "stadium", "polygon"]
    points: FloatArray
    radius: float

    def __post_init__(self) -> None:
        self.points.setflags(write=False)

    def farthest_from(self, axis: FloatArray) -> float:
        """Largest planar distance in metres of any point of the shadow from the point ``axis`` (x, y)."""
        return float(np.max(np.hypot(*(self.points - np.asarray(axis, dtype=float)).T))) + self.radius


def _hull(points: FloatArray) -> FloatArray:
    """Convex hull of planar points, counterclockwise, collinear points dropped (monotone chain)."""
    unique = np.unique(np.round(points, 15), axis=0)
    ordered = sorted(map(tuple, unique))
    scale = max(1.0, float(np.max(np.abs(unique))))

    def cross(o: tuple[float, ...], a: tuple[float, ...], b: tuple[float, ...]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def half(sequence: list[tuple[float, ...]]) -> list[tuple[float, ...]]:
        chain: list[tuple[float, ...]] = []
        for p in sequence:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], p) <= 1e-14 * scale * scale:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(ordered), half(ordered[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=float).reshape(-1, 2)


def _segment_or_disc(a: FloatArray, b: FloatArray, radius: float) -> Shadow:
    length = float(np.hypot(*(b - a)))
    if length <= SHADOW_TOLERANCE:  # the disc enclosing the stadium (exact for a point)
        return Shadow("disc", ((a + b) / 2).reshape(1, 2), radius + length / 2)
    return Shadow("stadium", np.stack([a, b]), radius)


def _polygon(corners: FloatArray) -> Shadow:
    hull = _hull(corners)
    if hull.shape[0] < 3:  # a flat plate seen edge-on: a segment
        gaps = np.hypot(*(corners[:, np.newaxis, :] - corners[np.newaxis, :, :]).transpose(2, 0, 1))
        i, j = np.unravel_index(int(np.argmax(gaps)), gaps.shape)
        return _segment_or_disc(corners[i], corners[j], 0.0)
    return Shadow("polygon", hull, 0.0)


def shadow_of(geometry: Any, rotation: FloatArray, translation: FloatArray) -> Shadow:
    """The shadow of a coal geometry placed at ``rotation`` (3 x 3), ``translation`` (3,) in the world.

    Raises:
        ShapeError: a shape with no exact planar equivalent (see the module docstring).
    """
    import coal

    rotation = np.asarray(rotation, dtype=float)
    centre = np.asarray(translation, dtype=float)[:2]
    axis = rotation[:, 2]
    _check_dimensions(geometry)
    if isinstance(geometry, coal.Sphere):
        return Shadow("disc", centre.reshape(1, 2), float(geometry.radius))
    if isinstance(geometry, coal.Capsule):
        h = float(geometry.halfLength)
        return _segment_or_disc(centre - h * axis[:2], centre + h * axis[:2], float(geometry.radius))
    if isinstance(geometry, coal.Cylinder):
        h, r = float(geometry.halfLength), float(geometry.radius)
        vertical = min(1.0, abs(float(axis[2])))
        ends = (centre - h * axis[:2], centre + h * axis[:2])
        # The shadow is the projected axis swept by an ellipse of semi-axes r and r |a_z|. The
        # stadium (the axis swept by the disc r) encloses it within r (1 - |a_z|); the rectangle
        # of half-length h |a_xy| + r |a_z| and half-width r encloses it within r |a_z|.
        if r * (1.0 - vertical) <= SHADOW_TOLERANCE:
            return _segment_or_disc(ends[0], ends[1], r)
        if r * vertical <= SHADOW_TOLERANCE:
            planar = float(np.hypot(axis[0], axis[1]))
            u = axis[:2] / planar
            v = np.array([-u[1], u[0]])
            length = h * planar + r * vertical
            corners = np.array([centre + su * length * u + sv * r * v for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
            return _polygon(corners)
        tilt = math.degrees(math.acos(vertical))
        raise ShapeError(
            f"a flat-ended cylinder of radius {r:g} m tilted {tilt:.6g} deg from vertical has a shadow with elliptic ends, "
            "which is not measured exactly: make its axis vertical or horizontal (rpy to full precision, "
            "pi/2 = 1.5707963267948966), or use a capsule or a box"
        )
    if isinstance(geometry, coal.Box):
        half = np.asarray(geometry.halfSide, dtype=float)
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        corners = (signs * half) @ rotation.T + np.asarray(translation, dtype=float)
        return _polygon(corners[:, :2])
    raise ShapeError(
        f"a {type(geometry).__name__} has no exact planar shadow here (supported: sphere, box, cylinder, capsule via <collision_checking>)"
    )


def _check_dimensions(geometry: Any) -> None:
    """Refuse a negative or non-finite radius, length or box size (the URDF's own numbers: Pinocchio
    loads them as given and coal would measure a shrunken or flipped shape)."""
    import coal

    sizes: list[tuple[str, float]] = []
    if isinstance(geometry, (coal.Sphere, coal.Capsule, coal.Cylinder)):
        sizes.append(("radius", float(geometry.radius)))
    if isinstance(geometry, (coal.Capsule, coal.Cylinder)):
        sizes.append(("length", 2 * float(geometry.halfLength)))
    if isinstance(geometry, coal.Box):
        size = 2 * np.asarray(geometry.halfSide, dtype=float)
        if not (np.all(np.isfinite(size)) and np.all(size >= 0)):
            raise ShapeError(f"a box of size {' '.join(f'{v:g}' for v in size)} m: every size must be finite and >= 0")
    for label, value in sizes:
        if not (math.isfinite(value) and value >= 0):
            raise ShapeError(f"a {type(geometry).__name__.lower()} of {label} {value:g} m: it must be finite and >= 0")


def _planar_rotation(u: FloatArray) -> FloatArray:
    """A rotation taking local z to the horizontal unit vector ``u`` (x, y)."""
    ux, uy = float(u[0]), float(u[1])
    return np.array([[0.0, -uy, ux], [0.0, ux, uy], [-1.0, 0.0, 0.0]])


def _is_rectangle(vertices: FloatArray) -> bool:
    if vertices.shape[0] != 4:
        return False
    edges = np.roll(vertices, -1, axis=0) - vertices
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    dots = np.abs(np.einsum("ij,ij->i", edges, np.roll(edges, -1, axis=0)))
    return bool(np.all(dots <= 1e-12 * lengths * np.roll(lengths, -1)))


def _prism(vertices: FloatArray, height: float) -> Any:
    """A coal.Convex: the polygon (counterclockwise, centred) extruded over z in [-height, height]."""
    import coal

    n = vertices.shape[0]
    points = coal.StdVec_Vec3s()
    for z in (-height, height):
        for x, y in vertices:
            points.append(np.array([x, y, z]))
    triangles = coal.StdVec_Triangle()
    for i in range(1, n - 1):  # bottom (outward normal -z), then top (+z)
        triangles.append(coal.Triangle(0, i + 1, i))
        triangles.append(coal.Triangle(n, n + i, n + i + 1))
    for i in range(n):  # sides, outward
        j = (i + 1) % n
        triangles.append(coal.Triangle(i, j, n + j))
        triangles.append(coal.Triangle(i, n + j, n + i))
    return coal.Convex(points, triangles)


def equivalent_shape(shadow: Shadow) -> tuple[Any, FloatArray, FloatArray]:
    """A coal shape and its world pose (rotation 3 x 3, translation (3,), in z = 0) measuring ``shadow``
    exactly against spheres centred in z = 0."""
    import coal

    if shadow.kind == "disc":
        c = shadow.points[0]
        return coal.Sphere(shadow.radius), np.eye(3), np.array([c[0], c[1], 0.0])
    if shadow.kind == "stadium":
        a, b = shadow.points
        length = float(np.hypot(*(b - a)))
        middle = (a + b) / 2
        return coal.Capsule(shadow.radius, length), _planar_rotation((b - a) / length), np.array([middle[0], middle[1], 0.0])
    vertices = shadow.points
    centre = vertices.mean(axis=0)
    local = vertices - centre
    height = 1.0 + 2.0 * float(np.max(np.hypot(local[:, 0], local[:, 1])))
    translation = np.array([centre[0], centre[1], 0.0])
    if _is_rectangle(vertices):
        edge1, edge2 = vertices[1] - vertices[0], vertices[2] - vertices[1]
        angle = math.atan2(edge1[1], edge1[0])
        c, s = math.cos(angle), math.sin(angle)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        box = coal.Box(float(np.hypot(*edge1)), float(np.hypot(*edge2)), 2 * height)
        return box, rotation, translation
    return _prism(local, height), np.eye(3), translation
