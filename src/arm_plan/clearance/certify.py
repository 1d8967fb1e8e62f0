"""Certified clearance: a lower bound that holds for the whole continuous trajectory.

Sampling can miss a body that dips into an obstacle between two samples. Here every interval
:math:`[t_i, t_{i+1}]` between samples, inside one polynomial segment, gets a lower bound on each
(body, obstacle) clearance that no motion inside the interval can beat; intervals are split until
every bound exceeds the margin, a sample is at or below it (a collision), or an interval is
shorter than ``min_interval`` (uncertain). Each pair's bound is the largest of those that apply
(derivations, and the list of assumptions with how each is enforced: docs/certification.md):

1. **First order (every body).** If every point of body ``b`` moves at most ``V_b`` m/s, then
   :math:`c(t) \\ge \\tfrac12 (c_i + c_{i+1} - V_b \\Delta t)`. ``V_b`` follows the geometry:
   the engine's levers, ``V_b <= levers[b, 0] W1 + levers[b, 1] W2`` with ``W1, W2`` the joint-rate
   bounds, or the tighter link-frame bound of the body's shadow (:mod:`arm_plan.clearance.bounds`).
2. **Exact for the tip** (a point): :mod:`arm_plan.clearance.tip_bounds` for a circle, from the
   polynomial :math:`|p(t) - o|^2`; :mod:`arm_plan.clearance.polygon_bounds` for a polygon, from
   the distances to its edges and corners along the polynomial (computed where the first-order
   bound does not settle the interval already).
3. **Second order for every body with a shadow** (disc, stadium, polygon) against circles: from each end of the interval,
   :math:`c(t_0 + s) \\ge c_0 + \\beta s - K s^2 / 2` (:func:`arm_plan.clearance.bounds.second_order`).
   Against a polygon obstacle a body other than the tip keeps the first-order bound.

The bounds per interval are :mod:`arm_plan.clearance.interval_bounds`; the result and the
assumptions checked, :mod:`arm_plan.clearance.certification`. This module splits the intervals
round by round until each is settled.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.certification import Certification, CertificationError, Status, check_engine, check_intervals
from arm_plan.clearance.engine import ClearanceEngine
from arm_plan.clearance.interval_bounds import Run, Samples, speed_bounds, tip_minima
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray, unique_sorted

__all__ = ["Certification", "CertificationError", "Status", "certify", "speed_bounds"]

#: Most pieces an interval is split into in one round.
MAX_PIECES = 32


def _split(
    lo: FloatArray,
    hi: FloatArray,
    segment: NDArray[np.intp],
    ends_lo: Samples,
    ends_hi: Samples,
    tip_lower: FloatArray,
    tip_hit: NDArray[np.bool_],
    pieces: NDArray[np.int_],
    evaluate: Callable[[FloatArray], Samples],
) -> tuple[FloatArray, FloatArray, NDArray[np.intp], Samples, Samples, FloatArray, NDArray[np.bool_]]:
    """Every interval ``i`` cut into ``pieces[i]`` equal ones; new samples at the inner cuts.
    Split intervals inherit the tip's exact bound of their parent (a subset's minimum is larger)."""
    parent = np.repeat(np.arange(lo.size), pieces)
    first = np.concatenate([[0], np.cumsum(pieces)[:-1]])
    j = np.arange(parent.size) - first[parent]  # piece index within its parent
    width = (hi - lo)[parent] / pieces[parent]
    new_lo = np.where(j == 0, lo[parent], lo[parent] + j * width)
    new_hi = np.where(j == pieces[parent] - 1, hi[parent], lo[parent] + (j + 1) * width)
    inner = j > 0
    at_cuts = evaluate(new_lo[inner])
    cut_index = np.cumsum(inner) - 1  # sample index of each piece's lo among the inner cuts
    samples_lo = Samples.join(ends_lo, at_cuts)
    samples_hi = Samples.join(ends_hi, at_cuts)
    lo_index = np.where(inner, lo.size + cut_index, parent)
    last = j == pieces[parent] - 1
    hi_index = np.where(last, parent, lo.size + cut_index + 1)  # the next piece's lo cut
    return (new_lo, new_hi, segment[parent], samples_lo.take(lo_index), samples_hi.take(hi_index), tip_lower[parent], tip_hit[parent])


def _pieces(ends: tuple[Samples, Samples], bound: FloatArray, target: float) -> NDArray[np.int_]:
    """Pieces to split each interval into: about 4 sqrt(deficit / room), the second-order bound's
    deficit falling with the square of the width; the factor 4 trades samples for rounds
    (2 <= m <= MAX_PIECES; any m is sound)."""
    ends_min = np.minimum(ends[0].c, ends[1].c).min(axis=1)
    room = np.maximum(ends_min - target, 1e-300)
    pieces: NDArray[np.int_] = np.clip(np.ceil(4 * np.sqrt(np.maximum(ends_min - bound, 0.0) / room)), 2, MAX_PIECES).astype(int)
    return pieces


def _settle(
    run: Run,
    lo: FloatArray,
    hi: FloatArray,
    segment: NDArray[np.intp],
    ends: tuple[Samples, Samples],
    tip: tuple[FloatArray, NDArray[np.bool_]],
    min_interval: float,
    max_rounds: int,
) -> tuple[Status, list[tuple[FloatArray, FloatArray, FloatArray]]]:
    """Bound every interval, keep the settled ones and split the others, round by round: the
    status and the settled intervals ``(lo, hi, bound)``."""
    margin, tightness = run.margin, run.tightness
    ends_lo, ends_hi = ends
    tip_lower, tip_hit = tip
    done: list[tuple[FloatArray, FloatArray, FloatArray]] = []  # (lo, hi, bound) of settled intervals
    status: Status = "clear"
    for _ in range(max_rounds):
        dt = hi - lo
        target = run.target()
        bound = run.pair_bounds(lo, hi, segment, (ends_lo, ends_hi), tip_lower, target).min(axis=1)
        collided = (np.minimum(ends_lo.c, ends_hi.c).min(axis=1) <= margin) | tip_hit
        certified = bound > margin
        if tightness is not None:
            certified &= (bound >= target) | (dt < min_interval)
        if np.any(collided):
            status = "collision"
            done.append((lo, hi, bound))
            break
        done.append((lo[certified], hi[certified], bound[certified]))
        todo = ~certified
        if not np.any(todo):
            break
        if np.any(todo & (dt < min_interval)):
            status = "uncertain"
            done.append((lo[todo], hi[todo], bound[todo]))
            break
        lo, hi, segment = lo[todo], hi[todo], segment[todo]
        ends_lo, ends_hi = ends_lo.take(todo), ends_hi.take(todo)
        tip_lower, tip_hit = tip_lower[todo], tip_hit[todo]
        pieces = _pieces((ends_lo, ends_hi), bound[todo], target)
        lo, hi, segment, ends_lo, ends_hi, tip_lower, tip_hit = _split(
            lo, hi, segment, ends_lo, ends_hi, tip_lower, tip_hit, pieces, run.evaluate
        )
    else:
        status = "uncertain"
        done.append((lo, hi, np.full(lo.size, -math.inf)))
    return status, done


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
        CertificationError: the engine or trajectory breaks an assumption of the certificate.
    """
    check_engine(engine, trajectory, elbow)
    queries_before = engine.queries
    if len(engine.bodies) * len(engine.obstacles) == 0:
        empty = np.empty(0)
        return Certification("clear", math.inf, None, 0, empty, empty, empty, (0.0, trajectory.duration))
    run = Run(engine, trajectory, elbow, margin, tightness)
    edges = [np.linspace(a, b, intervals_per_segment + 1) for a, b in itertools.pairwise(trajectory.knots)]
    lo = np.concatenate([e[:-1] for e in edges])
    hi = np.concatenate([e[1:] for e in edges])
    segment = np.repeat(np.arange(len(edges)), intervals_per_segment)
    check_intervals(trajectory, segment, lo, hi)
    unique = unique_sorted(np.concatenate([lo, hi]))
    at_unique = run.evaluate(unique)
    ends_lo, ends_hi = at_unique.take(np.searchsorted(unique, lo)), at_unique.take(np.searchsorted(unique, hi))
    # The tip's exact minima on the starting intervals; split intervals inherit their parent's.
    enough = run.target()
    tip_ends = (ends_lo.c[:, run.tip_pairs], ends_hi.c[:, run.tip_pairs])
    tip_lower, tip_hit = tip_minima(
        trajectory,
        segment,
        lo,
        hi,
        engine.obstacles,
        run.discs,
        enough + 1e-9 * (1 + abs(enough)),
        margin,
        run.sampled,
        run.tip_pairs,
        tip_ends,
    )
    run.confirm_shadows(at_unique)
    status, done = _settle(run, lo, hi, segment, (ends_lo, ends_hi), (tip_lower, tip_hit), min_interval, max_rounds)
    return run.result(status, done, engine.queries - queries_before)
