r"""Write planar serial arms of 2 to 8 links as URDFs with yourdfpy (``arm-plan make-urdf``).

The arm of links of lengths :math:`L_1, \dots, L_N` (metres) lies along +x at q = 0:
``base_link`` at the world origin, ``joint1`` about +z at the origin, and for k = 1..N ``link{k}``
of length :math:`L_k` from ``joint{k}``, whose axis is at :math:`x = L_1 + \dots + L_{k-1}`; each
``joint{k+1}`` sits at the end of ``link{k}``, and a fixed ``tip`` frame at the end of ``link{N}``.
With every joint about +z the tip is at

.. math::  p(q) = \sum_{k=1}^{N} L_k \, (\cos \theta_k, \sin \theta_k), \qquad \theta_k = q_1 + \dots + q_k.

Each link's collision is a ``<cylinder>`` of the link's length, named in
``<collision_checking><capsule name="..."/>`` so that Pinocchio loads it as a ``coal.Capsule`` (a
segment swept by a sphere of the given radius, metres). The visual geometry is a cylinder plus a
sphere at each joint, at least 0.1 m thick so that meshcat shows it even when the collision radius
is 0 (the report's line skeleton).

Each link carries an ``<inertial>``: mass ``m`` (kg, ``mass`` per link, or ``density`` kg/m^3 times
the volume pi r^2 L of the cylinder of the collision radius), centre of mass at the link's middle
and, about it, the inertia of a uniform rod along x (default)

.. math::  I_{xx} = 0, \qquad I_{yy} = I_{zz} = m L^2 / 12,

or of a solid cylinder of the collision radius r (``inertia="cylinder"``)

.. math::  I_{xx} = m r^2 / 2, \qquad I_{yy} = I_{zz} = m (3 r^2 + L^2) / 12.

Each joint's ``<limit>`` carries ``velocity`` (rad/s) and ``effort`` (N m); by default joint1 turns
within +-2 pi rad and every other joint within +-pi rad. Files with radius > 0 load in yourdfpy,
Pinocchio and Drake; Drake refuses radius 0 (a zero-radius cylinder). For two links,
:func:`two_link_urdf_xml` and :func:`make_two_link_urdf` are :func:`serial_urdf_xml` and
:func:`make_serial_urdf` with the two-link option names (``--l1``, ``--l2``) in their messages.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from arm_plan.errors import RobotError
from arm_plan.output_files import atomic_path
from arm_plan.robot.urdf_values import (
    DEFAULT_EFFORT_LIMIT,
    DEFAULT_MASS,
    DEFAULT_VELOCITY_LIMIT,
    LENGTH_RANGE,
    LINK_COUNTS,
    ArmOptions,
    InertiaKind,
    checked_values,
    default_joint_limits,
    link_inertia,
)

__all__ = [
    "DEFAULT_EFFORT_LIMIT",
    "DEFAULT_MASS",
    "DEFAULT_VELOCITY_LIMIT",
    "LENGTH_RANGE",
    "LINK_COUNTS",
    "WrittenArm",
    "default_joint_limits",
    "link_inertia",
    "make_serial_urdf",
    "make_two_link_urdf",
    "serial_urdf_xml",
    "two_link_urdf_xml",
    "written_arm",
]

#: Link colours (RGBA) in chain order: link1 blue, link2 orange (the two-link arm's), then more.
_LINK_COLOURS = (
    (0.20, 0.40, 0.80, 1.0),
    (0.95, 0.55, 0.10, 1.0),
    (0.20, 0.65, 0.30, 1.0),
    (0.60, 0.30, 0.70, 1.0),
    (0.85, 0.25, 0.25, 1.0),
    (0.10, 0.65, 0.70, 1.0),
    (0.75, 0.65, 0.10, 1.0),
    (0.55, 0.35, 0.20, 1.0),
)
_COUNT_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight"}


def _origin(x: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """Homogeneous transform: translation along x, then a rotation about y."""
    c, s = math.cos(pitch), math.sin(pitch)
    return np.array([[c, 0.0, s, x], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


def _link(k: int, length: float, radius: float, visual_radius: float, mass: float, inertia: InertiaKind) -> Any:
    """``link{k}`` of the arm: its inertial, visuals (a cylinder and a joint sphere) and collision cylinder."""
    import yourdfpy

    link = f"link{k}"
    colour = _LINK_COLOURS[(k - 1) % len(_LINK_COLOURS)]
    material = yourdfpy.Material(name=f"{link}_colour", color=yourdfpy.Color(rgba=np.array(colour)))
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


def _base_link(visual_radius: float) -> Any:
    import yourdfpy

    return yourdfpy.Link(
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


def _xml(lengths: Sequence[float], labels: Sequence[str], name: str, options: ArmOptions) -> bytes:
    """The URDF document of the chain ``lengths`` (checked, ``labels`` naming them in messages)."""
    import yourdfpy
    from lxml import etree

    limits, masses = checked_values(lengths, labels, options)
    visual_radius = max(options.radius, 0.1)
    links, joints = [_base_link(visual_radius)], []
    speed, effort = options.velocity_limit, options.effort_limit
    for k, length in enumerate(lengths, start=1):
        links.append(_link(k, length, options.radius, visual_radius, masses[k - 1], options.inertia))
        joints.append(
            yourdfpy.Joint(
                name=f"joint{k}",
                type="revolute",
                parent="base_link" if k == 1 else f"link{k - 1}",
                child=f"link{k}",
                origin=_origin(0.0 if k == 1 else lengths[k - 2]),
                axis=np.array([0.0, 0.0, 1.0]),
                limit=yourdfpy.Limit(effort=effort, velocity=speed, lower=-limits[k - 1], upper=limits[k - 1]),
            )
        )
    links.append(yourdfpy.Link(name="tip"))
    joints.append(yourdfpy.Joint(name="tip_joint", type="fixed", parent=f"link{len(lengths)}", child="tip", origin=_origin(lengths[-1])))
    urdf = yourdfpy.URDF(robot=yourdfpy.Robot(name=name, links=links, joints=joints), build_scene_graph=False, load_meshes=False)

    tree = urdf.write_xml()
    chain = {f"link{k}" for k in range(1, len(lengths) + 1)}
    for element in tree.getroot().iter("link"):
        if element.get("name") in chain:
            checking = etree.SubElement(element, "collision_checking")
            etree.SubElement(checking, "capsule", attrib={"name": f"{element.get('name')}_capsule"})
    return bytes(etree.tostring(tree, xml_declaration=True, encoding="utf-8", pretty_print=True))


def _serial_labels(count: int) -> tuple[str, ...]:
    return tuple(f"--lengths value {k} (link{k})" for k in range(1, count + 1))


def serial_urdf_xml(
    lengths: Sequence[float],
    radius: float = 0.0,
    name: str | None = None,
    joint_limits: Sequence[float] | None = None,
    *,
    mass: float | None = None,
    density: float | None = None,
    inertia: Literal["rod", "cylinder"] = "rod",
    velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    effort_limit: float = DEFAULT_EFFORT_LIMIT,
    masses: Sequence[float] | None = None,
) -> bytes:
    """The URDF document of a planar serial arm of ``len(lengths)`` links (2 to 8), as bytes.

    Args:
        lengths: link lengths in metres, each in :data:`LENGTH_RANGE`, from the base to the tip.
        radius: collision capsule radius in metres, in [0, 1e6] (0 = a line segment), every link.
        name: the robot's name (default ``"two_link"``, ``"three_link"``, ... by the link count).
        joint_limits: joint k turns within ``[-joint_limits[k], joint_limits[k]]`` radians
            (default :func:`default_joint_limits`).
        mass: kg per link (default 1 kg when ``density`` is not given either).
        density: kg/m^3 of the cylinder of radius ``radius`` (exclusive with ``mass``).
        inertia: ``"rod"`` (default) or ``"cylinder"`` of radius ``radius``, about the centre of mass.
        velocity_limit: rad/s, > 0, written into each joint's ``<limit>``.
        effort_limit: N m, > 0, written into each joint's ``<limit>``.
        masses: kg of each link (exclusive with ``mass`` and ``density``; a remade arm uses it).

    Raises:
        RobotError: a bad value; the message names the option (``--lengths`` for the lengths).
    """
    options = ArmOptions(radius, joint_limits, mass, density, inertia, velocity_limit, effort_limit, masses)
    default = f"{_COUNT_WORDS.get(len(lengths), 'serial')}_link"
    return _xml(lengths, _serial_labels(len(lengths)), name or default, options)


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
    """:func:`serial_urdf_xml` of the two lengths ``l1`` and ``l2`` (metres), its messages naming
    ``--l1`` and ``--l2``; the other arguments are :func:`serial_urdf_xml`'s."""
    options = ArmOptions(radius, joint_limits, mass, density, inertia, velocity_limit, effort_limit, masses)
    return _xml((l1, l2), ("--l1", "--l2"), name, options)


# ---------------------------------------------------------------------------------------------
# Writing a file, verified


class WrittenArm(NamedTuple):
    """A URDF of this module as Pinocchio loads it.

    Attributes:
        lengths: each link's length, metres (the x offset of the next joint, or of the tip).
        radii: each link's capsule radius, metres.
        masses: each link's mass, kg.
    """

    lengths: tuple[float, ...]
    radii: tuple[float, ...]
    masses: tuple[float, ...]


def written_arm(path: Path) -> WrittenArm:
    """Load a URDF written by :func:`serial_urdf_xml` with Pinocchio and read its chain.

    Raises:
        RobotError: Pinocchio cannot load it, or it is not a chain of revolute joints about +z with
            one capsule per link and a ``tip`` frame on the last link (the message says what).
    """
    import coal

    from arm_plan.robot.urdf_files import load_models

    model, collision, _ = load_models(path)
    count = model.njoints - 1
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    if count < 1 or kinds != ["JointModelRZ"] * count or not model.existFrame("tip"):
        raise RobotError(f"{path}: Pinocchio loads the joints {kinds} and {'a' if model.existFrame('tip') else 'no'} tip frame")
    offsets = [model.jointPlacements[j] for j in range(2, model.njoints)] + [model.frames[model.getFrameId("tip")].placement]
    if not all(np.array_equal(m.rotation, np.eye(3)) and m.translation[1] == m.translation[2] == 0.0 for m in offsets):
        raise RobotError(f"{path}: a joint or the tip is not on the x axis of the link before it")
    lengths = tuple(float(m.translation[0]) for m in offsets)
    radii = []
    for j in range(1, model.njoints):
        shapes = [g.geometry for g in collision.geometryObjects if g.parentJoint == j]
        if len(shapes) != 1 or not isinstance(shapes[0], coal.Capsule):
            raise RobotError(f"{path}: link{j} has the collision shapes {[type(s).__name__ for s in shapes]}, not one capsule")
        radii.append(float(shapes[0].radius))
    return WrittenArm(lengths, tuple(radii), tuple(float(model.inertias[j].mass) for j in range(1, model.njoints)))


def _write_verified(target: Path, xml: bytes, lengths: Sequence[float], radius: float) -> Path:
    """Write ``xml`` to a temporary neighbour of ``target``, check that Pinocchio loads it with
    ``lengths`` and capsules of ``radius``, then rename it into place."""
    with atomic_path(target) as temporary:
        temporary.write_bytes(xml)
        try:
            arm = written_arm(temporary)
        except RobotError as exc:  # name the target, not its temporary neighbour
            raise RobotError(str(exc).replace(str(temporary), str(target))) from None
        if arm.lengths != tuple(float(v) for v in lengths) or arm.radii != (float(radius),) * len(lengths):
            raise RobotError(f"{target}: the written URDF loads with lengths {arm.lengths} and capsule radii {arm.radii}")
    return target


def make_serial_urdf(
    path: str | Path,
    lengths: Sequence[float],
    radius: float = 0.0,
    name: str | None = None,
    *,
    mass: float | None = None,
    density: float | None = None,
    inertia: Literal["rod", "cylinder"] = "rod",
    velocity_limit: float = DEFAULT_VELOCITY_LIMIT,
    effort_limit: float = DEFAULT_EFFORT_LIMIT,
) -> Path:
    """Write a planar serial arm's URDF to ``path`` and check that Pinocchio loads it with capsules.

    The options are those of :func:`serial_urdf_xml` (the robot's name defaults to the file's
    stem). The file is written to a temporary neighbour, loaded back with Pinocchio
    (:func:`written_arm`: the revolute joints, the tip frame, the lengths and the capsules) and
    only then renamed into place: ``path`` is either the complete, verified URDF or untouched.

    Returns:
        The path written.
    """
    target = Path(path)
    xml = serial_urdf_xml(
        lengths,
        radius,
        name=name or target.stem.replace("-", "_") or None,
        mass=mass,
        density=density,
        inertia=inertia,
        velocity_limit=velocity_limit,
        effort_limit=effort_limit,
    )
    return _write_verified(target, xml, lengths, radius)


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
    """:func:`make_serial_urdf` of the two lengths ``l1`` and ``l2`` (metres), its messages naming
    ``--l1`` and ``--l2`` (:func:`two_link_urdf_xml`).

    Returns:
        The path written.
    """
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
    return _write_verified(target, xml, (l1, l2), radius)
