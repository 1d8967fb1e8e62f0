"""``--retime uniform``: every segment duration multiplied by one factor k, the smallest that meets
every limit.

Re-planning through the same knots with durations k T gives exactly :math:`p(t/k)` when every
adjustable knot derivative scales like :math:`k^{-j}`: straight mode's zeros and smooth mode's mean
of average velocities do; prescribed non-zero waypoint derivatives do not (the path then changes
and is re-certified, :func:`certified_plan`). Along a time-scaled path :math:`\\dot q \\propto 1/k`,
:math:`\\ddot q \\propto 1/k^2` and :math:`\\tau = (M(q)q'' + C(q, q')q')/k^2 + g(q)`: with
:math:`x = 1/k^2` every :math:`|\\tau_j|` is the maximum over the path of :math:`|a(s) x + g(s)|`,
convex in x, so the set of x meeting every limit is an interval :math:`[0, x^*]` (empty when
gravity alone, x = 0, exceeds an effort limit: :class:`~arm_plan.retime.problem.RetimeError`). k is
bracketed around the guess from the velocity and acceleration peaks (:func:`scale_guess`), then
bisected on the true (refined) peaks until the bracket is 1e-10 relative
(:func:`smallest_feasible`); the feasible end is kept, so the binding limit is met to that
tolerance from below.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from arm_plan.clearance.certify import certify
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.dynamics.peaks import JointProfile
from arm_plan.dynamics.tip_peaks import TipProfile
from arm_plan.errors import UnreachableError
from arm_plan.planner import Plan
from arm_plan.retime.problem import CERTIFIED_TIGHTNESS, MAX_PROFILE_SAMPLES, Problem, RetimeError, RetimeInputError, worst_ratio
from arm_plan.types import FloatArray

__all__ = ["UNIFORM_TOLERANCE", "certified_plan", "scale_guess", "scale_search", "smallest_feasible", "uniform_scale"]

#: Relative width at which the uniform bisection stops.
UNIFORM_TOLERANCE = 1e-10


def scale_guess(joints: JointProfile | None, tip: TipProfile | None) -> float:
    """The time scale that would bring every peak to its limit if the path were only time-scaled:
    speeds scale by 1/k, accelerations and inertial torques by 1/k^2."""
    guesses = [1e-12]
    if joints is not None:
        ratios = np.nan_to_num(joints.ratios, nan=0.0)
        guesses += [float(ratios[0].max()), math.sqrt(float(ratios[1].max())), math.sqrt(float(ratios[2].max()))]
    if tip is not None:
        speed, acceleration = np.nan_to_num(tip.ratios, nan=0.0, posinf=1e12)
        guesses += [float(speed), math.sqrt(float(acceleration))]
    return max(guesses)


def smallest_feasible(ratio: Callable[[float], float], lo: float, r_lo: float, hi: float, r_hi: float, tol: float) -> float:
    """Smallest value in ``[lo, hi]`` with ``ratio(value) <= 1``, to ``tol`` relative, keeping the feasible end.

    ``ratio(lo) > 1 >= ratio(hi)``. Each step takes the secant root in x = 1/value^2 (acceleration
    and inertial-torque ratios are linear in it for a time scaling) and probes just either side of
    it; a step that does not halve the bracket is followed by a plain bisection.
    """
    secant = True
    while hi / lo - 1 > tol:
        width = hi - lo
        guess = math.sqrt(lo * hi)
        if secant and math.isfinite(r_lo):
            x_lo, x_hi = lo**-2, hi**-2
            x = x_hi + (x_lo - x_hi) * (1 - r_hi) / (r_lo - r_hi) if r_lo > r_hi else 0.0
            if x > 0:
                guess = min(max(x**-0.5, lo + 1e-3 * width), hi - 1e-3 * width)
        probes = [min(guess * (1 + tol / 3), hi), max(guess * (1 - tol / 3), lo)] if secant else [guess]
        for probe in probes:
            if not lo < probe < hi:
                continue
            r = ratio(probe)
            if r <= 1.0:
                hi, r_hi = probe, r
            else:
                lo, r_lo = probe, r
                break
        secant = hi - lo <= width / 2 or not secant
    return hi


def uniform_scale(problem: Problem, durations: FloatArray) -> float:
    """The smallest k at which every peak of the trajectory with durations k T is within its limit."""
    return scale_search(lambda k: problem.ratios(problem.trajectory(k * durations)[0]))


def scale_search(profiles: Callable[[float], tuple[JointProfile | None, TipProfile | None]]) -> float:
    """The smallest k at which every peak of the motion ``profiles(k)`` measures is within its limit
    (module docstring); ``profiles(1.0)`` is the motion as planned."""
    first, first_tip = profiles(1.0)
    if first is not None and first.singular_time is not None:
        raise RetimeError(f"no timing helps: the arm is singular (stretched or folded) at t = {first.singular_time:.6g} s")
    guess = scale_guess(first, first_tip)

    def ratio(k: float) -> float:
        return worst_ratio(*profiles(k))

    step = 1.0 + 1e-6
    r_guess = ratio(guess)
    if r_guess <= 1.0:
        hi, r_hi, lo = guess, r_guess, guess / step
        while (r_lo := ratio(lo)) <= 1.0:
            hi, r_hi, lo, step = lo, r_lo, lo / step, step * step
            if lo < 1e-12:
                raise RetimeInputError("--retime: no limit binds at any speed (torques are 0 and only effort is limited)")
    else:
        lo, r_lo, hi = guess, r_guess, guess * step
        while (r_hi := ratio(hi)) > 1.0:
            lo, r_lo, hi, step = hi, r_hi, hi * step, step * step
            if hi > 1e12:
                worst = None if first is None else first.worst
                name = "" if first is None or worst is None else f" ({first.names[worst[1]]} {worst[0]})"
                raise RetimeError(f"no time scale up to 1e12 meets the limits{name}")
    return smallest_feasible(ratio, lo, r_lo, hi, r_hi, UNIFORM_TOLERANCE)


def _field_names(plan: Plan) -> set[str]:
    return {f.name for f in dataclasses.fields(plan)}


def certified_plan(problem: Problem, durations: FloatArray) -> Plan | str:
    """The plan re-planned with ``durations``, certified; or why it is not clear."""
    plan = problem.plan
    trajectory, derivatives = problem.trajectory(durations)
    engine = ClearanceEngine(plan.scenario.obstacles, plan.arm)
    try:
        certification = certify(engine, trajectory, plan.elbow, plan.margin, tightness=CERTIFIED_TIGHTNESS)
        dt = max(plan.profile_dt, trajectory.duration / MAX_PROFILE_SAMPLES)
        profile = engine.profile(trajectory, dt, plan.elbow)
    except UnreachableError as exc:
        return str(exc)
    if not certification.is_clear:
        return (
            f"certification {certification.status}: {certification.sampled_min_body} is {certification.sampled_min:.6g} m "
            f"from obstacle {certification.sampled_min_obstacle} at t = {certification.sampled_min_time:.6g} s"
        )
    worst = profile.worst
    if worst is not None and certification.sampled_min < worst.clearance and certification.sampled_min_body is not None:
        time = certification.sampled_min_time
        point = trajectory.position(time)
        worst = Worst(
            time,
            certification.sampled_min_body,
            int(certification.sampled_min_obstacle or 0),
            certification.sampled_min,
            (float(point[0]), float(point[1])),
        )
    values: dict[str, object] = {
        "trajectory": trajectory,
        "derivatives": derivatives,
        "profile_dt": dt,
        "check": "certified",
        "certified_min_clearance": certification.lower_bound,
        "worst": worst,
    }
    if worst is not None:  # a Plan that stores the minimum as separate fields rather than one Worst
        values.update(
            {
                "min_clearance": worst.clearance,
                "min_clearance_time": worst.time,
                "min_clearance_body": worst.body,
                "min_clearance_obstacle": worst.obstacle,
            }
        )
    names = _field_names(plan)
    new = dataclasses.replace(plan, **{k: v for k, v in values.items() if k in names})  # type: ignore[arg-type]
    new.keep_profile(profile)
    return new
