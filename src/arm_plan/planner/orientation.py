"""Waypoint orientations (design.md 7): which arms take them, and whether the arm can reach them.

A waypoint's ``orientation`` (radians, counterclockwise from +x) is the absolute direction
:math:`a_N` of the arm's last link in the world plane (:mod:`arm_plan.robot.planar`). It only
means something for an arm of 3 or more joints: :func:`require_orientable` refuses it for a point
end-effector or a two-joint arm (a :class:`~arm_plan.errors.ScenarioError`, exit 2). Called by
:meth:`arm_plan.planner.context.Context.create` (so by :func:`arm_plan.planner.plan`,
:func:`arm_plan.planner.make_context` and the sweeps) and by the CLI commands that take a
scenario without planning it (``traj``, ``clearance``).

:func:`check_orientations` says whether every oriented waypoint is reachable. With the tip at p
and the last link along :math:`a_N`, joint N's axis is :math:`c = p - L_N u(a_N)`, to be reached
by links 1..N-1 from joint 1's axis b:

* N = 3: c is the wrist, reached by links 1 and 2 as a two-link arm. It is refused outside the
  annulus :math:`|L_1 - L_2| + \\epsilon < |c - b| < L_1 + L_2 - \\epsilon` (:math:`\\epsilon` =
  :data:`arm_plan.robot.ik.SINGULAR_TOLERANCE`, the inverse kinematics' own), and when neither
  elbow sign puts the joints within the URDF's limits (the inverse kinematics decides: the
  configuration is unique per elbow).
* N >= 4: links 3..N-1 are free, and a planar chain of lengths :math:`L_1..L_{N-1}` reaches exactly
  the annulus :math:`\\max(0, 2 L_{max} - \\sum L) \\le |c - b| \\le \\sum L`; c outside it (by more
  than :math:`\\epsilon`) is refused. Joint limits are left to the planner (they depend on the
  free directions it chooses).

The planner uses an orientation as the direction :func:`direction` gives (in
:math:`[-\\pi, \\pi]`); the scenario and the plan file keep it as given.

A valid problem the arm cannot do is exit 3: the planner raises the reason as
:class:`~arm_plan.errors.InfeasibleError`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.errors import ScenarioError, UnreachableError
from arm_plan.robot.ik import SINGULAR_TOLERANCE
from arm_plan.scenario import Scenario

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["check_orientations", "direction", "require_orientable", "same_direction"]


def direction(orientation: float) -> float:
    """``orientation`` (radians) as the same direction in :math:`[-\\pi, \\pi]`: unchanged there,
    else :math:`\\operatorname{atan2}(\\sin o, \\cos o)`, exact to an ulp at any size (the C
    library reduces sine and cosine exactly). An orientation of 1e17 rad used as given put the
    last link 1.24 rad off, the free directions' floats having no digits left below the turns."""
    o = float(orientation)
    return o if -math.pi <= o <= math.pi else math.atan2(math.sin(o), math.cos(o))


def same_direction(a: float | None, b: float | None) -> bool:
    """Whether two orientations (radians; None: free) are the same constraint: both free, or the
    same direction to the rounding of :func:`direction` (a few ulps of pi: pi/2 and pi/2 + 2 pi are
    one direction, though the floats differ)."""
    if a is None or b is None:
        return a is b
    return abs(math.remainder(direction(a) - direction(b), 2.0 * math.pi)) <= 8.0 * math.ulp(math.pi)


def _arm_name(arm: Arm) -> str:
    return arm.urdf_path.name


def require_orientable(scenario: Scenario, arm: Arm | None) -> None:
    """Refuse a waypoint ``orientation`` for a point end-effector or an arm of 2 joints.

    Raises:
        ScenarioError: one line naming the first oriented waypoint, the arm and its joint count.
    """
    oriented = scenario.oriented
    if not oriented:
        return
    k = oriented[0]
    given = f"waypoints[{k}].orientation = {scenario.waypoints[k].orientation!r} rad"
    if arm is None:
        raise ScenarioError(
            f"{given}: an orientation is the direction of an arm's last link, and a point end-effector (robot none) has no "
            "links: it is only for arms of 3 or more joints"
        )
    if arm.dof < 3:
        raise ScenarioError(
            f"{given}: robot {_arm_name(arm)} has {arm.dof} joints, whose tip position fixes every joint: an orientation is "
            "only for arms of 3 or more joints"
        )


def _reach(lengths: tuple[float, ...]) -> tuple[float, float]:
    """The smallest and largest distance (metres) a planar chain of ``lengths`` reaches from its base."""
    total = math.fsum(lengths)
    return max(0.0, 2.0 * max(lengths) - total), total


def _waypoint_reason(arm: Arm, scenario: Scenario, k: int) -> str | None:
    """Why waypoint ``k`` (with an orientation) is out of the arm's reach, or None."""
    waypoint = scenario.waypoints[k]
    assert waypoint.orientation is not None
    lengths = arm.link_lengths
    angle = direction(waypoint.orientation)
    p = np.array(waypoint.position, dtype=float)
    c = p - lengths[-1] * np.array([math.cos(angle), math.sin(angle)])
    distance = float(np.hypot(*(c - arm.base)))
    inner, outer = _reach(lengths[:2]) if arm.dof == 3 else _reach(lengths[:-1])
    links = "links 1-2" if arm.dof == 3 else f"links 1-{arm.dof - 1}"
    where = (
        f"waypoints[{k}] at ({p[0]:g}, {p[1]:g}) m with orientation {angle!r} rad puts joint {arm.dof}'s axis at ({c[0]:.6g}, {c[1]:.6g}) m"
    )
    if distance >= outer - SINGULAR_TOLERANCE:
        return f"{where}, {distance:.9g} m from joint 1's axis: beyond the reach {outer:.9g} m of {links} of {_arm_name(arm)}"
    if distance <= inner + SINGULAR_TOLERANCE:
        return f"{where}, {distance:.9g} m from joint 1's axis: inside the reach {inner:.9g} m of {links} of {_arm_name(arm)}"
    if arm.dof != 3:
        return None
    reasons = []
    for elbow in (1, -1):
        try:
            arm.inverse_kinematics(p[np.newaxis], elbow, free=np.array([[angle]]))
            return None
        except UnreachableError as exc:
            reasons.append(f"elbow {elbow:+d}: {exc}")
    return f"{where}: no elbow keeps {_arm_name(arm)} within its joint limits there ({'; '.join(reasons)})"


def check_orientations(arm: Arm | None, scenario: Scenario) -> str | None:
    """Why the arm cannot take some waypoint's orientation (the first such waypoint), or None.

    None also when no waypoint gives one, or for a point or a two-joint arm (refused before, by
    :func:`require_orientable`). See the module docstring for what is checked.
    """
    if arm is None or arm.dof < 3:
        return None
    for k in scenario.oriented:
        reason = _waypoint_reason(arm, scenario, k)
        if reason is not None:
            return reason
    return None
