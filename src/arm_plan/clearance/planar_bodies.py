"""Closed-form clearances of an arm's disc and stadium bodies against circles, for many configurations.

A disc or stadium shadow (:mod:`arm_plan.robot.shadows`) is a segment AB (A = B for a disc) swept
by a disc of radius r, and a circular obstacle is a disc of radius R about c. Their planar signed
distance, penetration included, is

.. math::  d = |c - (A + t (B - A))| - r - R, \\qquad t = \\mathrm{clip}\\left(\\frac{(c - A) \\cdot (B - A)}{|B - A|^2}, 0, 1\\right),

metres: the same value coal's sphere-capsule closed form gives (to rounding, about 1e-15 m), at a
few numpy operations per pair instead of a Pinocchio call per configuration. A body moving with
joint k is fixed in link k's frame: with :math:`j_k(q)` joint k's axis and :math:`a_k` the link's
absolute direction (:mod:`arm_plan.robot.planar`), its points are :math:`j_k + R(a_k) x`, x in
link k's frame. The tip is a point (r = 0).

Only discs, stadiums and circles have this form: :attr:`PlanarBodies.covered` is False when the
arm has a polygon shadow (a box) or an obstacle is a polygon, and the caller uses the
:class:`~arm_plan.clearance.engine.ClearanceEngine` instead. The planner scores its search nodes
with this (:mod:`arm_plan.planner.free_grid`); what it returns is always judged by the engine.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from arm_plan.geometry.obstacles import Obstacle, Shape
from arm_plan.geometry.tangents import point_segment_distance
from arm_plan.robot.arm import Arm
from arm_plan.types import FloatArray

__all__ = ["PlanarBodies"]


class PlanarBodies:
    """Every body of an arm (the base's, the links', the tip) as segments swept by discs.

    Args:
        arm: the arm.
        obstacles: the scenario's obstacles.

    Attributes:
        covered: whether every body is a disc or stadium and every obstacle a circle (else the
            closed form does not apply and :meth:`smallest` refuses).
    """

    def __init__(self, arm: Arm, obstacles: Sequence[Shape]) -> None:
        self.covered = all(isinstance(o, Obstacle) for o in obstacles) and all(b.shadow.kind != "polygon" for b in arm.collision_bodies)
        self._lengths = np.asarray(arm.planar.lengths, dtype=float)
        self._base = np.asarray(arm.planar.base, dtype=float)
        self._centres = np.array([o.center for o in obstacles], dtype=float).reshape(-1, 2)
        self._radii = np.array([getattr(o, "radius", 0.0) for o in obstacles], dtype=float)
        axes, offsets = np.asarray(arm.planar.axes, dtype=float), arm.planar.offsets
        ends: list[FloatArray] = []
        joints, radii, fixed = [], [], []
        for body in arm.collision_bodies if self.covered else ():
            points = np.asarray(body.shadow.points, dtype=float)
            segment = np.stack([points[0], points[-1]])  # a disc: its centre twice
            if body.joint == 0:
                fixed.append(_segment_distances(segment[None, None], body.shadow.radius, self._centres, self._radii)[0, 0])
                continue
            k = body.joint - 1
            c, s = math.cos(offsets[k]), math.sin(offsets[k])
            relative = segment - axes[k]
            ends.append(np.stack([c * relative[:, 0] + s * relative[:, 1], -s * relative[:, 0] + c * relative[:, 1]], axis=-1))
            joints.append(k)
            radii.append(body.shadow.radius)
        self._local = np.array(ends, dtype=float).reshape(-1, 2, 2)  # (bodies, ends, xy) in their links' frames
        self._joint = np.array(joints, dtype=np.intp)
        self._body_radii = np.array(radii, dtype=float)
        self._fixed = float(np.min(fixed, initial=math.inf)) if self._centres.size else math.inf

    def smallest(self, angles: FloatArray, points: FloatArray) -> FloatArray:
        """``(n,)`` the smallest signed clearance (metres) of every body and the tip against every
        obstacle, for the links' absolute directions ``angles`` ``(n, N)`` (radians) with the tip
        at ``points`` ``(n, 2)`` (metres); ``inf`` without obstacles.

        Raises:
            ValueError: the closed form does not cover this arm or these obstacles (``covered``).
        """
        u = np.stack([np.cos(angles[:, :2]), np.sin(angles[:, :2])], axis=-1)
        wrist = self._base + self._lengths[0] * u[:, 0] + self._lengths[1] * u[:, 1]
        return np.minimum(self.near_base(angles[:, :2]), self.beyond_wrist(wrist, angles[:, 2:], points))

    def near_base(self, angles: FloatArray) -> FloatArray:
        """``(n,)`` the smallest signed clearance (metres) of the bodies of links 1 and 2, their
        absolute directions ``angles`` ``(n, 2)`` (radians); ``inf`` without any.

        Raises:
            ValueError: the closed form does not cover this arm or these obstacles (``covered``).
        """
        u = self._directions(angles)
        joints = np.stack([np.broadcast_to(self._base, u[:, 0].shape), self._base + self._lengths[0] * u[:, 0]], axis=1)
        return self._links(joints, u, 0)

    def beyond_wrist(self, wrist: FloatArray, free: FloatArray, points: FloatArray) -> FloatArray:
        """``(n,)`` the smallest signed clearance (metres) of the bodies of links 3..N, the tip at
        ``points`` ``(n, 2)`` and the base's bodies, with joint 3's axis at ``wrist`` ``(n, 2)``
        (metres) and the free directions ``free`` ``(n, N - 2)`` (radians): none of it depends on
        links 1 and 2. ``inf`` without obstacles.

        Raises:
            ValueError: the closed form does not cover this arm or these obstacles (``covered``).
        """
        u = self._directions(free)
        steps = self._lengths[None, 2:, None] * u
        joints = wrist[:, None, :] + np.concatenate([np.zeros_like(wrist)[:, None], np.cumsum(steps, axis=1)[:, :-1]], axis=1)
        tip = np.hypot(points[:, 0, None] - self._centres[:, 0], points[:, 1, None] - self._centres[:, 1]) - self._radii
        out: FloatArray = np.minimum(np.minimum(self._links(joints, u, 2), tip.min(axis=1, initial=math.inf)), self._fixed)
        return out

    def _directions(self, angles: FloatArray) -> FloatArray:
        """``(n, k, 2)`` unit vectors of ``angles`` ``(n, k)``, after the coverage check."""
        if not self.covered:
            raise ValueError("the closed form covers disc and stadium bodies against circles only")
        return np.stack([np.cos(angles), np.sin(angles)], axis=-1)

    def _links(self, joints: FloatArray, u: FloatArray, first: int) -> FloatArray:
        """``(n,)`` the smallest clearance of the bodies of links ``first + 1 .. first + k``, with
        those links' axes ``joints`` and directions ``u``, both ``(n, k, 2)``."""
        mine = (self._joint >= first) & (self._joint < first + u.shape[1])
        n = joints.shape[0]
        if not np.any(mine) or self._centres.size == 0:
            return np.full(n, math.inf)
        k = self._joint[mine] - first
        link = u[:, k]  # (n, bodies, 2)
        c, s = link[:, :, None, 0], link[:, :, None, 1]
        local = self._local[mine]
        x, y = local[None, :, :, 0], local[None, :, :, 1]
        world = joints[:, k][:, :, None, :] + np.stack([c * x - s * y, s * x + c * y], axis=-1)  # (n, bodies, ends, 2)
        out: FloatArray = _segment_distances(world, self._body_radii[mine], self._centres, self._radii).min(axis=(1, 2))
        return out


def _segment_distances(segments: FloatArray, radii: FloatArray | float, centres: FloatArray, obstacle_radii: FloatArray) -> FloatArray:
    """``(n, bodies, obstacles)`` signed distances (metres) of segments ``(n, bodies, 2, 2)`` swept by
    ``radii`` against circles (``centres`` ``(k, 2)``, ``obstacle_radii`` ``(k,)``)."""
    gap = point_segment_distance(centres[None, None], segments[:, :, None, 0, :], segments[:, :, None, 1, :])
    out: FloatArray = gap - np.reshape(radii, (1, -1, 1)) - obstacle_radii
    return out
