"""Placement strategies, one per ``PlanOptions.shift``, chosen once per plan (:data:`STRATEGIES`).

A strategy says how routing inflates the obstacles (``slack``, metres beyond the margin) and how
wide an arc one via point stands for (``wrap``, radians); where placement starts with the arm
holding an elbow (:meth:`start`); how the via points are placed (:meth:`place`); and which retry
tactics run when a placement fails (:meth:`tactics`, :mod:`.refinements`).

- :class:`Optimal` (``"optimal"``): via points on the tangents of the discs inflated by the margin
  plus :data:`~.options.PLACEMENT_SLACK`, wide wraps cut into arcs of :data:`~.options.OPTIMAL_WRAP`;
  a via point where the arm is not clear is pushed out first; placed by :func:`.placement.place_optimal`.
  In smooth mode the first placement is a probe, then re-cornering, the full outward search and
  pinning; with an arm, link detours last.
- :class:`CommonShift` (``"bisect"`` and ``"seed"``, the report's rules): one via point per obstacle
  unless the wrap is wider than :data:`~.options.LEGACY_WRAP`; a via point where the arm is not clear
  rejects the route; one common outward shift (:func:`.common_shift.stepped`); a segment tangent to
  an obstacle gets a via point (:class:`~.refinements.TangentPin`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.planner.checks import clear_elbows
from arm_plan.planner.common_shift import stepped
from arm_plan.planner.context import Context
from arm_plan.planner.judges import Judges
from arm_plan.planner.link_detours import LinkDetour
from arm_plan.planner.messages import fmt
from arm_plan.planner.options import LEGACY_WRAP, OPTIMAL_WRAP, PLACEMENT_SLACK, PlanOptions, Shift
from arm_plan.planner.outcome import Placement, Rejection
from arm_plan.planner.placement import place_optimal
from arm_plan.planner.refinements import FullPlacement, Pin, Recorner, Tactics, TangentPin
from arm_plan.planner.routing import Route
from arm_plan.planner.trial import Trial
from arm_plan.scenario import Scenario
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["STRATEGIES", "CommonShift", "Optimal", "Strategy", "make_context"]


class Strategy:
    """What a placement strategy decides (module docstring); a :class:`~.context.Placer`."""

    #: metres added to every inflated obstacle (beyond the margin) for routing.
    slack: float = 0.0
    #: largest arc one via point stands for, radians.
    wrap: float = LEGACY_WRAP

    def context(self, scenario: Scenario, arm: Arm | None, options: PlanOptions) -> Context:
        """The context of one plan placed by this strategy."""
        return Context.create(scenario, arm, options, self, self.slack, self.wrap)

    def start(self, context: Context, route: Route, elbow: ElbowSign) -> list[float] | Rejection:
        """Per via point, the outward shift (metres) placement starts from; or why not."""
        raise NotImplementedError

    def place(
        self, context: Context, route: Route, elbow: ElbowSign | None, judges: Judges, start: Sequence[float] | None, probe: bool
    ) -> Placement | Rejection:
        """The via points placed, or why no placement is clear."""
        raise NotImplementedError

    def tactics(self, context: Context) -> Tactics:
        """The retry tactics of one plan."""
        return Tactics()


def _not_clear(elbow: ElbowSign, position: tuple[float, float], why: Rejection) -> str:
    return f"elbow {elbow:+d} is not clear at the via point {fmt(position)} ({why.reason})"


class Optimal(Strategy):
    """``"optimal"``: tangents with a slack, via points pushed out where the arm is not clear, the in-plane descent."""

    slack = PLACEMENT_SLACK
    wrap = OPTIMAL_WRAP

    def start(self, context: Context, route: Route, elbow: ElbowSign) -> list[float] | Rejection:
        """Per via point, the smallest outward shift (0, then R/50 doubling up to ``max_shift``
        radii) at which the arm is clear with the tip there; or why a via point cannot be freed."""
        shifts = []
        for v in route.vias:
            obstacle = context.scenario.obstacles[v.obstacle]
            why = clear_elbows(context.engine, v.position, context.margin)[elbow]
            if why is None:
                shifts.append(0.0)
                continue
            shift, freed = obstacle.scale / 50, False
            ray = np.asarray(v.tangent) - np.asarray(obstacle.center)
            ray /= float(np.hypot(*ray))
            while shift <= context.options.max_shift * obstacle.scale:
                if clear_elbows(context.engine, tuple(np.asarray(v.tangent) + shift * ray), context.margin)[elbow] is None:
                    freed = True
                    break
                shift *= 2
            if not freed:
                return Rejection(f"{_not_clear(elbow, v.position, why)}, nor shifted out by up to {context.options.max_shift:g} radii")
            shifts.append(shift)
        return shifts

    def place(
        self, context: Context, route: Route, elbow: ElbowSign | None, judges: Judges, start: Sequence[float] | None, probe: bool
    ) -> Placement | Rejection:
        """:func:`.placement.place_optimal`."""
        return place_optimal(context, route, elbow, judges, start, probe)

    def tactics(self, context: Context) -> Tactics:
        """Smooth mode: a probe, re-cornering, the full search, pinning; with an arm, link detours last."""
        smooth = context.mode == "smooth"
        refinements = (Recorner(), FullPlacement(), Pin()) if smooth else ()
        return Tactics(smooth, refinements, (LinkDetour(),) if context.arm is not None else ())


class CommonShift(Strategy):
    """``"bisect"`` (``bisect`` True) or ``"seed"``: one common outward shift for every via point."""

    def __init__(self, bisect: bool) -> None:
        self.bisect = bisect

    def start(self, context: Context, route: Route, elbow: ElbowSign) -> list[float] | Rejection:
        """Zero shifts, or why the arm is not clear at a via point (the route is not placed)."""
        for v in route.vias:
            why = clear_elbows(context.engine, v.position, context.margin)[elbow]
            if why is not None:
                return Rejection(_not_clear(elbow, v.position, why))
        return [0.0] * len(route.vias)

    def place(
        self, context: Context, route: Route, elbow: ElbowSign | None, judges: Judges, start: Sequence[float] | None, probe: bool
    ) -> Placement | Rejection:
        """The route as routed if clear, else :func:`.common_shift.stepped` (``start`` is zero)."""
        trial = Trial(context, route, judges.search)
        n = len(route.vias)
        first = trial([0.0] * n)
        if first is not None and first[1].clear:
            return Placement(first[0], first[1], 0.0, 0)
        if not n:
            return trial.blocked("no obstacle blocks the tip's straight path, yet it is not clear; no via point to move")
        if probe:
            return trial.blocked("blocked where routing put the via points")
        radii = [context.scenario.obstacles[v.obstacle].scale for v in route.vias]  # circles: polygons refuse seed/bisect
        screen = judges.screen or judges.search
        return stepped(trial, radii, screen, context.margin, context.options.max_shift, self.bisect, first)

    def tactics(self, context: Context) -> Tactics:
        """A via point around an obstacle a straight segment is tangent to."""
        return Tactics(refinements=(TangentPin(),))


#: The strategy of every ``PlanOptions.shift``.
STRATEGIES: dict[Shift, Strategy] = {"optimal": Optimal(), "bisect": CommonShift(bisect=True), "seed": CommonShift(bisect=False)}


def make_context(scenario: Scenario, arm: Arm | None, options: PlanOptions) -> Context:
    """The context of one plan with ``options`` (its strategy from ``options.shift``)."""
    return STRATEGIES[options.shift].context(scenario, arm, options)
