"""The planner's context: what every step of one plan needs, built once (:class:`Context`).

A :class:`Context` carries the scenario and the arm, the options in force (mode and margin
resolved against the scenario's), the clearance engine, the judge chosen once from
``PlanOptions.check`` (:mod:`.judges`), the placement strategy chosen once from
``PlanOptions.shift`` (a :class:`Placer`, :mod:`.strategies`), the obstacles' inflation and the
widest arc per via point that strategy routes with, and the counters. It owns the plan's only
state: the trajectories built so far (:class:`Counter`), the engine's query count, and the
screener's last answer (:class:`~.screen.Screener`). Nothing is kept between plans.

:meth:`Context.attempt` places one route with one elbow: the strategy's start (where the via
points begin, or why the elbow cannot be held there), its placement judged by the judge, and the
judge's verification of what it found.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.errors import ScenarioError, UnreachableError
from arm_plan.planner.judges import Judge, Judges, make_judge
from arm_plan.planner.options import PlanOptions
from arm_plan.planner.orientation import require_orientable
from arm_plan.planner.outcome import Attempt, Placement, Rejection
from arm_plan.planner.routing import Route
from arm_plan.planner.screen import Screener
from arm_plan.scenario import Mode, Obstacle, Scenario
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["Context", "Counter", "Placer"]


@dataclass
class Counter:
    """Trajectories built and checked so far in one plan (all candidates)."""

    evaluations: int = 0


class Placer(Protocol):
    """A placement strategy (``PlanOptions.shift``): where a route's via points start and go."""

    def start(self, context: Context, route: Route, elbow: ElbowSign) -> list[float] | Rejection:
        """Per via point, the outward shift (metres) placement starts from with the arm holding
        ``elbow``, or why the route cannot be placed with that elbow."""
        ...

    def place(
        self, context: Context, route: Route, elbow: ElbowSign | None, judges: Judges, start: Sequence[float] | None, probe: bool
    ) -> Placement | Rejection:
        """The via points placed so the trajectory is clear by ``judges.search``, or why not;
        ``probe``: give up at once when the starting placement is blocked."""
        ...


def _inflation(scenario: Scenario, margin: float, slack: float) -> tuple[float, ...]:
    """Per obstacle, the margin plus ``slack`` metres (less where a waypoint is closer than that)."""
    out = []
    for o in scenario.obstacles:
        gaps = [float(o.signed_distance(w.position)) - margin for w in scenario.waypoints]
        out.append(margin + min(slack, min(gaps) / 2))
    return tuple(out)


@dataclass(frozen=True)
class Context:
    """What every step of one plan needs.

    Attributes:
        scenario: the scenario planned.
        arm: the arm, or None for a point end-effector.
        options: the options in force.
        mode: the velocity mode (the options', else the scenario's).
        margin: the clearance to exceed, metres (the options', else the scenario's).
        engine: distances of the arm's bodies (or the tip) to the obstacles; counts its queries.
        judge: how "clear" is decided (``options.check``).
        placer: the placement strategy (``options.shift``).
        inflation: per obstacle, metres added to its radius for routing (the margin plus the
            strategy's slack).
        wrap: the largest arc one via point stands for, radians.
        counter: trajectories built so far.
        screener: the plan's screen, keeping its last answer.
    """

    scenario: Scenario
    arm: Arm | None
    options: PlanOptions
    mode: Mode
    margin: float
    engine: ClearanceEngine
    judge: Judge
    placer: Placer
    inflation: tuple[float, ...]
    wrap: float
    counter: Counter
    screener: Screener

    @classmethod
    def create(cls, scenario: Scenario, arm: Arm | None, options: PlanOptions, placer: Placer, slack: float, wrap: float) -> Context:
        """The context of one plan; ``slack`` (metres) and ``wrap`` (radians) are the strategy's.

        Raises:
            ScenarioError: ``objective="joint-motion"`` without an arm; ``shift`` ``"seed"`` or
                ``"bisect"`` with a polygon obstacle (they move via points along rays from a
                circle's centre in steps of its radius: defined for circles only); a waypoint
                ``orientation`` for a point or a two-joint arm
                (:func:`~arm_plan.planner.orientation.require_orientable`).
        """
        require_orientable(scenario, arm)
        if options.objective == "joint-motion" and arm is None:
            raise ScenarioError("objective 'joint-motion' needs an arm: a point end-effector has no joints (use objective 'path')")
        polygon = next((k for k, o in enumerate(scenario.obstacles) if not isinstance(o, Obstacle)), None)
        if options.shift != "optimal" and polygon is not None:
            raise ScenarioError(
                f"shift {options.shift!r} is defined for circles only (it moves via points along rays from a centre, in steps "
                f"of the radius), and obstacle {polygon} is a {scenario.obstacles[polygon].kind}: use shift 'optimal'"
            )
        mode: Mode = options.mode or scenario.mode
        margin = scenario.margin if options.margin is None else options.margin
        engine = ClearanceEngine(scenario.obstacles, arm)
        screener = Screener(engine)
        judge = make_judge(options.check, engine, margin, options.dt, screener)
        inflation = _inflation(scenario, margin, slack)
        return cls(scenario, arm, options, mode, margin, engine, judge, placer, inflation, wrap, Counter(), screener)

    def start(self, route: Route, elbow: ElbowSign | None) -> list[float] | Rejection | None:
        """Where placement of ``route`` starts (None: from where routing put the via points, a point
        end-effector), or why the elbow cannot be held there."""
        return None if elbow is None else self.placer.start(self, route, elbow)

    def place(self, route: Route, elbow: ElbowSign | None, start: Sequence[float] | None, probe: bool = False) -> Attempt:
        """Placement judged by the judge; a placement found is verified by the judge's finer
        check if it has one (the sampled check searches coarsely, verifies at ``dt`` and searches
        again at ``dt`` only if that fails)."""
        judges = self.judge.judges(elbow)
        outcome = self.placer.place(self, route, elbow, judges, start, probe)
        if judges.verify is None or isinstance(outcome, Rejection):
            return Attempt(route, elbow, outcome)
        self.counter.evaluations += 1
        try:
            if judges.verify(outcome.candidate.trajectory).clear:
                return Attempt(route, elbow, outcome)
        except UnreachableError as exc:
            return Attempt(route, elbow, Rejection(str(exc), None))
        fine = Judges(judges.verify, judges.screen, None)
        return Attempt(route, elbow, self.placer.place(self, route, elbow, fine, start, probe))

    def attempt(self, route: Route, elbow: ElbowSign | None, probe: bool = False) -> Attempt:
        """:meth:`start`, then :meth:`place` unless the start is refused."""
        start = self.start(route, elbow)
        if isinstance(start, Rejection):
            return Attempt(route, elbow, start)
        return self.place(route, elbow, start, probe)
