"""The search of :func:`arm_plan.dynamics.peaks.joint_profile`: the largest |q̇|, |q̈| and |τ| of a
motion piece by piece, for any :class:`Kernel` that evaluates them (rad/s, rad/s^2, N m at times
in seconds).

**Search.** Each segment is sampled at ``samples`` + 1 evenly spaced times. Every sample not below
both neighbours (the ends included) that is within half of its segment's sampled maximum brackets
a local maximum between its neighbours; safeguarded parabolic interpolation (Brent's method for a
maximum, with golden-section steps when a parabola fails), all brackets at once, refines it to a
bracket of ``REFINE_TOLERANCE`` (1e-6) of the segment's duration. Near a smooth interior maximum
the value error is quadratic in the bracket width, :math:`\\tfrac12 |f''| \\delta^2`, about 1e-12
relative; a maximum at a segment's end is one of the samples, so it is exact. The reported peak
of a segment is the largest of its refined maxima and its samples, so it is never below a sample.
Two maxima closer than one sample step could hide one another; at the default 512 samples per
segment that needs features far finer than a polynomial of order <= 9 through an arm of bounded
curvature produces away from the singularity.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from arm_plan.types import FloatArray

__all__ = ["MAX_REFINE_STEPS", "REFINE_TOLERANCE", "Kernel", "Pieces", "Search", "refine"]

#: Golden-section brackets stop at this fraction of their segment's duration.
REFINE_TOLERANCE = 1e-6
#: Most refinement steps per bracket (parabolic steps converge in far fewer).
MAX_REFINE_STEPS = 80
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def _parabolic_maxima(
    function: Callable[[FloatArray], FloatArray],
    a: FloatArray,
    b: FloatArray,
    c: FloatArray,
    fa: FloatArray,
    fb: FloatArray,
    fc: FloatArray,
    tolerance: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Vectorised safeguarded parabolic-interpolation maximisation (Brent's idea, golden fallback).

    Each bracket ``a < b < c`` has ``f(b) >= f(a), f(c)``. A step probes the vertex of the parabola
    through the three points when it lies inside the bracket, else a golden-section point of the
    larger half; a probe never lands closer than 0.4 ``tolerance`` to ``b``, so the bracket closes
    to ``tolerance``. Returns the largest values found and where.
    """
    a, b, c, fa, fb, fc = (v.copy() for v in (a, b, c, fa, fb, fc))
    for iteration in range(MAX_REFINE_STEPS):
        active = (c - a) > tolerance
        if not np.any(active):
            break
        with np.errstate(divide="ignore", invalid="ignore"):
            p = (b - a) ** 2 * (fb - fc) - (b - c) ** 2 * (fb - fa)
            q = 2.0 * ((b - a) * (fb - fc) - (b - c) * (fb - fa))
            vertex = b - p / q
        right = (c - b) > (b - a)
        golden = np.where(right, b + (1 - _GOLDEN) * (c - b), b - (1 - _GOLDEN) * (b - a))
        usable = np.isfinite(vertex) & (vertex > a) & (vertex < c) & (iteration % 4 != 3)  # every 4th step golden
        x = np.where(usable, vertex, golden)
        nudge = 0.4 * tolerance
        close = np.abs(x - b) < nudge
        x = np.where(close, np.where(right, b + nudge, b - nudge), x)
        x = np.where(active, np.clip(x, a, c), b)
        fx = function(x)
        better = active & (fx > fb)
        above = x > b
        # the best point moves to x; the old best becomes the end on x's far side
        new_a = np.where(better & above, b, np.where(active & ~better & ~above, x, a))
        new_fa = np.where(better & above, fb, np.where(active & ~better & ~above, fx, fa))
        new_c = np.where(better & ~above, b, np.where(active & ~better & above, x, c))
        new_fc = np.where(better & ~above, fb, np.where(active & ~better & above, fx, fc))
        b, fb = np.where(better, x, b), np.where(better, fx, fb)
        a, fa, c, fc = new_a, new_fa, new_c, new_fc
    return fb, b


class Pieces(NamedTuple):
    """The smooth pieces a motion is searched on: polynomial segments, or a time law's intervals
    (cut at the free directions' knots for N >= 3 joints).

    ``starts``/``spans`` (``(K,)`` s) where each piece begins and how long it lasts; ``segment``
    the path segment of each piece (``(K,)``) and ``segments`` how many the path has.
    """

    starts: FloatArray
    spans: FloatArray
    segment: NDArray[np.intp]
    segments: int


class Kernel(Protocol):
    """What the search evaluates, piece by piece (one-sided at a piece's ends)."""

    dof: int
    has_inertia: bool

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(n, 3, N)`` |q̇|, |q̈|, |τ| and ``(n,)`` |sin(a2 - a1)| at ``times``, each in ``piece``."""

    def velocities(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint speeds and angles ``(n, N)`` at ``times``, each in ``piece``."""

    def impulse(self, q: FloatArray, delta: FloatArray) -> FloatArray:
        """``(n, N)`` M(q) Δq̇ for jumps ``delta`` of the joint speeds."""


class Search:
    """One peak search: what it evaluates, the pieces, and the smallest |sin(a2 - a1)| seen so far."""

    def __init__(self, kernel: Kernel, pieces: Pieces, gravity: tuple[float, float, float]):
        self.kernel, self.pieces, self.gravity = kernel, pieces, gravity
        self.seen_s: list[tuple[float, float]] = []

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> FloatArray:
        """``(n, 3 N)`` |q̇|, |q̈|, |τ| (channel = quantity * N + joint) at ``times``, each in ``piece``."""
        v, s = self.kernel.values(piece, times)
        if s.size:
            self.seen_s.append((float(s.min()), float(times[int(np.argmin(s))])))
        return v.reshape(times.size, 3 * self.kernel.dof)


def _brackets(values: FloatArray, times: FloatArray, best: FloatArray, samples: int) -> tuple[NDArray[np.intp], ...]:
    """Sample indices (piece row, column, channel) that bracket a local maximum worth refining."""
    left = np.concatenate([np.full(values[:, :1].shape, -np.inf), values[:, :-1]], axis=1)
    right = np.concatenate([values[:, 1:], np.full(values[:, :1].shape, -np.inf)], axis=1)
    candidate = (values >= left) & (values >= right) & np.isfinite(values) & (values >= 0.5 * best[:, np.newaxis, :]) & (values > 0)
    return tuple(np.nonzero(candidate))


def refine(
    search: Search, chosen: NDArray[np.intp], times: FloatArray, values: FloatArray, best: FloatArray, best_time: FloatArray
) -> None:
    """Refine every bracketed local maximum (module docstring); raises ``best``/``best_time`` in place."""
    samples = times.shape[1] - 1
    rows, cols, channels = _brackets(values, times, best, samples)
    if not rows.size:
        return
    piece = chosen[rows]
    a = times[rows, np.maximum(cols - 1, 0)]
    c = times[rows, np.minimum(cols + 1, samples)]
    b = times[rows, cols]
    fa = values[rows, np.maximum(cols - 1, 0), channels]
    fb = values[rows, cols, channels]
    fc = values[rows, np.minimum(cols + 1, samples), channels]

    def value(t: FloatArray, index: NDArray[np.intp]) -> FloatArray:
        return search.values(piece[index], t)[np.arange(t.size), channels[index]]

    inner = (cols > 0) & (cols < samples)
    keep = inner.copy()
    _end_brackets(np.flatnonzero(~inner), cols == 0, value, (a, b, c), (fa, fb, fc), keep, search.pieces.spans[piece])
    index = np.flatnonzero(keep)
    if not index.size:
        return
    tolerance = REFINE_TOLERANCE * search.pieces.spans[piece[index]]
    refined, at = _parabolic_maxima(lambda t: value(t, index), a[index], b[index], c[index], fa[index], fb[index], fc[index], tolerance)
    for i, r, t_at in zip(index, refined, at, strict=True):
        k, ch = rows[i], channels[i]
        if r > best[k, ch]:
            best[k, ch], best_time[k, ch] = r, t_at


def _end_brackets(
    ends: NDArray[np.intp],
    first: NDArray[np.bool_],
    value: Callable[[FloatArray, NDArray[np.intp]], FloatArray],
    points: tuple[FloatArray, FloatArray, FloatArray],
    values: tuple[FloatArray, FloatArray, FloatArray],
    keep: NDArray[np.bool_],
    spans: FloatArray,
) -> None:
    """Brackets for maxima next to a piece's end sample (in place).

    The end sample is a candidate when it is above its neighbour; a maximum may still lie between
    them. The midpoint makes the triple (neighbour, mid, end) when it is higher than both; else a
    probe just inside the end (``2 * REFINE_TOLERANCE`` of the piece) does when it is higher than
    the end (the function falls into the end: the maximum is inside). Otherwise the end itself is
    the local maximum (already a sample).
    """
    if not ends.size:
        return
    (a, b, c), (fa, fb, fc) = points, values
    start = first[ends]
    other = np.where(start, c[ends], a[ends])
    end, f_end, f_other = b[ends].copy(), fb[ends].copy(), np.where(start, fc[ends], fa[ends])
    mid = (end + other) / 2
    f_mid = value(mid, ends)
    near = end + np.where(start, 1.0, -1.0) * 2 * REFINE_TOLERANCE * spans[ends]
    f_near = value(near, ends)
    use_mid = f_mid > np.maximum(f_end, f_other)
    middle, f_middle = np.where(use_mid, mid, near), np.where(use_mid, f_mid, f_near)
    a[ends], c[ends] = np.minimum(end, other), np.maximum(end, other)
    fa[ends], fc[ends] = np.where(start, f_end, f_other), np.where(start, f_other, f_end)
    b[ends], fb[ends] = middle, f_middle
    keep[ends] = use_mid | (f_near > f_end)
