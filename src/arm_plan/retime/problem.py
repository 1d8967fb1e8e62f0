"""The fixed parts of one retiming (:class:`Problem`), what it returns (:class:`Retimed`) and how it
fails (:class:`RetimeError`, :class:`RetimeInputError`; :class:`TimeLawError` for the optimal time
law of :mod:`arm_plan.retime.optimal`).

A :class:`Problem` holds a plan's knots, its prescribed waypoint derivatives, the arm's constants
and the limits (joint limits in rad/s, rad/s^2 and N m; tip limits in m/s and m/s^2); it re-plans
the trajectory through the same knots for given segment durations (seconds) and measures the
largest peak over its limit (:func:`worst_ratio`: 1 is a limit met exactly, inf a singular arm).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from arm_plan.dynamics.model import PlanarModel
from arm_plan.dynamics.peaks import JointLimits, JointProfile, joint_profile
from arm_plan.dynamics.tip_peaks import TipLimits, TipProfile, tip_profile
from arm_plan.errors import ArmPlanError, PlanningError
from arm_plan.planner import Plan, knot_derivatives
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = [
    "CERTIFIED_TIGHTNESS",
    "MAX_PROFILE_SAMPLES",
    "RETIME_SAMPLES",
    "Problem",
    "RetimeError",
    "RetimeInputError",
    "Retimed",
    "TimeLawError",
    "worst_ratio",
]

#: Samples per segment of the peak searches while retiming (the final profile uses the default).
RETIME_SAMPLES = 128
MAX_PROFILE_SAMPLES = 1_000_000
#: Certification tightness of the retimed plan's bound, metres (as the planner's final check).
CERTIFIED_TIGHTNESS = 1e-4


class RetimeError(PlanningError):
    """No timing meets the joint limits (gravity alone needs more torque, or a singular path)."""


class RetimeInputError(ArmPlanError, ValueError):
    """Retiming was asked for a plan it cannot apply to (no limits that apply, unknown method)."""


class TimeLawError(PlanningError):
    """No time law along this path meets the limits (exit 3)."""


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


class Problem:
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
        return worst_ratio(*self.ratios(self.trajectory(durations)[0], segments))


def worst_ratio(joints: JointProfile | None, tip: TipProfile | None) -> float:
    """The largest peak over its limit of both profiles (inf when the arm is singular)."""
    worst = -math.inf
    if joints is not None:
        worst = math.inf if joints.singular_time is not None else max(worst, joints.worst_ratio)
    if tip is not None:
        worst = max(worst, tip.worst_ratio)
    return worst
