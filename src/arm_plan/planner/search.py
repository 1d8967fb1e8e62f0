"""The search: :func:`plan` tries routes (shortest first) with every allowed elbow and keeps the
shortest clear trajectory. It reads as checks -> routes -> place -> refine -> choose.

1. **Checks** (:mod:`.checks`): waypoints clear of the obstacles inflated by the margin; with an
   arm, every waypoint reachable, no obstacle covering the base, and the elbow signs clear at
   every waypoint (one held throughout). A failure here is a proof: "no plan can exist".
2. **Routes** (:mod:`.routing`): the shortest routes of distinct homotopy around the obstacles
   inflated by the margin (plus the strategy's slack), combined over segments by total length.
   No route at all (the obstacles leave no gap) is a proof too.
3. **Place** each route with each elbow: the strategy chosen once from ``PlanOptions.shift``
   (:mod:`.strategies`) starts the via points (with an arm, pushed out where the elbow is not
   clear, ``"optimal"``, or the route rejected, ``"seed"``, ``"bisect"``) and places them, judged
   by the judge chosen once from ``PlanOptions.check`` (:mod:`.judges`).
4. **Refine** a failed placement with the strategy's retry tactics (:mod:`.refinements`): each
   maps the failed attempt to a new route, which is placed in turn. The last resort (link
   detours, :mod:`.link_detours`) runs once every route and elbow has been tried, for each
   attempt a body other than the tip blocked, and no detour longer than the best plan found.
5. **Joint space** (:mod:`.joint_space`, an arm and ``"optimal"`` only: ``"seed"`` and
   ``"bisect"`` reproduce the report's rules): when no route and elbow gave a plan, the
   configuration-space search finds one, or proves that none exists, or says it found none.
6. **Choose.** The shortest clear tip path wins (with ``objective="joint-motion"``: the least
   joint motion, then the shortest). A route whose geodesic length (no trajectory of its homotopy
   class is shorter) is not below the best found is not placed at all (with ``"joint-motion"``
   every route is placed).

No plan found: :class:`~arm_plan.errors.PlanningError` "no plan found with --shift X", naming the
body, obstacle and time that blocked the best attempt, then every attempt's reason.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from arm_plan.errors import PlanningError
from arm_plan.planner.checks import NO_PLAN, allowed_elbows, check_base, check_reach, check_waypoints
from arm_plan.planner.context import Context
from arm_plan.planner.joint_space import search_joint_space
from arm_plan.planner.joint_travel import motion_or_inf
from arm_plan.planner.judges import JudgeFn
from arm_plan.planner.options import PlanOptions
from arm_plan.planner.outcome import Attempt, Placement, Rejection
from arm_plan.planner.refinements import Tactics, refine
from arm_plan.planner.result import Plan
from arm_plan.planner.routing import NoGap, Route, routes
from arm_plan.planner.strategies import STRATEGIES
from arm_plan.planner.timing import Candidate
from arm_plan.scenario import Scenario
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["plan", "tip_candidates"]


def plan(scenario: Scenario, arm: Arm | None = None, options: PlanOptions | None = None) -> Plan:
    """Plan the scenario: via points around obstacles, the shortest clear trajectory found.

    Args:
        scenario: waypoints, durations, obstacles, order, mode and margin.
        arm: the arm whose tip follows the trajectory and whose links must stay clear; None for a
            point end-effector (only the tip is checked).
        options: overrides and search settings; the default plans with the scenario's settings.

    Raises:
        PlanningError: no plan can exist (the message says what proves it), or none was found
            (the message names the body, obstacle and time that blocked the best attempt).
        UnreachableError: a waypoint is out of the arm's reach.
        ScenarioError: ``objective="joint-motion"`` without an arm.
    """
    options = options or PlanOptions()
    if arm is not None and arm.dof > 2:
        from arm_plan.planner.chain_plan import plan_chain

        return plan_chain(scenario, arm, options, tip_candidates)
    strategy = STRATEGIES[options.shift]
    context = strategy.context(scenario, arm, options)
    elbows = _checks(context)
    search = _Search(context, strategy.tactics(context))
    for route in _routes(context):
        for elbow in elbows:
            search.place(route, elbow)
    search.last_resort()
    if not search.found and arm is not None and options.shift == "optimal":  # joint-space search hook (issue 20)
        search.joint_space([e for e in elbows if e is not None])
    winner, rejected = search.choose()
    placement = winner.placement
    final = context.judge.final(placement.candidate.trajectory, winner.elbow, placement.verdict)
    return Plan.build(context, placement.candidate, winner.elbow, final, placement.shift, placement.iterations, rejected)


def tip_candidates(scenario: Scenario, options: PlanOptions) -> list[Candidate]:
    """Every clear trajectory of a point end-effector that :func:`plan` finds on its routes (no
    route pruned by length), shortest first: the tip routes an arm of 3 or more joints tries.

    Raises:
        PlanningError: as :func:`plan` for a point.
    """
    strategy = STRATEGIES[options.shift]
    context = strategy.context(scenario, None, options)
    _checks(context)
    search = _Search(context, strategy.tactics(context), prune=False)
    for route in _routes(context):
        search.place(route, None)
    search.last_resort()
    search.choose()  # raises when nothing is clear
    return [f.placement.candidate for f in sorted(search.found, key=lambda f: f.length)]


def _checks(context: Context) -> list[ElbowSign | None]:
    """The proofs that no plan exists, if any (raised); else the elbow signs to try (None: a point)."""
    check_waypoints(context.scenario, context.margin)
    if context.arm is None:
        return [None]
    check_reach(context.scenario, context.arm)
    check_base(context.scenario, context.engine, context.arm, context.margin)
    return list(allowed_elbows(context.scenario, context.engine, context.margin))


def _routes(context: Context) -> list[Route]:
    """The routes to place. When the strategy's slack closes the only gap, the routes around the
    obstacles inflated by the margin alone; when those leave no gap either, no plan can exist (a
    gap too narrow for the router's via points is not a proof: no plan found)."""
    scenario, options = context.scenario, context.options
    try:
        return routes(scenario, context.inflation, options.alternatives, context.wrap)
    except PlanningError as exc:
        error = exc
    bare = [context.margin] * len(scenario.obstacles)
    if list(context.inflation) != bare:
        try:
            return routes(scenario, bare, options.alternatives, context.wrap)
        except NoGap as exc:  # the proof is at the margin
            error = error if isinstance(error, NoGap) else exc
        except PlanningError as exc:
            error = exc
    head = NO_PLAN if isinstance(error, NoGap) else f"no plan found with --shift {options.shift}"
    raise PlanningError(f"{head}: {error}") from None


def _label(route: Route, elbow: ElbowSign | None) -> str:
    return f"[{route.label()}{'' if elbow is None else f'; elbow {elbow:+d}'}]"


@dataclass(frozen=True)
class _Found:
    length: float
    label: str
    elbow: ElbowSign | None
    placement: Placement


class _Search:
    """The attempts of one plan: what was tried, why each failed, what was found."""

    def __init__(self, context: Context, tactics: Tactics, prune: bool = True) -> None:
        self.context, self.tactics, self.prune = context, tactics, prune
        self.rejected: list[str] = []
        self.found: list[_Found] = []
        self.blocked: list[tuple[str, Rejection]] = []
        self.deferred: list[Attempt] = []
        # Routes (and link detours) no shorter than a plan found cannot win on length; on joint motion they can.
        self.by_length = context.options.objective == "path" or context.arm is None

    def best(self) -> float:
        """The shortest clear tip path found so far, metres (``inf``: none, or not by length)."""
        return min((f.length for f in self.found), default=math.inf) if self.by_length and self.prune else math.inf

    def pruned(self, route: Route) -> bool:
        """No trajectory of ``route``'s kind is shorter than the best found."""
        return route.geodesic * (1 - 1e-9) - 1e-6 >= self.best()

    def place(self, route: Route, elbow: ElbowSign | None) -> None:
        """Place ``route`` with ``elbow``, refine a failure, record the outcome."""
        label = _label(route, elbow)
        if self.pruned(route):
            self.rejected.append(f"{label}: not tried, no path of its kind is shorter than {route.geodesic:.6f} m")
            return
        start = self.context.start(route, elbow)
        if isinstance(start, Rejection):
            self.rejected.append(f"{label}: {start.reason}")
            return
        attempt = self.context.place(route, elbow, start, self.tactics.opening_probe)
        attempt = refine(self.context, attempt, self.tactics.refinements)
        self._record(label, attempt)
        if any(tactic.applies(attempt) for tactic in self.tactics.last_resort):
            self.deferred.append(attempt)

    def last_resort(self) -> None:
        """The last-resort tactics on every deferred attempt, no longer than the best plan found."""
        for tactic in self.tactics.last_resort:
            for attempt in self.deferred:
                best = self.best()
                if not tactic.applies(attempt) or self.pruned(attempt.route):
                    continue
                label = _label(attempt.route, attempt.elbow)
                refined = refine(self.context, attempt, (tactic,), best)
                if refined is attempt:
                    self.rejected.append(tactic.unchanged(label, attempt, best))
                else:
                    self._record(tactic.describe(label, attempt, refined), refined)

    def joint_space(self, elbows: list[ElbowSign]) -> None:
        """The configuration-space search (:mod:`.joint_space`), when no route and elbow gave a
        plan: its plan is recorded, or PlanningError carries its answer (a proof, "no plan can
        exist", or "no plan found"), then every tip-space attempt."""
        c = self.context

        def judge_for(elbow: ElbowSign) -> JudgeFn:
            judges = c.judge.judges(elbow)
            return judges.verify or judges.search  # the sampled check's fine judge, else the certifying one

        outcome = search_joint_space(c.scenario, c.engine, elbows, judge_for, c.mode, c.margin, c.counter)
        if outcome.placement is None:
            head = outcome.message if outcome.proof else f"no plan found with --shift {c.options.shift}: {outcome.message}"
            raise PlanningError(head + "; tip-space attempts: " + "; ".join(self.rejected))
        assert outcome.elbow is not None
        length = outcome.placement.candidate.trajectory.arc_length()
        self.found.append(_Found(length, outcome.label, outcome.elbow, outcome.placement))

    def _record(self, label: str, attempt: Attempt) -> None:
        if isinstance(attempt.outcome, Rejection):
            self.rejected.append(f"{label}: {attempt.outcome.reason}")
            self.blocked.append((label, attempt.outcome))
        else:
            length = attempt.outcome.candidate.trajectory.arc_length()
            self.found.append(_Found(length, label, attempt.elbow, attempt.outcome))

    def choose(self) -> tuple[_Found, tuple[str, ...]]:
        """The winner, and every other attempt's line (rejected, then clear but worse).

        Raises:
            PlanningError: nothing clear was found.
        """
        found, arm = self.found, self.context.arm
        if not found:
            raise PlanningError(self._no_plan())
        if self.context.options.objective == "joint-motion" and arm is not None:  # the least joint motion, then the shortest
            motion = [motion_or_inf(arm, f.placement.candidate.trajectory, f.elbow or 1) for f in found]
            order = sorted(range(len(found)), key=lambda i: (motion[i], found[i].length))
            found = [found[i] for i in order]
            others = [f"{found[k].label}: clear but more joint motion ({motion[i]:.6f} rad)" for k, i in enumerate(order) if k]
        else:
            found = sorted(found, key=lambda f: f.length)
            others = [f"{f.label}: clear but longer ({f.length:.6f} m)" for f in found[1:]]
        return found[0], (*self.rejected, *others)

    def _no_plan(self) -> str:
        """No plan found with this strategy: what blocked the best attempt, then every attempt."""
        head = f"no plan found with --shift {self.context.options.shift}"
        scored = [(label, b, b.worst) for label, b in self.blocked if b.worst is not None]
        if scored:
            label, _, w = max(scored, key=lambda item: item[2].clearance)
            head += (
                f": the best attempt {label} is blocked by {w.body} against obstacle {w.obstacle} "
                f"at t = {w.time:.6g} s (clearance {w.clearance:.6g} m)"
            )
        return head + "; attempts: " + "; ".join(self.rejected)
