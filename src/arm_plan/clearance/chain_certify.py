"""Certified clearance for arms of N >= 3 joints: a lower bound over the whole continuous motion.

An arm of N joints executes an :class:`~arm_plan.robot.motion.ArmMotion`: the tip p(t), the free
directions :math:`f = (a_3, \\dots, a_N)` (piecewise polynomials) and one elbow sign of links 1-2.
Every interval lies inside one segment of the tip **and** of f (the starting intervals split the
union of both knot sets) and gets a lower bound on each (body, obstacle) clearance; intervals are
split until every bound exceeds the margin, a sample is at or below it (collision), or one is
shorter than ``min_interval`` (uncertain). Axes :math:`j_1 = b .. j_N`, :math:`j_{N+1} = p`, the
wrist :math:`w = j_3`, :math:`L_k = |j_{k+1} - j_k|`, :math:`\\omega_k = \\dot a_k`, J the quarter
turn; metres, seconds, radians (derivations: docs/certification.md, "Arms of N joints").

1. :math:`S \\ge |\\dot p|` and :math:`F_k \\ge |\\omega_k|` (k >= 3) by the finite Taylor series
   at the interval's centre, :math:`\\sum_{j \\ge 1} j |T_j| h^{j-1}` per axis (:func:`rate_bounds`).
2. :math:`w = p - \\sum_{k \\ge 3} L_k u(a_k)`: :math:`|\\dot w| \\le S_w = S + \\sum_{k \\ge 3} L_k F_k`.
3. :math:`\\dot w = L_1 \\omega_1 J u_1 + L_2 \\omega_2 J u_2`, so :math:`|\\omega_{1,2}| \\le
   W_{1,2} = S_w / (L_{1,2}\\, s)`, s a lower bound on :math:`|\\sin(a_2 - a_1)|` from the range
   of :math:`|w - b|` (it moves at most :math:`S_w`) by the law of cosines; s = 0 (infinite rates,
   a split) if that range touches :math:`|L_1 - L_2|` or :math:`L_1 + L_2`, so the elbow sign
   cannot change inside a certified interval. :math:`W_k = F_k` for k >= 3.
4. Every axis: :math:`|\\dot j_m| \\le A_m`, the least of the chains of rotating link vectors
   from the base, from the wrist (:math:`S_w` plus the :math:`L_k W_k` between) and from the tip.
5. A body rigid with link k: :math:`|\\dot x| \\le V_b = \\min(A_k + R^-_b W_k, A_{k+1} + R^+_b W_k)`,
   :math:`R^\\mp_b` its shadow's farthest point from :math:`j_k` (the engine's lever) and from
   :math:`j_{k+1}`, at q = 0. The base's bodies do not move; the tip's :math:`V = S`.
6. Against a disc of centre o, every material point x has :math:`|d|x - o|/dt| \\le A_m + W_k
   |o - j_m|` (m = k, k + 1: the turning part of :math:`\\dot x` along :math:`x - o` is
   :math:`\\omega_k n \\cdot J(o - j_m)`), with :math:`|o - j_m| \\le (d_i + d_{i+1} + A_m \\Delta t)/2`.
7. First order, any convex obstacle: :math:`c \\ge (c_i + c_{i+1} - \\mathrm{rate}\\, \\Delta t)/2`;
   the tip's exact minima (:func:`~arm_plan.clearance.tip_bounds.point_minima`,
   :func:`~arm_plan.clearance.polygon_bounds.polygon_minima`) as for two joints.

Sample clearances are the engine's exact ones; rates are inflated by a relative 1e-12 (rounding).
A retimed motion (a :class:`~arm_plan.trajectory.time_law.TimedPath` tip, f in path time) visits
its path's configurations in order: the path is certified, the times mapped to executed time.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.bounds import derivative_bounds
from arm_plan.clearance.certify import Certification, CertificationError, Status, certify
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.clearance.polygon_bounds import polygon_minima
from arm_plan.clearance.tip_bounds import point_minima
from arm_plan.geometry.obstacles import Obstacle, Polygon
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import PiecewisePolynomial, Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = ["certify_motion", "rate_bounds"]

#: Most pieces an interval is split into in one round.
MAX_PIECES = 32
#: Relative inflation of every speed bound (rounding of the Taylor sums).
ROUNDING = 1e-12


def rate_bounds(poly: PiecewisePolynomial, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Upper bounds on ``|x'(t)|`` over each interval ``[lo, hi]`` inside ``segment`` of a scalar
    piecewise polynomial (units of x per second): rule 1 of the module docstring."""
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
class _Ends:
    """Per sample: pair clearances ``c`` (n, pairs) and the joint axes then the tip ``axes``
    (n, N + 1, 2), metres."""

    c: FloatArray
    axes: FloatArray

    def take(self, index: NDArray[np.intp] | NDArray[np.bool_]) -> _Ends:
        return _Ends(self.c[index], self.axes[index])

    @staticmethod
    def join(first: _Ends, second: _Ends) -> _Ends:
        return _Ends(np.concatenate([first.c, second.c]), np.concatenate([first.axes, second.axes]))


def _check(engine: ClearanceEngine, motion: ArmMotion, path: Trajectory, free: FreeDirections) -> None:
    """Refuse what the certificate does not cover (docs/certification.md, "Arms of N joints")."""
    arm, n = motion.arm, motion.arm.dof
    if engine.arm is None or engine.arm.dof != n or engine.arm.link_lengths != arm.link_lengths:
        raise CertificationError(f"the engine's arm is not the motion's arm of {n} joints")
    bodies, levers = engine.bodies, np.asarray(engine.levers, dtype=float)
    if levers.shape != (len(bodies), n) or len(engine.body_joints) != len(bodies):
        raise CertificationError(f"levers have shape {levers.shape} for {len(bodies)} bodies and {n} joints")
    if not np.all(np.isfinite(levers)) or np.any(levers < 0):
        raise CertificationError(f"levers must be finite and >= 0 metres, got {levers.tolist()}")
    if any(j not in range(n + 1) for j in engine.body_joints) or bodies[-1] != "tip":
        raise CertificationError(f"every body must move with joint 0..{n} and the last be the tip, got {engine.body_joints}")
    if tuple(b.name for b in arm.collision_bodies) != bodies[:-1]:
        raise CertificationError("the engine's bodies are not the arm's collision bodies")
    if min(arm.link_lengths) <= 0:
        raise CertificationError(f"link lengths must be > 0, got {arm.link_lengths}")
    for k, o in enumerate(engine.obstacles):
        finite = np.all(np.isfinite(o.ccw)) if isinstance(o, Polygon) else np.all(np.isfinite(o.center)) and math.isfinite(o.radius)
        if not finite or (isinstance(o, Obstacle) and o.radius < 0):
            raise CertificationError(f"obstacles[{k}] must be finite (a disc of radius >= 0 or a polygon), got {o}")
    polys = [("tip x", path.x), ("tip y", path.y), *((f"free direction {k + 3}", p) for k, p in enumerate(free.links))]
    for name, poly in polys:
        if not np.all(np.isfinite(poly.coefficients)):
            raise CertificationError(f"{name} coefficients must be finite")
    if motion.elbow not in (1, -1):
        raise CertificationError(f"the certificate needs the elbow sign held, +1 or -1, got {motion.elbow!r}")


class _ChainRun:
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

    def evaluate(self, times: FloatArray) -> _Ends:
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
        return _Ends(values, joints)

    def speeds(
        self, lo: FloatArray, hi: FloatArray, segments: tuple[NDArray[np.intp], NDArray[np.intp]], ends: tuple[_Ends, _Ends]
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

    def pair_rates(self, dt: FloatArray, ends: tuple[_Ends, _Ends], bounds: tuple[FloatArray, FloatArray, FloatArray]) -> FloatArray:
        """``(n, pairs)`` bounds (m/s) on how fast each pair's clearance changes (rule 6), at most
        V_b. A body on link k turns about axis m (k or k + 1): every material point x has
        :math:`\\dot x = \\dot j_m + \\omega_k J(x - j_m)`. Against a disc of centre o, along
        :math:`n = (x - o)/|x - o|` the turn gives :math:`\\omega_k n \\cdot J(o - j_m)`, so
        :math:`|d|x - o|/dt| \\le A_m + W_k |o - j_m|`; against a polygon P, along n from x's
        nearest point y of P, :math:`\\omega_k n \\cdot J(y - j_m)`: :math:`A_m + W_k \\max_{y \\in P}
        |y - j_m|` (a corner's), valid while the body is outside P (see :meth:`_Open.bounds`).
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
        self, lo: FloatArray, hi: FloatArray, segment: NDArray[np.intp], ends: tuple[_Ends, _Ends], enough: float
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


@dataclass(frozen=True)
class _Open:
    """The intervals still open: ends (seconds), segments of the tip and of the free directions,
    samples at both ends, the tip's lower bounds (inherited by pieces: a subset's minimum is
    larger) and whether a tip clearance evaluated inside was at or below the margin."""

    lo: FloatArray
    hi: FloatArray
    tip_segment: NDArray[np.intp]
    free_segment: NDArray[np.intp]
    ends_lo: _Ends
    ends_hi: _Ends
    tip_lower: FloatArray
    tip_hit: NDArray[np.bool_]

    def take(self, rows: NDArray[np.intp] | NDArray[np.bool_]) -> _Open:
        """The intervals ``rows`` (indices or a mask)."""
        return _Open(*(getattr(self, f.name)[rows] if f.name[:4] != "ends" else getattr(self, f.name).take(rows) for f in fields(self)))

    def split(self, pieces: NDArray[np.int_], run: _ChainRun) -> _Open:
        """Interval ``i`` cut into ``pieces[i]`` equal ones, with new samples at the inner cuts."""
        parent = np.repeat(np.arange(self.lo.size), pieces)
        first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
        j = np.arange(parent.size) - first[parent]
        width = (self.hi - self.lo)[parent] / pieces[parent]
        last = j == pieces[parent] - 1
        new_lo = np.where(j == 0, self.lo[parent], self.lo[parent] + j * width)
        new_hi = np.where(last, self.hi[parent], self.lo[parent] + (j + 1) * width)
        inner = j > 0
        cuts = run.evaluate(new_lo[inner])
        cut_index = np.cumsum(inner) - 1
        lo_index = np.where(inner, self.lo.size + cut_index, parent)
        hi_index = np.where(last, parent, self.lo.size + cut_index + 1)
        ends = (_Ends.join(self.ends_lo, cuts).take(lo_index), _Ends.join(self.ends_hi, cuts).take(hi_index))
        return replace(self.take(parent), lo=new_lo, hi=new_hi, ends_lo=ends[0], ends_hi=ends[1])

    def bounds(self, run: _ChainRun) -> FloatArray:
        """``(n,)`` each interval's lower bound over every pair (rule 7), metres."""
        dt = self.hi - self.lo
        ends = (self.ends_lo, self.ends_hi)
        speeds = run.speeds(self.lo, self.hi, (self.tip_segment, self.free_segment), ends)
        both = self.ends_lo.c + self.ends_hi.c
        with np.errstate(invalid="ignore"):
            pair = (both - run.pair_rates(dt, ends, speeds) * dt[:, None]) / 2
            rigid = (both - speeds[0][:, run.body_of_pair] * dt[:, None]) / 2
        # Against a polygon rule 6 holds while the body is outside it. With both ends outside, a
        # bound > 0 shows it stays outside: reaching 0 at t* (first) and leaving at t** (last)
        # needs c_i <= L (t* - t_i) and c_{i+1} <= L (t_{i+1} - t**), so a bound <= 0. Else V_b.
        outside = (pair > 0) & (self.ends_lo.c > 0) & (self.ends_hi.c > 0)
        pair = np.where(run.apart_only & ~outside, rigid, pair)
        pair = np.where(np.isnan(pair), -np.inf, pair)
        pair[:, run.tip_pairs] = np.maximum(pair[:, run.tip_pairs], self.tip_lower)
        out: FloatArray = pair.min(axis=1)
        return out


def _pieces(open_: _Open, bound: FloatArray, target: float) -> NDArray[np.int_]:
    """Pieces to split each interval into: the first-order deficit falls linearly with the width,
    so about twice deficit / room (2 <= m <= MAX_PIECES; any m is sound)."""
    ends_min = np.minimum(open_.ends_lo.c, open_.ends_hi.c).min(axis=1)
    room = np.maximum(ends_min - target, 1e-300)
    with np.errstate(over="ignore", invalid="ignore"):
        wanted = np.nan_to_num(np.ceil(2 * np.maximum(ends_min - bound, 0.0) / room), nan=MAX_PIECES, posinf=MAX_PIECES)
    pieces: NDArray[np.int_] = np.clip(wanted, 2, MAX_PIECES).astype(int)
    return pieces


def _settle(
    run: _ChainRun, open_: _Open, min_interval: float, max_rounds: int, tightness: float | None
) -> tuple[Status, list[tuple[FloatArray, FloatArray, FloatArray]]]:
    """Bound every interval, keep the settled ones and split the others, round by round."""
    done: list[tuple[FloatArray, FloatArray, FloatArray]] = []
    margin = run.margin
    for _ in range(max_rounds):
        dt = open_.hi - open_.lo
        target = run.target(tightness)
        bound = open_.bounds(run)
        collided = (np.minimum(open_.ends_lo.c, open_.ends_hi.c).min(axis=1) <= margin) | open_.tip_hit
        certified = bound > margin
        if tightness is not None:
            certified &= (bound >= target) | (dt < min_interval)
        if np.any(collided):
            done.append((open_.lo, open_.hi, bound))
            return "collision", done
        done.append((open_.lo[certified], open_.hi[certified], bound[certified]))
        todo = ~certified
        if not np.any(todo):
            return "clear", done
        if np.any(todo & (dt < min_interval)):
            done.append((open_.lo[todo], open_.hi[todo], bound[todo]))
            return "uncertain", done
        open_ = open_.take(todo)
        open_ = open_.split(_pieces(open_, bound[todo], target), run)
    done.append((open_.lo, open_.hi, np.full(open_.lo.size, -math.inf)))
    return "uncertain", done


def _start(run: _ChainRun, per_segment: int, tightness: float | None) -> _Open:
    """The starting intervals: ``per_segment`` in each piece between the union of the tip's and
    the free directions' knots, so each lies inside one segment of both."""
    knots = np.unique(np.concatenate([run.path.knots, run.free.knots]))
    edges = [np.linspace(a, b, per_segment + 1) for a, b in itertools.pairwise(knots)]
    lo = np.concatenate([e[:-1] for e in edges])
    hi = np.concatenate([e[1:] for e in edges])
    tip_segment = np.clip(np.searchsorted(run.path.knots, lo, side="right") - 1, 0, run.path.knots.size - 2)
    free_segment = np.clip(np.searchsorted(run.free.knots, lo, side="right") - 1, 0, run.free.knots.size - 2)
    for name, k, segment in (("tip", run.path.knots, tip_segment), ("free directions", run.free.knots, free_segment)):
        bad = (hi <= lo) | (lo < k[segment]) | (hi > k[segment + 1])
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise CertificationError(f"interval [{lo[i]!r}, {hi[i]!r}] s is empty or straddles a knot of the {name}")
    unique = np.unique(np.concatenate([lo, hi]))
    samples = run.evaluate(unique)
    ends = (samples.take(np.searchsorted(unique, lo)), samples.take(np.searchsorted(unique, hi)))
    enough = run.target(tightness)
    tip_lower, tip_hit = run.tip_minima(lo, hi, tip_segment, ends, enough + 1e-9 * (1 + abs(enough)))
    return _Open(lo, hi, tip_segment, free_segment, ends[0], ends[1], tip_lower, tip_hit)


def certify_motion(
    engine: ClearanceEngine,
    motion: ArmMotion,
    margin: float = 0.0,
    intervals_per_segment: int = 20,
    min_interval: float = 1e-9,
    max_rounds: int = 200,
    tightness: float | None = None,
) -> Certification:
    """Certify that ``motion`` keeps every body more than ``margin`` metres from every obstacle.

    Args:
        engine: the distance engine of ``motion.arm`` and the obstacles.
        motion: the executed motion (tip, free directions, elbow sign). A two-joint motion goes to
            :func:`arm_plan.clearance.certify.certify` (its tip and elbow); a retimed one
            (a ``TimedPath`` tip) is certified on its path, the result in executed time.
        margin: clearance to exceed, metres.
        intervals_per_segment: intervals each piece between knots starts with.
        min_interval: intervals shorter than this (seconds of the path) are not split further.
        max_rounds: most splitting rounds.
        tightness: if given (metres), once clear keep splitting intervals whose bound is more than
            this below the smallest clearance evaluated, so ``lower_bound`` comes within about
            ``tightness`` of the true minimum. None stops as soon as the margin is certified.

    Raises:
        UnreachableError: a sample is out of the arm's reach (see :meth:`Arm.inverse_kinematics`).
        CertificationError: the engine or motion breaks an assumption of the certificate.
    """
    path = motion.tip.path if isinstance(motion.tip, TimedPath) else motion.tip
    if motion.free is None:
        result = certify(engine, path, motion.elbow, margin, intervals_per_segment, min_interval, max_rounds, tightness)
    else:
        _check(engine, motion, path, motion.free)
        result = _certify_chain(engine, motion, path, motion.free, margin, intervals_per_segment, min_interval, max_rounds, tightness)
    if not isinstance(motion.tip, TimedPath):
        return result
    law = motion.tip.law
    sampled = result.sampled
    if sampled is not None:
        sampled = sampled._replace(time=float(law.time_of(np.array([sampled.time]))[0]))
    lo, hi = law.time_of(result.lo), law.time_of(result.hi)
    worst = law.time_of(np.array(result.worst_interval))
    return Certification(
        result.status,
        result.lower_bound,
        sampled,
        result.queries,
        lo,
        hi,
        result.bounds,
        (float(worst[0]), float(worst[1])),
        result.tightness,
    )


def _certify_chain(
    engine: ClearanceEngine,
    motion: ArmMotion,
    path: Trajectory,
    free: FreeDirections,
    margin: float,
    per_segment: int,
    min_interval: float,
    max_rounds: int,
    tightness: float | None,
) -> Certification:
    """:func:`certify_motion` for an arm of 3 or more joints (checked)."""
    queries_before = engine.queries
    if engine.pair_count == 0:
        empty = np.empty(0)
        return Certification("clear", math.inf, None, 0, empty, empty, empty, (0.0, path.duration), tightness)
    run = _ChainRun(engine, motion, path, free, margin)
    status, done = _settle(run, _start(run, per_segment, tightness), min_interval, max_rounds, tightness)
    lo, hi, bound = (np.concatenate([d[k] for d in done]) for k in range(3))
    order = np.argsort(lo, kind="stable")
    lo, hi, bound = lo[order], hi[order], bound[order]
    worst = int(np.argmin(bound))
    clearance, time, pair = min(run.sampled, key=lambda item: item[0])
    point = path.position(np.array([time]))[0]
    k_count = run.k_count
    sampled = Worst(time, engine.bodies[pair // k_count], pair % k_count, clearance, (float(point[0]), float(point[1])))
    return Certification(
        status,
        float(bound[worst]),
        sampled,
        engine.queries - queries_before,
        lo,
        hi,
        bound,
        (float(lo[worst]), float(hi[worst])),
        tightness,
    )
