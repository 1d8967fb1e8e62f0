"""Retiming a plan to its joint limits: one time scale (``uniform``), the fastest time law along the
path (``optimal``, :mod:`arm_plan.retime.optimal`), or one duration per segment (``segments``,
deprecated: ``optimal`` is faster on every case measured, ``benchmarks/retime.py``).

**Tip limits.** The scenario's ``tip_speed`` and ``tip_acceleration`` (design.md 9) are kept by
every method together with the joint limits: the ratios searched are the largest of the joints'
and the tip's exact peaks (:mod:`arm_plan.dynamics.tip_peaks`; a tip speed scales like 1/k, its
acceleration like 1/k^2 under a time scaling). A point end-effector retimes to its tip limits
alone; without any it cannot retime (:class:`RetimeInputError`).

**Optimal.** The path is kept and a time law s(t) replaces its timing
(:class:`~arm_plan.trajectory.time_law.TimeLaw`, in ``Plan.time_law``): the set of configurations
is the same, so the certified clearance bound carries over unchanged, and the minimum clearance's
time is mapped to executed time. The plan's profiles are computed on the executed motion.

**Order 1.** Its joint velocities jump at the knots and ends (:class:`~arm_plan.dynamics.peaks.VelocityJump`):
no timing can bound the acceleration or the torque there, so any retime with an acceleration or
effort limit refuses (:class:`RetimeError`, naming the first jump).

**Uniform.** Every duration is multiplied by one factor k. Re-planning through the same knots with
durations k T gives exactly :math:`p(t/k)` when every adjustable knot derivative scales like
:math:`k^{-j}`: straight mode's zeros and smooth mode's mean of average velocities do; prescribed
non-zero waypoint derivatives do not (the path then changes and is re-certified). Along a
time-scaled path :math:`\\dot q \\propto 1/k`, :math:`\\ddot q \\propto 1/k^2` and
:math:`\\tau = (M(q)q'' + C(q, q')q')/k^2 + g(q)`: with :math:`x = 1/k^2` every
:math:`|\\tau_j|` is the maximum over the path of :math:`|a(s) x + g(s)|`, convex in x, so the set of
x meeting every limit is an interval :math:`[0, x^*]` (empty when gravity alone, x = 0, exceeds an
effort limit: :class:`RetimeError`). k is bracketed around the guess from the velocity and
acceleration peaks, then bisected on the true (refined) peaks until the bracket is 1e-10
relative; the feasible end is kept, so the binding limit is met to that tolerance from below.

**Segments.** Start from the uniform durations (feasible) and, sweeping over the segments, shrink
each duration to the smallest value (bisection to 1e-9 relative) at which every segment its change
touches stays within the limits; repeat the sweep while the total shrinks (smooth-mode knot
velocities depend on the neighbouring durations). Every accepted step is feasible, so the result
is never slower than uniform. The trajectory is re-planned through the same knots
(:func:`arm_plan.planner.knot_derivatives`, :meth:`Trajectory.through`) and re-certified
(:func:`arm_plan.clearance.certify.certify`). If it is no longer clear, the durations back off along the
straight line towards the uniform ones, :math:`T(\\lambda) = T_u + \\lambda (T_s - T_u)`, to the
largest :math:`\\lambda \\in [0, 1]` (bisection, 16 steps) that is clear and within the limits.

**Arms of 3 or more joints** (their motion is the tip and the free directions of links 3..N,
:class:`~arm_plan.robot.motion.ArmMotion`). ``uniform`` makes both k times slower, each segment's
coefficient of local time^i divided by k^i (:func:`_scaled_polynomial`): the same configurations,
so the same path, reached at k times the times, prescribed waypoint derivatives scaled with it (the
path is not re-planned). The knots are k t rounded once, so a knot the tip and the free directions
share stays one number (:func:`_durations_to`; the certificate needs it). The peaks searched are
:func:`~arm_plan.dynamics.peaks.joint_profile`'s on the scaled ArmMotion, the same bisection on k;
the result is certified again (:func:`arm_plan.clearance.chain_certify.certify_motion`, its bound
the original's to rounding). ``optimal`` gets the free directions too
(:mod:`arm_plan.retime.optimal`). ``segments`` refuses (exit 2).

A retimed plan is always certified (``check = "certified"``); its clearance profile is sampled at
the plan's sampling period (coarsened if it would exceed a million samples).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from arm_plan.clearance.certify import certify
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.dynamics.model import PlanarModel
from arm_plan.dynamics.peaks import SAMPLES_PER_SEGMENT, JointLimits, JointProfile, joint_profile, resolve_limits
from arm_plan.dynamics.tip_peaks import TipLimits, TipProfile, tip_profile
from arm_plan.errors import ArmPlanError, PlanningError, UnreachableError
from arm_plan.planner import Plan, knot_derivatives
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.types import FloatArray

__all__ = ["RETIMES", "Retime", "RetimeError", "RetimeInputError", "Retimed", "describe", "retime"]

Retime = Literal["none", "uniform", "optimal", "segments"]
RETIMES: tuple[str, ...] = ("none", "uniform", "optimal", "segments")
#: What ``--retime segments`` says (it stays for one release).
SEGMENTS_DEPRECATED = "--retime segments is deprecated and will be removed: --retime optimal is faster on every plan measured"
#: A final uniform slow-down of ``optimal`` above 1 + this is reported on its ``retime`` line.
SLOWDOWN_REPORTED = 1e-3
#: Relative width at which the uniform bisection stops.
UNIFORM_TOLERANCE = 1e-10
#: Relative width at which each segment's bisection stops.
SEGMENT_TOLERANCE = 1e-9
MAX_SWEEPS = 12
#: Samples per segment of the peak searches while retiming (the final profile uses the default).
RETIME_SAMPLES = 128
BACKOFF_STEPS = 16
MAX_PROFILE_SAMPLES = 1_000_000
#: Certification tightness of the retimed plan's bound, metres (as the planner's final check).
CERTIFIED_TIGHTNESS = 1e-4


class RetimeError(PlanningError):
    """No timing meets the joint limits (gravity alone needs more torque, or a singular path)."""


class RetimeInputError(ArmPlanError, ValueError):
    """Retiming was asked for a plan it cannot apply to (no limits that apply, unknown method)."""


@dataclass(frozen=True)
class Retimed:
    """A retimed plan, its joint profile and its tip profile.

    Attributes:
        plan: the plan with the new durations (the same knots; in smooth mode a new path).
        joints: its joint peaks against the limits (None for a point end-effector).
        method: ``"none"``, ``"uniform"``, ``"optimal"`` or ``"segments"``.
        scale: the uniform factor found (total new duration over the old for ``segments`` and
            ``optimal``).
        backoff: for ``segments``, the fraction lambda of the way from the uniform durations that
            stayed clear (1 when no back-off was needed).
        slowdown: for ``optimal``, the uniform slow-down (>= 1) applied after the reachability
            analysis to keep the continuous peaks (1 when none was needed).
        tip: the tip's speed and acceleration peaks against the tip limits (None without tip limits).
    """

    plan: Plan
    joints: JointProfile | None
    method: str
    scale: float
    backoff: float = 1.0
    slowdown: float = 1.0
    tip: TipProfile | None = None


class _Problem:
    """The fixed parts of one retiming: knots, prescribed derivatives, arm constants and limits
    (no arm: a point end-effector, with tip limits only)."""

    def __init__(self, plan: Plan, limits: JointLimits | None, tip: TipLimits):
        self.plan, self.arm, self.elbow, self.tip = plan, plan.arm, plan.elbow, tip
        self.limits = limits if limits is not None and limits.any else None
        self.planar = None if plan.arm is None or plan.arm.dof > 2 else PlanarModel.from_arm(plan.arm)
        waypoints = iter(plan.scenario.waypoints)
        self.fixed = [() if via else next(waypoints).derivatives for via in np.asarray(plan.knot_is_via)]
        self.scenario_duration = math.fsum(plan.scenario.durations)

    def trajectory(self, durations: FloatArray) -> tuple[Trajectory, FloatArray]:
        derivatives = knot_derivatives(self.plan.knots, durations, self.fixed, self.plan.scenario.matched_derivatives, self.plan.mode)
        return Trajectory.through(self.plan.knots, durations, derivatives), derivatives

    def profile(
        self,
        trajectory: Trajectory,
        segments: Sequence[int] | None = None,
        samples: int = RETIME_SAMPLES,
        joints: JointLimits | None = None,
    ) -> JointProfile | None:
        """The joint profile against the joint limits (``joints``, default those that bind); None for a point."""
        if self.arm is None or self.elbow is None:
            return None
        limits = joints or self.limits
        if limits is None:
            return None
        return joint_profile(
            self.arm,
            trajectory,
            self.elbow,
            self.plan.scenario.gravity,
            limits,
            segments=segments,
            planar=self.planar,
            time_scale=trajectory.duration / self.scenario_duration,
            samples=samples,
        )

    def tip_profile(self, trajectory: Trajectory, segments: Sequence[int] | None = None) -> TipProfile | None:
        """The tip's exact peaks against the tip limits; None without tip limits."""
        if not self.tip.any:
            return None
        return tip_profile(trajectory, self.tip, None if segments is None else np.asarray(segments, dtype=np.intp))

    def ratios(self, trajectory: Trajectory, segments: Sequence[int] | None = None) -> tuple[JointProfile | None, TipProfile | None]:
        return self.profile(trajectory, segments), self.tip_profile(trajectory, segments)

    def ratio(self, durations: FloatArray, segments: Sequence[int] | None = None) -> float:
        """Largest peak over its limit (inf when singular), joints' and tip's, with these durations."""
        return _worst_ratio(*self.ratios(self.trajectory(durations)[0], segments))


def _worst_ratio(joints: JointProfile | None, tip: TipProfile | None) -> float:
    """The largest peak over its limit of both profiles (inf when the arm is singular)."""
    worst = -math.inf
    if joints is not None:
        worst = math.inf if joints.singular_time is not None else max(worst, joints.worst_ratio)
    if tip is not None:
        worst = max(worst, tip.worst_ratio)
    return worst


def _scale_guess(joints: JointProfile | None, tip: TipProfile | None) -> float:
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


def _gravity_check(problem: _Problem) -> None:
    """RetimeError when holding the arm still somewhere on the path already needs too much torque."""
    if problem.arm is None or problem.elbow is None or problem.limits is None:
        return
    motion = problem.plan.trajectory if problem.arm.dof == 2 else problem.plan.joint_motion
    assert motion is not None
    static = joint_profile(
        problem.arm,
        motion,
        problem.elbow,
        problem.plan.scenario.gravity,
        problem.limits,
        planar=problem.planar,
        static=True,
    )
    effort = problem.limits.effort
    for j in range(problem.arm.dof):
        if math.isfinite(effort[j]) and static.peaks[2, j] >= effort[j]:
            raise RetimeError(
                f"no timing meets the effort limit of {static.names[j]}: gravity alone needs {static.peaks[2, j]:.6g} N m "
                f"at t = {static.peak_times[2, j]:.6g} s (limit {effort[j]:.6g} N m)"
            )


def _smallest_feasible(ratio: Callable[[float], float], lo: float, r_lo: float, hi: float, r_hi: float, tol: float) -> float:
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


def _uniform_scale(problem: _Problem, durations: FloatArray) -> float:
    """The smallest k at which every peak of the trajectory with durations k T is within its limit."""
    return _scale_search(lambda k: problem.ratios(problem.trajectory(k * durations)[0]))


def _scale_search(profiles: Callable[[float], tuple[JointProfile | None, TipProfile | None]]) -> float:
    """The smallest k at which every peak of the motion ``profiles(k)`` measures is within its limit
    (module docstring, "Uniform"); ``profiles(1.0)`` is the motion as planned."""
    first, first_tip = profiles(1.0)
    if first is not None and first.singular_time is not None:
        raise RetimeError(f"no timing helps: the arm is singular (stretched or folded) at t = {first.singular_time:.6g} s")
    guess = _scale_guess(first, first_tip)

    def ratio(k: float) -> float:
        return _worst_ratio(*profiles(k))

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
    return _smallest_feasible(ratio, lo, r_lo, hi, r_hi, UNIFORM_TOLERANCE)


def _changed_segments(a: Trajectory, b: Trajectory) -> list[int]:
    same = np.all(a.x.coefficients == b.x.coefficients, axis=1) & np.all(a.y.coefficients == b.y.coefficients, axis=1)
    return [int(k) for k in np.flatnonzero(~same)]


def _shrink_segments(problem: _Problem, durations: FloatArray) -> FloatArray:
    """Per-segment durations no longer than ``durations`` (feasible), each as short as its own peaks allow."""
    durations = durations.copy()
    current = problem.trajectory(durations)[0]
    for _ in range(MAX_SWEEPS):
        before = math.fsum(durations)
        for i in range(durations.size):

            def ratio(value: float, i: int = i, current: Trajectory = current) -> float:
                trial = durations.copy()
                trial[i] = value
                touched = _changed_segments(current, problem.trajectory(trial)[0])
                return problem.ratio(trial, touched) if touched else 0.0

            hi = durations[i]
            lo = hi * (1 - SEGMENT_TOLERANCE)
            r_lo = ratio(lo)
            if r_lo > 1.0:
                continue  # already as short as it can be
            guess = hi * max(_scale_guess(*problem.ratios(current, [i])), 1e-3)  # from the segment's own peaks
            hi, r_hi = lo, r_lo
            lo = min(guess, hi * (1 - 1e-6))
            while (r_lo := ratio(lo)) <= 1.0:
                hi, r_hi = lo, r_lo
                lo = hi / 2
                if lo < durations[i] * 1e-9:
                    break
            if r_lo > 1.0:
                hi = _smallest_feasible(ratio, lo, r_lo, hi, r_hi, SEGMENT_TOLERANCE)
            durations[i] = hi
            current = problem.trajectory(durations)[0]
        if math.fsum(durations) > before * (1 - 1e-12):
            break
    return durations


def _field_names(plan: Plan) -> set[str]:
    return {f.name for f in dataclasses.fields(plan)}


def _clear(problem: _Problem, durations: FloatArray) -> bool:
    """Whether the trajectory with ``durations`` is certified clear (the quick certification)."""
    plan = problem.plan
    try:
        return certify(
            ClearanceEngine(plan.scenario.obstacles, plan.arm), problem.trajectory(durations)[0], plan.elbow, plan.margin
        ).is_clear
    except UnreachableError:
        return False


def _certified_plan(problem: _Problem, durations: FloatArray) -> Plan | str:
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


def retime(plan: Plan, method: str = "uniform") -> Retimed:
    """Retime ``plan`` to its joint and tip limits (module docstring); ``"none"`` only computes the profiles.

    A point end-effector retimes to its tip limits (``tip_speed``, ``tip_acceleration``); an arm to
    its joint limits and tip limits together.

    Raises:
        RetimeInputError: unknown method, no limit that applies (a point without tip limits, an
            arm without joint or tip limits), ``"segments"`` for 3 or more joints (exit 2).
        RetimeError: no timing meets the limits: gravity alone exceeds an effort limit, the path
            is singular, or the retimed path can no longer be made clear (exit 3).
    """
    if method not in RETIMES:
        raise RetimeInputError(f"--retime must be one of {', '.join(RETIMES)}, got {method!r}")
    tip = TipLimits.of(plan.scenario.limits)
    point = plan.arm is None or plan.elbow is None
    if plan.time_law is not None:
        if method == "none":
            return Retimed(plan, plan.joint_profile, method, 1.0, tip=tip_profile(plan.motion, tip) if tip.any else None)
        raise RetimeInputError(f"--retime {method}: this plan is already retimed optimally (it has a time law); retime the original plan")
    if plan.arm is not None and plan.arm.dof > 2 and method in ("none", "segments"):
        return _chain_profiles(plan, method, tip)
    limits = None if plan.arm is None else resolve_limits(plan.arm, plan.scenario.limits)
    problem = _Problem(plan, limits, tip)
    if method == "none":
        profile = None if point else problem.profile(plan.trajectory, samples=SAMPLES_PER_SEGMENT, joints=limits)
        if profile is not None:
            plan.keep_joint_profile(profile)
        return Retimed(plan, profile, method, 1.0, tip=problem.tip_profile(plan.trajectory))
    if point and not tip.any:
        raise RetimeInputError(
            f"--retime {method}: a point end-effector has no joint limits and the scenario gives no tip limit "
            "(the [limits] tip_speed in m/s or tip_acceleration in m/s^2)"
        )
    if problem.limits is None and not tip.any:
        raise RetimeInputError(
            f"--retime {method}: no joint limits (give the URDF <limit velocity effort> or the scenario's [limits]) and no tip limit"
        )
    _jump_check(plan, limits, tip)
    _gravity_check(problem)
    if method == "optimal":
        return _optimal(problem)
    if plan.arm is not None and plan.arm.dof > 2:
        return _chain_uniform(problem)
    base = np.asarray(plan.trajectory.durations, dtype=float)
    scale = _uniform_scale(problem, base)
    uniform = scale * base
    backoff = 1.0
    if method == "uniform":
        outcome = _certified_plan(problem, uniform)
        if isinstance(outcome, str):
            raise RetimeError(
                f"uniform retiming by {scale:.6g} changes the path (prescribed waypoint derivatives) and it is no longer clear: {outcome}"
            )
        new = outcome
    else:
        new, backoff = _segments_plan(problem, uniform)
        scale = new.trajectory.duration / plan.trajectory.duration
    profile = problem.profile(new.trajectory, samples=SAMPLES_PER_SEGMENT, joints=limits)
    if profile is not None:
        new.keep_joint_profile(profile)
    return Retimed(new, profile, method, scale, backoff, tip=problem.tip_profile(new.trajectory))


def _segments_plan(problem: _Problem, uniform: FloatArray) -> tuple[Plan, float]:
    """``--retime segments`` from the ``uniform`` durations: the plan, and the back-off lambda (module docstring)."""
    backoff = 1.0
    shrunk = _shrink_segments(problem, uniform)
    outcome = _certified_plan(problem, shrunk)
    if isinstance(outcome, str):
        fallback = _certified_plan(problem, uniform)
        if isinstance(fallback, str):
            raise RetimeError(f"segment retiming: neither the segment nor the uniform durations stay clear: {fallback}")
        lo, hi = 0.0, 1.0
        for _ in range(BACKOFF_STEPS):
            mid = (lo + hi) / 2
            durations = uniform + mid * (shrunk - uniform)
            if problem.ratio(durations) <= 1.0 and _clear(problem, durations):
                lo = mid
            else:
                hi = mid
        backoff = lo
        new = fallback  # lambda = 0: the uniform durations, clear
        if lo > 0:
            final = _certified_plan(problem, uniform + lo * (shrunk - uniform))
            new, backoff = (fallback, 0.0) if isinstance(final, str) else (final, lo)
    else:
        new = outcome
    return new, backoff


def _chain_profiles(plan: Plan, method: str, tip: TipLimits) -> Retimed:
    """``--retime none`` of an arm of 3 or more joints (its profiles); ``segments`` refuses."""
    assert plan.arm is not None
    if method == "none":
        return Retimed(plan, plan.joint_profile, method, 1.0, tip=tip_profile(plan.motion, tip) if tip.any else None)
    raise RetimeInputError(f"--retime {method} is for arms of two joints; this arm has {plan.arm.dof} (use --retime uniform or optimal)")


def _scaled_polynomial(poly: PiecewisePolynomial, k: float) -> PiecewisePolynomial:
    """The same curve ``k`` times slower: its knots k t (rounded once, :func:`_durations_to`; the
    same knot of the tip and of the free directions stays the same number), coefficient i (of local
    time^i) over k^i."""
    return PiecewisePolynomial(_durations_to(k * poly.knots), poly.coefficients * k ** -np.arange(poly.coefficients.shape[1], dtype=float))


def _durations_to(knots: FloatArray) -> FloatArray:
    """Durations whose running sum (a piecewise polynomial's knots, ``np.cumsum``) is ``knots[1:]``
    exactly (``knots[0] = 0``): each difference, moved by an ulp or a few where the sum rounds off.

    Raises:
        RetimeError: no duration reaches a knot exactly (not seen; a guard).
    """
    durations = np.diff(knots)
    for i in range(durations.size):
        d = durations[i]
        for _ in range(64):
            reached = knots[i] + d
            if reached == knots[i + 1]:
                break
            d = np.nextafter(d, math.inf if reached < knots[i + 1] else -math.inf)
        else:
            raise RetimeError(f"uniform retiming: no duration reaches the knot at {float(knots[i + 1])!r} s exactly")
        durations[i] = d
    return durations


class _ChainScaling:
    """Uniform retiming of an arm of 3 or more joints (module docstring, "Arms of 3 or more joints"):
    its tip and its free directions, each ``k`` times slower, and their peaks."""

    def __init__(self, problem: _Problem):
        plan = problem.plan
        assert plan.arm is not None and plan.elbow is not None and plan.free is not None
        self.problem, self.plan, self.arm, self.elbow, self.free = problem, plan, plan.arm, plan.elbow, plan.free

    def motion(self, k: float) -> ArmMotion:
        """The arm's motion ``k`` times slower: the same configurations, reached at k times the times."""
        if k == 1.0:
            return ArmMotion(self.arm, self.plan.trajectory, self.elbow, self.free)
        tip = Trajectory(_scaled_polynomial(self.plan.trajectory.x, k), _scaled_polynomial(self.plan.trajectory.y, k))
        free = FreeDirections(tuple(_scaled_polynomial(link, k) for link in self.free.links))
        return ArmMotion(self.arm, tip, self.elbow, free)

    def profiles(
        self, k: float, samples: int = RETIME_SAMPLES, joints: JointLimits | None = None
    ) -> tuple[JointProfile | None, TipProfile | None]:
        """The joint peaks (against ``joints``, default those that bind) and the tip's of :meth:`motion`."""
        motion = self.motion(k)
        limits = joints or self.problem.limits
        tip = motion.tip
        assert isinstance(tip, Trajectory)
        found = None
        if limits is not None:
            scale = tip.duration / self.problem.scenario_duration
            found = joint_profile(self.arm, motion, gravity=self.plan.scenario.gravity, limits=limits, time_scale=scale, samples=samples)
        return found, self.problem.tip_profile(tip)


def _chain_uniform(problem: _Problem) -> Retimed:
    """``--retime uniform`` of an arm of 3 or more joints: one factor k on the tip and the free
    directions (the same path), re-certified (:func:`arm_plan.clearance.chain_certify.certify_motion`)."""
    from arm_plan.clearance.chain_certify import certify_motion

    plan, scaling = problem.plan, _ChainScaling(problem)
    scale = _scale_search(scaling.profiles)
    motion = scaling.motion(scale)
    trajectory, free = motion.tip, motion.free
    assert isinstance(trajectory, Trajectory)
    try:
        certification = certify_motion(
            ClearanceEngine(plan.scenario.obstacles, plan.arm), motion, plan.margin, tightness=CERTIFIED_TIGHTNESS
        )
    except UnreachableError as exc:
        raise RetimeError(f"uniform retiming by {scale:.6g}: the arm cannot follow the scaled motion: {exc}") from None
    if not certification.is_clear:
        raise RetimeError(f"uniform retiming by {scale:.6g}: the scaled motion is not certified clear ({certification.status})")
    orders = np.arange(1, plan.derivatives.shape[0] + 1, dtype=float)[:, np.newaxis, np.newaxis]
    new = dataclasses.replace(
        plan,
        trajectory=trajectory,
        free=free,
        derivatives=plan.derivatives * scale**-orders,
        profile_dt=max(plan.profile_dt, trajectory.duration / MAX_PROFILE_SAMPLES),
        check="certified",
        certified_min_clearance=certification.lower_bound,
        worst=certification.sampled,
    )
    limits = resolve_limits(new.arm, new.scenario.limits) if new.arm is not None else None
    profile, tip = scaling.profiles(scale, SAMPLES_PER_SEGMENT, limits)
    if profile is not None:
        new.keep_joint_profile(profile)
    return Retimed(new, profile, "uniform", scale, tip=tip)


def _jump_check(plan: Plan, limits: JointLimits | None, tip: TipLimits) -> None:
    """RetimeError at order 1 when a jump of its velocity makes a limited peak infinite: the tip's
    acceleration, the acceleration of a joint that jumps, the torque of one the jump loads with
    inertia (module docstring)."""
    if plan.trajectory.order != 1:
        return
    if math.isfinite(tip.acceleration):
        tip_jump = tip_profile(plan.trajectory, tip).jump_time
        if tip_jump is not None:
            raise RetimeError(
                f"order 1: the tip velocity jumps at t = {tip_jump:.6g} s, so its acceleration is unbounded there and no timing "
                f"meets the tip_acceleration limit of {tip.acceleration:.6g} m/s^2; plan with order >= 3"
            )
    profile = plan.joint_profile
    if limits is None:
        return
    if profile is None or not profile.jumps:
        return
    if not np.any(np.isinf(profile.peaks[1:]) & np.isfinite(limits.matrix()[1:])):
        return  # e.g. a massless arm's torques stay 0 at the jumps
    jump = profile.jumps[0]
    before = ", ".join(f"{v:.6g}" for v in jump.before)
    after = ", ".join(f"{v:.6g}" for v in jump.after)
    raise RetimeError(
        f"order 1: the joint velocities jump from ({before}) to ({after}) rad/s at t = {jump.time:.6g} s, so acceleration "
        "and torque are unbounded there and no timing meets an acceleration or effort limit; plan with order >= 3"
    )


def _optimal(problem: _Problem) -> Retimed:
    """The plan with the fastest time law along its path (:mod:`arm_plan.retime.optimal`)."""
    from arm_plan.retime.optimal import TimeLawError, optimal_time_law

    plan = problem.plan
    velocities = plan.velocities
    try:
        found = optimal_time_law(
            problem.arm,
            plan.trajectory,
            problem.elbow,
            plan.scenario.gravity,
            problem.limits,
            (velocities[0], velocities[-1]),
            planar=problem.planar,
            tip=problem.tip,
            free=plan.free,
        )
    except TimeLawError as exc:
        raise RetimeError(f"--retime optimal: {exc}") from None
    law = found.law
    worst = plan.worst
    if worst is not None:
        worst = worst._replace(time=float(law.time_of(np.array([worst.time]))[0]))
    new = dataclasses.replace(plan, time_law=law, worst=worst)
    profile = None
    if found.profile is not None:
        profile = dataclasses.replace(found.profile, time_scale=law.duration / problem.scenario_duration)
        new.keep_joint_profile(profile)
    elif new.arm is not None and new.elbow is not None:  # tip limits only: the joints against their (absent) limits
        profile = new.joint_profile
    scale = law.duration / plan.trajectory.duration
    return Retimed(new, profile, "optimal", scale, slowdown=found.slowdown, tip=found.tip)


def describe(retimed: Retimed) -> list[str]:
    """Summary lines of a retiming (none for ``"none"``)."""
    if retimed.method == "none":
        return []
    law = retimed.plan.time_law
    if retimed.method == "optimal" and law is not None:
        slowed = "" if retimed.slowdown <= 1.0 + SLOWDOWN_REPORTED else f", slowed x{retimed.slowdown:.6f} to keep the continuous peaks"
        return [
            f"  retime     optimal: {law.duration:.6f} s along the same path (x{retimed.scale:.6f} of "
            f"{retimed.plan.trajectory.duration:g} s; time law on {law.s.size - 1} intervals{slowed})"
        ]
    durations = ", ".join(f"{d:.4f}" for d in retimed.plan.trajectory.durations)
    extra = "" if retimed.backoff == 1.0 else f", backed off to {retimed.backoff:.4f} of the way from uniform to stay clear"
    lines = [f"  retime     {retimed.method}: durations {durations} s (x{retimed.scale:.6f} overall{extra})"]
    if retimed.method == "segments":
        lines.append(f"  retime     note: {SEGMENTS_DEPRECATED}")
    return lines
