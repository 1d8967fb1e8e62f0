"""``--retime uniform`` of an arm of 3 or more joints: its tip and the free directions of links
3..N (:class:`~arm_plan.robot.motion.ArmMotion`), both k times slower.

Each segment's coefficient of local time^i is divided by k^i (:func:`_scaled_polynomial`): the same
configurations, so the same path, reached at k times the times (seconds), prescribed waypoint
derivatives scaled with it (the path is not re-planned). The knots are k t rounded once, so a knot
the tip and the free directions share stays one number (:func:`_durations_to`; the certificate
needs it). The peaks searched are :func:`~arm_plan.dynamics.peaks.joint_profile`'s on the scaled
ArmMotion, the same bisection on k (:func:`arm_plan.retime.uniform.scale_search`); the result is
certified again (:func:`arm_plan.clearance.chain_certify.certify_motion`, its bound the original's
to rounding).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.dynamics.peaks import SAMPLES_PER_SEGMENT, JointLimits, JointProfile, joint_profile, resolve_limits
from arm_plan.dynamics.tip_peaks import TipProfile
from arm_plan.errors import UnreachableError
from arm_plan.retime.problem import CERTIFIED_TIGHTNESS, MAX_PROFILE_SAMPLES, RETIME_SAMPLES, Problem, Retimed, RetimeError
from arm_plan.retime.uniform import scale_search
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.types import FloatArray

__all__ = ["chain_uniform"]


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
    """Uniform retiming of an arm of 3 or more joints (module docstring):
    its tip and its free directions, each ``k`` times slower, and their peaks."""

    def __init__(self, problem: Problem):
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


def chain_uniform(problem: Problem) -> Retimed:
    """``--retime uniform`` of an arm of 3 or more joints: one factor k on the tip and the free
    directions (the same path), re-certified (:func:`arm_plan.clearance.chain_certify.certify_motion`)."""
    from arm_plan.clearance.chain_certify import certify_motion

    plan, scaling = problem.plan, _ChainScaling(problem)
    scale = scale_search(scaling.profiles)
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
