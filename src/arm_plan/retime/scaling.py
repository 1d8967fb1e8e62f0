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

**Uniform** (:mod:`arm_plan.retime.uniform`): every duration multiplied by one factor k, the
smallest that meets every limit. **Segments** (:mod:`arm_plan.retime.segments`, deprecated): one
duration per segment, each as short as its own peaks allow, backed off towards uniform if the new
path is not clear. The fixed parts of a retiming, its result and its errors are in
:mod:`arm_plan.retime.problem`.

**Arms of 3 or more joints** (their motion is the tip and the free directions of links 3..N,
:class:`~arm_plan.robot.motion.ArmMotion`). ``uniform`` makes both k times slower
(:mod:`arm_plan.retime.chain_scaling`): the same path, certified again. ``optimal`` gets the free
directions too (:mod:`arm_plan.retime.optimal`). ``segments`` refuses (exit 2).

A retimed plan is always certified (``check = "certified"``); its clearance profile is sampled at
the plan's sampling period (coarsened if it would exceed a million samples).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from arm_plan.dynamics.peaks import SAMPLES_PER_SEGMENT, JointLimits, joint_profile, resolve_limits
from arm_plan.dynamics.tip_peaks import TipLimits, tip_profile
from arm_plan.planner import Plan
from arm_plan.retime.chain_scaling import chain_uniform
from arm_plan.retime.problem import Problem, Retimed, RetimeError, RetimeInputError
from arm_plan.retime.segments import segments_plan
from arm_plan.retime.uniform import certified_plan, uniform_scale

__all__ = ["RETIMES", "Retime", "RetimeError", "RetimeInputError", "Retimed", "describe", "retime"]

Retime = Literal["none", "uniform", "optimal", "segments"]
RETIMES: tuple[str, ...] = ("none", "uniform", "optimal", "segments")
#: What ``--retime segments`` says (it stays for one release).
SEGMENTS_DEPRECATED = "--retime segments is deprecated and will be removed: --retime optimal is faster on every plan measured"
#: A final uniform slow-down of ``optimal`` above 1 + this is reported on its ``retime`` line.
SLOWDOWN_REPORTED = 1e-3


def _gravity_check(problem: Problem) -> None:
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
    problem = Problem(plan, limits, tip)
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
        return chain_uniform(problem)
    base = np.asarray(plan.trajectory.durations, dtype=float)
    scale = uniform_scale(problem, base)
    uniform = scale * base
    backoff = 1.0
    if method == "uniform":
        outcome = certified_plan(problem, uniform)
        if isinstance(outcome, str):
            raise RetimeError(
                f"uniform retiming by {scale:.6g} changes the path (prescribed waypoint derivatives) and it is no longer clear: {outcome}"
            )
        new = outcome
    else:
        new, backoff = segments_plan(problem, uniform)
        scale = new.trajectory.duration / plan.trajectory.duration
    profile = problem.profile(new.trajectory, samples=SAMPLES_PER_SEGMENT, joints=limits)
    if profile is not None:
        new.keep_joint_profile(profile)
    return Retimed(new, profile, method, scale, backoff, tip=problem.tip_profile(new.trajectory))


def _chain_profiles(plan: Plan, method: str, tip: TipLimits) -> Retimed:
    """``--retime none`` of an arm of 3 or more joints (its profiles); ``segments`` refuses."""
    assert plan.arm is not None
    if method == "none":
        return Retimed(plan, plan.joint_profile, method, 1.0, tip=tip_profile(plan.motion, tip) if tip.any else None)
    raise RetimeInputError(f"--retime {method} is for arms of two joints; this arm has {plan.arm.dof} (use --retime uniform or optimal)")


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


def _optimal(problem: Problem) -> Retimed:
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
