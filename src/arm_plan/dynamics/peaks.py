"""Peaks of joint speed, acceleration and torque over the whole continuous trajectory, and limits.

Within one polynomial segment the tip's position and derivatives are polynomials, so |q̇_j|, |q̈_j|
and |τ_j| (see :mod:`arm_plan.dynamics.model`) are smooth functions of time except where they
cross zero (a kink, never a maximum of the absolute value) and at the stretched/folded singularity.
Accelerations and torques may jump at knots, so every segment is handled on its own closed
interval, its ends evaluated with its own polynomial.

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

**Singularity.** Where :math:`|\\sin(a_2 - a_1)| \\le` ``SINGULAR_SIN`` (arm stretched or folded, or a
point out of reach) the joint rates are unbounded: such values count as infinite peaks and the
profile records the time (``singular_time``) instead of dividing by zero.

**Limits** (design.md 6.1): the URDF's ``<limit velocity effort>`` (0 or absent = none), overridden
per quantity by the scenario's ``[limits]`` table; acceleration limits come only from the scenario.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.model import PlanarModel, joint_motion, torques
from arm_plan.robot.arm import Arm
from arm_plan.scenario import DEFAULT_GRAVITY, Limits
from arm_plan.trajectory.polynomial import Trajectory

__all__ = [
    "QUANTITIES",
    "SAMPLES_PER_SEGMENT",
    "SINGULAR_SIN",
    "UNITS",
    "JointLimits",
    "JointProfile",
    "evaluate",
    "joint_profile",
    "resolve_limits",
]

FloatArray = NDArray[np.float64]
QUANTITIES: tuple[str, str, str] = ("velocity", "acceleration", "effort")
UNITS: dict[str, str] = {"velocity": "rad/s", "acceleration": "rad/s^2", "effort": "N m"}
#: |sin| of the relative elbow angle at or below which the arm counts as singular. The IK refuses
#: points within 1e-9 m of the workspace boundary, where |sin| is still about 1e-5 for 9 m links.
SINGULAR_SIN = 1e-6
#: A peak this little (relative) above its limit still counts as within it: the peaks themselves are
#: accurate to about 1e-12, so a retimed plan that meets its limit exactly is not called beyond it.
LIMIT_TOLERANCE = 1e-9
#: Golden-section brackets stop at this fraction of their segment's duration.
REFINE_TOLERANCE = 1e-6
#: Most refinement steps per bracket (parabolic steps converge in far fewer).
MAX_REFINE_STEPS = 80
#: Samples per polynomial segment before refinement.
SAMPLES_PER_SEGMENT = 512
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, NaN where there is none.

    Attributes:
        velocity: ``(2,)`` rad/s.
        acceleration: ``(2,)`` rad/s^2.
        effort: ``(2,)`` N m.
    """

    velocity: FloatArray
    acceleration: FloatArray
    effort: FloatArray

    def matrix(self) -> FloatArray:
        """``(3, 2)``: rows velocity, acceleration, effort (QUANTITIES order)."""
        return np.stack([self.velocity, self.acceleration, self.effort])

    @property
    def any(self) -> bool:
        """True when at least one limit is given."""
        return bool(np.any(np.isfinite(self.matrix())))


def _urdf_limit(arm: Arm, attribute: str, model_attribute: str) -> FloatArray:
    values = getattr(arm, attribute, None)
    if values is None:
        values = getattr(arm.model, model_attribute)
    out = np.array(values, dtype=float).reshape(-1)[:2].copy()
    out[~(np.isfinite(out) & (out > 0))] = np.nan
    return out


def resolve_limits(arm: Arm, limits: Limits | None = None) -> JointLimits:
    """The URDF's velocity and effort limits, completed or overridden by the scenario's ``[limits]``."""
    velocity = _urdf_limit(arm, "velocity_limit", "velocityLimit")
    effort = _urdf_limit(arm, "effort_limit", "effortLimit")
    acceleration = np.full(2, np.nan)
    if limits is not None:
        if limits.velocity is not None:
            velocity = np.array(limits.velocity, dtype=float)
        if limits.acceleration is not None:
            acceleration = np.array(limits.acceleration, dtype=float)
        if limits.effort is not None:
            effort = np.array(limits.effort, dtype=float)
    return JointLimits(velocity, acceleration, effort)


@dataclass(frozen=True)
class JointProfile:
    """Peaks of |q̇|, |q̈| and |τ| per joint over a whole trajectory, against the limits.

    Attributes:
        names: the two joint names.
        peaks: ``(3, 2)`` largest absolute value per quantity (QUANTITIES order) and joint: rad/s,
            rad/s^2, N m; ``inf`` when the trajectory meets the singularity.
        peak_times: ``(3, 2)`` when each peak occurs, seconds.
        segment_peaks: ``(k_max, 3, 2)`` the same per polynomial segment.
        limits: the limits in force.
        gravity: world gravity used for the torques, m/s^2.
        min_sin_elbow: smallest |sin(a2 - a1)| seen, and ``min_sin_time`` when (seconds).
        singular_time: a time at which the arm is singular (joint rates unbounded), or None.
        time_scale: the plan's total duration over the scenario's (1 unless retimed).
        has_inertia: False when the URDF gives no mass or inertia (every torque is then 0).
    """

    names: tuple[str, str]
    peaks: FloatArray
    peak_times: FloatArray
    segment_peaks: FloatArray
    limits: JointLimits
    gravity: tuple[float, float, float]
    min_sin_elbow: float
    min_sin_time: float
    singular_time: float | None
    time_scale: float = 1.0
    has_inertia: bool = True

    @property
    def ratios(self) -> FloatArray:
        """``(3, 2)`` peak over limit; NaN where there is no limit."""
        with np.errstate(invalid="ignore"):
            return self.peaks / self.limits.matrix()

    @property
    def worst(self) -> tuple[str, int, float, float] | None:
        """``(quantity, joint index, ratio, time)`` of the largest peak over its limit; None without limits."""
        ratios = self.ratios
        if not np.any(np.isfinite(self.limits.matrix())):
            return None
        filled = np.where(np.isnan(ratios), -np.inf, ratios)
        c, j = np.unravel_index(int(np.argmax(filled)), filled.shape)
        return QUANTITIES[int(c)], int(j), float(ratios[c, j]), float(self.peak_times[c, j])

    @property
    def worst_ratio(self) -> float:
        """The largest peak over its limit (NaN without limits)."""
        worst = self.worst
        return math.nan if worst is None else worst[2]

    @property
    def within_limits(self) -> bool:
        """True when no peak exceeds its limit (by more than ``LIMIT_TOLERANCE``) and the arm never meets the singularity."""
        ratios = self.ratios
        return self.singular_time is None and bool(np.all(np.isnan(ratios) | (ratios <= 1.0 + LIMIT_TOLERANCE)))


class _TipPolynomials:
    """Ascending local-time coefficients of the tip's position, velocity and acceleration per segment."""

    def __init__(self, trajectory: Trajectory):
        order = trajectory.order
        stacked = np.zeros((len(trajectory.durations), 3, 2, order + 1))  # (segment, derivative, axis, power)
        for axis, poly in enumerate((trajectory.x, trajectory.y)):
            c = poly.coefficients
            for d in range(3):
                powers = np.arange(d, order + 1)
                falling = np.ones(powers.size)
                for j in range(d):
                    falling *= powers - j
                stacked[:, d, axis, : powers.size] = c[:, d:] * falling
        self.coefficients = stacked
        self.knots = trajectory.knots

    def __call__(self, segment: NDArray[np.intp], times: FloatArray) -> FloatArray:
        """``(3, n, 2)`` position, velocity, acceleration at ``times`` (s), each in its ``segment``."""
        local = (times - self.knots[segment])[:, np.newaxis, np.newaxis]
        c = self.coefficients[segment]  # (n, 3, 2, P+1)
        value = c[..., -1].copy()
        for i in range(c.shape[-1] - 2, -1, -1):
            value = value * local + c[..., i]
        return np.moveaxis(value, 1, 0)


def evaluate(
    planar: PlanarModel,
    elbow: int,
    trajectory: Trajectory | _TipPolynomials,
    gravity: Sequence[float],
    segment: NDArray[np.intp],
    times: FloatArray,
    static: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """``(n, 3, 2)`` absolute joint speeds, accelerations and torques at ``times`` (s), each in ``segment``;
    and ``(n,)`` |sin(a2 - a1)|. Singular points give ``inf``. ``static``: the arm held still at each
    point (q̇ = q̈ = 0), so the torques are gravity's alone."""
    tip = trajectory if isinstance(trajectory, _TipPolynomials) else _TipPolynomials(trajectory)
    position, velocity, acceleration = tip(np.asarray(segment), np.asarray(times, dtype=float))
    if static:
        velocity = acceleration = np.zeros_like(position)
    motion = joint_motion(planar, elbow, position, velocity, acceleration)
    s = np.abs(motion.sin_elbow)
    singular = (s <= SINGULAR_SIN) & (not static)
    qdot = np.where(singular[:, np.newaxis], 0.0, motion.qdot)
    qddot = np.where(singular[:, np.newaxis], 0.0, motion.qddot)
    tau = torques(planar, motion.q, qdot, qddot, gravity)
    values = np.abs(np.stack([qdot, qddot, tau], axis=1))
    values[singular] = np.inf
    return values, s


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


def joint_profile(
    arm: Arm,
    trajectory: Trajectory,
    elbow: int,
    gravity: Sequence[float] = DEFAULT_GRAVITY,
    limits: JointLimits | None = None,
    *,
    segments: Sequence[int] | None = None,
    samples: int = SAMPLES_PER_SEGMENT,
    time_scale: float = 1.0,
    planar: PlanarModel | None = None,
    static: bool = False,
) -> JointProfile:
    """Peaks of |q̇|, |q̈| and |τ| per joint over the whole continuous trajectory (module docstring).

    Args:
        arm: the arm (its URDF inertias and limits).
        trajectory: the tip trajectory, metres and seconds.
        elbow: the elbow sign held throughout.
        gravity: world gravity in m/s^2.
        limits: limits to compare against; None reads the URDF's.
        segments: only these segments (the others' ``segment_peaks`` are 0); None for all.
        samples: samples per segment before refinement.
        time_scale: recorded in the profile (plan duration over scenario duration).
        planar: the arm's constants if already read (saves reading the model again).
        static: the torques of the arm held still at every point of the path (gravity alone).
    """
    planar = planar or PlanarModel.from_arm(arm)
    limits = limits or resolve_limits(arm)
    gravity = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
    knots = trajectory.knots
    chosen = np.arange(len(trajectory.durations)) if segments is None else np.asarray(sorted(set(segments)), dtype=np.intp)
    fraction = np.linspace(0.0, 1.0, samples + 1)
    times = knots[chosen, np.newaxis] + fraction * trajectory.durations[chosen, np.newaxis]  # (K, N+1)
    segment = np.broadcast_to(chosen[:, np.newaxis], times.shape)
    tip = _TipPolynomials(trajectory)
    values, s = evaluate(planar, elbow, tip, gravity, segment.reshape(-1), times.reshape(-1), static)
    values = values.reshape((*times.shape, 6))  # (K, N+1, channel = quantity * 2 + joint)
    s = s.reshape(times.shape)
    seen_s = [(float(s.min()), float(times.reshape(-1)[int(np.argmin(s))]))]

    best = values.max(axis=1)  # (K, 6)
    best_time = np.take_along_axis(times, values.argmax(axis=1), axis=1)  # (K, 6)
    left = np.concatenate([np.full(values[:, :1].shape, -np.inf), values[:, :-1]], axis=1)
    right = np.concatenate([values[:, 1:], np.full(values[:, :1].shape, -np.inf)], axis=1)
    candidate = (values >= left) & (values >= right) & np.isfinite(values) & (values >= 0.5 * best[:, np.newaxis, :]) & (values > 0)
    rows, cols, channels = np.nonzero(candidate)
    if rows.size:
        seg = chosen[rows]
        n_last = samples
        inner = (cols > 0) & (cols < n_last)
        a = times[rows, np.maximum(cols - 1, 0)]
        c = times[rows, np.minimum(cols + 1, n_last)]
        b = times[rows, cols]
        fa = values[rows, np.maximum(cols - 1, 0), channels]
        fb = values[rows, cols, channels]
        fc = values[rows, np.minimum(cols + 1, n_last), channels]

        def value(t: FloatArray, index: NDArray[np.intp]) -> FloatArray:
            v, sv = evaluate(planar, elbow, tip, gravity, seg[index], t, static)
            seen_s.append((float(sv.min()), float(t[int(np.argmin(sv))])))
            return v.reshape(t.size, 6)[np.arange(t.size), channels[index]]

        # a sample at a segment's end brackets [end, neighbour]: its midpoint makes the triple, if
        # it is higher than the end (else the end itself is the local maximum)
        ends = np.flatnonzero(~inner)
        keep = inner.copy()
        if ends.size:
            lo_end, hi_end = (
                np.minimum(b[ends], np.where(cols[ends] == 0, c[ends], a[ends])),
                np.maximum(b[ends], np.where(cols[ends] == 0, c[ends], a[ends])),
            )
            f_lo = np.where(cols[ends] == 0, fb[ends], fa[ends])
            f_hi = np.where(cols[ends] == 0, fc[ends], fb[ends])
            mid = (lo_end + hi_end) / 2
            f_mid = value(mid, ends)
            rise = f_mid > np.maximum(f_lo, f_hi)
            a[ends], b[ends], c[ends] = lo_end, mid, hi_end
            fa[ends], fb[ends], fc[ends] = f_lo, f_mid, f_hi
            keep[ends] = rise
        index = np.flatnonzero(keep)
        if index.size:
            refined, at = _parabolic_maxima(
                lambda t: value(t, index),
                a[index],
                b[index],
                c[index],
                fa[index],
                fb[index],
                fc[index],
                REFINE_TOLERANCE * trajectory.durations[seg[index]],
            )
            for i, r, t_at in zip(index, refined, at, strict=True):
                k, ch = rows[i], channels[i]
                if r > best[k, ch]:
                    best[k, ch], best_time[k, ch] = r, t_at

    segment_peaks = np.zeros((len(trajectory.durations), 3, 2))
    segment_times = np.zeros_like(segment_peaks)
    segment_peaks[chosen] = best.reshape(-1, 3, 2)
    segment_times[chosen] = best_time.reshape(-1, 3, 2)
    top = segment_peaks.argmax(axis=0)
    peaks = np.take_along_axis(segment_peaks, top[np.newaxis], axis=0)[0]
    peak_times = np.take_along_axis(segment_times, top[np.newaxis], axis=0)[0]
    min_s, min_s_time = min(seen_s)
    singular_time = min_s_time if min_s <= SINGULAR_SIN else None
    names = (str(arm.model.names[1]), str(arm.model.names[2]))
    return JointProfile(
        names, peaks, peak_times, segment_peaks, limits, gravity, min_s, min_s_time, singular_time, time_scale, planar.has_inertia
    )
