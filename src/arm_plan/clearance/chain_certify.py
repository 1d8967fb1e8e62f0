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
The bounds of rules 1-7 are computed in :mod:`arm_plan.clearance.chain_bounds`; this module checks
the assumptions and splits the intervals round by round.
A retimed motion (a :class:`~arm_plan.trajectory.time_law.TimedPath` tip, f in path time) visits
its path's configurations in order: the path is certified, the times mapped to executed time.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.certify import Certification, CertificationError, Status, certify
from arm_plan.clearance.chain_bounds import ChainRun, Ends, rate_bounds
from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.geometry.obstacles import Obstacle, Polygon
from arm_plan.robot.motion import ArmMotion, FreeDirections
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = ["certify_motion", "rate_bounds"]

#: Most pieces an interval is split into in one round.
MAX_PIECES = 32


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


@dataclass(frozen=True)
class _Open:
    """The intervals still open: ends (seconds), segments of the tip and of the free directions,
    samples at both ends, the tip's lower bounds (inherited by pieces: a subset's minimum is
    larger) and whether a tip clearance evaluated inside was at or below the margin."""

    lo: FloatArray
    hi: FloatArray
    tip_segment: NDArray[np.intp]
    free_segment: NDArray[np.intp]
    ends_lo: Ends
    ends_hi: Ends
    tip_lower: FloatArray
    tip_hit: NDArray[np.bool_]

    def take(self, rows: NDArray[np.intp] | NDArray[np.bool_]) -> _Open:
        """The intervals ``rows`` (indices or a mask)."""
        return _Open(*(getattr(self, f.name)[rows] if f.name[:4] != "ends" else getattr(self, f.name).take(rows) for f in fields(self)))

    def split(self, pieces: NDArray[np.int_], run: ChainRun) -> _Open:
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
        ends = (Ends.join(self.ends_lo, cuts).take(lo_index), Ends.join(self.ends_hi, cuts).take(hi_index))
        return replace(self.take(parent), lo=new_lo, hi=new_hi, ends_lo=ends[0], ends_hi=ends[1])

    def bounds(self, run: ChainRun) -> FloatArray:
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
    run: ChainRun, open_: _Open, min_interval: float, max_rounds: int, tightness: float | None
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


def _start(run: ChainRun, per_segment: int, tightness: float | None) -> _Open:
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
    run = ChainRun(engine, motion, path, free, margin)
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
