"""A family of planar two-link URDFs as real arms have them, written here by hand (not by
arm_plan's builder), each with an independent analytic clearance of every collision geometry.

Use it from any test (``tests/`` is on the path)::

    from urdf_family import family, write_family, oracle_clearances, oracle_positions

    members = family()                       # name -> Member (its URDF text, geometries, scenario)
    paths = write_family(tmp_path)           # name -> Path of the written URDF
    d = oracle_clearances(members["gripper"], q, obstacles)   # (n, bodies, obstacles), metres

The members: ``base_cylinder`` (a base collision cylinder), ``gripper`` (a base sphere and a
gripper sphere at the tip, 0.2 m above the plane), ``long_capsule`` (a 13 m capsule on a 9 m link,
offset along it: it sticks out 3 m past the tip and 1 m behind the elbow), ``fat`` (capsules of
radius 0.3), ``moved_base`` (joint1 at (2, -1, 0.5) turned 0.7 rad), ``short`` (links of 7 m and
5.5 m), ``shapes`` (a box link, a flat-ended horizontal cylinder, a tilted capsule, a box in a
general orientation, a vertical cylinder, joint1 about -z). Every member carries a
report-task3-like scenario (TOML text, the report's waypoints and obstacle moved with the base,
scaled to the arm's reach) and, in ``expect``, what planning it does (``"plan"``, or
``"exit 3: <fragment of the reason>"``).

The oracle uses numpy only: its own forward kinematics of the description (not the URDF parser),
its own projection of each geometry on z = 0 (rotation matrices from rpy, corners, a convex hull)
and closed-form planar signed distances (disc, stadium, convex polygon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "Geometry",
    "Member",
    "family",
    "oracle_clearances",
    "oracle_levers",
    "oracle_positions",
    "planar_description",
    "polygon_signed_distance",
    "segment_distance",
    "write_family",
]

TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class Geometry:
    """One ``<collision>``: on ``link`` (base_link, link1, link2 or gripper), pose ``xyz``/``rpy``
    in that link's frame; ``shape`` sphere (radius), capsule or cylinder (radius, length along
    local z), box (size)."""

    body: str  # the body name the engine must give it
    link: str
    name: str
    shape: str
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius: float = 0.0
    length: float = 0.0
    size: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Member:
    """A URDF of the family and everything needed to check it.

    Attributes:
        base: joint1's origin (x, y, z) in the world, metres; ``yaw`` its heading, radians.
        lengths: (L1, L2), metres; joint2 at (L1, 0, 0) in link1, the tip at (L2, 0, 0) in link2.
        signs: joint axes, +1 for +z, -1 for -z.
        gripper: the gripper link's origin in link2's frame (a fixed joint), or None.
        limits: (lower, upper) radians per joint.
        scenario: a report-task3-like scenario, TOML, whose robot is the member's URDF (``{urdf}``
            is replaced by its path when written).
        expect: ``"plan"`` or ``"exit 3: <reason fragment>"``.
    """

    name: str
    geometries: tuple[Geometry, ...]
    lengths: tuple[float, float] = (9.0, 9.0)
    base: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    signs: tuple[int, int] = (1, 1)
    gripper: tuple[float, float, float] | None = None
    limits: tuple[tuple[float, float], tuple[float, float]] = ((-TWO_PI, TWO_PI), (-math.pi, math.pi))
    expect: str = "plan"
    scenario: str = field(default="")

    @property
    def bodies(self) -> tuple[str, ...]:
        """The engine's body names: the geometries (base first, then link1, link2, gripper) and the tip."""
        rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
        return (*(g.body for g in sorted(self.geometries, key=lambda g: rank[g.link])), "tip")

    @property
    def body_joints(self) -> tuple[int, ...]:
        rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
        return (*sorted(rank[g.link] for g in self.geometries), 2)

    @property
    def urdf(self) -> str:
        return _urdf_text(self)


# -- URDF text ----------------------------------------------------------------------------------


def _f(values: tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _collision(g: Geometry) -> str:
    if g.shape == "sphere":
        shape = f'<sphere radius="{g.radius!r}"/>'
    elif g.shape in ("capsule", "cylinder"):
        shape = f'<cylinder radius="{g.radius!r}" length="{g.length!r}"/>'
    else:
        shape = f'<box size="{_f(g.size)}"/>'
    return (
        f'    <collision name="{g.name}">\n      <origin xyz="{_f(g.xyz)}" rpy="{_f(g.rpy)}"/>\n'
        f"      <geometry>{shape}</geometry>\n    </collision>\n"
    )


def _link(name: str, geometries: list[Geometry], mass: float | None) -> str:
    body = "".join(_collision(g) for g in geometries)
    capsules = [g for g in geometries if g.shape == "capsule"]
    if capsules:
        body += "    <collision_checking>" + "".join(f'<capsule name="{g.name}"/>' for g in capsules) + "</collision_checking>\n"
    if mass is not None:
        body += (
            f'    <inertial><origin xyz="0 0 0"/><mass value="{mass!r}"/>'
            '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>\n'
        )
    return f'  <link name="{name}">\n{body}  </link>\n'


def _urdf_text(m: Member) -> str:
    by_link: dict[str, list[Geometry]] = {"base_link": [], "link1": [], "link2": [], "gripper": []}
    for g in m.geometries:
        by_link[g.link].append(g)
    (lo1, hi1), (lo2, hi2) = m.limits
    text = f'<?xml version="1.0"?>\n<robot name="{m.name}">\n'
    text += _link("base_link", by_link["base_link"], None)
    text += _link("link1", by_link["link1"], 2.0) + _link("link2", by_link["link2"], 1.5)
    if m.gripper is not None:
        text += _link("gripper", by_link["gripper"], 0.5)
    text += '  <link name="tip"/>\n'
    text += (
        f'  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>'
        f'<origin xyz="{_f(m.base)}" rpy="0 0 {m.yaw!r}"/><axis xyz="0 0 {m.signs[0]}"/>'
        f'<limit lower="{lo1!r}" upper="{hi1!r}" effort="100" velocity="10"/></joint>\n'
    )
    text += (
        f'  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>'
        f'<origin xyz="{m.lengths[0]!r} 0 0"/><axis xyz="0 0 {m.signs[1]}"/>'
        f'<limit lower="{lo2!r}" upper="{hi2!r}" effort="100" velocity="10"/></joint>\n'
    )
    if m.gripper is not None:
        text += (
            f'  <joint name="gripper_joint" type="fixed"><parent link="link2"/><child link="gripper"/>'
            f'<origin xyz="{_f(m.gripper)}"/></joint>\n'
        )
    text += (
        f'  <joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
        f'<origin xyz="{m.lengths[1]!r} 0 0"/></joint>\n</robot>\n'
    )
    return text


def _scenario(m: Member, obstacle_shift: float = 0.0) -> str:
    """The report's Task 3 (A (2, 5), B (5, 8), C (14, 7), obstacle (10, 7) r 1.5, smooth) scaled to
    the arm's reach and carried by the base's pose."""
    scale = sum(m.lengths) / 18.0
    c, s = math.cos(m.yaw), math.sin(m.yaw)

    def place(x: float, y: float) -> tuple[float, float]:
        x, y = scale * x, scale * y
        return (m.base[0] + c * x - s * y, m.base[1] + s * x + c * y)

    points = [place(2.0, 5.0), place(5.0, 8.0), place(14.0, 7.0)]
    centre = place(10.0, 7.0 + obstacle_shift)
    waypoints = "".join(f"[[waypoints]]\nposition = [{x!r}, {y!r}]\n\n" for x, y in points)
    return (
        f'name = "{m.name}: report-task3-like"\norder = 3\nmode = "smooth"\nrobot = "{{urdf}}"\n'
        f"durations = [3.0, 5.0]\n\n{waypoints}[[obstacles]]\ncenter = [{centre[0]!r}, {centre[1]!r}]\n"
        f"radius = {1.5 * scale!r}\n"
    )


def _capsules(radius: float, lengths: tuple[float, float]) -> tuple[Geometry, Geometry]:
    half_pi = math.pi / 2
    return (
        Geometry("link1", "link1", "link1_capsule", "capsule", (lengths[0] / 2, 0, 0), (0, half_pi, 0), radius, lengths[0]),
        Geometry("link2", "link2", "link2_capsule", "capsule", (lengths[1] / 2, 0, 0), (0, half_pi, 0), radius, lengths[1]),
    )


def family() -> dict[str, Member]:
    """Every member, by name."""
    half_pi = math.pi / 2
    members = [
        Member(
            "base_cylinder",
            (
                Geometry("base_link", "base_link", "pedestal", "cylinder", (0, 0, -0.2), radius=0.6, length=0.4),
                *_capsules(0.05, (9.0, 9.0)),
            ),
        ),
        Member(
            "gripper",
            (
                Geometry("base_link", "base_link", "dome", "sphere", (0, 0, 0.1), radius=0.5),
                *_capsules(0.05, (9.0, 9.0)),
                Geometry("gripper", "gripper", "palm", "sphere", radius=0.4),
            ),
            gripper=(9.0, 0.0, 0.2),
        ),
        Member(
            "long_capsule",
            (_capsules(0.05, (9.0, 9.0))[0], Geometry("link2", "link2", "tool", "capsule", (5.5, 0, 0), (0, half_pi, 0), 0.05, 13.0)),
        ),
        Member("fat", _capsules(0.3, (9.0, 9.0))),
        Member(
            "moved_base",
            (
                Geometry("base_link", "base_link", "plate", "box", (2.0, -1.0, 0.0), (0, 0, 0.3), size=(1.0, 0.8, 0.5)),
                *_capsules(0.05, (9.0, 9.0)),
            ),
            base=(2.0, -1.0, 0.5),
            yaw=0.7,
        ),
        Member("short", _capsules(0.05, (7.0, 5.5)), lengths=(7.0, 5.5)),
        Member(
            "shapes",
            (
                Geometry("base_link", "base_link", "column", "cylinder", (0, 0, 0.5), radius=0.4, length=1.0),
                Geometry("link1", "link1", "beam", "box", (4.5, 0, 0), (0, 0, 0), size=(9.0, 0.3, 0.2)),
                Geometry("link2:rod", "link2", "rod", "cylinder", (4.0, 0, 0.1), (0, half_pi, 0), radius=0.1, length=8.0),
                Geometry("link2:strut", "link2", "strut", "capsule", (6.0, 0.2, 0.3), (0.4, 1.2, 0.0), 0.08, 2.0),
                Geometry("link2:hand", "link2", "hand", "box", (8.6, 0, 0.05), (0.3, 0.5, 0.2), size=(0.6, 0.4, 0.3)),
                Geometry("link2:knuckle", "link2", "knuckle", "cylinder", (0, 0, 0.2), radius=0.25, length=0.3),
            ),
            signs=(-1, 1),
        ),
    ]
    outcomes = {"long_capsule": "exit 3: tool"}
    out = {}
    for m in members:
        m = Member(**{**m.__dict__, "expect": outcomes.get(m.name, "plan")})
        out[m.name] = Member(**{**m.__dict__, "scenario": _scenario(m)})
    return out


def write_family(folder: str | Path) -> dict[str, Path]:
    """Write every member's URDF (``<name>.urdf``) and scenario (``<name>.toml``) into ``folder``;
    returns name -> URDF path."""
    folder = Path(folder)
    paths = {}
    for name, m in family().items():
        urdf = folder / f"{name}.urdf"
        urdf.write_text(m.urdf)
        (folder / f"{name}.toml").write_text(m.scenario.replace("{urdf}", urdf.name))
        paths[name] = urdf
    return paths


# -- the oracle ---------------------------------------------------------------------------------


def _rotation(rpy: tuple[float, float, float]) -> np.ndarray:
    """URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def planar_description(m: Member, g: Geometry) -> tuple[str, np.ndarray, float]:
    """The geometry's shadow in its joint's planar frame (axis at the origin, link along +x at q = 0;
    the world frame for the base): kind, points, radius."""
    offset = np.zeros(3)
    if g.link == "gripper":
        offset = np.asarray(m.gripper, dtype=float)
    rotation, centre = _rotation(g.rpy), np.asarray(g.xyz, dtype=float) + offset
    axis = rotation[:, 2]
    if g.shape == "sphere":
        return "disc", centre[None, :2], g.radius
    if g.shape == "capsule":
        ends = np.array([centre - g.length / 2 * axis, centre + g.length / 2 * axis])[:, :2]
        return "stadium", ends, g.radius
    if g.shape == "cylinder":
        if abs(abs(axis[2]) - 1) < 1e-12:
            return "disc", centre[None, :2], g.radius
        assert abs(axis[2]) < 1e-12, "the family has only vertical or horizontal flat cylinders"
        u = axis[:2] / np.linalg.norm(axis[:2])
        v = np.array([-u[1], u[0]])
        corners = [centre[:2] + a * g.length / 2 * u + b * g.radius * v for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        return "polygon", np.array(corners), 0.0
    half = np.asarray(g.size) / 2
    corners = np.array([centre + rotation @ (half * np.array([sx, sy, sz])) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    from scipy.spatial import ConvexHull

    hull = ConvexHull(corners[:, :2])
    return "polygon", corners[hull.vertices, :2], 0.0  # scipy gives 2-D hulls counterclockwise


def oracle_positions(m: Member, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Planar forward kinematics of the description: absolute link angles a1, a2 (n,), elbow and tip (n, 2)."""
    q = np.atleast_2d(q)
    a1 = m.yaw + m.signs[0] * q[:, 0]
    a2 = a1 + m.signs[1] * q[:, 1]
    base = np.asarray(m.base[:2], dtype=float)
    elbow = base + m.lengths[0] * np.stack([np.cos(a1), np.sin(a1)], axis=1)
    tip = elbow + m.lengths[1] * np.stack([np.cos(a2), np.sin(a2)], axis=1)
    return a1, a2, elbow, tip


def segment_distance(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``c`` (n, 2) to segments a -> b (n, 2)."""
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", c - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0.0, 1.0)
    return np.hypot(*(a + t[:, None] * ab - c).T)


def polygon_signed_distance(c: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Signed distance from points ``c`` (n, 2) to convex polygons ``vertices`` (n, k, 2)
    (counterclockwise): negative inside."""
    k = vertices.shape[1]
    distance = np.full(c.shape[0], np.inf)
    inside = np.ones(c.shape[0], dtype=bool)
    for i in range(k):
        a, b = vertices[:, i], vertices[:, (i + 1) % k]
        distance = np.minimum(distance, segment_distance(c, a, b))
        e, w = b - a, c - a
        inside &= e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0] >= 0
    return np.where(inside, -distance, distance)


def oracle_clearances(m: Member, q: np.ndarray, obstacles: list[tuple[tuple[float, float], float]] | list) -> np.ndarray:
    """Signed planar distances ``(n, len(m.bodies), len(obstacles))`` in metres of every geometry's
    shadow and the tip to every obstacle ``(centre, radius)`` (or objects with ``center``, ``radius``)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    a1, a2, elbow, tip = oracle_positions(m, q)
    base = np.asarray(m.base[:2], dtype=float)
    rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
    ordered = sorted(m.geometries, key=lambda g: rank[g.link])
    circles = [
        (np.asarray(o.center, dtype=float), float(o.radius)) if hasattr(o, "center") else (np.asarray(o[0], dtype=float), float(o[1]))
        for o in obstacles
    ]
    out = np.empty((n, len(ordered) + 1, len(circles)))
    for b, g in enumerate(ordered):
        kind, points, radius = planar_description(m, g)
        joint = rank[g.link]
        if joint == 0:
            world = np.broadcast_to(points, (n, *points.shape))
        else:
            angle, origin = (a1, np.broadcast_to(base, (n, 2))) if joint == 1 else (a2, elbow)
            cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
            world = np.stack(
                [
                    origin[:, None, 0] + cos * points[:, 0] - sin * points[:, 1],
                    origin[:, None, 1] + sin * points[:, 0] + cos * points[:, 1],
                ],
                axis=2,
            )
        for k, (centre, obstacle_radius) in enumerate(circles):
            c = np.broadcast_to(centre, (n, 2))
            if kind == "disc":
                d = np.hypot(*(world[:, 0] - c).T) - radius
            elif kind == "stadium":
                d = segment_distance(c, world[:, 0], world[:, 1]) - radius
            else:
                d = polygon_signed_distance(c, world)
            out[:, b, k] = d - obstacle_radius
    for k, (centre, obstacle_radius) in enumerate(circles):
        out[:, -1, k] = np.hypot(*(tip - centre).T) - obstacle_radius
    return out


def oracle_levers(m: Member) -> np.ndarray:
    """``(len(m.bodies), 2)``: per body (0, 0) on the base; (the farthest shadow point from joint1's
    axis, 0) on link 1; (L1, the farthest from joint2's axis) on link 2 and the gripper; (L1, L2)
    for the tip. Metres."""
    rank = {"base_link": 0, "link1": 1, "link2": 2, "gripper": 2}
    rows = []
    for g in sorted(m.geometries, key=lambda g: rank[g.link]):
        _kind, points, radius = planar_description(m, g)
        reach = float(np.max(np.hypot(points[:, 0], points[:, 1]))) + radius  # the axis is the frame's origin
        rows.append({0: (0.0, 0.0), 1: (reach, 0.0), 2: (m.lengths[0], reach)}[rank[g.link]])
    rows.append(m.lengths)
    return np.array(rows, dtype=float)
