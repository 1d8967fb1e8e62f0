r"""Write planar two-link URDFs with yourdfpy (``arm-plan make-urdf``).

The arm lies along +x at q = 0: ``base_link`` at the world origin, ``joint1`` about +z at the
origin, ``link1`` of length L1, ``joint2`` about +z at ``(L1, 0, 0)``, ``link2`` of length L2 and a
fixed ``tip`` frame at its end. Each link's collision is a ``<cylinder>`` of the link's length,
named in ``<collision_checking><capsule name="..."/>`` so that Pinocchio loads it as a
``coal.Capsule`` (a segment swept by a sphere of the given radius, metres). The visual geometry is a
cylinder plus a sphere at each joint, at least 0.1 m thick so that meshcat shows it even when the
collision radius is 0 (the report's line skeleton).

Each link carries an ``<inertial>``: mass ``m`` (kg, ``mass`` per link, or ``density`` kg/m^3 times
the volume pi r^2 L of the cylinder of the collision radius), centre of mass at the link's middle
and, about it, the inertia of a uniform rod along x (default)

.. math::  I_{xx} = 0, \qquad I_{yy} = I_{zz} = m L^2 / 12,

or of a solid cylinder of the collision radius r (``inertia="cylinder"``)

.. math::  I_{xx} = m r^2 / 2, \qquad I_{yy} = I_{zz} = m (3 r^2 + L^2) / 12.

Each joint's ``<limit>`` carries ``velocity`` (rad/s) and ``effort`` (N m). Files with radius > 0
load in yourdfpy, Pinocchio and Drake; Drake refuses radius 0 (a zero-radius cylinder).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np

from arm_plan.errors import RobotError
from arm_plan.output_files import atomic_path

__all__ = ["DEFAULT_MASS", "LENGTH_RANGE", "link_inertia", "make_two_link_urdf", "two_link_urdf_xml"]

InertiaKind = Literal["rod", "cylinder"]

_LINK_COLOURS = ((0.20, 0.40, 0.80, 1.0), (0.95, 0.55, 0.10, 1.0))


def _origin(x: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """Homogeneous transform: translation along x, then a rotation about y."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([[c, 0.0, s, x], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


#: Mass of each link when neither ``mass`` nor ``density`` is given, kg.
DEFAULT_MASS = 1.0
#: Default joint speed limit, rad/s, and torque limit, N m.
DEFAULT_VELOCITY_LIMIT = 10.0
DEFAULT_EFFORT_LIMIT = 100.0


def link_inertia(length: float, radius: float, mass: float, inertia: Literal["rod", "cylinder"] = "rod") -> np.ndarray:
    """The 3 x 3 inertia (kg m^2) about its centre of mass of a link along x: a uniform rod, or a
    solid cylinder of ``radius`` (see the module docstring)."""
    along = 0.0 if inertia == "rod" else mass * radius**2 / 2
    across = mass * length**2 / 12 + (0.0 if inertia == "rod" else mass * radius**2 / 4)
    return np.diag([along, across, across])


def _masses(lengths: tuple[float, float], radius: float, mass: float | None, density: float | None) -> tuple[float, float]:
    if mass is not None and density is not None:
        raise RobotError("--mass and --density are exclusive: give one")
    if density is not None:
        if not (math.isfinite(density) and density > 0):
            raise RobotError(f"--density must be a finite number of kg/m^3 > 0, got {density!r}")
        if radius <= 0:
            raise RobotError(f"--density needs --radius > 0 (the volume is pi r^2 L), got radius {radius!r}")
        return (density * math.pi * radius**2 * lengths[0], density * math.pi * radius**2 * lengths[1])
    value = DEFAULT_MASS if mass is None else mass
    if not (math.isfinite(value) and value > 0):
        raise RobotError(f"--mass must be a finite number of kg > 0, got {value!r}")
    return (value, value)


#: Link lengths make-urdf accepts, metres: beyond them a tip position loses the shorter link to
#: rounding (1e154 + 1 - 1e154 == 0) or an inertia overflows.
LENGTH_RANGE = (1e-6, 1e6)


def _checked_values(
    l1: float,
    l2: float,
    radius: float,
    joint_limits: tuple[float, float],
    mass: float | None,
    density: float | None,
    inertia: InertiaKind,
    velocity_limit: float,
    effort_limit: float,
) -> tuple[float, float]:
    """Check every value of :func:`two_link_urdf_xml`; returns the two link masses (kg).

    Raises:
        RobotError: naming the option and the range it must be in.
    """
    low, high = LENGTH_RANGE
    for label, value in (("l1", l1), ("l2", l2)):
        if not (math.isfinite(value) and low <= value <= high):
            raise RobotError(f"--{label} must be a finite length in [{low:g}, {high:g}] metres, got {value!r}")
    if not (math.isfinite(radius) and 0 <= radius <= high):
        raise RobotError(f"--radius must be finite and in [0, {high:g}] metres, got {radius!r}")
    if not all(math.isfinite(v) and v > 0 for v in joint_limits):
        raise RobotError(f"joint limits must be finite and > 0 radians, got {joint_limits!r}")
    for label, value, unit in (("velocity-limit", velocity_limit, "rad/s"), ("effort-limit", effort_limit, "N m")):
        if not (math.isfinite(value) and value > 0):
            raise RobotError(f"--{label} must be a finite number of {unit} > 0, got {value!r}")
    if inertia not in ("rod", "cylinder"):
        raise RobotError(f"--inertia must be 'rod' or 'cylinder', got {inertia!r}")
    masses = _masses((l1, l2), radius, mass, density)
    option = "--mass" if density is None else "--density"
    for k, length in enumerate((l1, l2)):
        if not math.isfinite(masses[k]):
            raise RobotError(f"{option} gives link{k + 1} a mass of {masses[k]:g} kg, which is not finite: give a smaller {option}")
        moments = link_inertia(length, radius, masses[k], inertia)
        if not np.all(np.isfinite(moments)):
            raise RobotError(f"{option} and --l{k + 1} give link{k + 1} an infinite inertia: give smaller values")
    return masses


def _link(k: int, length: float, radius: float, visual_radius: float, mass: float, inertia: InertiaKind) -> Any:
    """``link{k}`` of the arm: its inertial, visuals (a cylinder and a joint sphere) and collision cylinder."""
    import yourdfpy

    link = f"link{k}"
    material = yourdfpy.Material(name=f"{link}_colour", color=yourdfpy.Color(rgba=np.array(_LINK_COLOURS[k - 1])))
    return yourdfpy.Link(
        name=link,
        inertial=yourdfpy.Inertial(origin=_origin(length / 2), mass=mass, inertia=link_inertia(length, radius, mass, inertia)),
        visuals=[
            yourdfpy.Visual(
                name=f"{link}_visual",
                origin=_origin(length / 2, math.pi / 2),
                material=material,
                geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=visual_radius, length=length)),
            ),
            yourdfpy.Visual(
                name=f"{link}_joint_visual",
                material=material,
                geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=round(1.5 * visual_radius, 9))),
            ),
        ],
        collisions=[
            yourdfpy.Collision(
                name=f"{link}_capsule",
                origin=_origin(length / 2, math.pi / 2),
                geometry=yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=radius, length=length)),
            )
        ],
    )


def two_link_urdf_xml(
    l1: float,
    l2: float,
    radius: float = 0.0,
    name: str = "two_link",
    joint_limits: tuple[float, float] = (2 * math.pi, math.pi),
    *,
    mass: float | None = None,
    density: float | None = None,
    inertia: Literal["rod", "cylinder"] = "rod",
    velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    effort_limit: float = DEFAULT_EFFORT_LIMIT,
) -> bytes:
    """The URDF document of a planar two-link arm, as bytes.

    Args:
        l1: first link length in metres, in :data:`LENGTH_RANGE`.
        l2: second link length in metres, in :data:`LENGTH_RANGE`.
        radius: collision capsule radius in metres, in [0, 1e6] (0 = a line segment).
        name: the robot's name.
        joint_limits: joint k turns within ``[-joint_limits[k], joint_limits[k]]`` radians. The
            default lets the shoulder pass through pi (a path may cross the -x axis) and the
            elbow take either sign.
        mass: kg per link (default 1 kg when ``density`` is not given either).
        density: kg/m^3 of the cylinder of radius ``radius`` (exclusive with ``mass``).
        inertia: ``"rod"`` (default) or ``"cylinder"`` of radius ``radius``, about the centre of mass.
        velocity_limit: rad/s, > 0, written into each joint's ``<limit>``.
        effort_limit: N m, > 0, written into each joint's ``<limit>``.

    Raises:
        RobotError: a bad value; the message names the option.
    """
    import yourdfpy
    from lxml import etree

    masses = _checked_values(l1, l2, radius, joint_limits, mass, density, inertia, velocity_limit, effort_limit)
    visual_radius = max(radius, 0.1)
    links = [
        yourdfpy.Link(
            name="base_link",
            visuals=[
                yourdfpy.Visual(
                    name="base_visual",
                    geometry=yourdfpy.Geometry(
                        cylinder=yourdfpy.Cylinder(radius=round(3 * visual_radius, 9), length=round(2 * visual_radius, 9))
                    ),
                    material=yourdfpy.Material(name="base_grey", color=yourdfpy.Color(rgba=np.array([0.3, 0.3, 0.3, 1.0]))),
                )
            ],
        )
    ]
    joints = []
    for k, length in enumerate((l1, l2), start=1):
        links.append(_link(k, length, radius, visual_radius, masses[k - 1], inertia))
        joints.append(
            yourdfpy.Joint(
                name=f"joint{k}",
                type="revolute",
                parent="base_link" if k == 1 else "link1",
                child=f"link{k}",
                origin=_origin(0.0 if k == 1 else l1),
                axis=np.array([0.0, 0.0, 1.0]),
                limit=yourdfpy.Limit(effort=effort_limit, velocity=velocity_limit, lower=-joint_limits[k - 1], upper=joint_limits[k - 1]),
            )
        )
    links.append(yourdfpy.Link(name="tip"))
    joints.append(yourdfpy.Joint(name="tip_joint", type="fixed", parent="link2", child="tip", origin=_origin(l2)))
    urdf = yourdfpy.URDF(robot=yourdfpy.Robot(name=name, links=links, joints=joints), build_scene_graph=False, load_meshes=False)

    tree = urdf.write_xml()
    for element in tree.getroot().iter("link"):
        if element.get("name") in ("link1", "link2"):
            checking = etree.SubElement(element, "collision_checking")
            etree.SubElement(checking, "capsule", attrib={"name": f"{element.get('name')}_capsule"})
    return bytes(etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True))


def make_two_link_urdf(
    path: str | Path,
    l1: float,
    l2: float,
    radius: float = 0.0,
    name: str | None = None,
    *,
    mass: float | None = None,
    density: float | None = None,
    inertia: Literal["rod", "cylinder"] = "rod",
    velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    effort_limit: float = DEFAULT_EFFORT_LIMIT,
) -> Path:
    """Write a two-link URDF to ``path`` and check that Pinocchio loads it with capsules.

    The options are those of :func:`two_link_urdf_xml`. The file is written to a temporary
    neighbour, loaded back with :class:`arm_plan.Arm` (which checks two revolute joints, the tip
    frame and the collision shapes) and only then renamed into place: ``path`` is either the
    complete, verified URDF or untouched.

    Returns:
        The path written.
    """
    from arm_plan.robot.arm import Arm

    target = Path(path)
    xml = two_link_urdf_xml(
        l1,
        l2,
        radius,
        name=name or target.stem.replace("-", "_") or "two_link",
        mass=mass,
        density=density,
        inertia=inertia,
        velocity_limit=velocity_limit,
        effort_limit=effort_limit,
    )
    with atomic_path(target) as temporary:
        temporary.write_bytes(xml)
        try:
            arm = Arm(temporary)
        except RobotError as exc:  # name the target, not its temporary neighbour
            raise RobotError(str(exc).replace(str(temporary), str(target))) from None
        shapes = {b.shape for b in arm.collision_bodies}
        if (
            not np.allclose(arm.link_lengths, (l1, l2), rtol=0, atol=1e-12)
            or not np.allclose(arm.link_radii, (radius, radius))
            or shapes != {"Capsule"}
        ):
            raise RobotError(f"the written URDF loads with lengths {arm.link_lengths}, radii {arm.link_radii} and shapes {shapes}")
    return target
