"""The URDF's collision geometries as the clearance engine's bodies: names, joints, shadows, levers.

Every collision geometry of every link, the base link's included, is a body, named ``<link>`` when
it is its link's only geometry and ``<link>:<collision name>`` otherwise (Pinocchio's
``<link>_<k>`` when the URDF names none; the qualified form too for a link called ``tip``, the
end-effector's name). A body moves with the joint Pinocchio attaches it to: 0 (the base, fixed),
1 .. N. Its shadow (:mod:`arm_plan.robot.shadows`) is taken at q = 0 in the world frame; every point
of it moves at most :math:`\\sum_k \\mathrm{lever}_k |w_k|` m/s, :math:`w_k` the absolute angular
speed of link k: a point x of link k moves as
:math:`\\dot x = \\sum_{i<k} w_i J (j_{i+1} - j_i) + w_k J (x - j_k)`, so a link-k body's lever is
:math:`(L_1, \\dots, L_{k-1}, \\max |x - j_k|, 0, \\dots, 0)`, :math:`L_i` the planar distance
between consecutive axes :math:`j_i, j_{i+1}` (for two joints: a link-1 body's (its farthest
shadow point from joint1's axis, 0), a link-2 body's (L1, its farthest from joint2's axis)).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_plan.errors import RobotError
from arm_plan.robot.shadows import Shadow, ShapeError, shadow_of
from arm_plan.types import FloatArray

__all__ = ["TIP", "Body", "link_of", "read_bodies"]

#: Name of the end-effector body.
TIP = "tip"


@dataclass(frozen=True)
class Body:
    """One collision geometry of the URDF, as the clearance engine sees it.

    Attributes:
        name: ``<link>`` for a link's only geometry, ``<link>:<geometry name>`` otherwise.
        link: the URDF link carrying it.
        geometry: the ``<collision name>`` (or Pinocchio's ``<link>_<k>`` when unnamed).
        shape: the coal shape Pinocchio loaded (``"Capsule"``, ``"Sphere"``, ``"Box"``, ``"Cylinder"``).
        joint: 0 fixed to the world (base), k moves with joint k (1 .. N).
        shadow: its projection on z = 0 in the world frame at q = 0.
        lever: ``(l1, ..., lN)`` metres: every point of the body moves at most
            ``sum_k lk |wk|`` m/s (wk the absolute angular speed of link k).
    """

    name: str
    link: str
    geometry: str
    shape: str
    joint: int
    shadow: Shadow
    lever: tuple[float, ...]


def link_of(model: Any, joint: int) -> str:
    """The URDF link that joint ``joint`` of a Pinocchio model moves (its BODY frame)."""
    return str(next(f.name for f in model.frames if f.parentJoint == joint and f.type.name == "BODY"))


def read_bodies(
    model: Any, collision_model: Any, urdf_names: dict[str, tuple[str | None, ...]], axes: Sequence[FloatArray], label: str
) -> tuple[Body, ...]:
    """The bodies of a loaded arm, base first, then link 1's, link 2's, ..., each in Pinocchio's order.

    Args:
        model, collision_model: Pinocchio's models of the URDF.
        urdf_names: per link, the ``<collision name>`` attributes in file order (None if absent).
        axes: joint 1's .. joint N's axes (x, y) at q = 0, metres.
        label: the URDF, for messages.

    Raises:
        RobotError: a shape without an exact shadow, or a moving link without collision geometry.
    """
    import pinocchio as pin

    objects = list(collision_model.geometryObjects)
    data, geometry_data = model.createData(), collision_model.createData()
    pin.updateGeometryPlacements(model, data, collision_model, geometry_data, np.zeros(model.nq))
    links = [str(model.frames[g.parentFrame].name) for g in objects]
    seen: dict[str, int] = {}
    geometry_names = []
    for g, link in zip(objects, links, strict=True):
        k = seen.get(link, 0)
        seen[link] = k + 1
        given = urdf_names.get(link, ())
        name = given[k] if k < len(given) else None
        geometry_names.append(name if name else str(g.name))
    n = len(axes)
    lengths = [float(np.hypot(*(np.asarray(axes[k + 1]) - np.asarray(axes[k])))) for k in range(n - 1)]
    bodies = []
    for index, (g, link, geometry) in enumerate(zip(objects, links, geometry_names, strict=True)):
        placement = geometry_data.oMg[index]
        try:
            shadow = shadow_of(g.geometry, placement.rotation, placement.translation)
        except ShapeError as exc:
            raise RobotError(f"{label}: link {link!r} collision {geometry!r}: {exc}") from None
        joint = int(g.parentJoint)
        lever = tuple([*lengths[: joint - 1], shadow.farthest_from(axes[joint - 1]), *[0.0] * (n - joint)] if joint else [0.0] * n)
        single = links.count(link) == 1 and link != TIP
        bodies.append(Body(link if single else f"{link}:{geometry}", link, geometry, type(g.geometry).__name__, joint, shadow, lever))
    if len({b.name for b in bodies}) != len(bodies):  # repeated <collision name>s: Pinocchio's are unique
        bodies = [
            b
            if links.count(b.link) == 1 and b.link != TIP
            else Body(f"{b.link}:{objects[i].name}", b.link, str(objects[i].name), b.shape, b.joint, b.shadow, b.lever)
            for i, b in enumerate(bodies)
        ]
    for joint in range(1, n + 1):
        if not any(b.joint == joint for b in bodies):
            raise RobotError(
                f"{label}: joint {model.names[joint]!r} moves no collision geometry: give link "
                f"{link_of(model, joint)!r} a <collision> (capsule, cylinder, box or sphere)"
            )
    return tuple(sorted(bodies, key=lambda b: b.joint))
