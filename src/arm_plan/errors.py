"""Exceptions raised by arm_plan.

Every error a user can cause derives from :class:`ArmPlanError`. Errors caused by a bad value also
derive from :class:`ValueError`, so ``except ValueError`` keeps working for callers who do not know
this package. The command line turns any :class:`ArmPlanError` into one line ``error: ...`` on
stderr and the error's :attr:`ArmPlanError.exit_code`: 2 for bad input (a scenario, URDF, option or
output path to fix), 3 for a valid problem that has no feasible plan (:class:`InfeasibleError`:
the message names what blocks). Anything else is a bug (exit code 1).
"""

from __future__ import annotations

__all__ = [
    "ArmPlanError",
    "InfeasibleError",
    "PlanningError",
    "RobotError",
    "ScenarioError",
    "TrajectoryError",
    "UnreachableError",
]


class ArmPlanError(Exception):
    """Base class of every error arm_plan raises on purpose.

    Attributes:
        exit_code: the command line's exit code for this error: 2, bad input.
    """

    exit_code: int = 2


class InfeasibleError(ArmPlanError):
    """A valid problem without a feasible plan; the message says what blocks (exit code 3)."""

    exit_code = 3


class TrajectoryError(ArmPlanError, ValueError):
    """Bad input to the polynomial trajectory generator (shapes, orders, durations)."""


class ScenarioError(ArmPlanError, ValueError):
    """A scenario file that is missing, malformed or inconsistent. The message names the field."""


class RobotError(ArmPlanError, ValueError):
    """A URDF that is missing, malformed or not a planar two-revolute-joint arm."""


class UnreachableError(InfeasibleError, ValueError):
    """A point the arm cannot reach, or reaches only through a singularity or past a joint limit.

    Attributes:
        time: Trajectory time in seconds at which the problem occurs, or None for a lone point.
        point: The offending tip position ``(x, y)`` in metres.
    """

    def __init__(self, message: str, time: float | None = None, point: tuple[float, float] | None = None) -> None:
        super().__init__(message)
        self.time = time
        self.point = point


class PlanningError(InfeasibleError):
    """No plan for the scenario: ``no plan can exist: ...`` when a check proves it (a waypoint in an
    obstacle, no clear elbow, no gap), else ``no plan found with --shift X: ...`` naming what blocked
    the best attempt."""
