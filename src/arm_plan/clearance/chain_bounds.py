"""The per-interval bounds of the certificate of an arm of N >= 3 joints
(:mod:`arm_plan.clearance.chain_certify`, whose docstring states rules 1-7): the fixed inputs and
samples of one certification (:class:`ChainRun`), the bounds on every body's, axis's and link's
speed over an interval (rules 1-5: m/s, rad/s), on how fast each (body, obstacle) clearance
changes (rule 6) and the tip's exact minima (rule 7). Every rate is inflated by ``ROUNDING``
(relative 1e-12) for the rounding of the Taylor sums.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.bounds import derivative_bounds
from arm_plan.clearance.certification import CertificationError
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.clearance.polygon_bounds import polygon_minima
from arm_plan.clearance.tip_bounds import point_minima
from arm_plan.geometry.obstacles import Obstacle, Polygon
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.types import FloatArray

__all__ = ["ROUNDING", "ChainRun", "Ends", "rate_bounds"]


#: Relative inflation of every speed bound (rounding of the Taylor sums).
ROUNDING = 1e-12


def rate_bounds(poly: PiecewisePolynomial, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Upper bounds on ``|x'(t)|`` over each interval ``[lo, hi]`` inside ``segment`` of a scalar
    piecewise polynomial (units of x per second): rule 1 of :mod:`arm_plan.clearance.chain_certify`."""
    coefficients = poly.coefficients[segment]  # (n, P + 1), ascending in local time
    order = coefficients.shape[1] - 1
    at = (lo + hi) / 2 - poly.knots[segment]
    half = (hi - lo) / 2
    total = np.zeros(lo.size)
    for j in range(1, order + 1):
        # T_j = sum_{i >= j} C(i, j) c_i at^(i - j): the j-th Taylor coefficient at the centre
        taylor = sum(math.comb(i, j) * coefficients[:, i] * at ** (i - j) for i in range(j, order + 1))
        total += j * np.abs(taylor) * half ** (j - 1)
    return total


def _times(lever: FloatArray | float, rate: FloatArray) -> FloatArray:
    """``lever * rate`` with 0 where the lever is 0 (a zero lever times an infinite rate)."""
    out: FloatArray = np.where(np.asarray(lever) == 0, 0.0, np.asarray(lever) * rate)
    return out


@dataclass(frozen=True)
class Ends:
    """Per sample: pair clearances ``c`` (n, pairs) and the joint axes then the tip ``axes``
    (n, N + 1, 2), metres."""

    c: FloatArray
    axes: FloatArray

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> Ends:
        return Ends(self.c[index], self.axes[index])

    @staticmethod
    def join(first: Ends, second: Ends) -> Ends:
        return Ends(np.concatenate([first.c, second.c]), np.concatenate([first.axes, second.axes]))


class ChainRun:
    """The fixed inputs of one certification, its per-interval bounds and what it has evaluated
    (``sampled``: ``(clearance, time, pair)`` of every evaluation's smallest)."""

    def __init__(self, engine: ClearanceEngine, motion: ArmMotion, path: Trajectory, free: FreeDirections, margin: float):
        arm = self.arm = motion.arm
        self.engine, self.path, self.free, self.elbow, self.margin = engine, path, free, motion.elbow, margin
        self.n = arm.dof
        self.lengths = np.asarray(arm.link_lengths, dtype=float)
        self.base = np.asarray(arm.base, dtype=float)
        self.k_count = len(engine.obstacles)
        count = len(engine.bodies)
        self.body_of_pair = np.repeat(np.arange(count), self.k_count)
        self.tip_pairs = np.arange((count - 1) * self.k_count, count * self.k_count)
        self.joint = np.asarray(engine.body_joints, dtype=np.intp)
        levers = np.asarray(engine.levers, dtype=float)
        axes = arm.joint_positions(np.zeros(self.n))  # (N + 1, 2) at q = 0, where the shadows are given
        self.r_minus = np.array([levers[b, j - 1] if j else 0.0 for b, j in enumerate(self.joint)])
        self.r_plus = np.zeros(count)
        for b, body in enumerate(arm.collision_bodies):
            if body.joint:
                self.r_plus[b] = body.shadow.farthest_from(axes[body.joint])
        self.sampled: list[tuple[float, float, int]] = []
        #: per obstacle, the points whose distance bounds rule 6's lever: a disc's centre, a polygon's corners
        self.points = [np.asarray(o.ccw if isinstance(o, Polygon) else [o.center], dtype=float) for o in engine.obstacles]
        #: pairs of a moving body and a polygon: rule 6 holds while apart only
        self.apart_only = np.array([isinstance(engine.obstacles[p % self.k_count], Polygon) for p in range(self.body_of_pair.size)])

    def evaluate(self, times: FloatArray) -> Ends:
        """Every pair's clearance and the wrist's reach at ``times`` (seconds of the path)."""
        points = self.path.position(times)
        q, values = self.engine.at_points(points, self.elbow, times, free=self.free.at(times))
        assert q is not None
        joints = self.arm.joint_positions(q)
        u1, u2 = joints[:, 1] - joints[:, 0], joints[:, 2] - joints[:, 1]
        sign = np.sign(u1[:, 0] * u2[:, 1] - u1[:, 1] * u2[:, 0])
        if np.any(sign != self.elbow):
            bad = int(np.flatnonzero(sign != self.elbow)[0])
            raise CertificationError(f"the elbow sign is not held at t = {times[bad]:.9g} s (expected {self.elbow:+d})")
        values = values.reshape(times.size, -1)
        i, pair = np.unravel_index(int(np.argmin(values)), values.shape)
        self.sampled.append((float(values[i, pair]), float(times[i]), int(pair)))
        return Ends(values, joints)

    def speeds(
        self, lo: FloatArray, hi: FloatArray, segments: tuple[NDArray[np.intp], NDArray[np.intp]], ends: tuple[Ends, Ends]
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Bounds over each interval (rules 1-5): ``(n, bodies)`` V_b on every body's speed (m/s),
        ``(n, N + 1)`` A_m on every axis's speed (m/s), ``(n, N)`` W_k on every link's rate (rad/s)."""
        tip_segment, free_segment = segments
        r = tuple(np.hypot(*(e.axes[:, 2] - self.base).T) for e in ends)
        lengths, dt = self.lengths, hi - lo
        s = derivative_bounds(self.path, tip_segment, lo, hi, 1)
        rates = np.empty((lo.size, self.n))  # W_k, rad/s
        rates[:, 2:] = np.stack([rate_bounds(p, free_segment, lo, hi) for p in self.free.links], axis=1)
        s_w = s + rates[:, 2:] @ lengths[2:]
        l1, l2 = lengths[0], lengths[1]
        r_min = np.maximum((r[0] + r[1] - s_w * dt) / 2, 0.0)
        r_max = (r[0] + r[1] + s_w * dt) / 2
        cos_min = (r_min**2 - l1**2 - l2**2) / (2 * l1 * l2)
        cos_max = (r_max**2 - l1**2 - l2**2) / (2 * l1 * l2)
        inside = (cos_min > -1.0) & (cos_max < 1.0)
        sin_min = np.where(inside, np.sqrt(np.clip(1.0 - np.maximum(cos_min**2, cos_max**2), 0.0, 1.0)), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            rates[:, 0] = np.where(sin_min > 0, s_w / (l1 * sin_min), np.inf)
            rates[:, 1] = np.where(sin_min > 0, s_w / (l2 * sin_min), np.inf)
        steps = rates * lengths  # (n, N): L_k W_k
        from_base = np.concatenate([np.zeros((lo.size, 1)), np.cumsum(steps, axis=1)], axis=1)  # (n, N + 1)
        from_tip = s[:, None] + np.concatenate([np.cumsum(steps[:, ::-1], axis=1)[:, ::-1], np.zeros((lo.size, 1))], axis=1)
        from_wrist = np.empty_like(from_base)
        from_wrist[:, 2] = s_w
        from_wrist[:, 1] = s_w + steps[:, 1]
        from_wrist[:, 0] = from_wrist[:, 1] + steps[:, 0]
        from_wrist[:, 3:] = s_w[:, None] + np.cumsum(steps[:, 2:], axis=1)
        axis = np.minimum(np.minimum(from_base, from_tip), from_wrist)  # A_m, m = 1 .. N + 1
        speed = np.zeros((lo.size, self.joint.size))
        for b, j in enumerate(self.joint):
            if j:
                w = rates[:, j - 1]
                speed[:, b] = np.minimum(axis[:, j - 1] + _times(self.r_minus[b], w), axis[:, j] + _times(self.r_plus[b], w))
        speed[:, -1] = s
        return speed * (1 + ROUNDING), axis * (1 + ROUNDING), rates * (1 + ROUNDING)

    def pair_rates(self, dt: FloatArray, ends: tuple[Ends, Ends], bounds: tuple[FloatArray, FloatArray, FloatArray]) -> FloatArray:
        """``(n, pairs)`` bounds (m/s) on how fast each pair's clearance changes (rule 6), at most
        V_b. A body on link k turns about axis m (k or k + 1): every material point x has
        :math:`\\dot x = \\dot j_m + \\omega_k J(x - j_m)`. Against a disc of centre o, along
        :math:`n = (x - o)/|x - o|` the turn gives :math:`\\omega_k n \\cdot J(o - j_m)`, so
        :math:`|d|x - o|/dt| \\le A_m + W_k |o - j_m|`; against a polygon P, along n from x's
        nearest point y of P, :math:`\\omega_k n \\cdot J(y - j_m)`: :math:`A_m + W_k \\max_{y \\in P}
        |y - j_m|` (a corner's), valid while the body is outside P (see
        :meth:`arm_plan.clearance.chain_certify._Open.bounds`).
        Over the interval :math:`|y - j_m| \\le (d_i + d_{i+1} + A_m \\Delta t)/2`."""
        speed, axis, rates = bounds
        out = speed[:, self.body_of_pair]
        for k, points in enumerate(self.points):
            for b, j in enumerate(self.joint[:-1]):
                if not j:
                    continue
                best = out[:, b * self.k_count + k]
                for m in (j - 1, j):  # axis j_k, then j_{k+1}
                    far = [np.hypot(*(e.axes[:, m, None, :] - points[None]).transpose(2, 0, 1)) for e in ends]  # (n, corners)
                    reach = ((far[0] + far[1]).max(axis=1) + axis[:, m] * dt) / 2
                    best = np.minimum(best, (axis[:, m] + _times(reach, rates[:, j - 1])) * (1 + ROUNDING))
                out[:, b * self.k_count + k] = best
        return out

    def tip_minima(
        self, lo: FloatArray, hi: FloatArray, segment: NDArray[np.intp], ends: tuple[Ends, Ends], enough: float
    ) -> tuple[FloatArray, NDArray[np.bool_]]:
        """``(n, obstacles)`` the tip's lower bounds: first order, raised to the exact ones (rule 7)
        where that is not above ``enough``; and per interval whether an evaluated tip clearance is
        at or below the margin. The smallest evaluated goes to ``sampled``."""
        c_lo, c_hi = ends[0].c[:, self.tip_pairs], ends[1].c[:, self.tip_pairs]
        speed = derivative_bounds(self.path, segment, lo, hi, 1) * (1 + ROUNDING)
        lower = (c_lo + c_hi - (speed * (hi - lo))[:, None]) / 2
        hit = np.zeros(lo.size, dtype=bool)
        obstacles = self.engine.obstacles
        discs = np.array([k for k, o in enumerate(obstacles) if isinstance(o, Obstacle)], dtype=np.intp)
        rows = np.flatnonzero((lower[:, discs] <= enough).any(axis=1)) if discs.size else np.empty(0, dtype=np.intp)
        found: list[tuple[NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray, FloatArray]] = []
        if rows.size:
            disc_list = [o for o in obstacles if isinstance(o, Obstacle)]
            centres = np.array([o.center for o in disc_list], dtype=float).reshape(-1, 2)
            radii = np.array([o.radius for o in disc_list], dtype=float)
            exact = point_minima(self.path, segment[rows], lo[rows], hi[rows], centres, radii, enough=enough)
            at = self.path.position(exact.time.reshape(-1)).reshape(*exact.time.shape, 2)
            value = np.hypot(*(at - centres[None]).transpose(2, 0, 1)) - radii  # evaluated here, metres
            found.append((rows, discs, exact.lower, exact.time, value))
        for k, o in enumerate(obstacles):
            rows_k = np.flatnonzero(lower[:, k] <= enough)
            if isinstance(o, Polygon) and rows_k.size:
                poly = polygon_minima(self.path, segment[rows_k], lo[rows_k], hi[rows_k], o.ccw, o.depth, enough=enough)
                found.append((rows_k, np.array([k]), poly.lower[:, None], poly.time[:, None], poly.value[:, None]))
        for r, columns, bound, time, value in found:
            lower[np.ix_(r, columns)] = np.maximum(lower[np.ix_(r, columns)], bound)
            hit[r] |= (value <= self.margin).any(axis=1)
            i, j = np.unravel_index(int(np.argmin(value)), value.shape)
            self.sampled.append((float(value[i, j]), float(time[i, j]), int(self.tip_pairs[columns[j]])))
        return lower, hit

    def target(self, tightness: float | None) -> float:
        """The bound an interval must reach, metres (see :func:`certify_motion`'s ``tightness``)."""
        if tightness is None:
            return self.margin
        return max(self.margin, min(item[0] for item in self.sampled) - tightness)
