"""Certified clearance: a lower bound that holds for the whole continuous trajectory.

Sampling can miss a link that dips into an obstacle between two samples. Here every interval
:math:`[t_i, t_{i+1}]` between samples gets a lower bound on the clearance that no motion of the
arm inside the interval can beat.

**Lipschitz bound.** A body's signed distance to a fixed convex obstacle changes no faster than
the fastest point of the body moves. If every point of body :math:`b` moves at most :math:`V_b`
m/s on the interval, then for :math:`t \\in [t_i, t_{i+1}]`,
:math:`c(t) \\ge \\max(c_i - V_b (t - t_i),\\; c_{i+1} - V_b (t_{i+1} - t))`, whose minimum is

.. math::  c(t) \\ge \\tfrac12 (c_i + c_{i+1} - V_b\\, \\Delta t).

**Tip speed.** On an interval inside one polynomial segment, with centre :math:`t_c` and half
width :math:`h`, Taylor's theorem with exact (finite) series gives per axis
:math:`|\\dot x(t)| \\le \\sum_{k=0}^{P-1} |x^{(k+1)}(t_c)|\\, h^k / k!`, so the tip speed is at most
:math:`S = \\sqrt{B_x^2 + B_y^2}`.

**Link speeds.** Let :math:`\\theta_2` be the relative elbow angle and :math:`u(a)` the unit vector
of angle :math:`a`. Projecting the tip velocity on link 2's direction gives
:math:`\\dot x \\cdot u(a_2) = L_1 \\dot q_1 \\sin\\theta_2`, so the elbow moves at
:math:`L_1 |\\dot q_1| \\le |\\dot x| / |\\sin\\theta_2|`. Every point of link 1 moves slower than the
elbow; every point of link 2 moves at a convex combination of the elbow's and the tip's
velocities. Hence :math:`V_{link} \\le S / \\min |\\sin\\theta_2|` and :math:`V_{tip} = S`.

**Bound on** :math:`|\\sin\\theta_2|`. The tip's distance from the base :math:`r` changes at most
:math:`S` m/s, so on the interval :math:`r \\in [\\tfrac12(r_i + r_{i+1} - S\\Delta t),
\\tfrac12(r_i + r_{i+1} + S\\Delta t)]`; :math:`\\cos\\theta_2 = (r^2 - L_1^2 - L_2^2)/(2 L_1 L_2)` is
increasing in :math:`r`, and :math:`\\min|\\sin\\theta_2| = \\sqrt{1 - \\max\\cos^2\\theta_2}` over
that range (zero if the range reaches the workspace boundary: the interval is then split).

**Adaptive certification.** Start with ``intervals_per_segment`` intervals per segment (never
straddling a knot, so one polynomial holds on each). An interval whose bound exceeds the margin is
certified. One whose end sample is itself at or below the margin is a real collision. Any other is
split in two, until every interval is certified, a collision is found, or an interval shorter than
``min_interval`` seconds remains uncertain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from .clearance import ClearanceEngine
from .polynomial import Trajectory

__all__ = ["certify", "Certification", "Status", "speed_bounds"]

FloatArray = NDArray[np.float64]
Status = Literal["clear", "collision", "uncertain"]


@dataclass(frozen=True)
class Certification:
    """Outcome of certifying a trajectory.

    Attributes:
        status: ``"clear"`` (every interval's bound is above the margin), ``"collision"`` (a
            sample is at or below it) or ``"uncertain"`` (an interval shorter than the minimum
            could not be certified either way).
        lower_bound: certified lower bound on the clearance over the whole trajectory, metres
            (the smallest interval bound; meaningful when ``status == "clear"``).
        sampled_min: smallest clearance at the samples evaluated, metres.
        sampled_min_time: when it occurs, seconds; ``sampled_min_body`` and
            ``sampled_min_obstacle`` say of which pair.
        queries: pair distance queries used.
        lo, hi, bounds: the final intervals (seconds) and their lower bounds (metres).
        worst_interval: ``(lo, hi)`` of the interval with the smallest bound.
    """

    status: Status
    lower_bound: float
    sampled_min: float
    sampled_min_time: float
    sampled_min_body: str | None
    sampled_min_obstacle: int | None
    queries: int
    lo: FloatArray
    hi: FloatArray
    bounds: FloatArray
    worst_interval: tuple[float, float]

    @property
    def is_clear(self) -> bool:
        """True when certified clear."""
        return self.status == "clear"


def speed_bounds(trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray) -> FloatArray:
    """Upper bounds in m/s on the tip speed over each interval ``[lo, hi]`` inside ``segment``."""
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    order = trajectory.order
    total = np.zeros((2, lo.size))
    for axis, poly in enumerate((trajectory.x, trajectory.y)):
        power = np.ones_like(half)
        for k in range(order):  # derivatives 1 .. P of x, i.e. derivatives 0 .. P-1 of the velocity
            total[axis] += np.abs(poly.in_segment(segment, centre, k + 1)) * power / math.factorial(k)
            power = power * half
    return np.hypot(total[0], total[1])


def _body_speeds(engine: ClearanceEngine, trajectory: Trajectory, segment, lo, hi, p_lo, p_hi) -> FloatArray:
    """``(n, bodies)`` speed bounds of every body over each interval."""
    s = speed_bounds(trajectory, segment, lo, hi)
    arm = engine.arm
    if arm is None:
        return s[:, np.newaxis]
    l1, l2 = arm.link_lengths
    base = arm.base
    r_lo, r_hi = np.hypot(*(p_lo - base).T), np.hypot(*(p_hi - base).T)
    dt = hi - lo
    r_min = np.maximum((r_lo + r_hi - s * dt) / 2, 0.0)
    r_max = (r_lo + r_hi + s * dt) / 2
    cos_min = (r_min**2 - l1**2 - l2**2) / (2 * l1 * l2)
    cos_max = (r_max**2 - l1**2 - l2**2) / (2 * l1 * l2)
    inside = (cos_min > -1.0) & (cos_max < 1.0)
    sin_min = np.sqrt(np.clip(1.0 - np.maximum(cos_min**2, cos_max**2), 0.0, 1.0))
    with np.errstate(divide="ignore"):
        link = np.where(inside & (sin_min > 0), s / np.where(sin_min > 0, sin_min, 1.0), np.inf)
    speeds = np.empty((lo.size, len(engine.bodies)))
    speeds[:, :-1] = link[:, np.newaxis]  # every link
    speeds[:, -1] = s  # the tip
    return speeds


def certify(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: int | None = None,
    margin: float = 0.0,
    intervals_per_segment: int = 20,
    min_interval: float = 1e-9,
    max_rounds: int = 200,
    tightness: float | None = None,
) -> Certification:
    """Certify that ``trajectory`` stays more than ``margin`` metres from every obstacle.

    Args:
        engine: the distance engine (arm or point, and the obstacles).
        trajectory: the tip trajectory.
        elbow: the elbow sign held throughout (None for a point).
        margin: clearance to exceed, metres.
        intervals_per_segment: intervals each polynomial segment starts with.
        min_interval: intervals shorter than this (seconds) are not split further.
        max_rounds: most splitting rounds.
        tightness: if given (metres), once clear keep splitting intervals whose bound is more than
            this below the smallest sampled clearance, so ``lower_bound`` comes within about
            ``tightness`` of the true minimum. None stops as soon as the margin is certified.

    Raises:
        UnreachableError: a sample is out of the arm's reach (see :meth:`Arm.inverse_kinematics`).
    """
    knots = trajectory.knots
    queries_before = engine.queries
    count = len(engine.bodies) * len(engine.obstacles)
    if count == 0:
        empty = np.empty(0)
        return Certification("clear", math.inf, math.inf, 0.0, None, None, 0, empty, empty, empty, (0.0, trajectory.duration))
    edges = [np.linspace(a, b, intervals_per_segment + 1) for a, b in zip(knots[:-1], knots[1:])]
    lo = np.concatenate([e[:-1] for e in edges])
    hi = np.concatenate([e[1:] for e in edges])
    segment = np.repeat(np.arange(len(edges)), intervals_per_segment)

    def evaluate(times: FloatArray) -> tuple[FloatArray, FloatArray]:
        points = trajectory.position(times)
        return points, engine.at_points(points, elbow, times)[1].reshape(times.size, -1)

    unique = np.unique(np.concatenate([lo, hi]))
    points, values = evaluate(unique)
    index_lo, index_hi = np.searchsorted(unique, lo), np.searchsorted(unique, hi)
    p_lo, p_hi, c_lo, c_hi = points[index_lo], points[index_hi], values[index_lo], values[index_hi]
    body_of_pair = np.repeat(np.arange(len(engine.bodies)), len(engine.obstacles))
    sampled = [(float(values.min()), unique[np.unravel_index(int(np.argmin(values)), values.shape)[0]],
                int(np.unravel_index(int(np.argmin(values)), values.shape)[1]))]

    done: list[tuple[FloatArray, FloatArray, FloatArray]] = []  # (lo, hi, bound) of settled intervals
    status: Status = "clear"
    for _ in range(max_rounds):
        speeds = _body_speeds(engine, trajectory, segment, lo, hi, p_lo, p_hi)[:, body_of_pair]  # (n, pairs)
        bound = ((c_lo + c_hi - speeds * (hi - lo)[:, np.newaxis]) / 2).min(axis=1)
        collided = np.minimum(c_lo, c_hi).min(axis=1) <= margin
        certified = bound > margin
        if tightness is not None:
            floor = min(item[0] for item in sampled) - tightness
            certified &= (bound >= floor) | ((hi - lo) < min_interval)
        if np.any(collided):
            status = "collision"
            done.append((lo, hi, bound))
            break
        done.append((lo[certified], hi[certified], bound[certified]))
        todo = ~certified
        if not np.any(todo):
            break
        too_short = (hi - lo) < min_interval
        if np.any(todo & too_short):
            status = "uncertain"
            done.append((lo[todo], hi[todo], bound[todo]))
            break
        lo, hi, segment = lo[todo], hi[todo], segment[todo]
        p_lo, p_hi, c_lo, c_hi = p_lo[todo], p_hi[todo], c_lo[todo], c_hi[todo]
        mid = (lo + hi) / 2
        p_mid, c_mid = evaluate(mid)
        k = int(np.argmin(c_mid.min(axis=1)))
        sampled.append((float(c_mid[k].min()), float(mid[k]), int(np.argmin(c_mid[k]))))
        lo, hi, segment = np.concatenate([lo, mid]), np.concatenate([mid, hi]), np.concatenate([segment, segment])
        p_lo, p_hi = np.concatenate([p_lo, p_mid]), np.concatenate([p_mid, p_hi])
        c_lo, c_hi = np.concatenate([c_lo, c_mid]), np.concatenate([c_mid, c_hi])
    else:
        status = "uncertain"
        done.append((lo, hi, np.full(lo.size, -math.inf)))

    all_lo, all_hi, all_bound = (np.concatenate([d[k] for d in done]) for k in range(3))
    order = np.argsort(all_lo, kind="stable")
    all_lo, all_hi, all_bound = all_lo[order], all_hi[order], all_bound[order]
    worst = int(np.argmin(all_bound))
    best = min(sampled, key=lambda item: item[0])
    pair = best[2]
    return Certification(
        status=status,
        lower_bound=float(all_bound[worst]),
        sampled_min=best[0],
        sampled_min_time=float(best[1]),
        sampled_min_body=engine.bodies[pair // len(engine.obstacles)],
        sampled_min_obstacle=pair % len(engine.obstacles),
        queries=engine.queries - queries_before,
        lo=all_lo,
        hi=all_hi,
        bounds=all_bound,
        worst_interval=(float(all_lo[worst]), float(all_hi[worst])),
    )
