"""Checks: waypoints and the arm's base against obstacles, elbow signs, and a trajectory's sampled clearance.

- A waypoint inside or on an obstacle inflated by the margin, or out of the arm's reach, has no
  plan. With an arm, the engine's clearances of every body at the waypoints decide the rest: a
  body fixed to the world (a base body) or a body about the base joint's axis that an obstacle
  covers rules out every plan, and an elbow sign is allowed only when every body is clear at
  every waypoint. Each of these failures is a proof, and its message says "no plan can exist".
- **Sampled check** (:func:`check_trajectory`): clearances every ``dt`` seconds, and every local
  minimum that could be the worst refined by a golden-section search between its neighbouring
  samples, so a tangent that touches an obstacle between two samples is still seen.

The certified check and the judges that decide "clear" with one or the other are in :mod:`.judges`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine, ClearanceProfile, Worst
from arm_plan.errors import PlanningError, UnreachableError
from arm_plan.planner.messages import fmt, waypoint_names
from arm_plan.planner.outcome import Rejection
from arm_plan.scenario import Scenario
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm

__all__ = [
    "ELBOWS",
    "NO_PLAN",
    "allowed_elbows",
    "check_base",
    "check_reach",
    "check_trajectory",
    "check_waypoints",
    "clear_elbows",
]

#: Both elbow signs, +1 first.
ELBOWS: tuple[ElbowSign, ElbowSign] = (1, -1)
#: What every proof that no plan exists says first.
NO_PLAN = "no plan can exist"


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
                    f"{NO_PLAN}: waypoint {names[i]} {fmt(w.position)} is inside or on obstacle {k} ({o.describe()}, "
                    f"margin {margin:g} m): its clearance is {gap:.6g} m"
                )


def check_reach(scenario: Scenario, arm: Arm) -> None:
    """Every waypoint within the arm's reach with either elbow (joint limits may favour one).

    Raises:
        UnreachableError: naming the waypoint.
    """
    names = waypoint_names(len(scenario.waypoints))
    for i, w in enumerate(scenario.waypoints):
        failures = []
        for elbow in ELBOWS:
            try:
                arm.inverse_kinematics(np.asarray(w.position), elbow)
                break
            except UnreachableError as exc:
                failures.append(exc)
        if len(failures) == 2:
            raise UnreachableError(f"{NO_PLAN}: waypoint {names[i]}: {failures[0]}", None, w.position)


def check_base(scenario: Scenario, engine: ClearanceEngine, arm: Arm, margin: float) -> None:
    """No obstacle covers the arm's base: a base body (fixed to the world), or a body turning about
    the base joint when the obstacle covers that joint's axis (then no joint angle frees it).

    The clearances come from the engine with the tip at the first waypoint, either elbow.

    Raises:
        PlanningError: naming the obstacle and the body.
    """
    joints = engine.body_joints
    point = scenario.waypoints[0].position
    distances: list[FloatArray] = []
    for elbow in ELBOWS:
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
                        f"{NO_PLAN}: obstacle {k} ({o.describe()}) covers {name} ({where}): "
                        f"{name} is {d[b, k]:.6g} m from obstacle {k} in every configuration"
                    )


def clear_elbows(engine: ClearanceEngine, point: Sequence[float], margin: float) -> dict[ElbowSign, Rejection | None]:
    """For each elbow sign, None if the arm is clear with the tip at ``point`` (metres), else why not
    (naming the body; no :class:`~arm_plan.clearance.profile.Worst`: a lone point has no time)."""
    out: dict[ElbowSign, Rejection | None] = {}
    for elbow in ELBOWS:
        try:
            d = engine.at_points(point, elbow)[1][0]
        except UnreachableError as exc:
            out[elbow] = Rejection(str(exc))
            continue
        if d.size and d.min() <= margin:
            b, o = np.unravel_index(int(np.argmin(d)), d.shape)
            out[elbow] = Rejection(f"{engine.bodies[b]} is {d[b, o]:.6g} m from obstacle {o}")
        else:
            out[elbow] = None
    return out


def allowed_elbows(scenario: Scenario, engine: ClearanceEngine, margin: float) -> list[ElbowSign]:
    """The elbow signs clear at every waypoint, +1 first.

    Raises:
        PlanningError: no elbow at some waypoint, or no single elbow at all of them.
    """
    names = waypoint_names(len(scenario.waypoints))
    allowed: set[ElbowSign] = set(ELBOWS)
    reasons: dict[ElbowSign, str] = {}
    for i, w in enumerate(scenario.waypoints):
        status = clear_elbows(engine, w.position, margin)
        ok: set[ElbowSign] = {e for e in ELBOWS if status[e] is None}
        if not ok:
            detail = "; ".join(f"elbow {e:+d}: {why.reason}" for e, why in status.items() if why is not None)
            raise PlanningError(f"{NO_PLAN}: no elbow is clear at waypoint {names[i]} {fmt(w.position)}: {detail}")
        for e in allowed - ok:
            why = status[e]
            reasons.setdefault(e, f"not clear at waypoint {names[i]} {fmt(w.position)} ({why.reason if why else ''})")
        allowed &= ok
    if not allowed:
        detail = "; ".join(f"elbow {e:+d} {r}" for e, r in sorted(reasons.items()))
        raise PlanningError(f"{NO_PLAN} with one elbow sign held throughout: no single elbow is clear at every waypoint: {detail}")
    return sorted(allowed, reverse=True)


def check_trajectory(
    engine: ClearanceEngine, trajectory: Trajectory, elbow: ElbowSign | None, dt: float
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
    elbow: ElbowSign | None,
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
