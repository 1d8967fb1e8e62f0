"""Screening: the smallest clearance of a trajectory found by sampling and refinement (not a bound).

A search (the bisection of a shift, steps of R/50, a descent) asks "is this trajectory clear?"
many times; a certificate (:mod:`arm_plan.clearance.certify`) answers with a bound valid between samples but
costs tens of milliseconds. A screen costs a few vectorised calls of the engine:

1. **Samples**: each polynomial segment at :data:`SCREEN_SAMPLES` + 1 equally spaced times.
2. **Refinement**: every local minimum of a (body, obstacle) pair's samples that could be the
   smallest (within twice the pair's largest change between neighbouring samples of the smallest
   sample) is refined inside its bracket of neighbouring samples :math:`a < b < c`,
   :math:`f(b) < f(a)`, :math:`f(b) \\le f(c)` (the first of equal samples only: a resting arm's
   equal samples are one candidate, not dozens), or :math:`[a, c]` = the first or last sample
   interval when its end sample is the smaller and the trajectory moves there (a dip there is
   refined too, from the interval's middle). Each step fits a parabola through a stencil
   :math:`x - h, x, x + h` (clipped to the bracket) and moves to its vertex

   .. math::

       x' = x_1 - \\frac12 \\frac{(x_1-x_0)^2 (f_1 - f_2) - (x_1-x_2)^2 (f_1 - f_0)}{(x_1-x_0)(f_1 - f_2) - (x_1-x_2)(f_1 - f_0)},

   clipped to the bracket, the stencil shrinking to the step just taken (a finite-difference
   Newton step on the derivative); where the parabola is not convex it moves to the best point
   so far (all brackets in one engine call per step). Near a smooth minimum the error falls
   superlinearly, so a few steps give the minimum to far below a micrometre.

What a screen finds is an evaluated clearance, an upper bound on the true minimum: a value at or
below the margin proves a trajectory blocked; "clear" is only a hint, which a certificate confirms.
Units: seconds, metres.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from arm_plan.clearance.engine import ClearanceEngine, Worst
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import ElbowSign, FloatArray, unique_sorted

__all__ = ["REFINE_STEPS", "SCREEN_SAMPLES", "Screener", "screen"]

#: Sample intervals per polynomial segment.
SCREEN_SAMPLES = 48
#: Refinement steps of each candidate minimum (each one engine call for all candidates).
REFINE_STEPS = 6
#: A refinement stops when no vertex moves more than this, seconds: near a minimum the clearance
#: changes by about ``f'' dt^2 / 2``, below 1e-12 m for curvatures up to 100 m/s^2.
SETTLED = 1e-7
#: Most candidate minima refined per screen (the smallest samples first).
MAX_CANDIDATES = 16


def _values(
    engine: ClearanceEngine, trajectory: Trajectory, elbow: ElbowSign | None, times: FloatArray, exact_below: float | None = None
) -> FloatArray:
    """``(n, pairs)`` clearances in metres at ``times`` (seconds); with ``exact_below`` (metres),
    through the engine's broad phase (an entry above it may be a lower bound)."""
    d = engine.at_points(trajectory.position(times), elbow, exact_below=exact_below)[1]
    return d.reshape(times.size, -1)


def _picked(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: ElbowSign | None,
    times: FloatArray,
    columns: NDArray[np.intp],
    exact_below: float | None,
) -> FloatArray:
    """The exact clearance (metres) of pair ``columns[j]`` at ``times[j]`` (seconds): through the
    broad phase at ``exact_below``, so the far pairs are not computed; if a picked entry is above
    it (it may be a bound), all of them again without. None: every pair computed at once."""
    rows = np.arange(times.size)
    f = _values(engine, trajectory, elbow, times, exact_below)[rows, columns]
    if exact_below is not None and np.any(f > exact_below):
        f = _values(engine, trajectory, elbow, times)[rows, columns]
    return f


def screen(engine: ClearanceEngine, trajectory: Trajectory, elbow: ElbowSign | None, samples: int = SCREEN_SAMPLES) -> Worst | None:
    """The smallest clearance found on ``trajectory`` and where (None without obstacles).

    Raises:
        UnreachableError: a sample is out of the arm's reach.
    """
    return _screen(engine, trajectory, elbow, samples)


class Screener:
    """:func:`screen` with one engine, keeping its last answer: the same trajectory object screened
    again (e.g. by the certifying judge after a search's screen, or by the final check) costs
    nothing. One per plan, owned by the planner's context (no state outside it)."""

    def __init__(self, engine: ClearanceEngine) -> None:
        self.engine = engine
        self._last: tuple[Trajectory, ElbowSign | None, int, Worst | None] | None = None

    def __call__(self, trajectory: Trajectory, elbow: ElbowSign | None, samples: int = SCREEN_SAMPLES) -> Worst | None:
        """The smallest clearance found on ``trajectory`` (metres) and where; see :func:`screen`."""
        last = self._last
        if last is not None and last[0] is trajectory and last[1:3] == (elbow, samples):
            return last[3]
        found = _screen(self.engine, trajectory, elbow, samples)
        self._last = (trajectory, elbow, samples, found)
        return found


def _screen(engine: ClearanceEngine, trajectory: Trajectory, elbow: ElbowSign | None, samples: int) -> Worst | None:
    if len(engine.obstacles) == 0:
        return None
    knots = trajectory.knots
    times = unique_sorted(np.concatenate([np.linspace(a, b, samples + 1) for a, b in itertools.pairwise(knots)]))
    points = trajectory.position(times)
    c = engine.at_points(points, elbow, times)[1].reshape(times.size, -1)
    k_count = len(engine.obstacles)
    i, column = np.unravel_index(int(np.argmin(c)), c.shape)
    best: tuple[float, float, int] = (float(c[i, column]), float(times[i]), int(column))
    # Local minima of each pair that could dip to the smallest sample between neighbours: the
    # first of equal samples, and an end sample below its neighbour (the ends may move).
    # At rest (below 1e-9 m/s: rounding) an end sample has no first-order dip beside it.
    moving = np.any(np.abs(trajectory.evaluate(knots[[0, -1]], 1)) > 1e-9, axis=1)
    edge = np.where(moving, np.inf, -np.inf)[:, np.newaxis] * np.ones((1, c.shape[1]))
    padded = np.vstack([edge[:1], c, edge[1:]])
    lowest = (c < padded[:-2]) & (c <= padded[2:])
    step = np.max(np.abs(np.diff(c, axis=0)), axis=0)
    lowest &= c - 2 * step <= best[0]
    rows, pairs = np.nonzero(lowest)
    if rows.size:
        keep = np.argsort(c[rows, pairs], kind="stable")[:MAX_CANDIDATES]
        rows, pairs = rows[keep], pairs[keep]
        before, after = np.maximum(rows - 1, 0), np.minimum(rows + 1, times.size - 1)
        # Room for the refinement: the brackets' samples and a step more; beyond it, exact anyway.
        room = float(max(np.max(c[before, pairs]), np.max(c[after, pairs])) + np.max(step[pairs]))
        value, at = _refine(engine, trajectory, elbow, pairs, times[before], times[rows], times[after], c[rows, pairs], room)
        j = int(np.argmin(value))
        if value[j] < best[0]:
            best = (float(value[j]), float(at[j]), int(pairs[j]))
    clearance, time, pair = best
    p = trajectory.position(np.array([time]))[0]
    return Worst(time, engine.bodies[pair // k_count], int(pair % k_count), clearance, (float(p[0]), float(p[1])))


def _refine(
    engine: ClearanceEngine,
    trajectory: Trajectory,
    elbow: ElbowSign | None,
    pairs: NDArray[np.intp],
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
    fb: FloatArray,
    room: float | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Refine pair ``pairs[j]``'s minimum in ``[a[j], c[j]]`` from the sample ``b[j]`` (value ``fb[j]``):
    parabolas through a stencil ``x - h, x, x + h`` that shrinks with the step (a finite-difference
    Newton step on the derivative). Returns the smallest values found (metres) and their times (s).
    ``room`` (metres): the broad phase's ``exact_below`` for the stencils (:func:`_picked`: the
    same values, without the pairs that cannot be picked); None: every pair computed."""
    m = pairs.size
    columns = np.tile(pairs, 3)
    end = (b <= a) | (b >= c)  # an end sample: start from the interval's middle
    x = np.where(end, 0.5 * (a + c), b)
    h = np.where(end, 0.25 * (c - a), 0.5 * np.minimum(b - a, c - b))
    best_f, best_x = fb.copy(), b.copy()
    for _ in range(REFINE_STEPS):
        # The stencil clipped to the bracket; an end sample's centre kept off the bracket's ends
        # (the end's minimum is often just inside it: three distinct times).
        x = np.where(end, np.clip(x, a + 1e-3 * h, c - 1e-3 * h), x)
        stencil = np.concatenate([np.maximum(x - h, a), x, np.minimum(x + h, c)])
        f = _picked(engine, trajectory, elbow, stencil, columns, room).reshape(3, m)
        xs = stencil.reshape(3, m)
        k = np.argmin(f, axis=0)
        fk = f[k, np.arange(m)]
        improved = fk < best_f
        best_f, best_x = np.where(improved, fk, best_f), np.where(improved, xs[k, np.arange(m)], best_x)
        (x0, x1, x2), (f0, f1, f2) = xs, f
        left, right = x1 - x0, x2 - x1
        num = left**2 * (f1 - f2) - right**2 * (f1 - f0)
        den = left * (f1 - f2) + right * (f1 - f0)
        with np.errstate(divide="ignore", invalid="ignore"):
            vertex = x1 - 0.5 * num / den
        convex = np.isfinite(vertex) & (den < 0)
        target = np.clip(np.where(convex, vertex, best_x), a, c)
        move = np.abs(target - x)
        h = np.where(convex, np.clip(move, 1e-3 * h, h), h)
        x = target
        if np.all(convex & (move <= SETTLED)):
            break  # every vertex moved less than SETTLED: the next evaluation would add nothing
    return best_f, best_x
