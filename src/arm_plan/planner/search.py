"""The search: :func:`plan` tries routes (shortest first) with every allowed elbow and keeps the
shortest clear trajectory.

1. **Checks** (:mod:`.checks`): waypoints clear of the obstacles inflated by the margin; with an
   arm, every waypoint reachable, no obstacle covering the base, and the elbow signs clear at
   every waypoint (one held throughout).
2. **Routes** (:mod:`.routing`): the shortest routes of distinct homotopy around the obstacles
   inflated by the margin (plus a slack for ``"optimal"``), combined over segments by total length.
3. **Placement** (:mod:`.placement`) of each route's via points, judged by the certified (default)
   or sampled check. With an arm, a via point where the chosen elbow is not clear is first pushed
   out until it is (a link-aware move, ``"optimal"``), or the route is rejected (``"seed"``,
   ``"bisect"``). When every route and elbow has been tried, each (route, elbow) whose best
   attempt was blocked by a body other than the tip (a link sweeping into an obstacle between
   knots while the tip's path is clear) gets link-aware via points (:mod:`.links`, ``"optimal"``
   only): one where the link was blocked, moved to where the arm is clear, its pieces routed
   around the obstacles; the new route is placed again, up to three times.
4. **Choice.** The shortest clear tip path wins (with ``objective="joint-motion"``: the least
   joint motion, then the shortest). A route whose geodesic length (no trajectory of its homotopy
   class is shorter) is not below the best found is not placed at all, and no link detour longer
   than the best plan found is placed (with ``"joint-motion"`` every route is placed).

No feasible plan: :class:`~arm_plan.errors.PlanningError` whose message names the body, obstacle
and time that blocked the best attempt, then every attempt's reason.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arm_plan.clearance.engine import TIP, ClearanceEngine, ClearanceProfile
from arm_plan.errors import PlanningError, ScenarioError, UnreachableError
from arm_plan.planner.checks import (
    Judge,
    allowed_elbows,
    certified_judge,
    check_base,
    check_trajectory,
    check_waypoints,
    clear_elbows,
    final_check,
    sampled_judge,
    screen_judge,
)
from arm_plan.planner.link_detours import detour
from arm_plan.planner.messages import fmt, waypoint_names
from arm_plan.planner.options import COARSE_FACTOR, LEGACY_WRAP, OPTIMAL_WRAP, PLACEMENT_SLACK, PlanOptions
from arm_plan.planner.placement import Blocked, Counter, Placement, place
from arm_plan.planner.result import Plan, ViaPoint
from arm_plan.planner.routing import Route, recorner, routes
from arm_plan.planner.surrogate import motion_or_inf
from arm_plan.scenario import Mode, Obstacle, Scenario
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["plan"]


@dataclass(frozen=True)
class _Found:
    length: float
    label: str
    elbow: ElbowSign | None
    placement: Placement


def _label(route: Route, elbow: int | None) -> str:
    return f"[{route.label()}{'' if elbow is None else f'; elbow {elbow:+d}'}]"


def _inflation(scenario: Scenario, margin: float, slack: float) -> list[float]:
    """Per obstacle, the margin plus ``slack`` (less where a waypoint is closer than that)."""
    out = []
    for o in scenario.obstacles:
        gaps = [float(o.signed_distance(w.position)) - margin for w in scenario.waypoints]
        out.append(margin + min(slack, min(gaps) / 2))
    return out


def _check_shift(scenario: Scenario, options: PlanOptions) -> None:
    """``"seed"`` and ``"bisect"`` move via points along rays from a circle's centre in steps of its
    radius: defined for circles only.

    Raises:
        ScenarioError: a polygon or rectangle obstacle with either (one line naming the option).
    """
    polygon = next((k for k, o in enumerate(scenario.obstacles) if not isinstance(o, Obstacle)), None)
    if options.shift != "optimal" and polygon is not None:
        raise ScenarioError(
            f"shift {options.shift!r} is defined for circles only (it moves via points along rays from a centre, in steps "
            f"of the radius), and obstacle {polygon} is a {scenario.obstacles[polygon].kind}: use shift 'optimal'"
        )


def _check_reach(scenario: Scenario, arm: Arm) -> None:
    names = waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        failures = []
        for elbow in (1, -1):  # unreachable means with either elbow (joint limits may favour one)
            try:
                arm.inverse_kinematics(np.asarray(w.position), elbow)
                break
            except UnreachableError as exc:
                failures.append(exc)
        if len(failures) == 2:
            raise UnreachableError(f"waypoint {names[i]}: {failures[0]}", None, w.position)


def _link_aware_start(
    scenario: Scenario, engine: ClearanceEngine, route: Route, elbow: int, margin: float, options: PlanOptions
) -> tuple[list[float], str | None]:
    """Per via point, the smallest outward shift (0, then R/50 doubling up to ``max_shift`` radii)
    at which the arm is clear with the tip there; or why a via point cannot be freed."""
    shifts = []
    for v in route.vias:
        radius = scenario.obstacles[v.obstacle].scale
        why = clear_elbows(engine, v.position, margin)[elbow]
        if why is None:
            shifts.append(0.0)
            continue
        if options.shift != "optimal":
            return [], f"elbow {elbow:+d} is not clear at the via point {fmt(v.position)} ({why})"
        shift, freed = radius / 50, False
        c = np.asarray(scenario.obstacles[v.obstacle].center)
        ray = np.asarray(v.tangent) - c
        ray /= float(np.hypot(*ray))
        while shift <= options.max_shift * radius:
            if clear_elbows(engine, tuple(np.asarray(v.tangent) + shift * ray), margin)[elbow] is None:
                freed = True
                break
            shift *= 2
        if not freed:
            return [], (
                f"elbow {elbow:+d} is not clear at the via point {fmt(v.position)} ({why}), "
                f"nor shifted out by up to {options.max_shift:g} radii"
            )
        shifts.append(shift)
    return shifts, None


def _pinned(scenario: Scenario, route: Route, obstacle: int) -> Route | None:
    """``route`` with one more via point on the straight segment without via points that passes
    nearest ``obstacle``, at its point nearest the obstacle: the smooth curve must go through it
    (placement then moves it away from the obstacle if needed). None if no such segment."""
    c = np.asarray(scenario.obstacles[obstacle].center, dtype=float)
    used = {v.segment for v in route.vias}
    best: tuple[float, int, np.ndarray] | None = None
    for k in range(len(scenario.waypoints) - 1):
        a, b = (np.asarray(p, dtype=float) for p in scenario.positions[k : k + 2])
        ab = b - a
        length2 = float(ab @ ab)
        if k in used or length2 <= 0:
            continue
        t = min(max(float((c - a) @ ab) / length2, 0.05), 0.95)
        p = a + t * ab
        d = float(np.hypot(*(p - c)))
        if best is None or d < best[0]:
            best = (d, k, p)
    if best is None:
        return None
    _, k, p = best
    a, b = (np.asarray(q, dtype=float) for q in scenario.positions[k : k + 2])
    cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    via = ViaPoint((float(p[0]), float(p[1])), (float(p[0]), float(p[1])), obstacle, k, -1 if cross > 0 else 1)
    vias = sorted([*route.vias, via], key=lambda v: v.segment)  # stable: order within a segment kept
    return Route(tuple(vias), route.geodesic, route.polyline, route.segments)


def _judges(engine: ClearanceEngine, elbow: int | None, options: PlanOptions, margin: float) -> tuple[Judge, Judge | None, Judge | None]:
    """The judge of the search, the finer one that verifies a sampled search, and the screen."""
    if options.check == "certified":
        return certified_judge(engine, elbow, margin), None, screen_judge(engine, elbow, margin)
    coarse = sampled_judge(engine, elbow, COARSE_FACTOR * options.dt, margin)
    return coarse, sampled_judge(engine, elbow, options.dt, margin), None


def _place(
    scenario: Scenario,
    route: Route,
    engine: ClearanceEngine,
    elbow: int | None,
    options: PlanOptions,
    mode: Mode,
    margin: float,
    counter: Counter,
    start: Sequence[float] | None,
    probe: bool,
) -> Placement | Blocked:
    """Placement judged by the check; the sampled check searches coarsely, verifies at ``dt`` and
    searches again at ``dt`` only if that fails."""
    judge, fine, screen = _judges(engine, elbow, options, margin)
    outcome = place(scenario, route, judge, options, mode, margin, counter, start, probe, screen=screen, engine=engine, elbow=elbow)
    if fine is None or isinstance(outcome, Blocked):
        return outcome
    counter.evaluations += 1
    try:
        if fine(outcome.candidate.trajectory).clear:
            return outcome
    except UnreachableError as exc:
        return Blocked(str(exc), None)
    return place(scenario, route, fine, options, mode, margin, counter, start, probe, screen=screen, engine=engine, elbow=elbow)


def plan(scenario: Scenario, arm: Arm | None = None, options: PlanOptions | None = None) -> Plan:
    """Plan the scenario: via points around obstacles, the shortest clear trajectory found.

    Args:
        scenario: waypoints, durations, obstacles, order, mode and margin.
        arm: the arm whose tip follows the trajectory and whose links must stay clear; None for a
            point end-effector (only the tip is checked).
        options: overrides and search settings; the default plans with the scenario's settings.

    Raises:
        PlanningError: no feasible plan, with the reason (which body, obstacle and time blocked
            the best attempt).
        UnreachableError: a waypoint is out of the arm's reach.
    """
    options = options or PlanOptions()
    if options.objective == "joint-motion" and arm is None:
        raise ScenarioError("objective 'joint-motion' needs an arm: a point end-effector has no joints (use objective 'path')")
    _check_shift(scenario, options)
    mode: Mode = options.mode or scenario.mode
    margin = scenario.margin if options.margin is None else options.margin
    check_waypoints(scenario, margin)
    engine = ClearanceEngine(scenario.obstacles, arm)
    elbows: list[ElbowSign | None] = [None]
    if arm is not None:
        _check_reach(scenario, arm)
        check_base(scenario, engine, arm, margin)
        elbows = list(allowed_elbows(scenario, engine, margin))
    optimal = options.shift == "optimal"
    inflation = _inflation(scenario, margin, PLACEMENT_SLACK if optimal else 0.0)
    wrap = OPTIMAL_WRAP if optimal else LEGACY_WRAP
    candidates = routes(scenario, inflation, options.alternatives, wrap)
    counter = Counter()

    def attempt(route: Route, elbow: ElbowSign | None, probe: bool) -> Placement | Blocked | str:
        start: Sequence[float] | None = None
        if elbow is not None:
            shifts, why = _link_aware_start(scenario, engine, route, elbow, margin, options)
            if why is not None:
                return why
            start = shifts
        return _place(scenario, route, engine, elbow, options, mode, margin, counter, start, probe)

    rejected: list[str] = []
    found: list[_Found] = []
    blocked: list[tuple[str, Blocked]] = []
    link_blocked: list[tuple[Route, ElbowSign, Blocked]] = []
    # Routes (and link detours) no shorter than a plan found cannot win on length; on joint motion they can.
    by_length = options.objective == "path" or arm is None
    for route in candidates:
        for elbow in elbows:
            label = _label(route, elbow)
            best = min((f.length for f in found), default=math.inf) if by_length else math.inf
            if route.geodesic * (1 - 1e-9) - 1e-6 >= best:
                rejected.append(f"{label}: not tried, no path of its kind is shorter than {route.geodesic:.6f} m")
                continue
            tried = route  # the route whose placement gave ``outcome``
            if optimal and mode == "smooth":
                outcome = attempt(route, elbow, True)
                if isinstance(outcome, Blocked):
                    # The smooth curve cuts the corners: more via points hold it closer to the geodesic.
                    for factor in (2, 3):
                        finer = recorner(scenario, route, inflation, wrap / factor)
                        if finer is not None and len(finer.vias) > len(route.vias):
                            refined = attempt(finer, elbow, True)
                            if isinstance(refined, Placement):
                                outcome, tried = refined, finer
                                break
                    if isinstance(outcome, Blocked):
                        outcome = attempt(route, elbow, False)
                    pinned_route = route
                    for _ in range(2):  # the curve of a segment without via points bulges into an obstacle
                        if not (isinstance(outcome, Blocked) and outcome.worst is not None and outcome.worst.body == TIP):
                            break
                        pinned = _pinned(scenario, pinned_route, outcome.worst.obstacle)
                        if pinned is None:
                            break
                        pinned_route, outcome = pinned, attempt(pinned, elbow, False)
                        tried = pinned
            else:
                outcome = attempt(route, elbow, False)
            if isinstance(outcome, str):
                rejected.append(f"{label}: {outcome}")
                continue
            if isinstance(outcome, Blocked):
                rejected.append(f"{label}: {outcome.reason}")
                blocked.append((label, outcome))
                if optimal and elbow is not None and outcome.worst is not None and outcome.worst.body != TIP:
                    link_blocked.append((tried, elbow, outcome))
                continue
            found.append(_Found(outcome.candidate.trajectory.arc_length(), label, elbow, outcome))
    # Last resort, per route and elbow that a body other than the tip blocked: link-aware via points.
    for route, elbow, outcome in link_blocked:
        best = min((f.length for f in found), default=math.inf) if by_length else math.inf
        if route.geodesic * (1 - 1e-9) - 1e-6 >= best:
            continue

        def place_route(r: Route, e: ElbowSign = elbow) -> Placement | Blocked | str:
            return attempt(r, e, False)

        moved, detoured = detour(scenario, engine, route, elbow, outcome, place_route, margin, inflation, wrap, best)
        label = _label(route, elbow)[:-1] + f"; {len(moved.vias) - len(route.vias)} more via points for the arm]"
        if moved is route:
            w = outcome.worst
            assert w is not None
            shorter = f" on a path shorter than {best:.6f} m" if math.isfinite(best) else ""
            rejected.append(
                f"{_label(route, elbow)}: no link-aware via point frees {w.body} from obstacle {w.obstacle} at t = {w.time:.6g} s{shorter}"
            )
        elif isinstance(detoured, str):
            rejected.append(f"{label}: {detoured}")
        elif isinstance(detoured, Blocked):
            rejected.append(f"{label}: {detoured.reason}")
            blocked.append((label, detoured))
        else:
            found.append(_Found(detoured.candidate.trajectory.arc_length(), label, elbow, detoured))
    if not found:
        raise PlanningError(_no_plan_message(rejected, blocked))
    if options.objective == "joint-motion" and arm is not None:  # the least joint motion, then the shortest
        motion = [motion_or_inf(arm, f.placement.candidate.trajectory, f.elbow or 1) for f in found]
        order = sorted(range(len(found)), key=lambda i: (motion[i], found[i].length))
        found = [found[i] for i in order]
        others = [f"{found[k].label}: clear but more joint motion ({motion[i]:.6f} rad)" for k, i in enumerate(order) if k]
    else:
        found.sort(key=lambda f: f.length)
        others = [f"{f.label}: clear but longer ({f.length:.6f} m)" for f in found[1:]]
    winner = found[0]
    candidate = winner.placement.candidate
    profile: ClearanceProfile | None = None
    bound: float | None = None
    if options.check == "sampled":
        profile, worst = check_trajectory(engine, candidate.trajectory, winner.elbow, options.dt)
    else:
        worst, bound = final_check(engine, candidate.trajectory, winner.elbow, margin, verdict=winner.placement.verdict)
    result = Plan(
        scenario=scenario,
        mode=mode,
        margin=margin,
        shift_strategy=options.shift,
        knots=candidate.knots,
        knot_is_via=candidate.is_via,
        derivatives=candidate.derivatives,
        trajectory=candidate.trajectory,
        via_points=candidate.vias,
        arm=arm,
        elbow=winner.elbow,
        worst=worst,
        check=options.check,
        certified_min_clearance=bound,
        shift=winner.placement.shift,
        shift_iterations=winner.placement.iterations,
        evaluations=counter.evaluations,
        queries=engine.queries,
        rejected=tuple(rejected + others),
        profile_dt=options.dt,
        objective=options.objective,
    )
    result.keep_profile(profile)
    return result


def _no_plan_message(rejected: list[str], blocked: list[tuple[str, Blocked]]) -> str:
    scored = [(label, b) for label, b in blocked if b.worst is not None]
    if scored:
        label, best = max(scored, key=lambda item: item[1].worst.clearance if item[1].worst else -math.inf)
        w = best.worst
        assert w is not None
        head = (
            f"no feasible plan: the best attempt {label} is blocked by {w.body} against obstacle {w.obstacle} "
            f"at t = {w.time:.6g} s (clearance {w.clearance:.6g} m)"
        )
    else:
        head = "no feasible plan"
    return head + "; attempts: " + "; ".join(rejected)
