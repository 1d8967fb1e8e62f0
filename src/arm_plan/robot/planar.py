"""The planar kinematics of a serial arm of N revolute joints about vertical axes (closed forms).

World frame, the plane z = 0, angles counterclockwise about +z, metres and radians. With
:math:`j_k` the axis of joint k at q = 0 (:math:`j_1 = b` the base), :math:`j_{N+1}` the tip,
:math:`L_k = |j_{k+1} - j_k|`, :math:`\\varphi_k` the direction of link k at q = 0,
:math:`s_k = \\pm 1` the joint's axis direction (+1 for +z) and :math:`u(\\theta) = (\\cos\\theta,
\\sin\\theta)`, the links' absolute directions and the tip are

.. math::

    a_k = \\varphi_k + \\sum_{i \\le k} s_i q_i, \\qquad p(q) = b + \\sum_{k=1}^N L_k u(a_k).

**Redundancy.** For N >= 3 the tip position leaves N - 2 degrees of freedom. They are the absolute
directions :math:`f = (a_3, \\dots, a_N)` of links 3..N (the *free directions*; :math:`a_N` is the
waypoint ``orientation``). Given the tip p and f, the wrist (joint 3's axis)

.. math::  w = p - \\sum_{k=3}^N L_k u(a_k)

is reached by links 1 and 2 as by a two-link arm (:func:`two_link`, one elbow sign), and then
:math:`q_1 = s_1 (a_1 - \\varphi_1)`, :math:`q_k = s_k (a_k - a_{k-1} - \\varphi_k + \\varphi_{k-1})`.
The map is exact, so the tip follows p(t) exactly whatever f(t) is. Rates: with
:math:`J u = (-u_y, u_x)`,

.. math::

    \\dot w = \\dot p - \\sum_{k \\ge 3} L_k \\dot a_k J u_k = L_1 \\dot a_1 J u_1 + L_2 \\dot a_2 J u_2,

    \\ddot w = \\ddot p - \\sum_{k \\ge 3} L_k (\\ddot a_k J u_k - \\dot a_k^2 u_k)
             = \\sum_{k \\le 2} L_k (\\ddot a_k J u_k - \\dot a_k^2 u_k),

two 2 x 2 solves of determinant :math:`L_1 L_2 \\sin(a_2 - a_1)` (:func:`link_rates`). For N = 2
there is no free direction and w = p: the two-link arm of the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arm_plan.types import FloatArray

__all__ = ["Planar", "free_links", "joint_rates", "link_rates", "two_link", "unwrap", "wrap"]


@dataclass(frozen=True)
class Planar:
    """Planar constants of an arm, read off the model at q = 0.

    Attributes:
        axes: ``(N, 2)`` joint axes at q = 0 (the first is the base), metres.
        lengths: ``(N,)`` link lengths in the plane, metres (the last: joint N to the tip).
        offsets: ``(N,)`` link directions at q = 0, radians.
        signs: ``(N,)`` +1 for a joint turning about +z, -1 about -z.
    """

    axes: FloatArray
    lengths: tuple[float, ...]
    offsets: tuple[float, ...]
    signs: tuple[int, ...]

    @property
    def dof(self) -> int:
        """Number of joints N."""
        return len(self.lengths)

    @property
    def base(self) -> FloatArray:
        """Joint 1's axis ``(x, y)``, metres."""
        return np.asarray(self.axes[0], dtype=float)

    def angles(self, q: FloatArray) -> FloatArray:
        """``(..., N)`` absolute link directions :math:`a_k` in radians for joint angles ``q`` (..., N)."""
        steps = np.asarray(q, dtype=float) * np.asarray(self.signs, dtype=float)
        return np.asarray(np.cumsum(steps, axis=-1) + np.asarray(self.offsets), dtype=float)

    def joint_positions(self, q: FloatArray) -> FloatArray:
        """``(..., N + 1, 2)`` joint axes 1..N then the tip, metres, for joint angles ``q`` (..., N)."""
        a = self.angles(q)
        steps = np.asarray(self.lengths) * np.stack([np.cos(a), np.sin(a)], axis=-1).swapaxes(-1, -2)
        out = np.empty((*a.shape[:-1], self.dof + 1, 2))
        out[..., 0, :] = self.base
        out[..., 1:, :] = self.base + np.cumsum(steps.swapaxes(-1, -2), axis=-2)
        return out

    def jacobians(self, q: FloatArray) -> FloatArray:
        """``(..., 2, N)`` tip Jacobians :math:`\\partial p / \\partial q` in metres per radian:
        column i is :math:`s_i J (p - j_i)`."""
        points = self.joint_positions(q)
        lever = points[..., -1:, :] - points[..., :-1, :]  # (..., N, 2): tip minus each joint axis
        signs = np.asarray(self.signs, dtype=float)
        out = np.empty((*lever.shape[:-2], 2, self.dof))
        out[..., 0, :] = -lever[..., 1] * signs
        out[..., 1, :] = lever[..., 0] * signs
        return out

    def wrist(self, points: FloatArray, free: FloatArray) -> FloatArray:
        """``(n, 2)`` joint 3's axis (the tip itself for N = 2) for tips ``points`` (n, 2) and free
        directions ``free`` (n, N - 2), metres."""
        w = np.array(points, dtype=float)
        for k in range(2, self.dof):
            angle = free[:, k - 2]
            w[:, 0] -= self.lengths[k] * np.cos(angle)
            w[:, 1] -= self.lengths[k] * np.sin(angle)
        return w

    def joints_from_angles(self, a: FloatArray) -> FloatArray:
        """``(..., N)`` joint angles (not wrapped) from absolute link directions ``a`` (..., N)."""
        return self.joint_rates_of(np.asarray(a, dtype=float) - np.asarray(self.offsets))

    def joint_rates_of(self, rates: FloatArray) -> FloatArray:
        """``(..., N)`` joint rates :math:`\\dot q_k = s_k (\\dot a_k - \\dot a_{k-1})` from link rates
        (any derivative order: the map is linear)."""
        return np.asarray(np.diff(rates, axis=-1, prepend=0.0) * np.asarray(self.signs, dtype=float), dtype=float)


def free_links(dof: int) -> str:
    """The links whose directions are free in an arm of ``dof`` joints, for messages: ``"link 3"``
    or ``"links 3..N"``."""
    return "link 3" if dof == 3 else f"links 3..{dof}"


def two_link(planar: Planar, w: FloatArray, elbow: int) -> tuple[FloatArray, FloatArray]:
    """Absolute directions ``(a1, a2)`` of links 1 and 2 reaching ``w`` (n, 2) with elbow sign ``elbow``.

    .. math::

        \\cos\\theta = \\frac{r^2 - L_1^2 - L_2^2}{2 L_1 L_2}, \\quad \\theta = e \\arccos(\\cdot), \\quad
        a_1 = \\operatorname{atan2}(w - b) - \\operatorname{atan2}(L_2 \\sin\\theta, L_1 + L_2 \\cos\\theta),
        \\quad a_2 = a_1 + \\theta.

    The caller checks the reach; points beyond it are clipped to the boundary.
    """
    l1, l2 = planar.lengths[0], planar.lengths[1]
    dx, dy = w[:, 0] - planar.axes[0, 0], w[:, 1] - planar.axes[0, 1]
    c2 = np.clip((dx * dx + dy * dy - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
    s2 = elbow * np.sqrt((1.0 - c2) * (1.0 + c2))
    a1 = np.arctan2(dy, dx) - np.arctan2(l2 * s2, l1 + l2 * c2)
    return a1, a1 + np.arctan2(s2, c2)


def link_rates(planar: Planar, a: FloatArray, tip: FloatArray, free: FloatArray) -> FloatArray:
    """``(n, N)`` link rates :math:`\\dot a` (rad/s, or :math:`\\ddot a` in rad/s² with the
    centripetal terms) solving the module's two 2 x 2 systems.

    Args:
        a: ``(n, N)`` absolute link directions.
        tip: ``(n, 2)`` the tip's velocity, m/s (or its acceleration minus nothing: see
            :func:`joint_rates`, which folds the centripetal terms in).
        free: ``(n, N - 2)`` the free directions' rates.
    """
    lengths = planar.lengths
    rhs = np.array(tip, dtype=float)
    for k in range(2, planar.dof):
        rate = free[:, k - 2]
        rhs[:, 0] += lengths[k] * rate * np.sin(a[:, k])
        rhs[:, 1] -= lengths[k] * rate * np.cos(a[:, k])
    # rhs = r1 L1 J u1 + r2 L2 J u2 with J u = (-sin, cos): [[-L1 s1, -L2 s2], [L1 c1, L2 c2]] r = rhs,
    # of determinant L1 L2 sin(a2 - a1). Cramer's rule.
    c1, s1, c2, s2 = np.cos(a[:, 0]), np.sin(a[:, 0]), np.cos(a[:, 1]), np.sin(a[:, 1])
    det = lengths[0] * lengths[1] * (c1 * s2 - s1 * c2)
    r1 = lengths[1] * (rhs[:, 0] * c2 + rhs[:, 1] * s2) / det
    r2 = -lengths[0] * (rhs[:, 0] * c1 + rhs[:, 1] * s1) / det
    out = np.empty((a.shape[0], planar.dof))
    out[:, 0], out[:, 1] = r1, r2
    out[:, 2:] = free
    return out


def joint_rates(
    planar: Planar, q: FloatArray, velocity: FloatArray, acceleration: FloatArray, free_rate: FloatArray, free_acceleration: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Joint speeds (rad/s) and accelerations (rad/s²), each ``(n, N)``, of the motion whose tip
    has ``velocity`` and ``acceleration`` (n, 2) and whose free directions have rates
    ``free_rate`` and ``free_acceleration`` (n, N - 2), at configurations ``q`` (n, N).

    The centripetal terms :math:`\\dot a_k^2 u_k` go to the right-hand side of the acceleration
    solve: :math:`\\ddot p + \\sum_k L_k \\dot a_k^2 u_k` (all links) is what links 1, 2 and the free
    links' angular accelerations must produce.
    """
    a = planar.angles(q)
    rates = link_rates(planar, a, velocity, free_rate)
    centripetal = np.array(acceleration, dtype=float)
    for k in range(planar.dof):
        squared = planar.lengths[k] * rates[:, k] ** 2
        centripetal[:, 0] += squared * np.cos(a[:, k])
        centripetal[:, 1] += squared * np.sin(a[:, k])
    accelerations = link_rates(planar, a, centripetal, free_acceleration)
    return planar.joint_rates_of(rates), planar.joint_rates_of(accelerations)


def wrap(angles: FloatArray) -> FloatArray:
    """``angles`` (radians, any shape) by whole turns into [-pi, pi): a change of direction the
    short way round."""
    out: FloatArray = np.remainder(angles + math.pi, 2 * math.pi) - math.pi
    return out


def unwrap(q: FloatArray) -> FloatArray:
    """``q`` (n, N) with whole turns added along axis 0 so that no step exceeds pi (like
    ``numpy.unwrap``, but only multiples of 2 pi are added to the given values)."""
    if q.shape[0] < 2:
        return q
    turns = np.zeros_like(q)
    np.cumsum(np.round(np.diff(q, axis=0) / (2 * math.pi)), axis=0, out=turns[1:])
    return np.asarray(q - 2 * math.pi * turns, dtype=float)
