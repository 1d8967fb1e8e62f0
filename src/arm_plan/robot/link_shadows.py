"""The arm's body shadows fixed in their link frames, for the certificate's link-frame bounds.

:mod:`arm_plan.robot.bodies` gives every body's shadow (its projection on z = 0: a disc, a stadium or a
convex polygon; :mod:`arm_plan.robot.shadows`) in the world frame at q = 0. Each is the convex hull of
its points swept by a disc of ``radius``. Here the points are expressed in their link's frame.

Link frames (metres): link 1's has its origin on joint 1's axis ``b`` and x-axis along
``u1 = (e - b) / L1``, ``e`` being joint 2's axis; link 2's has its origin at ``e`` and x-axis
along ``u2 = (p - e) / L2``, ``p`` the tip. A link is rigid and turns about a vertical axis, so a
point with link coordinates ``(ξ, η)`` is at ``origin + ξ u + η J u`` in every configuration,
where ``J (x, y) = (-y, x)`` turns by +90°.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from arm_plan.types import FloatArray

__all__ = ["Shadow", "perp", "shadows_of", "world_ends"]


@dataclass(frozen=True)
class Shadow:
    """The convex hull of ``ends`` swept by a disc of ``radius``, fixed on link ``joint`` (1 or 2).

    Attributes:
        body: index of the body in ``ClearanceEngine.bodies``.
        joint: 1 or 2, the link the body is fixed on.
        ends: ``(m, 2)`` points in the link frame, metres: a disc's centre, a stadium's two segment
            ends, or a polygon's vertices (counterclockwise).
        radius: metres.
        edges: ``(E, 2)`` indices of the boundary segments (``[[0, 0]]`` for a disc).
        polygon: True for a polygon (the hull has an inside).
    """

    body: int
    joint: int
    ends: FloatArray
    radius: float
    edges: NDArray[np.intp]
    polygon: bool


def perp(v: FloatArray) -> FloatArray:
    """``J v``: every 2-vector on the last axis turned by +90 degrees."""
    out: FloatArray = np.stack([-v[..., 1], v[..., 0]], axis=-1)
    return out


def shadows_of(engine: Any) -> list[Shadow]:
    """The link-frame shadows of the arm's moving bodies (empty for a point end-effector)."""
    arm = engine.arm
    if arm is None:
        return []
    elbow0, tip0 = arm.positions(np.zeros(2))
    base0 = arm.base
    frames = {1: (base0, (elbow0 - base0) / np.linalg.norm(elbow0 - base0)), 2: (elbow0, (tip0 - elbow0) / np.linalg.norm(tip0 - elbow0))}
    index = {name: b for b, name in enumerate(engine.bodies)}
    out: list[Shadow] = []
    for body in arm.collision_bodies:
        if body.joint not in (1, 2) or body.name not in index:
            continue
        origin, u = frames[body.joint]
        basis = np.stack([u, perp(u)])
        points = np.asarray(body.shadow.points, dtype=float).reshape(-1, 2)
        local = (points - origin) @ basis.T
        local.setflags(write=False)
        m = local.shape[0]
        kind = body.shadow.kind
        if kind == "polygon":
            edges = np.stack([np.arange(m), (np.arange(m) + 1) % m], axis=1)
        elif m == 2:
            edges = np.array([[0, 1]])
        else:
            edges = np.array([[0, 0]])
        out.append(Shadow(index[body.name], int(body.joint), local, float(body.shadow.radius), edges, kind == "polygon"))
    return out


def world_ends(shadow: Shadow, base: FloatArray, elbow: FloatArray, tip: FloatArray) -> FloatArray:
    """``(n, m, 2)`` world positions of ``shadow.ends`` for ``n`` configurations given by the
    joint-1 axis ``base`` (2,), elbows ``elbow`` (n, 2) and tips ``tip`` (n, 2), metres."""
    if shadow.joint == 1:
        origin = np.broadcast_to(base, elbow.shape)
        u = elbow - base
    else:
        origin = elbow
        u = tip - elbow
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    ju = perp(u)
    xi, eta = shadow.ends[np.newaxis, :, 0, np.newaxis], shadow.ends[np.newaxis, :, 1, np.newaxis]
    out: FloatArray = origin[:, np.newaxis, :] + xi * u[:, np.newaxis, :] + eta * ju[:, np.newaxis, :]
    return out


def nearest(shadow: Shadow, points: FloatArray, centres: FloatArray) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """For world ``points`` (n, m, 2) of the shadow and disc ``centres`` (k, 2): the nearest point
    of the hull's boundary (segments) to each centre ``(n, k, 2)``, its distance ``(n, k)``, and
    whether the centre lies inside a polygon ``(n, k)``."""
    a = points[:, np.newaxis, shadow.edges[:, 0], :]  # (n, 1, E, 2)
    b = points[:, np.newaxis, shadow.edges[:, 1], :]
    o = centres[np.newaxis, :, np.newaxis, :]  # (1, k, 1, 2)
    ab = b - a
    length2 = np.einsum("nkej,nkej->nke", ab, ab)
    lam = np.clip(np.einsum("nkej,nkej->nke", o - a, ab) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    x = a + lam[..., np.newaxis] * ab  # (n, k, E, 2)
    d = np.sqrt(np.einsum("nkej,nkej->nke", x - o, x - o))
    best = np.argmin(d, axis=2)
    pick = np.take_along_axis(x, best[..., np.newaxis, np.newaxis], axis=2)[:, :, 0, :]
    distance = np.take_along_axis(d, best[..., np.newaxis], axis=2)[..., 0]
    if shadow.polygon:
        cross = ab[..., 0] * (o - a)[..., 1] - ab[..., 1] * (o - a)[..., 0]
        inside = np.all(cross >= 0, axis=2)
    else:
        inside = np.zeros(distance.shape, dtype=bool)
    return pick, distance, inside
