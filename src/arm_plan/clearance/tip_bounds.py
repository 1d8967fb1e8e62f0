"""Guaranteed lower bounds on a polynomial point's clearance to discs over time intervals.

Inside one segment the tip is a polynomial ``p(t)`` of order P, so the squared distance to a disc's
centre ``o``, :math:`f(t) = |p(t) - o|^2`, is a polynomial of degree 2P in local time, and the
clearance is :math:`\\sqrt{f(t)} - R`. Its minimum over an interval is at an end or at a real root
of :math:`f'`.

**Soundness does not rest on the roots.** The interval is cut into cells; on a cell
:math:`[a, b]` of width ``w``, with :math:`T_k(a) = f^{(k)}(a)/k!`, Taylor's theorem (exact: the
series is finite) and :math:`(t - a)^k \\ge 0` give

.. math::  f(t) \\ge T_0(a) + \\sum_{k \\ge 1} \\min(0, T_k(a))\\, w^k,

and the same from ``b`` with :math:`(t - b)^k` of sign :math:`(-1)^k`; the larger of the two holds.
This is a lower bound for *any* cells, so the smallest cell bound is a lower bound whatever the
cells are. The roots of :math:`f'` (companion matrix eigenvalues) only choose good cuts: at every
root ``z`` with a small imaginary part (a near-double root comes out complex), cuts at
:math:`\\operatorname{Re} z` and :math:`\\operatorname{Re} z \\pm \\max(|\\operatorname{Im} z|, 10^{-9}(1 + T))`.
At a minimum :math:`T_1 \\approx 0` and :math:`T_2 > 0`, so the cell bound there is the minimum
itself; a cell whose bound is still more than ``TOLERANCE`` below the smallest f evaluated on the
segment is halved (a few rounds), which only tightens.

**Rounding.** Forming f's coefficients and evaluating its Taylor coefficients each err by at most
a few ``(2P + 2) ε`` times :math:`F(|a| + w)`, where ``F`` has the coefficients of
:math:`|dx| * |dx| + |dy| * |dy|` (absolute values, so it dominates every term). We subtract
:math:`16 (2P + 2)\\, ε\\, F(|a| + w)` from each cell's bound, and :math:`4 ε (\\sqrt{f} + R)` after
the square root.
"""

from __future__ import annotations

import math
from functools import lru_cache
from math import comb
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray, unique_sorted

__all__ = ["PointMinima", "point_minima"]

_EPS = float(np.finfo(float).eps)
#: Most cells refined at once per segment and disc (refinement only tightens, never decides).
MAX_CELLS = 2048
#: Refinement stops once a cell is within about this of its interval's best value, metres.
TOLERANCE = 1e-10


class PointMinima(NamedTuple):
    """Per interval and disc: ``lower`` a guaranteed lower bound on the clearance (metres),
    ``time`` (seconds) where the smallest evaluated clearance ``value`` (metres) was found."""

    lower: FloatArray
    time: FloatArray
    value: FloatArray


@lru_cache(maxsize=32)
def _binomials(degree: int) -> FloatArray:
    """``B[k, j] = C(j + k, k)``, so that :math:`f^{(k)}(m)/k! = \\sum_j B[k, j] f_{j+k} m^j`."""
    b = np.array([[comb(j + k, k) if j + k <= degree else 0 for j in range(degree + 1)] for k in range(degree + 1)], dtype=float)
    b.setflags(write=False)
    return b


def _taylor(f: FloatArray, at: FloatArray) -> FloatArray:
    """``(cells, degree + 1)`` Taylor coefficients :math:`f^{(k)}(a)/k!` of the ascending
    polynomials ``f`` (cells, degree + 1), one per cell, at ``at`` (cells,)."""
    degree = f.shape[1] - 1
    index = np.arange(degree + 1)
    gather = index[np.newaxis, :] + index[:, np.newaxis]  # [k, j] -> j + k
    padded = np.concatenate([f, np.zeros_like(f)], axis=1)
    shifted = padded[:, gather] * _binomials(degree)  # (cells, k, j)
    out: FloatArray = np.einsum("ckj,cj->ck", shifted, at[:, np.newaxis] ** index)
    return out


def _cuts(f: FloatArray, start: float, stop: float, span: float) -> list[float]:
    """Cut points guided by the roots of f' in local time ``[start, stop]`` (soundness needs none)."""
    derivative = f[1:] * np.arange(1, f.size)
    nonzero = np.flatnonzero(derivative)
    if nonzero.size == 0 or nonzero[-1] == 0:
        return []
    derivative = derivative[: nonzero[-1] + 1]
    degree = derivative.size - 1
    companion = np.zeros((degree, degree))
    companion[1:, :-1] = np.eye(degree - 1)
    companion[:, -1] = -derivative[:-1] / derivative[-1]
    floor = 1e-9 * (1.0 + span)
    cuts: list[float] = []
    for z in np.linalg.eigvals(companion):
        centre, width = float(z.real), abs(float(z.imag))
        if start < centre < stop and width < 0.1 * span:
            w = max(width, floor)
            cuts.extend((max(centre - w, start), centre, min(centre + w, stop)))
    return cuts


def _cell_bounds(
    f: FloatArray, magnitude: FloatArray, a: FloatArray, b: FloatArray, order: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Guaranteed lower bounds of f (cells, degree + 1) on cells ``[a, b]``, f at ``a`` and ``b``,
    and the rounding allowance."""
    w = b - a
    degree = f.shape[1] - 1
    powers = w[:, np.newaxis] ** np.arange(1, degree + 1)
    at_a, at_b = _taylor(f, a), _taylor(f, b)
    signs = (-1.0) ** np.arange(1, degree + 1)
    # one-sided expansions: (t - a)^k >= 0 on the cell, and (t - b)^k has the sign (-1)^k
    from_a = at_a[:, 0] + (np.minimum(at_a[:, 1:], 0.0) * powers).sum(axis=1)
    from_b = at_b[:, 0] + (np.minimum(at_b[:, 1:] * signs, 0.0) * powers).sum(axis=1)
    reach = (np.abs(a) + w)[:, np.newaxis] ** np.arange(degree + 1)
    rounding = 16 * (2 * order + 2) * _EPS * (magnitude * reach).sum(axis=1)
    return np.maximum(from_a, from_b) - rounding, at_a[:, 0], at_b[:, 0], rounding


def _first_per_group(values: FloatArray, group: NDArray[np.intp]) -> NDArray[np.intp]:
    """Index of the smallest value of each group present (sorted by group)."""
    order = np.lexsort((values, group))
    first: NDArray[np.intp] = order[np.concatenate([[True], group[order][1:] != group[order][:-1]])]
    return first


def point_minima(
    trajectory: Trajectory,
    segment: NDArray[np.intp],
    lo: FloatArray,
    hi: FloatArray,
    centres: FloatArray,
    radii: FloatArray,
    rounds: int = 60,
    enough: float = math.inf,
) -> PointMinima:
    """Lower bounds ``(n, k)`` on the clearance of the trajectory's point to ``k`` discs
    (``centres`` (k, 2), ``radii`` (k,), metres) over ``n`` intervals ``[lo, hi]`` seconds, each
    inside segment ``segment[i]``, intervals of one segment not overlapping; with the times
    (seconds) and clearances (metres) of the smallest f evaluated in each interval.

    Cells whose bound is more than about ``TOLERANCE`` below the smallest f evaluated on their
    segment (for that disc), and whose clearance bound is below ``enough`` metres, are halved, at
    most ``rounds`` times: this only tightens the bounds. A disc that the segment's bounding box
    keeps more than ``enough`` away (:func:`_segment_box_bounds`) gets no cells at all: its
    bound is the box's, and its evaluated point each interval's start (a broad phase).
    """
    n, k = lo.size, radii.size
    knots = trajectory.knots
    polys, magnitudes, cuts_a, cuts_b, owners = [], [], [], [], []
    far_rows: list[NDArray[np.intp]] = []
    far_discs: list[NDArray[np.intp]] = []
    far_bounds: list[FloatArray] = []
    for s in unique_sorted(segment):
        rows = np.flatnonzero(segment == s)
        rows = rows[np.argsort(lo[rows], kind="stable")]
        start, span = knots[s], trajectory.durations[s]
        local_lo, local_hi = lo[rows] - start, hi[rows] - start
        far = _segment_box_bounds(trajectory, int(s), centres, radii)
        skipped = np.flatnonzero(far > enough)  # the broad phase: the segment's box keeps the point farther than enough
        if skipped.size:
            far_rows.append(rows)
            far_discs.append(skipped)
            far_bounds.append(far[skipped])
        for j in np.flatnonzero(~(far > enough)):
            dx = trajectory.x.coefficients[s].copy()
            dy = trajectory.y.coefficients[s].copy()
            dx[0] -= centres[j, 0]
            dy[0] -= centres[j, 1]
            f = np.convolve(dx, dx) + np.convolve(dy, dy)
            magnitude = np.convolve(np.abs(dx), np.abs(dx)) + np.convolve(np.abs(dy), np.abs(dy))
            guided = _cuts(f, float(local_lo[0]), float(local_hi[-1]), float(span))
            cuts = unique_sorted(np.concatenate([local_lo, local_hi, guided]))
            a, b = cuts[:-1], cuts[1:]
            owner = np.searchsorted(local_lo, a, side="right") - 1
            keep = (owner >= 0) & (b <= local_hi[np.maximum(owner, 0)])  # drop gaps between intervals
            a, b, owner = a[keep], b[keep], owner[keep]
            cuts_a.append(a + start)
            cuts_b.append(b + start)
            owners.append(rows[owner] * k + j)  # flat (interval, disc) index
            polys.append(np.broadcast_to(f, (a.size, f.size)))
            magnitudes.append(np.broadcast_to(magnitude, (a.size, f.size)))
    best_f = np.full(n * k, np.inf)
    best_t = np.zeros(n * k)
    bound = np.full(n * k, np.inf)
    starts = trajectory.position(lo) if far_rows else np.empty((0, 2))
    for rows, discs, far_bound in zip(far_rows, far_discs, far_bounds, strict=True):
        # no cell: the box's bound, and the interval's start as the evaluated point
        flat = (rows[:, None] * k + discs[None, :]).ravel()
        d = starts[rows][:, None, :] - centres[discs][None, :, :]
        best_f[flat] = (d[..., 0] ** 2 + d[..., 1] ** 2).ravel()
        best_t[flat] = np.repeat(lo[rows], discs.size)
        bound[flat] = np.tile(np.maximum(far_bound + radii[discs], 0.0) ** 2, rows.size)
    if polys:
        _refine(trajectory, segment, k, radii, enough, rounds, cuts_a, cuts_b, owners, polys, magnitudes, best_f, best_t, bound)
    root = np.sqrt(np.maximum(bound, 0.0))
    radius = np.tile(radii, n)
    lower = root - radius - 4 * _EPS * (root + radius)
    value = np.sqrt(np.maximum(best_f, 0.0)) - radius
    return PointMinima(lower.reshape(n, k), best_t.reshape(n, k), value.reshape(n, k))


def _segment_box_bounds(trajectory: Trajectory, s: int, centres: FloatArray, radii: FloatArray) -> FloatArray:
    """``(k,)`` lower bounds (metres) on the point's clearance to each disc over all of segment
    ``s``: in local time ``u`` in ``[0, T]`` each coordinate stays within
    :math:`\\sum_{i \\ge 1} |a_i| T^i` of :math:`a_0`; the distance from the disc's centre to that
    box, less the radius, less a rounding allowance."""
    span = float(trajectory.durations[s])
    powers = span ** np.arange(trajectory.order + 1)
    box = []
    for coefficients in (trajectory.x.coefficients[s], trajectory.y.coefficients[s]):
        spread = float(np.sum(np.abs(coefficients[1:]) * powers[1:])) * (1 + 1e-12)
        box.append((float(coefficients[0]) - spread, float(coefficients[0]) + spread))
    cx, cy = centres[:, 0], centres[:, 1]
    gx = np.maximum(np.maximum(box[0][0] - cx, cx - box[0][1]), 0.0)
    gy = np.maximum(np.maximum(box[1][0] - cy, cy - box[1][1]), 0.0)
    out: FloatArray = np.hypot(gx, gy) * (1 - 1e-12) - radii - 1e-12 * (1 + np.abs(cx) + np.abs(cy) + radii)
    return out


def _refine(
    trajectory: Trajectory,
    segment: NDArray[np.intp],
    k: int,
    radii: FloatArray,
    enough: float,
    rounds: int,
    cuts_a: list[FloatArray],
    cuts_b: list[FloatArray],
    owners: list[NDArray[np.intp]],
    polys: list[FloatArray],
    magnitudes: list[FloatArray],
    best_f: FloatArray,
    best_t: FloatArray,
    bound: FloatArray,
) -> None:
    """The cells' rounds of :func:`point_minima`: fills ``best_f``, ``best_t`` and ``bound``."""
    knots, order = trajectory.knots, trajectory.order
    a, b, owner = np.concatenate(cuts_a), np.concatenate(cuts_b), np.concatenate(owners)
    f, magnitude = np.concatenate(polys), np.concatenate(magnitudes)
    start_of = knots[segment[owner // k]]
    a, b = a - start_of, b - start_of  # local times: the polynomials are in them
    group = segment[owner // k] * k + owner % k  # (segment, disc)
    # f above which a cell is good enough: (enough + R)^2 (every f >= 0 is, when enough + R <= 0)
    reach = enough + radii[owner % k]
    sufficient = np.where(reach > 0, reach**2, -np.inf)
    for _ in range(rounds):
        cell, fa, fb, rounding = _cell_bounds(f, magnitude, a, b, order)
        for values, where in ((fa, a), (fb, b)):
            first = _first_per_group(values, owner)
            better = values[first] < best_f[owner[first]]
            best_f[owner[first][better]] = values[first][better]
            best_t[owner[first][better]] = where[first][better] + start_of[first][better]
        floor_of_group = np.full(int(group.max()) + 1, np.inf)
        np.minimum.at(floor_of_group, group, np.minimum(fa, fb))
        floor = floor_of_group[group]  # the segment's smallest evaluated f for this disc
        loose = cell < floor - np.maximum(TOLERANCE * (1.0 + np.sqrt(np.maximum(floor, 0.0))), 4 * rounding)
        loose &= cell <= sufficient
        if not np.any(loose) or np.count_nonzero(loose) > MAX_CELLS:
            np.minimum.at(bound, owner, cell)  # every cell's bound is valid: stop here
            break
        np.minimum.at(bound, owner[~loose], cell[~loose])
        a, b, owner, f, magnitude, start_of, group, sufficient = (
            x[loose] for x in (a, b, owner, f, magnitude, start_of, group, sufficient)
        )
        if _ == rounds - 1:
            np.minimum.at(bound, owner, cell[loose])
            break
        mid = (a + b) / 2
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        owner, f, magnitude, start_of, group, sufficient = (
            np.concatenate([x, x]) for x in (owner, f, magnitude, start_of, group, sufficient)
        )
