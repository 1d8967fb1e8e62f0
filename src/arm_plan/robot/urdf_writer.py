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

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from arm_plan.errors import RobotError
from arm_plan.output_files import atomic_path

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["DEFAULT_MASS", "LENGTH_RANGE", "MadeArm", "link_inertia", "made_arm", "make_two_link_urdf", "two_link_urdf_xml"]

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


def _masses(
    lengths: tuple[float, float], radius: float, mass: float | None, density: float | None, masses: tuple[float, float] | None = None
) -> tuple[float, float]:
    if sum(v is not None for v in (mass, density, masses)) > 1:
        raise RobotError("--mass and --density are exclusive: give one")
    if masses is not None:
        if not all(math.isfinite(m) and m > 0 for m in masses):
            raise RobotError(f"link masses must be finite numbers of kg > 0, got {masses!r}")
        return (float(masses[0]), float(masses[1]))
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
    masses: tuple[float, float] | None = None,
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
    given = masses
    masses = _masses((l1, l2), radius, mass, density, given)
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
    masses: tuple[float, float] | None = None,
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
        masses: kg of link1 and link2 (exclusive with ``mass`` and ``density``; :func:`remake` uses it).

    Raises:
        RobotError: a bad value; the message names the option.
    """
    import yourdfpy
    from lxml import etree

    masses = _checked_values(l1, l2, radius, joint_limits, mass, density, inertia, velocity_limit, effort_limit, masses)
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


# ---------------------------------------------------------------------------------------------
# Remaking an arm with other lengths (sweeps over robot.l1, robot.l2, robot.radius)

#: Relative difference up to which a reloaded number counts as the same (URDF text rounding).
REMAKE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class MadeArm:
    """What :func:`two_link_urdf_xml` needs to write an arm again: its make-urdf parameters.

    Attributes:
        l1, l2, radius: link lengths and capsule radius, metres.
        masses: link1's and link2's masses, kg (kept when a length changes; the inertia follows).
        inertia: ``"rod"`` or ``"cylinder"``.
        joint_limits: joint k turns within ``[-joint_limits[k], joint_limits[k]]``, radians.
        velocity_limit, effort_limit: rad/s and N m, both joints.
    """

    l1: float
    l2: float
    radius: float
    masses: tuple[float, float]
    inertia: InertiaKind
    joint_limits: tuple[float, float]
    velocity_limit: float
    effort_limit: float

    def xml(self, name: str = "two_link") -> bytes:
        """The URDF of this arm (:func:`two_link_urdf_xml`)."""
        return two_link_urdf_xml(
            self.l1,
            self.l2,
            self.radius,
            name=name,
            joint_limits=self.joint_limits,
            masses=self.masses,
            inertia=self.inertia,
            velocity_limit=self.velocity_limit,
            effort_limit=self.effort_limit,
        )

    def with_values(self, l1: float, l2: float, radius: float) -> MadeArm:
        """The same arm with other lengths and radius (metres)."""
        return dataclasses.replace(self, l1=l1, l2=l2, radius=radius)


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=REMAKE_TOLERANCE, atol=REMAKE_TOLERANCE * 1e-3))


def _difference(arm: Arm, other: Arm) -> str | None:
    """The first thing in which two arms' Pinocchio models differ, or None."""
    a, b = arm.model, other.model
    for j in (1, 2):
        name = a.names[j]
        if not _same(a.jointPlacements[j].homogeneous, b.jointPlacements[j].homogeneous):
            return f"joint {name!r} is placed otherwise (base offset, heading or height)"
        if not (_same(a.inertias[j].mass, b.inertias[j].mass) and _same(a.inertias[j].lever, b.inertias[j].lever)):
            return f"the mass or centre of mass moved by joint {name!r} is not a make-urdf link's"
        if not _same(a.inertias[j].inertia, b.inertias[j].inertia):
            return f"the inertia moved by joint {name!r} is neither a rod's nor a cylinder's"
    if not (_same(a.lowerPositionLimit, b.lowerPositionLimit) and _same(a.upperPositionLimit, b.upperPositionLimit)):
        return "its joint limits are not symmetric about 0"
    if not (_same(a.velocityLimit, b.velocityLimit) and _same(a.effortLimit, b.effortLimit)):
        return "its joints have different velocity or effort limits"
    if not _same(a.frames[arm.tip_frame_id].placement.homogeneous, b.frames[other.tip_frame_id].placement.homogeneous):
        return f"its tip frame {arm.tip_frame!r} is not at the end of link2"
    mine, theirs = arm.collision_model.geometryObjects, other.collision_model.geometryObjects
    if len(mine) != len(theirs):
        return f"it has {len(mine)} collision geometries, a make-urdf arm {len(theirs)} (one capsule per link)"
    for g, h in zip(mine, theirs, strict=True):
        shape, made = g.geometry, h.geometry
        if type(shape) is not type(made) or g.parentJoint != h.parentJoint or not _same(g.placement.homogeneous, h.placement.homogeneous):
            return f"its collision geometry {g.name!r} is not a make-urdf capsule along its link"
        if not (_same(shape.radius, made.radius) and _same(shape.halfLength, made.halfLength)):
            return f"its capsule {g.name!r} is not as long as its link (or its radius differs from the other link's)"
    return None


def made_arm(arm: Arm) -> MadeArm | str:
    """The make-urdf parameters of ``arm``, or why it cannot be remade with other lengths.

    The parameters are read from the model (lengths, the larger capsule radius, masses, the
    inertia kind from link1's moment about its axis, limits); the arm counts as made by make-urdf
    when the URDF those parameters write loads into the same Pinocchio model, to
    :data:`REMAKE_TOLERANCE` (joint placements, inertias, limits, tip frame, capsules).
    """
    import tempfile

    from arm_plan.robot.arm import Arm

    model = arm.model
    radius = max(arm.link_radii)
    along = float(model.inertias[1].inertia[0, 0])
    try:
        made = MadeArm(
            l1=arm.link_lengths[0],
            l2=arm.link_lengths[1],
            radius=radius,
            masses=(float(model.inertias[1].mass), float(model.inertias[2].mass)),
            inertia="rod" if along == 0.0 or radius == 0.0 else "cylinder",
            joint_limits=(float(model.upperPositionLimit[0]), float(model.upperPositionLimit[1])),
            velocity_limit=float(model.velocityLimit[0]),
            effort_limit=float(model.effortLimit[0]),
        )
        with tempfile.TemporaryDirectory(prefix="arm_plan_remake_") as folder:
            path = Path(folder) / "arm.urdf"
            path.write_bytes(made.xml())
            again = Arm(path)
    except RobotError as exc:
        return f"its values are not make-urdf's ({' '.join(str(exc).split())})"
    difference = _difference(arm, again)
    return made if difference is None else difference
