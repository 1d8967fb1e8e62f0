"""What the planner returns: :class:`Plan` (and :class:`~.via.ViaPoint`, re-exported here).

"A minimum clearance and where it is" has one type throughout: :class:`arm_plan.clearance.profile.Worst`
(time in seconds, body, obstacle index, clearance in metres, tip point in metres).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceProfile, Worst
from arm_plan.planner.context import Context
from arm_plan.planner.judges import FinalCheck
from arm_plan.planner.options import Check, Objective, Shift
from arm_plan.planner.timing import Candidate
from arm_plan.planner.via import ViaPoint
from arm_plan.scenario import Mode, Scenario
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath, TimeLaw
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.dynamics.peaks import JointProfile
    from arm_plan.robot.arm import Arm
    from arm_plan.robot.motion import ArmMotion, FreeDirections

__all__ = ["Plan", "ViaPoint", "knot_velocities", "with_motion_turns"]


def with_motion_turns(profile: ClearanceProfile, motion: ArmMotion) -> ClearanceProfile:
    """``profile`` (sampled along ``motion``) with the joint angles of ``motion`` at its times, radians:
    the whole turns of the motion's own continuous joint path
    (:meth:`arm_plan.robot.motion.ArmMotion.configurations`), which the IK of a profile's samples
    alone takes only when they are dense enough. The same profile when nothing changes (a dense
    profile from 0 s: always) or it has no joint angles.

    Raises:
        UnreachableError: an angle with the motion's turns is outside its joint limits.
    """
    if profile.q is None:
        return profile
    q = motion.configurations(profile.times)
    if np.array_equal(q, profile.q):
        return profile
    q.setflags(write=False)
    return dataclasses.replace(profile, q=q)


def knot_velocities(derivatives: FloatArray) -> FloatArray:
    """``(m, 2)`` knot velocities in m/s from ``(n - 1, m, 2)`` knot derivatives; zeros when P = 1."""
    return derivatives[0] if derivatives.shape[0] else np.zeros(derivatives.shape[1:])


class _Computed:
    """What a plan computes on first use, owned by the plan (never shared with a copy)."""

    __slots__ = ("joint_profile", "profile")

    def __init__(self) -> None:
        self.profile: ClearanceProfile | None = None
        self.joint_profile: JointProfile | None = None


@dataclass(frozen=True)
class Plan:
    """A planned trajectory and how it was found.

    Build one with :func:`arm_plan.planner.plan`, or for a given trajectory with
    :meth:`Plan.from_trajectory` (which recomputes the minimum clearance).

    Attributes:
        scenario: the scenario planned.
        mode, margin, shift_strategy: the options in force.
        knots: ``(m, 2)`` all knot positions in time order, via points included, metres.
        knot_is_via: ``(m,)`` True where a knot is an inserted via point.
        derivatives: ``(n - 1, m, 2)`` derivatives at the knots from velocity upwards.
        trajectory: the piecewise polynomial.
        via_points: the inserted via points, in time order.
        arm: the arm, or None for a point end-effector.
        elbow: the elbow sign (of links 1 and 2) held throughout, or None for a point.
        worst: the smallest clearance found and where (None without obstacles), an evaluated
            clearance and so an upper bound on the true minimum: the sampled minimum refined by a
            golden-section search (sampled check), or the certification's smallest sample (dense
            where the clearance is smallest; the tip's minima exact) refined between its
            neighbouring samples.
        check: how "clear" was decided, ``"certified"`` or ``"sampled"``.
        certified_min_clearance: with ``check="certified"``, a lower bound in metres on the
            clearance over the whole continuous trajectory (:mod:`arm_plan.clearance.certify`); else None.
        shift: the largest outward shift of a via point from where routing put it, metres.
        shift_iterations: placements tried before the chosen one (steps, bisections, moves).
        evaluations: trajectories checked in total, all candidates included.
        queries: pair distance queries used in total.
        rejected: one line for every candidate that failed or lost, with the reason.
        objective: what ``"optimal"`` placement and the choice among clear routes minimised:
            ``"path"`` (tip path length) or ``"joint-motion"`` (total joint motion, an arm).
        profile_dt: sampling period in seconds of :attr:`profile`.
        time_law: None, or the time law s(t) of ``--retime optimal``: the plan then executes
            ``trajectory`` (its path) as :attr:`motion`, p(s(t)); ``worst.time`` and the profiles
            are in executed time (:mod:`arm_plan.trajectory.time_law`).
        free: for an arm of 3 or more joints, the directions of links 3..N over the trajectory's
            time (:class:`arm_plan.robot.motion.FreeDirections`); None for two joints or a point.
            The executed joint trajectory is :attr:`joint_motion`.

    :attr:`profile` (the clearances every ``profile_dt`` seconds) is computed on first use, not
    by the planner: a search or a sweep that needs only the plan pays nothing for it; so is
    :attr:`joint_profile`. Both are kept in a small cache the plan owns (the plan's fields never
    change); a copy made with :func:`dataclasses.replace` computes its own.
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
    elbow: ElbowSign | None
    worst: Worst | None
    check: Check
    certified_min_clearance: float | None
    shift: float
    shift_iterations: int
    evaluations: int
    queries: int
    rejected: tuple[str, ...] = field(default=())
    profile_dt: float = 1e-3
    objective: Objective = "path"
    time_law: TimeLaw | None = None
    free: FreeDirections | None = None
    _computed: _Computed = field(default_factory=_Computed, init=False, repr=False, compare=False)

    @property
    def profile(self) -> ClearanceProfile:
        """Clearances of every body to every obstacle every ``profile_dt`` seconds (computed once).

        Raises:
            UnreachableError: the arm cannot follow the trajectory with ``elbow`` (a plan from the
                planner always can).
        """
        if self._computed.profile is None:
            from arm_plan.clearance.engine import ClearanceEngine

            motion = self.motion
            times = motion.sample_times(self.profile_dt)
            engine = ClearanceEngine(self.scenario.obstacles, self.arm)
            joints = self.joint_motion
            free = None if joints is None else joints.free_at(times)
            self.keep_profile(engine.profile_at(times, motion.position(times), self.elbow, free))
        assert self._computed.profile is not None
        return self._computed.profile

    @property
    def joint_profile(self) -> JointProfile | None:
        """Peaks and limits of the joints (scenario gravity and ``[limits]``), computed once; None for
        a point end-effector."""
        if self.arm is None or self.elbow is None:
            return None
        if self._computed.joint_profile is None:
            from arm_plan.dynamics.peaks import joint_profile, resolve_limits

            time_scale = float(self.duration / math.fsum(self.scenario.durations))
            # two joints: the tip's motion and the closed forms; more: the ArmMotion (free directions)
            executed = self.motion if self.arm.dof == 2 else self.joint_motion
            assert executed is not None
            self.keep_joint_profile(
                joint_profile(
                    self.arm,
                    executed,
                    self.elbow,
                    self.scenario.gravity,
                    resolve_limits(self.arm, self.scenario.limits),
                    time_scale=time_scale,
                )
            )
        return self._computed.joint_profile

    def keep_joint_profile(self, profile: JointProfile) -> None:
        """Use ``profile``, already computed for this plan (retiming does), as :attr:`joint_profile`."""
        self._computed.joint_profile = profile

    def keep_profile(self, profile: ClearanceProfile | None) -> None:
        """Use ``profile``, already computed on this trajectory every ``profile_dt`` seconds, as
        :attr:`profile` (a cache: the plan is otherwise unchanged), for 3 or more joints with the
        whole turns of :attr:`joint_motion` (:func:`with_motion_turns`). None does nothing.

        Raises:
            ValueError: its times do not span this plan's trajectory.
            UnreachableError: an angle with the motion's whole turns is outside its joint limits
                (:func:`with_motion_turns`).
        """
        if profile is None:
            return
        if profile.times.size == 0 or profile.times[0] != 0.0 or profile.times[-1] != self.duration:
            raise ValueError(f"the profile spans {profile.times[:1]} .. {profile.times[-1:]} s, not this plan's 0 .. {self.duration!r} s")
        joints = self.joint_motion if self.free is not None else None
        self._computed.profile = profile if joints is None else with_motion_turns(profile, joints)

    @classmethod
    def build(
        cls,
        context: Context,
        candidate: Candidate,
        elbow: ElbowSign | None,
        final: FinalCheck,
        shift: float = 0.0,
        shift_iterations: int = 0,
        rejected: tuple[str, ...] = (),
        free: FreeDirections | None = None,
    ) -> Plan:
        """The plan of ``candidate`` in ``context`` (its options, counters and queries so far),
        with the final check ``final``; its profile kept when the check sampled it; ``free``: the
        directions of links 3..N (an arm of 3 or more joints)."""
        plan = cls(
            scenario=context.scenario,
            mode=context.mode,
            margin=context.margin,
            shift_strategy=context.options.shift,
            knots=candidate.knots,
            knot_is_via=candidate.is_via,
            derivatives=candidate.derivatives,
            trajectory=candidate.trajectory,
            via_points=candidate.vias,
            arm=context.arm,
            elbow=elbow,
            worst=final.worst,
            check=context.options.check,
            certified_min_clearance=final.bound,
            shift=shift,
            shift_iterations=shift_iterations,
            evaluations=context.counter.evaluations,
            queries=context.engine.queries,
            rejected=rejected,
            profile_dt=context.options.dt,
            objective=context.options.objective,
            free=free,
        )
        plan.keep_profile(final.profile)
        return plan

    @classmethod
    def from_trajectory(
        cls, context: Context, candidate: Candidate, elbow: ElbowSign | None, shift: float = 0.0, shift_iterations: int = 0
    ) -> Plan:
        """A plan for a given trajectory (e.g. read back from a plan file) in ``context``
        (:func:`arm_plan.planner.make_context`): its minimum clearance is recomputed by
        the context's judge (certified, or sampled every ``dt`` seconds and refined); the profile
        every ``dt`` seconds on first use. ``shift`` (metres) and ``shift_iterations`` are recorded.

        Raises:
            UnreachableError: the arm cannot follow the trajectory with ``elbow``.
        """
        final = context.judge.final(candidate.trajectory, elbow, None)
        return cls.build(context, candidate, elbow, final, shift, shift_iterations)

    @property
    def motion(self) -> Trajectory | TimedPath:
        """What the plan executes: ``trajectory``, or its path under ``time_law`` (executed time)."""
        return self.trajectory if self.time_law is None else TimedPath.of(self.trajectory, self.time_law)

    @property
    def joint_motion(self) -> ArmMotion | None:
        """The executed joint trajectory q(t) (:class:`arm_plan.robot.motion.ArmMotion`); None for a
        point end-effector."""
        if self.arm is None or self.elbow is None:
            return None
        from arm_plan.robot.motion import ArmMotion

        return ArmMotion(self.arm, self.motion, self.elbow, self.free)

    @property
    def duration(self) -> float:
        """The executed duration in seconds (the time law's, when there is one)."""
        return self.trajectory.duration if self.time_law is None else self.time_law.duration

    @property
    def min_clearance(self) -> float:
        """The smallest clearance found in metres (``inf`` without obstacles); see ``worst``."""
        return math.inf if self.worst is None else self.worst.clearance

    @property
    def min_clearance_time(self) -> float | None:
        """When the smallest clearance occurs, seconds."""
        return None if self.worst is None else self.worst.time

    @property
    def min_clearance_body(self) -> str | None:
        """Which body has the smallest clearance."""
        return None if self.worst is None else self.worst.body

    @property
    def min_clearance_obstacle(self) -> int | None:
        """Which obstacle the smallest clearance is to."""
        return None if self.worst is None else self.worst.obstacle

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
