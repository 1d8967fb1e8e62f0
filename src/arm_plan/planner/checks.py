"""Checks: waypoints and the arm's base against obstacles, elbow signs, and whether a trajectory is clear.

- A waypoint inside or on an obstacle inflated by the margin has no plan. With an arm, the
  engine's clearances of every body at the waypoints decide the rest: a body fixed to the world
  (a base body) or a body about the base joint's axis that an obstacle covers rules out every
  plan, and an elbow sign is allowed only when every body is clear at every waypoint.
- **Sampled check** (:func:`check_trajectory`): clearances every ``dt`` seconds, and every local
  minimum that could be the worst refined by a golden-section search between its neighbouring
  samples, so a tangent that touches an obstacle between two samples is still seen.
- **Certified check**: :func:`arm_plan.clearance.certify.certify`, a lower bound valid between samples,
  after a screen (:mod:`.screen`) that rejects at once what a sample already shows blocked.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.certify import Certification, certify
from arm_plan.clearance.engine import ClearanceEngine, ClearanceProfile, Worst
from arm_plan.errors import PlanningError, UnreachableError
from arm_plan.planner.messages import fmt, waypoint_names
from arm_plan.planner.options import CERTIFIED_TIGHTNESS, SEARCH_MIN_INTERVAL
from arm_plan.planner.screen import screen
from arm_plan.planner.verdict import Verdict
from arm_plan.scenario import Scenario
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = [
    "Judge",
    "allowed_elbows",
    "certified_judge",
    "check_base",
    "check_trajectory",
    "check_waypoints",
    "clear_elbows",
    "final_check",
    "sampled_judge",
    "screen_judge",
]

FloatArray = NDArray[np.float64]
Judge = Callable[[Trajectory], Verdict]


def check_waypoints(scenario: Scenario, margin: float) -> None:
    """No waypoint inside or on an obstacle inflated by ``margin`` metres.

    Raises:
        PlanningError: naming the waypoint, the obstacle and the clearance.
    """
    names = waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        for k, o in enumerate(scenario.obstacles):
            gap = float(o.signed_distance(w.position))
            if gap <= margin:
                raise PlanningError(
                    f"waypoint {names[i]} {fmt(w.position)} is inside or on obstacle {k} ({o.describe()}, "
                    f"margin {margin:g} m): its clearance is {gap:.6g} m"
                )


def _body_joints(engine: ClearanceEngine) -> tuple[int, ...]:
    joints = getattr(engine, "body_joints", None)
    if joints is not None:
        return tuple(int(j) for j in joints)
    # Older engines: links in order (link 1 about the base joint), then the tip.
    return (*(min(b + 1, 2) for b in range(len(engine.bodies) - 1)), 2)


def check_base(scenario: Scenario, engine: ClearanceEngine, arm: Arm, margin: float) -> None:
    """No obstacle covers the arm's base: a base body (fixed to the world), or a body turning about
    the base joint when the obstacle covers that joint's axis (then no joint angle frees it).

    The clearances come from the engine with the tip at the first waypoint, either elbow.

    Raises:
        PlanningError: naming the obstacle and the body.
    """
    joints = _body_joints(engine)
    point = scenario.waypoints[0].position
    distances: list[FloatArray] = []
    for elbow in (1, -1):
        try:
            distances.append(engine.at_points(point, elbow)[1][0])
        except UnreachableError:
            continue
    if not distances:
        return
    d = np.max(np.stack(distances), axis=0)  # (bodies, obstacles): the better elbow
    base = np.asarray(arm.base, dtype=float)[:2]
    for k, o in enumerate(scenario.obstacles):
        covers_axis = float(o.signed_distance(base)) <= margin
        for b, name in enumerate(engine.bodies):
            if joints[b] == 0 or (joints[b] == 1 and covers_axis):
                if d[b, k] <= margin:
                    where = "a body fixed to the world" if joints[b] == 0 else f"turning about the base joint at {fmt(base)}"
                    raise PlanningError(
                        f"obstacle {k} ({o.describe()}) covers {name} ({where}): "
                        f"{name} is {d[b, k]:.6g} m from obstacle {k} in every configuration"
                    )


def clear_elbows(engine: ClearanceEngine, point: Sequence[float], margin: float) -> dict[int, str | None]:
    """For each elbow sign, None if the arm is clear with the tip at ``point``, else why not (naming the body)."""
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


def allowed_elbows(scenario: Scenario, engine: ClearanceEngine, margin: float) -> list[ElbowSign]:
    """The elbow signs clear at every waypoint, +1 first.

    Raises:
        PlanningError: no elbow at some waypoint, or no single elbow at all of them.
    """
    names = waypoint_names(len(scenario.waypoints))
    allowed: set[ElbowSign] = {1, -1}
    reasons: dict[int, str] = {}
    for i, w in enumerate(scenario.waypoints):
        status = clear_elbows(engine, w.position, margin)
        ok: set[ElbowSign] = {e for e in (1, -1) if status[e] is None}
        if not ok:
            detail = "; ".join(f"elbow {e:+d}: {why}" for e, why in status.items())
            raise PlanningError(f"no elbow is clear at waypoint {names[i]} {fmt(w.position)}: {detail}")
        for e in allowed - ok:
            reasons.setdefault(e, f"not clear at waypoint {names[i]} {fmt(w.position)} ({status[e]})")
        allowed &= ok
    if not allowed:
        detail = "; ".join(f"elbow {e:+d} {r}" for e, r in sorted(reasons.items()))
        raise PlanningError(f"no single elbow is clear at every waypoint: {detail}")
    return sorted(allowed, reverse=True)


def check_trajectory(
    engine: ClearanceEngine, trajectory: Trajectory, elbow: int | None, dt: float
) -> tuple[ClearanceProfile, Worst | None]:
    """Sampled clearance profile every ``dt`` seconds, and its minimum with every local minimum
    refined between its neighbouring samples (None without obstacles).

    Raises:
        UnreachableError: a sample (or a refinement point) is out of the arm's reach.
    """
    profile = engine.profile(trajectory, dt, elbow)
    worst = profile.worst
    if worst is None:
        return profile, None
    c = profile.clearances.reshape(profile.times.size, -1)  # (n, pairs)
    # Local minima of each pair's samples that could dip to the current minimum between their
    # neighbours: the dip below a sample is at most about the largest change between samples.
    inner = (c[1:-1] < c[:-2]) & (c[1:-1] <= c[2:])
    if c.shape[0] > 1:
        step = np.max(np.abs(np.diff(c, axis=0)), axis=0)
        inner &= c[1:-1] - 2 * step <= max(worst.clearance, 0.0)
    rows, pairs = np.nonzero(inner)
    if rows.size:
        values, times = _golden_minima(engine, trajectory, elbow, pairs, profile.times[rows], profile.times[rows + 2])
        k = int(np.argmin(values))
        if values[k] < worst.clearance:
            b, o = np.unravel_index(int(pairs[k]), profile.clearances.shape[1:])
            p = trajectory.position(float(times[k]))
            worst = Worst(float(times[k]), profile.bodies[int(b)], int(o), float(values[k]), (float(p[0]), float(p[1])))
    return profile, worst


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
        return np.asarray(d[index, pairs], dtype=float)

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


def _sampled_worst(result: Certification, trajectory: Trajectory) -> Worst | None:
    sampled = getattr(result, "sampled", None)  # certify's own Worst, when it provides one
    if isinstance(sampled, Worst) or (sampled is None and hasattr(result, "sampled")):
        return sampled
    if result.sampled_min_body is None or result.sampled_min_obstacle is None or not math.isfinite(result.sampled_min):
        return None
    p = trajectory.position(float(result.sampled_min_time))
    return Worst(
        float(result.sampled_min_time),
        result.sampled_min_body,
        int(result.sampled_min_obstacle),
        float(result.sampled_min),
        (float(p[0]), float(p[1])),
    )


def sampled_judge(engine: ClearanceEngine, elbow: int | None, dt: float, margin: float) -> Judge:
    """Clear when the refined sampled minimum exceeds ``margin``."""

    def judge(trajectory: Trajectory) -> Verdict:
        worst = check_trajectory(engine, trajectory, elbow, dt)[1]
        return Verdict(worst is None or worst.clearance > margin, worst)

    return judge


def screen_judge(engine: ClearanceEngine, elbow: int | None, margin: float) -> Judge:
    """Clear when a screen (:func:`.screen.screen`: samples and refined local minima) stays above
    ``margin``: not a proof of "clear", but a value at or below the margin proves "blocked"."""

    def judge(trajectory: Trajectory) -> Verdict:
        worst = screen(engine, trajectory, elbow)
        return Verdict(worst is None or worst.clearance > margin, worst)

    return judge


def certified_judge(engine: ClearanceEngine, elbow: int | None, margin: float) -> Judge:
    """Clear when certification proves the clearance exceeds ``margin`` everywhere; an interval
    still undecided at ``SEARCH_MIN_INTERVAL`` counts as not clear. A screen runs first: when it
    finds a clearance at or below the margin the trajectory is blocked and no certificate is
    computed. The certificate is tight (``CERTIFIED_TIGHTNESS``), so the winner's serves as the
    final check; the verdict keeps the smallest clearance evaluated by either."""

    def judge(trajectory: Trajectory) -> Verdict:
        screened = screen(engine, trajectory, elbow)
        if screened is not None and screened.clearance <= margin:
            return Verdict(False, screened, sampled=screened)
        result = certify(engine, trajectory, elbow, margin, min_interval=SEARCH_MIN_INTERVAL, tightness=CERTIFIED_TIGHTNESS)
        worst = _smaller(_sampled_worst(result, trajectory), screened)
        if result.is_clear:
            deciding = None if worst is None else worst._replace(clearance=float(result.lower_bound))
            return Verdict(True, deciding, result, worst, trajectory)
        return Verdict(False, worst, result, worst, trajectory)

    return judge


def _smaller(first: Worst | None, second: Worst | None) -> Worst | None:
    if first is None or (second is not None and second.clearance < first.clearance):
        return second
    return first


def final_check(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: int | None,
    margin: float,
    certifier: Callable[..., Certification] = certify,
    verdict: Verdict | None = None,
) -> tuple[Worst | None, float]:
    """The smallest clearance found (the smaller of the certification's own samples, dense where
    the clearance is smallest, and a screen's refined minima) and the tight certified bound in
    metres. ``verdict``: a certified judge's verdict on ``trajectory``, whose certificate (when
    computed with ``tightness=CERTIFIED_TIGHTNESS``) and samples are used instead of new ones."""
    certified = None if verdict is None or verdict.trajectory is not trajectory else verdict.certification
    if verdict is not None and certified is not None and certified.tightness == CERTIFIED_TIGHTNESS:
        return verdict.sampled, float(certified.lower_bound)
    certified = certifier(engine, trajectory, elbow, margin, tightness=CERTIFIED_TIGHTNESS)
    worst = _smaller(_sampled_worst(certified, trajectory), screen(engine, trajectory, elbow))
    return worst, float(certified.lower_bound)
