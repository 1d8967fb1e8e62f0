"""Planning for arms of 3 or more joints: the tip's route, then free directions that keep every link clear.

1. **Checks.** Every waypoint clear of the obstacles inflated by the margin, within the arm's
   reach (the distance from the base at most the sum of the link lengths and at least
   ``max(0, 2 max L - sum L)``), and its ``orientation``, if any, one the arm can take
   (:func:`.orientation.check_orientations`). A failure here proves that no plan can exist.
2. **The tip's routes.** The tip is planned as a point end-effector (every clear route of
   :func:`.search.tip_candidates`, shortest first), with the obstacles inflated by the margin plus
   the last link's radius plus :data:`ROOM` of the reach; that extra is dropped when a waypoint is
   too close for it.
3. **The free directions** (:mod:`.redundancy`), for each elbow sign of links 1 and 2: the layers'
   best continuous choice. A motion in which a joint would turn faster than its URDF velocity
   limit (sampled every ``dt`` s) is refused. The whole motion is then certified
   (``check="certified"``, the default: :func:`arm_plan.clearance.chain_certify.certify_motion`)
   or sampled every ``dt`` s. When it is not clear although every layer is, the layers are made
   2, then 4 times denser.
4. **Choose.** On the shortest route that has a clear motion, the elbows' motions are judged in
   order of their joint travel (sum over joints of the integral of |dq_k/dt|): the first clear one
   wins, the other is not judged. For N >= 4 every route is first tried on the grid alone, and
   only when none gives a motion again with the roadmap (:mod:`.free_roadmap`, about a second to
   build for N >= 5) where the grid has no path.
5. **Joint space.** When no tip route gives a clear motion (or tip routing fails without a
   proof), :func:`.chain_search.search_chain` searches the joint space (RRT-Connect with certified
   edges, a stated budget); its motion is judged as in step 3.

No plan: :class:`~arm_plan.errors.PlanningError` "no plan found", naming per elbow what blocked (a
layer with no feasible configuration on the search grid, or the body, obstacle and time of the
smallest clearance).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from arm_plan.errors import PlanningError, UnreachableError
from arm_plan.planner.chain_search import search_chain
from arm_plan.planner.checks import ELBOWS, NO_PLAN, check_waypoints
from arm_plan.planner.context import Context
from arm_plan.planner.judges import FinalCheck
from arm_plan.planner.messages import waypoint_names
from arm_plan.planner.options import CERTIFIED_TIGHTNESS, PlanOptions
from arm_plan.planner.orientation import check_orientations, direction
from arm_plan.planner.redundancy import FreeLayers, choose_free_directions
from arm_plan.planner.result import Plan
from arm_plan.planner.timing import Candidate
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.robot.planar import free_links
from arm_plan.scenario import Scenario
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = ["plan_chain"]

#: Layer densities tried in turn when the motion between layers is not clear.
DENSITIES = (1, 2, 4)
#: Room the tip's route leaves beyond the margin and the last link's radius, as a fraction of the
#: arm's reach (metres per metre): the links need some to pass the obstacles the tip grazes.
ROOM = 0.01


class _Motion(NamedTuple):
    """A clear motion: its elbow sign, free directions and final check."""

    elbow: ElbowSign
    free: FreeDirections
    final: FinalCheck


def _check_reach(scenario: Scenario, arm: Arm) -> None:
    """Every waypoint within the arm's reach (joint limits aside)."""
    names = waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        r = float(np.hypot(*(np.asarray(w.position) - arm.base)))
        if not arm.min_reach < r < arm.reach:
            raise UnreachableError(
                f"{NO_PLAN}: waypoint {names[i]} ({w.position[0]:.6g}, {w.position[1]:.6g}) m is {r:.6g} m from the base, "
                f"the arm reaches {arm.min_reach:.6g} to {arm.reach:.6g} m",
                None,
                w.position,
            )


#: The tip's clear trajectories as a point end-effector, shortest first (:func:`.search.tip_candidates`).
TipRoutes = Callable[[Scenario, PlanOptions], list[Candidate]]


def _tip_candidates(scenario: Scenario, arm: Arm, options: PlanOptions, margin: float, tip_candidates: TipRoutes) -> list[Candidate]:
    """The tip's clear trajectories as a point (the waypoints' orientations are the links'
    business), shortest first, with the margin plus the last link's radius and ROOM (or the
    margin alone, when a waypoint is too close for more)."""
    point = dataclasses.replace(options, objective="path")
    tip = dataclasses.replace(scenario, waypoints=tuple(dataclasses.replace(w, orientation=None) for w in scenario.waypoints))
    padded = margin + arm.link_radii[-1] + ROOM * arm.reach
    try:
        return tip_candidates(tip, dataclasses.replace(point, margin=padded))
    except PlanningError:
        if padded == margin:
            raise
        return tip_candidates(tip, dataclasses.replace(point, margin=margin))


def _orientations(scenario: Scenario, candidate: Candidate) -> dict[float, float]:
    """Waypoint time -> orientation (radians) for the waypoints that give one."""
    times = np.concatenate([[0.0], np.cumsum(scenario.durations)])
    out: dict[float, float] = {}
    for w, t in zip(scenario.waypoints, times, strict=True):
        if w.orientation is not None:
            out[float(candidate.trajectory.knots[int(np.argmin(np.abs(candidate.trajectory.knots - t)))])] = direction(w.orientation)
    return out


def _too_fast(motion: ArmMotion, times: np.ndarray) -> str | None:
    """The first joint whose speed (sampled at ``times``) exceeds its URDF velocity limit, or None."""
    arm = motion.arm
    if not np.any(np.isfinite(arm.velocity_limit)):  # no limits given
        return None
    speed = np.abs(motion.state(times).dq)
    over = speed > arm.velocity_limit  # NaN limits (none given) compare False
    if not np.any(over):
        return None
    i, j = (int(v[0]) for v in np.nonzero(over))
    return (
        f"joint {arm.joint_names[j]!r} would turn at {speed[i, j]:.6g} rad/s at t = {times[i]:.6g} s, above its limit "
        f"{arm.velocity_limit[j]:.6g} rad/s (give the segment more time)"
    )


def _judge(context: Context, motion: ArmMotion, times: np.ndarray) -> FinalCheck | str:
    """Whether ``motion`` is clear: certified (:func:`arm_plan.clearance.chain_certify.certify_motion`,
    tight to :data:`~.options.CERTIFIED_TIGHTNESS`) with ``check="certified"``, else sampled at
    ``times``; the final check, or what blocks."""
    elbow = motion.elbow
    try:
        if context.options.check != "certified":
            profile = context.engine.profile_at(times, motion.tip.position(times), elbow, motion.free_at(times))
            worst = profile.worst
            if worst is None or worst.clearance > context.margin:  # None: no obstacles, nothing to hit
                return FinalCheck(worst, None, profile)
            return f"{worst.body} against obstacle {worst.obstacle} at t = {worst.time:.6g} s (clearance {worst.clearance:.6g} m)"
        from arm_plan.clearance.chain_certify import certify_motion

        certificate = certify_motion(context.engine, motion, context.margin, tightness=CERTIFIED_TIGHTNESS)
    except UnreachableError as exc:
        return str(exc)
    if certificate.status == "clear":
        return FinalCheck(certificate.sampled, float(certificate.lower_bound), None)
    lo, hi = certificate.worst_interval
    blocked = certificate.sampled
    where = "" if blocked is None else f", {blocked.body} against obstacle {blocked.obstacle}"
    return f"not certified clear ({certificate.status} between t = {lo:.6g} and {hi:.6g} s{where}, bound {certificate.lower_bound:.6g} m)"


@dataclass
class _Pass:
    """One pass over the tip routes: whether the roadmap may be searched where the grid has no path
    (``roadmap``), and whether the grid had none somewhere (``grid_failed``, set by the pass)."""

    roadmap: bool
    grid_failed: bool = False


class _Draft(NamedTuple):
    """A motion with its free directions chosen, not yet judged, and its joint travel (radians)."""

    motion: ArmMotion
    travel: float


def _draft(
    context: Context,
    candidate: Candidate,
    elbow: ElbowSign,
    layers: FreeLayers,
    times: np.ndarray,
    why: list[str],
    sweep: _Pass,
) -> _Draft | str | None:
    """The free directions on ``layers`` (the grid, then in a roadmap ``sweep`` the roadmap) and the
    joint travel: a draft; a str when the motion leaves the reach between layers (denser layers may
    do); None when no density can (reason in ``why``). ``times``: the trajectory sampled every
    ``dt`` seconds (the travel's and the speed check's samples)."""
    assert context.arm is not None
    trajectory = candidate.trajectory
    found = choose_free_directions(context.engine, layers, elbow, context.margin, sweep.roadmap)
    if found.free is None:
        sweep.grid_failed = True
        if found.worst == -math.inf:
            why.append(
                f"elbow {elbow:+d}]: at t = {found.time:.6g} s no configuration on the search grid is reachable and within the limits"
            )
        else:
            why.append(
                f"elbow {elbow:+d}]: no continuous choice of the directions of {free_links(context.arm.dof)} on the search grid "
                f"stays above the margin: the best comes within {found.worst:.6g} m at t = {found.time:.6g} s"
            )
        return None
    motion = ArmMotion(context.arm, trajectory, elbow, found.free)
    try:
        q = motion.configurations(times)
    except UnreachableError as exc:  # between layers: denser layers follow the nodes more closely
        return f"elbow {elbow:+d}]: {exc}"
    return _Draft(motion, float(np.abs(np.diff(q, axis=0)).sum()))


def _motion(
    context: Context,
    candidate: Candidate,
    elbow: ElbowSign,
    layers: Callable[[int], FreeLayers],
    times: np.ndarray,
    why: list[str],
    first: _Draft | str,
    sweep: _Pass,
) -> _Motion | None:
    """The clear motion with ``elbow``, starting from its density-1 draft ``first``; or None (the
    reason appended to ``why``). ``layers``: the route's layers at a density; ``times``: as
    :func:`_draft`'s."""
    draft: _Draft | str | None = first
    for density in DENSITIES:
        if density != DENSITIES[0]:
            draft = _draft(context, candidate, elbow, layers(density), times, why, sweep)
        if draft is None:
            return None
        if isinstance(draft, str):
            failure = draft
            continue
        fast = _too_fast(draft.motion, times)
        if fast is not None:
            why.append(f"elbow {elbow:+d}]: {fast}")
            return None
        context.counter.evaluations += 1
        final = _judge(context, draft.motion, times)
        if not isinstance(final, str):
            free = draft.motion.free
            assert free is not None
            return _Motion(elbow, free, final)
        failure = f"elbow {elbow:+d}]: {final}"
    why.append(failure)
    return None


def _route(
    context: Context,
    candidate: Candidate,
    orientations: dict[float, float],
    label: str,
    why: list[str],
    sweep: _Pass,
    built: dict[int, FreeLayers],
) -> Plan | None:
    """The plan along one tip route: each elbow's draft, the one of least joint travel judged first;
    the first clear one wins (the other is not judged). None: no elbow (reasons in ``why``).
    ``built``: the route's layers per density so far (shared by both elbows and both passes)."""
    mine: list[str] = []
    times = candidate.trajectory.sample_times(context.options.dt)

    def layers(density: int) -> FreeLayers:
        if density not in built:
            built[density] = FreeLayers.build(context.engine, candidate.trajectory, orientations, density)
        return built[density]

    drafts: list[tuple[ElbowSign, _Draft | str]] = []
    for elbow in ELBOWS:
        first = _draft(context, candidate, elbow, layers(DENSITIES[0]), times, mine, sweep)
        if first is not None:
            drafts.append((elbow, first))
    drafts.sort(key=lambda item: item[1].travel if isinstance(item[1], _Draft) else math.inf)
    for k, (elbow, first) in enumerate(drafts):
        motion = _motion(context, candidate, elbow, layers, times, mine, first, sweep)
        if motion is not None:
            others = [
                f"{label}; elbow {e:+d}]: not judged, more joint travel ({d.travel:.6f} rad)"
                for e, d in drafts[k + 1 :]
                if isinstance(d, _Draft)
            ]
            why += [f"{label}; {line}" for line in mine]
            return Plan.build(context, candidate, motion.elbow, motion.final, rejected=(*why, *others), free=motion.free)
    why += [f"{label}; {line}" for line in mine]
    return None


def plan_chain(scenario: Scenario, arm: Arm, options: PlanOptions, tip_candidates: TipRoutes) -> Plan:
    """Plan the scenario for ``arm`` (3 or more joints); see the module docstring. Each motion is
    certified (``check="certified"``, the default) or sampled every ``options.dt`` seconds;
    ``tip_candidates`` plans the tip as a point (passed in: the point planner calls this module).

    Raises:
        PlanningError: no plan can exist (a waypoint in an obstacle), or none was found.
        UnreachableError: a waypoint out of the arm's reach.
    """
    from arm_plan.planner.strategies import STRATEGIES

    context = STRATEGIES[options.shift].context(scenario, arm, options)
    check_waypoints(scenario, context.margin)
    _check_reach(scenario, arm)
    unreachable = check_orientations(arm, scenario)
    if unreachable is not None:
        raise PlanningError(f"{NO_PLAN}: {unreachable}")
    why: list[str] = []
    try:
        candidates = _tip_candidates(scenario, arm, options, context.margin, tip_candidates)
    except PlanningError as exc:  # a proof for the tip is one for the arm; else the joint space may still do
        if str(exc).startswith(NO_PLAN):
            raise
        why.append(f"[tip routes]: {exc}")
        candidates = []
    tried, sweep = why, _Pass(roadmap=False)
    built: list[dict[int, FreeLayers]] = [{} for _ in candidates]  # per route and density, for both passes
    while True:  # every route on the grid first; then (N >= 4, where the grid had no path) with the roadmap
        why = list(tried)
        for k, candidate in enumerate(candidates):
            label = f"[tip route {k + 1}, {candidate.trajectory.arc_length():.6f} m"
            found = _route(context, candidate, _orientations(scenario, candidate), label, why, sweep, built[k])
            if found is not None:
                return found
        if sweep.roadmap or not sweep.grid_failed or arm.dof < 4:
            break
        sweep = _Pass(roadmap=True)
    searched = search_chain(context.engine, scenario, context.mode, context.margin, lambda motion: _judge_search(context, motion))
    if isinstance(searched, str):
        raise PlanningError(f"no plan found with --shift {options.shift} for the {arm.dof}-joint arm: " + "; ".join([*why, searched]))
    return Plan.build(context, searched.candidate, searched.elbow, searched.final, rejected=tuple(why), free=searched.free)


def _judge_search(context: Context, motion: ArmMotion) -> FinalCheck | str:
    """The joint-space search's motion judged as a tip route's: speeds, then clear (or what blocks)."""
    assert isinstance(motion.tip, Trajectory)
    times = motion.tip.sample_times(context.options.dt)
    try:
        fast = _too_fast(motion, times)
    except UnreachableError as exc:
        return str(exc)
    if fast is not None:
        return fast
    context.counter.evaluations += 1
    return _judge(context, motion, times)
