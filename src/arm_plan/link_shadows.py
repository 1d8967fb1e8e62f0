"""Planar shadows of an arm's collision geometries, fixed in their link frames.

Obstacles are vertical cylinders, so a body's clearance is the planar distance of its *shadow*
(its projection on the plane z = 0). The shadow of a capsule (segment ⊕ ball of radius r) is the
projected segment ⊕ a disc of radius r: a planar capsule, whatever the axis' tilt; a sphere's is a
disc (a capsule of zero length). Both are convex.

Link frames (metres): link 1's has its origin on joint 1's axis ``b`` and x-axis along
``u1 = (e - b) / L1``, ``e`` being joint 2's axis; link 2's has its origin at ``e`` and x-axis
along ``u2 = (p - e) / L2``, ``p`` the tip. A link is rigid and turns about +-z, so a point with
link coordinates ``(ξ, η)`` is at ``origin + ξ u + η J u`` for every configuration, where
``J (x, y) = (-y, x)`` turns by +90°. Only capsules and spheres are described; any other shape
leaves its body without a shadow (certification then uses the body's levers alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Shadow", "perp", "shadows_of", "world_ends"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Shadow:
    """A planar capsule fixed on link ``joint`` (1 or 2) of body ``body``.

    Attributes:
        body: index of the body in ``ClearanceEngine.bodies``.
        joint: 1 or 2, the link the geometry is fixed on.
        ends: ``(2, 2)`` axis end points in the link frame, metres.
        radius: metres.
    """

    body: int
    joint: int
    ends: FloatArray
    radius: float


def perp(v: FloatArray) -> FloatArray:
    """``J v``: every 2-vector on the last axis turned by +90 degrees."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _geometries_of(name: str, arm: Any) -> list[Any]:
    """Collision geometries making up the body called ``name`` (``<link>`` or ``<link>:<geometry>``)."""
    model = arm.model
    objects = list(arm.collision_model.geometryObjects)
    link, _, geometry = name.partition(":")
    on_link = [g for g in objects if model.frames[g.parentFrame].name == link]
    if geometry:
        return [g for g in on_link if g.name == geometry or g.name == name]
    return on_link


def shadows_of(engine: Any) -> list[Shadow]:
    """The shadows of every capsule or sphere of the arm's bodies (empty for a point).

    A body with any geometry that is neither a capsule nor a sphere gets no shadow at all (a
    partial description would certify only part of the body).
    """
    import coal
    import pinocchio as pin

    arm = engine.arm
    if arm is None:
        return []
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    pin.updateFramePlacements(arm.model, data)
    b = data.oMi[1].translation[:2]
    e = data.oMi[2].translation[:2]
    p = data.oMf[arm.tip_frame_id].translation[:2]
    frames = {1: (b, (e - b) / np.linalg.norm(e - b)), 2: (e, (p - e) / np.linalg.norm(p - e))}
    out: list[Shadow] = []
    for index, (name, joint) in enumerate(zip(engine.bodies, engine.body_joints, strict=True)):
        if joint not in (1, 2) or index == len(engine.bodies) - 1:
            continue
        geometries = _geometries_of(name, arm)
        if not geometries or any(not isinstance(g.geometry, (coal.Capsule, coal.Sphere)) for g in geometries):
            continue
        if any(int(g.parentJoint) != joint for g in geometries):
            continue
        origin, u = frames[joint]
        basis = np.stack([u, perp(u)])  # rows: the link frame's axes in the world at q = 0
        body: list[Shadow] = []
        for g in geometries:
            placement = data.oMi[joint] * g.placement
            half = float(g.geometry.halfLength) if isinstance(g.geometry, coal.Capsule) else 0.0
            ends = np.array([placement.translation + s * half * placement.rotation[:, 2] for s in (-1.0, 1.0)])[:, :2]
            local = (ends - origin) @ basis.T
            local.setflags(write=False)
            body.append(Shadow(index, joint, local, float(g.geometry.radius)))
        out.extend(body)
    return out


def world_ends(shadow: Shadow, base: FloatArray, elbow: FloatArray, tip: FloatArray) -> FloatArray:
    """``(n, 2, 2)`` world axis ends of ``shadow`` for ``n`` configurations given by the joint-1
    axis ``base`` (2,), elbows ``elbow`` (n, 2) and tips ``tip`` (n, 2), metres."""
    if shadow.joint == 1:
        origin = np.broadcast_to(base, elbow.shape)
        u = elbow - base
    else:
        origin = elbow
        u = tip - elbow
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    ju = perp(u)
    xi, eta = shadow.ends[:, 0], shadow.ends[:, 1]
    xi, eta = xi[np.newaxis, :, np.newaxis], eta[np.newaxis, :, np.newaxis]
    out: FloatArray = origin[:, np.newaxis, :] + xi * u[:, np.newaxis, :] + eta * ju[:, np.newaxis, :]
    return out
