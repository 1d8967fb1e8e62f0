"""What one placement attempt gives: a :class:`Placement` (clear) or a :class:`Rejection` (why not),
and the :class:`Attempt` that pairs it with the route and elbow tried.

One shape per concept: every failure of the planner's search, whether a via point where the
elbow is not clear, an unreachable sample or a trajectory blocked by a body, is a
:class:`Rejection` (a one-line reason and the smallest clearance of the best try, or None when no
clearance was measured).
"""

from __future__ import annotations

from dataclasses import dataclass

from arm_plan.clearance.engine import Worst
from arm_plan.planner.routing import Route
from arm_plan.planner.timing import Candidate
from arm_plan.planner.verdict import Verdict
from arm_plan.types import ElbowSign

__all__ = ["Attempt", "Placement", "Rejection"]


@dataclass(frozen=True)
class Placement:
    """A clear placement: the candidate, its verdict, the largest shift (metres) and the steps tried."""

    candidate: Candidate
    verdict: Verdict
    shift: float
    iterations: int


@dataclass(frozen=True)
class Rejection:
    """No clear placement (or none tried): why, in one line, and the smallest clearance of the best
    try (None when none was measured, e.g. the arm cannot reach a sample, or the elbow is not clear
    at a via point)."""

    reason: str
    worst: Worst | None = None


@dataclass(frozen=True)
class Attempt:
    """A route and elbow sign (None for a point end-effector), and what placing it gave."""

    route: Route
    elbow: ElbowSign | None
    outcome: Placement | Rejection

    @property
    def rejection(self) -> Rejection | None:
        """The rejection, or None when the placement is clear."""
        return self.outcome if isinstance(self.outcome, Rejection) else None
