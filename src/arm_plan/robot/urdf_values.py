"""The values of an arm ``arm-plan make-urdf`` writes, checked before any XML is made.

Lengths in metres (:data:`LENGTH_RANGE`, 2 to 8 of them), the capsule radius in metres, joint
limits in radians, joint speed limits in rad/s and torque limits in N m, link masses in kg (given
per link, or a density in kg/m^3 times the volume pi r^2 L of the link's cylinder) and the link
inertias about their centres of mass in kg m^2 (:func:`link_inertia`: a uniform rod or a solid
cylinder). Each refusal is a :class:`~arm_plan.errors.RobotError` naming the make-urdf option.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import numpy as np

from arm_plan.errors import RobotError

__all__ = [
    "DEFAULT_EFFORT_LIMIT",
    "DEFAULT_MASS",
    "DEFAULT_VELOCITY_LIMIT",
    "LENGTH_RANGE",
    "LINK_COUNTS",
    "ArmOptions",
    "check_lengths",
    "checked_values",
    "default_joint_limits",
    "link_inertia",
]

InertiaKind = Literal["rod", "cylinder"]

#: Numbers of links (revolute joints) the writer makes.
LINK_COUNTS = (2, 8)
#: Mass of each link when neither ``mass`` nor ``density`` is given, kg.
DEFAULT_MASS = 1.0
#: Default joint speed limit, rad/s, and torque limit, N m.
DEFAULT_VELOCITY_LIMIT = 10.0
DEFAULT_EFFORT_LIMIT = 100.0
#: Link lengths make-urdf accepts, metres: beyond them a tip position loses the shorter link to
#: rounding (1e154 + 1 - 1e154 == 0) or an inertia overflows.
LENGTH_RANGE = (1e-6, 1e6)


def default_joint_limits(count: int) -> tuple[float, ...]:
    """Joint k turns within ``[-limit_k, limit_k]`` radians: 2 pi for joint1 (a path may cross the
    -x axis), pi for the others (either sign)."""
    return (2 * math.pi,) + (math.pi,) * (count - 1)


def link_inertia(length: float, radius: float, mass: float, inertia: Literal["rod", "cylinder"] = "rod") -> np.ndarray:
    """The 3 x 3 inertia (kg m^2) about its centre of mass of a link along x: a uniform rod, or a
    solid cylinder of ``radius`` (see the module docstring)."""
    along = 0.0 if inertia == "rod" else mass * radius**2 / 2
    across = mass * length**2 / 12 + (0.0 if inertia == "rod" else mass * radius**2 / 4)
    return np.diag([along, across, across])


def _masses(
    lengths: Sequence[float], radius: float, mass: float | None, density: float | None, masses: Sequence[float] | None = None
) -> tuple[float, ...]:
    if sum(v is not None for v in (mass, density, masses)) > 1:
        raise RobotError("--mass and --density are exclusive: give one")
    if masses is not None:
        if len(masses) != len(lengths) or not all(math.isfinite(m) and m > 0 for m in masses):
            raise RobotError(f"link masses must be {len(lengths)} finite numbers of kg > 0, got {tuple(masses)!r}")
        return tuple(float(m) for m in masses)
    if density is not None:
        if not (math.isfinite(density) and density > 0):
            raise RobotError(f"--density must be a finite number of kg/m^3 > 0, got {density!r}")
        if radius <= 0:
            raise RobotError(f"--density needs --radius > 0 (the volume is pi r^2 L), got radius {radius!r}")
        return tuple(density * math.pi * radius**2 * length for length in lengths)
    value = DEFAULT_MASS if mass is None else mass
    if not (math.isfinite(value) and value > 0):
        raise RobotError(f"--mass must be a finite number of kg > 0, got {value!r}")
    return (value,) * len(lengths)


class ArmOptions(NamedTuple):
    """Every value of an arm but its lengths (see :func:`arm_plan.robot.urdf_writer.serial_urdf_xml`)."""

    radius: float
    joint_limits: Sequence[float] | None
    mass: float | None
    density: float | None
    inertia: InertiaKind
    velocity_limit: float
    effort_limit: float
    masses: Sequence[float] | None


def check_lengths(lengths: Sequence[float], labels: Sequence[str]) -> None:
    low, high = LENGTH_RANGE
    first, last = LINK_COUNTS
    if not first <= len(lengths) <= last:
        plural = "" if len(lengths) == 1 else "s"
        raise RobotError(f"--lengths gives {len(lengths)} link length{plural}: an arm has {first} to {last} links")
    for label, value in zip(labels, lengths, strict=True):
        if not (math.isfinite(value) and low <= value <= high):
            raise RobotError(f"{label} must be a finite length in [{low:g}, {high:g}] metres, got {value!r}")


def checked_values(lengths: Sequence[float], labels: Sequence[str], options: ArmOptions) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Check every value of :func:`arm_plan.robot.urdf_writer.serial_urdf_xml`; returns the joint limits (rad) and link masses (kg).

    ``labels`` names each length in messages (``--l1`` or ``--lengths value 1 (link1)``).

    Raises:
        RobotError: naming the option and the range it must be in.
    """
    check_lengths(lengths, labels)
    high = LENGTH_RANGE[1]
    radius = options.radius
    if not (math.isfinite(radius) and 0 <= radius <= high):
        raise RobotError(f"--radius must be finite and in [0, {high:g}] metres, got {radius!r}")
    limits = default_joint_limits(len(lengths)) if options.joint_limits is None else tuple(options.joint_limits)
    if len(limits) != len(lengths) or not all(math.isfinite(v) and v > 0 for v in limits):
        raise RobotError(f"joint limits must be {len(lengths)} finite numbers of radians > 0, got {limits!r}")
    for label, value, unit in (("velocity-limit", options.velocity_limit, "rad/s"), ("effort-limit", options.effort_limit, "N m")):
        if not (math.isfinite(value) and value > 0):
            raise RobotError(f"--{label} must be a finite number of {unit} > 0, got {value!r}")
    if options.inertia not in ("rod", "cylinder"):
        raise RobotError(f"--inertia must be 'rod' or 'cylinder', got {options.inertia!r}")
    masses = _masses(lengths, radius, options.mass, options.density, options.masses)
    option = "--mass" if options.density is None else "--density"
    for k, length in enumerate(lengths):
        if not math.isfinite(masses[k]):
            raise RobotError(f"{option} gives link{k + 1} a mass of {masses[k]:g} kg, which is not finite: give a smaller {option}")
        moments = link_inertia(length, radius, masses[k], options.inertia)
        if not np.all(np.isfinite(moments)):
            given = labels[k].split(" ")[0]
            raise RobotError(f"{option} and {given} give link{k + 1} an infinite inertia: give smaller values")
    return tuple(float(v) for v in limits), masses
