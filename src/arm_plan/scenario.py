"""The scenario model: waypoints, durations, obstacles, order, mode, margin, robot, gravity, limits.

Validated frozen dataclasses (design.md section 4.1). Positions are metres, velocities metres per
second, durations seconds. They are built by :mod:`arm_plan.io.scenario_file` from TOML, or directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from arm_plan.errors import ScenarioError
from arm_plan.geometry.obstacles import Obstacle, Polygon, Rectangle, Shape
from arm_plan.robot.urdf_files import MAX_REVOLUTE
from arm_plan.trajectory.polynomial import MAX_ORDER
from arm_plan.types import Vec2

__all__ = [
    "DEFAULT_GRAVITY",
    "DERIVATIVE_NAMES",
    "LIMIT_KEYS",
    "LIMIT_UNITS",
    "MAX_ORDER",
    "MODES",
    "TIP_LIMIT_KEYS",
    "TIP_LIMIT_UNITS",
    "Limits",
    "Mode",
    "Obstacle",
    "Polygon",
    "Rectangle",
    "Scenario",
    "Shape",
    "Vec2",
    "Waypoint",
]

Mode = Literal["straight", "smooth"]
MODES: tuple[str, ...] = ("straight", "smooth")

#: Names of the derivatives a waypoint may prescribe, by order (1 = velocity). Order ``k`` is used
#: when the polynomial order P satisfies ``(P+1)/2 > k``.
DERIVATIVE_NAMES: tuple[str, ...] = ("velocity", "acceleration", "jerk", "snap")

LIMIT_KEYS = ("velocity", "acceleration", "effort")
LIMIT_UNITS = {"velocity": "rad/s", "acceleration": "rad/s^2", "effort": "N m"}
#: Limits on the tip (one number each, any end-effector; design.md 9).
TIP_LIMIT_KEYS = ("tip_speed", "tip_acceleration")
TIP_LIMIT_UNITS = {"tip_speed": "m/s", "tip_acceleration": "m/s^2"}
#: World gravity in m/s^2 when the scenario gives none: z down, so a horizontal arm feels no gravity torque.
DEFAULT_GRAVITY: tuple[float, float, float] = (0.0, 0.0, -9.81)


@dataclass(frozen=True)
class Waypoint:
    """A knot the trajectory passes through.

    Attributes:
        position: ``(x, y)`` in metres.
        derivatives: prescribed derivatives by order starting at velocity (m/s, m/s², ...); ``None``
            for one that is not given. A ``None`` velocity on an interior waypoint is adjustable:
            the velocity mode sets it. Missing higher derivatives are zero.
        orientation: the direction of the arm's last link in the world plane at this waypoint,
            radians (counterclockwise from +x), or None when it is free. Only for arms of 3 or
            more joints (design.md 7): :func:`arm_plan.planner.orientation.require_orientable`
            refuses it for a point end-effector or a two-joint arm.
    """

    position: Vec2
    derivatives: tuple[Vec2 | None, ...] = ()
    orientation: float | None = None

    @property
    def velocity(self) -> Vec2 | None:
        """The prescribed velocity in m/s, or None when it is adjustable."""
        return self.derivatives[0] if self.derivatives else None


@dataclass(frozen=True)
class Limits:
    """Limits from the scenario's ``[limits]`` table (design.md 6.1 and 9); None where not given.

    The joint limits complete or override the URDF's ``<limit velocity effort>`` values;
    acceleration limits exist only here. The tip limits apply to any end-effector (a point too)
    and to every retime.

    One number per joint, in chain order: 2 to 8 of them here; that the count is the arm's is
    checked against the arm (:func:`arm_plan.dynamics.peaks.resolve_limits`).

    Attributes:
        velocity: ``(joint1, ..., jointN)`` largest joint speeds in rad/s, each finite and > 0.
        acceleration: largest joint accelerations in rad/s^2.
        effort: largest joint torques in N m.
        tip_speed: largest speed |ẋ| of the tip in m/s, finite and > 0.
        tip_acceleration: largest magnitude |ẍ| of the tip's acceleration in m/s^2, finite and > 0.
    """

    velocity: tuple[float, ...] | None = None
    acceleration: tuple[float, ...] | None = None
    effort: tuple[float, ...] | None = None
    tip_speed: float | None = None
    tip_acceleration: float | None = None

    def __post_init__(self) -> None:
        for key in LIMIT_KEYS:
            value = getattr(self, key)
            if value is None:
                continue
            if not 2 <= len(value) <= MAX_REVOLUTE:
                raise ScenarioError(
                    f"limits.{key} must give 2 to {MAX_REVOLUTE} numbers (one per joint), got {len(value)}: {list(value)!r}"
                )
            for j, v in enumerate(value):
                if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                    raise ScenarioError(f"limits.{key}[{j}] must be a finite number > 0 {LIMIT_UNITS[key]}, got {v!r}")
        for key in TIP_LIMIT_KEYS:
            v = getattr(self, key)
            if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0):
                raise ScenarioError(f"limits.{key} must be a finite number > 0 {TIP_LIMIT_UNITS[key]}, got {v!r}")

    @property
    def has_tip(self) -> bool:
        """True when a tip limit is given."""
        return self.tip_speed is not None or self.tip_acceleration is not None


@dataclass(frozen=True)
class Scenario:
    """A validated scenario. Build one with :func:`load_scenario` or directly.

    Attributes:
        waypoints: at least two knots, in time order.
        durations: seconds per segment, one fewer than the waypoints, each finite and > 0.
        obstacles: zero or more circles (:class:`Obstacle`), convex polygons (:class:`Polygon`)
            and rectangles (:class:`Rectangle`), mixed freely.
        order: odd polynomial order P, 1 <= P <= :data:`~arm_plan.trajectory.polynomial.MAX_ORDER` (9).
        mode: how adjustable velocities are set, ``"straight"`` or ``"smooth"``.
        margin: clearance in metres a plan must exceed (>= 0).
        robot: a bundled URDF name or a resolved path, or None for a point end-effector.
        name: a short title.
        description: one line for ``arm-plan scenarios``.
        source: the file it was read from, if any.
        gravity: ``(gx, gy, gz)`` world gravity in m/s^2; the default z down means a horizontal
            arm (no gravity torque), ``(0, -9.81, 0)`` an arm moving in a vertical plane.
        limits: joint limits completing or overriding the URDF's, or None.
    """

    waypoints: tuple[Waypoint, ...]
    durations: tuple[float, ...]
    obstacles: tuple[Shape, ...] = ()
    order: int = 3
    mode: Mode = "straight"
    margin: float = 0.0
    robot: str | None = None
    name: str = ""
    description: str = ""
    source: str | None = None
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    limits: Limits | None = None

    def __post_init__(self) -> None:
        if len(self.gravity) != 3 or not all(
            isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) for g in self.gravity
        ):
            raise ScenarioError(f"gravity must be 3 finite numbers [gx, gy, gz] in m/s^2, got {list(self.gravity)!r}")
        if self.limits is not None and not isinstance(self.limits, Limits):
            raise ScenarioError(f"limits must be a Limits table, got {self.limits!r}")
        if not isinstance(self.order, int) or isinstance(self.order, bool) or self.order < 1 or self.order % 2 == 0:
            raise ScenarioError(f"order must be an odd integer >= 1 (at most {MAX_ORDER}), got {self.order!r}")
        if self.order > MAX_ORDER:
            raise ScenarioError(
                f"order = {self.order} is above the limit {MAX_ORDER}: higher orders are not accurate (any odd order 1 .. {MAX_ORDER})"
            )
        if self.mode not in MODES:
            raise ScenarioError(f"mode must be one of {', '.join(MODES)}; got {self.mode!r}")
        if not (math.isfinite(self.margin) and self.margin >= 0):
            raise ScenarioError(f"margin must be finite and >= 0, got {self.margin!r}")
        if len(self.waypoints) < 2:
            raise ScenarioError(f"waypoints: need at least 2, got {len(self.waypoints)}")
        if len(self.durations) != len(self.waypoints) - 1:
            raise ScenarioError(
                f"durations: {len(self.waypoints)} waypoints make {len(self.waypoints) - 1} segments, "
                f"but {len(self.durations)} durations are given"
            )
        for k, duration in enumerate(self.durations):
            if not (math.isfinite(duration) and duration > 0):
                raise ScenarioError(f"durations[{k}] = {duration!r}: every duration must be finite and > 0 seconds")
        for k, waypoint in enumerate(self.waypoints):
            for value in (waypoint.position, *[d for d in waypoint.derivatives if d is not None]):
                if not all(math.isfinite(c) for c in value):
                    raise ScenarioError(f"waypoints[{k}] has a NaN or infinite value: {value!r}")
            if waypoint.orientation is not None and not (
                isinstance(waypoint.orientation, (int, float))
                and not isinstance(waypoint.orientation, bool)
                and math.isfinite(waypoint.orientation)
            ):
                raise ScenarioError(f"waypoints[{k}].orientation must be a finite number of radians, got {waypoint.orientation!r}")
            if len(waypoint.derivatives) > self.matched_derivatives - 1:
                name = DERIVATIVE_NAMES[self.matched_derivatives - 1]
                raise ScenarioError(f"waypoints[{k}].{name} is only used when order >= {2 * self.matched_derivatives + 1}")

    @property
    def matched_derivatives(self) -> int:
        """Derivatives matched at each knot, position included: ``(P + 1) / 2``."""
        return (self.order + 1) // 2

    @property
    def oriented(self) -> tuple[int, ...]:
        """Indices of the waypoints that give an ``orientation``."""
        return tuple(k for k, w in enumerate(self.waypoints) if w.orientation is not None)

    @property
    def positions(self) -> tuple[Vec2, ...]:
        """Waypoint positions in metres."""
        return tuple(w.position for w in self.waypoints)
