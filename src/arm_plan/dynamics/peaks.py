"""Peaks of joint speed, acceleration and torque over the whole continuous trajectory.

Within one polynomial segment the tip's position and derivatives are polynomials, so |q̇_j|, |q̈_j|
and |τ_j| (see :mod:`arm_plan.dynamics.model`) are smooth functions of time except where they
cross zero (a kink, never a maximum of the absolute value) and at the stretched/folded singularity.
Accelerations and torques may jump at knots, so every segment is handled on its own closed
interval, its ends evaluated with its own polynomial.

**Search** (:mod:`arm_plan.dynamics.peak_search`): each piece sampled, every local maximum
bracketed and refined by safeguarded parabolic interpolation to 1e-6 of the piece. The two-joint
closed forms it evaluates are :mod:`arm_plan.dynamics.two_joint_peaks`; the limits and the
profile's type are :mod:`arm_plan.dynamics.joint_limits`.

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
maximum within one sample step (see :mod:`arm_plan.dynamics.peak_search`). It is not a certified upper bound.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.chain import ChainMotion, chain_pieces
from arm_plan.dynamics.joint_limits import QUANTITIES, UNITS, JointLimits, JointProfile, VelocityJump, resolve_limits
from arm_plan.dynamics.model import SINGULAR_SIN, PlanarModel
from arm_plan.dynamics.peak_search import Pieces, Search, refine
from arm_plan.dynamics.two_joint_peaks import TwoJoint, evaluate, two_joint_pieces
from arm_plan.errors import RobotError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion
from arm_plan.scenario import DEFAULT_GRAVITY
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

#: Samples per polynomial segment before refinement.
SAMPLES_PER_SEGMENT = 512
#: Samples per interval of a time law (short pieces of one polynomial segment) before refinement.
SAMPLES_PER_INTERVAL = 16


def _velocity_jumps(search: Search, inner: bool, ends: bool, speeds: FloatArray | None = None) -> tuple[VelocityJump, ...]:
    """Where the joint velocities jump: at the boundaries between pieces (``inner``), and at both
    ends (``ends``), where the arm is at rest outside the motion. A jump is one larger than 1e-9
    of the speeds either side or of ``speeds`` (rad/s, each piece's peak joint speed; 0 for a
    piece not searched) of the pieces meeting there, whichever is larger: at a knot where the
    motion rests, one side's speeds are rounding (1e-16 rad/s of the pieces' speeds) and the
    other's exactly 0, which is no jump. The pieces' own peaks, not the motion's: a jump between
    slow pieces (the arm leaving rest slowly, 1e-11 rad/s, before a fast piece) is a jump.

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
        near = float(speeds[max(k - 1, 0) : k + 1].max()) if speeds is not None else 0.0  # the pieces k - 1 and k
        scale = max(float(np.abs(v_before[k]).max()), float(np.abs(v_after[k]).max()), near, 1e-300)
        if float(np.abs(delta).max()) <= 1e-9 * scale:
            continue
        impulse = kernel.impulse(q_at[k : k + 1], delta[np.newaxis])[0]
        loaded = tuple(bool(abs(impulse[j]) > 1e-12 * float(np.abs(impulse).max() or 1.0)) for j in range(dof))
        jumps.append(VelocityJump(float(times[k]), tuple(map(float, v_before[k])), tuple(map(float, v_after[k])), loaded))
    return tuple(jumps)


def _apply_jumps(jumps: tuple[VelocityJump, ...], peaks: FloatArray, peak_times: FloatArray, has_inertia: bool) -> None:
    """Infinite acceleration (and effort, with inertia) peaks at the first jump of each joint, in place.

    A joint moves at a jump when its own velocity changes by more than 1e-9 of the jump's largest
    speed (the detection's rule): one whose two sides differ by rounding (an ulp) does not."""

    scales = [1e-9 * max(max(map(abs, jump.before)), max(map(abs, jump.after))) for jump in jumps]
    for j in range(peaks.shape[1]):
        moved = [jump for jump, tiny in zip(jumps, scales, strict=True) if abs(jump.after[j] - jump.before[j]) > tiny]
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
) -> tuple[Search, bool, bool]:
    """The search of ``motion`` (two-joint closed forms, or the chain's), and whether to look
    for velocity jumps between pieces and at the ends."""
    if isinstance(motion, ArmMotion) and motion.arm.dof == 2:
        elbow = int(motion.elbow)
        motion = motion.tip
    if isinstance(motion, ArmMotion):
        found = chain_pieces(motion)
        kernel = ChainMotion(motion, found, gravity, static)
        pieces = Pieces(found.starts, found.spans, found.segment, found.segments)
        return Search(kernel, pieces, gravity), not static, not static and kernel.order() == 1
    if arm.dof != 2:
        raise RobotError(f"the joint profile of an arm of {arm.dof} joints needs its ArmMotion (the free directions of links 3..N)")
    if elbow is None:
        raise RobotError("the joint profile of a two-joint arm needs its elbow sign")
    pieces, tip = two_joint_pieces(motion)
    order = motion.path.order if isinstance(motion, TimedPath) else motion.order
    jumps = order == 1 and not static
    return Search(TwoJoint(planar or PlanarModel.from_arm(arm), elbow, tip, gravity, static), pieces, gravity), jumps, jumps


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
    refine(search, chosen, times, values, best, best_time)
    speeds = np.zeros(pieces.starts.size)  # each piece's peak |q̇| (the channels come first); 0 not searched
    speeds[chosen] = np.nan_to_num(best[:, : search.kernel.dof], nan=0.0, posinf=0.0).max(axis=1, initial=0.0)
    jumps = _velocity_jumps(search, inner, ends, speeds)
    names = arm.joint_names
    return _assemble(names, search, chosen, best, best_time, jumps, limits, time_scale)


def _assemble(
    names: tuple[str, ...],
    search: Search,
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
