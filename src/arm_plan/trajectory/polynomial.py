"""Piecewise polynomials of odd order through via points (the report's ``TrajGen01``).

A segment of duration :math:`T` is the polynomial

.. math::

    x(t) = \\sum_{i=0}^{P} a_i \\, (t - t_k)^i, \\qquad t_k \\le t \\le t_k + T,

of odd order :math:`P`, whose first :math:`n = (P+1)/2` derivatives (orders :math:`0 .. n-1`:
position, velocity, acceleration, ...) are prescribed at both ends. That is :math:`P + 1` linear
conditions on :math:`P + 1` coefficients. The coefficients :math:`a_i` are the contract (design.md
section 2, the plan JSON's ``coefficients``): monomials in local time, ascending.

**The solve is exact, then rounded once.** In normalised time :math:`\\tau = (t - t_k)/T` write
:math:`b_i = a_i T^i` and the end data as Taylor coefficients :math:`c_j = x^{(j)} T^j / j!`. The
conditions become :math:`b_j = c^{0}_j` and :math:`\\sum_i \\binom{i}{j} b_i = c^{1}_j` for
:math:`j < n`: an integer matrix of determinant 1 that depends on :math:`P` alone, whose inverse
:math:`K` is an integer matrix too (computed once per order with :class:`fractions.Fraction`).
Every float is a ratio of integers with a power-of-two denominator, so
:math:`a_i = (K c)_i / T^i` is computed exactly in integer arithmetic and rounded to the nearest
float once: each stored coefficient is the correctly rounded coefficient of the exact
interpolant of the given data, whatever the duration (:mod:`arm_plan.trajectory.taylor`).

**Why orders are limited to** :data:`MAX_ORDER` = 9. Even correctly rounded, monomial
coefficients carry an error of about :math:`\\epsilon \\sum_i |b_i| \\, i!/(i-j)!` into the
:math:`j`-th derivative at the segment's end (:math:`\\epsilon = 2^{-53}`), and plain Horner
evaluation adds as much again. Relative to the derivative's size over the segment that ratio is
the monomial basis's condition number on [0, 1], which grows like :math:`(3 + \\sqrt 8)^{P-j}`
(the shifted Chebyshev polynomial attains it). Worst relative error of derivatives 0 .. n-1 at
both ends, evaluated from the stored coefficients in local time, durations 1e-3 .. 1e3 s, 300
draws per order (``scripts/order_accuracy.py``; random data: derivative j scaled by 1/T^j;
adversarial: shifted Chebyshev polynomials and their integrals; old: the previous solve, a float
inverse of the normalised matrix):

=====  ============  ===========  ================
P      random data   adversarial  adversarial, old
=====  ============  ===========  ================
3      1.4e-15       7.1e-15      9.5e-14
5      9.7e-15       2.0e-13      2.5e-12
7      7.6e-14       8.2e-12      9.0e-11
9      6.1e-13       2.2e-10      3.5e-09
11     5.1e-12       5.5e-09      3.5e-07
13     4.8e-11       2.9e-07      9.6e-06
15     5.0e-10       6.8e-06      9.4e-04
17     3.4e-09       2.8e-04      4.8e-01
=====  ============  ===========  ================

So 9 is the largest order whose worst case, adversarial data included, reproduces every
derivative to 1e-9 relative; larger orders are refused (:class:`~arm_plan.errors.TrajectoryError`). P = 9 matches position through
snap, every derivative a scenario can name.

Units: time in seconds; position in metres (or radians: nothing here knows what :math:`x` is).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.errors import TrajectoryError
from arm_plan.trajectory.taylor import segment_coefficients
from arm_plan.types import FloatArray, unique_sorted

__all__ = ["MAX_ORDER", "MAX_SAMPLES", "PiecewisePolynomial", "Trajectory", "traj_gen"]

#: Largest polynomial order :func:`traj_gen` accepts: every derivative it matches is reproduced to
#: 1e-9 relative from the monomial coefficients for durations 1e-3 .. 1e3 s (see the module text).
MAX_ORDER = 9

#: Largest number of samples :meth:`Trajectory.sample_times` makes (it refuses a finer ``dt``).
MAX_SAMPLES = 2_000_000


def _as_matrix(name: str, value: ArrayLike) -> FloatArray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 1:
        array = array[np.newaxis, :]
    if array.ndim != 2 or array.size == 0:
        raise TrajectoryError(f"{name} must be a non-empty ((P+1)/2) x k_max matrix, got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise TrajectoryError(f"{name} contains NaN or infinite values")
    return array


def _as_durations(value: ArrayLike, segments: int) -> FloatArray:
    durations = np.asarray(value, dtype=float).reshape(-1)
    if durations.size != segments:
        raise TrajectoryError(f"tfinal has {durations.size} durations but there are {segments} segments")
    bad = ~np.isfinite(durations) | (durations <= 0.0)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise TrajectoryError(f"tfinal[{k}] = {float(durations[k])!r} s: every duration must be finite and > 0")
    return durations


def traj_gen(init: ArrayLike, final: ArrayLike, tfinal: ArrayLike) -> FloatArray:
    """Coefficients of a piecewise polynomial matching derivatives at both ends of each segment.

    The report's ``SegmentCoeff = TrajGen01(init, final, tfinal)``.

    Args:
        init: ``n x k_max`` matrix; column ``k`` holds segment ``k``'s derivatives of order
            ``0 .. n-1`` at its start (metres, metres per second, ...). A 1-D array is one row.
        final: the same at each segment's end; same shape as ``init``.
        tfinal: ``k_max`` segment durations in seconds, finite and positive.

    Returns:
        ``(P+1) x k_max`` array with ``P = 2n - 1``; column ``k`` holds ascending coefficients
        ``a_0 .. a_P`` in local time ``t - t_k`` (design.md section 2).

    Raises:
        TrajectoryError: shapes differ, values are not finite, a duration is not positive, the order
            ``2n - 1`` is above :data:`MAX_ORDER`, or a coefficient overflows a float.
    """
    start = _as_matrix("init", init)
    end = _as_matrix("final", final)
    if start.shape != end.shape:
        raise TrajectoryError(f"init has shape {start.shape} but final has shape {end.shape}; they must match")
    n, segments = start.shape
    durations = _as_durations(tfinal, segments)
    order = 2 * n - 1
    if order > MAX_ORDER:
        raise TrajectoryError(
            f"order P = {order} (init has {n} rows) is above the limit MAX_ORDER = {MAX_ORDER}: "
            "higher orders cannot be evaluated accurately from monomial coefficients"
        )
    columns = []
    for k in range(segments):
        try:
            column = segment_coefficients(order, start[:, k].tolist(), end[:, k].tolist(), float(durations[k]))
        except OverflowError:
            column = [math.inf]
        if not all(math.isfinite(value) for value in column):
            raise TrajectoryError(f"segment {k}: the coefficients overflow a float (tfinal[{k}] = {float(durations[k])!r} s)")
        columns.append(column)
    return np.array(columns, dtype=np.float64).T


def _segment_of(knots: FloatArray, times: FloatArray) -> NDArray[np.intp]:
    """Index of the segment holding each time (the last segment holds its end time)."""
    return np.clip(np.searchsorted(knots, times, side="right") - 1, 0, knots.size - 2)


def _derivative_coefficients(coefficients: FloatArray, derivative: int) -> FloatArray:
    """Ascending coefficients (last axis) of the ``derivative``-th derivative."""
    order = coefficients.shape[-1] - 1
    if derivative > order:
        return np.zeros((*coefficients.shape[:-1], 1))
    i = np.arange(derivative, order + 1)
    falling = np.ones(i.size)
    for j in range(derivative):
        falling *= i - j
    return coefficients[..., derivative:] * falling


@dataclass(frozen=True)
class PiecewisePolynomial:
    """A scalar piecewise polynomial: ``durations[k]`` seconds per segment, coefficients per segment.

    Attributes:
        durations: ``(k_max,)`` segment durations in seconds.
        coefficients: ``(k_max, P+1)`` ascending coefficients in local time (the transpose of
            :func:`traj_gen`'s output).
    """

    durations: FloatArray
    coefficients: FloatArray

    def __post_init__(self) -> None:
        durations = _as_durations(self.durations, np.shape(self.coefficients)[0])
        coefficients = np.array(self.coefficients, dtype=float)
        if coefficients.ndim != 2:
            raise TrajectoryError(f"coefficients must be k_max x (P+1), got shape {coefficients.shape}")
        knots = np.concatenate([[0.0], np.cumsum(durations)])
        for array in (durations, coefficients, knots):
            array.setflags(write=False)
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "coefficients", coefficients)
        object.__setattr__(self, "_knots", knots)  # computed once: evaluation is on every hot path

    @property
    def knots(self) -> FloatArray:
        """Segment boundary times in seconds, ``k_max + 1`` values starting at 0 (read-only)."""
        knots: FloatArray = self.__dict__["_knots"]
        return knots

    @property
    def duration(self) -> float:
        """Total duration in seconds."""
        return float(np.sum(self.durations))

    def segment_index(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the segment holding each time (the last segment holds its end time)."""
        return _segment_of(self.knots, np.asarray(t, dtype=float))

    def __call__(self, t: ArrayLike, derivative: int = 0) -> FloatArray:
        """Value (or ``derivative``-th time derivative) at global times ``t`` in seconds.

        Times outside ``[0, duration]`` extrapolate the first or last segment.
        """
        if derivative < 0:
            raise TrajectoryError(f"derivative must be >= 0, got {derivative}")
        times = np.asarray(t, dtype=float)
        return self.in_segment(self.segment_index(times), times, derivative)

    def in_segment(self, k: ArrayLike, t: ArrayLike, derivative: int = 0) -> FloatArray:
        """Like calling the polynomial, but evaluating segment ``k[i]`` at global time ``t[i]``."""
        segment = np.asarray(k)
        local: FloatArray = np.asarray(t, dtype=np.float64) - self.knots[segment]
        coefficients = _derivative_coefficients(self.coefficients, derivative)[segment]
        value: FloatArray = np.zeros_like(local)
        for c in np.moveaxis(coefficients, -1, 0)[::-1]:  # Horner, vectorised over times
            value = value * local + c
        return value


@dataclass(frozen=True)
class Trajectory:
    """A planar trajectory: one :class:`PiecewisePolynomial` per axis sharing the same knots.

    Attributes:
        x: Piecewise polynomial of the x coordinate in metres.
        y: Piecewise polynomial of the y coordinate in metres.
    """

    x: PiecewisePolynomial
    y: PiecewisePolynomial

    def __post_init__(self) -> None:
        if self.x.durations.shape != self.y.durations.shape or not np.array_equal(self.x.durations, self.y.durations):
            raise TrajectoryError("x and y must share the same segment durations")

    @classmethod
    def from_coefficients(cls, durations: ArrayLike, x_coefficients: ArrayLike, y_coefficients: ArrayLike) -> Trajectory:
        """Build from two ``(P+1) x k_max`` coefficient matrices as returned by :func:`traj_gen`."""
        return cls(
            PiecewisePolynomial(np.asarray(durations, dtype=float), np.asarray(x_coefficients, dtype=float).T),
            PiecewisePolynomial(np.asarray(durations, dtype=float), np.asarray(y_coefficients, dtype=float).T),
        )

    @classmethod
    def through(
        cls,
        positions: ArrayLike,
        durations: ArrayLike,
        derivatives: ArrayLike | None = None,
    ) -> Trajectory:
        """The trajectory through knots with prescribed derivatives.

        Args:
            positions: ``(m, 2)`` knot positions in metres, ``m >= 2``.
            durations: ``m - 1`` segment durations in seconds.
            derivatives: ``(n - 1, m, 2)`` derivatives of order 1 .. n-1 at the knots (m/s, m/s², ...);
                ``None`` means cubic with zero velocity everywhere.
        """
        p = np.asarray(positions, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
            raise TrajectoryError(f"positions must be an (m, 2) array with m >= 2, got shape {p.shape}")
        d = np.zeros((1, *p.shape)) if derivatives is None else np.asarray(derivatives, dtype=float)
        stack = np.concatenate([p[np.newaxis], d], axis=0)  # (n, m, 2)
        coefficients = [traj_gen(stack[:, :-1, axis], stack[:, 1:, axis], durations) for axis in (0, 1)]
        return cls.from_coefficients(durations, *coefficients)

    @property
    def order(self) -> int:
        """Polynomial order P."""
        return int(self.x.coefficients.shape[1]) - 1

    @property
    def durations(self) -> FloatArray:
        """Segment durations in seconds."""
        return self.x.durations

    @property
    def knots(self) -> FloatArray:
        """Knot times in seconds."""
        return self.x.knots

    @property
    def duration(self) -> float:
        """Total duration in seconds."""
        return self.x.duration

    def coefficient_matrices(self) -> tuple[FloatArray, FloatArray]:
        """``(xtCoeff, ytCoeff)``, each ``(P+1) x k_max`` in the report's layout."""
        return self.x.coefficients.T.copy(), self.y.coefficients.T.copy()

    def evaluate(self, t: ArrayLike, derivative: int = 0) -> FloatArray:
        """``(..., 2)`` array of the ``derivative``-th derivative at global times ``t`` (seconds).

        Both axes in one Horner pass (the same operations per axis as evaluating each alone)."""
        if derivative < 0:
            raise TrajectoryError(f"derivative must be >= 0, got {derivative}")
        times = np.asarray(t, dtype=np.float64)
        knots = self.knots
        segment = _segment_of(knots, times)
        cache: dict[int, FloatArray] = self.__dict__.setdefault("_stacked", {})
        if derivative not in cache:  # (P + 1 - derivative, k_max, 2): highest power first
            both = np.stack([_derivative_coefficients(a.coefficients, derivative) for a in (self.x, self.y)], axis=-1)
            cache[derivative] = np.ascontiguousarray(np.moveaxis(both, 1, 0)[::-1])
        local = (times - knots[segment])[..., np.newaxis]
        value: FloatArray = np.zeros((*times.shape, 2))
        for c in cache[derivative]:
            value = value * local + c[segment]
        return value

    def position(self, t: ArrayLike) -> FloatArray:
        """Positions in metres at times ``t``, shape ``(..., 2)``."""
        return self.evaluate(t, 0)

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Velocities in m/s at times ``t``, shape ``(..., 2)``."""
        return self.evaluate(t, 1)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        """Accelerations in m/s² at times ``t``, shape ``(..., 2)``."""
        return self.evaluate(t, 2)

    def sample_times(self, dt: float) -> FloatArray:
        """Times from 0 to the end every ``dt`` seconds, the end included exactly.

        Raises:
            TrajectoryError: ``dt`` is not a finite positive number of seconds, or it would make
                more than :data:`MAX_SAMPLES` samples.
        """
        try:
            step = float(dt)
        except (TypeError, ValueError):
            raise TrajectoryError(f"dt must be a number of seconds, got {dt!r}") from None
        if not (math.isfinite(step) and step > 0):
            raise TrajectoryError(f"dt must be finite and > 0, got {step!r}")
        duration = self.duration
        ratio = duration / step
        samples = math.ceil(ratio - 1e-9) + 1 if math.isfinite(ratio) else math.inf
        if samples > MAX_SAMPLES:
            smallest = duration / (MAX_SAMPLES - 1) * (1 + 1e-6)
            raise TrajectoryError(
                f"dt = {step!r} s over {duration:g} s would make {samples} samples, more than the limit "
                f"MAX_SAMPLES = {MAX_SAMPLES}; use dt >= {smallest:.6g} s"
            )
        count = int(samples) - 1
        times: FloatArray = np.arange(count + 1, dtype=np.float64) * step
        times[-1] = duration
        return times

    def arc_length(self, start: float = 0.0, end: float | None = None) -> float:
        """Length in metres of the path traced between ``start`` and ``end`` seconds.

        Composite 10-point Gauss-Legendre on 64 panels per segment: the speed is the square root
        of a polynomial, smooth inside a segment, so this converges to ~1e-12 relative.
        """
        stop = self.duration if end is None else float(end)
        nodes, weights = np.polynomial.legendre.leggauss(10)
        edges = unique_sorted(np.concatenate([np.linspace(a, b, 65) for a, b in itertools.pairwise(self.knots)]))
        edges = edges[(edges > start) & (edges < stop)]
        edges = np.concatenate([[start], edges, [stop]])
        lo, hi = edges[:-1, np.newaxis], edges[1:, np.newaxis]
        t = (lo + hi) / 2 + (hi - lo) / 2 * nodes
        # Evaluate each panel with its own segment so a knot never splits a panel's polynomial.
        k = np.broadcast_to(self.x.segment_index((lo[:, 0] + hi[:, 0]) / 2)[:, np.newaxis], t.shape)
        velocity = np.stack([self.x.in_segment(k, t, 1), self.y.in_segment(k, t, 1)], axis=-1)
        speed = np.linalg.norm(velocity, axis=-1)
        return float(np.sum((hi - lo)[:, 0] / 2 * (speed @ weights)))
