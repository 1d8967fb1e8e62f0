"""The constraint rows of time-optimal retiming (:mod:`arm_plan.retime.optimal`): every joint's and
the tip's limits along the path as rows ``a u + b x + c <= 1`` per grid point, on the grid of
:func:`path_grid`.

**Path constraints.** With :math:`x = \\dot s^2` and :math:`u = \\ddot s`, and q', q'' the joint
path's derivatives in s (the closed-form inverse kinematics of p', p'',
:func:`arm_plan.dynamics.model.joint_motion`):

.. math::

    \\dot q = q' \\dot s, \\qquad \\ddot q = q' u + q'' x, \\qquad
    \\tau = \\underbrace{M q'}_{a(s)} u + \\underbrace{(M q'' + C(q, q') q')}_{b(s)} x + \\underbrace{g(q)}_{c(s)},

each computed by :func:`arm_plan.dynamics.model.torques` (a = τ(q, 0, q') and b = τ(q, q', q'')
without gravity, c = τ(q, 0, 0)). Velocity limits bound :math:`q'^2 x`; acceleration and effort
limits are linear in (u, x).

**Path quantities** (:class:`PathQuantities`: the rows are built the same way whatever the arm).
Two joints (:class:`TwoJointPath`): q, q', q'' by the closed forms above. Arms of 3 or more
joints (:class:`ChainPath`): the path is the tip p(s) and the free directions f(s) of links 3..N
(both in path seconds), and q(s), q'(s), q''(s) are exactly the plan's own joint motion and its
speeds and accelerations at time s (:class:`~arm_plan.robot.motion.ArmMotion`, evaluated one-sided
in its piece, :class:`~arm_plan.dynamics.chain.ChainMotion`); a, b, c by Pinocchio's RNEA
(:func:`arm_plan.dynamics.model.torques_rnea`: a = rnea(q, 0, q'), b = rnea(q, q', q'') without
gravity, c = rnea(q, 0, 0) with it). q'' jumps at the free directions' knots as well as the tip's,
so the grid holds both (``path_grid``'s ``extra``), on ``CHAIN_GRID_POINTS`` intervals, and the
executed peaks are those of the ArmMotion under the law (its pieces are the law's intervals).

**Tip limits** (``tip_speed`` v, ``tip_acceleration`` A; any end-effector, a point too). With p', p''
the tip path's derivatives in s, :math:`|\\dot{\\mathbf x}|^2 = |p'|^2 x \\le v^2` is first order like
a joint velocity limit. The acceleration :math:`\\ddot{\\mathbf x} = p' u + p'' x` must stay in the
disc of radius A, a norm constraint that is not linear in (u, x): it is replaced by the regular
``TIP_POLYGON_SIDES``-gon inscribed in the disc (16 rows :math:`n_k \\cdot \\ddot{\\mathbf x} \\le A
\\cos(\\pi/16)`, normals :math:`n_k` at angles 2πk/16), which is inside the disc (the limit is kept)
and keeps at least cos(π/16) = 98.08% of it in every direction: where the tip acceleration binds
the time cost is at most :math:`1/\\sqrt{\\cos(\\pi/16)}` = 1.0097x. The continuous check below
is against the disc itself.

**Discretisation.** The grid holds every knot of the path and splits each segment evenly
(``GRID_POINTS`` over the whole path, at least ``MIN_PER_SEGMENT`` per segment). On grid interval
i the law has constant u and :math:`x(s) = x_i + 2 u (s - s_i)` (the law's own structure, so what
is optimised is exactly what is executed), and every constraint is imposed at ``LAMBDAS`` (five
points, both ends included) of the interval, each evaluated with the interval's own polynomial
segment: one-sided values at the knots. Each constraint is then linear in (u, x_i).
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.chain import ChainMotion, chain_pieces
from arm_plan.dynamics.model import PlanarModel, joint_motion, torques, torques_rnea
from arm_plan.dynamics.peaks import SINGULAR_SIN, JointLimits
from arm_plan.dynamics.tip_peaks import TipLimits
from arm_plan.retime.problem import TimeLawError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray

__all__ = [
    "CHAIN_GRID_POINTS",
    "GRID_POINTS",
    "KNOT_MERGE",
    "LAMBDAS",
    "MIN_PER_SEGMENT",
    "TIP_POLYGON_SIDES",
    "ChainPath",
    "PathQuantities",
    "Rows",
    "TwoJointPath",
    "path_grid",
    "tip_polygon",
]

#: Grid intervals over the whole path (split among segments by duration).
GRID_POINTS = 400
#: Grid intervals over the path of an arm of 3 or more joints: its free directions' knots (every
#: 0.15 s or so of path time) add a switch of the optimal law at each, where the grid's piecewise
#: constant path acceleration loses time in proportion to the interval (three_link Task 3 with
#: velocity 1 and acceleration 2: 4.712 s on 400 intervals, 4.624 s on 1000, 4.594 s on 2000).
CHAIN_GRID_POINTS = 1000
#: Fewest grid intervals per polynomial segment.
MIN_PER_SEGMENT = 8
#: Where in each grid interval the constraints are imposed (fractions of its length).
LAMBDAS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: Sides of the regular polygon inscribed in the tip acceleration's disc (module docstring).
TIP_POLYGON_SIDES = 16
#: An extra knot (free directions) this close to a path knot, relative to the duration, is that knot.
KNOT_MERGE = 1e-9


def tip_polygon(sides: int = TIP_POLYGON_SIDES) -> tuple[FloatArray, float]:
    """``(sides, 2)`` unit normals at angles 2πk/sides and the inradius factor cos(π/sides): the
    regular polygon inscribed in the unit disc is ``normals @ a <= factor``."""
    angles = 2.0 * math.pi * np.arange(sides) / sides
    return np.stack([np.cos(angles), np.sin(angles)], axis=1), math.cos(math.pi / sides)


def path_grid(path: Trajectory, points: int = GRID_POINTS, extra: FloatArray | None = None) -> FloatArray:
    """The grid in path seconds: every knot, each segment split evenly (``points`` in all).

    ``extra``: more knots (path seconds; an arm's free directions'), each piece between two knots
    of either split the same way; one within ``KNOT_MERGE`` (relative to the duration) of a path
    knot is that knot (the path's knots must be grid points exactly, :meth:`TimedPath.of`).
    """
    knots = path.knots
    if extra is not None:
        inner = np.asarray(extra, dtype=float)
        inner = inner[(inner > 0.0) & (inner < path.duration)]
        near = np.abs(inner[:, None] - knots[None, :]).min(axis=1, initial=np.inf) <= KNOT_MERGE * path.duration
        knots = np.unique(np.concatenate([knots, inner[~near]]))
    parts = [knots[:1]]
    spans = path.durations if extra is None else np.diff(knots)  # (a path's own durations: its grid as before)
    for k, span in enumerate(spans):
        n = max(MIN_PER_SEGMENT, math.ceil(points * span / path.duration))
        inner = knots[k] + span * np.arange(1, n) / n
        parts.append(inner[(inner > knots[k]) & (inner < knots[k + 1])])
        parts.append(knots[k + 1 : k + 2])
    grid: FloatArray = np.concatenate(parts)
    return grid


class PathQuantities(Protocol):
    """The joint path along the tip path, per grid interval (module docstring, "Path constraints").

    ``joints(interval, s)`` gives ``(n, N)`` q(s), q'(s) = dq/ds, q''(s) at path times ``s``, each
    evaluated one-sided with the polynomials of its grid ``interval``; ``torques`` the joint torques
    (N m) of ``(q, v, a)`` under ``gravity`` (m/s^2).
    """

    dof: int

    def joints(self, interval: NDArray[np.intp], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]: ...

    def torques(self, q: FloatArray, v: FloatArray, a: FloatArray, gravity: Any) -> FloatArray: ...


class TwoJointPath:
    """:class:`PathQuantities` of a two-joint arm: the closed-form inverse kinematics of the tip path
    (:func:`arm_plan.dynamics.model.joint_motion`) and torques (:func:`arm_plan.dynamics.model.torques`)."""

    dof = 2

    def __init__(self, planar: PlanarModel, elbow: int, path: Trajectory, grid: FloatArray):
        self.planar, self.elbow, self.path = planar, elbow, path
        self.segment = path.x.segment_index((grid[:-1] + grid[1:]) / 2)

    def joints(self, interval: NDArray[np.intp], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        p, dp, ddp = _tip_path(self.path, self.segment[interval], s)
        motion = joint_motion(self.planar, self.elbow, p, dp, ddp)
        _singular_check(np.abs(motion.sin_elbow), s)
        return motion.q, motion.qdot, motion.qddot

    def torques(self, q: FloatArray, v: FloatArray, a: FloatArray, gravity: Any) -> FloatArray:
        return torques(self.planar, q, v, a, gravity)


class ChainPath:
    """:class:`PathQuantities` of an arm of 3 or more joints: its :class:`~arm_plan.robot.motion.ArmMotion`
    along the path (tip and free directions in path time), evaluated on the pieces of
    :func:`arm_plan.dynamics.chain.chain_pieces` (the grid holds every knot of both, so each grid
    interval lies in one piece) by :class:`~arm_plan.dynamics.chain.ChainMotion`; torques by
    Pinocchio's RNEA (:func:`arm_plan.dynamics.model.torques_rnea`)."""

    def __init__(self, arm: Arm, elbow: int, path: Trajectory, free: FreeDirections, grid: FloatArray):
        motion = ArmMotion(arm, path, 1 if elbow >= 0 else -1, free)
        pieces = chain_pieces(motion)
        self.arm, self.dof = arm, arm.dof
        self.kernel = ChainMotion(motion, pieces, (0.0, 0.0, 0.0))
        middle = (grid[:-1] + grid[1:]) / 2
        self.piece = np.clip(np.searchsorted(pieces.starts, middle, side="right") - 1, 0, pieces.starts.size - 1)

    def joints(self, interval: NDArray[np.intp], s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        q, dq, ddq, sin = self.kernel.state(self.piece[interval], s)
        _singular_check(sin, s)
        return q, dq, ddq

    def torques(self, q: FloatArray, v: FloatArray, a: FloatArray, gravity: Any) -> FloatArray:
        return torques_rnea(self.arm, q, v, a, gravity)


def _singular_check(sin: FloatArray, s: FloatArray) -> None:
    singular = ~(sin > SINGULAR_SIN)
    if np.any(singular):
        where = float(s[int(np.argmax(singular))])
        raise TimeLawError(f"no time law helps: the arm is singular (stretched or folded) at path time s = {where:.6g} s")


class Rows:
    """Constraint rows ``a u + b x_i + c <= 1`` per grid point (``(N + 1, m)`` each; module docstring):
    the joints' (with an arm and joint limits), then the tip's."""

    def __init__(
        self, joints: PathQuantities | None, path: Trajectory, grid: FloatArray, limits: JointLimits | None, gravity: Any, tip: TipLimits
    ):
        n = grid.size - 1
        lam = np.asarray(LAMBDAS)
        span = np.diff(grid)
        s = (grid[:-1, None] + lam * span[:, None]).reshape(-1)  # (n * L,)
        s[lam.size - 1 :: lam.size] = grid[1:]  # interval ends exactly at the next grid point
        interval = np.repeat(np.arange(n), lam.size)
        segment = np.repeat(path.x.segment_index((grid[:-1] + grid[1:]) / 2), lam.size)
        offset = np.tile(2.0 * lam, n) * np.repeat(span, lam.size)  # 2 (s - s_i)
        a: list[FloatArray] = []
        b: list[FloatArray] = []
        c: list[FloatArray] = []
        self.quantities = joints if joints is not None and limits is not None and limits.any else None
        if self.quantities is not None:
            assert limits is not None
            self._joint_rows(self.quantities, interval, s, offset, limits, gravity, (a, b, c))
        _, dp, ddp = _tip_path(path, segment, s)
        _tip_rows(tip, dp, ddp, offset, (a, b, c))
        shape = (n, len(a) * lam.size)
        self.a, self.b, self.c = (np.zeros((n + 1, shape[1])) for _ in range(3))
        if a:
            for target, rows in ((self.a, a), (self.b, b), (self.c, c)):
                target[:n] = np.stack(rows, axis=-1).reshape(n, lam.size, len(rows)).reshape(shape)
            self._last_point(path, limits, gravity, tip, len(a))

    @staticmethod
    def _joint_rows(
        joints: PathQuantities,
        interval: NDArray[np.intp],
        s: FloatArray,
        offset: FloatArray,
        limits: JointLimits,
        gravity: Any,
        out: tuple[list[FloatArray], list[FloatArray], list[FloatArray]],
    ) -> None:
        """The joints' velocity, acceleration and effort rows, appended to ``out`` (a, b, c)."""
        a, b, c = out
        q, dq, ddq = joints.joints(interval, s)
        zero = np.zeros_like(dq)
        a_tau = joints.torques(q, zero, dq, (0.0, 0.0, 0.0))
        b_tau = joints.torques(q, dq, ddq, (0.0, 0.0, 0.0))
        c_tau = joints.torques(q, zero, zero, gravity)
        for j in range(joints.dof):
            if math.isfinite(limits.velocity[j]):
                weight = dq[:, j] ** 2 / limits.velocity[j] ** 2
                a.append(offset * weight)
                b.append(weight)
                c.append(0.0 * weight)
            for limit, (ua, xb, cc) in (
                (limits.acceleration[j], (dq[:, j], ddq[:, j], np.zeros(s.size))),
                (limits.effort[j], (a_tau[:, j], b_tau[:, j], c_tau[:, j])),
            ):
                if math.isfinite(limit):
                    for sign in (1.0, -1.0):
                        a.append(sign * (ua + offset * xb) / limit)
                        b.append(sign * xb / limit)
                        c.append(sign * cc / limit)

    def _last_point(self, path: Trajectory, limits: JointLimits | None, gravity: Any, tip: TipLimits, rows: int) -> None:
        """Rows at the last grid point: joint and tip velocity on x_N and gravity's torque (u is not
        used there, so the acceleration rows are 0)."""
        end, last = np.array([path.duration]), np.array([len(path.durations) - 1])
        column = 0
        if self.quantities is not None:
            assert limits is not None
            column = self._last_joint_point(self.quantities, limits, gravity, end)
        if math.isfinite(tip.speed):
            dp = _tip_path(path, last, end)[1]
            self.b[-1, column] = float(np.sum(dp[0] ** 2)) / tip.speed**2
            column += 1
        if math.isfinite(tip.acceleration):
            column += TIP_POLYGON_SIDES
        assert column == rows  # the same row order as the intervals' first point

    def _last_joint_point(self, joints: PathQuantities, limits: JointLimits, gravity: Any, end: FloatArray) -> int:
        """The joints' rows at the path's end, evaluated in the last grid interval."""
        q, dq, _ = joints.joints(np.array([self.a.shape[0] - 2]), end)
        c_tau = joints.torques(q, np.zeros_like(dq), np.zeros_like(dq), gravity)[0]
        column = 0
        for j in range(joints.dof):
            if math.isfinite(limits.velocity[j]):
                self.b[-1, column] = dq[0, j] ** 2 / limits.velocity[j] ** 2
                column += 1
            if math.isfinite(limits.acceleration[j]):
                column += 2
            if math.isfinite(limits.effort[j]):
                self.c[-1, column : column + 2] = (c_tau[j] / limits.effort[j], -c_tau[j] / limits.effort[j])
                column += 2
        return column


def _tip_path(path: Trajectory, segment: Any, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(n, 2)`` p, p', p'' of the tip path at path times ``s``, each in its ``segment``."""
    p, dp, ddp = (np.stack([axis.in_segment(segment, s, d) for axis in (path.x, path.y)], axis=-1) for d in range(3))
    return p, dp, ddp


def _tip_rows(
    tip: TipLimits, dp: FloatArray, ddp: FloatArray, offset: FloatArray, out: tuple[list[FloatArray], list[FloatArray], list[FloatArray]]
) -> None:
    """The tip's rows, appended to ``out`` (a, b, c): speed ``|p'|^2 x <= v^2``, then the inscribed
    polygon of the acceleration ``p' u + p'' x`` (module docstring); ``x = x_i + offset u``."""
    a, b, c = out
    if math.isfinite(tip.speed):
        weight = np.sum(dp**2, axis=1) / tip.speed**2
        a.append(offset * weight)
        b.append(weight)
        c.append(np.zeros_like(weight))
    if math.isfinite(tip.acceleration):
        normals, factor = tip_polygon()
        bound = tip.acceleration * factor
        u_term = (dp + offset[:, None] * ddp) @ normals.T / bound  # (n, sides)
        x_term = ddp @ normals.T / bound
        for k in range(normals.shape[0]):
            a.append(u_term[:, k])
            b.append(x_term[:, k])
            c.append(np.zeros(dp.shape[0]))
