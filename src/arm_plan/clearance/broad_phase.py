"""Broad phase of the clearance engine: cheap bounds that tell which (body, obstacle) pairs cannot
be near, so that their exact distances need not be computed.

Every body moving with a joint is enclosed in a ball: the bounding sphere of its coal shape's
local AABB (centre ``P_b``, radius ``r_b``, metres), carried by the body's joint. For a disc
obstacle (centre ``c``, radius ``R``, a sphere in z = 0) the signed distance ``d`` (penetration
negative) satisfies, at every configuration,

.. math::  |P_b - c| - r_b - R \\;\\le\\; d \\;\\le\\; |P_b - c| + r_b - R

(left: the ball holds the body, and translating the ball by ``r_b + R - |P_b - c|`` separates
it, so no penetration is deeper; right: the farthest point of the body from ``c`` is at most
``|P_b - c| + r_b`` away, and the distance to the disc of any point of the body bounds ``d``).
Over many configurations at once, the box holding the centres bounds every one of them
(:func:`box_lower`): a whole batch is ruled out per obstacle before any per-configuration work.
Every lower bound is lowered by :data:`SAFETY` so that coal's own tolerance (GJK 1e-10 m) and the
rounding of the two kinematics (this module's and Pinocchio's) never make a skipped pair the
nearer one. All of it is vectorised numpy: about 1 us per configuration for a dozen pairs,
against about 0.3 us per pair and configuration for coal through Pinocchio.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from arm_plan.robot.arm import Arm, Body
from arm_plan.robot.shadows import equivalent_shape
from arm_plan.types import FloatArray

__all__ = ["SAFETY", "BodyBalls", "Bounds", "box_lower"]

#: Metres taken off every lower bound (far above coal's tolerance and the kinematics' rounding).
SAFETY = 1e-6


class Bounds(NamedTuple):
    """Bounds on the signed distances of the moving bodies to the obstacles.

    Attributes:
        lower: ``(n, bodies, obstacles)`` metres, at most the true distance minus :data:`SAFETY`.
        upper: ``(n, bodies, obstacles)`` metres, at least the true distance.
    """

    lower: FloatArray
    upper: FloatArray


def box_lower(
    low: FloatArray, high: FloatArray, height: FloatArray, radius: FloatArray, centres: FloatArray, radii: FloatArray
) -> FloatArray:
    """``(m, k)`` lower bounds (metres) on the signed distance between a ball of radius
    ``radius[i]`` centred anywhere in the box ``low[i] .. high[i]`` (``(m, 2)`` metres, at height
    ``height[i]``) and each disc (``centres`` (k, 2), ``radii`` (k,)), less :data:`SAFETY`."""
    gap_x = np.maximum(np.maximum(low[:, None, 0] - centres[None, :, 0], centres[None, :, 0] - high[:, None, 0]), 0.0)
    gap_y = np.maximum(np.maximum(low[:, None, 1] - centres[None, :, 1], centres[None, :, 1] - high[:, None, 1]), 0.0)
    reach = np.sqrt(gap_x * gap_x + gap_y * gap_y + height[:, None] ** 2)
    out: FloatArray = reach - radius[:, None] - radii[None, :] - SAFETY
    return out


class BodyBalls:
    """The moving bodies' bounding balls, in their joints' frames.

    Args:
        arm: the arm (its planar constants place the joints, as in
            :class:`arm_plan.clearance.pinocchio_pairs.PairModel`).
        bodies: every body moving with a joint.
        centres: ``(k, 2)`` obstacle centres, metres.
        radii: ``(k,)`` obstacle radii, metres.

    Attributes:
        radius: ``(bodies,)`` the balls' radii, metres.
    """

    def __init__(self, arm: Arm, bodies: Sequence[Body], centres: FloatArray, radii: FloatArray):
        phi, lengths, base = arm.link_offsets, arm.link_lengths, arm.base
        self._phi = tuple(float(v) for v in phi)
        self._lengths = tuple(float(v) for v in lengths)
        self._l1 = float(lengths[0])
        self._base = np.asarray(base, dtype=float)
        axes = [self._base]
        for k in range(1, arm.dof):
            axes.append(axes[-1] + self._lengths[k - 1] * np.array([math.cos(phi[k - 1]), math.sin(phi[k - 1])]))
        origins = {k + 1: (axes[k], float(phi[k])) for k in range(arm.dof)}
        local, height, radius, joint = [], [], [], []
        for body in bodies:
            shape, rotation, translation = equivalent_shape(body.shadow)
            shape.computeLocalAABB()
            centre = np.asarray(rotation, dtype=float) @ np.asarray(shape.aabb_center, dtype=float) + np.asarray(translation, dtype=float)
            origin, angle = origins[body.joint]
            dx, dy = centre[0] - origin[0], centre[1] - origin[1]
            c, s = math.cos(angle), math.sin(angle)
            local.append((c * dx + s * dy, -s * dx + c * dy))
            height.append(float(centre[2]))
            radius.append(float(shape.aabb_radius))
            joint.append(body.joint)
        self._local = np.array(local, dtype=float).reshape(-1, 2)
        self._height = np.array(height, dtype=float)
        self.radius = np.array(radius, dtype=float)
        self._joint = np.array(joint, dtype=int)
        self._second = self._joint == 2
        self._centres = np.asarray(centres, dtype=float).reshape(-1, 2)
        self._radii = np.asarray(radii, dtype=float)

    def centres(self, planar: FloatArray) -> FloatArray:
        """``(n, bodies, 2)`` ball centres in the plane, metres, at planar configurations ``(n, 2)``
        (``s_j q_j``, radians)."""
        if len(self._phi) != 2:
            return self._chain_centres(planar)
        theta1 = self._phi[0] + planar[:, 0]
        theta2 = self._phi[1] + planar[:, 0] + planar[:, 1]
        c1, s1, c2, s2 = np.cos(theta1), np.sin(theta1), np.cos(theta2), np.sin(theta2)
        ex, ey = self._base[0] + self._l1 * c1, self._base[1] + self._l1 * s1
        ox = np.where(self._second, ex[:, None], self._base[0])
        oy = np.where(self._second, ey[:, None], self._base[1])
        c = np.where(self._second, c2[:, None], c1[:, None])
        s = np.where(self._second, s2[:, None], s1[:, None])
        lx, ly = self._local[:, 0], self._local[:, 1]
        return np.stack([ox + c * lx - s * ly, oy + s * lx + c * ly], axis=-1)

    def _chain_centres(self, planar: FloatArray) -> FloatArray:
        """:meth:`centres` for N >= 3 joints: each link's axis and direction, then its balls."""
        theta = np.asarray(self._phi) + np.cumsum(planar, axis=1)  # (n, N)
        steps = np.asarray(self._lengths) * np.stack([np.cos(theta), np.sin(theta)], axis=-1).transpose(0, 2, 1)  # (n, 2, N)
        axes = np.concatenate(
            [np.broadcast_to(self._base, (planar.shape[0], 1, 2)), self._base + np.cumsum(steps.transpose(0, 2, 1), axis=1)], axis=1
        )
        k = self._joint - 1
        c, s = np.cos(theta[:, k]), np.sin(theta[:, k])  # (n, bodies)
        lx, ly = self._local[:, 0], self._local[:, 1]
        return np.stack([axes[:, k, 0] + c * lx - s * ly, axes[:, k, 1] + s * lx + c * ly], axis=-1)

    def box_lower(self, p: FloatArray) -> FloatArray:
        """``(bodies, obstacles)`` lower bounds (metres) on the signed distances at every one of the
        configurations at once, from the box holding the ball centres ``p`` (``(n, bodies, 2)``,
        :meth:`centres`)."""
        return box_lower(p.min(axis=0), p.max(axis=0), self._height, self.radius, self._centres, self._radii)

    def bounds(self, p: FloatArray, obstacles: NDArray[np.intp] | None = None) -> Bounds:
        """Lower and upper bounds ``(n, bodies, obstacles)`` on the signed distances, metres, with
        the ball centres ``p`` (``(n, bodies, 2)``, :meth:`centres`); only ``obstacles`` (indices)
        when given."""
        centres = self._centres if obstacles is None else self._centres[obstacles]
        radii = self._radii if obstacles is None else self._radii[obstacles]
        dx = p[:, :, None, 0] - centres[None, None, :, 0]
        dy = p[:, :, None, 1] - centres[None, None, :, 1]
        reach = np.sqrt(dx * dx + dy * dy + self._height[None, :, None] ** 2)
        r = self.radius[None, :, None]
        return Bounds(reach - r - radii - SAFETY, reach + r - radii)
