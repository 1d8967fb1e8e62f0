"""Time-optimal retiming along the planned path (``--retime optimal``, design.md 9; issue 22).

The path p(s) (the plan's trajectory, s its own time in seconds) is kept; a new monotone time law
s(t) (:class:`~arm_plan.trajectory.time_law.TimeLaw`) makes it as fast as every joint's velocity,
acceleration and effort limit allow.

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

**Reachability** (TOPP-RA, Pham and Pham 2018). Backward from the end, the controllable set of
x_i is the x_i for which some u meets stage i's constraints and lands in the next controllable
set; forward from the start, each stage takes the largest such u (greedy). Each stage's 2-D linear
programme is solved exactly in closed form (:class:`_Stages`): a row bounds u from above or below
by an affine function of x, so the feasible x are cut by every pair of a lower and an upper bound,
and the landing condition adds bounds affine in the next set's ends. Our own code, not the
``toppra`` library: it is exact where toppra's Seidel solver needs tolerances and fails on paths
that rest with vanishing derivatives (``tests/toppra_reference.py``), and it imposes the
constraints on whole intervals with one-sided knot values, which toppra's grid-point collocation
cannot. ``toppra`` 0.6 is the independent reference of the tests and ``benchmarks/retime.py``.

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
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.chain import ChainMotion, chain_pieces
from arm_plan.dynamics.model import PlanarModel, joint_motion, torques, torques_rnea
from arm_plan.dynamics.peaks import SINGULAR_SIN, JointLimits, JointProfile, joint_profile
from arm_plan.dynamics.tip_peaks import TipLimits, TipProfile, tip_profile
from arm_plan.errors import PlanningError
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
#: Stages whose LP tables are built at once (bounds the memory of the pair tables).
STAGE_CHUNK = 64
#: Rounds of tightening the intervals that exceed a limit before slowing the whole law.
REPAIR_ROUNDS = 4
#: Excess over a limit (relative) left to the uniform slow-down rather than another round.
SLOW_DOWN_BELOW = 1e-6
#: Most uniform slow-downs tried to bring the continuous peaks within the limits.
MAX_SLOWDOWNS = 40
#: A row's u coefficient this small relative to its x coefficient times the interval counts as 0
#: (it bounds x alone).
TINY_ROW = 1e-13
#: A row's u coefficient at or below this counts as 0 whatever its x coefficient (keeps g = γ/α finite).
TINY_ALPHA = 1e-200


class TimeLawError(PlanningError):
    """No time law along this path meets the limits (exit 3)."""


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


class _Rows:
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


class _Stages:
    r"""Each stage's constraints on (u, x) in the form used by both passes (module docstring).

    Row r of stage i reads :math:`\alpha u + \beta x \le \gamma` with :math:`\gamma` the stage's
    bound (1, or less where tightened) minus c. A row with :math:`\alpha > 0` bounds u from above by
    :math:`g - h x` (``g = γ/α``, ``h = β/α``), one with :math:`\alpha < 0` from below, one with
    :math:`\alpha = 0` bounds x alone. A stage's feasible x (some u meets every row) is cut by every
    pair of a lower and an upper row and by the x-only rows.

    **Backward step.** With the next set :math:`[l, h_+]`, :math:`x + u / w \in [l, h_+]`
    (:math:`w = 1 / 2\Delta`) pairs with every row: a lower row needs
    :math:`(w - h) x \le w h_+ - g`, an upper row :math:`(h - w) x \le g - w l`. Each is a bound
    on x affine in :math:`h_+` or :math:`l`, tabulated per stage by its sign (``_Affine``), so a
    step is a few vector operations.
    """

    def __init__(self, rows: _Rows, grid: FloatArray):
        alpha = rows.a.copy()
        # a row's u term is dropped only when it is negligible next to its own x term over the
        # interval (u ~ x / delta): near a rest q' vanishes and every row there is small, but its
        # u term is what bounds u (and so x between grid points) where no acceleration limit does
        delta = np.append(np.diff(grid), 0.0)[:, np.newaxis]
        tiny = np.maximum(TINY_ROW * np.abs(rows.b) * delta, TINY_ALPHA)
        alpha[np.abs(alpha) <= tiny] = 0.0
        self.alpha, self.beta, self.c = alpha, rows.b, rows.c
        self.upper, self.lower = alpha > 0, alpha < 0
        with np.errstate(divide="ignore", invalid="ignore"):
            self.h = np.where(alpha != 0, rows.b / alpha, 0.0)
        self.w = 0.5 / np.append(np.diff(grid), np.inf)  # 1 / (2 delta_i); the last stage has none
        self.bound = np.full(grid.size, np.nan)
        self.g = np.zeros_like(alpha)
        self.feasible = np.zeros((grid.size, 2))

    def set_bound(self, bound: FloatArray) -> None:
        """Hold stage i's rows to ``bound[i]``; only stages whose bound changed are recomputed."""
        changed = np.flatnonzero(bound != self.bound)
        if not changed.size:
            return
        alpha, gamma = self.alpha[changed], bound[changed, np.newaxis] - self.c[changed]
        with np.errstate(divide="ignore", invalid="ignore"):
            self.g[changed] = np.where(alpha != 0, gamma / alpha, 0.0)
        flat = alpha == 0
        lo, hi = _x_range(
            np.zeros(changed.size), np.full(changed.size, np.inf), np.where(flat, self.beta[changed], 0.0), np.where(flat, gamma, 0.0)
        )
        for start in range(0, changed.size, STAGE_CHUNK):  # chunks: the pair tables are m^2 per stage
            part = slice(start, start + STAGE_CHUNK)
            rows = changed[part]
            lower, upper, g, h = self.lower[rows], self.upper[rows], self.g[rows], self.h[rows]
            pair = lower[:, :, None] & upper[:, None, :]  # (stages, lower k, upper l)
            p = np.where(pair, h[:, None, :] - h[:, :, None], 0.0).reshape(rows.size, -1)
            r = np.where(pair, g[:, None, :] - g[:, :, None], 0.0).reshape(rows.size, -1)
            self.feasible[rows] = np.stack(_x_range(lo[part], hi[part], p, r), axis=1)
        self.bound = bound.copy()
        w = self.w[:-1, np.newaxis]
        self.by_high = _Affine(self.lower[:-1], w - self.h[:-1], w, -self.g[:-1])  # w h_next - g
        self.by_low = _Affine(self.upper[:-1], self.h[:-1] - w, -w, self.g[:-1])  # g - w l_next

    def controllable(self, end: tuple[float, float]) -> FloatArray:
        """``(N + 1, 2)`` controllable sets of x (backward pass); NaN from the first empty one down."""
        n = self.g.shape[0] - 1
        sets = np.full((n + 1, 2), np.nan)
        lo_next, hi_next = max(end[0], self.feasible[n, 0]), min(end[1], self.feasible[n, 1])
        sets[n] = lo_next, hi_next
        for i in range(n - 1, -1, -1):
            if not lo_next <= hi_next:
                break
            lo_a, hi_a = self.by_high.cut(i, hi_next)
            lo_b, hi_b = self.by_low.cut(i, lo_next)
            lo_next = max(self.feasible[i, 0], lo_a, lo_b)
            hi_next = min(self.feasible[i, 1], hi_a, hi_b)
            sets[i] = lo_next, hi_next
        return sets

    def forward(self, sets: FloatArray, x_start: float) -> FloatArray:
        """Squared path speeds at the grid points: from ``x_start``, the largest u at every stage
        that keeps the next x controllable (forward pass)."""
        n = self.g.shape[0] - 1
        xs = np.empty(n + 1)
        xs[0] = x_start
        caps_g = np.where(self.upper, self.g, np.inf)
        caps_h = np.where(self.upper, self.h, 0.0)
        for i in range(n):
            x, w = xs[i], self.w[i]
            u = min((sets[i + 1, 1] - x) * w, float(np.min(caps_g[i] - caps_h[i] * x)))
            xs[i + 1] = min(max(x + u / w, sets[i + 1, 0], 0.0), sets[i + 1, 1])
        return xs


class _Affine:
    """Bounds ``p x <= a y + b`` per stage (``mask`` picks its rows), tabulated by the sign of p:
    ``cut(i, y)`` gives stage i's ``(lowest, highest)`` x for a value y of the next set's end."""

    def __init__(self, mask: NDArray[np.bool_], p: FloatArray, a: FloatArray, b: FloatArray):
        a = np.broadcast_to(a, p.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            slope, offset = a / p, b / p
        up, down, flat = mask & (p > 0), mask & (p < 0), mask & (p == 0)
        self.up_slope, self.up_offset = np.where(up, slope, 0.0), np.where(up, offset, np.inf)
        self.down_slope, self.down_offset = np.where(down, slope, 0.0), np.where(down, offset, -np.inf)
        self.flat_a, self.flat_b = np.where(flat, a, 0.0), np.where(flat, b, 0.0)

    def cut(self, i: int, y: float) -> tuple[float, float]:
        highest = float(np.min(self.up_slope[i] * y + self.up_offset[i]))
        lowest = float(np.max(self.down_slope[i] * y + self.down_offset[i]))
        if np.any(self.flat_a[i] * y + self.flat_b[i] < 0):
            return lowest, -math.inf
        return lowest, highest


def _x_range(lo: FloatArray, hi: FloatArray, p: FloatArray, r: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per row i, ``[lo, hi]`` cut by every ``p x <= r`` of that row (empty: lo > hi)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = r / p
    upper = np.where(p > 0, bound, np.inf).min(axis=1, initial=np.inf)
    lower = np.where(p < 0, bound, -np.inf).max(axis=1, initial=-np.inf)
    impossible = np.any((p == 0) & (r < 0), axis=1)
    new_lo = np.maximum(lo, lower)
    new_hi = np.where(impossible, -np.inf, np.minimum(hi, upper))
    return new_lo, new_hi


def _solve(stages: _Stages, grid: FloatArray, sd_start: float, sd_end: float, bound: FloatArray) -> FloatArray:
    """Path speeds at the grid points from TOPP-RA's two passes (module docstring); stage i's rows
    are held to ``bound[i]`` (1, or less where an interval is tightened)."""
    stages.set_bound(bound)
    sets = stages.controllable((sd_end**2, sd_end**2))
    x_start = sd_start**2
    if not (sets[0, 0] <= x_start <= sets[0, 1] * (1 + 1e-12) + 1e-300):
        bad = np.flatnonzero(~(sets[:, 0] <= sets[:, 1]))
        where = f" near path time s = {float(grid[bad[-1]]):.6g} s" if bad.size else " at the start"
        raise TimeLawError(f"no time law along the path meets the limits{where}")
    xs = stages.forward(sets, min(x_start, sets[0, 1]))
    speeds: FloatArray = np.sqrt(np.maximum(xs, 0.0))
    return speeds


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
    stages = _Stages(_Rows(quantities, path, grid, limits if joints else None, gravity, tip), grid)
    ends = _end_speed(end_velocities[0]), _end_speed(end_velocities[1])
    measure = _Measure(arm if joints else None, path, elbow, gravity, limits, planar, tip, free if chain else None)
    bound = np.ones(grid.size)
    first = math.nan
    for _ in range(REPAIR_ROUNDS):  # tighten the intervals whose continuous peaks exceed a limit
        law = TimeLaw.from_grid(grid, _solve(stages, grid, *ends, bound))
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
