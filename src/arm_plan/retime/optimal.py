"""Time-optimal retiming along the planned path (``--retime optimal``, design.md 9; issue 22).

The path p(s) (the plan's trajectory, s its own time in seconds) is kept; a new monotone time law
s(t) (:class:`~arm_plan.trajectory.time_law.TimeLaw`) makes it as fast as every joint's velocity,
acceleration and effort limit allow.

The constraints are built by :mod:`arm_plan.retime.path_constraints` (the joint path, the tip
limits' polygon, the grid; x = ṡ², u = s̈) and solved by :mod:`arm_plan.retime.reachability`
(TOPP-RA's backward and forward passes, exact in closed form).

**Limits really kept.** Between the five points of an interval a constraint can still be exceeded
by a little (second order in the interval). The executed motion's peaks are then found over the
whole continuous motion, interval by interval (:func:`arm_plan.dynamics.peaks.joint_profile` on a
:class:`~arm_plan.trajectory.time_law.TimedPath`); an interval whose peak exceeds a limit by the
ratio r has its rows held to 1/r^2 and the law is solved again (``REPAIR_ROUNDS``); whatever is
left is a uniform slow-down (every speed divided by k: velocities scale by 1/k, accelerations and
inertial torques by 1/k^2). The returned law meets every limit on the continuous motion: its
computed peaks are at or below the limits (independent samples: within 1e-6, see the tests).

**Ends.** Where the path starts or ends at rest (zero knot velocity) the law starts or ends at
:math:`\\dot s = 0`; where the scenario prescribes a non-zero velocity, at :math:`\\dot s = 1`, so
the prescribed velocity is kept (higher prescribed derivatives are not: the law's acceleration is
piecewise constant). A velocity prescribed at an interior waypoint is not kept: it is executed as
p'(s_k) ṡ(s_k).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from arm_plan.dynamics.chain import chain_pieces
from arm_plan.dynamics.model import PlanarModel
from arm_plan.dynamics.peaks import JointLimits, JointProfile, joint_profile
from arm_plan.dynamics.tip_peaks import TipLimits, TipProfile, tip_profile
from arm_plan.retime.path_constraints import (
    CHAIN_GRID_POINTS,
    GRID_POINTS,
    LAMBDAS,
    TIP_POLYGON_SIDES,
    ChainPath,
    PathQuantities,
    Rows,
    TwoJointPath,
    path_grid,
    tip_polygon,
)
from arm_plan.retime.problem import TimeLawError
from arm_plan.retime.reachability import Stages, solve
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from arm_plan.types import FloatArray

__all__ = [
    "CHAIN_GRID_POINTS",
    "GRID_POINTS",
    "LAMBDAS",
    "TIP_POLYGON_SIDES",
    "ChainPath",
    "OptimalLaw",
    "PathQuantities",
    "TimeLawError",
    "TwoJointPath",
    "optimal_time_law",
    "path_grid",
    "tip_polygon",
]

#: Rounds of tightening the intervals that exceed a limit before slowing the whole law.
REPAIR_ROUNDS = 4
#: Excess over a limit (relative) left to the uniform slow-down rather than another round.
SLOW_DOWN_BELOW = 1e-6
#: Most uniform slow-downs tried to bring the continuous peaks within the limits.
MAX_SLOWDOWNS = 40


@dataclass(frozen=True)
class OptimalLaw:
    """The optimal law and how it was obtained.

    Attributes:
        law: the time law (grid in path seconds, speeds).
        profile: the executed motion's joint peaks against the joint limits (None without an arm
            or without joint limits).
        slowdown: the uniform factor (>= 1) applied after the reachability analysis to keep the
            continuous peaks within the limits (1 when none was needed).
        grid_ratio: the worst peak over its limit straight from the reachability analysis.
        tip: the executed motion's tip peaks against the tip limits (None without tip limits).
    """

    law: TimeLaw
    profile: JointProfile | None
    slowdown: float
    grid_ratio: float
    tip: TipProfile | None = None


def _end_speed(velocity: FloatArray) -> float:
    return 0.0 if not np.any(velocity) else 1.0


def optimal_time_law(
    arm: Arm | None,
    path: Trajectory,
    elbow: int | None,
    gravity: Any,
    limits: JointLimits | None,
    end_velocities: tuple[FloatArray, FloatArray],
    *,
    points: int | None = None,
    planar: PlanarModel | None = None,
    tip: TipLimits | None = None,
    free: FreeDirections | None = None,
) -> OptimalLaw:
    """The fastest time law along ``path`` within ``limits`` and ``tip`` (module docstring).

    Args:
        arm, path, elbow, gravity: the arm (None: a point end-effector), its tip path (metres over
            path seconds), elbow sign (of links 1-2), world gravity (m/s^2).
        limits: per-joint limits (NaN = none; None: no joint limits).
        end_velocities: the path's prescribed tip velocities (m/s) at its start and end: zero
            means rest (the law starts or ends at ṡ = 0), else ṡ = 1 keeps it.
        points: grid intervals over the path (default ``GRID_POINTS``, ``CHAIN_GRID_POINTS`` for
            3 or more joints).
        tip: the tip's speed and acceleration limits (None: none).
        free: an arm of 3 or more joints: its free directions (links 3..N) in path time; their
            knots are grid points too.

    Raises:
        TimeLawError: a singular path, gravity alone beyond an effort limit, or no law meets
            the limits (exit 3).
    """
    tip = tip or TipLimits()
    joints = arm is not None and elbow is not None and limits is not None and limits.any
    chain = arm is not None and arm.dof > 2
    if chain and free is None:
        raise TimeLawError(f"an arm of {arm.dof if arm else 0} joints needs its free directions to be retimed")
    if points is None:
        points = CHAIN_GRID_POINTS if chain else GRID_POINTS
    grid = path_grid(path, points, free.knots if chain and free is not None else None)
    quantities: PathQuantities | None = None
    if joints:
        assert arm is not None and elbow is not None
        if chain:
            assert free is not None
            quantities = ChainPath(arm, elbow, path, free, grid)
        else:
            planar = planar or PlanarModel.from_arm(arm)
            quantities = TwoJointPath(planar, elbow, path, grid)
    stages = Stages(Rows(quantities, path, grid, limits if joints else None, gravity, tip), grid)
    ends = _end_speed(end_velocities[0]), _end_speed(end_velocities[1])
    measure = _Measure(arm if joints else None, path, elbow, gravity, limits, planar, tip, free if chain else None)
    bound = np.ones(grid.size)
    first = math.nan
    for _ in range(REPAIR_ROUNDS):  # tighten the intervals whose continuous peaks exceed a limit
        law = TimeLaw.from_grid(grid, solve(stages, grid, *ends, bound))
        found = measure(law)
        first = found.worst if math.isnan(first) else first
        over = found.per_interval > 1.0
        if not np.any(over):
            return OptimalLaw(law, found.joints, 1.0, first, found.tip)
        if float(found.per_interval.max()) <= 1.0 + SLOW_DOWN_BELOW:
            break  # a uniform slow-down by less than this costs less than another round
        bound[:-1][over] /= found.per_interval[over] ** 2 * (1.0 + 1e-9)  # ** 2: a speed ratio is sqrt(x)'s
    factor = 1.0
    for _ in range(MAX_SLOWDOWNS):  # what tightening left over: slow the whole law down
        if not found.worst > 1.0:
            return OptimalLaw(law.scaled(factor) if factor != 1.0 else law, found.joints, factor, first, found.tip)
        step = found.worst if found.first_order else math.sqrt(found.worst)
        factor *= max(step, 1.0 + 1e-12) * (1.0 + 1e-12)
        found = measure(law.scaled(factor))
    raise TimeLawError(f"no time law along the path meets the limits: slowing down does not help ({found.describe()})")


@dataclass(frozen=True)
class _Measured:
    """The executed motion's peaks: joint and tip profiles, the worst ratio per law interval, the
    worst overall and whether it is a speed (first order: it scales like 1/k, not 1/k^2)."""

    joints: JointProfile | None
    tip: TipProfile | None
    per_interval: FloatArray
    worst: float
    first_order: bool

    def describe(self) -> str:
        if self.joints is not None and self.joints.worst is not None:
            return str(self.joints.worst)
        return str(None if self.tip is None else self.tip.worst)


class _Measure:
    """Peaks of a candidate law's executed motion over the whole continuous motion, against the limits."""

    def __init__(
        self,
        arm: Arm | None,
        path: Trajectory,
        elbow: int | None,
        gravity: Any,
        limits: JointLimits | None,
        planar: PlanarModel | None,
        tip: TipLimits,
        free: FreeDirections | None = None,
    ):
        self.arm, self.path, self.elbow, self.gravity, self.limits, self.planar, self.tip = arm, path, elbow, gravity, limits, planar, tip
        self.free = free

    def _joints(self, motion: TimedPath, per_interval: FloatArray) -> JointProfile:
        """The joint profile of ``motion``, each piece's worst ratio into ``per_interval`` (the law's
        intervals; an arm of N >= 3 joints' pieces are cut at the free knots, which are grid points)."""
        assert self.arm is not None and self.elbow is not None and self.limits is not None
        if self.free is None:
            joints = joint_profile(self.arm, motion, self.elbow, self.gravity, self.limits, planar=self.planar)
            interval = np.arange(per_interval.size)
        else:
            executed = ArmMotion(self.arm, motion, 1 if self.elbow >= 0 else -1, self.free)
            joints = joint_profile(self.arm, executed, gravity=self.gravity, limits=self.limits)
            interval = chain_pieces(executed).tip_piece
        assert joints.piece_peaks is not None
        with np.errstate(invalid="ignore"):
            ratio = np.nan_to_num(joints.piece_peaks / self.limits.matrix(), nan=0.0)
        np.maximum.at(per_interval, interval, ratio.max(axis=(1, 2)))
        return joints

    def __call__(self, law: TimeLaw) -> _Measured:
        motion = TimedPath.of(self.path, law)
        per_interval = np.zeros(law.s.size - 1)
        candidates: list[tuple[float, bool]] = []
        joints = tip = None
        if self.arm is not None and self.elbow is not None and self.limits is not None:
            joints = self._joints(motion, per_interval)
            worst = joints.worst
            if worst is not None:
                candidates.append((math.inf if joints.singular_time is not None else worst[2], worst[0] == "velocity"))
        if self.tip.any:
            tip = tip_profile(motion, self.tip)
            with np.errstate(invalid="ignore"):
                ratio = np.nan_to_num(tip.piece_peaks / self.tip.vector(), nan=0.0)
            per_interval = np.maximum(per_interval, ratio.max(axis=1))
            worst_tip = tip.worst
            assert worst_tip is not None
            candidates.append((worst_tip[1], worst_tip[0] == "speed"))
        worst_ratio, first_order = max(candidates, default=(math.nan, False))
        return _Measured(joints, tip, per_interval, worst_ratio, first_order)
