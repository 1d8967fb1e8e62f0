"""Peaks of the tip's speed and acceleration over the whole continuous motion, against the tip limits.

The scenario's ``[limits]`` may give ``tip_speed`` (m/s) and ``tip_acceleration`` (m/s^2): bounds on
|ẋ| and |ẍ| of the tip, for any end-effector (a point too), kept by every retime (design.md 9).

**Exact peaks.** The motion is searched piece by piece: the polynomial segments of a trajectory,
or the grid intervals of a time law (:class:`~arm_plan.trajectory.time_law.TimedPath`). On one
piece the path is one polynomial p(s) of order P, and with σ = (s - s_a) / h ∈ [0, 1] the squared
path speed is linear, :math:`x = \\dot s^2 = x_a + 2 u h \\sigma` (u = s̈ constant; a plain
trajectory has x = 1, u = 0). So

.. math::

    |\\dot{\\mathbf x}|^2 = |p'|^2 x, \\qquad \\ddot{\\mathbf x} = p'' x + p' u

are polynomials in σ (degrees 2P - 1 and 2P - 2), and each squared magnitude's maximum over the
closed piece is at an end or at a real root of its derivative in (0, 1). The roots are those of
the companion matrix (:func:`numpy.roots`); every root whose imaginary part is below
``ROOT_IMAG`` is a candidate (its real part, clipped to the piece), and so are ``SAMPLES`` + 1
evenly spaced points, so a root the eigenvalues blur can only add candidates, never lose the
maximum: the value error at a simple root blurred by δ is second order in δ. The ends are
evaluated with the piece's own polynomial (one-sided at knots).

**Order 1.** The tip velocity is constant on each segment and jumps at every knot where it
changes and at both ends (rest outside the motion): the acceleration is then unbounded (``inf``
at the first jump, ``jump_time``), so a tip acceleration limit is never met.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.scenario import Limits
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = ["TIP_QUANTITIES", "TIP_UNITS", "TipLimits", "TipProfile", "tip_profile"]

TIP_QUANTITIES: tuple[str, str] = ("speed", "acceleration")
TIP_UNITS: dict[str, str] = {"speed": "m/s", "acceleration": "m/s^2"}
#: Evenly spaced candidates per piece besides the ends and the roots (a safety net).
SAMPLES = 16
#: Largest imaginary part (in σ, the piece's unit interval) of a root taken as a candidate.
ROOT_IMAG = 1e-4
#: Leading coefficients this small relative to the largest are dropped before root finding.
TRIM = 1e-13
#: A peak this little (relative) above its limit still counts as within it (as the joints').
LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class TipLimits:
    """The tip's limits, NaN where there is none: ``speed`` (m/s) and ``acceleration`` (m/s^2)."""

    speed: float = math.nan
    acceleration: float = math.nan

    @classmethod
    def of(cls, limits: Limits | None) -> TipLimits:
        """The scenario's ``tip_speed`` and ``tip_acceleration`` (NaN where not given)."""
        if limits is None:
            return cls()
        speed = math.nan if limits.tip_speed is None else float(limits.tip_speed)
        acceleration = math.nan if limits.tip_acceleration is None else float(limits.tip_acceleration)
        return cls(speed, acceleration)

    def vector(self) -> FloatArray:
        """``(2,)`` speed and acceleration limits (TIP_QUANTITIES order)."""
        return np.array([self.speed, self.acceleration])

    @property
    def any(self) -> bool:
        """True when at least one tip limit is given."""
        return bool(np.any(np.isfinite(self.vector())))


@dataclass(frozen=True)
class TipProfile:
    """Peaks of the tip's |ẋ| (m/s) and |ẍ| (m/s^2) over a whole motion, against the tip limits.

    Attributes:
        peaks: ``(2,)`` speed and acceleration peaks (``inf`` acceleration at an order-1 jump).
        peak_times: ``(2,)`` when each occurs, seconds (executed time).
        limits: the tip limits in force.
        piece_peaks: ``(K, 2)`` the peaks per piece (segments, or a time law's intervals).
        jump_time: the first instant the tip velocity jumps (order 1), or None.
    """

    peaks: FloatArray
    peak_times: FloatArray
    limits: TipLimits
    piece_peaks: FloatArray
    jump_time: float | None = None

    @property
    def ratios(self) -> FloatArray:
        """``(2,)`` peak over limit, NaN where there is no limit."""
        with np.errstate(invalid="ignore"):
            out: FloatArray = self.peaks / self.limits.vector()
        return out

    @property
    def worst(self) -> tuple[str, float, float] | None:
        """``(quantity, ratio, time)`` of the largest peak over its limit; None without tip limits."""
        if not self.limits.any:
            return None
        ratios = np.where(np.isnan(self.ratios), -np.inf, self.ratios)
        c = int(np.argmax(ratios))
        return TIP_QUANTITIES[c], float(ratios[c]), float(self.peak_times[c])

    @property
    def worst_ratio(self) -> float:
        """The largest peak over its limit (NaN without tip limits)."""
        worst = self.worst
        return math.nan if worst is None else worst[1]

    @property
    def within_limits(self) -> bool:
        """True when no peak exceeds its limit by more than ``LIMIT_TOLERANCE``."""
        ratios = self.ratios
        return bool(np.all(np.isnan(self.limits.vector()) | (ratios <= 1.0 + LIMIT_TOLERANCE)))


class _Pieces:
    """The pieces of a motion as polynomials in σ ∈ [0, 1]: per piece the start time, the map from
    σ to executed time, and the coefficients (ascending in σ) of |ẋ|^2 and |ẍ|^2."""

    def __init__(self, motion: Trajectory | TimedPath, chosen: NDArray[np.intp] | None):
        if isinstance(motion, TimedPath):
            path, law = motion.path, motion.law
            s_a, s_b, segment = law.s[:-1], law.s[1:], motion.segment
            x_a, u = law.sdot[:-1] ** 2, law.sddot.copy()
            self.t_a, self.sdot_a = law.times[:-1], law.sdot[:-1]
        else:
            path = motion
            s_a, s_b, segment = path.knots[:-1], path.knots[1:], np.arange(len(path.durations))
            x_a, u = np.ones(s_a.size), np.zeros(s_a.size)
            self.t_a, self.sdot_a = s_a, np.ones(s_a.size)
        self.count = s_a.size
        chosen = np.arange(self.count) if chosen is None else chosen
        self.chosen = chosen
        s_a, s_b, segment, x_a, u = s_a[chosen], s_b[chosen], segment[chosen], x_a[chosen], u[chosen]
        self.t_a, self.sdot_a, self.u = self.t_a[chosen], self.sdot_a[chosen], u
        h = s_b - s_a
        self.s_a, self.h = s_a, h
        order = path.order
        # Taylor coefficients in σ of each axis: p^(m)(s_a) h^m / m!, m = 0 .. P
        taylor = np.stack(
            [
                np.stack([axis.in_segment(segment, s_a, m) for axis in (path.x, path.y)], axis=-1) * (h**m / math.factorial(m))[:, None]
                for m in range(order + 1)
            ],
            axis=1,
        )  # (K, P + 1, 2)
        d1 = _derivative(taylor) / h[:, None, None]  # p'(s) in σ
        d2 = _derivative(d1) / h[:, None, None]  # p''(s)
        x = np.zeros((chosen.size, 2, 1))
        x[:, 0, 0], x[:, 1, 0] = x_a, 2.0 * u * h  # x(σ), ascending
        speed2 = _multiply(_square(d1), x[:, :, 0])
        acceleration = _add(_multiply_axes(d2, x[:, :, 0]), d1 * u[:, None, None])
        self.squares = (speed2, _square(acceleration))

    def time(self, row: NDArray[np.intp], sigma: FloatArray) -> FloatArray:
        """Executed time of σ in piece ``row``: the law's own quadratic inverted (t = s for a trajectory)."""
        ds = sigma * self.h[row]
        x = np.maximum(self.sdot_a[row] ** 2 + 2.0 * self.u[row] * ds, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(ds > 0, 2.0 * ds / (self.sdot_a[row] + np.sqrt(x)), 0.0)
        out: FloatArray = self.t_a[row] + tau
        return out


def _derivative(c: FloatArray) -> FloatArray:
    """d/dσ of ascending coefficients along axis 1 (kept at least one long)."""
    if c.shape[1] == 1:
        return np.zeros_like(c)
    powers = np.arange(1, c.shape[1]).reshape((1, -1) + (1,) * (c.ndim - 2))
    out: FloatArray = c[:, 1:] * powers
    return out


def _multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Product of ascending polynomials ``(K, n)`` and ``(K, m)`` per row."""
    out = np.zeros((a.shape[0], a.shape[1] + b.shape[1] - 1))
    for j in range(b.shape[1]):
        out[:, j : j + a.shape[1]] += a * b[:, j : j + 1]
    return out


def _multiply_axes(a: FloatArray, b: FloatArray) -> FloatArray:
    """``(K, n, 2)`` vector polynomials times ``(K, m)`` scalar ones."""
    return np.stack([_multiply(a[:, :, i], b) for i in range(2)], axis=-1)


def _add(a: FloatArray, b: FloatArray) -> FloatArray:
    n = max(a.shape[1], b.shape[1])
    out = np.zeros((a.shape[0], n, *a.shape[2:]))
    out[:, : a.shape[1]] += a
    out[:, : b.shape[1]] += b
    return out


def _square(v: FloatArray) -> FloatArray:
    """|v|^2 of ``(K, n, 2)`` vector polynomials."""
    return _multiply(v[:, :, 0], v[:, :, 0]) + _multiply(v[:, :, 1], v[:, :, 1])


def _evaluate(c: FloatArray, sigma: FloatArray) -> FloatArray:
    """``(K, n)`` ascending polynomials at ``(K, m)`` points each."""
    value = np.zeros_like(sigma) + c[:, -1:]
    for i in range(c.shape[1] - 2, -1, -1):
        value = value * sigma + c[:, i : i + 1]
    return value


def _candidates(c: FloatArray) -> FloatArray:
    """``(K, n)`` per row, the real parts (clipped to [0, 1]) of the roots of the derivative of ``c``
    whose imaginary part is below ``ROOT_IMAG`` (blurred real roots included); 0.5 pads the rest.

    Leading coefficients below ``TRIM`` of the row's largest are dropped; rows of one degree share
    one batched eigenvalue computation of their companion matrices (what :func:`numpy.roots` does).
    """
    derivative = _derivative(c)
    width = derivative.shape[1] - 1
    out = np.full((c.shape[0], max(width, 0)), 0.5)
    scale = np.abs(derivative).max(axis=1, keepdims=True)
    significant = np.abs(derivative) > TRIM * scale
    degree = np.where(significant.any(axis=1), derivative.shape[1] - 1 - np.argmax(significant[:, ::-1], axis=1), 0)
    for n in range(1, width + 1):
        rows = np.flatnonzero(degree == n)
        if not rows.size:
            continue
        monic = derivative[rows, :n] / derivative[rows, n : n + 1]  # ascending, leading 1 dropped
        companion = np.zeros((rows.size, n, n))
        companion[:, 0, :] = -monic[:, ::-1]
        companion[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        roots = np.linalg.eigvals(companion)
        real = np.where(np.abs(roots.imag) <= ROOT_IMAG, np.clip(roots.real, 0.0, 1.0), 0.5)
        out[rows, :n] = real
    return out


def _peaks(c: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Per piece, the largest value of the polynomial ``c`` on [0, 1] and where (σ)."""
    roots = _candidates(c)
    grid = np.tile(np.linspace(0.0, 1.0, SAMPLES + 1), (c.shape[0], 1))
    sigma = np.concatenate([grid, roots], axis=1)
    values = _evaluate(c, sigma)
    best = np.argmax(values, axis=1)
    rows = np.arange(c.shape[0])
    return np.maximum(values[rows, best], 0.0), sigma[rows, best]


def _first_jump(motion: Trajectory | TimedPath) -> float | None:
    """The first instant the tip velocity jumps (order 1 only; module docstring)."""
    path = motion.path if isinstance(motion, TimedPath) else motion
    if path.order != 1:
        return None
    starts = motion.knots[:-1]
    ends = motion.knots[1:]
    k = np.arange(len(path.durations))
    before = np.vstack([np.zeros((1, 2)), np.stack([a.in_segment(k, path.knots[1:], 1) for a in (path.x, path.y)], axis=-1)])
    after = np.vstack([np.stack([a.in_segment(k, path.knots[:-1], 1) for a in (path.x, path.y)], axis=-1), np.zeros((1, 2))])
    times = np.concatenate([starts[:1], ends])
    for i in range(times.size):
        scale = max(float(np.abs(before[i]).max()), float(np.abs(after[i]).max()))
        if scale > 0 and float(np.abs(after[i] - before[i]).max()) > 1e-9 * scale:
            return float(times[i])
    return None


def tip_profile(motion: Trajectory | TimedPath, limits: TipLimits, pieces: NDArray[np.intp] | None = None) -> TipProfile:
    """Peaks of the tip's speed and acceleration over ``motion`` (module docstring).

    Args:
        motion: a trajectory (metres over seconds) or a path under a time law (executed time).
        limits: the tip limits to compare against.
        pieces: only these pieces (segments, or law intervals); None for all.
    """
    found = _Pieces(motion, None if pieces is None else np.asarray(sorted(set(pieces.tolist())), dtype=np.intp))
    per_piece = np.zeros((found.count, 2))
    peaks, times = np.zeros(2), np.zeros(2)
    for q, square in enumerate(found.squares):
        value, sigma = _peaks(square)
        magnitude = np.sqrt(value)
        per_piece[found.chosen, q] = magnitude
        if magnitude.size:
            row = int(np.argmax(magnitude))
            peaks[q] = magnitude[row]
            times[q] = float(found.time(np.array([row]), sigma[row : row + 1])[0])
    jump = _first_jump(motion)
    if jump is not None:
        peaks[1], times[1] = math.inf, jump
    return TipProfile(peaks, times, limits, per_piece, jump)
