"""Remaking an arm with other link lengths and radius (sweeps over ``robot.l1``, ``robot.l2``,
``robot.lengths[i]``, ``robot.radius``).

:func:`made_arm` reads the make-urdf parameters of an :class:`~arm_plan.robot.arm.Arm` (link
lengths and capsule radius in metres, masses in kg, the inertia kind, joint limits in radians,
speed limits in rad/s and torque limits in N m) and checks that the URDF
:func:`~arm_plan.robot.urdf_writer.serial_urdf_xml` writes from them loads into the same Pinocchio
model; :class:`MadeArm` writes the arm again with other lengths, keeping every other value.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from arm_plan.errors import RobotError
from arm_plan.robot.urdf_values import InertiaKind
from arm_plan.robot.urdf_writer import serial_urdf_xml

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["REMAKE_TOLERANCE", "MadeArm", "made_arm"]

#: Relative difference up to which a reloaded number counts as the same (URDF text rounding).
REMAKE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class MadeArm:
    """What :func:`~arm_plan.robot.urdf_writer.serial_urdf_xml` needs to write an arm again: its
    make-urdf parameters.

    Attributes:
        lengths: link lengths from the base to the tip, metres (2 to 8 of them).
        radius: capsule radius, metres.
        masses: each link's mass, kg (kept when a length changes; the inertia follows).
        inertia: ``"rod"`` or ``"cylinder"``.
        joint_limits: joint k turns within ``[-joint_limits[k], joint_limits[k]]``, radians.
        velocity_limit, effort_limit: rad/s and N m, every joint.
    """

    lengths: tuple[float, ...]
    radius: float
    masses: tuple[float, ...]
    inertia: InertiaKind
    joint_limits: tuple[float, ...]
    velocity_limit: float
    effort_limit: float

    @property
    def l1(self) -> float:
        """The first link's length, metres."""
        return self.lengths[0]

    @property
    def l2(self) -> float:
        """The second link's length, metres."""
        return self.lengths[1]

    def xml(self, name: str | None = None) -> bytes:
        """The URDF of this arm (:func:`~arm_plan.robot.urdf_writer.serial_urdf_xml`; the name
        defaults to ``two_link``, ``three_link``, ... by the link count)."""
        return serial_urdf_xml(
            self.lengths,
            self.radius,
            name=name,
            joint_limits=self.joint_limits,
            masses=self.masses,
            inertia=self.inertia,
            velocity_limit=self.velocity_limit,
            effort_limit=self.effort_limit,
        )

    def with_lengths(self, lengths: Sequence[float], radius: float) -> MadeArm:
        """The same arm with other link lengths and radius (metres); as many lengths as links."""
        if len(lengths) != len(self.lengths):
            raise RobotError(f"the arm has {len(self.lengths)} links, got {len(lengths)} lengths {tuple(lengths)!r}")
        return dataclasses.replace(self, lengths=tuple(lengths), radius=radius)

    def with_values(self, l1: float, l2: float, radius: float) -> MadeArm:
        """The same arm with other first two lengths and radius (metres), the other links kept."""
        return self.with_lengths((l1, l2, *self.lengths[2:]), radius)


def _same(a: Any, b: Any) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and bool(np.allclose(a, b, rtol=REMAKE_TOLERANCE, atol=REMAKE_TOLERANCE * 1e-3))


def _joint_difference(a: Any, b: Any) -> str | None:
    """The first joint at which two Pinocchio models differ (placement, mass, inertia), or None."""
    for j in range(1, a.njoints):
        name = a.names[j]
        if not _same(a.jointPlacements[j].homogeneous, b.jointPlacements[j].homogeneous):
            return f"joint {name!r} is placed otherwise (base offset, heading or height)"
        if not (_same(a.inertias[j].mass, b.inertias[j].mass) and _same(a.inertias[j].lever, b.inertias[j].lever)):
            return f"the mass or centre of mass moved by joint {name!r} is not a make-urdf link's"
        if not _same(a.inertias[j].inertia, b.inertias[j].inertia):
            return f"the inertia moved by joint {name!r} is neither a rod's nor a cylinder's"
    return None


def _difference(arm: Arm, other: Arm) -> str | None:
    """The first thing in which two arms' Pinocchio models differ, or None."""
    a, b = arm.model, other.model
    if a.njoints != b.njoints:
        return f"it has {a.njoints - 1} joints, the make-urdf arm {b.njoints - 1}"
    joint = _joint_difference(a, b)
    if joint is not None:
        return joint
    if not (_same(a.lowerPositionLimit, b.lowerPositionLimit) and _same(a.upperPositionLimit, b.upperPositionLimit)):
        return "its joint limits are not symmetric about 0"
    if not (_same(a.velocityLimit, b.velocityLimit) and _same(a.effortLimit, b.effortLimit)):
        return "its joints have different velocity or effort limits"
    if not _same(a.frames[arm.tip_frame_id].placement.homogeneous, b.frames[other.tip_frame_id].placement.homogeneous):
        return f"its tip frame {arm.tip_frame!r} is not at the end of link{a.njoints - 1}"
    mine, theirs = arm.collision_model.geometryObjects, other.collision_model.geometryObjects
    if len(mine) != len(theirs):
        return f"it has {len(mine)} collision geometries, a make-urdf arm {len(theirs)} (one capsule per link)"
    for g, h in zip(mine, theirs, strict=True):
        shape, made = g.geometry, h.geometry
        if type(shape) is not type(made) or g.parentJoint != h.parentJoint or not _same(g.placement.homogeneous, h.placement.homogeneous):
            return f"its collision geometry {g.name!r} is not a make-urdf capsule along its link"
        if not (_same(shape.radius, made.radius) and _same(shape.halfLength, made.halfLength)):
            return f"its capsule {g.name!r} is not as long as its link (or its radius differs from the other links')"
    return None


def made_arm(arm: Arm) -> MadeArm | str:
    """The make-urdf parameters of ``arm``, or why it cannot be remade with other lengths.

    The parameters are read from the model (the ``arm.model.njoints - 1`` link lengths, the largest
    capsule radius, masses, the inertia kind from link1's moment about its axis, limits); the arm
    counts as made by make-urdf when the URDF those parameters write loads into the same Pinocchio
    model, to :data:`REMAKE_TOLERANCE` (joint placements, inertias, limits, tip frame, capsules).
    """
    import tempfile

    from arm_plan.robot.arm import Arm

    model = arm.model
    count = model.njoints - 1
    radius = max(arm.link_radii)
    along = float(model.inertias[1].inertia[0, 0])
    try:
        made = MadeArm(
            lengths=tuple(float(v) for v in arm.link_lengths),
            radius=radius,
            masses=tuple(float(model.inertias[j].mass) for j in range(1, count + 1)),
            inertia="rod" if along == 0.0 or radius == 0.0 else "cylinder",
            joint_limits=tuple(float(v) for v in model.upperPositionLimit[:count]),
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
