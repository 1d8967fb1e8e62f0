"""Joint motion and torques of an arm of N joints along its :class:`~arm_plan.robot.motion.ArmMotion`, piece by piece.

The peak search (:mod:`arm_plan.dynamics.peaks`) needs the motion cut into pieces of time on
which everything is smooth. For an arm of N >= 3 joints the motion is the tip's p(t) and the free
directions f(t) (links 3..N), each a piecewise polynomial with its own knots, so the pieces are
the tip's (its polynomial segments, or a time law's grid intervals) cut again at the free
directions' inner knots (mapped to executed time under a time law, :meth:`TimeLaw.time_of`).
Inside one piece the tip and every free direction are each one polynomial of (path) time, so q,
q̇, q̈ and τ are smooth there except at the singularity; at a piece's ends both are evaluated with
the piece's own polynomials (one-sided values, like the two-joint search's segments).

**Joint motion** (:mod:`arm_plan.robot.planar`): the wrist :math:`w = p - \\sum_{k \\ge 3} L_k u(a_k)`,
links 1-2 by the two-link solve with the elbow sign, :math:`q` from the absolute directions, and
:math:`\\dot q, \\ddot q` from :func:`~arm_plan.robot.planar.joint_rates` with the exact derivatives of
p and f: the formulas of :meth:`ArmMotion.state`, whole turns of q aside (irrelevant to rates
and torques). Under a time law the free directions are in path time:
:math:`\\dot f = f'(s)\\dot s`, :math:`\\ddot f = f''(s)\\dot s^2 + f'(s)\\ddot s`.

**Torques**: Pinocchio's recursive Newton-Euler algorithm on the URDF's model
(:func:`arm_plan.dynamics.model.torques_rnea`, rotor armature included) with the model's gravity
set to the scenario's (its z part loads no vertical joint axis).

**Singularity**: where :math:`|\\sin(a_2 - a_1)| \\le` ``SINGULAR_SIN`` (links 1-2 stretched or
folded, or a wrist out of reach) the joint rates are unbounded; those values are ``inf``.

Units: metres, seconds, radians, kilograms; torques in N m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from arm_plan.dynamics.model import SINGULAR_SIN, torques_rnea
from arm_plan.errors import TrajectoryError
from arm_plan.robot.arm import Arm
from arm_plan.robot.motion import ArmMotion
from arm_plan.robot.planar import joint_rates, two_link
from arm_plan.trajectory.polynomial import Trajectory
from arm_plan.trajectory.time_law import TimedPath
from arm_plan.types import FloatArray

__all__ = ["ChainMotion", "ChainPieces", "chain_has_inertia", "chain_pieces"]


@dataclass(frozen=True)
class ChainPieces:
    """The smooth pieces of an arm's motion (module docstring), ``(K,)`` arrays.

    Attributes:
        starts: executed start times, seconds.
        spans: durations, seconds (> 0).
        tip_piece: the tip's piece (trajectory segment, or time law interval) each lies in.
        free_segment: the free directions' segment each lies in.
        segment: the path segment each lies in (where its peaks count).
        segments: how many segments the path has.
    """

    starts: FloatArray
    spans: FloatArray
    tip_piece: NDArray[np.intp]
    free_segment: NDArray[np.intp]
    segment: NDArray[np.intp]
    segments: int


def chain_pieces(motion: ArmMotion) -> ChainPieces:
    """The pieces of ``motion`` (an arm of 3 or more joints): the tip's, cut at the free knots."""
    if motion.free is None:
        raise TrajectoryError("chain pieces need the free directions of an arm of 3 or more joints")
    tip = motion.tip
    if isinstance(tip, TimedPath):
        edges, tip_segment, law = tip.law.times, tip.segment, tip.law
        inner = law.time_of(motion.free.knots[1:-1])
    else:
        edges, tip_segment, law = tip.knots, np.arange(len(tip.durations)), None
        inner = motion.free.knots[1:-1]
    cuts = np.unique(np.concatenate([edges, np.clip(inner, edges[0], edges[-1])]))
    starts, spans = cuts[:-1], np.diff(cuts)
    keep = spans > 0
    starts, spans = starts[keep], spans[keep]
    middle = starts + spans / 2
    tip_piece = np.clip(np.searchsorted(edges, middle, side="right") - 1, 0, edges.size - 2)
    path_middle = middle if law is None else law.at(middle, tip_piece).s
    free_segment = motion.free.links[0].segment_index(path_middle)
    path = tip.path if isinstance(tip, TimedPath) else tip
    return ChainPieces(starts, spans, tip_piece, free_segment, np.asarray(tip_segment)[tip_piece], len(path.durations))


def chain_has_inertia(arm: Arm) -> bool:
    """True when some moving link has mass or rotational inertia, or some joint rotor armature."""
    model = arm.model
    bodies = [model.inertias[j] for j in range(1, arm.dof + 1)]
    massive = any(float(b.mass) > 0 or bool(np.any(np.abs(np.asarray(b.inertia)) > 0)) for b in bodies)
    return massive or bool(np.any(np.asarray(model.armature, dtype=float) > 0))


class ChainMotion:
    """One-sided evaluation of an arm's joint motion and torques on its pieces (module docstring).

    Args:
        motion: the arm's motion (3 or more joints).
        pieces: its pieces (:func:`chain_pieces`).
        gravity: world gravity ``(gx, gy, gz)``, m/s^2.
        static: the arm held still at each point (q̇ = q̈ = 0): the torques are gravity's alone.
    """

    def __init__(self, motion: ArmMotion, pieces: ChainPieces, gravity: Sequence[float], static: bool = False):
        assert motion.free is not None
        self.motion, self.arm, self.pieces, self.static = motion, motion.arm, pieces, static
        self.free = motion.free
        self.gravity = (float(gravity[0]), float(gravity[1]), float(gravity[2]))
        self.dof = motion.arm.dof
        self.has_inertia = chain_has_inertia(motion.arm)

    def _tip(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, list[FloatArray]]:
        """Tip position, velocity, acceleration ``(n, 2)`` and the free directions with their
        executed-time derivatives ``[(n, N - 2)] * 3``, each in its piece."""
        tip = self.motion.tip
        tip_piece, free_segment = self.pieces.tip_piece[piece], self.pieces.free_segment[piece]
        if isinstance(tip, TimedPath):
            p, v, a = tip.tip(tip_piece, times)
            point = tip.law.at(times, tip_piece)
            s, sdot, sddot = point.s, point.sdot[:, np.newaxis], point.sddot[:, np.newaxis]
        else:
            axes = (tip.x, tip.y)
            p, v, a = (np.stack([c.in_segment(tip_piece, times, d) for c in axes], axis=-1) for d in range(3))
            s = times
        f = [np.stack([link.in_segment(free_segment, s, d) for link in self.free.links], axis=-1) for d in range(3)]
        if isinstance(tip, TimedPath):
            f = [f[0], f[1] * sdot, f[2] * sdot**2 + f[1] * sddot]
        return p, v, a, f

    def state(
        self, piece: NDArray[np.intp], times: FloatArray, rest: bool = False
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``q, q̇, q̈`` ``(n, N)`` (rad, rad/s, rad/s^2) and ``|sin(a2 - a1)|`` ``(n,)`` at ``times``
        (s), each in ``piece``; ``rest``: zero tip acceleration and free accelerations (velocities only)."""
        times = np.asarray(times, dtype=float)
        p, v, a, f = self._tip(np.asarray(piece, dtype=np.intp), times)
        planar = self.arm.planar
        a1, a2 = two_link(planar, planar.wrist(p, f[0]), self.motion.elbow)
        q = planar.joints_from_angles(np.column_stack([a1, a2, f[0]]))
        if rest:
            a, f[2] = np.zeros_like(a), np.zeros_like(f[2])
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            dq, ddq = joint_rates(planar, q, v, a, f[1], f[2])
        return q, dq, ddq, np.abs(np.sin(a2 - a1))

    def values(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """``(n, 3, N)`` absolute joint speeds, accelerations and torques at ``times`` (s), each in
        ``piece``, and ``(n,)`` ``|sin(a2 - a1)|``; ``inf`` where singular (unless static)."""
        q, dq, ddq, s = self.state(piece, times)
        if self.static:
            dq, ddq = np.zeros_like(dq), np.zeros_like(ddq)
        singular = (s <= SINGULAR_SIN) & (not self.static)
        dq = np.where(singular[:, np.newaxis], 0.0, dq)
        ddq = np.where(singular[:, np.newaxis], 0.0, ddq)
        tau = torques_rnea(self.arm, q, dq, ddq, self.gravity) if q.shape[0] else np.empty_like(q)
        values = np.abs(np.stack([dq, ddq, tau], axis=1))
        values[singular] = np.inf
        return values, s

    def velocities(self, piece: NDArray[np.intp], times: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Joint speeds ``(n, N)`` (rad/s) and angles (rad) at ``times``, each in ``piece``."""
        q, dq, _, _ = self.state(piece, times, rest=True)
        return dq, q

    def impulse(self, q: FloatArray, delta: FloatArray) -> FloatArray:
        """``(n, N)`` M(q) Δq̇ (N m s): the torque impulse a jump ``delta`` (rad/s) of the joint speeds needs."""
        return torques_rnea(self.arm, q, np.zeros_like(q), delta, (0.0, 0.0, 0.0))

    def order(self) -> int:
        """The lowest polynomial order of the tip's path and the free directions."""
        tip = self.motion.tip
        path: Trajectory = tip.path if isinstance(tip, TimedPath) else tip
        return min(path.order, self.free.order)
