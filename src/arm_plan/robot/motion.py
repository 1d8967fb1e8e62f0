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
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.errors import TrajectoryError
from arm_plan.trajectory.polynomial import PiecewisePolynomial, traj_gen
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import ElbowSign, FloatArray

if TYPE_CHECKING:
    from arm_plan.robot.arm import Arm
    from arm_plan.trajectory.polynomial import Trajectory

__all__ = ["ArmMotion", "FreeDirections", "JointState"]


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
        return None if self.free is None else self._free(np.asarray(t, dtype=float).reshape(-1), 0)[0]

    def configurations(self, t: ArrayLike) -> FloatArray:
        """``(n, N)`` joint angles in radians at times ``t`` (seconds, a time series: continuous).

        Raises:
            UnreachableError: the arm cannot follow the motion (out of reach, singular, limits).
        """
        times = np.asarray(t, dtype=float).reshape(-1)
        return self.arm.inverse_kinematics(self.tip.position(times), self.elbow, times, True, self.free_at(times))

    def state(self, t: ArrayLike) -> JointState:
        """Joint angles, speeds and accelerations at times ``t`` (seconds), from the exact
        derivatives of the tip and the free directions."""
        times = np.asarray(t, dtype=float).reshape(-1)
        f, df, ddf = self._free(times, 2)
        q = self.arm.inverse_kinematics(self.tip.position(times), self.elbow, times, True, f if self.free is not None else None)
        dq, ddq = self.arm.joint_motion(q, self.tip.velocity(times), self.tip.acceleration(times), df, ddf)
        return JointState(q, dq, ddq)
