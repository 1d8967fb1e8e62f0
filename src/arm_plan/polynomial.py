"""Piecewise polynomials of odd order through via points (the report's ``TrajGen01``).

A segment of duration :math:`T` is the polynomial

.. math::

    x(t) = \\sum_{i=0}^{P} a_i \\, (t - t_k)^i, \\qquad t_k \\le t \\le t_k + T,

of odd order :math:`P`, whose first :math:`n = (P+1)/2` derivatives (orders :math:`0 .. n-1`:
position, velocity, acceleration, ...) are prescribed at both ends. That is :math:`P + 1` linear
conditions on :math:`P + 1` coefficients.

The boundary matrix in raw time has entries :math:`i!/(i-j)!\\,T^{i-j}`, which spans many orders of
magnitude for :math:`T = 10^3` and :math:`P = 9`. We solve instead in normalised time
:math:`\\tau = (t - t_k)/T \\in [0, 1]`, where the matrix depends on :math:`P` alone and is well
conditioned; derivatives scale as :math:`d^j x/d\\tau^j = T^j\\, d^j x/dt^j` and coefficients scale
back as :math:`a_i = b_i / T^i`.

Units: time in seconds; position in metres (or radians: nothing here knows what :math:`x` is).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import factorial

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import TrajectoryError

__all__ = ["traj_gen", "PiecewisePolynomial", "Trajectory"]

FloatArray = NDArray[np.float64]


@lru_cache(maxsize=16)
def _normalised_boundary_inverse(order: int) -> FloatArray:
    """Inverse of the boundary matrix in normalised time for odd ``order`` (cached per order)."""
    n = (order + 1) // 2
    m = np.zeros((order + 1, order + 1))
    for j in range(n):
        m[j, j] = factorial(j)  # j-th derivative at tau = 0
        for i in range(j, order + 1):  # j-th derivative at tau = 1
            m[n + j, i] = factorial(i) / factorial(i - j)
    inverse = np.linalg.inv(m)
    inverse.setflags(write=False)
    return inverse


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
        raise TrajectoryError(f"tfinal[{k}] = {durations[k]!r} s: every duration must be finite and > 0")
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
        TrajectoryError: shapes differ, values are not finite, or a duration is not positive.
    """
    start = _as_matrix("init", init)
    end = _as_matrix("final", final)
    if start.shape != end.shape:
        raise TrajectoryError(f"init has shape {start.shape} but final has shape {end.shape}; they must match")
    n, segments = start.shape
    durations = _as_durations(tfinal, segments)
    order = 2 * n - 1
    powers = np.arange(n)[:, np.newaxis]
    scale = durations[np.newaxis, :] ** powers  # T^j, derivative scaling to normalised time
    rhs = np.vstack([start * scale, end * scale])
    normalised = _normalised_boundary_inverse(order) @ rhs
    return normalised / durations[np.newaxis, :] ** np.arange(order + 1)[:, np.newaxis]


def _derivative_coefficients(coefficients: FloatArray, derivative: int) -> FloatArray:
    """Ascending coefficients (last axis) of the ``derivative``-th derivative."""
    order = coefficients.shape[-1] - 1
    if derivative > order:
        return np.zeros(coefficients.shape[:-1] + (1,))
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
        durations.setflags(write=False)
        coefficients.setflags(write=False)
        object.__setattr__(self, "durations", durations)
        object.__setattr__(self, "coefficients", coefficients)

    @property
    def knots(self) -> FloatArray:
        """Segment boundary times in seconds, ``k_max + 1`` values starting at 0."""
        return np.concatenate([[0.0], np.cumsum(self.durations)])

    @property
    def duration(self) -> float:
        """Total duration in seconds."""
        return float(np.sum(self.durations))

    def segment_index(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the segment holding each time (the last segment holds its end time)."""
        knots = self.knots
        return np.clip(np.searchsorted(knots, np.asarray(t, dtype=float), side="right") - 1, 0, len(self.durations) - 1)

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
        local = np.asarray(t, dtype=float) - self.knots[segment]
        coefficients = _derivative_coefficients(self.coefficients, derivative)[segment]
        value = np.zeros_like(local)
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
        d = np.zeros((1,) + p.shape) if derivatives is None else np.asarray(derivatives, dtype=float)
        stack = np.concatenate([p[np.newaxis], d], axis=0)  # (n, m, 2)
        coefficients = [traj_gen(stack[:, :-1, axis], stack[:, 1:, axis], durations) for axis in (0, 1)]
        return cls.from_coefficients(durations, *coefficients)

    @property
    def order(self) -> int:
        """Polynomial order P."""
        return self.x.coefficients.shape[1] - 1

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
        """``(..., 2)`` array of the ``derivative``-th derivative at global times ``t`` (seconds)."""
        return np.stack([self.x(t, derivative), self.y(t, derivative)], axis=-1)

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
        """Times from 0 to the end every ``dt`` seconds, the end included exactly."""
        if not (np.isfinite(dt) and dt > 0):
            raise TrajectoryError(f"dt must be finite and > 0, got {dt!r}")
        count = int(np.ceil(self.duration / dt - 1e-9))
        times = np.arange(count + 1) * dt
        times[-1] = self.duration
        return times

    def arc_length(self, start: float = 0.0, end: float | None = None) -> float:
        """Length in metres of the path traced between ``start`` and ``end`` seconds.

        Composite 10-point Gauss-Legendre on 64 panels per segment: the speed is the square root
        of a polynomial, smooth inside a segment, so this converges to ~1e-12 relative.
        """
        stop = self.duration if end is None else float(end)
        nodes, weights = np.polynomial.legendre.leggauss(10)
        edges = np.unique(np.concatenate([np.linspace(a, b, 65) for a, b in zip(self.knots[:-1], self.knots[1:])]))
        edges = edges[(edges > start) & (edges < stop)]
        edges = np.concatenate([[start], edges, [stop]])
        lo, hi = edges[:-1, np.newaxis], edges[1:, np.newaxis]
        t = (lo + hi) / 2 + (hi - lo) / 2 * nodes
        # Evaluate each panel with its own segment so a knot never splits a panel's polynomial.
        k = np.broadcast_to(self.x.segment_index((lo[:, 0] + hi[:, 0]) / 2)[:, np.newaxis], t.shape)
        velocity = np.stack([self.x.in_segment(k, t, 1), self.y.in_segment(k, t, 1)], axis=-1)
        speed = np.linalg.norm(velocity, axis=-1)
        return float(np.sum((hi - lo)[:, 0] / 2 * (speed @ weights)))
