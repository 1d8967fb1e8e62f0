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

**Under a time law** (:class:`~arm_plan.trajectory.time_law.TimedPath`, a retimed plan) the
pieces are the law's grid intervals: inside one the path acceleration is constant and the path is
one polynomial, so everything is smooth there; each interval is searched the same way with
``SAMPLES_PER_INTERVAL`` samples (it is a short piece of one segment), its ends one-sided. Its
peaks count towards the path segment it lies in.

**Order 1.** The tip's velocity is constant on each segment, so it jumps at every knot where it
changes, and at both ends (the arm is at rest before and after). A jump needs an unbounded
acceleration, and the torque impulse M(q)Δq̇ is unbounded torque: such peaks are ``inf`` at the
first jump (:class:`VelocityJump` in ``jumps``), so a limit on them is never met.

**Singularity.** Where :math:`|\\sin(a_2 - a_1)| \\le` ``SINGULAR_SIN`` (arm stretched or folded, or a
point out of reach) the joint rates are unbounded: such values count as infinite peaks and the
profile records the time (``singular_time``) instead of dividing by zero.

**Arms of N >= 3 joints** (:mod:`arm_plan.dynamics.chain`): the motion is an
:class:`~arm_plan.robot.motion.ArmMotion` (tip and free directions); the pieces are the tip's
segments (or law intervals) cut at the free directions' knots, each searched the same way, and
the torques are Pinocchio's RNEA. The velocity jumps are looked for at every boundary between
pieces (and at both ends when the tip or the free directions are of order 1).

**What is guaranteed.** Every reported peak is a value of the continuous motion (evaluated, or
``inf`` at a singularity or a velocity jump), at least as large as every sample taken, and equal
to the true maximum when that lies at a piece's end; an interior maximum is found to its bracket's
width (1e-6 of the piece), so to about 1e-12 relative, provided it is not hidden by a higher
maximum within one sample step (see Search). It is not a certified upper bound.

**Limits** (design.md 6.1): the URDF's ``<limit velocity effort>`` (0 or absent = none), overridden
per quantity by the scenario's ``[limits]`` table (one number per joint); acceleration limits
come only from the scenario.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.chain import ChainMotion, chain_pieces
from arm_plan.dynamics.model import SINGULAR_SIN, PlanarModel, joint_motion, torques
from arm_plan.errors import RobotError, ScenarioError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion
from arm_plan.scenario import DEFAULT_GRAVITY, Limits
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = [
    "QUANTITIES",
    "SAMPLES_PER_INTERVAL",
    "SAMPLES_PER_SEGMENT",
    "SINGULAR_SIN",
    "UNITS",
    "JointLimits",
    "JointProfile",
    "VelocityJump",
    "evaluate",
    "joint_profile",
    "resolve_limits",
]

QUANTITIES: tuple[str, str, str] = ("velocity", "acceleration", "effort")
UNITS: dict[str, str] = {"velocity": "rad/s", "acceleration": "rad/s^2", "effort": "N m"}
#: A peak this little (relative) above its limit still counts as within it: the peaks themselves are
#: accurate to about 1e-12, so a retimed plan that meets its limit exactly is not called beyond it.
LIMIT_TOLERANCE = 1e-9
#: Golden-section brackets stop at this fraction of their segment's duration.
REFINE_TOLERANCE = 1e-6
#: Most refinement steps per bracket (parabolic steps converge in far fewer).
MAX_REFINE_STEPS = 80
#: Samples per polynomial segment before refinement.
SAMPLES_PER_SEGMENT = 512
#: Samples per interval of a time law (short pieces of one polynomial segment) before refinement.
SAMPLES_PER_INTERVAL = 16
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, NaN where there is none.

    Attributes:
        velocity: ``(N,)`` rad/s.
        acceleration: ``(N,)`` rad/s^2.
        effort: ``(N,)`` N m.
    """

    velocity: FloatArray
    acceleration: FloatArray
    effort: FloatArray

    def matrix(self) -> FloatArray:
        """``(3, N)``: rows velocity, acceleration, effort (QUANTITIES order)."""
        return np.stack([self.velocity, self.acceleration, self.effort])

    @property
    def any(self) -> bool:
        """True when at least one limit is given."""
        return bool(np.any(np.isfinite(self.matrix())))


def _urdf_limit(arm: Arm, attribute: str, model_attribute: str) -> FloatArray:
    values = getattr(arm, attribute, None)
    if values is None:
        values = getattr(arm.model, model_attribute)
    out = np.array(values, dtype=float).reshape(-1)[: arm.dof].copy()
    out[~(np.isfinite(out) & (out > 0))] = np.nan
    return out


def resolve_limits(arm: Arm, limits: Limits | None = None) -> JointLimits:
    """The URDF's velocity and effort limits, completed or overridden by the scenario's ``[limits]``.

    Raises:
        ScenarioError: a ``[limits]`` array does not give one number per joint of ``arm`` (exit 2).
    """
    given = {"velocity": _urdf_limit(arm, "velocity_limit", "velocityLimit"), "acceleration": np.full(arm.dof, np.nan)}
    given["effort"] = _urdf_limit(arm, "effort_limit", "effortLimit")
    for key in QUANTITIES:
        value = None if limits is None else getattr(limits, key)
        if value is None:
            continue
        if len(value) != arm.dof:
            raise ScenarioError(f"limits.{key} gives {len(value)} numbers but the arm has {arm.dof} joints: give one per joint")
        given[key] = np.array(value, dtype=float)
    return JointLimits(given["velocity"], given["acceleration"], given["effort"])


class VelocityJump(NamedTuple):
    """A jump of the joint velocities (order 1 only): at ``time`` (s) they go from ``before`` to
    ``after`` (rad/s; zeros outside the motion, where the arm is at rest). ``loaded[j]``: the jump's
    torque impulse M(q)Δq̇ is not 0 in joint j, so its torque is unbounded there (with inertia)."""

    time: float
    before: tuple[float, ...]
    after: tuple[float, ...]
    loaded: tuple[bool, ...]


@dataclass(frozen=True)
class JointProfile:
    """Peaks of |q̇|, |q̈| and |τ| per joint over a whole trajectory, against the limits.

    Attributes:
        names: the joint names in chain order (N of them).
        peaks: ``(3, N)`` largest absolute value per quantity (QUANTITIES order) and joint: rad/s,
            rad/s^2, N m; ``inf`` when the trajectory meets the singularity.
        peak_times: ``(3, N)`` when each peak occurs, seconds.
        segment_peaks: ``(k_max, 3, N)`` the same per polynomial segment.
        limits: the limits in force.
        gravity: world gravity used for the torques, m/s^2.
        min_sin_elbow: smallest |sin(a2 - a1)| seen (links 1 and 2), and ``min_sin_time`` when (seconds).
        singular_time: a time at which the arm is singular (joint rates unbounded), or None.
        time_scale: the plan's total duration over the scenario's (1 unless retimed).
        has_inertia: False when the URDF gives no mass or inertia (every torque is then 0).
        jumps: where the joint velocities jump (order 1): the acceleration there is unbounded,
            and so is the torque of every joint the jump loads (with inertia); empty otherwise.
        piece_peaks: ``(K, 3, N)`` the peaks per piece searched: the polynomial segments, or a
            time law's intervals, cut at the free directions' knots for N >= 3 (0 for pieces
            not searched); None when not recorded.
    """

    names: tuple[str, ...]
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
    jumps: tuple[VelocityJump, ...] = ()
    piece_peaks: FloatArray | None = None

    @property
    def ratios(self) -> FloatArray:
        """``(3, N)`` peak over limit; NaN where there is no limit."""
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
        """True when no peak exceeds its limit (by more than ``LIMIT_TOLERANCE``) and the arm never
        meets the singularity. A peak that is not a number where a limit applies is not within it."""
        ratios = self.ratios
        unlimited = np.isnan(self.limits.matrix())
        return self.singular_time is None and bool(np.all(unlimited | (ratios <= 1.0 + LIMIT_TOLERANCE)))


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
    trajectory: Trajectory | Callable[[NDArray[np.intp], FloatArray], FloatArray],
    gravity: Sequence[float],
    segment: NDArray[np.intp],
    times: FloatArray,
    static: bool = False,
) -> tuple[FloatArray, FloatArray]:
    """``(n, 3, 2)`` absolute joint speeds, accelerations and torques at ``times`` (s), each in ``segment``;
    and ``(n,)`` |sin(a2 - a1)|. Singular points give ``inf``. ``static``: the arm held still at each
    point (q̇ = q̈ = 0), so the torques are gravity's alone."""
    tip = _TipPolynomials(trajectory) if isinstance(trajectory, Trajectory) else trajectory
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


class _Pieces(NamedTuple):
    """The smooth pieces a motion is searched on: polynomial segments, or a time law's intervals
    (cut at the free directions' knots for N >= 3 joints).

    ``starts``/``spans`` (``(K,)`` s) where each piece begins and how long it lasts; ``segment``
    the path segment of each piece (``(K,)``) and ``segments`` how many the path has.
    """

    starts: FloatArray
    spans: FloatArray
    segment: NDArray[np.intp]
    segments: int


class _Kernel(Protocol):
    """What the search evaluates, piece by piece (one-sided at a piece's ends)."""

    dof: int
    has_inertia: bool

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(n, 3, N)`` |q̇|, |q̈|, |τ| and ``(n,)`` |sin(a2 - a1)| at ``times``, each in ``piece``."""

    def velocities(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint speeds and angles ``(n, N)`` at ``times``, each in ``piece``."""

    def impulse(self, q: FloatArray, delta: FloatArray) -> FloatArray:
        """``(n, N)`` M(q) Δq̇ for jumps ``delta`` of the joint speeds."""


class _TwoJoint:
    """The two-joint closed forms (:mod:`arm_plan.dynamics.model`) as a search kernel."""

    dof = 2

    def __init__(
        self,
        planar: PlanarModel,
        elbow: int,
        tip: Callable[[NDArray[np.intp], FloatArray], FloatArray],
        gravity: Sequence[float],
        static: bool,
    ):
        self.planar, self.elbow, self.tip, self.gravity, self.static = planar, elbow, tip, gravity, static
        self.has_inertia = planar.has_inertia

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        return evaluate(self.planar, self.elbow, self.tip, self.gravity, piece, times, self.static)

    def velocities(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        position, velocity, acceleration = self.tip(piece, times)
        motion = joint_motion(self.planar, self.elbow, position, velocity, np.zeros_like(acceleration))
        return motion.qdot, motion.q

    def impulse(self, q: FloatArray, delta: FloatArray) -> FloatArray:
        return torques(self.planar, q, np.zeros_like(q), delta, (0.0, 0.0, 0.0))


def _two_joint_pieces(motion: Trajectory | TimedPath) -> tuple[_Pieces, Callable[[NDArray[np.intp], FloatArray], FloatArray]]:
    """The pieces of a two-joint motion and the tip's ``(3, n, 2)`` position, velocity, acceleration in them."""
    if isinstance(motion, TimedPath):
        times = motion.law.times
        return _Pieces(times[:-1], np.diff(times), motion.segment, len(motion.path.durations)), motion.tip
    count = len(motion.durations)
    return _Pieces(motion.knots[:-1], motion.durations, np.arange(count), count), _TipPolynomials(motion)


class _Search:
    """One peak search: what it evaluates, the pieces, and the smallest |sin(a2 - a1)| seen so far."""

    def __init__(self, kernel: _Kernel, pieces: _Pieces, gravity: tuple[float, float, float]):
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


def _refine(
    search: _Search, chosen: NDArray[np.intp], times: FloatArray, values: FloatArray, best: FloatArray, best_time: FloatArray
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


def _velocity_jumps(search: _Search, inner: bool, ends: bool) -> tuple[VelocityJump, ...]:
    """Where the joint velocities jump: at the boundaries between pieces (``inner``), and at both
    ends (``ends``), where the arm is at rest outside the motion.

    Two joints look only at order 1 (its tip velocity is piecewise constant), both kinds. A jump of
    Δq̇ needs an unbounded acceleration and, with inertia, the impulse M(q)Δq̇ of torque (unbounded
    torque) in every joint it loads.
    """
    if not (inner or ends):
        return ()
    pieces, kernel, dof = search.pieces, search.kernel, search.kernel.dof
    count = pieces.starts.size
    finish = pieces.starts + pieces.spans
    before = np.arange(count)
    v_start, _ = kernel.velocities(before, pieces.starts)
    v_end, q_end = kernel.velocities(before, finish)
    v_before = np.vstack([np.zeros((1, dof)), v_end])  # (K + 1, N) at boundaries 0 .. K
    v_after = np.vstack([v_start, np.zeros((1, dof))])
    q_at = np.vstack([kernel.velocities(before[:1], pieces.starts[:1])[1], q_end])
    times = np.concatenate([pieces.starts[:1], finish])
    jumps = []
    for k in range(count + 1):
        if not (ends if k in (0, count) else inner):
            continue
        delta = v_after[k] - v_before[k]
        scale = max(float(np.abs(v_before[k]).max()), float(np.abs(v_after[k]).max()), 1e-300)
        if float(np.abs(delta).max()) <= 1e-9 * scale:
            continue
        impulse = kernel.impulse(q_at[k : k + 1], delta[np.newaxis])[0]
        loaded = tuple(bool(abs(impulse[j]) > 1e-12 * float(np.abs(impulse).max() or 1.0)) for j in range(dof))
        jumps.append(VelocityJump(float(times[k]), tuple(map(float, v_before[k])), tuple(map(float, v_after[k])), loaded))
    return tuple(jumps)


def _apply_jumps(jumps: tuple[VelocityJump, ...], peaks: FloatArray, peak_times: FloatArray, has_inertia: bool) -> None:
    """Infinite acceleration (and effort, with inertia) peaks at the first jump of each joint, in place."""
    for j in range(peaks.shape[1]):
        moved = [jump for jump in jumps if jump.before[j] != jump.after[j]]
        loaded = [jump for jump in jumps if has_inertia and jump.loaded[j]]
        for c, found in ((1, moved), (2, loaded)):
            if found:
                peaks[c, j], peak_times[c, j] = math.inf, found[0].time


def _setup(
    arm: Arm,
    motion: Trajectory | TimedPath | ArmMotion,
    elbow: int | None,
    gravity: tuple[float, float, float],
    planar: PlanarModel | None,
    static: bool,
) -> tuple[_Search, bool, bool]:
    """The search of ``motion`` (two-joint closed forms, or the chain's), and whether to look
    for velocity jumps between pieces and at the ends."""
    if isinstance(motion, ArmMotion) and motion.arm.dof == 2:
        elbow = int(motion.elbow)
        motion = motion.tip
    if isinstance(motion, ArmMotion):
        found = chain_pieces(motion)
        kernel = ChainMotion(motion, found, gravity, static)
        pieces = _Pieces(found.starts, found.spans, found.segment, found.segments)
        return _Search(kernel, pieces, gravity), not static, not static and kernel.order() == 1
    if arm.dof != 2:
        raise RobotError(f"the joint profile of an arm of {arm.dof} joints needs its ArmMotion (the free directions of links 3..N)")
    if elbow is None:
        raise RobotError("the joint profile of a two-joint arm needs its elbow sign")
    pieces, tip = _two_joint_pieces(motion)
    order = motion.path.order if isinstance(motion, TimedPath) else motion.order
    jumps = order == 1 and not static
    return _Search(_TwoJoint(planar or PlanarModel.from_arm(arm), elbow, tip, gravity, static), pieces, gravity), jumps, jumps


def joint_profile(
    arm: Arm,
    trajectory: Trajectory | TimedPath | ArmMotion,
    elbow: int | None = None,
    gravity: Sequence[float] = DEFAULT_GRAVITY,
    limits: JointLimits | None = None,
    *,
    segments: Sequence[int] | None = None,
    samples: int | None = None,
    time_scale: float = 1.0,
    planar: PlanarModel | None = None,
    static: bool = False,
) -> JointProfile:
    """Peaks of |q̇|, |q̈| and |τ| per joint over the whole continuous motion (module docstring).

    Args:
        arm: the arm (its URDF inertias and limits).
        trajectory: the tip trajectory (metres, seconds), or a path under a time law (the
            executed motion, searched interval by interval of its law), of a two-joint arm; or
            the arm's :class:`~arm_plan.robot.motion.ArmMotion` (required for 3 or more joints;
            for two joints its tip and elbow are used, with the closed forms).
        elbow: the elbow sign held throughout (two joints, unless ``trajectory`` is an ArmMotion).
        gravity: world gravity in m/s^2.
        limits: limits to compare against; None reads the URDF's.
        segments: only these pieces (polynomial segments, or law intervals, cut at the free
            directions' knots for N >= 3); None for all.
        samples: samples per piece before refinement (default :data:`SAMPLES_PER_SEGMENT` for a
            trajectory, :data:`SAMPLES_PER_INTERVAL` for a time law's intervals).
        time_scale: recorded in the profile (plan duration over scenario duration).
        planar: the two-joint arm's constants if already read (saves reading the model again).
        static: the torques of the arm held still at every point of the path (gravity alone).

    Raises:
        RobotError: an arm of 3 or more joints without its ArmMotion, or two joints without an elbow.
    """
    limits = limits or resolve_limits(arm)
    g = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
    search, inner, ends = _setup(arm, trajectory, elbow, g, planar, static)
    pieces = search.pieces
    if samples is None:
        tip = trajectory.tip if isinstance(trajectory, ArmMotion) else trajectory
        samples = SAMPLES_PER_INTERVAL if isinstance(tip, TimedPath) else SAMPLES_PER_SEGMENT
    channels = 3 * search.kernel.dof
    chosen = np.arange(pieces.starts.size) if segments is None else np.asarray(sorted(set(segments)), dtype=np.intp)
    times = pieces.starts[chosen, np.newaxis] + np.linspace(0.0, 1.0, samples + 1) * pieces.spans[chosen, np.newaxis]  # (K, S+1)
    piece = np.broadcast_to(chosen[:, np.newaxis], times.shape).reshape(-1)
    values = search.values(piece, times.reshape(-1)).reshape((*times.shape, channels))
    best = values.max(axis=1)  # (K, 3 N)
    best_time = np.take_along_axis(times, values.argmax(axis=1), axis=1)
    _refine(search, chosen, times, values, best, best_time)
    jumps = _velocity_jumps(search, inner, ends)
    names = arm.joint_names
    return _assemble(names, search, chosen, best, best_time, jumps, limits, time_scale)


def _assemble(
    names: tuple[str, ...],
    search: _Search,
    chosen: NDArray[np.intp],
    best: FloatArray,
    best_time: FloatArray,
    jumps: tuple[VelocityJump, ...],
    limits: JointLimits,
    time_scale: float,
) -> JointProfile:
    """The profile from each piece's peaks: per path segment, overall, and the velocity jumps."""
    pieces, dof = search.pieces, search.kernel.dof
    segment_peaks = np.zeros((pieces.segments, 3, dof))
    segment_times = np.zeros_like(segment_peaks)
    for row, k in enumerate(pieces.segment[chosen]):
        piece_peaks, piece_times = best[row].reshape(3, dof), best_time[row].reshape(3, dof)
        higher = piece_peaks > segment_peaks[k]
        segment_peaks[k][higher], segment_times[k][higher] = piece_peaks[higher], piece_times[higher]
    top = segment_peaks.argmax(axis=0)
    peaks = np.take_along_axis(segment_peaks, top[np.newaxis], axis=0)[0]
    peak_times = np.take_along_axis(segment_times, top[np.newaxis], axis=0)[0]
    _apply_jumps(jumps, peaks, peak_times, search.kernel.has_inertia)
    per_piece = np.zeros((pieces.starts.size, 3, dof))
    per_piece[chosen] = best.reshape(-1, 3, dof)
    min_s, min_s_time = min(search.seen_s)
    singular_time = min_s_time if min_s <= SINGULAR_SIN else None
    return JointProfile(
        names,
        peaks,
        peak_times,
        segment_peaks,
        limits,
        search.gravity,
        min_s,
        min_s_time,
        singular_time,
        time_scale,
        search.kernel.has_inertia,
        jumps,
        per_piece,
    )
