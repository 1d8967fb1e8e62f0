"""Joint motion and inverse dynamics of the planar two-link arm: closed forms and Pinocchio references.

**Joint motion from the tip.** With :math:`u(a) = (\\cos a, \\sin a)`, :math:`u'(a) = (-\\sin a, \\cos a)`,
the absolute link directions :math:`a_1 = q_1 + \\varphi_1`, :math:`a_2 = q_1 + q_2 + \\varphi_2` and the
absolute link rates :math:`w_1 = \\dot q_1`, :math:`w_2 = \\dot q_1 + \\dot q_2`, the tip moves at

.. math::  \\dot x = L_1 w_1 u'(a_1) + L_2 w_2 u'(a_2),

so projecting on :math:`u(a_2)` and :math:`u(a_1)` (with :math:`s = \\sin(a_2 - a_1)`, the Jacobian's
determinant over :math:`L_1 L_2`) gives :math:`q̇ = J^{-1} \\dot x` in closed form:

.. math::  w_1 = \\frac{\\dot x \\cdot u(a_2)}{L_1 s}, \\qquad w_2 = -\\frac{\\dot x \\cdot u(a_1)}{L_2 s}.

Differentiating once more, :math:`\\ddot x = J \\ddot q + \\dot J \\dot q` with
:math:`\\dot J \\dot q = -L_1 w_1^2 u(a_1) - L_2 w_2^2 u(a_2)`; the same projections of
:math:`r = \\ddot x - \\dot J \\dot q` give :math:`\\dot w_1, \\dot w_2`. At :math:`s = 0` (arm stretched or
folded) the joint rates are unbounded: the closed form returns ``inf``/``nan`` there without a
warning and :class:`JointMotion` keeps ``s`` so callers can say where.

**Inverse dynamics (Lagrange).** Let :math:`\\theta_1 = q_1`, :math:`\\theta_2 = q_1 + q_2` be the links'
rotations from the q = 0 pose, :math:`R(\\theta)` the planar rotation, and read off the model at
q = 0 (world axes): :math:`e_0` the elbow axis relative to the shoulder axis, :math:`d_j` link j's
centre of mass relative to its joint axis, :math:`m_j` its mass and :math:`I_j` its inertia about the
vertical axis through its centre of mass. With :math:`A = I_1 + m_1|d_1|^2 + m_2|e_0|^2`,
:math:`B = I_2 + m_2|d_2|^2`, :math:`k = m_2 |e_0| |d_2|` and :math:`\\phi = q_2 + \\beta`
(:math:`\\beta` the angle from :math:`e_0` to :math:`d_2`), the kinetic energy is
:math:`\\tfrac12 (A\\dot\\theta_1^2 + 2k\\cos\\phi\\,\\dot\\theta_1\\dot\\theta_2 + B\\dot\\theta_2^2)` and

.. math::

    \\tau_{\\theta_1} &= A\\ddot\\theta_1 + k\\cos\\phi\\,\\ddot\\theta_2 - k\\sin\\phi\\,\\dot\\theta_2^2
        - g \\cdot J R(\\theta_1)(m_1 d_1 + m_2 e_0),\\\\
    \\tau_{\\theta_2} &= k\\cos\\phi\\,\\ddot\\theta_1 + B\\ddot\\theta_2 + k\\sin\\phi\\,\\dot\\theta_1^2
        - g \\cdot J R(\\theta_2)\\, m_2 d_2,

with :math:`J` the rotation by +90 degrees and :math:`g` the world gravity (its z part does no work);
the joint torques are :math:`\\tau_1 = \\tau_{\\theta_1} + \\tau_{\\theta_2}`, :math:`\\tau_2 = \\tau_{\\theta_2}`, plus
the rotor armature times :math:`\\ddot q`. Products of inertia and out-of-plane offsets only load the
bearings, never the joint axes. :func:`torques_rnea` is Pinocchio's RNEA, the reference.

Units: metres, seconds, radians, kilograms; torques in N m.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from arm_plan.robot.arm import Arm
from arm_plan.types import FloatArray

__all__ = ["SINGULAR_SIN", "JointMotion", "PlanarModel", "joint_motion", "joint_motion_pinocchio", "torques", "torques_rnea"]

#: |sin| of the relative angle of links 1 and 2 at or below which the arm counts as singular. The IK
#: refuses points within 1e-9 m of the workspace boundary, where |sin| is still about 1e-5 for 9 m links.
SINGULAR_SIN = 1e-6


@dataclass(frozen=True)
class PlanarModel:
    """Planar kinematic and inertial constants of an arm, read off its Pinocchio model at q = 0.

    Attributes:
        base: ``(2,)`` world position of joint 1's axis, metres.
        lengths: ``(L1, L2)`` metres.
        offsets: ``(phi1, phi2)`` link directions at q = 0, radians.
        elbow_offset: ``(2,)`` joint 2's axis relative to joint 1's at q = 0, metres (world axes).
        com: ``(2, 2)`` each link's centre of mass relative to its joint axis at q = 0, metres.
        mass: ``(2,)`` link masses in kg (a fixed child link's mass is merged in by Pinocchio).
        inertia: ``(2,)`` each link's moment of inertia about the vertical axis through its
            centre of mass, kg m^2.
        armature: ``(2,)`` rotor inertias added to the joint torques, kg m^2.
    """

    base: FloatArray
    lengths: tuple[float, float]
    offsets: tuple[float, float]
    elbow_offset: FloatArray
    com: FloatArray
    mass: FloatArray
    inertia: FloatArray
    armature: FloatArray

    @classmethod
    def from_arm(cls, arm: Arm) -> PlanarModel:
        """Read the constants from ``arm.model`` (its URDF's ``<inertial>`` elements)."""
        import pinocchio as pin

        model = arm.model
        data = model.createData()
        pin.forwardKinematics(model, data, np.zeros(model.nq))
        com = np.empty((2, 2))
        mass = np.empty(2)
        inertia = np.empty(2)
        for j in (1, 2):
            rotation = np.asarray(data.oMi[j].rotation)
            body = model.inertias[j]
            com[j - 1] = (rotation @ np.asarray(body.lever))[:2]
            mass[j - 1] = float(body.mass)
            inertia[j - 1] = float((rotation @ np.asarray(body.inertia) @ rotation.T)[2, 2])
        elbow, tip = arm.positions(np.zeros(2))
        base = arm.base
        offsets = (float(np.arctan2(*(elbow - base)[::-1])), float(np.arctan2(*(tip - elbow)[::-1])))
        return cls(
            base=base,
            lengths=arm.two_link[0],
            offsets=offsets,
            elbow_offset=(np.asarray(data.oMi[2].translation) - np.asarray(data.oMi[1].translation))[:2].copy(),
            com=com,
            mass=mass,
            inertia=inertia,
            armature=np.array(model.armature, dtype=float).copy(),
        )

    @property
    def has_inertia(self) -> bool:
        """True when some link has mass or inertia (a URDF without ``<inertial>`` has none)."""
        return bool(np.any(self.mass > 0) or np.any(self.inertia > 0) or np.any(self.armature > 0))


class JointMotion(NamedTuple):
    """Joint angles and their time derivatives at some times.

    Attributes:
        q: ``(n, 2)`` radians (from the closed-form IK; whole turns are irrelevant here).
        qdot: ``(n, 2)`` rad/s.
        qddot: ``(n, 2)`` rad/s^2.
        sin_elbow: ``(n,)`` :math:`\\sin(a_2 - a_1)`; 0 at the stretched or folded singularity,
            where ``qdot``/``qddot`` are not finite.
    """

    q: FloatArray
    qdot: FloatArray
    qddot: FloatArray
    sin_elbow: FloatArray


def _unit(a: FloatArray) -> FloatArray:
    return np.stack([np.cos(a), np.sin(a)], axis=-1)


def _safe_divide(numerator: FloatArray, denominator: FloatArray) -> FloatArray:
    """``numerator / denominator`` with ``inf`` (or ``nan`` for 0/0) where the denominator is 0, silently."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return numerator / denominator


def joint_motion(planar: PlanarModel, elbow: int, points: ArrayLike, velocities: ArrayLike, accelerations: ArrayLike) -> JointMotion:
    """Closed-form, vectorised q, q̇, q̈ for tip positions (m), velocities (m/s), accelerations (m/s²), each ``(n, 2)``.

    Points out of reach are clipped to the workspace boundary (``sin_elbow`` is then 0).
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    v = np.atleast_2d(np.asarray(velocities, dtype=float))
    a = np.atleast_2d(np.asarray(accelerations, dtype=float))
    l1, l2 = planar.lengths
    d = p - planar.base
    c2 = np.clip((d[:, 0] ** 2 + d[:, 1] ** 2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
    theta2 = elbow * np.arccos(c2)  # relative elbow angle a2 - a1
    a1 = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(l2 * np.sin(theta2), l1 + l2 * np.cos(theta2))
    a2 = a1 + theta2
    s = np.sin(theta2)
    u1, u2 = _unit(a1), _unit(a2)
    w1 = _safe_divide(np.einsum("ij,ij->i", v, u2), l1 * s)
    w2 = _safe_divide(-np.einsum("ij,ij->i", v, u1), l2 * s)
    with np.errstate(invalid="ignore", over="ignore"):
        r = a + (l1 * w1**2)[:, np.newaxis] * u1 + (l2 * w2**2)[:, np.newaxis] * u2
    dw1 = _safe_divide(np.einsum("ij,ij->i", r, u2), l1 * s)
    dw2 = _safe_divide(-np.einsum("ij,ij->i", r, u1), l2 * s)
    phi1, phi2 = planar.offsets
    q = np.stack([a1 - phi1, theta2 - (phi2 - phi1)], axis=-1)
    with np.errstate(invalid="ignore"):
        qdot = np.stack([w1, w2 - w1], axis=-1)
        qddot = np.stack([dw1, dw2 - dw1], axis=-1)
    return JointMotion(q, qdot, qddot, s)


def joint_motion_pinocchio(arm: Arm, q: ArrayLike, velocities: ArrayLike, accelerations: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Reference q̇ = J⁻¹ẋ and q̈ = J⁻¹(ẍ − J̇q̇) from Pinocchio's tip-frame Jacobian and its time variation.

    One configuration at a time (``LOCAL_WORLD_ALIGNED``, linear x-y rows). Args and returns are
    ``(n, 2)`` arrays: radians, m/s, m/s² in; rad/s, rad/s² out.
    """
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    frame = arm.tip_frame_id
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    qs = np.atleast_2d(np.asarray(q, dtype=float))
    vs = np.atleast_2d(np.asarray(velocities, dtype=float))
    acc = np.atleast_2d(np.asarray(accelerations, dtype=float))
    qdot = np.empty_like(qs)
    qddot = np.empty_like(qs)
    for i in range(qs.shape[0]):
        jacobian = pin.computeFrameJacobian(model, data, qs[i], frame, world)[:2, :]
        qdot[i] = np.linalg.solve(jacobian, vs[i])
        pin.computeJointJacobiansTimeVariation(model, data, qs[i], qdot[i])
        pin.updateFramePlacements(model, data)
        jdot = pin.getFrameJacobianTimeVariation(model, data, frame, world)[:2, :]
        qddot[i] = np.linalg.solve(jacobian, acc[i] - jdot @ qdot[i])
    return qdot, qddot


def torques(planar: PlanarModel, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike, gravity: Sequence[float]) -> FloatArray:
    """Closed-form joint torques ``(n, 2)`` in N m (module docstring), vectorised over ``(n, 2)`` inputs.

    Args:
        planar: the arm's constants.
        q, qdot, qddot: joint angles (rad), speeds (rad/s), accelerations (rad/s²).
        gravity: world gravity ``(gx, gy, gz)`` in m/s²; only its x-y part loads the joints.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qd = np.atleast_2d(np.asarray(qdot, dtype=float))
    qdd = np.atleast_2d(np.asarray(qddot, dtype=float))
    m1, m2 = planar.mass
    d1, d2 = planar.com
    e0 = planar.elbow_offset
    big_a = planar.inertia[0] + m1 * d1 @ d1 + m2 * e0 @ e0
    big_b = planar.inertia[1] + m2 * d2 @ d2
    k = m2 * float(np.hypot(*e0)) * float(np.hypot(*d2))
    beta = float(np.arctan2(e0[0] * d2[1] - e0[1] * d2[0], e0 @ d2))
    theta1, theta2 = q[:, 0], q[:, 0] + q[:, 1]
    w1, w2 = qd[:, 0], qd[:, 0] + qd[:, 1]
    dw1, dw2 = qdd[:, 0], qdd[:, 0] + qdd[:, 1]
    cos_phi, sin_phi = np.cos(q[:, 1] + beta), np.sin(q[:, 1] + beta)
    gx, gy = float(gravity[0]), float(gravity[1])

    def gravity_term(theta: FloatArray, lever: FloatArray) -> FloatArray:
        # -g . J R(theta) lever, with J R(theta) lever = (-(R lever)_y, (R lever)_x)
        rx = np.cos(theta) * lever[0] - np.sin(theta) * lever[1]
        ry = np.sin(theta) * lever[0] + np.cos(theta) * lever[1]
        term: FloatArray = gx * ry - gy * rx
        return term

    tau_t1 = big_a * dw1 + k * cos_phi * dw2 - k * sin_phi * w2**2 + gravity_term(theta1, m1 * d1 + m2 * e0)
    tau_t2 = k * cos_phi * dw1 + big_b * dw2 + k * sin_phi * w1**2 + gravity_term(theta2, m2 * d2)
    out: FloatArray = np.stack([tau_t1 + tau_t2, tau_t2], axis=-1) + planar.armature * qdd
    return out


def torques_rnea(arm: Arm, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike, gravity: Sequence[float]) -> FloatArray:
    """Joint torques ``(n, N)`` in N m from ``pin.rnea`` (any number of joints; rotor armature
    included), one configuration at a time: the reference for two joints, the torques of longer arms.

    The model's gravity is set to ``gravity`` (m/s², world frame) for the call and restored after.
    """
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    qs = np.atleast_2d(np.asarray(q, dtype=float))
    vs = np.atleast_2d(np.asarray(qdot, dtype=float))
    acc = np.atleast_2d(np.asarray(qddot, dtype=float))
    saved = pin.Motion(model.gravity)
    model.gravity = pin.Motion(np.asarray(gravity, dtype=float), np.zeros(3))
    try:
        out: FloatArray = np.array([pin.rnea(model, data, qs[i], vs[i], acc[i]) for i in range(qs.shape[0])], dtype=float)
        return out.reshape(qs.shape)
    finally:
        model.gravity = saved
