"""The two-joint closed forms (:mod:`arm_plan.dynamics.model`) as a kernel of the peak search
(:mod:`arm_plan.dynamics.peak_search`): the tip's polynomials per segment, the joints' absolute
speeds, accelerations and torques at given times (:func:`evaluate`: rad/s, rad/s^2, N m), and the
pieces of a two-joint motion (its segments, or a time law's intervals).

**Singularity.** Where :math:`|\\sin(a_2 - a_1)| \\le` ``SINGULAR_SIN`` (arm stretched or folded, or
a point out of reach) the joint rates are unbounded: such values are ``inf`` instead of a division
by zero.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.model import SINGULAR_SIN, PlanarModel, joint_motion, torques
from arm_plan.dynamics.peak_search import Pieces
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = ["TwoJoint", "evaluate", "two_joint_pieces"]


class _TipPolynomials:
    """Ascending local-time coefficients of the tip's position, velocity and acceleration per segment."""

    def __init__(self, trajectory: Trajectory):
        order = trajectory.order
        stacked = np.zeros((len(trajectory.durations), 3, 2, order + 1))  # (segment, derivative, axis, power)
        for axis, poly in enumerate((trajectory.x, trajectory.y)):
            c = poly.coefficients
            for d in range(3):
                powers = np.arange(d, order + 1)
                falling = np.ones(powers.size)
                for j in range(d):
                    falling *= powers - j
                stacked[:, d, axis, : powers.size] = c[:, d:] * falling
        self.coefficients = stacked
        self.knots = trajectory.knots

    def __call__(self, segment: NDArray[np.intp], times: FloatArray) -> FloatArray:
        """``(3, n, 2)`` position, velocity, acceleration at ``times`` (s), each in its ``segment``."""
        local = (times - self.knots[segment])[:, np.newaxis, np.newaxis]
        c = self.coefficients[segment]  # (n, 3, 2, P+1)
        value = c[..., -1].copy()
        for i in range(c.shape[-1] - 2, -1, -1):
            value = value * local + c[..., i]
        return np.moveaxis(value, 1, 0)


def evaluate(
    planar: PlanarModel,
    elbow: int,
    trajectory: Trajectory | Callable[[NDArray[np.intp], FloatArray], FloatArray],
    gravity: Sequence[float],
    segment: NDArray[np.intp],
    times: FloatArray,
    static: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """``(n, 3, 2)`` absolute joint speeds, accelerations and torques at ``times`` (s), each in ``segment``;
    and ``(n,)`` |sin(a2 - a1)|. Singular points give ``inf``. ``static``: the arm held still at each
    point (q̇ = q̈ = 0), so the torques are gravity's alone."""
    tip = _TipPolynomials(trajectory) if isinstance(trajectory, Trajectory) else trajectory
    position, velocity, acceleration = tip(np.asarray(segment), np.asarray(times, dtype=float))
    if static:
        velocity = acceleration = np.zeros_like(position)
    motion = joint_motion(planar, elbow, position, velocity, acceleration)
    s = np.abs(motion.sin_elbow)
    singular = (s <= SINGULAR_SIN) & (not static)
    qdot = np.where(singular[:, np.newaxis], 0.0, motion.qdot)
    qddot = np.where(singular[:, np.newaxis], 0.0, motion.qddot)
    tau = torques(planar, motion.q, qdot, qddot, gravity)
    values = np.abs(np.stack([qdot, qddot, tau], axis=1))
    values[singular] = np.inf
    return values, s


class TwoJoint:
    """The two-joint closed forms (:mod:`arm_plan.dynamics.model`) as a search kernel."""

    dof = 2

    def __init__(
        self,
        planar: PlanarModel,
        elbow: int,
        tip: Callable[[NDArray[np.intp], FloatArray], FloatArray],
        gravity: Sequence[float],
        static: bool,
    ):
        self.planar, self.elbow, self.tip, self.gravity, self.static = planar, elbow, tip, gravity, static
        self.has_inertia = planar.has_inertia

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        return evaluate(self.planar, self.elbow, self.tip, self.gravity, piece, times, self.static)

    def velocities(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        position, velocity, acceleration = self.tip(piece, times)
        motion = joint_motion(self.planar, self.elbow, position, velocity, np.zeros_like(acceleration))
        return motion.qdot, motion.q

    def impulse(self, q: FloatArray, delta: FloatArray) -> FloatArray:
        return torques(self.planar, q, np.zeros_like(q), delta, (0.0, 0.0, 0.0))


def two_joint_pieces(motion: Trajectory | TimedPath) -> tuple[Pieces, Callable[[NDArray[np.intp], FloatArray], FloatArray]]:
    """The pieces of a two-joint motion and the tip's ``(3, n, 2)`` position, velocity, acceleration in them."""
    if isinstance(motion, TimedPath):
        times = motion.law.times
        return Pieces(times[:-1], np.diff(times), motion.segment, len(motion.path.durations)), motion.tip
    count = len(motion.durations)
    return Pieces(motion.knots[:-1], motion.durations, np.arange(count), count), _TipPolynomials(motion)
