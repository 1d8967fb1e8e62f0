"""Via points around obstacles, velocity modes, time split and the outward shift (Tasks 2 and 3).

Given a scenario, :func:`plan` returns the shortest clear trajectory it finds:

1. **Checks.** No waypoint inside or on an obstacle (inflated by the margin); with an arm, no
   obstacle covering its base, every waypoint reachable, and an elbow sign clear at every waypoint
   (the report's cases none / both / +1 / -1), one sign held throughout.
2. **Routing.** Every segment whose straight line an obstacle blocks gets a via point D at the
   intersection of true tangent lines (:func:`arm_plan.geometry.via_candidates`), on either side;
   the two new segments are routed again, to a bounded depth, for further obstacles.
3. **Timing and velocities.** A routed segment's duration is split in proportion to the straight
   lengths of its pieces. Adjustable velocities (interior waypoints without one, and every via
   point) are zero in ``"straight"`` mode; in ``"smooth"`` mode each axis is the mean of the average
   velocities of the two adjacent segments, each with its own duration.
4. **Shift.** Every via point moves outward along the ray from its obstacle's centre by a common
   shift s until the whole trajectory's minimum clearance (tip and links) exceeds the margin.
   ``"seed"``: s = n R/50, the report's steps. ``"bisect"`` (default): after the first clear step,
   bisect between the last blocked and the first clear shift down to 1e-6 m.
5. **Choice.** Of all clear candidates (both sides, both elbows when both are possible) the one
   whose tip path is shortest wins.

"Clear" is decided by certification by default (:mod:`arm_plan.certify`: a lower bound on the
clearance valid for the whole continuous trajectory, not only at samples). With
``check="sampled"``, clearance is sampled every ``dt`` seconds (1 ms by default) and every local
minimum that could be the worst is refined by a golden-section search between its neighbouring
samples, so a tangent that merely touches an obstacle between two samples is still seen as
touching. Either way the plan carries the profile sampled every ``dt`` for reports and plots.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Callable, Literal, Sequence

import numpy as np
from numpy.typing import NDArray

from .certify import Certification, certify
from .clearance import ClearanceEngine, ClearanceProfile
from .errors import PlanningError, ScenarioError, UnreachableError
from .geometry import segment_blocked, via_candidates
from .polynomial import Trajectory
from .robot import Arm
from .scenario import Mode, Obstacle, Scenario

__all__ = ["plan", "Plan", "PlanOptions", "ViaPoint", "knot_derivatives", "knot_velocities", "given_trajectory", "clear_elbows",
           "check_trajectory", "Shift", "Check"]

FloatArray = NDArray[np.float64]
Shift = Literal["seed", "bisect"]
SHIFTS: tuple[str, ...] = ("seed", "bisect")
Check = Literal["certified", "sampled"]
CHECKS: tuple[str, ...] = ("certified", "sampled")

#: Seed strategy step, as a fraction of the obstacle radius (the report's R/50).
SEED_FRACTION = 1.0 / 50.0
#: Bisection stops when the bracket is this narrow, metres.
BISECT_TOLERANCE = 1e-6
#: The certified shift search stops splitting intervals shorter than this, seconds.
SEARCH_MIN_INTERVAL = 1e-7
#: The reported certified bound comes within about this of the sampled minimum, metres.
CERTIFIED_TIGHTNESS = 1e-4
#: The shift search samples this many times more coarsely than the final check.
COARSE_FACTOR = 10


@dataclass(frozen=True)
class PlanOptions:
    """How to plan.

    Attributes:
        mode: velocity mode for adjustable velocities; None keeps the scenario's.
        margin: clearance to exceed in metres; None keeps the scenario's.
        shift: ``"bisect"`` (smallest shift to 1e-6 m) or ``"seed"`` (multiples of R/50).
        check: ``"certified"`` (default) decides "clear" with a lower bound valid between samples;
            ``"sampled"`` with samples every ``dt`` and their local minima refined.
        dt: sampling period in seconds of the sampled check and of the plan's clearance profile.
        max_depth: how many via points one segment may receive, nested.
        max_shift: largest shift tried, in obstacle radii.
        alternatives: most route alternatives kept per plan (shortest polylines first).
    """

    mode: Mode | None = None
    margin: float | None = None
    shift: Shift = "bisect"
    check: Check = "certified"
    dt: float = 1e-3
    max_depth: int = 4
    max_shift: float = 2.0
    alternatives: int = 16

    def __post_init__(self) -> None:
        if self.mode is not None and self.mode not in ("straight", "smooth"):
            raise ScenarioError(f"mode must be 'straight' or 'smooth', got {self.mode!r}")
        if self.margin is not None and not (math.isfinite(self.margin) and self.margin >= 0):
            raise ScenarioError(f"margin must be finite and >= 0 metres, got {self.margin!r}")
        if self.shift not in SHIFTS:
            raise ScenarioError(f"shift must be one of {', '.join(SHIFTS)}, got {self.shift!r}")
        if self.check not in CHECKS:
            raise ScenarioError(f"check must be one of {', '.join(CHECKS)}, got {self.check!r}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ScenarioError(f"dt must be finite and > 0 seconds, got {self.dt!r}")


@dataclass(frozen=True)
class ViaPoint:
    """A via point inserted around an obstacle.

    Attributes:
        position: ``(x, y)`` in metres, after the shift.
        tangent: the exact tangent-intersection candidate before any shift, metres.
        obstacle: index of the obstacle it goes around.
        segment: index of the scenario segment it was inserted into.
        side: +1 left of the segment's direction, -1 right.
    """

    position: tuple[float, float]
    tangent: tuple[float, float]
    obstacle: int
    segment: int
    side: int


@dataclass(frozen=True)
class Plan:
    """A planned trajectory and how it was found.

    Attributes:
        scenario: the scenario planned.
        mode, margin, shift_strategy: the options in force.
        knots: ``(m, 2)`` all knot positions in time order, via points included, metres.
        knot_is_via: ``(m,)`` True where a knot is an inserted via point.
        derivatives: ``(n - 1, m, 2)`` derivatives at the knots from velocity upwards.
        trajectory: the piecewise polynomial.
        via_points: the inserted via points, in time order.
        arm: the arm, or None for a point end-effector.
        elbow: the elbow sign held throughout, or None.
        profile: clearance sampled every ``dt`` seconds.
        min_clearance: the smallest clearance found, metres: the sampled minimum refined by the
            golden-section search (sampled check) or by the certification's own samples (an
            upper bound on the true minimum, <= the profile's sampled minimum).
        min_clearance_time: when it occurs, seconds.
        min_clearance_body: which body, and ``min_clearance_obstacle`` which obstacle.
        check: how "clear" was decided, ``"certified"`` or ``"sampled"``.
        certified_min_clearance: with ``check="certified"``, a lower bound in metres on the
            clearance over the whole continuous trajectory (:mod:`arm_plan.certify`); else None.
        shift: the common outward shift of the via points, metres.
        shift_iterations: shifts tried before the chosen one (seed steps plus bisections).
        evaluations: trajectories checked in total, all candidates included.
        queries: pair distance queries used in total.
        rejected: one line for every candidate that failed, with the reason.
    """

    scenario: Scenario
    mode: Mode
    margin: float
    shift_strategy: Shift
    knots: FloatArray
    knot_is_via: NDArray[np.bool_]
    derivatives: FloatArray
    trajectory: Trajectory
    via_points: tuple[ViaPoint, ...]
    arm: Arm | None
    elbow: int | None
    profile: ClearanceProfile
    min_clearance: float
    min_clearance_time: float | None
    min_clearance_body: str | None
    min_clearance_obstacle: int | None
    check: Check
    certified_min_clearance: float | None
    shift: float
    shift_iterations: int
    evaluations: int
    queries: int
    rejected: tuple[str, ...] = field(default=())

    @property
    def velocities(self) -> FloatArray:
        """``(m, 2)`` velocities at the knots in m/s."""
        return knot_velocities(self.derivatives)

    @property
    def path_length(self) -> float:
        """Arc length of the tip's path over the whole trajectory, metres."""
        return self.trajectory.arc_length()

    @property
    def is_clear(self) -> bool:
        """True when the clearance that decided the plan exceeds the margin (certified or sampled)."""
        deciding = self.min_clearance if self.certified_min_clearance is None else self.certified_min_clearance
        return deciding > self.margin


# ---------------------------------------------------------------------------------------------
# Knots, derivatives and the trajectory through them


def knot_velocities(derivatives: FloatArray) -> FloatArray:
    """``(m, 2)`` knot velocities from ``(n - 1, m, 2)`` knot derivatives; zeros when P = 1 matches none."""
    return derivatives[0] if derivatives.shape[0] else np.zeros(derivatives.shape[1:])


def knot_derivatives(
    positions: FloatArray,
    durations: FloatArray,
    fixed: Sequence[Sequence[tuple[float, float] | None]],
    matched: int,
    mode: Mode,
) -> FloatArray:
    """Derivatives ``(matched - 1, m, 2)`` at the knots, velocity first.

    Args:
        positions: ``(m, 2)`` knot positions, metres.
        durations: ``(m - 1,)`` segment durations, seconds.
        fixed: per knot, the prescribed derivatives (velocity first); None where not given.
        matched: derivatives matched per knot, position included, ``(P + 1) / 2``.
        mode: ``"straight"`` sets adjustable velocities to zero; ``"smooth"`` to the mean of the
            average velocities ``(p_i - p_{i-1}) / T_{i-1}`` and ``(p_{i+1} - p_i) / T_i``.

    The first and last knots' missing velocities are zero (rest); missing higher derivatives are
    zero everywhere.
    """
    m = positions.shape[0]
    out = np.zeros((matched - 1, m, 2))
    if matched < 2:
        return out
    average = np.diff(positions, axis=0) / durations[:, np.newaxis]
    for i in range(m):
        given = list(fixed[i]) if i < len(fixed) else []
        for order in range(matched - 1):
            value = given[order] if order < len(given) else None
            if value is not None:
                out[order, i] = value
            elif order == 0 and 0 < i < m - 1 and mode == "smooth":
                out[order, i] = (average[i - 1] + average[i]) / 2
    return out


def given_trajectory(scenario: Scenario, mode: Mode | None = None) -> tuple[Trajectory, FloatArray]:
    """The trajectory through the scenario's waypoints as given (no via points), and its derivatives."""
    positions = np.array(scenario.positions, dtype=float)
    durations = np.array(scenario.durations, dtype=float)
    derivatives = knot_derivatives(
        positions, durations, [w.derivatives for w in scenario.waypoints], scenario.matched_derivatives, mode or scenario.mode
    )
    return Trajectory.through(positions, durations, derivatives), derivatives


# ---------------------------------------------------------------------------------------------
# Checks


def _check_waypoints(scenario: Scenario, margin: float, arm: Arm | None) -> None:
    names = _waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        for k, o in enumerate(scenario.obstacles):
            gap = math.hypot(w.position[0] - o.center[0], w.position[1] - o.center[1]) - o.radius
            if gap <= margin:
                raise PlanningError(
                    f"waypoint {names[i]} {_fmt(w.position)} is inside or on obstacle {k} (centre {_fmt(o.center)}, "
                    f"radius {o.radius:g} m, margin {margin:g} m): its clearance is {gap:.6g} m"
                )
    if arm is None:
        return
    base_radius = arm.link_radii[0]
    for k, o in enumerate(scenario.obstacles):
        gap = math.hypot(arm.base[0] - o.center[0], arm.base[1] - o.center[1]) - o.radius - base_radius
        if gap <= margin:
            raise PlanningError(
                f"obstacle {k} (centre {_fmt(o.center)}, radius {o.radius:g} m) covers the arm's base at {_fmt(arm.base)}"
            )


def _waypoint_names(count: int) -> list[str]:
    return [chr(ord("A") + i) if i < 26 else f"#{i}" for i in range(count)]


def _fmt(p: Sequence[float] | FloatArray) -> str:
    return f"({p[0]:.6g}, {p[1]:.6g})"


def clear_elbows(engine: ClearanceEngine, point: Sequence[float], margin: float) -> dict[int, str | None]:
    """For each elbow sign, None if the arm is clear with the tip at ``point``, else why not."""
    out: dict[int, str | None] = {}
    for elbow in (1, -1):
        try:
            d = engine.at_points(point, elbow)[1][0]
        except UnreachableError as exc:
            out[elbow] = str(exc)
            continue
        if d.size and d.min() <= margin:
            b, o = np.unravel_index(int(np.argmin(d)), d.shape)
            out[elbow] = f"{engine.bodies[b]} is {d[b, o]:.6g} m from obstacle {o}"
        else:
            out[elbow] = None
    return out


def _allowed_elbows(scenario: Scenario, engine: ClearanceEngine, margin: float) -> list[int]:
    names = _waypoint_names(len(scenario.waypoints))
    allowed = {1, -1}
    reasons: dict[int, str] = {}
    for i, w in enumerate(scenario.waypoints):
        status = clear_elbows(engine, w.position, margin)
        ok = {e for e, why in status.items() if why is None}
        if not ok:
            detail = "; ".join(f"elbow {e:+d}: {why}" for e, why in status.items())
            raise PlanningError(f"no elbow is clear at waypoint {names[i]} {_fmt(w.position)}: {detail}")
        for e in allowed - ok:
            reasons.setdefault(e, f"not clear at waypoint {names[i]} {_fmt(w.position)} ({status[e]})")
        allowed &= ok
    if not allowed:
        raise PlanningError("no single elbow is clear at every waypoint: " + "; ".join(f"elbow {e:+d} {r}" for e, r in sorted(reasons.items())))
    return sorted(allowed, reverse=True)


# ---------------------------------------------------------------------------------------------
# Routing


@dataclass(frozen=True)
class _Route:
    """Via points of one alternative, each as (position, obstacle, segment, side)."""

    vias: tuple[tuple[tuple[float, float], int, int, int], ...]


#: A straight segment passing within this of an obstacle's (inflated) circle counts as tangent, not
#: blocked: tangent lines built by construction touch their circle up to rounding. The shift makes
#: the plan strictly clear afterwards.
TANGENT_TOLERANCE = 1e-9


def _blockers(a: FloatArray, b: FloatArray, obstacles: Sequence[Obstacle], inflation: float) -> list[int]:
    return [k for k, o in enumerate(obstacles) if segment_blocked(a, b, o.center, o.radius + inflation - TANGENT_TOLERANCE)]


def _inside_any(p: FloatArray, obstacles: Sequence[Obstacle], inflation: float) -> int | None:
    for k, o in enumerate(obstacles):
        if math.hypot(p[0] - o.center[0], p[1] - o.center[1]) <= o.radius + inflation:
            return k
    return None


def _route_segment(
    a: FloatArray,
    b: FloatArray,
    segment: int,
    obstacles: Sequence[Obstacle],
    inflation: float,
    depth: int,
    options: PlanOptions,
    failures: list[str],
) -> list[list[tuple[tuple[float, float], int, int, int]]]:
    """Alternatives (lists of via points) for the straight segment a→b; dead ends go to ``failures``.

    The routing is greedy: a blocked segment goes around the blocking obstacle nearest its start,
    on either side, and both new segments are routed again. A branch that needs more than
    ``max_depth`` nested via points is dropped.
    """
    blockers = _blockers(a, b, obstacles, inflation)
    if not blockers:
        return [[]]
    if depth >= options.max_depth:
        failures.append(f"more than {options.max_depth} nested via points would be needed near obstacles {blockers}")
        return []
    direction = b - a
    first = min(blockers, key=lambda k: float(np.dot(np.asarray(obstacles[k].center) - a, direction)))
    o = obstacles[first]
    alternatives = []
    for side, candidate in via_candidates(a, b, o.center, o.radius + inflation).items():
        if candidate is None:
            failures.append(f"around obstacle {first} on the {_side_name(side)}: the tangents are parallel")
            continue
        inside = _inside_any(candidate, obstacles, inflation)
        if inside is not None:
            failures.append(f"around obstacle {first} on the {_side_name(side)}: the via point {_fmt(candidate)} "
                            f"falls inside obstacle {inside}")
            continue
        via = ((float(candidate[0]), float(candidate[1])), first, segment, side)
        for left in _route_segment(a, candidate, segment, obstacles, inflation, depth + 1, options, failures):
            for right in _route_segment(candidate, b, segment, obstacles, inflation, depth + 1, options, failures):
                alternatives.append(left + [via] + right)
    # Keep the branching bounded: only the shortest few alternatives go up a level.
    alternatives.sort(key=lambda vias: _polyline_length([a, *(v[0] for v in vias), b]))
    return alternatives[: options.alternatives]


def _side_name(side: int) -> str:
    return "left" if side > 0 else "right"


def _polyline_length(points: Sequence[Sequence[float] | FloatArray]) -> float:
    p = np.asarray(points, dtype=float)
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T)))


def _routes(scenario: Scenario, inflation: float, options: PlanOptions) -> list[_Route]:
    positions = [np.asarray(p, dtype=float) for p in scenario.positions]
    per_segment = []
    names = _waypoint_names(len(positions))
    for k in range(len(positions) - 1):
        failures: list[str] = []
        alternatives = _route_segment(positions[k], positions[k + 1], k, scenario.obstacles, inflation, 0, options, failures)
        if not alternatives:
            raise PlanningError(
                f"the obstacles leave no gap for segment {names[k]}{names[k + 1]}: " + "; ".join(dict.fromkeys(failures))
            )
        per_segment.append(alternatives)
    routes = []
    for combination in itertools.product(*per_segment):
        vias = tuple(v for part in combination for v in part)
        routes.append(_Route(vias))

    routes.sort(key=lambda route: _polyline_length(_ordered_points(scenario, route.vias)))
    return routes[: options.alternatives]


def _ordered_points(scenario: Scenario, vias: Sequence[tuple[tuple[float, float], int, int, int]]) -> list[tuple[float, float]]:
    points: list[tuple[float, float]] = []
    for k, w in enumerate(scenario.waypoints):
        points.append(w.position)
        points.extend(v[0] for v in vias if v[2] == k)
    return points


# ---------------------------------------------------------------------------------------------
# Evaluation of one candidate at one shift


@dataclass(frozen=True)
class _Candidate:
    knots: FloatArray
    is_via: NDArray[np.bool_]
    durations: FloatArray
    derivatives: FloatArray
    trajectory: Trajectory
    vias: tuple[ViaPoint, ...]


def _build(scenario: Scenario, route: _Route, shift: float, mode: Mode) -> _Candidate:
    positions: list[tuple[float, float]] = []
    fixed: list[tuple[tuple[float, float] | None, ...]] = []
    is_via: list[bool] = []
    durations: list[float] = []
    vias: list[ViaPoint] = []
    for k, w in enumerate(scenario.waypoints):
        positions.append(w.position)
        fixed.append(w.derivatives)
        is_via.append(False)
        if k == len(scenario.waypoints) - 1:
            break
        inserted = []
        for position, obstacle, segment, side in route.vias:
            if segment != k:
                continue
            o = scenario.obstacles[obstacle]
            ray = np.asarray(position) - np.asarray(o.center)
            distance = float(np.hypot(*ray))
            moved = np.asarray(o.center) + ray / distance * (distance + shift)
            inserted.append((float(moved[0]), float(moved[1])))
            vias.append(ViaPoint((float(moved[0]), float(moved[1])), position, obstacle, segment, side))
        chain = [w.position, *inserted, scenario.waypoints[k + 1].position]
        lengths = np.hypot(*np.diff(np.asarray(chain), axis=0).T)
        durations.extend((scenario.durations[k] * lengths / lengths.sum()).tolist())
        for p in inserted:
            positions.append(p)
            fixed.append(())
            is_via.append(True)
    knots = np.asarray(positions, dtype=float)
    t = np.asarray(durations, dtype=float)
    derivatives = knot_derivatives(knots, t, fixed, scenario.matched_derivatives, mode)
    return _Candidate(knots, np.asarray(is_via), t, derivatives, Trajectory.through(knots, t, derivatives), tuple(vias))


@dataclass(frozen=True)
class _Check:
    profile: ClearanceProfile
    minimum: float
    time: float | None
    body: str | None
    obstacle: int | None


def check_trajectory(engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None, dt: float) -> _Check:
    """Sampled clearance profile with every local minimum refined between its neighbouring samples.

    Returns the profile and the refined minimum (metres) with its time, body and obstacle.

    Raises:
        UnreachableError: a sample (or a refinement point) is out of the arm's reach.
    """
    profile = engine.profile(trajectory, dt, elbow)
    worst = profile.worst
    if worst is None:
        return _Check(profile, math.inf, None, None, None)
    c = profile.clearances.reshape(profile.times.size, -1)  # (n, pairs)
    # Local minima of each pair's samples that could dip to the current minimum between their
    # neighbours: the dip below a sample is at most about the largest change between samples.
    inner = (c[1:-1] < c[:-2]) & (c[1:-1] <= c[2:])
    if c.shape[0] > 1:
        step = np.max(np.abs(np.diff(c, axis=0)), axis=0)
        inner &= c[1:-1] - 2 * step <= max(worst.clearance, 0.0)
    rows, pairs = np.nonzero(inner)
    best = (worst.clearance, worst.time, worst.body, worst.obstacle)
    if rows.size:
        values, times = _golden_minima(engine, trajectory, elbow, pairs, profile.times[rows], profile.times[rows + 2])
        k = int(np.argmin(values))
        if values[k] < best[0]:
            b, o = np.unravel_index(int(pairs[k]), profile.clearances.shape[1:])
            best = (float(values[k]), float(times[k]), profile.bodies[int(b)], int(o))
    return _Check(profile, best[0], best[1], best[2], best[3])


def _golden_minima(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: int | None,
    pairs: NDArray[np.intp],
    lo: FloatArray,
    hi: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Golden-section searches, all brackets at once, of pair ``pairs[j]``'s clearance on
    ``[lo[j], hi[j]]`` down to 1e-9 s. Returns the minima (metres) and their times (seconds)."""
    ratio = (math.sqrt(5) - 1) / 2
    index = np.arange(pairs.size)

    def value(times: FloatArray) -> FloatArray:
        d = engine.at_points(trajectory.position(times), elbow, times)[1].reshape(times.size, -1)
        return d[index, pairs]

    lo, hi = lo.copy(), hi.copy()
    x1, x2 = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    f1, f2 = value(x1), value(x2)
    steps = int(np.ceil(np.log(max(float(np.max(hi - lo)), 1e-9) / 1e-9) / -np.log(ratio)))
    for _ in range(steps):
        left = f1 <= f2
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        new_x1 = np.where(left, hi - ratio * (hi - lo), x2)
        new_x2 = np.where(left, x1, lo + ratio * (hi - lo))
        new_f1 = np.where(left, np.nan, f2)
        new_f2 = np.where(left, f1, np.nan)
        probe = np.where(left, new_x1, new_x2)
        f_probe = value(probe)
        x1, x2 = new_x1, new_x2
        f1 = np.where(left, f_probe, new_f1)
        f2 = np.where(left, new_f2, f_probe)
    take_first = f1 <= f2
    return np.where(take_first, f1, f2), np.where(take_first, x1, x2)


# ---------------------------------------------------------------------------------------------
# Shift search


@dataclass
class _Search:
    evaluations: int = 0


@dataclass(frozen=True)
class _Verdict:
    """Whether a trajectory is clear, and the clearance that decided it (metres), with where."""

    clear: bool
    minimum: float
    time: float | None
    body: str | None
    obstacle: int | None

    def reason(self) -> str:
        return f"{self.body} is {self.minimum:.6g} m from obstacle {self.obstacle} at t = {self.time:.6g} s"


Judge = Callable[[Trajectory], _Verdict]


def _sampled_judge(engine: ClearanceEngine, elbow: int | None, dt: float, margin: float) -> Judge:
    def judge(trajectory: Trajectory) -> _Verdict:
        check = check_trajectory(engine, trajectory, elbow, dt)
        return _Verdict(check.minimum > margin, check.minimum, check.time, check.body, check.obstacle)

    return judge


def _certified_judge(engine: ClearanceEngine, elbow: int | None, margin: float) -> Judge:
    def judge(trajectory: Trajectory) -> _Verdict:
        result = certify(engine, trajectory, elbow, margin, min_interval=SEARCH_MIN_INTERVAL)
        if result.is_clear:
            return _Verdict(True, result.lower_bound, result.worst_interval[0], None, None)
        return _Verdict(False, result.sampled_min, result.sampled_min_time, result.sampled_min_body, result.sampled_min_obstacle)

    return judge


def _search_shift(
    scenario: Scenario,
    route: _Route,
    engine: ClearanceEngine,
    elbow: int | None,
    options: PlanOptions,
    mode: Mode,
    margin: float,
    counter: _Search,
) -> tuple[float, int, _Candidate] | str:
    """Smallest clear shift for one candidate route; a string says why there is none.

    ``check="certified"``: each shift is judged by :func:`arm_plan.certify.certify`, splitting
    intervals down to ``SEARCH_MIN_INTERVAL`` (an interval still undecided then counts as not
    clear, so the search errs outward).
    ``check="sampled"``: the search samples every ``COARSE_FACTOR * dt`` seconds (local minima
    refined, so grazing contacts are still found) and the shift it returns is checked again at
    ``dt``; only if that fails is the search repeated at ``dt``.
    """
    if options.check == "certified":
        return _search_shift_with(scenario, route, options, mode, counter, _certified_judge(engine, elbow, margin))
    coarse = _search_shift_with(
        scenario, route, options, mode, counter, _sampled_judge(engine, elbow, COARSE_FACTOR * options.dt, margin)
    )
    if isinstance(coarse, str):
        return coarse
    fine = _sampled_judge(engine, elbow, options.dt, margin)
    counter.evaluations += 1
    try:
        if fine(coarse[2].trajectory).clear:
            return coarse
    except UnreachableError as exc:
        return str(exc)
    return _search_shift_with(scenario, route, options, mode, counter, fine)


def _search_shift_with(
    scenario: Scenario,
    route: _Route,
    options: PlanOptions,
    mode: Mode,
    counter: _Search,
    judge: Judge,
) -> tuple[float, int, _Candidate] | str:
    radii = [scenario.obstacles[v[1]].radius for v in route.vias]
    step = SEED_FRACTION * min(radii) if radii else 0.0
    max_steps = int(round(options.max_shift / SEED_FRACTION)) if radii else 0

    def attempt(shift: float) -> tuple[_Candidate, _Verdict] | str:
        counter.evaluations += 1
        candidate = _build(scenario, route, shift, mode)
        try:
            return candidate, judge(candidate.trajectory)
        except UnreachableError as exc:
            return str(exc)

    last_reason = ""
    for n in range(max_steps + 1):
        result = attempt(n * step)
        if isinstance(result, str):
            return f"after a shift of {n * step:.6g} m: {result}"
        candidate, verdict = result
        if verdict.clear:
            iterations = n
            if options.shift == "bisect" and n > 0:
                lo, hi, best = (n - 1) * step, n * step, candidate
                while hi - lo > BISECT_TOLERANCE:
                    mid = (lo + hi) / 2
                    iterations += 1
                    trial = attempt(mid)
                    if not isinstance(trial, str) and trial[1].clear:
                        hi, best = mid, trial[0]
                    else:
                        lo = mid
                return hi, iterations, best
            return n * step, iterations, candidate
        last_reason = verdict.reason()
        if not radii:
            break
    if not radii:
        return f"no obstacle blocks the tip's straight path, yet {last_reason}; no via point to move"
    return f"still not clear after shifting {max_steps * step:.6g} m ({options.max_shift:g} radii): {last_reason}"


def _final_check(
    engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None, options: PlanOptions, margin: float
) -> tuple[_Check, Certification | None]:
    """The plan's profile at ``dt`` and its smallest clearance; with certification, the tight bound.

    With ``check="certified"`` the certification's own samples, dense where the clearance is
    smallest, stand in for the golden-section refinement of the sampled minimum.
    """
    if options.check == "sampled":
        return check_trajectory(engine, trajectory, elbow, options.dt), None
    profile = engine.profile(trajectory, options.dt, elbow)
    certified = certify(engine, trajectory, elbow, margin, tightness=CERTIFIED_TIGHTNESS)
    worst = profile.worst
    if worst is None:
        return _Check(profile, math.inf, None, None, None), certified
    if certified.sampled_min < worst.clearance:
        return _Check(profile, certified.sampled_min, certified.sampled_min_time, certified.sampled_min_body,
                      certified.sampled_min_obstacle), certified
    return _Check(profile, worst.clearance, worst.time, worst.body, worst.obstacle), certified


# ---------------------------------------------------------------------------------------------
# Entry point


def plan(scenario: Scenario, arm: Arm | None = None, options: PlanOptions | None = None) -> Plan:
    """Plan the scenario: via points around obstacles, shortest clear trajectory.

    Args:
        scenario: waypoints, durations, obstacles, order, mode and margin.
        arm: the arm whose tip follows the trajectory and whose links must stay clear; None for a
            point end-effector (only the tip is checked).
        options: overrides and search settings; the default plans with the scenario's settings.

    Raises:
        PlanningError: no feasible plan, with the reason (which check failed where).
        UnreachableError: a waypoint is out of the arm's reach.
    """
    options = options or PlanOptions()
    mode: Mode = options.mode or scenario.mode
    margin = scenario.margin if options.margin is None else options.margin
    _check_waypoints(scenario, margin, arm)
    engine = ClearanceEngine(scenario.obstacles, arm)
    names = _waypoint_names(len(scenario.waypoints))
    if arm is not None:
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
        elbows: list[int | None] = list(_allowed_elbows(scenario, engine, margin))
    else:
        elbows = [None]
    routes = _routes(scenario, margin, options)
    counter = _Search()
    rejected: list[str] = []
    found: list[tuple[float, str, int | None, float, int, _Candidate]] = []
    for elbow in elbows:
        for route in routes:
            label = _label(route, elbow)
            if arm is not None:
                blocked = [(v[0], why) for v in route.vias if (why := clear_elbows(engine, v[0], margin)[elbow])]
                if blocked:
                    rejected.append(f"{label}: elbow {elbow:+d} is not clear at the via point {_fmt(blocked[0][0])} ({blocked[0][1]})")
                    continue
            outcome = _search_shift(scenario, route, engine, elbow, options, mode, margin, counter)
            if isinstance(outcome, str):
                rejected.append(f"{label}: {outcome}")
                continue
            shift, iterations, candidate = outcome
            found.append((candidate.trajectory.arc_length(), label, elbow, shift, iterations, candidate))
    if not found:
        raise PlanningError("no feasible plan: " + "; ".join(rejected))
    found.sort(key=lambda item: item[0])
    _, _, elbow, shift, iterations, candidate = found[0]
    others = [f"{label}: clear but longer ({length:.6f} m)" for length, label, *_ in found[1:]]
    # Only the winner gets the full profile and the tight certified bound.
    check, certified = _final_check(engine, candidate.trajectory, elbow, options, margin)
    return Plan(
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
        elbow=elbow,
        profile=check.profile,
        min_clearance=check.minimum,
        min_clearance_time=check.time,
        min_clearance_body=check.body,
        min_clearance_obstacle=check.obstacle,
        check=options.check,
        certified_min_clearance=None if certified is None else certified.lower_bound,
        shift=shift,
        shift_iterations=iterations,
        evaluations=counter.evaluations,
        queries=engine.queries,
        rejected=tuple(rejected + others),
    )


def _label(route: _Route, elbow: int | None) -> str:
    sides = ", ".join(f"{_side_name(v[3])} of obstacle {v[1]}" for v in route.vias) or "no via point"
    return f"[{sides}{'' if elbow is None else f'; elbow {elbow:+d}'}]"
