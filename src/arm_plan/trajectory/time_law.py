"""Time laws: a monotone map s(t) from executed time to a path's own parameter, and the motion it makes.

A planned :class:`~arm_plan.trajectory.polynomial.Trajectory` p is a path in its own parameter s
(seconds of the planned timing). A :class:`TimeLaw` says where on that path the tip is at each
executed time t, and :class:`TimedPath` is the executed motion :math:`p(s(t))`: the same set of
points, reached at other times.

**The law.** On a grid :math:`0 = s_0 < s_1 < \\dots < s_n = S` (seconds of path parameter) the
path speed :math:`\\dot s_i \\ge 0` is given; between two grid points :math:`\\dot s^2` is linear in
s, i.e. the path acceleration is constant (the structure of a TOPP-RA solution):

.. math::

    h_i = \\frac{2 (s_{i+1} - s_i)}{\\dot s_i + \\dot s_{i+1}}, \\qquad
    \\ddot s_i = \\frac{\\dot s_{i+1} - \\dot s_i}{h_i}, \\qquad
    s(t) = s_i + \\dot s_i \\tau + \\tfrac12 \\ddot s_i \\tau^2 \\ (0 \\le \\tau = t - t_i \\le h_i),

with :math:`t_0 = 0`, :math:`t_{i+1} = t_i + h_i`. The grid and the speeds (``s``, ``sdot``) are
the law; times and accelerations follow from them by the formulas above, so storing ``s`` and
``sdot`` at full precision stores the law losslessly (the plan file does, design.md 9).

**The motion.** By the chain rule, with :math:`p', p''` the path's derivatives in s:

.. math::  \\dot x = p'(s)\\,\\dot s, \\qquad \\ddot x = p''(s)\\,\\dot s^2 + p'(s)\\,\\ddot s.

The velocity is continuous; the acceleration jumps where :math:`\\ddot s` does (grid points) and
where the path's own acceleration does (its knots, which are grid points). Every grid interval
lies inside one polynomial segment of the path, which it is evaluated with (one-sided values at
knots).

Units: t, s and durations in seconds; :math:`\\dot s` dimensionless; :math:`\\ddot s` in 1/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from arm_plan.errors import TrajectoryError
from arm_plan.trajectory.polynomial import MAX_SAMPLES, Trajectory
from arm_plan.types import FloatArray

__all__ = ["LawPoint", "TimeLaw", "TimedPath", "sample_times"]


def sample_times(duration: float, dt: float) -> FloatArray:
    """Times from 0 to ``duration`` every ``dt`` seconds, the end included exactly (as
    :meth:`Trajectory.sample_times`).

    Raises:
        TrajectoryError: ``dt`` is not finite and positive, or it would make more than
            :data:`~arm_plan.trajectory.polynomial.MAX_SAMPLES` samples.
    """
    step = float(dt)
    if not (math.isfinite(step) and step > 0):
        raise TrajectoryError(f"dt must be finite and > 0, got {step!r}")
    ratio = duration / step
    samples = math.ceil(ratio - 1e-9) + 1 if math.isfinite(ratio) else math.inf
    if samples > MAX_SAMPLES:
        smallest = duration / (MAX_SAMPLES - 1) * (1 + 1e-6)
        raise TrajectoryError(
            f"dt = {step!r} s over {duration:g} s would make {samples} samples, more than the limit "
            f"MAX_SAMPLES = {MAX_SAMPLES}; use dt >= {smallest:.6g} s"
        )
    times: FloatArray = np.arange(int(samples), dtype=np.float64) * step
    times[-1] = duration
    return times


@dataclass(frozen=True)
class LawPoint:
    """The law at some times: path parameter ``s`` (s), path speed ``sdot`` (1), path acceleration
    ``sddot`` (1/s), each ``(n,)``, and the grid ``interval`` (n,) each time was evaluated in."""

    s: FloatArray
    sdot: FloatArray
    sddot: FloatArray
    interval: NDArray[np.intp]


@dataclass(frozen=True)
class TimeLaw:
    """A monotone time law with piecewise-constant path acceleration (module docstring).

    Build one with :meth:`from_grid`. Attributes ``s`` and ``sdot`` (``(n + 1,)``) are the law;
    ``times`` (``(n + 1,)``, seconds) and ``sddot`` (``(n,)``, 1/s) are derived from them.
    """

    s: FloatArray
    sdot: FloatArray
    times: FloatArray
    sddot: FloatArray

    @classmethod
    def from_grid(cls, s: ArrayLike, sdot: ArrayLike) -> TimeLaw:
        """The law through path parameters ``s`` (strictly increasing, from 0) with speeds ``sdot``.

        Raises:
            TrajectoryError: fewer than 2 points, shapes differ, a value is not finite, ``s`` does
                not start at 0 or does not increase, a speed is negative, or two consecutive speeds
                are both 0 (the law would stop for ever).
        """
        grid = np.array(s, dtype=float).reshape(-1)
        speed = np.array(sdot, dtype=float).reshape(-1)
        if grid.size < 2 or grid.size != speed.size:
            raise TrajectoryError(f"a time law needs as many speeds as grid points (2 or more), got {grid.size} and {speed.size}")
        if not (np.all(np.isfinite(grid)) and np.all(np.isfinite(speed))):
            raise TrajectoryError("a time law's grid and speeds must be finite")
        if grid[0] != 0.0 or np.any(np.diff(grid) <= 0):
            raise TrajectoryError("a time law's grid must start at 0 and increase strictly")
        if np.any(speed < 0):
            raise TrajectoryError(f"a time law's speeds must be >= 0, got {float(speed.min())!r} at point {int(np.argmin(speed))}")
        pair = speed[:-1] + speed[1:]
        if np.any(pair <= 0):
            raise TrajectoryError(f"a time law cannot stop: speeds are 0 at both ends of interval {int(np.argmin(pair))}")
        step = np.diff(grid)
        spans = 2.0 * step / pair
        times = np.concatenate([[0.0], np.cumsum(spans)])
        sddot = (speed[1:] - speed[:-1]) / spans
        for array in (grid, speed, times, sddot):
            array.setflags(write=False)
        return cls(grid, speed, times, sddot)

    @property
    def duration(self) -> float:
        """Executed duration, seconds."""
        return float(self.times[-1])

    def interval_of(self, t: ArrayLike) -> NDArray[np.intp]:
        """Index of the grid interval holding each executed time (the last holds its end)."""
        times = np.asarray(t, dtype=float)
        return np.clip(np.searchsorted(self.times, times, side="right") - 1, 0, self.times.size - 2)

    def at(self, t: ArrayLike, interval: ArrayLike | None = None) -> LawPoint:
        """s, ṡ, s̈ at executed times ``t`` (s), each in ``interval`` (default: the one holding it).

        At a grid point's time the grid point's own s and ṡ are returned (exact, no round-off).
        """
        times = np.asarray(t, dtype=float).reshape(-1)
        i = self.interval_of(times) if interval is None else np.asarray(interval, dtype=np.intp).reshape(-1)
        tau = times - self.times[i]
        u = self.sddot[i]
        s = np.clip(self.s[i] + tau * (self.sdot[i] + 0.5 * u * tau), self.s[i], self.s[i + 1])
        sdot = np.maximum(self.sdot[i] + u * tau, 0.0)
        end = times >= self.times[i + 1]  # an interval's end: its grid point's own values, exactly
        s, sdot = np.where(end, self.s[i + 1], s), np.where(end, self.sdot[i + 1], sdot)
        return LawPoint(s, sdot, u.copy(), i)

    def time_of(self, s: ArrayLike) -> FloatArray:
        """Executed times (s) at which the law reaches path parameters ``s`` (its inverse)."""
        target = np.asarray(s, dtype=float)
        i = np.clip(np.searchsorted(self.s, target, side="right") - 1, 0, self.s.size - 2)
        ds = np.clip(target - self.s[i], 0.0, None)
        x = np.maximum(self.sdot[i] ** 2 + 2.0 * self.sddot[i] * ds, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            tau = np.where(ds > 0, 2.0 * ds / (self.sdot[i] + np.sqrt(x)), 0.0)
        out: FloatArray = np.minimum(self.times[i] + tau, self.times[i + 1])
        return out

    def scaled(self, factor: float) -> TimeLaw:
        """The same law ``factor`` times slower (every speed divided by it): times scale by it."""
        return TimeLaw.from_grid(self.s, self.sdot / factor)


@dataclass(frozen=True)
class TimedPath:
    """The executed motion p(s(t)) of a path ``path`` under a time law ``law`` (module docstring).

    It answers like a :class:`Trajectory` in executed time: ``duration``, ``knots`` (executed times
    of the path's knots), ``sample_times``, ``position``, ``velocity``, ``acceleration``.
    ``segment[i]`` is the path segment grid interval i lies in.
    """

    path: Trajectory
    law: TimeLaw
    segment: NDArray[np.intp]

    @classmethod
    def of(cls, path: Trajectory, law: TimeLaw) -> TimedPath:
        """Bind ``law`` to ``path``.

        Raises:
            TrajectoryError: the law does not end at the path's last knot, or a path knot is not a
                grid point of the law.
        """
        # the path's last knot, not ``path.duration``: the knots are a running sum of the
        # durations, the duration numpy's pairwise sum, which differ by an ulp from 9 segments on
        # (ten 0.1 s segments: 0.9999999999999999 and 1.0), and the law's grid ends at the knot
        end = float(path.knots[-1])
        if law.s[-1] != end:
            raise TrajectoryError(f"the time law ends at s = {float(law.s[-1])!r} s but the path's last knot is at {end!r} s")
        missing = np.setdiff1d(path.knots, law.s)
        if missing.size:
            raise TrajectoryError(f"the path's knot at s = {float(missing[0])!r} s is not a grid point of the time law")
        middle = (law.s[:-1] + law.s[1:]) / 2
        segment = path.x.segment_index(middle)
        segment.setflags(write=False)
        return cls(path, law, segment)

    @property
    def duration(self) -> float:
        """Executed duration, seconds."""
        return self.law.duration

    @property
    def knots(self) -> FloatArray:
        """Executed times of the path's knots, seconds."""
        index = np.searchsorted(self.law.s, self.path.knots)
        out: FloatArray = self.law.times[index]
        return out

    def sample_times(self, dt: float) -> FloatArray:
        """Executed times from 0 to the end every ``dt`` seconds, the end included exactly."""
        return sample_times(self.duration, dt)

    def tip(self, interval: ArrayLike, t: ArrayLike) -> FloatArray:
        """``(3, n, 2)`` executed position (m), velocity (m/s), acceleration (m/s^2) at times ``t``
        (s), each evaluated in its grid ``interval`` (one-sided at grid points)."""
        point = self.law.at(t, interval)
        k = self.segment[point.interval]
        axes = (self.path.x, self.path.y)
        p = [np.stack([a.in_segment(k, point.s, d) for a in axes], axis=-1) for d in range(3)]
        velocity = p[1] * point.sdot[:, np.newaxis]
        acceleration = p[2] * (point.sdot**2)[:, np.newaxis] + p[1] * point.sddot[:, np.newaxis]
        return np.stack([p[0], velocity, acceleration])

    def _at(self, t: ArrayLike, derivative: int) -> FloatArray:
        times = np.asarray(t, dtype=float)
        out: FloatArray = self.tip(self.law.interval_of(times.reshape(-1)), times.reshape(-1))[derivative]
        return out.reshape((*times.shape, 2))

    def position(self, t: ArrayLike) -> FloatArray:
        """Tip positions in metres at executed times ``t``, shape ``(..., 2)``."""
        return self._at(t, 0)

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Tip velocities in m/s at executed times ``t`` (the interval starting at a grid point)."""
        return self._at(t, 1)

    def acceleration(self, t: ArrayLike) -> FloatArray:
        """Tip accelerations in m/s^2 at executed times ``t`` (the interval starting at a grid point)."""
        return self._at(t, 2)

    def path_parameter(self, t: ArrayLike) -> FloatArray:
        """The path parameter s (seconds of the planned timing) at executed times ``t``."""
        out: FloatArray = self.law.at(t).s.reshape(np.shape(t))
        return out
