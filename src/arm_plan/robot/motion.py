"""The executed joint trajectory q(t) of an arm: the tip's motion, the free directions, one elbow sign.

An arm of N joints follows its tip's motion p(t) exactly: at every instant
:math:`q(t) = \\mathrm{IK}(p(t), f(t), e)` (:meth:`arm_plan.robot.arm.Arm.inverse_kinematics`),
where :math:`f(t) = (a_3(t), \\dots, a_N(t))` are the absolute directions of links 3..N in the
world plane (radians; none for two joints) and e the elbow sign of links 1 and 2, held
throughout. So q(t) is defined over the whole continuous time span and stored losslessly by
storing p (the plan's trajectory), f (:class:`FreeDirections`: one piecewise polynomial per free
link, ascending monomial coefficients in local time, like the tip's) and e. Its rates come from
the exact derivatives of p and f through :func:`arm_plan.robot.planar.joint_rates`.

Under a time law s(t) (``--retime optimal``) both p and f are functions of the path parameter s:
:math:`\\dot f = f'(s) \\dot s`, :math:`\\ddot f = f''(s) \\dot s^2 + f'(s) \\ddot s`.

**Whole turns.** IK gives each joint angle up to whole turns (2 pi rad). The turns of q(t) are
those of the motion's own continuous joint path, whichever times are asked (one time, a few
unsorted ones, a dense series). An ArmMotion computes once, on first use, a table of *anchors*:
the executed times ``0, ANCHOR_DT, 2 ANCHOR_DT, ..., duration`` (seconds; a coarser even step for
motions longer than ``(MAX_ANCHORS - 1) ANCHOR_DT``), the joint path unwrapped along them and
shifted by the fewest whole turns into the joint limits once (as
:meth:`arm_plan.robot.arm.Arm.inverse_kinematics` does for a time series). Wherever a joint steps
more than ``ANCHOR_STEP`` = pi/4 rad between neighbouring anchors, a midpoint is added, until no step
does. An angle at a time t then takes the whole turn nearest the anchors' path interpolated
linearly at t (:func:`arm_plan.robot.ik.nearest_turns`).

The assumption (what samples cannot show): within one anchor step (at most ``ANCHOR_DT`` = 1 ms for
motions up to 250 s) no joint turns by 3 pi/4 rad or more in total. Then q(t) is within
pi/4 + 3 pi/4 = pi of the interpolated anchors, so the nearest turn is its own. A dense series
starting at 0 s (the planner's and the profiles' samples) gets bit for bit the angles the IK gives
that series on its own; the anchors correct only what a sparse or partial series unwraps wrongly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.errors import TrajectoryError, UnreachableError
from arm_plan.robot.ik import InverseKinematics, nearest_turns
from arm_plan.trajectory.polynomial import PiecewisePolynomial, traj_gen
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm
    from arm_plan.trajectory.polynomial import Trajectory

__all__ = ["ANCHOR_DT", "ANCHOR_HALVINGS", "ANCHOR_STEP", "MAX_ANCHORS", "TIME_TOLERANCE", "ArmMotion", "FreeDirections", "JointState"]

#: The anchors' step, seconds: the trajectory's own sample grid (the planner's and profiles' default ``dt``).
ANCHOR_DT = 1e-3

#: At most this many anchors before subdivision (a longer motion gets an even coarser step).
MAX_ANCHORS = 250_001

#: The largest step of any joint between neighbouring anchors, radians; a wider interval is halved.
ANCHOR_STEP = math.pi / 4

#: How many times an interval may be halved (1 ms / 2**32 ~ 2e-13 s) before the motion is refused.
ANCHOR_HALVINGS = 32

#: Times asked of a motion may stray outside ``[0, duration]`` by this much (relative to
#: ``max(1 s, duration)``: rounding); further out is refused, the motion not existing there.
TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class FreeDirections:
    """The absolute directions of links 3..N (radians) as piecewise polynomials of time (seconds).

    Attributes:
        links: one :class:`PiecewisePolynomial` per free link (link 3 first), all with the same
            segment durations; their knots need not be the tip trajectory's.
    """

    links: tuple[PiecewisePolynomial, ...]

    def __post_init__(self) -> None:
        if not self.links:
            raise TrajectoryError("free directions need at least one link (arms of 3 or more joints)")
        first = self.links[0].durations
        if any(not np.array_equal(p.durations, first) for p in self.links[1:]):
            raise TrajectoryError("the free directions must share the same segment durations")

    @classmethod
    def through(cls, times: ArrayLike, values: ArrayLike, derivatives: ArrayLike | None = None) -> FreeDirections:
        """The piecewise polynomials through ``values`` ``(m, N - 2)`` radians at ``times`` ``(m,)``
        seconds, with ``derivatives`` ``(d, m, N - 2)`` of orders 1..d at the knots (rad/s, ...;
        None: zero velocity, cubic), each segment by :func:`arm_plan.trajectory.polynomial.traj_gen`
        (order 2d + 1)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        v = np.asarray(values, dtype=float).reshape(t.size, -1)
        d = np.zeros((1, *v.shape)) if derivatives is None else np.asarray(derivatives, dtype=float).reshape(-1, *v.shape)
        durations = np.diff(t)
        if t.size < 2 or np.any(durations <= 0) or t[0] != 0.0:
            raise TrajectoryError("free directions need increasing knot times from 0 s, at least two")
        stack = np.concatenate([v[np.newaxis], d], axis=0)  # (n, m, links)
        links = tuple(PiecewisePolynomial(durations, traj_gen(stack[:, :-1, k], stack[:, 1:, k], durations).T) for k in range(v.shape[1]))
        return cls(links)

    @property
    def count(self) -> int:
        """Number of free links, N - 2."""
        return len(self.links)

    @property
    def duration(self) -> float:
        """Total duration, seconds."""
        return self.links[0].duration

    @property
    def knots(self) -> FloatArray:
        """Knot times, seconds."""
        return self.links[0].knots

    @property
    def order(self) -> int:
        """Polynomial order."""
        return int(self.links[0].coefficients.shape[1]) - 1

    def at(self, t: ArrayLike, derivative: int = 0) -> FloatArray:
        """``(n, N - 2)`` directions (or their ``derivative``-th time derivative) at times ``t``."""
        times = np.asarray(t, dtype=float).reshape(-1)
        return np.stack([p(times, derivative) for p in self.links], axis=-1)


class _Anchors(NamedTuple):
    """The motion's continuous joint path at increasing executed ``times`` ``(m,)`` (seconds): ``q``
    ``(m, N)`` radians; ``base``: the indices of the even grid in ``times`` (None: they are all of it)."""

    times: FloatArray
    q: FloatArray
    base: NDArray[np.intp] | None

    def at(self, t: FloatArray) -> FloatArray:
        """``(n, N)`` the path interpolated linearly at times ``t`` (n,), seconds (the end values outside)."""
        return np.stack([np.interp(t, self.times, self.q[:, j]) for j in range(self.q.shape[1])], axis=-1)


class JointState(NamedTuple):
    """Joint angles (rad), speeds (rad/s) and accelerations (rad/s²), each ``(n, N)``."""

    q: FloatArray
    dq: FloatArray
    ddq: FloatArray


@dataclass(frozen=True)
class ArmMotion:
    """What an arm executes: its tip's motion, the free directions, one elbow sign.

    Attributes:
        arm: the arm.
        tip: the tip's motion, a :class:`~arm_plan.trajectory.polynomial.Trajectory` or a
            :class:`~arm_plan.trajectory.time_law.TimedPath` (then ``free`` is in path time).
        elbow: the elbow sign of links 1 and 2, held throughout.
        free: the free directions (None for two joints).
    """

    arm: Arm
    tip: Trajectory | TimedPath
    elbow: ElbowSign
    free: FreeDirections | None = None

    def __post_init__(self) -> None:
        want = self.arm.dof - 2
        have = 0 if self.free is None else self.free.count
        if want != have:
            raise TrajectoryError(f"an arm of {self.arm.dof} joints needs {want} free directions, got {have}")
        path = self.tip.path if isinstance(self.tip, TimedPath) else self.tip
        if self.free is not None and not abs(self.free.duration - path.duration) <= 1e-12 * max(1.0, path.duration):
            raise TrajectoryError(f"the free directions last {self.free.duration!r} s, the tip's path {path.duration!r} s")
        # (the durations' sums may differ by rounding: the last segment of each holds its end)

    @property
    def duration(self) -> float:
        """Executed duration, seconds."""
        return self.tip.duration

    def _free(self, t: FloatArray, derivatives: int) -> list[FloatArray]:
        """Free directions and their executed-time derivatives up to ``derivatives`` at ``t``."""
        n = t.size
        if self.free is None:
            return [np.empty((n, 0)) for _ in range(derivatives + 1)]
        if not isinstance(self.tip, TimedPath):
            return [self.free.at(t, d) for d in range(derivatives + 1)]
        point = self.tip.law.at(t)
        f = [self.free.at(point.s, d) for d in range(derivatives + 1)]
        out = [f[0]]
        if derivatives >= 1:
            out.append(f[1] * point.sdot[:, None])
        if derivatives >= 2:
            out.append(f[2] * (point.sdot**2)[:, None] + f[1] * point.sddot[:, None])
        return out

    def free_at(self, t: ArrayLike) -> FloatArray | None:
        """``(n, N - 2)`` the free directions at executed times ``t`` (radians); None for two joints."""
        return None if self.free is None else self._free(_times(t, self.duration), 0)[0]

    def configurations(self, t: ArrayLike) -> FloatArray:
        """``(n, N)`` joint angles in radians at times ``t`` (seconds, any order): the whole turns of
        the motion's continuous joint path (the module's *Whole turns*), whichever times are asked.

        Raises:
            UnreachableError: the arm cannot follow the motion (out of reach, singular, limits) at
                one of the times (named first), or elsewhere along it.
            TrajectoryError: a time is not a finite number, or is outside ``[0, duration]``
                (beyond ``TIME_TOLERANCE``).
        """
        times = _times(t, self.duration)
        return self._angles(times, self.tip.position(times), self.free_at(times))

    def state(self, t: ArrayLike) -> JointState:
        """Joint angles (as :meth:`configurations`), speeds and accelerations at times ``t``
        (seconds), from the exact derivatives of the tip and the free directions."""
        times = _times(t, self.duration)
        f, df, ddf = self._free(times, 2)
        q = self._angles(times, self.tip.position(times), f if self.free is not None else None)
        dq, ddq = self.arm.joint_motion(q, self.tip.velocity(times), self.tip.acceleration(times), df, ddf)
        return JointState(q, dq, ddq)

    @cached_property
    def _ik(self) -> InverseKinematics:
        """The arm's inverse kinematics (its angles and limit check apart)."""
        return InverseKinematics(self.arm.planar, self.arm.lower, self.arm.upper, self.arm.joint_names)

    @cached_property
    def _grid(self) -> FloatArray:
        """The anchors' even grid of executed times, seconds: every ``ANCHOR_DT``, at most ``MAX_ANCHORS``."""
        return self.tip.sample_times(max(ANCHOR_DT, self.duration / (MAX_ANCHORS - 1)))

    def _anchors(self, points: FloatArray | None = None, free: FloatArray | None = None) -> _Anchors:
        """The anchor table (module docstring), computed on first use: the even grid, halved where
        a joint steps more than ``ANCHOR_STEP``; ``points`` and ``free``: the tip and the free
        directions at the grid, when the caller has them already.

        Raises:
            UnreachableError: the arm cannot follow the motion at an anchor, or a joint still steps
                more than ``ANCHOR_STEP`` after ``ANCHOR_HALVINGS`` halvings.
        """
        cached: _Anchors | None = self.__dict__.get("_anchor_table")
        if cached is not None:
            return cached
        times = grid = self._grid
        if points is None:
            points, free = self.tip.position(grid), self.free_at(grid)
        halvings = 0
        while True:
            q = self._ik.angles(points, self.elbow, times, True, free)
            step = q[1:] - q[:-1]
            if max(step.max(initial=0.0), -step.min(initial=0.0)) <= ANCHOR_STEP:  # (whole-array reductions: fast)
                table = _Anchors(times, q, None if times is grid else np.searchsorted(times, grid))
                object.__setattr__(self, "_anchor_table", table)  # a cache: the motion itself is unchanged
                return table
            wide = np.flatnonzero((np.abs(step) > ANCHOR_STEP).any(axis=1))
            if halvings == ANCHOR_HALVINGS:
                i = int(wide[0])
                j = int(np.argmax(np.abs(step[i])))
                raise UnreachableError(
                    f"joint {self.arm.joint_names[j]!r} turns {abs(step[i, j]):.6g} rad between t = {times[i]:.12g} and "
                    f"{times[i + 1]:.12g} s: the arm cannot follow the motion continuously there",
                    time=float(times[i]),
                )
            halvings += 1
            times = np.sort(np.concatenate([times, (times[wide] + times[wide + 1]) / 2]))
            points, free = self.tip.position(times), self.free_at(times)

    def _angles(self, times: FloatArray, points: FloatArray, free: FloatArray | None) -> FloatArray:
        """``(n, N)`` joint angles at ``times`` with the tip at ``points`` and the free directions
        ``free``: the anchors' whole turns, the limits checked."""
        if times.shape == self._grid.shape and np.array_equal(times, self._grid):
            anchors = self._anchors(points, free)  # the grid's own continuous path: no second IK
            q = anchors.q.copy() if anchors.base is None else anchors.q[anchors.base]
        else:
            q = self._ik.angles(points, self.elbow, times, True, free)  # these times' own refusals first
            if times.size:
                q = nearest_turns(q, self._anchors().at(times))
        self._ik.check_limits(q, points, self.elbow, times)
        return q


def _times(t: ArrayLike, duration: float) -> FloatArray:
    """``t`` as a flat array of seconds, refused (:class:`TrajectoryError`) when a time is not
    finite or lies outside ``[0, duration]`` by more than rounding (``TIME_TOLERANCE`` relative):
    the motion (its anchors' whole turns) exists only there."""
    times = np.asarray(t, dtype=float).reshape(-1)
    if not np.all(np.isfinite(times)):
        bad = times[~np.isfinite(times)][0]
        raise TrajectoryError(f"a motion's times must be finite numbers of seconds, got {bad!r}")
    slack = TIME_TOLERANCE * max(1.0, duration)
    outside = (times < -slack) | (times > duration + slack)
    if outside.any():
        raise TrajectoryError(f"a motion's times must lie in [0, {duration!r}] s, got {times[outside][0]!r}")
    return times
