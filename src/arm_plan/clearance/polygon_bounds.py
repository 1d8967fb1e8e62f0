"""Guaranteed lower bounds on a polynomial point's clearance to a convex polygon over time intervals.

Outside a convex polygon the signed distance is the distance to the nearest edge segment; the
distance from a point ``p`` to the segment ``a -> b`` (unit direction ``u``, outward normal ``n``,
length ``L``) is ``|p - a|`` or ``|p - b|`` (its ends, the polygon's corners) or, where
``s = u . (p - a)`` lies in ``[0, L]``, ``|h|`` with ``h = n . (p - a)``. Inside one segment the tip
is a polynomial ``p(t)`` of order P, so ``h``, ``s`` and ``p - c`` are polynomials of degree P in
local time. On a cell ``[a, b]`` of width ``w``, Taylor's theorem (exact: the series is finite)
bounds any such polynomial from below and above, from either end, as in
:mod:`arm_plan.clearance.tip_bounds`: ``T_0 + sum min(0, T_k) w^k`` and ``T_0 + sum max(0, T_k) w^k``
(signs ``(-1)^k`` from ``b``). Then

- **edges**: a cell whose ``s`` stays below 0 or above ``L`` is left to the corners; otherwise
  ``|h| >= max(h_lo, -h_hi, 0)`` there;
- **corners**: ``|p - c| >= m . (p - c)`` for any unit ``m``; with ``m`` the direction from ``c`` to
  ``p`` at the cell's middle the bound is linear in ``p``, so a pass 1e-7 m from a corner keeps
  its digits (the squared distance, of size 1e-14 against coordinates of 10 m, would lose them all)
  and the bound closes on the distance as the cell shrinks.

Cells start at the intervals' ends and the roots of ``h'`` and of ``d|p - c|^2/dt`` (which only
choose good cuts) and are halved while their bound is more than
:data:`~arm_plan.clearance.tip_bounds.TOLERANCE` below the smallest distance evaluated on the
interval and below ``enough`` (the loosest :data:`MAX_CELLS` first; this only tightens).

The smallest of these is a lower bound ``D`` on the distance to the polygon's boundary over the
interval. If ``D > 0`` and the tip is outside at the interval's start, it never crosses the
boundary, so it stays outside and its clearance is at least ``D``. Otherwise the bound is
``min(D, -depth)``: no point is deeper inside than the polygon's smallest width ``depth``.
Rounding: each cell's Taylor coefficients err by at most ``16 (P + 2) eps`` times the same
polynomial with absolute coefficients at ``|a| + w``; that is taken off every cell bound.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import polynomial as P
from numpy.typing import NDArray

from arm_plan.clearance.tip_bounds import TOLERANCE, PointMinima, _taylor
from arm_plan.geometry.obstacles import polygon_signed_distance
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.types import FloatArray, unique_sorted

__all__ = ["polygon_minima"]

_EPS = float(np.finfo(float).eps)
#: Most cells refined at once, the loosest first (refinement only tightens, never decides).
MAX_CELLS = 4096


def _real_roots(poly: FloatArray, start: float, stop: float) -> list[float]:
    """Real roots (approximately: they only choose cuts) of an ascending polynomial in (start, stop)."""
    nonzero = np.flatnonzero(np.abs(poly) > 0)
    if nonzero.size == 0 or nonzero[-1] == 0:
        return []
    roots = np.roots(poly[: nonzero[-1] + 1][::-1])
    span = stop - start
    return [float(z.real) for z in roots if abs(z.imag) <= 1e-6 * (1 + span) and start < z.real < stop]


def _range(poly: FloatArray, magnitude: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Guaranteed ``(lower, upper)`` bounds of the polynomials ``poly`` (cells, P + 1) on ``[a, b]``."""
    w = b - a
    degree = poly.shape[1] - 1
    powers = w[:, np.newaxis] ** np.arange(1, degree + 1)
    at_a, at_b = _taylor(poly, a), _taylor(poly, b)
    signed_b = at_b[:, 1:] * (-1.0) ** np.arange(1, degree + 1)
    reach = (np.abs(a) + w)[:, np.newaxis] ** np.arange(degree + 1)
    rounding = 16 * (degree + 2) * _EPS * (magnitude * reach).sum(axis=1)
    lower = np.maximum(
        at_a[:, 0] + (np.minimum(at_a[:, 1:], 0.0) * powers).sum(axis=1), at_b[:, 0] + (np.minimum(signed_b, 0.0) * powers).sum(axis=1)
    )
    upper = np.minimum(
        at_a[:, 0] + (np.maximum(at_a[:, 1:], 0.0) * powers).sum(axis=1), at_b[:, 0] + (np.maximum(signed_b, 0.0) * powers).sum(axis=1)
    )
    return lower - rounding, upper + rounding


def _feature_cells(
    trajectory: Trajectory, segment: NDArray[np.intp], lo: FloatArray, hi: FloatArray, ccw: FloatArray
) -> tuple[FloatArray, ...]:
    """Starting cells of every (interval, edge): local ends, owner interval, h and s polynomials
    with their magnitudes, edge length, segment start."""
    knots = trajectory.knots
    a_all: list[FloatArray] = []
    b_all: list[FloatArray] = []
    owners: list[FloatArray] = []
    hs: list[FloatArray] = []
    ss: list[FloatArray] = []
    hm: list[FloatArray] = []
    sm: list[FloatArray] = []
    lengths: list[FloatArray] = []
    starts: list[FloatArray] = []
    ends = np.roll(ccw, -1, axis=0)
    for s in unique_sorted(segment):
        rows = np.flatnonzero(segment == s)
        start = float(knots[s])
        cx, cy = trajectory.x.coefficients[s], trajectory.y.coefficients[s]
        features = []
        for first, second in zip(ccw, ends, strict=True):
            length = float(np.hypot(*(second - first)))
            u = (second - first) / length
            n = np.array([u[1], -u[0]])
            dx, dy = cx.copy(), cy.copy()
            dx[0] -= first[0]
            dy[0] -= first[1]
            h, sp = n[0] * dx + n[1] * dy, u[0] * dx + u[1] * dy
            h_mag, s_mag = np.abs(n[0] * dx) + np.abs(n[1] * dy), np.abs(u[0] * dx) + np.abs(u[1] * dy)
            cut_polys = (P.polyder(h),)  # where |h| may be smallest inside the slab
            features.append((h, sp, h_mag, s_mag, length, cut_polys))
            # the corner `first`: the polynomials dx, dy of p - corner (length -1 marks a corner)
            features.append((dx, dy, np.abs(dx), np.abs(dy), -1.0, (P.polyder(P.polyadd(P.polymul(dx, dx), P.polymul(dy, dy))),)))
        local_lo, local_hi = lo[rows] - start, hi[rows] - start
        order = np.argsort(local_lo, kind="stable")
        rows, local_lo, local_hi = rows[order], local_lo[order], local_hi[order]
        span = (float(local_lo[0]), float(local_hi[-1]))
        for first_poly, second_poly, first_mag, second_mag, length, cut_polys in features:
            guided = [z for poly in cut_polys for z in _real_roots(np.asarray(poly, dtype=float), *span)]
            cuts = unique_sorted(np.concatenate([local_lo, local_hi, guided]))
            a, b = cuts[:-1], cuts[1:]
            owner = np.searchsorted(local_lo, a, side="right") - 1
            keep = (owner >= 0) & (b <= local_hi[np.maximum(owner, 0)])  # drop gaps between intervals
            a, b, owner = a[keep], b[keep], owner[keep]
            count = a.size
            a_all.append(a)
            b_all.append(b)
            owners.append(rows[owner].astype(float))
            for store, value in ((hs, first_poly), (ss, second_poly), (hm, first_mag), (sm, second_mag)):
                store.append(np.broadcast_to(value, (count, value.size)))
            lengths.append(np.full(count, length))
            starts.append(np.full(count, start))
    return tuple(np.concatenate(x) for x in (a_all, b_all, owners, hs, ss, hm, sm, lengths, starts))


def _feature_bound(
    a: FloatArray, b: FloatArray, h: FloatArray, s: FloatArray, hm: FloatArray, sm: FloatArray, length: FloatArray
) -> FloatArray:
    """Lower bound on each cell of the distance to its feature: ``|h|`` where ``s`` may lie in
    ``[0, L]`` for an edge (``inf`` elsewhere); for a corner (``L < 0``; ``h``, ``s`` the
    polynomials of ``p - corner``) ``n . (p - corner)`` with ``n`` the unit direction to
    ``p`` at the cell's middle (``|p - c| >= n . (p - c)`` for any unit ``n``: linear in ``p``,
    so no squared distance loses the digits of a close pass)."""
    corner = length < 0
    out = np.full(a.size, np.inf)
    edge = ~corner
    if np.any(edge):
        h_lo, h_hi = _range(h[edge], hm[edge], a[edge], b[edge])
        s_lo, s_hi = _range(s[edge], sm[edge], a[edge], b[edge])
        out[edge] = np.where((s_hi < 0) | (s_lo > length[edge]), np.inf, np.maximum(np.maximum(h_lo, -h_hi), 0.0))
    if np.any(corner):
        mid = (a[corner] + b[corner]) / 2
        powers = mid[:, np.newaxis] ** np.arange(h.shape[1])
        gx, gy = (h[corner] * powers).sum(axis=1), (s[corner] * powers).sum(axis=1)
        norm = np.hypot(gx, gy)
        safe = np.where(norm > 0, norm, 1.0)
        nx, ny = np.where(norm > 0, gx / safe, 1.0), np.where(norm > 0, gy / safe, 0.0)
        g = nx[:, np.newaxis] * h[corner] + ny[:, np.newaxis] * s[corner]
        magnitude = np.abs(nx)[:, np.newaxis] * hm[corner] + np.abs(ny)[:, np.newaxis] * sm[corner]
        g_lo, _ = _range(g, magnitude, a[corner], b[corner])
        out[corner] = np.maximum(g_lo, 0.0)
    return out


def polygon_minima(
    trajectory: Trajectory,
    segment: NDArray[np.intp],
    lo: FloatArray,
    hi: FloatArray,
    ccw: FloatArray,
    depth: float,
    rounds: int = 60,
    enough: float = math.inf,
) -> PointMinima:
    """Lower bounds ``(n,)`` on the clearance (metres) of the trajectory's point to the convex
    polygon ``ccw`` (m, 2), counterclockwise, over ``n`` intervals ``[lo, hi]`` seconds, each
    inside segment ``segment[i]``; with the time (seconds) and clearance (metres) of the smallest
    clearance evaluated in each interval. ``depth``: no point is deeper inside than this (metres).
    Cells whose bound is already ``enough`` metres or more are not refined."""
    n = lo.size
    boundary = np.full(n, np.inf)
    a, b, owner_f, h, s, hm, sm, length, start = _feature_cells(trajectory, segment, lo, hi, ccw)
    owner = owner_f.astype(np.intp)
    seen_owner = [np.arange(n), np.arange(n)]
    seen_time = [lo, hi]
    seen_value = [polygon_signed_distance(trajectory.position(t), ccw) for t in seen_time]
    best = np.full(n, np.inf)  # smallest |sd| evaluated per interval (an upper bound on the boundary distance)
    for o, v in zip(seen_owner, seen_value, strict=True):
        np.minimum.at(best, o, np.abs(v))
    pending = (np.concatenate([a + start, b + start]), np.concatenate([owner, owner]))  # times not evaluated yet
    for round_ in range(rounds):
        cell = _feature_bound(a, b, h, s, hm, sm, length)
        value = polygon_signed_distance(trajectory.position(pending[0]), ccw)
        seen_time.append(pending[0])
        seen_owner.append(pending[1])
        seen_value.append(value)
        np.minimum.at(best, pending[1], np.abs(value))
        loose = (cell < best[owner] - TOLERANCE * (1.0 + best[owner])) & (cell < enough)
        if np.count_nonzero(loose) > MAX_CELLS:  # refine the loosest only: the others' bounds stand
            gap = np.where(loose, cell - best[owner], np.inf)
            loose[np.argsort(gap, kind="stable")[MAX_CELLS:]] = False
        if not np.any(loose) or round_ == rounds - 1:
            np.minimum.at(boundary, owner, cell)  # every cell's bound is valid: stop here
            break
        np.minimum.at(boundary, owner[~loose], cell[~loose])
        owner = np.concatenate([owner[loose], owner[loose]])
        a, b, h, s, hm, sm, length, start = (x[loose] for x in (a, b, h, s, hm, sm, length, start))
        mid = (a + b) / 2
        a, b = np.concatenate([a, mid]), np.concatenate([mid, b])
        h, s, hm, sm, length, start = (np.concatenate([x, x]) for x in (h, s, hm, sm, length, start))
        pending = (mid + start[: mid.size], owner[: mid.size])  # only the midpoints are new
    lower = np.where((boundary > 0) & (seen_value[0] > 0), boundary, np.minimum(boundary, -depth))
    owners, times, values = (np.concatenate(x) for x in (seen_owner, seen_time, seen_value))
    order = np.lexsort((values, owners))
    first = order[np.concatenate([[True], owners[order][1:] != owners[order][:-1]])]
    return PointMinima(lower, times[first], values[first])
